//! `dynamac deploy` (feature `ros2`): a model on a robot through the safety layer, with a
//! status line and the gate on the keyboard.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{Context, Result};
use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use dynamac_core::{Cancel, Control};
use dynamac_safety::{GateCommand, SafetyConfig};
use dynamac_workflows::deploy::{self, DeploySpec, node};

use super::keys::RawMode;
use super::live::{DdsArgs, stop_flag};
use crate::printer::{Line, Printer};

/// Arguments of `deploy`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model file (`models/<task>.dynamac.json`).
    pub model: PathBuf,
    /// Topic-map preset with [command] topics (built-in name or a preset file).
    #[arg(long, default_value = "franka-bimanual")]
    pub preset: String,
    /// Loop rate, Hz (the policy itself steps at the model's rate).
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Safety limits, workspace boxes and watchdog (TOML; see docs/commanding.md). Without
    /// it the defaults apply: 0.25 m/s, 0.5 rad/s, 100 ms input timeout.
    #[arg(long)]
    pub safety: Option<PathBuf>,
    /// Follow frames that jump further than the plausibility limit (the teleport scenes of
    /// the sim robot) instead of latching a stop.
    #[arg(long)]
    pub follow_jumps: bool,
    /// Start moving at once instead of waiting for `start` (keyboard or /dynamac/control).
    /// For the sim robot and scripts: the arms move as soon as the inputs are fresh.
    #[arg(long)]
    pub autostart: bool,
    /// Stop after this many seconds (simulated seconds with --use-sim-time).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Base calibration (TOML, `[bases.<arm>] p = [x, y, z]`, `q = [w, x, y, z]`): where
    /// each arm's base stands in the world, over the preset's and /tf_static's (see
    /// docs/commanding.md).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Follow /clock (as ROS 2 nodes' use_sim_time): one control period each time the
    /// simulator's clock advances by one, answered by every arm's setpoints; without a
    /// /clock the arms hold.
    #[arg(long)]
    pub use_sim_time: bool,
    /// How the gripper is commanded: `topic` publishes the opening on the preset's gripper
    /// topic (std_msgs/Float64); `actions` drives franka_gripper's move/grasp actions
    /// (grasp width, epsilon, speed and force from the safety file's [grasp]).
    #[arg(long, value_enum, default_value = "topic")]
    pub gripper: GripperMode,
    #[command(flatten)]
    pub dds: DdsArgs,
}

/// How `--gripper` commands the hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GripperMode {
    /// The opening on the preset's gripper topic.
    Topic,
    /// franka_gripper's move and grasp actions.
    Actions,
}

/// A key as a gate command: s/space start, p pause, x/Esc stop, r restart.
fn gate_key(code: KeyCode) -> Option<GateCommand> {
    match code {
        KeyCode::Char(' ') | KeyCode::Char('s') => Some(GateCommand::Start),
        KeyCode::Char('p') => Some(GateCommand::Pause),
        KeyCode::Char('x') | KeyCode::Esc => Some(GateCommand::Stop),
        KeyCode::Char('r') => Some(GateCommand::Restart),
        _ => None,
    }
}

/// Reads keys on its own thread: gate commands go to `tx`, `q` / Ctrl-C cancel.
fn spawn_keys(tx: mpsc::Sender<GateCommand>, quit: Cancel) {
    std::thread::spawn(move || {
        while !quit.is_cancelled() {
            if !event::poll(Duration::from_millis(50)).unwrap_or(false) {
                continue;
            }
            let Ok(Event::Key(k)) = event::read() else {
                continue;
            };
            if k.kind != KeyEventKind::Press {
                continue;
            }
            let ctrl_c =
                k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
            if ctrl_c || k.code == KeyCode::Char('q') {
                quit.cancel();
                break;
            }
            if let Some(c) = gate_key(k.code)
                && tx.send(c).is_err()
            {
                break;
            }
        }
    });
}

/// Runs `deploy`.
pub fn run(a: Args) -> Result<()> {
    let mut safety = match &a.safety {
        Some(p) => SafetyConfig::load(p)?,
        None => SafetyConfig::default(),
    };
    if a.follow_jumps {
        safety.watchdog.follow_jumps = true;
    }
    let mut spec = DeploySpec::new(a.model.clone(), &a.preset);
    spec.rate_hz = a.rate;
    spec.safety = safety;
    spec.autostart = a.autostart;
    spec.duration_s = a.duration;
    spec.use_sim_time = a.use_sim_time;
    spec.gripper_actions = a.gripper == GripperMode::Actions;
    // Every check (model version, arms, frames, command topics, calibration) before any
    // DDS entity.
    let mut plan = node::plan(&a.model, &a.preset)
        .with_context(|| format!("deploying {}", a.model.display()))?;
    if let Some(c) = &a.calibration {
        plan = plan
            .with_calibration(c)
            .with_context(|| format!("deploying {}", a.model.display()))?;
    }
    eprintln!(
        "deploy: {} ({} arms) on preset {}: {} Hz loop, policy at {} Hz; limits {} m/s, {} rad/s",
        plan.model.task,
        plan.model.arms.len(),
        a.preset,
        spec.rate_hz,
        plan.model.config.rate_hz,
        spec.safety.limits.max_speed,
        spec.safety.limits.max_ang_speed
    );
    for (arm, c) in &plan.commands {
        let base = match plan.topics.bases.get(arm) {
            Some(b) => format!("base at {:?} {:?} (calibration)", b.p, b.q),
            None => "base from its poses' frame and /tf_static".to_string(),
        };
        eprintln!(
            "deploy: {arm} → {} (gripper {}); {base}",
            c.target_pose, c.gripper
        );
    }
    if a.use_sim_time {
        eprintln!(
            "deploy: --use-sim-time: one period per {} period of /clock",
            1.0 / spec.rate_hz
        );
    }
    if a.autostart {
        eprintln!("deploy: WARNING --autostart: the arms move as soon as every input is fresh");
    }
    let stop = stop_flag()?;
    let interactive = std::io::stdin().is_terminal() && std::io::stderr().is_terminal();
    let (tx, rx) = mpsc::channel();
    let _raw = if interactive {
        let raw = RawMode::enable()?;
        spawn_keys(tx, stop.clone());
        eprint!(
            "deploy: keys: s/space start · p pause · x/Esc stop (latched) · r restart · q quit\r\n"
        );
        Some(raw)
    } else {
        eprintln!(
            "deploy: send start|pause|stop|restart on {} (std_msgs/msg/String)",
            deploy::CONTROL_TOPIC
        );
        None
    };
    let (printer, printing) = Printer::spawn(interactive);
    let last = node::run(
        &spec,
        &plan,
        &a.dds.options(),
        Control::none().with_cancel(&stop),
        Some(&rx),
        &mut |s| printer.send(Line::Block(s.lines())),
    );
    drop(printer);
    let _ = printing.join();
    let last = last?;
    drop(_raw);
    eprintln!();
    println!(
        "deploy: {}",
        if last.finished {
            "every arm finished its last skill"
        } else {
            "stopped before the last skill"
        }
    );
    // A terminal still shows the last status block; a log gets it once more on stdout.
    if !interactive {
        for l in last.lines() {
            println!("{l}");
        }
    }
    Ok(())
}
