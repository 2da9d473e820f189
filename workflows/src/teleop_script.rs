//! Scripted teleoperation: a text file of timed inputs, played into a teleop session as a
//! person's keys would be. For repeatable demonstrations, tests, and checking a setup before
//! a person takes over.
//!
//! One step per line, `SECONDS WHAT`, times from the start, `#` comments:
//!
//! ```text
//! 0.5  start                  # the safety gate (also pause, stop, restart)
//! 1.0  space                  # recording keys: space starts, right saves, left re-records
//! 1.5  move 1 0 0 0 0 0 2.0   # deadman held, velocity (fractions of top speed) for 2 s
//! 4.0  close                  # gripper (with the deadman)
//! 4.5  open
//! 5.0  next-arm
//! 9.0  right
//! 9.5  quit
//! ```

use std::time::Duration;

use nalgebra::Vector3;

use crate::keys::Key;
use crate::teleop::TeleopInput;
use crate::teleop_node::TeleopEvent;
use crate::{Error, Result};
use dynamac_safety::GateCommand;

/// How often a held input is repeated: well inside the 100 ms input timeout, as a held key's
/// auto-repeat or a gamepad's stream would be.
pub const REPEAT: Duration = Duration::from_millis(20);

/// A script expanded into events at their times (seconds from the start), in order.
pub fn parse(text: &str, origin: &str) -> Result<Vec<(f64, TeleopEvent)>> {
    let mut out: Vec<(f64, TeleopEvent)> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = |problem: String| Error::Invalid {
            field: "script",
            problem: format!("{origin}:{}: {problem} in {line:?}", n + 1),
        };
        let words: Vec<&str> = line.split_whitespace().collect();
        let num = |i: usize| -> Result<f64> {
            let w = words
                .get(i)
                .ok_or_else(|| bad(format!("missing number {i}")))?;
            w.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("{w:?} is not a number")))
        };
        let t = num(0)?;
        if t < 0.0 || out.last().is_some_and(|(last, _)| t < *last) {
            return Err(bad("times must be non-negative and in order".into()));
        }
        let what = words.get(1).copied().unwrap_or("");
        let held = |linear: Vector3<f64>, angular: Vector3<f64>, open: Option<bool>| {
            TeleopEvent::Input(TeleopInput {
                deadman: true,
                linear,
                angular,
                gripper_open: open,
            })
        };
        match what {
            "start" | "pause" | "stop" | "restart" => {
                let c: GateCommand = what.parse().map_err(|e| bad(format!("{e}")))?;
                out.push((t, TeleopEvent::Gate(c)));
            }
            "space" => out.push((t, TeleopEvent::Record(Key::Space))),
            "right" => out.push((t, TeleopEvent::Record(Key::Right))),
            "left" => out.push((t, TeleopEvent::Record(Key::Left))),
            "next-arm" => out.push((t, TeleopEvent::NextArm)),
            "toggle-frame" => out.push((t, TeleopEvent::ToggleFrame)),
            "quit" => out.push((t, TeleopEvent::Quit)),
            "open" | "close" => {
                let open = what == "open";
                out.push((t, held(Vector3::zeros(), Vector3::zeros(), Some(open))));
            }
            "release" => out.push((t, TeleopEvent::Input(TeleopInput::default()))),
            "move" => {
                let v = Vector3::new(num(2)?, num(3)?, num(4)?);
                let w = Vector3::new(num(5)?, num(6)?, num(7)?);
                let secs = num(8)?;
                if secs <= 0.0 {
                    return Err(bad("a move needs a positive duration".into()));
                }
                let steps = (secs / REPEAT.as_secs_f64()).round().max(1.0) as usize;
                for i in 0..steps {
                    out.push((t + i as f64 * REPEAT.as_secs_f64(), held(v, w, None)));
                }
                // Let go at the end: the deadman is released.
                out.push((t + secs, TeleopEvent::Input(TeleopInput::default())));
            }
            other => {
                return Err(bad(format!(
                    "unknown step {other:?} (start, pause, stop, restart, space, right, left, \
                     move, open, close, release, next-arm, toggle-frame, quit)"
                )));
            }
        }
    }
    Ok(out)
}

/// Sends the events at their times, from now, until done or the receiver is gone.
pub fn play(events: Vec<(f64, TeleopEvent)>, tx: std::sync::mpsc::Sender<TeleopEvent>) {
    let t0 = std::time::Instant::now();
    for (t, ev) in events {
        let due = t0 + Duration::from_secs_f64(t);
        if let Some(d) = due.checked_duration_since(std::time::Instant::now()) {
            std::thread::sleep(d);
        }
        if tx.send(ev).is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_is_a_held_deadman_then_a_release() {
        let ev = parse("0.5 start\n1 move 1 0 0 0 0 0 0.1 # go\n2 quit\n", "s").expect("parse");
        assert_eq!(ev[0], (0.5, TeleopEvent::Gate(GateCommand::Start)));
        let held: Vec<_> = ev
            .iter()
            .filter(|(_, e)| matches!(e, TeleopEvent::Input(i) if i.deadman))
            .collect();
        assert_eq!(held.len(), 5);
        let release = ev
            .iter()
            .position(|(_, e)| *e == TeleopEvent::Input(TeleopInput::default()));
        assert_eq!(release.map(|i| ev[i].0), Some(1.1));
        assert_eq!(ev.last().map(|e| e.1.clone()), Some(TeleopEvent::Quit));
    }

    #[test]
    fn bad_lines_name_the_file_and_line() {
        let e = parse("1 start\n0.5 space\n", "demo.txt").expect_err("out of order");
        assert!(e.to_string().contains("demo.txt:2"), "{e}");
        let e = parse("1 wiggle\n", "demo.txt").expect_err("unknown");
        assert!(e.to_string().contains("unknown step \"wiggle\""), "{e}");
        let e = parse("1 move 1 0 0\n", "demo.txt").expect_err("short");
        assert!(e.to_string().contains("missing number 5"), "{e}");
    }
}
