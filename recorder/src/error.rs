//! Typed errors of the recorder.
//!
//! Every error names the file it concerns and, where it applies, the topic and the byte
//! offset, because the person reading it is usually holding a dataset of dozens of episodes
//! and needs to know which one to look at (or discard).

use std::path::PathBuf;

use dynamac_core::GeometryError;
use thiserror::Error;

use crate::msg::CdrError;

/// What went wrong while recording, reading, importing or recovering episodes.
#[derive(Debug, Error)]
pub enum RecorderError {
    /// The operating system refused a file operation.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        #[source]
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{path}: not an MCAP file (missing magic bytes at offset 0)")]
    NotMcap {
        /// The file or folder.
        path: PathBuf,
    },
    /// The MCAP layer failed (writing, or a record that does not parse).
    #[error("{path}: MCAP {action}: {source}")]
    Mcap {
        /// The file or folder.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        #[source]
        /// The underlying error.
        source: mcap::McapError,
    },
    /// A message body that is not valid CDR for its declared type.
    #[error("{path}: topic {topic}: message {index} (log time {log_time_ns} ns): {source}")]
    Cdr {
        /// The file or folder.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Index of the offending sample or message.
        index: usize,
        /// The message's MCAP log time, ns.
        log_time_ns: u64,
        #[source]
        /// The underlying error.
        source: CdrError,
    },
    /// A topic the topic map needs was recorded with a type we do not expect.
    #[error("{path}: topic {topic} has type {found}, expected {expected}")]
    WrongTopicType {
        /// The file or folder.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What was found.
        found: String,
        /// What was expected.
        expected: String,
    },
    /// A topic the topic map needs has a message encoding other than CDR.
    #[error("{path}: topic {topic} has message encoding {found:?}, expected \"cdr\"")]
    WrongEncoding {
        /// The file or folder.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What was found.
        found: String,
    },
    /// A topic the topic map needs is absent from the file, or has no usable messages.
    #[error("{path}: {role}: topic {topic} {problem}")]
    MissingTopic {
        /// The file or folder.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The role in the topic map.
        role: String,
        /// What is wrong.
        problem: String,
    },
    /// Message contents that decode but make no sense as a demonstration (NaN, non-unit
    /// quaternion, no samples, ...).
    #[error("{path}: topic {topic}: {source}")]
    InvalidData {
        /// The file or folder.
        path: PathBuf,
        /// The topic.
        topic: String,
        #[source]
        /// The underlying error.
        source: GeometryError,
    },
    /// The writer was asked to write a topic the episode's topic map does not declare, or with
    /// the wrong message type.
    #[error("{path}: cannot write topic {topic}: {problem}")]
    UnknownTopic {
        /// The file or folder.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What is wrong.
        problem: String,
    },
    /// A TOML file that does not parse or does not describe what it should.
    #[error("{path}: {problem}")]
    Config {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A topic map or preset that is inconsistent in itself.
    #[error("topic map: {0}")]
    TopicMap(String),
    /// An episode whose setup differs from its dataset's.
    #[error("{path}: recording setup differs from the dataset's: {differences}")]
    SetupMismatch {
        /// The file or folder.
        path: PathBuf,
        /// Every difference, named.
        differences: String,
    },
    /// Episode metadata that is missing or malformed.
    #[error("{path}: episode metadata: {problem}")]
    Metadata {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The DDS layer refused something (creating the participant, a topic, a subscription,
    /// a publisher, or publishing).
    #[error("DDS: {action}{}: {problem}", topic.as_ref().map(|t| format!(" (topic {t})")).unwrap_or_default())]
    Dds {
        /// What was being done.
        action: &'static str,
        /// The topic.
        topic: Option<String>,
        /// What is wrong.
        problem: String,
    },
    /// A live-recording call that does not fit the recorder's state (stop without an episode,
    /// start while one is running, a writer thread that died).
    #[error("live recorder: {0}")]
    Live(String),
    /// An episode in which topics the topic map needs never arrived.
    #[error("{path}: required topics silent during the episode: {}", topics.join(", "))]
    SilentTopics {
        /// The file or folder.
        path: PathBuf,
        /// The topics.
        topics: Vec<String>,
    },
    /// An arm's poses arrive in a frame no calibration places in the world.
    #[error("calibration: {problem}")]
    Calibration {
        /// The arm.
        arm: String,
        /// What is missing and how to give it.
        problem: String,
    },
    /// An episode cut by markers whose required topics began only after its start marker
    /// (they were still being discovered): its beginning is missing.
    #[error("{path}: topics began {late_s:.2} s or more after the start marker (still being discovered), so the episode lacks its beginning: {}", topics.join(", "))]
    LateTopics {
        /// Where the file is now (`discarded/`).
        path: PathBuf,
        /// The topics.
        topics: Vec<String>,
        /// How late the latest of them began, seconds.
        late_s: f64,
    },
    /// Nothing could be salvaged from a damaged file.
    #[error("{path}: nothing recoverable: {problem}")]
    Unrecoverable {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = RecorderError> = std::result::Result<T, E>;

impl RecorderError {
    pub(crate) fn io(
        path: impl Into<PathBuf>,
        action: &'static str,
        source: std::io::Error,
    ) -> Self {
        Self::Io {
            path: path.into(),
            action,
            source,
        }
    }

    pub(crate) fn mcap(
        path: impl Into<PathBuf>,
        action: &'static str,
        source: mcap::McapError,
    ) -> Self {
        Self::Mcap {
            path: path.into(),
            action,
            source,
        }
    }
}
