//! Interactive `record` (feature `ros2`): LeRobot's keys in a raw-mode terminal, on the
//! workflows' recording session and key map.

use std::io::Write;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use dynamac_workflows::record::{Action, Key, Saved, Session, action};

use super::live::{RecordArgs, stop_flag};

/// A terminal key as a recording key (raw mode turns Ctrl-C into a key, not a signal).
fn key(k: KeyEvent) -> Key {
    match k.code {
        KeyCode::Char(' ') => Key::Space,
        KeyCode::Right => Key::Right,
        KeyCode::Left => Key::Left,
        KeyCode::Esc | KeyCode::Char('q') => Key::Quit,
        KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Key::Quit,
        _ => Key::Other,
    }
}

/// Leaves raw mode however the loop ends (error, panic unwinding, quit).
pub(crate) struct RawMode;

impl RawMode {
    /// Switches the terminal to raw mode until the value is dropped.
    pub(crate) fn enable() -> Result<Self> {
        crossterm::terminal::enable_raw_mode().context("switching the terminal to raw mode")?;
        Ok(Self)
    }
}

impl Drop for RawMode {
    fn drop(&mut self) {
        let _ = crossterm::terminal::disable_raw_mode();
    }
}

/// Rows of the status block now on screen (the cursor rests on its last), so the next
/// block or message starts where the block began.
static SHOWN: AtomicUsize = AtomicUsize::new(0);

/// Back to the first row of the status block on screen, cleared to the end.
fn clear_block_on(e: &mut std::io::Stderr) {
    let shown = SHOWN.swap(0, Ordering::Relaxed);
    if shown > 1 {
        let _ = write!(e, "\x1b[{}A", shown - 1);
    }
    let _ = write!(e, "\r\x1b[J");
}

/// Takes the status block off the screen, so a line printed next (on stdout) takes its
/// place and the next block starts below it.
pub(super) fn clear_block() {
    let mut e = std::io::stderr();
    clear_block_on(&mut e);
    let _ = e.flush();
}

/// A line above the status block (raw mode needs the carriage return).
pub(super) fn say(msg: &str) {
    let mut e = std::io::stderr();
    clear_block_on(&mut e);
    let _ = write!(e, "{msg}\r\n");
    let _ = e.flush();
}

/// The status block redrawn in place, each line cut to the terminal's width: a wrapped line
/// could not be redrawn (the cursor would not know how many rows to go back).
pub(super) fn status(lines: &[String]) {
    let width = crossterm::terminal::size().map_or(80, |(w, _)| usize::from(w));
    let cut: Vec<String> = lines
        .iter()
        .map(|l| l.chars().take(width.saturating_sub(1)).collect())
        .collect();
    let mut e = std::io::stderr();
    clear_block_on(&mut e);
    let _ = write!(e, "{}", cut.join("\r\n"));
    SHOWN.store(cut.len(), Ordering::Relaxed);
    let _ = e.flush();
}

/// The check of a saved episode against the dataset's others, as one line.
pub fn verdict(dataset: &std::path::Path, file: &str) -> String {
    match dynamac_workflows::check::check_saved(dataset, file) {
        Ok(v) => v.to_string(),
        Err(e) => format!("could not check {file}: {e}"),
    }
}

fn report(saved: &Saved, dataset: &std::path::Path) {
    match saved {
        Saved::Episode(s) => {
            say(&format!(
                "saved {} ({:.1} s, {} messages, {} dropped)",
                s.path.display(),
                s.entry.duration_s,
                s.entry.messages,
                s.health.episode_drops()
            ));
            say(&verdict(dataset, &s.entry.file));
        }
        Saved::Discarded { path, silent } => say(&format!(
            "episode discarded to {}: required topics silent: {}",
            path.display(),
            silent.join(", ")
        )),
    }
}

/// What one key does to the session; `true` to quit.
fn apply(session: &mut Session, a: Action, dataset: &std::path::Path) -> Result<bool> {
    match a {
        Action::Start => match session.start_episode() {
            Ok(p) => say(&format!("recording {}", p.display())),
            Err(dynamac_workflows::Error::SilentTopics { topics, .. }) => {
                say(&format!(
                    "not starting: silent topics {}",
                    topics.join(", ")
                ));
            }
            Err(e) => return Err(e.into()),
        },
        Action::Save => report(&session.save()?, dataset),
        Action::Rerecord => {
            match session.discard()? {
                Some(f) => say(&format!("discarded {f} (moved to discarded/)")),
                None => say("nothing to discard"),
            }
            return apply(session, Action::Start, dataset);
        }
        Action::Quit => return Ok(true),
        Action::Ignore => {}
    }
    Ok(false)
}

/// Runs the interactive loop until Esc (or SIGTERM).
pub fn record_interactive(a: &RecordArgs) -> Result<()> {
    let mut session = Session::open(&a.setup(), a.dds.options(), &a.operator)?;
    let stop = stop_flag()?;
    let raw = RawMode::enable()?;
    say(&format!(
        "recording into {} — space: start   →: save   ←: re-record   Esc: save and quit",
        a.dataset.display()
    ));
    let mut last_status = Instant::now() - Duration::from_secs(1);
    let result = loop {
        if stop.is_cancelled() {
            break Ok(());
        }
        if last_status.elapsed() >= Duration::from_millis(500) {
            last_status = Instant::now();
            let h = session.health();
            let mut lines = h.status_lines();
            if let Some(first) = lines.first_mut() {
                *first = format!("[{} saved] {first}", session.saved());
            }
            status(&lines);
        }
        match event::poll(Duration::from_millis(50)) {
            Ok(true) => {}
            Ok(false) => continue,
            Err(e) => break Err(anyhow::Error::new(e).context("reading the keyboard")),
        }
        let k = match event::read() {
            Ok(Event::Key(k)) if k.kind != KeyEventKind::Release => key(k),
            Ok(_) => continue,
            Err(e) => break Err(anyhow::Error::new(e).context("reading the keyboard")),
        };
        let act = action(k, session.is_recording());
        match apply(&mut session, act, &a.dataset) {
            Ok(true) => break Ok(()),
            Ok(false) => {}
            Err(e) => break Err(e),
        }
    };
    let saved_before = session.saved();
    let last = session.finish()?;
    if let Some(s) = &last {
        report(s, &a.dataset);
    }
    drop(raw);
    eprintln!();
    result?;
    let saved = saved_before + usize::from(matches!(last, Some(Saved::Episode(_))));
    println!("{saved} episodes saved to {}", a.dataset.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_events_become_keys() {
        let k = |c| KeyEvent::new(c, KeyModifiers::NONE);
        assert_eq!(key(k(KeyCode::Char(' '))), Key::Space);
        assert_eq!(key(k(KeyCode::Right)), Key::Right);
        assert_eq!(key(k(KeyCode::Left)), Key::Left);
        assert_eq!(key(k(KeyCode::Esc)), Key::Quit);
        assert_eq!(key(k(KeyCode::Char('q'))), Key::Quit);
        assert_eq!(key(k(KeyCode::Char('c'))), Key::Other);
        assert_eq!(
            key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL)),
            Key::Quit
        );
        assert_eq!(key(k(KeyCode::Enter)), Key::Other);
    }
}
