//! Errors of training, the model file and the policy runtime.

use dynamac_core::GeometryError;
use thiserror::Error;

/// What went wrong while training.
///
/// Each variant names the arm, skill or frame it is about, so a front end can point at the
/// place in the data (or in `annotations.toml`) to fix.
#[derive(Debug, Error)]
pub enum TrainError {
    /// Too few demonstrations to estimate a covariance.
    #[error("need at least {needed} demonstrations, got {got}")]
    TooFewDemos {
        /// The configured minimum (at least 2).
        needed: usize,
        /// Demonstrations in the dataset.
        got: usize,
    },
    /// The demonstrations could not be resampled to the control rate.
    #[error("resampling the demonstrations to {rate_hz} Hz: {source}")]
    Resample {
        /// The control rate asked for.
        rate_hz: f64,
        /// Why resampling failed.
        #[source]
        source: GeometryError,
    },
    /// Demos disagree on their skill structure.
    #[error("segmentation of arm `{arm}`: {problem}{}", odd_demos(.odd, .names))]
    Segmentation {
        /// The arm being segmented.
        arm: String,
        /// What disagrees, and what to do about it.
        problem: String,
        /// The demos that disagree with most of the others (indices in dataset order), so a
        /// person knows which episodes to re-record or annotate.
        odd: Vec<usize>,
        /// The demos' names (their episode files) when known, else empty (`demo n`).
        names: Vec<String>,
    },
    /// Numeric failure in geometry.
    #[error("geometry: {0}")]
    Geometry(#[from] GeometryError),
    /// A stream of one frame could not be fitted.
    #[error("arm `{arm}` skill {skill}: fitting the stream of frame `{frame}`: {source}")]
    Stream {
        /// The arm.
        arm: String,
        /// The skill.
        skill: usize,
        /// The candidate frame.
        frame: String,
        /// What the base policy reported.
        #[source]
        source: Box<TrainError>,
    },
    /// Every candidate frame of a skill is linked to the end-effector.
    #[error(
        "arm `{arm}` skill {skill}: every candidate frame is linked; nothing to drive the skill"
    )]
    NothingToFollow {
        /// The arm.
        arm: String,
        /// The skill.
        skill: usize,
    },
    /// A human override the data contradicts.
    #[error("annotation override: {0}")]
    Override(#[from] OverrideError),
    /// The caller cancelled training.
    #[error("training cancelled")]
    Cancelled,
    /// A Gaussian mixture (TAPAS-GMM) could not be fitted or evaluated.
    #[error("Gaussian mixture: {0}")]
    Gmm(String),
    /// The assembled model fails the validation `Model::load` applies, so it would be saved
    /// and then refused. A bug in training, never in the data: reported, not saved.
    #[error("the trained model would not load: {source}")]
    InvalidModel {
        /// What the model file's validation reported.
        #[source]
        source: Box<ModelError>,
    },
}

/// What is wrong with a training report (`docs/report-format.md`).
#[derive(Debug, Error)]
pub enum ReportError {
    /// Not JSON, or not of the expected shape.
    #[error("{origin}: not a DynaMAC training report: {problem}")]
    Parse {
        /// Where the text came from.
        origin: String,
        /// What serde reported.
        problem: String,
    },
    /// Wrong `format` tag.
    #[error("{origin}: field `format` is {found:?}, expected \"dynamac-report\"")]
    Format {
        /// Where the text came from.
        origin: String,
        /// The tag found.
        found: String,
    },
    /// A version this build does not read (version 1 has no `version` field).
    #[error(
        "{origin}: training report version {found}, this build reads version {reads}: train again to see its decisions"
    )]
    Version {
        /// Where the text came from.
        origin: String,
        /// The version in the report.
        found: u32,
        /// The version this build reads.
        reads: u32,
    },
}

/// `; odd: 0005.mcap, 0007.mcap` for [`TrainError::Segmentation`] (nothing without odd demos).
fn odd_demos(odd: &[usize], names: &[String]) -> String {
    if odd.is_empty() {
        return String::new();
    }
    let named: Vec<String> = odd
        .iter()
        .map(|n| {
            names
                .get(*n)
                .cloned()
                .unwrap_or_else(|| format!("demo {n}"))
        })
        .collect();
    format!("; odd: {}", named.join(", "))
}

impl TrainError {
    /// The same error, naming demos by `names` (their episode files) where it names demos.
    pub fn with_demo_names(self, names: &[String]) -> TrainError {
        match self {
            TrainError::Segmentation {
                arm, problem, odd, ..
            } => TrainError::Segmentation {
                arm,
                problem,
                odd,
                names: names.to_vec(),
            },
            other => other,
        }
    }
}

/// An override (`annotations.toml`) that names something the data does not have, or asks
/// for something impossible.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OverrideError {
    /// The dataset has no arm of that name.
    #[error("names arm `{arm}`, the dataset has {known:?}")]
    UnknownArm {
        /// The name in the override.
        arm: String,
        /// The dataset's arms.
        known: Vec<String>,
    },
    /// The arm has fewer skills.
    #[error("arm `{arm}` has {skills} skills, the override names skill {skill}")]
    UnknownSkill {
        /// The arm.
        arm: String,
        /// The skill index in the override.
        skill: usize,
        /// How many skills the arm has.
        skills: usize,
    },
    /// The skill has no candidate frame of that name.
    #[error("arm `{arm}` skill {skill} has no frame `{frame}` (has {known:?})")]
    UnknownFrame {
        /// The arm.
        arm: String,
        /// The skill.
        skill: usize,
        /// The name in the override.
        frame: String,
        /// The skill's candidate frames.
        known: Vec<String>,
    },
    /// A frame is pinned (selected) while it is linked.
    #[error(
        "arm `{arm}` skill {skill}: frame `{frame}` is pinned but linked; suppress the link too"
    )]
    PinnedButLinked {
        /// The arm.
        arm: String,
        /// The skill.
        skill: usize,
        /// The frame.
        frame: String,
    },
    /// Human boundaries that cannot be skill boundaries.
    #[error("arm `{arm}`: {problem}")]
    Boundaries {
        /// The arm.
        arm: String,
        /// What is wrong with them.
        problem: String,
    },
}

/// What is wrong with a model file; the message names the field.
#[derive(Debug, Error)]
pub enum ModelError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not JSON, or not of the expected shape.
    #[error("{path}: not a DynaMAC model file: {source}")]
    Parse {
        /// The file.
        path: String,
        /// What serde reported.
        source: serde_json::Error,
    },
    /// Wrong `format` tag.
    #[error("{path}: field `format` is {found:?}, expected \"dynamac-model\"")]
    Format {
        /// The file.
        path: String,
        /// The tag found.
        found: String,
    },
    /// A version this build cannot read.
    #[error("{path}: field `version` is {found}, this build reads version {supported}")]
    Version {
        /// The file.
        path: String,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// A field with an invalid value.
    #[error("{path}: field `{field}`: {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// The field, as a JSON path.
        field: String,
        /// What is wrong with its value.
        problem: String,
    },
}

/// What went wrong in a policy step.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PolicyError {
    /// The observation lacks a frame the policy needs.
    #[error("observation has no pose for frame `{frame}` (needed by arm `{arm}`, skill {skill})")]
    MissingFrame {
        /// The arm whose skill needs it.
        arm: String,
        /// The frame.
        frame: String,
        /// The skill.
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
    Fusion {
        /// The arm.
        arm: String,
        /// What failed.
        problem: String,
    },
}
