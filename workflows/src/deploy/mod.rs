//! Running a trained model on a robot: `dynamac deploy`.
//!
//! [`controller`] is one control period without ROS (policy at its model's rate, the
//! safety layer every period); [`node`] (feature `ros2`) wires it to a preset's topics at a
//! fixed rate; [`reference`] turns the policy's targets into the moving reference the
//! safety layer follows; [`timing`] measures that loop.

pub mod controller;
#[cfg(feature = "ros2")]
pub mod node;
pub mod reference;
pub mod timing;

use std::path::PathBuf;

use dynamac_safety::SafetyConfig;
use dynamac_trainer::PolicyOptions;

pub use controller::{ArmPhase, Controller, Tick};
pub use timing::{LoopTiming, Percentiles, TimingSummary};

/// Start, pause, stop and restart arrive here as `std_msgs/msg/String` (`start`, `pause`,
/// `stop`, `restart`), the same words the keyboard sends.
pub const CONTROL_TOPIC: &str = "/dynamac/control";
/// The node's status as JSON ([`DeployStatus`]) on a `std_msgs/msg/String`, a few times a
/// second.
pub const STATUS_TOPIC: &str = "/dynamac/status";
/// A scene reset ([`SceneReset`] as JSON on a `std_msgs/msg/String`): the closed-loop sim
/// robot sends one before each episode; a lab can send one after re-arranging the table.
pub const SCENE_TOPIC: &str = "/dynamac/scene";

/// The scene was reset: poses stamped before `stamp_ns` are of the previous scene, and the
/// policy starts again from its first skill once every input is fresh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SceneReset {
    /// Episode number of the new scene (0-based).
    pub episode: u64,
    /// Header stamp (ns) from which poses belong to the new scene.
    pub stamp_ns: i64,
}

/// What `dynamac deploy` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct DeploySpec {
    /// The model file.
    pub model: PathBuf,
    /// Topic-map preset (built-in name or a preset file) with `[command]` topics.
    pub preset: String,
    /// Loop rate, Hz (default 100; 1 kHz is possible).
    pub rate_hz: f64,
    /// Limits, workspace, watchdog.
    pub safety: SafetyConfig,
    /// The policy runtime's options.
    pub policy: PolicyOptions,
    /// Start at once instead of waiting for a start command (the sim robot, scripts).
    pub autostart: bool,
    /// Stop after this many seconds (`None`: until cancelled).
    pub duration_s: Option<f64>,
    /// Seconds between status reports (wall time).
    pub status_every_s: f64,
    /// Follow `/clock` (`rosgraph_msgs/msg/Clock`), as ROS 2 nodes with `use_sim_time`: one
    /// control period each time the simulated time advances by a period, answered by
    /// setpoints for every arm; the watchdog's ages and `duration_s` are simulated seconds.
    pub use_sim_time: bool,
    /// Drive each arm's Franka Hand through franka_gripper's `move`/`grasp` actions
    /// (`--gripper actions`) instead of publishing the opening on the preset's gripper topic.
    pub gripper_actions: bool,
}

impl DeploySpec {
    /// Defaults for `model` on `preset`: 100 Hz, the default safety limits, waiting for a
    /// start, status twice a second.
    pub fn new(model: PathBuf, preset: &str) -> Self {
        Self {
            model,
            preset: preset.to_string(),
            rate_hz: 100.0,
            safety: SafetyConfig::default(),
            policy: PolicyOptions::default(),
            autostart: false,
            duration_s: None,
            status_every_s: 0.5,
            use_sim_time: false,
            gripper_actions: false,
        }
    }
}

/// The node's state, as printed and as published on [`STATUS_TOPIC`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DeployStatus {
    /// Seconds since the node started.
    pub t_s: f64,
    /// The safety layer's state and, when holding or stopped, why.
    pub state: String,
    /// Whether the arms may move.
    pub moving: bool,
    /// Per arm its skill, step and frames.
    pub arms: Vec<ArmPhase>,
    /// Loop timing since the node started.
    pub timing: TimingSummary,
    /// Implausible frame jumps followed (configured to follow them).
    pub jumps_followed: usize,
    /// Scene resets received.
    pub scene_resets: u64,
    /// Input messages refused (bad poses, stamps of a previous scene).
    pub refused_inputs: u64,
    /// Every arm finished its last skill.
    pub finished: bool,
    /// Arms whose target the workspace box clamped this period.
    pub clamped: Vec<String>,
    /// Per arm the frame its poses arrive in and commands go out in, and where its base
    /// came from (`left: left_fr3_link0 (/tf_static)`), or why its poses are refused.
    pub bases: Vec<String>,
    /// With `--gripper actions`: per arm what its gripper's last goal did (`grasp ok`,
    /// `grasp FAILED: …`).
    pub grippers: Vec<String>,
}

impl DeployStatus {
    /// The status as a few terminal lines: the state, the loop timing, then one line per arm
    /// with its skill, step, phase and frames (each short enough for an 80-column terminal
    /// with two arms of four frames).
    pub fn lines(&self) -> Vec<String> {
        let t = &self.timing;
        let mut head = format!("[{:6.1} s] {}", self.t_s, self.state);
        let timing = format!(
            "  loop: jitter p50 {:.0} p99 {:.0} max {:.0} µs · policy p99 {:.0} µs · missed {} of {} ({} by the policy)",
            t.jitter_us.p50,
            t.jitter_us.p99,
            t.jitter_us.max,
            t.policy_us.p99,
            t.missed,
            t.periods,
            t.missed_by_policy
        );
        if self.jumps_followed > 0 {
            head.push_str(&format!(" | {} jumps followed", self.jumps_followed));
        }
        if !self.clamped.is_empty() {
            head.push_str(&format!(" | clamped: {}", self.clamped.join(", ")));
        }
        let mut out = vec![head, timing];
        if !self.bases.is_empty() {
            out.push(format!("  bases: {}", self.bases.join(" · ")));
        }
        if !self.grippers.is_empty() {
            out.push(format!("  grippers: {}", self.grippers.join(" · ")));
        }
        for a in &self.arms {
            out.push(format!(
                "  {}: skill {}/{} step {}/{} {} · frames {}",
                a.arm,
                a.skill + 1,
                a.skills,
                a.step,
                a.steps,
                a.phase,
                if a.frames.is_empty() {
                    "—".to_string()
                } else {
                    a.frames.join(", ")
                }
            ));
        }
        out
    }

    /// [`DeployStatus::lines`] on one line, for logs.
    pub fn line(&self) -> String {
        self.lines()
            .iter()
            .map(|l| l.trim())
            .collect::<Vec<_>>()
            .join(" | ")
    }
}
