//! `dynamac-sim`: DynaBench for DynaMAC Studio.
//!
//! A kinematic bimanual world ([`world`]) with floating parallel-jaw grippers, rigid and
//! articulated objects and proximity grasps; tasks with sample-then-verify scene samplers,
//! scripted experts and success predicates ([`tasks`]); the DynaBench dynamics — smooth
//! moves and teleports of the scene to a second valid configuration, arm perturbations
//! ([`dynamics`]); expert demonstrations recorded as `dynamac_core::Demonstration`s
//! ([`record`]); and an evaluation harness over the [`Agent`] trait ([`eval`]).
//!
//! Everything is deterministic given a seed: each episode draws from its own
//! `ChaCha8Rng` seeded with a hash of the run seed and the episode index.
#![warn(missing_docs)]

pub mod agent;
pub mod contact;
pub mod dynamics;
pub mod episode;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod live;
pub mod record;
pub mod script;
pub mod tasks;
pub mod world;

pub use agent::{
    Agent, ArmCommand, Command, GRIPPER_CLOSE_THRESHOLD, GRIPPER_OPEN, NullAgent, Observation,
    ReplayAgent,
};
pub use dynamics::{Condition, DynamicsSpec, MoveKind, MoveSpec, PerturbSpec, Trigger};
pub use episode::EpisodeResult;
pub use error::SimError;
pub use eval::{
    ControlledEpisode, EvalSummary, ExpertAgent, SteppedEpisode, evaluate, evaluate_with, rollout,
    run_episode, wilson_interval,
};
pub use live::{Driver, LiveSim};
pub use record::{DemoOptions, demonstrate, demonstrate_with, demonstrations, demonstrations_with};
pub use tasks::{Config, Task, task, task_names};
pub use world::{CONTROL_DT, CONTROL_EVERY, DT, World};
