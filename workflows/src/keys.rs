//! The keys of a recording front end (the terminal's `record` and the studio's Record and
//! Teleoperate screens), so every front end means the same by the same key.

/// The keys of a recording front end, LeRobot's plus space to start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// Space.
    Space,
    /// →.
    Right,
    /// ←.
    Left,
    /// Esc, `q`, or Ctrl-C.
    Quit,
    /// Anything else.
    Other,
}

/// What a key does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Start an episode.
    Start,
    /// Stop the episode and add it to the dataset.
    Save,
    /// Discard the episode being recorded (or, when idle, the last one saved) and start a new
    /// one.
    Rerecord,
    /// Save the episode in progress, if any, and quit.
    Quit,
    /// Nothing (a key that means nothing in this state).
    Ignore,
}

/// The key map: space starts, → saves, ← re-records, Esc saves and quits. Space while
/// recording and → while idle are ignored rather than guessed at: a double press must not end
/// or start an episode by surprise.
pub fn action(key: Key, recording: bool) -> Action {
    match (key, recording) {
        (Key::Space, false) => Action::Start,
        (Key::Right, true) => Action::Save,
        (Key::Left, _) => Action::Rerecord,
        (Key::Quit, _) => Action::Quit,
        _ => Action::Ignore,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lerobot_keys_map_to_actions() {
        assert_eq!(action(Key::Space, false), Action::Start);
        assert_eq!(action(Key::Space, true), Action::Ignore);
        assert_eq!(action(Key::Right, true), Action::Save);
        assert_eq!(action(Key::Right, false), Action::Ignore);
        assert_eq!(action(Key::Left, true), Action::Rerecord);
        assert_eq!(action(Key::Left, false), Action::Rerecord);
        assert_eq!(action(Key::Quit, true), Action::Quit);
        assert_eq!(action(Key::Quit, false), Action::Quit);
        assert_eq!(action(Key::Other, true), Action::Ignore);
    }
}
