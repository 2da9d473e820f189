//! The start/pause/stop gate: whether a human has allowed the arms to move.
//!
//! Three rules make it safe to leave a policy connected to a robot:
//!
//! * **nothing moves until started**: a freshly launched node, CLI or studio is
//!   [`GateState::Idle`], whatever its inputs say;
//! * **a stop is latched**: after [`GateCommand::Stop`] (or a fault that needs a human, see
//!   [`Gate::latch_stop`]) a `Start` is refused; a human must `Restart` (back to idle) and
//!   then `Start` again, two deliberate actions;
//! * **pause is not stop**: a pause is the operator's own, and `Start` resumes it.
//!
//! Commands that ask for the state the gate is already in (start while running, pause while
//! paused, stop while stopped, restart while idle) succeed without a change, so a repeated
//! button press or a re-sent ROS message is harmless. Commands that make no sense in the
//! current state are refused with a [`GateRefusal`] that says why.

use std::fmt;
use std::str::FromStr;

use thiserror::Error;
use tracing::{info, warn};

/// What an operator (button, keyboard, ROS topic) asks the gate to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GateCommand {
    /// Allow motion (from idle or paused).
    Start,
    /// Suspend motion; `Start` resumes.
    Pause,
    /// Stop and latch: only `Restart` leaves the stopped state.
    Stop,
    /// Clear a latched stop back to idle (a `Start` is still needed).
    Restart,
}

impl GateCommand {
    /// Every command, in the order the error message lists them.
    pub const ALL: [GateCommand; 4] = [
        GateCommand::Start,
        GateCommand::Pause,
        GateCommand::Stop,
        GateCommand::Restart,
    ];

    /// The command's word, as parsed by [`FromStr`].
    pub fn as_str(self) -> &'static str {
        match self {
            GateCommand::Start => "start",
            GateCommand::Pause => "pause",
            GateCommand::Stop => "stop",
            GateCommand::Restart => "restart",
        }
    }
}

impl fmt::Display for GateCommand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A word that is not a [`GateCommand`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown gate command {word:?}: expected one of start, pause, stop, restart")]
pub struct ParseGateCommandError {
    /// The word as given.
    pub word: String,
}

impl FromStr for GateCommand {
    type Err = ParseGateCommandError;

    /// Parses `start`, `pause`, `stop` or `restart`, ignoring case and surrounding whitespace
    /// (these arrive from ROS `std_msgs/String` topics and keyboards).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let word = s.trim();
        GateCommand::ALL
            .into_iter()
            .find(|c| c.as_str().eq_ignore_ascii_case(word))
            .ok_or_else(|| ParseGateCommandError {
                word: s.to_string(),
            })
    }
}

/// Where the gate is.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub enum GateState {
    /// Never started (or restarted after a stop): nothing moves until started.
    #[default]
    Idle,
    /// Motion allowed.
    Running,
    /// Suspended by the operator; `Start` resumes.
    Paused,
    /// Stopped and latched until a `Restart`.
    Stopped {
        /// Why (the first reason: later stops do not overwrite the root cause).
        reason: String,
    },
}

impl fmt::Display for GateState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GateState::Idle => f.write_str("idle"),
            GateState::Running => f.write_str("running"),
            GateState::Paused => f.write_str("paused"),
            GateState::Stopped { reason } => write!(f, "stopped ({reason})"),
        }
    }
}

/// A command the gate refused in its current state.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{command} refused while {state}: {why}")]
pub struct GateRefusal {
    /// The state the gate was (and still is) in.
    pub state: GateState,
    /// The refused command.
    pub command: GateCommand,
    /// Why, and what to do instead.
    pub why: &'static str,
}

/// The start/pause/stop state machine; see the [module documentation](self).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Gate {
    state: GateState,
}

impl Gate {
    /// A gate in [`GateState::Idle`].
    pub fn new() -> Self {
        Self::default()
    }

    /// The current state.
    pub fn state(&self) -> &GateState {
        &self.state
    }

    /// Whether motion is allowed.
    pub fn is_running(&self) -> bool {
        self.state == GateState::Running
    }

    /// Applies an operator command; `who` names the source for the stop reason and the log
    /// ("keyboard", "ros /dynamac/gate", "studio").
    pub fn apply(&mut self, cmd: GateCommand, who: &str) -> Result<&GateState, GateRefusal> {
        use GateCommand as C;
        use GateState as S;
        let next = match (&self.state, cmd) {
            (S::Idle | S::Paused | S::Running, C::Start) => S::Running,
            (S::Running | S::Paused, C::Pause) => S::Paused,
            (S::Stopped { .. }, C::Stop) => self.state.clone(),
            (_, C::Stop) => S::Stopped {
                reason: format!("stopped by {who}"),
            },
            (S::Stopped { .. } | S::Idle, C::Restart) => S::Idle,
            (S::Stopped { .. }, C::Start | C::Pause) => {
                return Err(self.refuse(cmd, "stop is latched: restart first"));
            }
            (S::Idle, C::Pause) => return Err(self.refuse(cmd, "not started: nothing to pause")),
            (S::Running | S::Paused, C::Restart) => {
                return Err(self.refuse(cmd, "restart only clears a stop: stop first"));
            }
        };
        if next != self.state {
            info!(%cmd, who, from = %self.state, to = %next, "gate");
            self.state = next;
        }
        Ok(&self.state)
    }

    /// Stops and latches for a fault that needs a human (an implausible jump of an input).
    /// If already stopped, the first reason is kept.
    pub fn latch_stop(&mut self, reason: String) {
        if let GateState::Stopped { reason: first } = &self.state {
            warn!(%reason, first = %first, "gate already stopped");
            return;
        }
        warn!(%reason, from = %self.state, "gate: stop latched");
        self.state = GateState::Stopped { reason };
    }

    fn refuse(&self, command: GateCommand, why: &'static str) -> GateRefusal {
        info!(%command, state = %self.state, why, "gate command refused");
        GateRefusal {
            state: self.state.clone(),
            command,
            why,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_words_case_insensitively() {
        assert_eq!(" Start\n".parse(), Ok(GateCommand::Start));
        assert_eq!("PAUSE".parse(), Ok(GateCommand::Pause));
        assert_eq!("stop".parse(), Ok(GateCommand::Stop));
        assert_eq!("ReStart".parse(), Ok(GateCommand::Restart));
        let err = "go".parse::<GateCommand>().expect_err("not a command");
        assert_eq!(err.word, "go");
        assert_eq!(
            err.to_string(),
            "unknown gate command \"go\": expected one of start, pause, stop, restart"
        );
        for c in GateCommand::ALL {
            assert_eq!(c.to_string().parse(), Ok(c));
        }
    }

    #[test]
    fn start_pause_resume() {
        let mut g = Gate::new();
        assert_eq!(g.state(), &GateState::Idle);
        assert!(!g.is_running());
        assert_eq!(
            g.apply(GateCommand::Start, "test").cloned(),
            Ok(GateState::Running)
        );
        assert!(g.is_running());
        assert_eq!(
            g.apply(GateCommand::Start, "test").cloned(),
            Ok(GateState::Running)
        );
        assert_eq!(
            g.apply(GateCommand::Pause, "test").cloned(),
            Ok(GateState::Paused)
        );
        assert!(!g.is_running());
        assert_eq!(
            g.apply(GateCommand::Start, "test").cloned(),
            Ok(GateState::Running)
        );
    }

    #[test]
    fn stop_is_latched_until_restart_and_start() {
        let mut g = Gate::new();
        g.apply(GateCommand::Start, "test").expect("start");
        let stopped = GateState::Stopped {
            reason: "stopped by keyboard".into(),
        };
        assert_eq!(
            g.apply(GateCommand::Stop, "keyboard").cloned(),
            Ok(stopped.clone())
        );
        let refusal = g.apply(GateCommand::Start, "test").expect_err("latched");
        assert_eq!(refusal.command, GateCommand::Start);
        assert_eq!(refusal.state, stopped);
        assert!(refusal.to_string().contains("restart first"), "{refusal}");
        assert!(g.apply(GateCommand::Pause, "test").is_err());
        // A second stop keeps the first reason.
        g.apply(GateCommand::Stop, "studio").expect("stop again");
        assert_eq!(g.state(), &stopped);
        assert_eq!(
            g.apply(GateCommand::Restart, "test").cloned(),
            Ok(GateState::Idle)
        );
        assert!(!g.is_running(), "restart alone does not move");
        g.apply(GateCommand::Start, "test").expect("start");
        assert!(g.is_running());
    }

    #[test]
    fn stop_from_any_state_and_latch_stop() {
        for setup in [
            &[][..],
            &[GateCommand::Start],
            &[GateCommand::Start, GateCommand::Pause],
        ] {
            let mut g = Gate::new();
            for c in setup {
                g.apply(*c, "test").expect("setup");
            }
            g.apply(GateCommand::Stop, "ros").expect("stop");
            assert_eq!(
                g.state(),
                &GateState::Stopped {
                    reason: "stopped by ros".into()
                }
            );
        }
        let mut g = Gate::new();
        g.apply(GateCommand::Start, "test").expect("start");
        g.latch_stop("frame cube jumped".into());
        g.latch_stop("later".into());
        assert_eq!(
            g.state(),
            &GateState::Stopped {
                reason: "frame cube jumped".into()
            }
        );
        assert!(g.apply(GateCommand::Start, "test").is_err());
    }

    #[test]
    fn senseless_commands_are_refused_without_change() {
        let mut g = Gate::new();
        assert!(g.apply(GateCommand::Pause, "test").is_err());
        assert_eq!(g.state(), &GateState::Idle);
        assert_eq!(
            g.apply(GateCommand::Restart, "test").cloned(),
            Ok(GateState::Idle)
        );
        g.apply(GateCommand::Start, "test").expect("start");
        let r = g.apply(GateCommand::Restart, "test").expect_err("running");
        assert_eq!(r.state, GateState::Running);
        assert!(g.is_running());
    }
}
