//! Typed errors of the simulator.
//!
//! Evaluation itself never fails (a broken episode is a failed episode with a reason), so
//! these only surface where a caller asked for something that cannot be done: an unknown
//! task, a scene that cannot be sampled, an expert that did not finish its own task, or a
//! cancelled evaluation.

use thiserror::Error;

/// What went wrong in the simulator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A task name that is not registered.
    #[error("unknown task `{name}`; known tasks: {}", known.join(", "))]
    UnknownTask {
        /// The requested name.
        name: String,
        /// The registered names.
        known: Vec<String>,
    },
    /// A condition name that does not exist.
    #[error("unknown condition `{name}`; known conditions: static, smooth, teleport, perturb_arm")]
    UnknownCondition {
        /// The requested name.
        name: String,
    },
    /// The sample-then-verify loop found no feasible scene.
    #[error("task {task}: no feasible configuration after {tries} samples")]
    Infeasible {
        /// Task name.
        task: String,
        /// Samples drawn.
        tries: usize,
    },
    /// The scripted expert did not solve its task in a static scene (a bug in the task).
    #[error("task {task}: expert failed for seed {seed}: {reason}")]
    ExpertFailed {
        /// Task name.
        task: String,
        /// Demo seed.
        seed: u64,
        /// Why.
        reason: String,
    },
    /// Options out of their valid range.
    #[error("invalid options: {what}")]
    InvalidOptions {
        /// Description.
        what: String,
    },
    /// A world that was built inconsistently (unknown object or arm name).
    #[error("world: {what}")]
    World {
        /// Description.
        what: String,
    },
    /// The caller cancelled an evaluation.
    #[error("evaluation cancelled")]
    Cancelled,
    /// The recorded demonstration failed core's validation.
    #[error("recorded demonstration is invalid: {0}")]
    Demonstration(#[from] dynamac_core::GeometryError),
}
