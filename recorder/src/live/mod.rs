//! Live recording from ROS 2 (feature `ros2`).
//!
//! ```text
//!  DDS (RustDDS threads) ─► receive thread ──try_send──► bounded queue ─► writer thread ─► EpisodeWriter
//!                            (health stats)   (full: count a drop, warn)    (flush every 250 ms)
//! ```
//!
//! The receive thread never blocks on the disk: when the queue is full the message is
//! counted as dropped (per topic, visible in [`Health`]) and a warning is logged at most once a
//! second. Blocking there would let the DDS reader caches overflow instead, losing samples
//! silently and for every topic at once. Commands (start, stop) travel through the same
//! queue as the samples, so a stop is written after every sample that was queued before it.
//!
//! Each message keeps its receive time as MCAP `log_time` and its header stamp as
//! `publish_time`, as rosbag2 does.

pub mod dds;
pub mod event_loop;
mod health;
mod poses;

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TrySendError, bounded};
use ros2_client::dds::rustdds::mio1::{Events, Poll, Token};

use crate::calibration::{BasePose, Bases, TF_STATIC_TOPIC};
use crate::dataset::{DatasetConfig, DatasetDir, EpisodeEntry};
use crate::error::{RecorderError, Result};
use crate::markers::{EPISODE_TOPIC, EpisodeMarker};
use crate::msg::MsgType;
use crate::topics::{Part, TopicMap};
use crate::writer::{EpisodeMeta, EpisodeWriter, wall_now_ns};

pub use dds::{DdsOptions, Payload, SubQos, TopicPublisher, TopicSubscriber};
/// ros2-client, for the workflows' action clients (one copy of the DDS stack).
pub use ros2_client;

/// The topic a simulator publishes its time on (`rosgraph_msgs/msg/Clock`).
pub const CLOCK_TOPIC: &str = "/clock";
pub use health::{Health, TopicHealth};
pub use poses::{LivePoses, live_poses};

/// How the live recorder runs.
#[derive(Debug, Clone)]
pub struct LiveConfig {
    /// DDS domain and interfaces.
    pub dds: DdsOptions,
    /// Messages the queue between the receive and the writer thread holds; 65 536 is about
    /// 20 s of two 1 kHz arms with grippers and joint states, far more than a disk stall.
    pub queue_capacity: usize,
    /// How often the writer hands the open chunk to the OS even when messages are scarce.
    pub flush_interval: Duration,
    /// A required topic whose newest message is older than this is reported silent.
    pub silent_after: Duration,
    /// ROS node name.
    pub node_name: String,
    /// How long (wall time) samples are kept while nothing records, so an episode cut by
    /// markers can begin at a start marker's stamp that arrived late (while topics were
    /// still being discovered, or while the previous episode's tail was being written).
    /// Camera frames are not kept (megabytes each).
    pub preroll: Duration,
    /// Also follow `/clock` (`--use-sim-time`): [`LiveRecorder::sim_now`] is the newest
    /// simulated time, which `record --duration` counts in.
    pub use_sim_time: bool,
}

impl Default for LiveConfig {
    fn default() -> Self {
        Self {
            dds: DdsOptions::default(),
            queue_capacity: 65_536,
            flush_interval: Duration::from_millis(250),
            silent_after: Duration::from_secs(1),
            node_name: "dynamac_recorder".into(),
            preroll: Duration::from_secs(10),
            use_sim_time: false,
        }
    }
}

struct TopicStats {
    topic: String,
    msg_type: MsgType,
    roles: Vec<String>,
    parts: Vec<Part>,
    required: bool,
    received: u64,
    episode_messages: u64,
    drops: u64,
    episode_drops: u64,
    newest: Option<Instant>,
    /// Header stamp of the newest sample (ns), 0 for topics without headers.
    newest_stamp: i64,
    recent: VecDeque<Instant>,
    /// The newest sample, for a live view (not kept for camera frames: megabytes each).
    latest: Option<Payload>,
}

struct Shared {
    stats: Mutex<Vec<TopicStats>>,
    /// Recent samples (see [`LiveConfig::preroll`]). Also the lock under which the
    /// receive thread decides whether a sample goes to the writer, so an episode starting
    /// from the pre-roll gets every sample exactly once. Lock order: `stats`, then
    /// `preroll`; never `stats` while holding `preroll`.
    preroll: Mutex<VecDeque<(Instant, Sample)>>,
    /// Explicit bases and `/tf_static`, for resolving each arm's base.
    bases: Mutex<Bases>,
    /// Markers received and not yet taken.
    markers: Mutex<VecDeque<EpisodeMarker>>,
    /// Newest `/clock`, ns (with `use_sim_time`).
    clock: Mutex<Option<i64>>,
    recording: AtomicBool,
    stop: AtomicBool,
    bytes_written: AtomicU64,
    write_error: Mutex<Option<String>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic elsewhere must not take the health panel down with it.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[derive(Clone)]
struct Sample {
    topic: usize,
    log_ns: u64,
    payload: Payload,
}

/// Per required topic, seconds from the start marker to its first message.
type Lateness = Vec<(String, f64)>;

/// What the writer thread says when an episode stops.
struct StopReply {
    /// The finished file, its error, or `None` when writing had stopped early.
    result: Option<Result<PathBuf>>,
    /// Per topic the header stamp of its first message written (ns; `None`: none, or
    /// no header).
    first_stamps: Vec<Option<i64>>,
}

enum Cmd {
    /// Start writing; with a window start (ns), samples stamped before it are left out and
    /// every sample is held back briefly, so an [`Cmd::Until`] that arrives a moment
    /// after a sample stamped later still leaves that sample out.
    Start(Box<EpisodeWriter>, Option<i64>),
    /// Leave out samples stamped after this (ns): the episode's end marker.
    Until(i64),
    Stop(Sender<StopReply>),
    Shutdown,
}

/// Extra topics the receive thread reads and does not record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Extra {
    TfStatic,
    Markers,
    Clock,
}

enum Item {
    Sample(Sample),
    Cmd(Cmd),
}

struct Current {
    started: Instant,
    partial: PathBuf,
    /// The start marker's stamp, for an episode cut by markers.
    from_stamp: Option<i64>,
}

/// The result of [`LiveRecorder::stop_and_save`].
#[derive(Debug, Clone, PartialEq)]
pub struct SavedEpisode {
    /// The entry added to `dataset.toml`.
    pub entry: EpisodeEntry,
    /// The episode file.
    pub path: PathBuf,
    /// Health at the moment the episode stopped (per-topic episode counts and drops).
    pub health: Health,
}

/// Records episodes of a dataset from live ROS 2 topics; see the module docs.
///
/// The studio drives it with [`start_episode`](Self::start_episode),
/// [`stop_and_save`](Self::stop_and_save), [`discard`](Self::discard),
/// [`rerecord_last`](Self::rerecord_last) and polls [`health`](Self::health).
pub struct LiveRecorder {
    dataset: DatasetDir,
    setup: DatasetConfig,
    config: LiveConfig,
    shared: Arc<Shared>,
    queue: Sender<Item>,
    queue_view: Receiver<Item>,
    receive: Option<JoinHandle<()>>,
    writer: Option<JoinHandle<()>>,
    current: Option<Current>,
    last_saved: Option<String>,
}

impl std::fmt::Debug for LiveRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveRecorder")
            .field("dataset", &self.dataset.root())
            .field("recording", &self.current.as_ref().map(|c| &c.partial))
            .field("last_saved", &self.last_saved)
            .finish_non_exhaustive()
    }
}

/// How much later than its start marker a required topic's first message may be stamped
/// before the episode counts as lacking its beginning: a few periods of the slowest state
/// topic (franka_gripper's 15 Hz), well under the robot side's second of hold.
pub const LATE_START_S: f64 = 0.25;

/// A topic, its type, its roles, whether it is required, and what it carries.
type TableRow = (String, MsgType, Vec<String>, bool, Vec<Part>);

/// Topics of a map with their roles and whether they are required.
fn topic_table(topics: &TopicMap) -> Vec<TableRow> {
    let mut out: Vec<TableRow> = Vec::new();
    for (topic, role) in topics.roles() {
        let required = role.required;
        match out.iter_mut().find(|(t, ..)| *t == topic) {
            Some(e) => {
                e.2.push(role.what);
                e.3 |= required;
                e.4.push(role.part);
            }
            None => out.push((
                topic,
                role.msg_type,
                vec![role.what],
                required,
                vec![role.part],
            )),
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

impl LiveRecorder {
    /// Subscribes to every topic of the dataset's topic map and starts the receive and writer
    /// threads. Messages are counted in [`health`](Self::health) from now on; they are
    /// written only between [`start_episode`](Self::start_episode) and a stop.
    pub fn start(dataset: DatasetDir, config: LiveConfig) -> Result<Self> {
        let setup = dataset.config();
        let table = topic_table(&setup.topics);
        let ctx = dds::context(&config.dds)?;
        let mut node = dds::node(&ctx, &config.node_name)?;
        let poll = Poll::new().map_err(|e| dds::dds_err("creating the poll", None, e))?;
        let mut subs = Vec::new();
        for (i, (topic, t, ..)) in table.iter().enumerate() {
            let mut s = dds::TypedSubscription::new(&mut node, topic, *t)?;
            s.register(poll.registry(), Token(i))
                .map_err(|e| dds::dds_err("registering the subscription", Some(topic), e))?;
            subs.push(s);
        }
        let mut extra_list = vec![
            (
                Extra::TfStatic,
                TF_STATIC_TOPIC,
                MsgType::TfMessage,
                SubQos::Latched,
            ),
            (
                Extra::Markers,
                EPISODE_TOPIC,
                MsgType::String,
                SubQos::Reliable,
            ),
        ];
        if config.use_sim_time {
            extra_list.push((Extra::Clock, CLOCK_TOPIC, MsgType::Clock, SubQos::Clock));
        }
        let mut extras = Vec::new();
        for (i, (kind, topic, t, qos)) in extra_list.into_iter().enumerate() {
            if table.iter().any(|(tt, ..)| tt == topic) {
                continue;
            }
            let mut s = dds::TypedSubscription::with_qos(&mut node, topic, t, qos.profile())?;
            s.register(poll.registry(), Token(table.len() + i))
                .map_err(|e| dds::dds_err("registering the subscription", Some(topic), e))?;
            extras.push((kind, s));
        }
        let bases = Bases::new(&setup.topics.world_frame, &setup.topics.bases)?;
        let shared = Arc::new(Shared {
            stats: Mutex::new(
                table
                    .iter()
                    .map(|(topic, t, roles, required, parts)| TopicStats {
                        topic: topic.clone(),
                        msg_type: *t,
                        roles: roles.clone(),
                        parts: parts.clone(),
                        required: *required,
                        received: 0,
                        episode_messages: 0,
                        drops: 0,
                        episode_drops: 0,
                        newest: None,
                        newest_stamp: 0,
                        recent: VecDeque::new(),
                        latest: None,
                    })
                    .collect(),
            ),
            preroll: Mutex::new(VecDeque::new()),
            bases: Mutex::new(bases),
            markers: Mutex::new(VecDeque::new()),
            clock: Mutex::new(None),
            recording: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            bytes_written: AtomicU64::new(0),
            write_error: Mutex::new(None),
        });
        let (tx, rx) = bounded::<Item>(config.queue_capacity.max(16));
        let names: Vec<String> = table.iter().map(|(t, ..)| t.clone()).collect();
        let writer = {
            let shared = shared.clone();
            let rx = rx.clone();
            let names = names.clone();
            let flush = config.flush_interval;
            std::thread::Builder::new()
                .name("dynamac-rec-writer".into())
                .spawn(move || writer_loop(rx, shared, names, flush))
                .map_err(|e| RecorderError::Live(format!("spawning the writer thread: {e}")))?
        };
        let receive = {
            let shared = shared.clone();
            let tx = tx.clone();
            let preroll = config.preroll;
            std::thread::Builder::new()
                .name("dynamac-rec-receive".into())
                .spawn(move || {
                    // The node and context live as long as the subscriptions do.
                    let _keep = (ctx, node);
                    receive_loop(poll, subs, extras, names, tx, shared, preroll)
                })
                .map_err(|e| RecorderError::Live(format!("spawning the receive thread: {e}")))?
        };
        tracing::info!(dataset = %dataset.root().display(), topics = table.len(), domain = config.dds.domain_id, "live recorder subscribed");
        Ok(Self {
            dataset,
            setup,
            config,
            shared,
            queue: tx,
            queue_view: rx,
            receive: Some(receive),
            writer: Some(writer),
            current: None,
            last_saved: None,
        })
    }

    /// The dataset being recorded into.
    pub fn dataset(&self) -> &DatasetDir {
        &self.dataset
    }

    /// Whether an episode is being recorded.
    pub fn is_recording(&self) -> bool {
        self.current.is_some()
    }

    /// The file name of the last episode saved by this recorder (cleared by a discard).
    pub fn last_saved(&self) -> Option<&str> {
        self.last_saved.as_deref()
    }

    fn send_cmd(&self, cmd: Cmd) -> Result<()> {
        self.queue
            .send_timeout(Item::Cmd(cmd), Duration::from_secs(10))
            .map_err(|_| RecorderError::Live("the writer thread does not take commands".into()))
    }

    /// Starts the next episode of the dataset (`episodes/NNNN.mcap.partial`), with the wall
    /// clock now as its start time; returns the partial file's path. Refused while an arm's
    /// base cannot be resolved ([`LiveRecorder::calibration_problems`]).
    pub fn start_episode(&mut self, meta: &EpisodeMeta) -> Result<PathBuf> {
        self.start_episode_inner(meta, None)
    }

    /// Starts an episode cut by markers: it holds every message stamped at or after
    /// `from_stamp_ns` (the start marker's stamp), including those received before this
    /// call (kept for [`LiveConfig::preroll`]), so a marker handled late loses nothing.
    /// End it with [`LiveRecorder::end_at`] and [`LiveRecorder::stop_and_save`].
    pub fn start_episode_at(&mut self, meta: &EpisodeMeta, from_stamp_ns: i64) -> Result<PathBuf> {
        self.start_episode_inner(meta, Some(from_stamp_ns))
    }

    /// Leaves out every message stamped after `stamp_ns` (the end marker's) from the
    /// episode being recorded.
    pub fn end_at(&mut self, stamp_ns: i64) -> Result<()> {
        if self.current.is_none() {
            return Err(RecorderError::Live("no episode is being recorded".into()));
        }
        self.send_cmd(Cmd::Until(stamp_ns))
    }

    /// Each arm's base in the world as the newest pose messages and the calibration
    /// resolve it: only bases that are not the identity (a world-frame arm has none).
    pub fn resolve_bases(&self) -> Result<BTreeMap<String, BasePose>> {
        let frames: Vec<(String, String)> = {
            let stats = lock(&self.shared.stats);
            self.setup
                .topics
                .arms
                .iter()
                .map(|(arm, t)| {
                    let frame = stats
                        .iter()
                        .find(|s| s.topic == t.ee_pose)
                        .and_then(|s| match &s.latest {
                            Some(Payload::Pose(p)) => Some(p.header.frame_id.clone()),
                            _ => None,
                        })
                        .unwrap_or_default();
                    (arm.clone(), frame)
                })
                .collect()
        };
        let bases = lock(&self.shared.bases);
        let mut out = BTreeMap::new();
        for (arm, frame) in frames {
            let r = bases
                .resolve(&arm, &frame)
                .map_err(|problem| RecorderError::Calibration {
                    arm: arm.clone(),
                    problem,
                })?;
            if r.source != "world" {
                out.insert(arm, BasePose::from_pose(&r.base));
            }
        }
        Ok(out)
    }

    /// Why an episode could not start now for want of calibration (one line per arm; empty
    /// when every arm's base is known). An arm not heard yet is not listed: the silent
    /// topics say so.
    pub fn calibration_problems(&self) -> Vec<String> {
        let arms: Vec<String> = self.setup.topics.arm_names();
        arms.iter()
            .filter_map(|arm| {
                let t = &self.setup.topics.arms[arm];
                let frame = {
                    let stats = lock(&self.shared.stats);
                    match stats
                        .iter()
                        .find(|s| s.topic == t.ee_pose)
                        .and_then(|s| s.latest.clone())
                    {
                        Some(Payload::Pose(p)) => p.header.frame_id,
                        _ => return None,
                    }
                };
                lock(&self.shared.bases).resolve(arm, &frame).err()
            })
            .collect()
    }

    /// Markers received on [`EPISODE_TOPIC`] since the last call, in arrival order.
    pub fn take_markers(&self) -> Vec<EpisodeMarker> {
        lock(&self.shared.markers).drain(..).collect()
    }

    /// The newest `/clock` (ns), with [`LiveConfig::use_sim_time`].
    pub fn sim_now(&self) -> Option<i64> {
        *lock(&self.shared.clock)
    }

    /// Whether every required topic has delivered a message stamped at or after
    /// `stamp_ns`: an episode ending at that stamp has all its messages.
    pub fn required_reached(&self, stamp_ns: i64) -> bool {
        lock(&self.shared.stats)
            .iter()
            .filter(|s| s.required && !s.msg_type.is_image())
            .all(|s| s.newest_stamp >= stamp_ns)
    }

    fn start_episode_inner(&mut self, meta: &EpisodeMeta, from: Option<i64>) -> Result<PathBuf> {
        if self.current.is_some() {
            return Err(RecorderError::Live(
                "an episode is already being recorded".into(),
            ));
        }
        let bases = self.resolve_bases()?;
        // A live episode starts now, whenever `meta` was made: callers reuse one meta for a
        // whole session, and every episode stamped with the session's start was the result.
        let mut meta = meta.clone();
        meta.start_wall_time_ns = wall_now_ns();
        meta.stop_wall_time_ns = None;
        let w = self
            .dataset
            .start_episode_with_bases(&self.setup, &meta, &bases)?;
        let partial = w.partial_path().to_path_buf();
        {
            let mut stats = lock(&self.shared.stats);
            for s in stats.iter_mut() {
                s.episode_messages = 0;
                s.episode_drops = 0;
            }
        }
        *lock(&self.shared.write_error) = None;
        self.shared.bytes_written.store(0, Ordering::Relaxed);
        // Start before the flag: every sample queued after the flag is behind the writer.
        // Under the pre-roll lock, so the receive thread sends a sample either before the
        // flag (into the pre-roll, flushed here) or after it (to the writer), never both.
        // The stats lock is taken only after the pre-roll's is released: the receive thread
        // takes them in the other order.
        let mut counted: Vec<u64> = Vec::new();
        {
            let preroll = lock(&self.shared.preroll);
            self.send_cmd(Cmd::Start(Box::new(w), from))?;
            if let Some(from) = from {
                for (_, sample) in preroll.iter() {
                    let stamp = sample.payload.stamp_ns();
                    if stamp != 0 && stamp < from {
                        continue;
                    }
                    if counted.len() <= sample.topic {
                        counted.resize(sample.topic + 1, 0);
                    }
                    counted[sample.topic] += 1;
                    self.queue
                        .send_timeout(Item::Sample(sample.clone()), Duration::from_secs(10))
                        .map_err(|_| {
                            RecorderError::Live("the writer thread does not take samples".into())
                        })?;
                }
            }
            self.shared.recording.store(true, Ordering::Release);
        }
        {
            let mut stats = lock(&self.shared.stats);
            for (i, n) in counted.into_iter().enumerate() {
                if let Some(s) = stats.get_mut(i) {
                    s.episode_messages += n;
                }
            }
        }
        tracing::info!(path = %partial.display(), from_stamp_ns = ?from, "episode recording");
        self.current = Some(Current {
            started: Instant::now(),
            partial: partial.clone(),
            from_stamp: from,
        });
        Ok(partial)
    }

    /// Stops writing and finishes the file; returns its final path and the health then.
    fn stop_writer(&mut self) -> Result<(PathBuf, Health)> {
        let (path, health, _) = self.stop_writer_stamps()?;
        Ok((path, health))
    }

    /// [`LiveRecorder::stop_writer`] with, per required topic, how late its first message
    /// came after the start marker (only for an episode cut by markers).
    fn stop_writer_stamps(&mut self) -> Result<(PathBuf, Health, Lateness)> {
        let cur = self
            .current
            .take()
            .ok_or_else(|| RecorderError::Live("no episode is being recorded".into()))?;
        {
            let _order = lock(&self.shared.preroll);
            self.shared.recording.store(false, Ordering::Release);
        }
        let (reply_tx, reply_rx) = bounded(1);
        self.send_cmd(Cmd::Stop(reply_tx))?;
        let health = self.health_at(Some(cur.started.elapsed()));
        let reply = reply_rx
            .recv_timeout(Duration::from_secs(60))
            .map_err(|_| {
                RecorderError::Live(format!(
                    "{}: the writer thread did not finish the episode",
                    cur.partial.display()
                ))
            })?;
        let mut late = Vec::new();
        if let Some(from) = cur.from_stamp {
            let stats = lock(&self.shared.stats);
            for (i, s) in stats.iter().enumerate() {
                if !s.required || s.msg_type.is_image() {
                    continue;
                }
                if let Some(Some(first)) = reply.first_stamps.get(i) {
                    late.push((s.topic.clone(), (*first - from) as f64 * 1e-9));
                }
            }
        }
        match reply.result {
            Some(Ok(path)) => Ok((path, health, late)),
            Some(Err(e)) => Err(e),
            None => Err(RecorderError::Live(format!(
                "{}: writing stopped early ({}); the partial file can be recovered",
                cur.partial.display(),
                health.write_error.as_deref().unwrap_or("unknown error")
            ))),
        }
    }

    fn move_to_discarded(&self, path: &Path) -> Result<PathBuf> {
        let name = path
            .file_name()
            .map(|s| s.to_os_string())
            .unwrap_or_default();
        let to = self.dataset.discarded_dir().join(name);
        std::fs::rename(path, &to)
            .map_err(|e| RecorderError::io(path, "moving to discarded/", e))?;
        Ok(to)
    }

    /// Stops the episode, finishes its file and adds it to the dataset. An episode in which
    /// a required topic delivered nothing is moved to `discarded/` and reported as
    /// [`RecorderError::SilentTopics`]: it could not be trained on.
    ///
    /// An episode cut by markers whose required topics began more than
    /// [`LATE_START_S`] after its start marker is moved to `discarded/` and reported as
    /// [`RecorderError::LateTopics`]: they were still being discovered when the
    /// demonstration began, so it lacks its beginning.
    pub fn stop_and_save(&mut self) -> Result<SavedEpisode> {
        let (path, health, late) = self.stop_writer_stamps()?;
        let late: Vec<(String, f64)> = late
            .into_iter()
            .filter(|(_, s)| *s > LATE_START_S)
            .collect();
        if !late.is_empty() && health.required_unheard_in_episode().is_empty() {
            let moved = self.move_to_discarded(&path)?;
            let late_s = late.iter().map(|(_, s)| *s).fold(0.0, f64::max);
            return Err(RecorderError::LateTopics {
                path: moved,
                topics: late.into_iter().map(|(t, _)| t).collect(),
                late_s,
            });
        }
        let silent = health.required_unheard_in_episode();
        if !silent.is_empty() {
            let moved = self.move_to_discarded(&path)?;
            // Returned, not logged: the caller reports it once, to the person recording.
            tracing::debug!(path = %moved.display(), silent = ?silent, "episode discarded: required topics silent");
            return Err(RecorderError::SilentTopics {
                path: moved,
                topics: silent,
            });
        }
        if health.episode_drops() > 0 {
            tracing::warn!(path = %path.display(), drops = health.episode_drops(), "episode saved with dropped messages");
        }
        let entry = self.dataset.add_episode(&path)?;
        self.last_saved = Some(entry.file.clone());
        Ok(SavedEpisode {
            entry,
            path,
            health,
        })
    }

    /// Throws away the episode being recorded, or else the last one this recorder saved:
    /// the file goes to `discarded/` (never deleted). Returns the file name, `None` when
    /// there was nothing to discard.
    pub fn discard(&mut self) -> Result<Option<String>> {
        if self.current.is_some() {
            let (path, _) = self.stop_writer()?;
            let moved = self.move_to_discarded(&path)?;
            tracing::info!(path = %moved.display(), "episode discarded while recording");
            return Ok(moved.file_name().map(|s| s.to_string_lossy().into_owned()));
        }
        match self.last_saved.take() {
            Some(file) => {
                self.dataset.discard_episode(&file)?;
                tracing::info!(file = %file, "last episode discarded");
                Ok(Some(file))
            }
            None => Ok(None),
        }
    }

    /// Discards the current or last episode (see [`discard`](Self::discard)) and starts a
    /// new one.
    pub fn rerecord_last(&mut self, meta: &EpisodeMeta) -> Result<PathBuf> {
        self.discard()?;
        self.start_episode(meta)
    }

    /// A snapshot of every topic's rate, counts, age and drops.
    /// The newest end-effector poses, gripper openings and object poses, for a live view of
    /// the robot while it records.
    pub fn latest_poses(&self) -> LivePoses {
        // World poses: each arm through its base as resolved now; while an arm's base is
        // unknown no arm is drawn, rather than one where its base frame would put it.
        let resolved = self.resolve_bases();
        let known = resolved.is_ok();
        let mut topics = self.setup.topics.clone();
        if let Ok(b) = resolved {
            topics.bases = b;
        }
        let stats = lock(&self.shared.stats);
        let latest: BTreeMap<&str, &Payload> = stats
            .iter()
            .filter_map(|s| s.latest.as_ref().map(|p| (s.topic.as_str(), p)))
            .collect();
        let mut out = live_poses(&topics, &latest);
        if !known {
            out.ee.clear();
        }
        out
    }

    /// Health of every topic, for a status line or a panel.
    pub fn health(&self) -> Health {
        self.health_at(self.current.as_ref().map(|c| c.started.elapsed()))
    }

    fn health_at(&self, episode_elapsed: Option<Duration>) -> Health {
        let now = Instant::now();
        let second = Duration::from_secs(1);
        let topics: Vec<TopicHealth> = lock(&self.shared.stats)
            .iter()
            .map(|s| TopicHealth {
                topic: s.topic.clone(),
                msg_type: s.msg_type,
                roles: s.roles.clone(),
                parts: s.parts.clone(),
                required: s.required,
                received: s.received,
                episode_messages: s.episode_messages,
                rate_hz: s
                    .recent
                    .iter()
                    .filter(|t| now.duration_since(**t) <= second)
                    .count() as f64,
                newest_age: s.newest.map(|t| now.duration_since(t)),
                drops: s.drops,
                episode_drops: s.episode_drops,
            })
            .collect();
        let silent_required = topics
            .iter()
            .filter(|t| t.required && t.newest_age.is_none_or(|a| a > self.config.silent_after))
            .map(|t| t.topic.clone())
            .collect();
        Health {
            topics,
            recording: self.current.is_some(),
            episode_elapsed,
            bytes_written: self.shared.bytes_written.load(Ordering::Relaxed),
            queue_len: self.queue_view.len(),
            write_error: lock(&self.shared.write_error).clone(),
            silent_required,
        }
    }

    /// Stops the threads. An episode still recording is left as its flushed
    /// `.mcap.partial` (recoverable with [`crate::recover`]); call
    /// [`stop_and_save`](Self::stop_and_save) first to keep it.
    pub fn close(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.shared.recording.store(false, Ordering::Release);
        self.shared.stop.store(true, Ordering::Release);
        if let Some(h) = self.receive.take() {
            let _ = h.join();
        }
        if self.writer.is_some() {
            let _ = self.send_cmd(Cmd::Shutdown);
        }
        if let Some(h) = self.writer.take() {
            let _ = h.join();
        }
        if let Some(c) = self.current.take() {
            tracing::warn!(path = %c.partial.display(), "recorder closed while recording; the partial episode can be recovered");
        }
    }
}

impl Drop for LiveRecorder {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn receive_loop(
    mut poll: Poll,
    subs: Vec<dds::TypedSubscription>,
    extras: Vec<(Extra, dds::TypedSubscription)>,
    names: Vec<String>,
    tx: Sender<Item>,
    shared: Arc<Shared>,
    preroll_for: Duration,
) {
    let mut events = Events::with_capacity(64);
    let mut last_warn: Option<Instant> = None;
    let window = Duration::from_secs(1);
    // A bound on the pre-roll whatever the rates: 10 s of two 1 kHz arms and more.
    const PREROLL_MAX: usize = 200_000;
    while !shared.stop.load(Ordering::Acquire) {
        if let Err(e) = poll.poll(&mut events, Some(Duration::from_millis(20)))
            && e.kind() != std::io::ErrorKind::Interrupted
        {
            tracing::warn!(error = %e, "DDS poll failed");
            std::thread::sleep(Duration::from_millis(20));
        }
        for (kind, sub) in &extras {
            for _ in 0..1000 {
                let payload = match sub.take() {
                    Ok(Some(p)) => p,
                    Ok(None) => break,
                    Err(e) => {
                        tracing::warn!(?kind, error = %e, "undecodable sample skipped");
                        continue;
                    }
                };
                match (kind, payload) {
                    (Extra::TfStatic, Payload::Tf(m)) => {
                        let n = lock(&shared.bases).add_tf(&m);
                        tracing::debug!(transforms = n, "/tf_static");
                    }
                    (Extra::Markers, Payload::Text(m)) => match EpisodeMarker::parse(&m.data) {
                        Ok(marker) => {
                            tracing::info!(?marker, "episode marker");
                            lock(&shared.markers).push_back(marker);
                        }
                        Err(e) => tracing::warn!("{e}"),
                    },
                    (Extra::Clock, Payload::Clock(c)) => {
                        *lock(&shared.clock) = Some(c.clock.as_nanos());
                    }
                    _ => {}
                }
            }
        }
        // Take from every reader on every wake-up (edge-triggered readiness may coalesce);
        // bounded per reader so one flooding topic cannot starve the stop flag.
        for (i, sub) in subs.iter().enumerate() {
            for _ in 0..10_000 {
                let payload = match sub.take() {
                    Ok(Some(p)) => p,
                    Ok(None) => break,
                    Err(e) => {
                        tracing::warn!(topic = %names[i], error = %e, "undecodable sample skipped");
                        continue;
                    }
                };
                let log_ns = u64::try_from(wall_now_ns()).unwrap_or(0);
                let now = Instant::now();
                let is_image = matches!(payload, Payload::Image(_) | Payload::CompressedImage(_));
                let stamp = payload.stamp_ns();
                let mut stats = lock(&shared.stats);
                let st = &mut stats[i];
                st.received += 1;
                st.newest = Some(now);
                if stamp != 0 {
                    st.newest_stamp = st.newest_stamp.max(stamp);
                }
                if !is_image {
                    st.latest = Some(payload.clone());
                }
                st.recent.push_back(now);
                while st
                    .recent
                    .front()
                    .is_some_and(|t| now.duration_since(*t) > window)
                {
                    st.recent.pop_front();
                }
                let sample = Sample {
                    topic: i,
                    log_ns,
                    payload,
                };
                // The pre-roll lock orders this sample against an episode starting from
                // the pre-roll (see `start_episode_inner`).
                let mut preroll = lock(&shared.preroll);
                if !is_image {
                    preroll.push_back((now, sample.clone()));
                    while preroll.len() > PREROLL_MAX
                        || preroll
                            .front()
                            .is_some_and(|(t, _)| now.duration_since(*t) > preroll_for)
                    {
                        preroll.pop_front();
                    }
                }
                let recording = shared.recording.load(Ordering::Acquire);
                if !recording {
                    continue;
                }
                st.episode_messages += 1;
                match tx.try_send(Item::Sample(sample)) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => {
                        st.drops += 1;
                        st.episode_drops += 1;
                        if last_warn.is_none_or(|t| now.duration_since(t) > window) {
                            last_warn = Some(now);
                            tracing::warn!(topic = %st.topic, drops = st.episode_drops, "recorder queue full: dropping messages (the disk cannot keep up)");
                        }
                    }
                    Err(TrySendError::Disconnected(_)) => {
                        tracing::error!("writer thread gone; stopping the receive thread");
                        return;
                    }
                }
            }
        }
    }
}

fn stamp_u64(ns: i64) -> u64 {
    u64::try_from(ns).unwrap_or(0)
}

fn write_sample(w: &mut EpisodeWriter, names: &[String], s: &Sample) -> Result<()> {
    let topic = names.get(s.topic).map_or("", String::as_str);
    let publish = stamp_u64(s.payload.stamp_ns());
    match &s.payload {
        Payload::Pose(m) => w.write_message(topic, s.log_ns, publish, m),
        Payload::Joints(m) => w.write_message(topic, s.log_ns, publish, m),
        Payload::Tf(m) => w.write_tf(topic, s.log_ns, m),
        Payload::Image(m) => w.write_message(topic, s.log_ns, publish, m),
        Payload::CompressedImage(m) => w.write_message(topic, s.log_ns, publish, m),
        Payload::Text(m) => w.write_message(topic, s.log_ns, s.log_ns, m),
        Payload::Twist(m) => w.write_message(topic, s.log_ns, publish, m),
        Payload::Float(m) => w.write_message(topic, s.log_ns, s.log_ns, m),
        Payload::FloatArray(m) => w.write_message(topic, s.log_ns, s.log_ns, m),
        Payload::BareTwist(m) => w.write_message(topic, s.log_ns, s.log_ns, m),
        Payload::Joy(m) => w.write_message(topic, s.log_ns, publish, m),
        Payload::Clock(m) => w.write_message(topic, s.log_ns, publish, m),
    }
}

/// How long a sample of an episode cut by markers waits in the writer before it is written:
/// long enough for the end marker, handled on another thread, to arrive after samples
/// stamped later than it (which it then leaves out).
const HOLD_BACK: Duration = Duration::from_millis(500);

/// The writer's episode: the file, the stamp window and the samples held back.
struct Writing {
    w: Box<EpisodeWriter>,
    from: Option<i64>,
    until: Option<i64>,
    held: VecDeque<(Instant, Sample)>,
    first_stamps: Vec<Option<i64>>,
}

impl Writing {
    fn inside(&self, s: &Sample) -> bool {
        let stamp = s.payload.stamp_ns();
        // Messages without a header (the ground truth's String) are always kept.
        stamp == 0
            || (self.from.is_none_or(|f| stamp >= f) && self.until.is_none_or(|u| stamp <= u))
    }

    fn write(&mut self, names: &[String], s: &Sample) -> Result<()> {
        if !self.inside(s) {
            return Ok(());
        }
        let stamp = s.payload.stamp_ns();
        if stamp != 0 {
            if self.first_stamps.len() <= s.topic {
                self.first_stamps.resize(s.topic + 1, None);
            }
            let f = &mut self.first_stamps[s.topic];
            *f = Some(f.map_or(stamp, |x| x.min(stamp)));
        }
        write_sample(&mut self.w, names, s)
    }

    /// Writes the held samples older than [`HOLD_BACK`] (all with `all`).
    fn release(&mut self, names: &[String], all: bool) -> Result<()> {
        while let Some((t, _)) = self.held.front() {
            if !all && t.elapsed() < HOLD_BACK {
                break;
            }
            if let Some((_, s)) = self.held.pop_front() {
                self.write(names, &s)?;
            }
        }
        Ok(())
    }
}

fn writer_loop(rx: Receiver<Item>, shared: Arc<Shared>, names: Vec<String>, flush: Duration) {
    let mut current: Option<Writing> = None;
    let mut last_flush = Instant::now();
    let fail = |current: &mut Option<Writing>, e: RecorderError| {
        tracing::error!(error = %e, "episode writing failed; the partial file can be recovered");
        *lock(&shared.write_error) = Some(e.to_string());
        // Drop (not finish): the partial file stays as it is on disk, for recovery.
        *current = None;
    };
    loop {
        let mut timeout = flush.saturating_sub(last_flush.elapsed());
        if current.as_ref().is_some_and(|c| !c.held.is_empty()) {
            timeout = timeout.min(Duration::from_millis(20));
        }
        match rx.recv_timeout(timeout) {
            Ok(Item::Sample(s)) => {
                if let Some(c) = current.as_mut() {
                    let r = if c.from.is_some() {
                        c.held.push_back((Instant::now(), s));
                        Ok(())
                    } else {
                        c.write(&names, &s)
                    };
                    if let Err(e) = r {
                        fail(&mut current, e);
                    }
                }
            }
            Ok(Item::Cmd(Cmd::Start(w, from))) => {
                current = Some(Writing {
                    w,
                    from,
                    until: None,
                    held: VecDeque::new(),
                    first_stamps: Vec::new(),
                });
                last_flush = Instant::now();
            }
            Ok(Item::Cmd(Cmd::Until(stamp))) => {
                if let Some(c) = current.as_mut() {
                    c.until = Some(stamp);
                }
            }
            Ok(Item::Cmd(Cmd::Stop(reply))) => {
                let (result, first_stamps) = match current.take() {
                    Some(mut c) => match c.release(&names, true) {
                        Ok(()) => (Some(c.w.finish()), c.first_stamps),
                        Err(e) => (Some(Err(e)), c.first_stamps),
                    },
                    None => (None, Vec::new()),
                };
                if let Some(Ok(p)) = &result
                    && let Ok(md) = std::fs::metadata(p)
                {
                    shared.bytes_written.store(md.len(), Ordering::Relaxed);
                }
                let _ = reply.send(StopReply {
                    result,
                    first_stamps,
                });
            }
            Ok(Item::Cmd(Cmd::Shutdown)) | Err(RecvTimeoutError::Disconnected) => {
                if let Some(mut c) = current.take() {
                    let r = c.release(&names, true).and_then(|()| c.w.flush());
                    if let Err(e) = r {
                        tracing::error!(error = %e, "flushing the partial episode at shutdown");
                    }
                }
                return;
            }
            Err(RecvTimeoutError::Timeout) => {}
        }
        if let Some(c) = current.as_mut()
            && let Err(e) = c.release(&names, false)
        {
            fail(&mut current, e);
        }
        if last_flush.elapsed() >= flush {
            last_flush = Instant::now();
            if let Some(c) = current.as_mut() {
                match c.w.flush() {
                    Ok(()) => {
                        if let Ok(md) = std::fs::metadata(c.w.partial_path()) {
                            shared.bytes_written.store(md.len(), Ordering::Relaxed);
                        }
                    }
                    Err(e) => fail(&mut current, e),
                }
            }
        }
    }
}
