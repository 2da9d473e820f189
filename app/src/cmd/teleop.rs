//! `dynamac teleop` (feature `ros2`): drive arms over ROS 2 from the terminal (or a script)
//! through the safety layer, recording episodes with LeRobot's keys.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use dynamac_core::{Cancel, Control};
use dynamac_safety::{GateCommand, SafetyConfig};
use dynamac_workflows::keys::Key;
use dynamac_workflows::record::RecordSetup;
use dynamac_workflows::teleop::TeleopInput;
use dynamac_workflows::teleop_node::{self, TeleopEvent, TeleopSpec};
use dynamac_workflows::{teleop_input, teleop_script};
use nalgebra::Vector3;

use super::keys::RawMode;
use super::live::{DdsArgs, stop_flag};
use crate::printer::{Line, Printer};

/// Which arms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ArmChoice {
    /// The left arm.
    Left,
    /// The right arm.
    Right,
    /// Both (Tab switches); on a one-arm preset, its arm.
    Both,
}

/// Where motion input comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Input {
    /// The terminal: Shift is the deadman (capital letters move).
    Keyboard,
    /// A gamepad (feature `gamepad`): LB is the deadman, as teleop_twist_joy's enable button.
    Gamepad,
    /// A SpaceMouse through spacenav_node (`/spacenav/twist`, `/spacenav/joy`): the left
    /// button is the deadman, the right one toggles the gripper.
    Spacenav,
}

/// Arguments of `teleop`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Topic-map preset with [command] topics (built-in name or a preset file).
    #[arg(long, default_value = "franka-bimanual")]
    pub preset: String,
    /// The arm(s) to drive.
    #[arg(long, value_enum, default_value = "both")]
    pub arm: ArmChoice,
    /// Motion input. The terminal's keys (gate, recording, arm, speed) work with every one.
    #[arg(long, value_enum, default_value = "keyboard")]
    pub input: Input,
    /// Play a teleop script (timed steps; see `workflows/src/teleop_script.rs`) instead of
    /// reading the keyboard.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Record episodes into this dataset (created if absent): space starts, → saves,
    /// ← re-records.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Task of a new dataset (its objects are the frames for a dynamac-sim task).
    #[arg(long)]
    pub task: Option<String>,
    /// Who demonstrates.
    #[arg(long, default_value = "")]
    pub operator: String,
    /// Safety limits (TOML, as for `deploy`); default 0.25 m/s, 0.5 rad/s.
    #[arg(long)]
    pub safety: Option<PathBuf>,
    /// Top speed at full input, m/s (never above the safety limit).
    #[arg(long, default_value_t = 0.25)]
    pub max_speed: f64,
    /// Loop rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Base calibration (TOML, `[bases.<arm>] p = [x, y, z]`, `q = [w, x, y, z]`) over the
    /// preset's and /tf_static's (see docs/commanding.md).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// How the gripper is commanded: `topic` (the opening on the preset's gripper topic) or
    /// `actions` (franka_gripper's move/grasp actions, grasping as the safety file's [grasp]).
    #[arg(long, value_enum, default_value = "topic")]
    pub gripper: super::deploy::GripperMode,
    #[command(flatten)]
    pub dds: DdsArgs,
}

/// What a key does in the terminal. Shift is the deadman: capital letters move (Shift+W/S
/// x, A/D y, R/F z; Shift+L/J, I/K, Q/E turn about x, y, z; Shift+O/C open and close);
/// Enter starts the safety gate, p pauses, Esc/x stops (latched), Backspace restarts; space,
/// → and ← are the recording keys; Tab switches arm, +/- scale the speed, t toggles world /
/// tool axes, q quits.
fn key_event(code: KeyCode, mods: KeyModifiers) -> Option<TeleopEvent> {
    let unit = |v: [f64; 3], w: [f64; 3], open: Option<bool>| {
        TeleopEvent::Input(TeleopInput {
            deadman: true,
            linear: Vector3::from(v),
            angular: Vector3::from(w),
            gripper_open: open,
        })
    };
    let z = [0.0; 3];
    Some(match code {
        KeyCode::Char('c') if mods.contains(KeyModifiers::CONTROL) => TeleopEvent::Quit,
        KeyCode::Char('W') => unit([1.0, 0.0, 0.0], z, None),
        KeyCode::Char('S') => unit([-1.0, 0.0, 0.0], z, None),
        KeyCode::Char('A') => unit([0.0, 1.0, 0.0], z, None),
        KeyCode::Char('D') => unit([0.0, -1.0, 0.0], z, None),
        KeyCode::Char('R') => unit([0.0, 0.0, 1.0], z, None),
        KeyCode::Char('F') => unit([0.0, 0.0, -1.0], z, None),
        KeyCode::Char('L') => unit(z, [1.0, 0.0, 0.0], None),
        KeyCode::Char('J') => unit(z, [-1.0, 0.0, 0.0], None),
        KeyCode::Char('I') => unit(z, [0.0, 1.0, 0.0], None),
        KeyCode::Char('K') => unit(z, [0.0, -1.0, 0.0], None),
        KeyCode::Char('Q') => unit(z, [0.0, 0.0, 1.0], None),
        KeyCode::Char('E') => unit(z, [0.0, 0.0, -1.0], None),
        KeyCode::Char('O') => unit(z, z, Some(true)),
        KeyCode::Char('C') => unit(z, z, Some(false)),
        KeyCode::Enter => TeleopEvent::Gate(GateCommand::Start),
        KeyCode::Char('p') => TeleopEvent::Gate(GateCommand::Pause),
        KeyCode::Esc | KeyCode::Char('x') => TeleopEvent::Gate(GateCommand::Stop),
        KeyCode::Backspace => TeleopEvent::Gate(GateCommand::Restart),
        KeyCode::Char(' ') => TeleopEvent::Record(Key::Space),
        KeyCode::Right => TeleopEvent::Record(Key::Right),
        KeyCode::Left => TeleopEvent::Record(Key::Left),
        KeyCode::Tab => TeleopEvent::NextArm,
        KeyCode::Char('+') | KeyCode::Char('=') => TeleopEvent::Scale(1.25),
        KeyCode::Char('-') => TeleopEvent::Scale(0.8),
        KeyCode::Char('t') => TeleopEvent::ToggleFrame,
        KeyCode::Char('q') => TeleopEvent::Quit,
        _ => return None,
    })
}

fn spawn_keys(tx: mpsc::Sender<TeleopEvent>, stop: Cancel) {
    std::thread::spawn(move || {
        while !stop.is_cancelled() {
            if !event::poll(Duration::from_millis(20)).unwrap_or(false) {
                continue;
            }
            let Ok(Event::Key(k)) = event::read() else {
                continue;
            };
            if k.kind == KeyEventKind::Release {
                continue;
            }
            if let Some(ev) = key_event(k.code, k.modifiers)
                && tx.send(ev).is_err()
            {
                break;
            }
        }
    });
}

/// Reads the first gamepad at 100 Hz on its own thread (gilrs is not `Send`: it lives there).
#[cfg(feature = "gamepad")]
fn spawn_gamepad(tx: mpsc::Sender<TeleopEvent>, stop: Cancel) -> Result<()> {
    use dynamac_workflows::gamepad::{Pad, input_of};
    let (ready_tx, ready_rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut pad = match Pad::new() {
            Ok(p) => {
                let _ = ready_tx.send(Ok(()));
                p
            }
            Err(e) => {
                let _ = ready_tx.send(Err(e));
                return;
            }
        };
        let mut named = false;
        while !stop.is_cancelled() {
            if let Some((name, state)) = pad.state() {
                if !named {
                    eprint!("teleop: gamepad {name}: hold LB to move\r\n");
                    named = true;
                }
                if tx.send(TeleopEvent::Input(input_of(&state))).is_err() {
                    return;
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    });
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => bail!("{e}"),
        Err(_) => bail!("the gamepad thread ended before it started"),
    }
}

#[cfg(not(feature = "gamepad"))]
fn spawn_gamepad(_: mpsc::Sender<TeleopEvent>, _: Cancel) -> Result<()> {
    bail!(
        "this dynamac was built without gamepads: cargo build --release -p dynamac --features ros2,gamepad"
    )
}

/// Runs `teleop`.
pub fn run(a: Args) -> Result<()> {
    let safety = match &a.safety {
        Some(p) => SafetyConfig::load(p)?,
        None => SafetyConfig::default(),
    };
    if !(a.max_speed.is_finite() && a.max_speed > 0.0) {
        bail!("--max-speed must be positive, got {}", a.max_speed);
    }
    let mut spec = TeleopSpec::new(&a.preset);
    spec.arms = match a.arm {
        ArmChoice::Left => vec!["left".into()],
        ArmChoice::Right => vec!["right".into()],
        ArmChoice::Both => Vec::new(),
    };
    spec.teleop.max_speed = a.max_speed.min(safety.limits.max_speed);
    spec.teleop.max_ang_speed = spec.teleop.max_ang_speed.min(safety.limits.max_ang_speed);
    spec.safety = safety;
    spec.rate_hz = a.rate;
    spec.operator = a.operator.clone();
    spec.record = a.record.as_ref().map(|d| RecordSetup {
        dataset: d.clone(),
        preset: a.preset.clone(),
        task: a.task.clone(),
        objects: None,
        rate_hz: 20.0,
        ground_truth: false,
        calibration: a.calibration.clone(),
        use_sim_time: false,
    });
    spec.calibration = a.calibration.clone();
    spec.gripper_actions = a.gripper == super::deploy::GripperMode::Actions;
    let stop = stop_flag()?;
    let (tx, rx) = mpsc::channel();
    let interactive = a.script.is_none() && std::io::stdin().is_terminal();
    match a.input {
        Input::Keyboard => {}
        Input::Spacenav => {
            teleop_input::spawn_spacenav(
                &a.dds.options(),
                teleop_input::SpacenavButtons::default(),
                tx.clone(),
                stop.clone(),
            )?;
            eprintln!(
                "teleop: SpaceMouse on {}: hold the left button to move, the right one toggles the gripper",
                teleop_input::SPACENAV_TWIST
            );
        }
        Input::Gamepad => spawn_gamepad(tx.clone(), stop.clone())?,
    }
    let _raw = match &a.script {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let events = teleop_script::parse(&text, &path.display().to_string())?;
            eprintln!(
                "teleop: playing {} ({} events)",
                path.display(),
                events.len()
            );
            std::thread::spawn(move || teleop_script::play(events, tx));
            None
        }
        None if interactive => {
            let raw = RawMode::enable()?;
            spawn_keys(tx, stop.clone());
            eprint!(
                "teleop: Enter starts the safety gate; hold Shift to move (W/S A/D R/F, L/J I/K Q/E, O/C gripper)\r\n\
                 teleop: space records, → saves, ← re-records; Tab arm, +/- speed, t axes, Esc stop, Backspace restart, q quit\r\n"
            );
            Some(raw)
        }
        None => bail!(
            "no terminal on stdin: the gate and recording keys need one; give --script FILE to run without"
        ),
    };
    let (printer, printing) = Printer::spawn(interactive);
    let summary = teleop_node::run(
        &spec,
        &a.dds.options(),
        Control::none().with_cancel(&stop),
        &rx,
        &mut |s| {
            if let Some(m) = &s.message
                && !m.is_empty()
            {
                printer.send(Line::Message(m.clone()));
            }
            printer.send(Line::Status(s.line()));
        },
    );
    drop(printer);
    let _ = printing.join();
    let summary = summary?;
    drop(_raw);
    eprintln!();
    match &summary.dataset {
        Some(d) => println!(
            "teleop: episodes saved to {}: {}",
            d.display(),
            if summary.saved.is_empty() {
                "none".to_string()
            } else {
                summary.saved.join(", ")
            }
        ),
        None => println!("teleop: done (not recording)"),
    }
    Ok(())
}
