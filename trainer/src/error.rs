//! Errors of training, the model file and the policy runtime.

use dynamac_core::GeometryError;
use thiserror::Error;

/// What went wrong while training or running a policy.
#[derive(Debug, Error)]
pub enum TrainError {
    /// The demonstrations themselves are unusable.
    #[error("demonstrations: {0}")]
    Data(String),
    /// Too few demonstrations to estimate a covariance.
    #[error("need at least {needed} demonstrations, got {got}")]
    TooFewDemos { needed: usize, got: usize },
    /// Demos disagree on their skill structure.
    #[error("segmentation: {0}")]
    Segmentation(String),
    /// Numeric failure in geometry.
    #[error("geometry: {0}")]
    Geometry(#[from] GeometryError),
    /// An override names an arm, skill or frame the data does not have.
    #[error("annotation override: {0}")]
    Override(String),
}

/// What is wrong with a model file; the message names the field.
#[derive(Debug, Error)]
pub enum ModelError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// Not JSON, or not of the expected shape.
    #[error("{path}: not a DynaMAC model file: {source}")]
    Parse {
        path: String,
        source: serde_json::Error,
    },
    /// Wrong `format` tag.
    #[error("{path}: field `format` is {found:?}, expected \"dynamac-model\"")]
    Format { path: String, found: String },
    /// A version this build cannot read.
    #[error("{path}: field `version` is {found}, this build reads version {supported}")]
    Version {
        path: String,
        found: u32,
        supported: u32,
    },
    /// A field with an invalid value.
    #[error("{path}: field `{field}`: {problem}")]
    Invalid {
        path: String,
        field: String,
        problem: String,
    },
}

/// What went wrong in a policy step.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PolicyError {
    /// The observation lacks a frame the policy needs.
    #[error("observation has no pose for frame `{frame}` (needed by arm `{arm}`, skill {skill})")]
    MissingFrame {
        arm: String,
        frame: String,
        skill: usize,
    },
    /// The observation lacks an end-effector pose.
    #[error("observation has no end-effector pose for arm `{0}`")]
    MissingArm(String),
    /// An observed pose is not finite.
    #[error("observation: pose of `{0}` is not finite or not unit")]
    BadPose(String),
    /// `step` before `reset`.
    #[error("policy stepped before reset")]
    NotReset,
    /// Fusion failed numerically.
    #[error("fusion failed for arm `{arm}`: {problem}")]
    Fusion { arm: String, problem: String },
}
