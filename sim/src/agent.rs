//! What a policy sees and does: [`Observation`] in, [`Command`] out, through the [`Agent`]
//! trait. DynaBench evaluates any policy, so nothing here knows about the trainer.

use std::collections::BTreeMap;

use dynamac_core::Pose;
use serde::{Deserialize, Serialize};

/// Gripper opening when fully open, metres.
pub const GRIPPER_OPEN: f64 = 0.08;
/// A gripper command below this counts as "close" (and at or above it as "open").
pub const GRIPPER_CLOSE_THRESHOLD: f64 = 0.02;

/// Everything an agent may know at a control step: no ground truth (who holds what), only
/// poses and gripper openings, as a real robot with an object tracker would have.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Simulation time, seconds since the episode started.
    pub t: f64,
    /// End-effector pose of every arm (the agent's own and the other arm's).
    pub ee: BTreeMap<String, Pose>,
    /// Measured gripper opening per arm, metres.
    pub gripper: BTreeMap<String, f64>,
    /// Pose of every task frame (objects by name, articulated links by their link name).
    pub frames: BTreeMap<String, Pose>,
}

/// The command for one arm: where its end-effector should be, and the gripper opening.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmCommand {
    /// Target end-effector pose in the world (clamped to the arm's workspace).
    pub target: Pose,
    /// Gripper opening command in metres: 0 closed, [`GRIPPER_OPEN`] open.
    pub gripper: f64,
}

/// Commands per arm name; arms missing from the map keep their previous command.
pub type Command = BTreeMap<String, ArmCommand>;

/// A policy acting at the control rate (20 Hz).
pub trait Agent: Send {
    /// Called once at the start of an episode with the first observation.
    fn reset(&mut self, obs: &Observation);
    /// The command for the next control period.
    fn act(&mut self, obs: &Observation) -> Command;
}

/// Holds every arm where it was at reset with the gripper open. It never solves anything,
/// which makes it the baseline that checks success predicates are not trivially true.
#[derive(Debug, Clone, Default)]
pub struct NullAgent {
    hold: Command,
}

impl NullAgent {
    /// A null agent.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Agent for NullAgent {
    fn reset(&mut self, obs: &Observation) {
        self.hold = obs
            .ee
            .iter()
            .map(|(k, p)| {
                (
                    k.clone(),
                    ArmCommand {
                        target: *p,
                        gripper: GRIPPER_OPEN,
                    },
                )
            })
            .collect();
    }

    fn act(&mut self, _obs: &Observation) -> Command {
        self.hold.clone()
    }
}

/// Replays a recorded command sequence open-loop (one [`Command`] per control step, the last
/// held). With the commands of an expert run in a static scene it reproduces that run, so it
/// is the reference agent for harness tests.
#[derive(Debug, Clone, Default)]
pub struct ReplayAgent {
    commands: Vec<Command>,
    step: usize,
}

impl ReplayAgent {
    /// An agent replaying `commands`.
    pub fn new(commands: Vec<Command>) -> Self {
        Self { commands, step: 0 }
    }
}

impl Agent for ReplayAgent {
    fn reset(&mut self, _obs: &Observation) {
        self.step = 0;
    }

    fn act(&mut self, _obs: &Observation) -> Command {
        let i = self.step.min(self.commands.len().saturating_sub(1));
        self.step += 1;
        self.commands.get(i).cloned().unwrap_or_default()
    }
}
