//! One rosbag2-layout MCAP file per episode.
//!
//! Layout: profile `ros2`, one `ros2msg` schema per message type with the full definition
//! text, one `cdr` channel per topic of the [`TopicMap`] (with `offered_qos_profiles` metadata
//! as rosbag2 writes it), zstd chunks, `log_time` = receive time and `publish_time` = the
//! header stamp.
//!
//! Crash tolerance: the file is written as `NNNN.mcap.partial` and renamed to `NNNN.mcap` only
//! by [`EpisodeWriter::finish`]; a chunk is closed and flushed to the OS at least every
//! [`CHUNK_INTERVAL_NS`] of log time, so a crash loses at most that much. The
//! `dynamac_episode` metadata record (task, operator, topic map...) is written right at the
//! start, so even a crashed file says what it is; `finish` writes it again with the stop
//! time and `status = complete`, and readers take the last one.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use dynamac_core::{Demonstration, GroundTruth, Pose};
use mcap::records::{MessageHeader, Metadata};
use serde::{Deserialize, Serialize};

use crate::error::{RecorderError, Result};
use crate::msg::{
    Header, JointState, MESSAGE_ENCODING, MsgType, PoseStamped, RosMessage, RosPose,
    SCHEMA_ENCODING, TfMessage,
};
use crate::rosbag2::{self, BagSummary, TopicSummary};
use crate::topics::{ObjectSource, TopicMap};

/// Longest stretch of log time one chunk may cover: what a crash can lose at most.
pub const CHUNK_INTERVAL_NS: u64 = 250_000_000;
/// Uncompressed size at which a chunk is closed early (a camera topic would fill 250 ms fast).
pub const CHUNK_SIZE_BYTES: u64 = 1024 * 1024;
/// Name of our MCAP metadata record.
pub const EPISODE_METADATA: &str = "dynamac_episode";
/// Name of the MCAP metadata record with a simulator's ground truth (key `json`): what the
/// simulator knows of the episode (grasps, skill changes), for scoring reviews. Readers that do
/// not know it skip it, as every MCAP reader skips metadata it does not use.
pub const GROUND_TRUTH_METADATA: &str = "dynamac_ground_truth";
/// Name of rosbag2's MCAP metadata record.
pub const ROSBAG2_METADATA: &str = "rosbag2";
/// Suffix of an episode still being written (or crashed while being written).
pub const PARTIAL_SUFFIX: &str = ".partial";

/// What an episode is, beyond its messages.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMeta {
    /// Task name (as in `dataset.toml`).
    pub task: String,
    /// Who demonstrated.
    #[serde(default)]
    pub operator: String,
    /// Free text.
    #[serde(default)]
    pub notes: String,
    /// Arm names.
    pub arms: Vec<String>,
    /// Frame (object) names.
    pub frames: Vec<String>,
    /// Wall-clock start, ns since the Unix epoch.
    pub start_wall_time_ns: i64,
    /// Wall-clock stop, ns since the Unix epoch; `None` while recording or after a crash.
    #[serde(default)]
    pub stop_wall_time_ns: Option<i64>,
    /// Version of the recorder that wrote the file.
    pub recorder_version: String,
    /// Header stamp (ns) that demonstration time 0 corresponds to; when absent, readers use
    /// the earliest stamp of the episode.
    #[serde(default)]
    pub time_origin_ns: Option<i64>,
}

/// Nanoseconds since the Unix epoch now.
pub fn wall_now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

impl EpisodeMeta {
    /// Metadata for a new episode of `task` with the arms and frames of `topics`, started now.
    pub fn new(task: &str, topics: &TopicMap) -> Self {
        Self {
            task: task.to_string(),
            operator: String::new(),
            notes: String::new(),
            arms: topics.arm_names(),
            frames: topics.frame_names(),
            start_wall_time_ns: wall_now_ns(),
            stop_wall_time_ns: None,
            recorder_version: crate::RECORDER_VERSION.to_string(),
            time_origin_ns: None,
        }
    }

    /// The MCAP metadata map: one readable key per field, lists and the topic map as JSON.
    pub(crate) fn to_record(&self, topics: &TopicMap, status: &str) -> BTreeMap<String, String> {
        let json = |v: &dyn erased::Json| v.to_json();
        let mut m = BTreeMap::new();
        m.insert("task".into(), self.task.clone());
        m.insert("operator".into(), self.operator.clone());
        m.insert("notes".into(), self.notes.clone());
        m.insert("arms".into(), json(&self.arms));
        m.insert("frames".into(), json(&self.frames));
        m.insert(
            "start_wall_time_ns".into(),
            self.start_wall_time_ns.to_string(),
        );
        if let Some(s) = self.stop_wall_time_ns {
            m.insert("stop_wall_time_ns".into(), s.to_string());
        }
        if let Some(o) = self.time_origin_ns {
            m.insert("time_origin_ns".into(), o.to_string());
        }
        m.insert("recorder_version".into(), self.recorder_version.clone());
        m.insert("status".into(), status.to_string());
        m.insert("topic_map".into(), json(topics));
        m
    }

    /// Parses [`Self::to_record`]'s map; returns the meta, the embedded topic map and status.
    pub(crate) fn from_record(
        path: &Path,
        m: &BTreeMap<String, String>,
    ) -> Result<(Self, TopicMap, String)> {
        let bad = |problem: String| RecorderError::Metadata {
            path: path.to_path_buf(),
            problem,
        };
        let get = |k: &str| {
            m.get(k)
                .cloned()
                .ok_or_else(|| bad(format!("key {k} missing")))
        };
        let int = |k: &str| -> Result<Option<i64>> {
            m.get(k)
                .map(|v| {
                    v.parse::<i64>()
                        .map_err(|e| bad(format!("{k} = {v:?}: {e}")))
                })
                .transpose()
        };
        let list = |k: &str| -> Result<Vec<String>> {
            serde_json::from_str(&get(k)?).map_err(|e| bad(format!("{k}: {e}")))
        };
        let topics: TopicMap =
            serde_json::from_str(&get("topic_map")?).map_err(|e| bad(format!("topic_map: {e}")))?;
        topics.validate().map_err(|e| bad(e.to_string()))?;
        let meta = EpisodeMeta {
            task: get("task")?,
            operator: m.get("operator").cloned().unwrap_or_default(),
            notes: m.get("notes").cloned().unwrap_or_default(),
            arms: list("arms")?,
            frames: list("frames")?,
            start_wall_time_ns: int("start_wall_time_ns")?
                .ok_or_else(|| bad("start_wall_time_ns missing".into()))?,
            stop_wall_time_ns: int("stop_wall_time_ns")?,
            recorder_version: m.get("recorder_version").cloned().unwrap_or_default(),
            time_origin_ns: int("time_origin_ns")?,
        };
        Ok((meta, topics, m.get("status").cloned().unwrap_or_default()))
    }
}

mod erased {
    /// JSON of metadata values; serialising strings and plain structs cannot fail.
    pub trait Json {
        fn to_json(&self) -> String;
    }
    impl<T: serde::Serialize> Json for T {
        fn to_json(&self) -> String {
            serde_json::to_string(self).unwrap_or_default()
        }
    }
}

/// The path a finished episode is renamed from while recording.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(PARTIAL_SUFFIX);
    PathBuf::from(s)
}

#[derive(Debug)]
struct ChannelState {
    id: u16,
    msg_type: MsgType,
    sequence: u32,
    count: u64,
}

/// Writes one episode; see the module docs for the layout and crash behaviour.
pub struct EpisodeWriter {
    final_path: PathBuf,
    partial: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<String, ChannelState>,
    meta: EpisodeMeta,
    topics: TopicMap,
    chunk_start_log: Option<u64>,
    log_bounds: Option<(u64, u64)>,
}

impl std::fmt::Debug for EpisodeWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EpisodeWriter")
            .field("path", &self.partial)
            .field("channels", &self.channels)
            .field("log_bounds", &self.log_bounds)
            .finish_non_exhaustive()
    }
}

fn stamp_u64(ns: i64) -> u64 {
    u64::try_from(ns).unwrap_or(0)
}

impl EpisodeWriter {
    /// Starts `path.partial` (`path` is the final `NNNN.mcap`); refuses to overwrite either.
    pub fn create(path: &Path, meta: &EpisodeMeta, topics: &TopicMap) -> Result<Self> {
        topics.validate()?;
        let partial = partial_path(path);
        if path.exists() {
            return Err(RecorderError::io(
                path,
                "creating episode",
                std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "episode file already exists",
                ),
            ));
        }
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&partial)
            .map_err(|e| RecorderError::io(&partial, "creating episode", e))?;
        // zstd squeezes poses to a third; raw camera frames it barely shrinks (sensor noise)
        // at a quarter of disk speed (docs/perf.md), so episodes with raw cameras use lz4,
        // several times faster at a similar ratio on pixels.
        let compression = if topics
            .cameras
            .values()
            .any(|c| c.msg_type() == MsgType::Image)
        {
            mcap::Compression::Lz4
        } else {
            mcap::Compression::Zstd
        };
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(crate::RECORDER_VERSION)
            .compression(Some(compression))
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE_BYTES));
        let m = |e| RecorderError::mcap(&partial, "writing header", e);
        let mut mcap = opts.create(BufWriter::new(file)).map_err(m)?;
        let mut schema_ids = BTreeMap::new();
        let mut channels = BTreeMap::new();
        let qos = rosbag2::default_offered_qos();
        for (topic, msg_type) in topics.channels() {
            let schema_id = match schema_ids.get(&msg_type) {
                Some(id) => *id,
                None => {
                    let id = mcap
                        .add_schema(
                            msg_type.name(),
                            SCHEMA_ENCODING,
                            msg_type.definition().as_bytes(),
                        )
                        .map_err(|e| RecorderError::mcap(&partial, "writing schema", e))?;
                    schema_ids.insert(msg_type, id);
                    id
                }
            };
            let md = BTreeMap::from([
                ("offered_qos_profiles".to_string(), qos.clone()),
                (
                    "topic_type_hash".to_string(),
                    msg_type.type_hash().to_string(),
                ),
            ]);
            let id = mcap
                .add_channel(schema_id, &topic, MESSAGE_ENCODING, &md)
                .map_err(|e| RecorderError::mcap(&partial, "writing channel", e))?;
            channels.insert(
                topic,
                ChannelState {
                    id,
                    msg_type,
                    sequence: 0,
                    count: 0,
                },
            );
        }
        let mut w = Self {
            final_path: path.to_path_buf(),
            partial,
            mcap,
            channels,
            meta: meta.clone(),
            topics: topics.clone(),
            chunk_start_log: None,
            log_bounds: None,
        };
        w.write_episode_record("recording")?;
        // Get header, schemas, channels and metadata onto the disk now.
        w.mcap
            .flush()
            .map_err(|e| RecorderError::mcap(&w.partial, "flushing", e))?;
        tracing::debug!(path = %w.partial.display(), "episode started");
        Ok(w)
    }

    /// Stores a simulator's ground truth in the episode (see [`GROUND_TRUTH_METADATA`]).
    pub fn write_ground_truth(&mut self, truth: &GroundTruth) -> Result<()> {
        let json = serde_json::to_string(truth).map_err(|e| RecorderError::Metadata {
            path: self.partial.clone(),
            problem: format!("ground truth not serialisable: {e}"),
        })?;
        let record = Metadata {
            name: GROUND_TRUTH_METADATA.into(),
            metadata: BTreeMap::from([("json".to_string(), json)]),
        };
        self.mcap
            .write_metadata(&record)
            .map_err(|e| RecorderError::mcap(&self.partial, "writing metadata", e))
    }

    fn write_episode_record(&mut self, status: &str) -> Result<()> {
        let record = Metadata {
            name: EPISODE_METADATA.into(),
            metadata: self.meta.to_record(&self.topics, status),
        };
        self.mcap
            .write_metadata(&record)
            .map_err(|e| RecorderError::mcap(&self.partial, "writing metadata", e))
    }

    /// The file being written (`….mcap.partial`).
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.channels.values().map(|c| c.count).sum()
    }

    fn channel(&mut self, topic: &str, want: MsgType) -> Result<(u16, u32)> {
        let path = &self.partial;
        let c = self
            .channels
            .get_mut(topic)
            .ok_or_else(|| RecorderError::UnknownTopic {
                path: path.clone(),
                topic: topic.to_string(),
                problem: "not in the episode's topic map".into(),
            })?;
        if c.msg_type != want {
            return Err(RecorderError::UnknownTopic {
                path: path.clone(),
                topic: topic.to_string(),
                problem: format!("topic has type {}, not {}", c.msg_type.name(), want.name()),
            });
        }
        let seq = c.sequence;
        c.sequence = c.sequence.wrapping_add(1);
        c.count += 1;
        Ok((c.id, seq))
    }

    /// Writes any supported message; `log_time_ns` is the receive time, `publish_time_ns`
    /// the header stamp.
    pub fn write_message<M: RosMessage>(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &M,
    ) -> Result<()> {
        let want = MsgType::from_name(M::TYPE).ok_or_else(|| RecorderError::UnknownTopic {
            path: self.partial.clone(),
            topic: topic.to_string(),
            problem: format!("unsupported message type {}", M::TYPE),
        })?;
        let (channel_id, sequence) = self.channel(topic, want)?;
        // Close the chunk once it spans the interval, so a crash loses at most that much.
        match self.chunk_start_log {
            Some(start)
                if log_time_ns >= start.saturating_add(CHUNK_INTERVAL_NS)
                    || log_time_ns < start =>
            {
                self.mcap
                    .flush()
                    .map_err(|e| RecorderError::mcap(&self.partial, "closing chunk", e))?;
                self.chunk_start_log = Some(log_time_ns);
            }
            None => self.chunk_start_log = Some(log_time_ns),
            _ => {}
        }
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.mcap
            .write_to_known_channel(&header, &msg.to_cdr())
            .map_err(|e| RecorderError::mcap(&self.partial, "writing message", e))?;
        self.log_bounds = Some(match self.log_bounds {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        Ok(())
    }

    /// A `PoseStamped` in the topic map's world frame.
    pub fn write_pose(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        stamp_ns: i64,
        pose: &Pose,
    ) -> Result<()> {
        let msg = PoseStamped {
            header: Header::new(stamp_ns, &self.topics.world_frame),
            pose: RosPose::from_pose(pose),
        };
        self.write_message(topic, log_time_ns, stamp_u64(stamp_ns), &msg)
    }

    /// A `JointState` with positions only.
    pub fn write_joint_state(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        stamp_ns: i64,
        names: &[String],
        positions: &[f64],
    ) -> Result<()> {
        let msg = JointState {
            header: Header::new(stamp_ns, ""),
            name: names.to_vec(),
            position: positions.to_vec(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        self.write_message(topic, log_time_ns, stamp_u64(stamp_ns), &msg)
    }

    /// A `TFMessage`; its publish time is the first transform's stamp (the log time if empty).
    pub fn write_tf(&mut self, topic: &str, log_time_ns: u64, msg: &TfMessage) -> Result<()> {
        let publish = msg
            .transforms
            .first()
            .map_or(log_time_ns, |t| stamp_u64(t.header.stamp.as_nanos()));
        self.write_message(topic, log_time_ns, publish, msg)
    }

    /// Closes the open chunk and hands it to the OS now. Live recorders call this from a
    /// timer so a quiet stretch (no new messages to trigger the interval check) is not held
    /// in memory either.
    pub fn flush(&mut self) -> Result<()> {
        self.chunk_start_log = None;
        self.mcap
            .flush()
            .map_err(|e| RecorderError::mcap(&self.partial, "closing chunk", e))
    }

    /// Writes the final metadata and summary, syncs and renames `….partial` to the final
    /// name; returns it.
    pub fn finish(mut self) -> Result<PathBuf> {
        if self.meta.stop_wall_time_ns.is_none() {
            self.meta.stop_wall_time_ns = Some(wall_now_ns());
        }
        self.write_episode_record("complete")?;
        let (start, end) = self.log_bounds.unwrap_or((0, 0));
        let file_name = self
            .final_path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let summary = BagSummary {
            file_name,
            start_ns: start,
            duration_ns: end - start,
            topics: self
                .channels
                .iter()
                .map(|(t, c)| TopicSummary::known(t, c.msg_type, c.count))
                .collect(),
            custom_data: BTreeMap::from([
                ("dynamac.task".to_string(), self.meta.task.clone()),
                ("dynamac.operator".to_string(), self.meta.operator.clone()),
                (
                    "dynamac.recorder_version".to_string(),
                    self.meta.recorder_version.clone(),
                ),
            ]),
        };
        let record = Metadata {
            name: ROSBAG2_METADATA.into(),
            metadata: BTreeMap::from([(
                "serialized_metadata".to_string(),
                rosbag2::serialized_metadata(&summary),
            )]),
        };
        let p = self.partial.clone();
        self.mcap
            .write_metadata(&record)
            .map_err(|e| RecorderError::mcap(&p, "writing metadata", e))?;
        self.mcap
            .finish()
            .map_err(|e| RecorderError::mcap(&p, "writing summary", e))?;
        let count = self.message_count();
        let file = self
            .mcap
            .into_inner()
            .into_inner()
            .map_err(|e| RecorderError::io(&p, "flushing", e.into_error()))?;
        file.sync_all()
            .map_err(|e| RecorderError::io(&p, "syncing", e))?;
        drop(file);
        // The rename and the folder synced: a finished episode survives a power cut.
        dynamac_core::atomic::rename_durable(&p, &self.final_path)
            .map_err(|e| RecorderError::io(&p, "renaming finished episode", e.into()))?;
        tracing::info!(path = %self.final_path.display(), messages = count, "episode finished");
        Ok(self.final_path.clone())
    }
}

/// Header stamp for demonstration time `t` seconds.
pub(crate) fn stamp_for(origin_ns: i64, t: f64) -> i64 {
    origin_ns.saturating_add((t * 1e9).round() as i64)
}

/// Writes a core [`Demonstration`] as an episode: each arm's end-effector poses as
/// `PoseStamped`, its gripper opening as a `JointState` of the arm's finger joints (each
/// carrying an equal share of the width), each frame as `PoseStamped` or as a `TFMessage`
/// transform, according to `topics`. Log time equals the stamp. Returns the final path.
///
/// Demonstration time 0 is stamped at `meta.time_origin_ns` (default: `meta`'s start wall
/// time), recorded in the metadata so readers give back the same times.
pub fn write_demonstration(
    path: &Path,
    demo: &Demonstration,
    topics: &TopicMap,
    meta: &EpisodeMeta,
) -> Result<PathBuf> {
    write_demonstration_with_cameras(path, demo, topics, meta, &[])
}

/// [`write_demonstration`] with camera frames: each `(camera, t, image)` is written on that
/// camera's topic of `topics` at demonstration time `t`, stamped like the poses.
pub fn write_demonstration_with_cameras(
    path: &Path,
    demo: &Demonstration,
    topics: &TopicMap,
    meta: &EpisodeMeta,
    frames: &[(String, f64, crate::msg::Image)],
) -> Result<PathBuf> {
    let invalid = |topic: &str, source| RecorderError::InvalidData {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        source,
    };
    demo.validate().map_err(|e| invalid("(demonstration)", e))?;
    for arm in demo.arms.keys() {
        if !topics.arms.contains_key(arm) {
            return Err(RecorderError::TopicMap(format!(
                "demonstration has arm {arm}, the topic map has {:?}",
                topics.arm_names()
            )));
        }
    }
    for f in demo.frames.keys() {
        if !topics.objects.contains_key(f) {
            return Err(RecorderError::TopicMap(format!(
                "demonstration has frame {f}, the topic map has {:?}",
                topics.frame_names()
            )));
        }
    }
    let mut meta = meta.clone();
    let origin = *meta.time_origin_ns.get_or_insert(meta.start_wall_time_ns);
    meta.arms = demo.arms.keys().cloned().collect();
    meta.frames = demo.frames.keys().cloned().collect();

    // Every message of the episode, ordered by time so chunks cover contiguous spans.
    enum Item<'a> {
        Pose(&'a str, Pose),
        Joints(&'a str, &'a [String], f64),
        Tf(&'a ObjectSource, &'a Pose),
        Image(&'a str, &'a crate::msg::Image),
    }
    let mut items: Vec<(i64, usize, Item<'_>)> = Vec::new();
    for (camera, t, image) in frames {
        let cam = topics.cameras.get(camera).ok_or_else(|| {
            RecorderError::TopicMap(format!(
                "a frame of camera {camera}, the topic map has cameras {:?}",
                topics.camera_names()
            ))
        })?;
        if cam.kind != crate::topics::CameraKind::Raw {
            return Err(RecorderError::TopicMap(format!(
                "camera {camera} carries compressed images; this writer takes raw frames"
            )));
        }
        items.push((
            stamp_for(origin, *t),
            items.len(),
            Item::Image(&cam.topic, image),
        ));
    }
    for (arm, track) in &demo.arms {
        let Some(t) = topics.arms.get(arm) else {
            continue;
        };
        // Written in the arm's base frame when the map has a base, as franka_ros2
        // publishes it, so reading the episode back gives the world poses again.
        let to_base = topics.base(arm).inverse();
        for (x, p) in track.ee.t.iter().zip(&track.ee.poses) {
            items.push((
                stamp_for(origin, *x),
                items.len(),
                Item::Pose(&t.ee_pose, to_base * p),
            ));
        }
        // An arm without a gripper topic has nothing to write: reading gives it the
        // constant track again (`reader::NO_GRIPPER_OPENING`).
        if let Some(g) = &t.gripper {
            for (x, v) in track.gripper.t.iter().zip(&track.gripper.v) {
                items.push((
                    stamp_for(origin, *x),
                    items.len(),
                    Item::Joints(g, &t.gripper_joints, *v),
                ));
            }
        }
    }
    for (name, track) in &demo.frames {
        let Some(src) = topics.objects.get(name) else {
            continue;
        };
        for (x, p) in track.t.iter().zip(&track.poses) {
            let item = match src {
                ObjectSource::Pose { topic } => Item::Pose(topic, *p),
                ObjectSource::Tf { .. } => Item::Tf(src, p),
            };
            items.push((stamp_for(origin, *x), items.len(), item));
        }
    }
    items.sort_by_key(|(s, i, _)| (*s, *i));

    let mut w = EpisodeWriter::create(path, &meta, topics)?;
    for (stamp, _, item) in &items {
        let log = stamp_u64(*stamp);
        match item {
            Item::Pose(topic, p) => w.write_pose(topic, log, *stamp, p)?,
            Item::Joints(topic, names, v) => {
                let share = *v / names.len() as f64;
                w.write_joint_state(topic, log, *stamp, names, &vec![share; names.len()])?
            }
            Item::Image(topic, image) => {
                let mut m = (*image).clone();
                m.header.stamp = Header::new(*stamp, "").stamp;
                w.write_message(topic, log, stamp_u64(*stamp), &m)?
            }
            Item::Tf(src, p) => {
                let ObjectSource::Tf {
                    topic,
                    child_frame,
                    parent_frame,
                } = src
                else {
                    continue;
                };
                let parent = parent_frame.as_deref().unwrap_or(&topics.world_frame);
                let msg = TfMessage {
                    transforms: vec![crate::msg::TransformStamped {
                        header: Header::new(*stamp, parent),
                        child_frame_id: child_frame.clone(),
                        transform: RosPose::from_pose(p),
                    }],
                };
                w.write_tf(topic, log, &msg)?
            }
        }
    }
    if let Some(truth) = &demo.ground_truth {
        w.write_ground_truth(truth)?;
    }
    if meta.stop_wall_time_ns.is_none() {
        let (_, hi) = demo.common_span();
        w.meta.stop_wall_time_ns = Some(stamp_for(meta.start_wall_time_ns, hi.max(0.0)));
    }
    w.finish()
}
