//! The one error type of the workflows: which step failed, on which file, and why.

use std::path::PathBuf;

use thiserror::Error;

/// What went wrong in a workflow.
#[derive(Debug, Error)]
pub enum Error {
    /// Reading or writing a dataset, an episode or a recording.
    #[error(transparent)]
    Recorder(#[from] dynamac_recorder::RecorderError),
    /// Training failed.
    #[error("training {task}: {source}")]
    Train {
        /// The task being trained.
        task: String,
        /// Why.
        #[source]
        source: dynamac_trainer::TrainError,
    },
    /// A model file is unusable.
    #[error(transparent)]
    Model(#[from] dynamac_trainer::ModelError),
    /// A training report that cannot be read (an older version: train again).
    #[error(transparent)]
    Report(#[from] dynamac_trainer::ReportError),
    /// A trained model cannot run (the policy runtime refused it).
    #[error("building the policy runtime: {0}")]
    Policy(#[from] dynamac_trainer::PolicyError),
    /// The simulator refused (unknown task, infeasible scene, expert failure, cancel).
    #[error(transparent)]
    Sim(#[from] dynamac_sim::SimError),
    /// A file could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A TOML file does not hold what it should.
    #[error("{path}: {what}: {source}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// What the file should hold.
        what: &'static str,
        /// What the parser reported (boxed: it is large, and errors travel by value).
        #[source]
        source: Box<toml::de::Error>,
    },
    /// A value could not be written as TOML or JSON.
    #[error("{path}: writing {what}: {problem}")]
    Serialise {
        /// The file.
        path: PathBuf,
        /// What was being written.
        what: &'static str,
        /// The serialiser's message.
        problem: String,
    },
    /// The request itself is invalid (named field, what is wrong).
    #[error("{field}: {problem}")]
    Invalid {
        /// The parameter.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// `annotations.toml` does not fit the dataset (file, line and name in the message).
    #[error(transparent)]
    Annotation(Box<dynamac_annotator::annotations::AnnotationError>),
    /// A rerun recording could not be written.
    #[cfg(feature = "rerun")]
    #[error(transparent)]
    Recording(Box<dynamac_annotator::recording::RecordingError>),
    /// A review figure could not be written.
    #[error(transparent)]
    Figure(Box<dynamac_annotator::figures::FigureError>),
    /// Required topics stayed silent.
    #[error("required topics silent for {waited_s:.0} s: {}", topics.join(", "))]
    SilentTopics {
        /// How long the session waited.
        waited_s: f64,
        /// The silent topics.
        topics: Vec<String>,
    },
    /// An export that cannot be written as asked (nothing was written).
    #[error("{path}: {problem}")]
    Export {
        /// The dataset, episode or output concerned.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The caller cancelled.
    #[error("cancelled")]
    Cancelled,
}

/// `Result` with the workflows' [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An I/O error on `path`.
    pub(crate) fn io(
        path: impl Into<PathBuf>,
        action: &'static str,
        source: std::io::Error,
    ) -> Self {
        Error::Io {
            path: path.into(),
            action,
            source,
        }
    }
}
