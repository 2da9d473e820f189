//! The DynaBench tasks. Each task is a sample-then-verify scene sampler over a wide
//! workspace, a world builder, a scripted expert, a success predicate and default dynamics.

use std::collections::BTreeMap;

use dynamac_core::Pose;
use rand_chacha::ChaCha8Rng;

use crate::dynamics::{Condition, DynamicsSpec};
use crate::error::SimError;
use crate::geometry::Aabb;
use crate::record::DemoOptions;
use crate::script::ScriptedAgent;
use crate::world::World;

mod common;
pub mod handover;
pub mod lift_tray;
pub mod open_microwave;
pub mod place_cup;
pub mod stack_wine;
pub mod store_bottle;
pub mod sweep_dust;
pub mod wipe_desk;

pub use common::{BIMANUAL, UNIMANUAL};

/// A scene configuration: the root pose of every object by name.
pub type Config = BTreeMap<String, Pose>;

/// Samples until `feasible` accepts, at most `tries` times (RLBench's sample-then-verify,
/// which keeps placements as varied as the workspace allows).
pub(crate) fn sample_feasible(
    task: &str,
    rng: &mut ChaCha8Rng,
    mut sample: impl FnMut(&mut ChaCha8Rng) -> Config,
    feasible: impl Fn(&Config) -> bool,
) -> Result<Config, SimError> {
    const TRIES: usize = 1000;
    for _ in 0..TRIES {
        let c = sample(rng);
        if feasible(&c) {
            return Ok(c);
        }
    }
    Err(SimError::Infeasible {
        task: task.to_string(),
        tries: TRIES,
    })
}

/// A DynaBench task.
pub trait Task: Send + Sync {
    /// Task name (`handover`, `place_cup`, ...).
    fn name(&self) -> &str;
    /// Arm names: `["arm"]` for unimanual, `["left", "right"]` for bimanual tasks.
    fn arms(&self) -> &[&'static str];
    /// Frame names the agent observes (objects and articulated links).
    fn objects(&self) -> Vec<String>;
    /// The region object positions are sampled in and kept in by the dynamics.
    fn object_workspace(&self) -> Aabb;
    /// A feasible configuration (sample-then-verify).
    fn sample_config(&self, rng: &mut ChaCha8Rng) -> Result<Config, SimError>;
    /// The world for a configuration, arms at home.
    fn build_world(&self, config: &Config) -> Result<World, SimError>;
    /// A scripted expert; `rng` draws its human-like variation (grasp offsets, timing),
    /// `opts` sizes it (grasp offsets go through [`common::grasp_noise`], which applies
    /// the scale, so every task honours the options the same way).
    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent;
    /// Whether the task is solved.
    fn success(&self, world: &World) -> bool;
    /// An unrecoverable failure (the episode stops), with its reason.
    fn failure(&self, _world: &World) -> Option<String> {
        None
    }
    /// Why the task is not (yet) solved, for reports of timed-out episodes.
    fn diagnose(&self, world: &World) -> String;
    /// Position error of the goal quantity, metres (what "how close" means for this task).
    fn goal_error(&self, world: &World) -> f64;
    /// Episode time limit, seconds.
    fn time_limit(&self) -> f64;
    /// The default dynamics of a condition (none for `Static`).
    fn dynamics(&self, condition: Condition) -> DynamicsSpec;
    /// Frames of symmetric objects and their n-fold symmetry about the frame's z axis, as a
    /// person setting up training would declare them (the sponge looks the same turned by
    /// half a turn); a policy may use it, the world never does.
    fn symmetries(&self) -> std::collections::BTreeMap<String, u32> {
        std::collections::BTreeMap::new()
    }
    /// The n-fold symmetry of the open jaws about the approach axis that this task's grasps
    /// allow, as a person setting up training would declare it: every grasp site of the sim
    /// is at least 2-fold (parallel jaws grasp the same after a half turn).
    fn jaw_symmetry(&self) -> u32 {
        2
    }
}

/// Names of the tasks whose experts are verified to work.
pub fn task_names() -> &'static [&'static str] {
    &[
        "handover",
        "place_cup",
        "lift_tray",
        "open_microwave",
        "stack_wine",
        "wipe_desk",
        "sweep_dust",
        "store_bottle",
    ]
}

/// A task by name.
pub fn task(name: &str) -> Result<Box<dyn Task>, SimError> {
    match name {
        "handover" => Ok(Box::new(handover::Handover)),
        "place_cup" => Ok(Box::new(place_cup::PlaceCup)),
        "lift_tray" => Ok(Box::new(lift_tray::LiftTray)),
        "open_microwave" => Ok(Box::new(open_microwave::OpenMicrowave)),
        "stack_wine" => Ok(Box::new(stack_wine::StackWine)),
        "wipe_desk" => Ok(Box::new(wipe_desk::WipeDesk)),
        "sweep_dust" => Ok(Box::new(sweep_dust::SweepDust)),
        "store_bottle" => Ok(Box::new(store_bottle::StoreBottle)),
        _ => Err(SimError::UnknownTask {
            name: name.to_string(),
            known: task_names().iter().map(|s| s.to_string()).collect(),
        }),
    }
}
