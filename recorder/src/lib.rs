//! `dynamac-recorder`: demonstrations on disk.
//!
//! * [`msg`] — the ROS 2 messages an episode holds, CDR encode/decode, schema texts.
//! * [`calibration`] — where each arm's base stands in the world (franka_ros2 publishes
//!   end-effector poses in the base frame): calibration files, `/tf_static`, resolution.
//! * [`topics`] — which topic carries which arm's pose, gripper and which object; presets.
//! * [`writer`] — one rosbag2-layout MCAP file per episode, crash-tolerant while recording.
//! * [`reader`] — episode MCAP → [`dynamac_core::Demonstration`], recovering damaged files.
//! * [`dataset`] — the dataset folder (`dataset.toml`, `episodes/`, `annotations.toml`).
//! * [`recover`] — rewrite a crashed `.mcap.partial` into a valid `.mcap`.
//! * [`import`] — demonstrations from rosbag2 MCAP bags recorded by other tools.
//! * [`markers`] — episode start/end markers (`/dynamac/episode`), a foot pedal as messages.
//! * `live` (feature `ros2`) — record episodes from live ROS 2 topics over DDS, with health.
//!
//! Libraries never print: progress and warnings go through `tracing`.
#![warn(missing_docs)]

pub mod calibration;
pub mod dataset;
pub mod error;
pub mod import;
#[cfg(feature = "ros2")]
pub mod live;
pub mod markers;
pub mod msg;
mod predecode;
pub mod reader;
pub mod recover;
mod rosbag2;
mod scan;
pub mod topics;
pub mod writer;

pub use calibration::{BasePose, Bases, CalibrationFile};
pub use dataset::{DatasetConfig, DatasetDir, EpisodeEntry, ResampledEpisode};
pub use error::{RecorderError, Result};
pub use import::import_bag;
pub use markers::{EPISODE_TOPIC, EpisodeMarker, MarkerEvent, TASK_TOPIC, TaskAnnouncement};
pub use reader::{
    CameraFrame, CameraImage, Episode, JointTrack, NO_GRIPPER_OPENING, ReadReport, read_episode,
    read_episode_with, read_episode_with_cameras, read_episode_with_joints, read_joint_states,
};
pub use recover::{RecoveryReport, recover};
pub use topics::{
    ArmTopics, CameraKind, CameraTopic, CommandTopics, GROUND_TRUTH_TOPIC, ObjectSource, Part,
    Preset, TopicMap,
};
pub use writer::{
    EpisodeMeta, EpisodeWriter, write_demonstration, write_demonstration_with_cameras,
};

/// Version string written into every episode.
pub const RECORDER_VERSION: &str = concat!("dynamac-recorder ", env!("CARGO_PKG_VERSION"));
