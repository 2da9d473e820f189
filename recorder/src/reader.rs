//! Episode MCAP → [`Demonstration`].
//!
//! Times come from header stamps (acquisition time), not log times (receive time, which
//! carries network and executor jitter), rebased so that 0 is the episode's time origin.
//!
//! Decisions, and why:
//! * **Damaged files are read, not refused.** A `.mcap.partial` from a crash, or a file cut
//!   short by a full disk, yields every message of every complete chunk, with a warning
//!   saying how many were kept and where the damage starts ([`ReadReport::damage`]).
//! * **Out-of-order stamps are dropped with a warning, not an error.** A late message on a
//!   live topic (stamp ≤ the previous one) is stale; keeping it would make the track
//!   non-monotonic and refusing the whole episode for it would throw away a good
//!   demonstration. The count per topic is in [`ReadReport::dropped_out_of_order`].
//! * **A zero stamp falls back to the log time** (publishers that never set the header).
//! * **Forward jumps of the stamps** (over 0.5 s and 20 median periods) are kept with a
//!   warning: training interpolates across them.
//! * **Everything else is an error** naming file and topic: malformed CDR, NaN or non-unit
//!   quaternions, a required topic that is absent, empty or of the wrong type.
//! * Topics the map does not use are ignored (imported bags carry cameras, diagnostics...).
//! * **An arm without a gripper topic** (a tool on its flange) gets a constant gripper track
//!   of [`NO_GRIPPER_OPENING`] at its pose's stamps: a demonstration always has a gripper
//!   track per arm, and a hand that never opens is what a tool arm is to the trainer.
//! * **Camera payloads are never loaded.** The file is scanned record by record from disk
//!   and image messages keep only their times: the demonstration has no pixels, and holding
//!   a minute of raw frames (1.6 GB at 640×480×30 fps) to build it would be absurd.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dynamac_core::pose::from_parts_checked;
use dynamac_core::{ArmTrack, Demonstration, GroundTruth, Pose, PoseTrack, ScalarTrack};

use crate::error::{RecorderError, Result};
use crate::msg::{
    JointState, MESSAGE_ENCODING, MsgType, RosMessage, RosPose, StringMsg, TfMessage,
};
use crate::predecode::{Decoded, Reading, Samples, TopicDecoders, Want, stamp_or_log, wants_of};
use crate::scan::{self, Decoding, Predecode, Scan, ScannedMessage};
use crate::topics::{ObjectSource, TopicMap};
use crate::writer::{EPISODE_METADATA, EpisodeMeta, GROUND_TRUTH_METADATA};

/// The gripper opening (m) of an arm whose topic map names no gripper topic, at every
/// stamp of its pose: closed, because a tool on the flange is held as a closed hand holds
/// it. A constant track has no gripper events, so the trainer splits such an arm's skills
/// at speed minima only (when they are on), models closed jaws (no jaw turn, whatever
/// `jaw_symmetry` says) and its policy commands this constant.
pub const NO_GRIPPER_OPENING: f64 = 0.0;

/// What reading found besides the demonstration.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadReport {
    /// Whether the file ended properly; `false` means it was recovered.
    pub complete: bool,
    /// Where reading stopped early, for damaged files.
    pub damage: Option<String>,
    /// Complete chunks read.
    pub chunks: usize,
    /// Messages in the file (complete chunks only, for damaged files).
    pub messages_total: usize,
    /// Messages that went into the demonstration.
    pub messages_used: usize,
    /// Per topic, messages dropped because their stamp did not increase.
    pub dropped_out_of_order: BTreeMap<String, usize>,
    /// Topics in the file that the topic map does not use.
    pub ignored_topics: Vec<String>,
    /// Everything that was also logged as a warning.
    pub warnings: Vec<String>,
}

/// An episode read from disk.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The file.
    pub path: PathBuf,
    /// The demonstration, times in seconds from `time_origin_ns`.
    pub demo: Demonstration,
    /// The `dynamac_episode` metadata (the last record), if the file has one.
    pub meta: Option<EpisodeMeta>,
    /// `status` of that record: `recording` (crashed), `complete`, or `recovered`.
    pub status: Option<String>,
    /// The topic map used to interpret the file.
    pub topics: TopicMap,
    /// Header stamp (ns) of demonstration time 0.
    pub time_origin_ns: i64,
    /// Damage, drops, ignored topics.
    pub report: ReadReport,
}

/// One camera frame of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFrame {
    /// The camera's name in the topic map.
    pub camera: String,
    /// Seconds from the episode's time origin (as the demonstration's tracks).
    pub t: f64,
    /// The frame.
    pub image: CameraImage,
}

/// A camera frame's payload.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraImage {
    /// `sensor_msgs/msg/Image`.
    Raw(crate::msg::Image),
    /// `sensor_msgs/msg/CompressedImage`.
    Compressed(crate::msg::CompressedImage),
}

/// [`read_episode`] and every camera frame of the episode, in file order, for review. (The
/// demonstration reader skips image payloads so a demonstration stays as small as its poses.)
pub fn read_episode_with_cameras(path: &Path) -> Result<(Episode, Vec<CameraFrame>)> {
    let mut scan = scan::scan_file(path, scan::Payloads::All, Predecode::Off)?;
    let ep = episode_from_scan(path, &mut scan)?.ok_or_else(|| unread(path))?;
    let frames = camera_frames(path, &scan, &ep.topics, ep.time_origin_ns)?;
    Ok((ep, frames))
}

/// One arm's joint positions as its `joint_states` topic recorded them.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrack {
    /// Joint names, in the order of the topic's first message.
    pub names: Vec<String>,
    /// Seconds from the episode's time origin (as the demonstration's tracks), increasing.
    pub t: Vec<f64>,
    /// Per sample the position of each of `names` (rad, or m for fingers).
    pub positions: Vec<Vec<f64>>,
}

impl JointTrack {
    /// The positions at time `x`, linear between samples and held at the ends (as the
    /// demonstration's scalar tracks are resampled).
    pub fn sample(&self, x: f64) -> Vec<f64> {
        let n = self.t.len();
        if n == 0 {
            return vec![f64::NAN; self.names.len()];
        }
        if x <= self.t[0] || n == 1 {
            return self.positions[0].clone();
        }
        if x >= self.t[n - 1] {
            return self.positions[n - 1].clone();
        }
        let i = self.t.partition_point(|v| *v <= x) - 1;
        let a = (x - self.t[i]) / (self.t[i + 1] - self.t[i]);
        self.positions[i]
            .iter()
            .zip(&self.positions[i + 1])
            .map(|(p, q)| p + a * (q - p))
            .collect()
    }
}

/// [`read_episode`] and, per arm whose topic map names a `joint_states` topic that the file
/// holds, that topic's joint positions (for exports that carry the arm's joints; training
/// never reads them). Messages lacking one of the first message's joints, and stamps that do
/// not increase, are skipped and counted in a warning.
pub fn read_episode_with_joints(path: &Path) -> Result<(Episode, BTreeMap<String, JointTrack>)> {
    let mut scan = scan::scan_file(path, scan::Payloads::SkipImages, Predecode::Off)?;
    let ep = episode_from_scan(path, &mut scan)?.ok_or_else(|| unread(path))?;
    let joints = joint_tracks(path, &scan, &ep.topics, ep.time_origin_ns)?;
    Ok((ep, joints))
}

/// Per arm of `topics` whose `joint_states` topic the episode file at `path` holds, that
/// topic's joint positions on the episode's time axis, keeping no other payload: what an
/// export reads when the demonstration itself comes from the resample cache. (A file
/// without a time origin in its episode record is read whole, as [`read_episode`] does.)
pub fn read_joint_states(path: &Path, topics: &TopicMap) -> Result<BTreeMap<String, JointTrack>> {
    let wanted: std::collections::BTreeSet<String> = topics
        .arms
        .values()
        .filter_map(|a| a.joint_states.clone())
        .collect();
    if wanted.is_empty() {
        return Ok(BTreeMap::new());
    }
    let scan = scan::scan_file(path, scan::Payloads::Only(wanted), Predecode::Off)?;
    match episode_meta(path, &scan)?.and_then(|(m, _, _)| m.time_origin_ns) {
        Some(origin) => joint_tracks(path, &scan, topics, origin),
        None => read_episode_with_joints(path).map(|(_, j)| j),
    }
}

fn joint_tracks(
    path: &Path,
    scan: &Scan,
    topics: &TopicMap,
    origin: i64,
) -> Result<BTreeMap<String, JointTrack>> {
    let mut out = BTreeMap::new();
    for (arm, t) in &topics.arms {
        let Some(topic) = &t.joint_states else {
            continue;
        };
        let channels = scan.channel_ids(topic);
        let mut track = JointTrack {
            names: Vec::new(),
            t: Vec::new(),
            positions: Vec::new(),
        };
        let mut skipped = 0usize;
        for (index, m) in scan.messages.iter().enumerate() {
            if !channels.contains(&m.channel_id) {
                continue;
            }
            let js = JointState::from_cdr(&m.data).map_err(|source| RecorderError::Cdr {
                path: path.to_path_buf(),
                topic: topic.clone(),
                index,
                log_time_ns: m.log_time,
                source,
            })?;
            if track.names.is_empty() {
                track.names = js.name.clone();
            }
            let t_s = seconds_since(origin, js.header.stamp.as_nanos(), m.log_time);
            let pos: Option<Vec<f64>> = track.names.iter().map(|n| js.position_of(n)).collect();
            match pos {
                Some(p) if track.t.last().is_none_or(|last| t_s > *last) => {
                    track.t.push(t_s);
                    track.positions.push(p);
                }
                _ => skipped += 1,
            }
        }
        if skipped > 0 {
            tracing::warn!(path = %path.display(), topic, skipped, "joint_states messages lacking a joint or out of order were skipped");
        }
        if !track.t.is_empty() {
            out.insert(arm.clone(), track);
        }
    }
    Ok(out)
}

/// A scan that kept every payload cannot need reading again; this names the file if it did.
fn unread(path: &Path) -> RecorderError {
    RecorderError::Metadata {
        path: path.to_path_buf(),
        problem: "the file's messages could not be read in one pass".to_string(),
    }
}

/// A message's time on the episode's axis, seconds from `origin`: its header stamp, or its
/// log time when the stamp is zero (a publisher that does not stamp).
fn seconds_since(origin: i64, stamp_ns: i64, log_time: u64) -> f64 {
    let stamp = if stamp_ns == 0 {
        i64::try_from(log_time).unwrap_or(i64::MAX)
    } else {
        stamp_ns
    };
    stamp.saturating_sub(origin) as f64 * 1e-9
}

fn camera_frames(
    path: &Path,
    scan: &Scan,
    topics: &TopicMap,
    origin: i64,
) -> Result<Vec<CameraFrame>> {
    let by_channel: BTreeMap<u16, (&String, &crate::topics::CameraTopic)> = scan
        .channels
        .iter()
        .filter_map(|(id, c)| {
            topics
                .cameras
                .iter()
                .find(|(_, cam)| cam.topic == c.topic)
                .map(|cam| (*id, cam))
        })
        .collect();
    let mut out = Vec::new();
    for (index, m) in scan.messages.iter().enumerate() {
        let Some((name, cam)) = by_channel.get(&m.channel_id) else {
            continue;
        };
        let bad = |source| RecorderError::Cdr {
            path: path.to_path_buf(),
            topic: cam.topic.clone(),
            index,
            log_time_ns: m.log_time,
            source,
        };
        let (stamp, image) = match cam.kind {
            crate::topics::CameraKind::Raw => {
                let i = crate::msg::Image::from_cdr(&m.data).map_err(bad)?;
                (i.header.stamp.as_nanos(), CameraImage::Raw(i))
            }
            crate::topics::CameraKind::Compressed => {
                let i = crate::msg::CompressedImage::from_cdr(&m.data).map_err(bad)?;
                (i.header.stamp.as_nanos(), CameraImage::Compressed(i))
            }
        };
        out.push(CameraFrame {
            camera: (*name).clone(),
            t: seconds_since(origin, stamp, m.log_time),
            image,
        });
    }
    Ok(out)
}

/// Reads an episode written by this crate, interpreting it with the topic map stored in its
/// `dynamac_episode` metadata.
///
/// The pose and gripper topics are decoded while the file is scanned, with the topic map of
/// the episode record our writer puts before the first message; a file whose final record
/// maps other topics (or whose topics the scan could not decode whole) is read again
/// keeping every payload.
pub fn read_episode(path: &Path) -> Result<Episode> {
    let mut scan = scan::scan_file(path, scan::Payloads::SkipImages, Predecode::EpisodeRecord)?;
    if let Some(ep) = episode_from_scan(path, &mut scan)? {
        return Ok(ep);
    }
    tracing::debug!(path = %path.display(), "reading again, keeping payloads");
    let mut scan = scan::scan_file(path, scan::Payloads::SkipImages, Predecode::Off)?;
    episode_from_scan(path, &mut scan)?.ok_or_else(|| unread(path))
}

/// The episode of a scan, or `None` when what it decoded is not what the map reads.
fn episode_from_scan(path: &Path, scan: &mut Scan) -> Result<Option<Episode>> {
    let (meta, topics, status) =
        episode_meta(path, scan)?.ok_or_else(|| RecorderError::Metadata {
            path: path.to_path_buf(),
            problem: format!(
                "no {EPISODE_METADATA} record (not written by dynamac; import it with a topic map)"
            ),
        })?;
    let ep = interpret(path, scan, &topics, Some(meta))?;
    Ok(ep.map(|mut ep| {
        ep.status = Some(status);
        ep
    }))
}

/// Reads an episode (or any rosbag2 MCAP) with an explicit topic map.
pub fn read_episode_with(path: &Path, topics: &TopicMap) -> Result<Episode> {
    let wants = Predecode::Wants(wants_of(topics));
    let mut scan = scan::scan_file(path, scan::Payloads::SkipImages, wants)?;
    let (meta, status) = match episode_meta(path, &scan) {
        Ok(Some((m, _, st))) => (Some(m), Some(st)),
        Ok(None) => (None, None),
        Err(e) => {
            tracing::warn!(path = %path.display(), error = %e, "ignoring unreadable episode metadata");
            (None, None)
        }
    };
    let ep = match interpret(path, &mut scan, topics, meta.clone())? {
        Some(ep) => ep,
        None => {
            tracing::debug!(path = %path.display(), "reading again, keeping payloads");
            let mut scan = scan::scan_file(path, scan::Payloads::SkipImages, Predecode::Off)?;
            interpret(path, &mut scan, topics, meta)?.ok_or_else(|| unread(path))?
        }
    };
    Ok(Episode { status, ..ep })
}

/// A simulator's ground truth stored in the episode, if any.
fn ground_truth(path: &Path, scan: &Scan) -> Result<Option<GroundTruth>> {
    let Some(m) = scan.last_metadata(GROUND_TRUTH_METADATA) else {
        return Ok(None);
    };
    let json = m
        .metadata
        .get("json")
        .ok_or_else(|| RecorderError::Metadata {
            path: path.to_path_buf(),
            problem: format!("{GROUND_TRUTH_METADATA} record has no `json` key"),
        })?;
    serde_json::from_str(json)
        .map(Some)
        .map_err(|e| RecorderError::Metadata {
            path: path.to_path_buf(),
            problem: format!("{GROUND_TRUTH_METADATA}: {e}"),
        })
}

/// A simulator's ground truth published on the map's ground-truth topic (the last message of
/// the episode): JSON of a [`GroundTruth`] whose times are header-stamp seconds since the
/// epoch, here rebased onto the episode's time origin.
fn ground_truth_topic(
    path: &Path,
    scan: &Scan,
    map: &TopicMap,
    origin: i64,
) -> Result<Option<GroundTruth>> {
    let Some(topic) = &map.ground_truth else {
        return Ok(None);
    };
    let channels = scan.channel_ids(topic);
    let Some((index, m)) = scan
        .messages
        .iter()
        .enumerate()
        .rev()
        .find(|(_, m)| channels.contains(&m.channel_id))
    else {
        return Ok(None);
    };
    let msg = StringMsg::from_cdr(&m.data).map_err(|source| RecorderError::Cdr {
        path: path.to_path_buf(),
        topic: topic.clone(),
        index,
        log_time_ns: m.log_time,
        source,
    })?;
    let mut gt: GroundTruth =
        serde_json::from_str(&msg.data).map_err(|e| RecorderError::Metadata {
            path: path.to_path_buf(),
            problem: format!("topic {topic}: not a ground truth: {e}"),
        })?;
    let o = origin as f64 * 1e-9;
    for g in &mut gt.grasps {
        g.start -= o;
        g.end -= o;
    }
    for c in &mut gt.skill_changes {
        c.t -= o;
    }
    Ok(Some(gt))
}

pub(crate) fn episode_meta(
    path: &Path,
    scan: &Scan,
) -> Result<Option<(EpisodeMeta, TopicMap, String)>> {
    match scan.last_metadata(EPISODE_METADATA) {
        None => Ok(None),
        Some(m) => Ok(Some(EpisodeMeta::from_record(path, &m.metadata)?)),
    }
}

/// Per topic, the messages in file order (which our writer keeps in log-time order).
struct ByTopic<'a> {
    path: &'a Path,
    scan: &'a Scan,
    topics: BTreeMap<String, (MsgType, Vec<&'a ScannedMessage>)>,
}

impl<'a> ByTopic<'a> {
    /// The channels of the map's topics (id to topic), each checked for its type and
    /// encoding, and the topics the map does not use.
    fn check(
        path: &Path,
        scan: &Scan,
        map: &TopicMap,
    ) -> Result<(BTreeMap<u16, String>, Vec<String>)> {
        let wanted: BTreeMap<String, MsgType> = map.channels().into_iter().collect();
        let mut channel_topic: BTreeMap<u16, String> = BTreeMap::new();
        let mut ignored = Vec::new();
        for (id, c) in &scan.channels {
            let Some(want) = wanted.get(&c.topic) else {
                if !ignored.contains(&c.topic) {
                    ignored.push(c.topic.clone());
                }
                continue;
            };
            let schema = scan
                .schemas
                .get(&c.schema_id)
                .map(|s| s.name.as_str())
                .unwrap_or("(no schema)");
            if MsgType::from_name(schema) != Some(*want) {
                return Err(RecorderError::WrongTopicType {
                    path: path.to_path_buf(),
                    topic: c.topic.clone(),
                    found: schema.to_string(),
                    expected: want.name().to_string(),
                });
            }
            if c.message_encoding != MESSAGE_ENCODING {
                return Err(RecorderError::WrongEncoding {
                    path: path.to_path_buf(),
                    topic: c.topic.clone(),
                    found: c.message_encoding.clone(),
                });
            }
            channel_topic.insert(*id, c.topic.clone());
        }
        ignored.sort();
        Ok((channel_topic, ignored))
    }

    /// The per-topic lists, in log-time order, of the `listed` topics among the channels
    /// [`Self::check`] returned (the topics [`decode_in_file_order`] does not read).
    fn new(
        path: &'a Path,
        scan: &'a Scan,
        map: &TopicMap,
        channel_topic: &BTreeMap<u16, String>,
        listed: &[&str],
    ) -> Self {
        let names: Vec<(String, MsgType)> = map
            .channels()
            .into_iter()
            .filter(|(t, _)| listed.contains(&t.as_str()))
            .collect::<BTreeMap<_, _>>()
            .into_iter()
            .collect();
        // Messages are sorted into per-topic lists through a table indexed by channel id:
        // a map keyed by topic name cost a string comparison per message.
        let slot_of = slot_table(channel_topic, |t| names.iter().position(|(n, _)| n == t));
        let mut counts = vec![0usize; names.len()];
        for m in &scan.messages {
            if let Some(c) = counts.get_mut(slot_of[usize::from(m.channel_id)]) {
                *c += 1;
            }
        }
        let mut lists: Vec<Vec<&ScannedMessage>> =
            counts.into_iter().map(Vec::with_capacity).collect();
        for m in &scan.messages {
            if let Some(v) = lists.get_mut(slot_of[usize::from(m.channel_id)]) {
                v.push(m);
            }
        }
        for v in &mut lists {
            v.sort_by_key(|m| m.log_time);
        }
        let topics = names
            .into_iter()
            .zip(lists)
            .map(|((t, ty), v)| (t, (ty, v)))
            .collect();
        Self { path, scan, topics }
    }

    fn present(&self, topic: &str) -> bool {
        self.scan.channels.values().any(|c| c.topic == topic)
    }

    fn messages(&self, topic: &str) -> &[&'a ScannedMessage] {
        self.topics.get(topic).map_or(&[], |(_, v)| v.as_slice())
    }

    /// The messages of `topic` decoded one at a time: a caller that keeps a few numbers of
    /// each (a gripper's joint sum of a `JointState`) never holds every decoded message.
    fn decode<'s, M: RosMessage + 's>(
        &'s self,
        topic: &'s str,
    ) -> impl Iterator<Item = Result<(&'a ScannedMessage, M)>> + 's {
        self.decode_with(topic, M::from_cdr)
    }

    /// [`Self::decode`] with a decoder of the caller's.
    fn decode_with<'s, T>(
        &'s self,
        topic: &'s str,
        decode: impl Fn(&[u8]) -> std::result::Result<T, crate::msg::CdrError> + 's,
    ) -> impl Iterator<Item = Result<(&'a ScannedMessage, T)>> + 's {
        self.messages(topic).iter().enumerate().map(move |(i, m)| {
            decode(&m.data)
                .map(|d| (*m, d))
                .map_err(|source| RecorderError::Cdr {
                    path: self.path.to_path_buf(),
                    topic: topic.to_string(),
                    index: i,
                    log_time_ns: m.log_time,
                    source,
                })
        })
    }
}

/// Per channel id, the slot `slot` gives its topic (`usize::MAX` for none): a table
/// indexed by id, since a map keyed by topic name cost a string comparison per message.
fn slot_table(
    channel_topic: &BTreeMap<u16, String>,
    slot: impl Fn(&str) -> Option<usize>,
) -> Vec<usize> {
    let mut slot_of = vec![usize::MAX; usize::from(u16::MAX) + 1];
    for (id, t) in channel_topic {
        if let Some(i) = slot(t) {
            slot_of[usize::from(*id)] = i;
        }
    }
    slot_of
}

/// The `wants` decoded from the messages a scan kept, in one pass in file order; the
/// payloads decoded are taken out of the scan.
///
/// File order walks the payloads front to back; decoding one topic at a time jumped through
/// ~50 MB of them per topic, and the cache misses were a third of the decode time. Taking
/// each payload frees a chunk's buffer as soon as its last message is read.
fn decode_in_file_order(
    path: &Path,
    scan: &mut Scan,
    channel_topic: &BTreeMap<u16, String>,
    wants: Vec<Want>,
) -> TopicDecoders {
    let mut dec = TopicDecoders::new(path, wants);
    let slot_of = slot_table(channel_topic, |t| dec.slot(t));
    let mut count = BTreeMap::<usize, usize>::new();
    for m in &scan.messages {
        let s = slot_of[usize::from(m.channel_id)];
        if s != usize::MAX {
            *count.entry(s).or_insert(0) += 1;
        }
    }
    for (s, n) in count {
        dec.reserve(s, n);
    }
    for m in &mut scan.messages {
        let s = slot_of[usize::from(m.channel_id)];
        if s == usize::MAX {
            continue;
        }
        dec.feed(s, m.log_time, &m.data);
        m.data = bytes::Bytes::new();
    }
    dec
}

/// Raw samples of one track before rebasing: (stamp ns, value).
struct Raw<T> {
    what: String,
    topic: String,
    samples: Vec<(i64, T)>,
}

struct Ctx<'a> {
    path: &'a Path,
    report: ReadReport,
}

impl Ctx<'_> {
    fn warn(&mut self, msg: String) {
        tracing::warn!(path = %self.path.display(), "{msg}");
        self.report.warnings.push(msg);
    }

    fn missing(&self, topic: &str, role: &str, problem: &str) -> RecorderError {
        RecorderError::MissingTopic {
            path: self.path.to_path_buf(),
            topic: topic.to_string(),
            role: role.to_string(),
            problem: problem.to_string(),
        }
    }

    /// Drops non-increasing stamps, rebases to seconds.
    ///
    /// The raw samples are taken out of `raw` (freed as the tracks are built: at 1 kHz they
    /// are ~7 MB per topic).
    fn finish_raw<T: Clone>(&mut self, raw: &mut Raw<T>, origin: i64) -> (Vec<f64>, Vec<T>) {
        let samples = std::mem::take(&mut raw.samples);
        let n = samples.len();
        let mut t = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        let mut last: Option<i64> = None;
        let mut dropped = 0usize;
        for (s, x) in samples {
            if last.is_some_and(|l| s <= l) {
                dropped += 1;
                continue;
            }
            last = Some(s);
            t.push(s.saturating_sub(origin) as f64 * 1e-9);
            v.push(x);
        }
        if dropped > 0 {
            *self
                .report
                .dropped_out_of_order
                .entry(raw.topic.clone())
                .or_insert(0) += dropped;
            self.warn(format!(
                "{}: topic {}: dropped {dropped} of {} messages whose header stamp did not increase",
                raw.what,
                raw.topic,
                n
            ));
        }
        self.warn_gaps(raw, &t);
        self.report.messages_used += t.len();
        (t, v)
    }

    /// Warns about forward jumps of the stamps (a driver that stalled, a clock that stepped):
    /// gaps longer than 0.5 s and 20 times the topic's median period. They are kept — a slow
    /// tracker is not an error — but training interpolates across them, which a reviewer
    /// should know.
    fn warn_gaps(&mut self, raw_topic: &Raw<impl Clone>, t: &[f64]) {
        if t.len() < 3 {
            return;
        }
        let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let gaps: Vec<(f64, f64)> = t
            .windows(2)
            .map(|w| (w[0], w[1] - w[0]))
            .filter(|(_, dt)| *dt > 0.5)
            .collect();
        dts.sort_by(f64::total_cmp);
        let median = dts[dts.len() / 2];
        let gaps: Vec<&(f64, f64)> = gaps.iter().filter(|(_, dt)| *dt > 20.0 * median).collect();
        if let Some((at, dt)) = gaps.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
            self.warn(format!(
                "{}: topic {}: header stamps jump forward {} time(s), the longest by {dt:.3} s after t = {at:.3} s (median period {:.4} s)",
                raw_topic.what,
                raw_topic.topic,
                gaps.len(),
                median
            ));
        }
    }

    /// The track of a pose topic, each pose read through `base` (an arm's base in the
    /// world; identity for world-frame topics).
    fn pose_track(
        &mut self,
        raw: &mut Raw<RosPose>,
        origin: i64,
        base: &Pose,
    ) -> Result<PoseTrack> {
        let (t, v) = self.finish_raw(raw, origin);
        let invalid = |source| RecorderError::InvalidData {
            path: self.path.to_path_buf(),
            topic: raw.topic.clone(),
            source,
        };
        let poses = v
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (pos, q) = p.parts();
                from_parts_checked(
                    || format!("{}: message {i} (t = {:.6} s)", raw.what, t[i]),
                    pos,
                    q,
                )
                .map(|p| base * p)
            })
            .collect::<std::result::Result<Vec<Pose>, _>>()
            .map_err(invalid)?;
        PoseTrack::new(&raw.what, t, poses).map_err(invalid)
    }
}

/// The (stamp, pose) samples of a topic read as [`Reading::Pose`].
fn poses(decoded: Samples) -> Vec<(i64, RosPose)> {
    match decoded {
        Samples::Poses(v) => v,
        Samples::Gripper { .. } => Vec::new(),
    }
}

/// Builds the demonstration from a scan.
///
/// The payloads of the pose and gripper topics are taken out of `scan` as they are decoded.
pub(crate) fn interpret(
    path: &Path,
    scan: &mut Scan,
    map: &TopicMap,
    meta: Option<EpisodeMeta>,
) -> Result<Option<Episode>> {
    let mut cx = Ctx {
        path,
        report: ReadReport {
            complete: scan.complete,
            damage: scan.damage.clone(),
            chunks: scan.chunks_kept,
            messages_total: scan.message_count(),
            ..Default::default()
        },
    };
    if !scan.complete {
        let d = scan.damage.clone().unwrap_or_default();
        cx.warn(format!(
            "damaged or unfinished file recovered: kept {} messages from {} complete chunks ({d})",
            scan.message_count(),
            scan.chunks_kept
        ));
    }
    let (channel_topic, ignored) = ByTopic::check(path, scan, map)?;
    cx.report.ignored_topics = ignored;
    let wants = wants_of(map);
    let decoders = match scan.take_decoded(&wants) {
        Decoding::Done(d) => d,
        Decoding::Kept => decode_in_file_order(path, scan, &channel_topic, wants),
        Decoding::Unusable => return Ok(None),
    };
    let (mut decoded, mut zero_stamps) = decoders.finish();
    let tf_topics: Vec<&str> = map
        .objects
        .values()
        .filter(|src| matches!(src, ObjectSource::Tf { .. }))
        .map(|src| src.topic())
        .collect();
    let by = ByTopic::new(path, scan, map, &channel_topic, &tf_topics);
    let mut take = |topic: &str, reading: Reading| -> Decoded {
        decoded
            .remove(&(topic.to_string(), reading))
            .unwrap_or_else(|| Ok(Samples::Poses(Vec::new())))
    };

    let mut arm_raw = Vec::new();
    for (arm, t) in &map.arms {
        let ee_what = format!("arm {arm} end-effector pose");
        if !by.present(&t.ee_pose) {
            return Err(cx.missing(&t.ee_pose, &ee_what, "is not in the file"));
        }
        let ee = Raw {
            what: ee_what.clone(),
            topic: t.ee_pose.clone(),
            samples: poses(take(&t.ee_pose, Reading::Pose)?),
        };
        if ee.samples.is_empty() {
            return Err(cx.missing(&t.ee_pose, &ee_what, "has no messages"));
        }
        let Some(g_topic) = &t.gripper else {
            arm_raw.push((arm.clone(), ee, None));
            continue;
        };
        let g_what = format!("arm {arm} gripper");
        if !by.present(g_topic) {
            return Err(cx.missing(g_topic, &g_what, "is not in the file"));
        }
        let mut lacking = 0usize;
        let mut samples = Vec::new();
        if let Samples::Gripper {
            samples: s,
            lacking: l,
        } = take(g_topic, Reading::GripperSum)?
        {
            samples = s;
            lacking = l;
        }
        if samples.is_empty() {
            let problem = format!(
                "has no message with all of the joints {:?}",
                t.gripper_joints
            );
            return Err(cx.missing(g_topic, &g_what, &problem));
        }
        if lacking > 0 {
            cx.warn(format!(
                "{g_what}: topic {g_topic}: skipped {lacking} messages lacking joints {:?}",
                t.gripper_joints
            ));
        }
        arm_raw.push((
            arm.clone(),
            ee,
            Some(Raw {
                what: g_what,
                topic: g_topic.clone(),
                samples,
            }),
        ));
    }

    let mut tf_cache: BTreeMap<String, Vec<(&ScannedMessage, TfMessage)>> = BTreeMap::new();
    let mut frame_raw = Vec::new();
    for (name, src) in &map.objects {
        let what = format!("object {name}");
        let topic = src.topic();
        if !by.present(topic) {
            return Err(cx.missing(topic, &what, "is not in the file"));
        }
        let samples: Vec<(i64, RosPose)> = match src {
            ObjectSource::Pose { topic } => poses(take(topic, Reading::Pose)?),
            ObjectSource::Tf {
                topic,
                child_frame,
                parent_frame,
            } => {
                if !tf_cache.contains_key(topic) {
                    tf_cache.insert(
                        topic.clone(),
                        by.decode::<TfMessage>(topic).collect::<Result<_>>()?,
                    );
                }
                let msgs = tf_cache.get(topic).map_or(&[][..], |v| v.as_slice());
                let mut out = Vec::new();
                for (m, tf) in msgs {
                    for tr in &tf.transforms {
                        if tr.child_frame_id.trim_start_matches('/')
                            != child_frame.trim_start_matches('/')
                        {
                            continue;
                        }
                        if let Some(p) = parent_frame
                            && tr.header.frame_id.trim_start_matches('/')
                                != p.trim_start_matches('/')
                        {
                            continue;
                        }
                        out.push((
                            stamp_or_log(tr.header.stamp.as_nanos(), m.log_time, &mut zero_stamps),
                            tr.transform,
                        ));
                    }
                }
                out
            }
        };
        if samples.is_empty() {
            let problem = match src {
                ObjectSource::Tf { child_frame, .. } => {
                    format!("has no transform with child frame {child_frame:?}")
                }
                ObjectSource::Pose { .. } => "has no messages".to_string(),
            };
            return Err(cx.missing(topic, &what, &problem));
        }
        frame_raw.push((
            name.clone(),
            Raw {
                what,
                topic: topic.to_string(),
                samples,
            },
        ));
    }
    if zero_stamps > 0 {
        cx.warn(format!(
            "{zero_stamps} messages had a zero header stamp; used their log time instead"
        ));
    }

    let origin = meta
        .as_ref()
        .and_then(|m| m.time_origin_ns)
        .unwrap_or_else(|| {
            let firsts = arm_raw
                .iter()
                .flat_map(|(_, e, g)| {
                    [
                        e.samples.first().map(|s| s.0),
                        g.as_ref().and_then(|g| g.samples.first()).map(|s| s.0),
                    ]
                })
                .chain(
                    frame_raw
                        .iter()
                        .map(|(_, f)| f.samples.first().map(|s| s.0)),
                );
            firsts.flatten().min().unwrap_or(0)
        });

    let mut arms = BTreeMap::new();
    for (arm, ee, g) in &mut arm_raw {
        // franka_ros2's current_pose is in the arm's base frame: the episode's topic map
        // holds the base it was recorded with (identity for world-frame poses).
        let ee_track = cx.pose_track(ee, origin, &map.base(arm))?;
        let gripper = match g {
            Some(g) => {
                let (t, v) = cx.finish_raw(g, origin);
                let gripper = ScalarTrack { t, v };
                gripper
                    .validate(&g.what)
                    .map_err(|source| RecorderError::InvalidData {
                        path: path.to_path_buf(),
                        topic: g.topic.clone(),
                        source,
                    })?;
                gripper
            }
            None => ScalarTrack {
                t: ee_track.t.clone(),
                v: vec![NO_GRIPPER_OPENING; ee_track.t.len()],
            },
        };
        arms.insert(
            arm.clone(),
            ArmTrack {
                ee: ee_track,
                gripper,
            },
        );
    }
    let mut frames = BTreeMap::new();
    for (name, raw) in &mut frame_raw {
        frames.insert(name.clone(), cx.pose_track(raw, origin, &Pose::identity())?);
    }
    let demo = Demonstration {
        arms,
        frames,
        ground_truth: match ground_truth(path, scan)? {
            Some(gt) => Some(gt),
            None => ground_truth_topic(path, scan, map, origin)?,
        },
    };
    Ok(Some(Episode {
        path: path.to_path_buf(),
        demo,
        meta,
        status: None,
        topics: map.clone(),
        time_origin_ns: origin,
        report: cx.report,
    }))
}

#[cfg(test)]
mod tests {
    //! Decoding while scanning ([`crate::predecode`]) against decoding the kept payloads
    //! afterwards: the same episode, report and errors, on files that exercise each way out.

    use std::collections::BTreeMap;
    use std::path::Path;

    use super::*;
    use crate::msg::{Header, JointState, PoseStamped, RosMessage};

    fn map(ee: &str) -> TopicMap {
        let text = format!(
            "[arms.arm]\nee_pose = \"{ee}\"\ngripper = \"/g\"\ngripper_joints = [\"f\"]\n\
             [objects.cup]\nkind = \"pose\"\ntopic = \"/cup\"\n"
        );
        TopicMap::from_toml_str(&text, Path::new("map.toml")).expect("map")
    }

    /// What a file's messages are like.
    #[derive(Default)]
    struct Bag {
        /// Message order (indices of the 1 kHz samples).
        order: Vec<usize>,
        /// Episode records written before and after the messages: (map, status).
        records: Vec<(TopicMap, &'static str, bool)>,
        /// A pose message whose payload is cut short.
        bad_at: Option<usize>,
        /// Gripper messages without the gripper joint.
        lacking_every: Option<usize>,
    }

    fn write(path: &Path, bag: &Bag) {
        let f = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .chunk_size(Some(4096))
            .create(f)
            .expect("writer");
        let ps = w
            .add_schema(
                MsgType::PoseStamped.name(),
                "ros2msg",
                MsgType::PoseStamped.definition().as_bytes(),
            )
            .expect("schema");
        let js = w
            .add_schema(
                MsgType::JointState.name(),
                "ros2msg",
                MsgType::JointState.definition().as_bytes(),
            )
            .expect("schema");
        let none = BTreeMap::new();
        let ch: Vec<u16> = ["/ee", "/ee2", "/cup"]
            .iter()
            .map(|t| w.add_channel(ps, t, "cdr", &none).expect("channel"))
            .collect();
        let g = w.add_channel(js, "/g", "cdr", &none).expect("channel");
        let record = |w: &mut mcap::Writer<_>, (m, status, _): &(TopicMap, &str, bool)| {
            let meta = EpisodeMeta::new("t", m);
            w.write_metadata(&mcap::records::Metadata {
                name: EPISODE_METADATA.into(),
                metadata: meta.to_record(m, status),
            })
            .expect("metadata");
        };
        for r in bag.records.iter().filter(|r| r.2) {
            record(&mut w, r);
        }
        for &i in &bag.order {
            let t = 1_000_000_000 + 1_000_000 * i as u64;
            let a = 0.01 * i as f64;
            let mut p = PoseStamped {
                header: Header::new(t as i64, "world"),
                pose: RosPose::default(),
            };
            p.pose.position.x = a;
            p.pose.orientation.w = a.cos();
            p.pose.orientation.z = a.sin();
            let mut pose = p.to_cdr();
            if bag.bad_at == Some(i) {
                pose.truncate(pose.len() / 2);
            }
            let joint = JointState {
                header: Header::new(t as i64, ""),
                name: if bag.lacking_every.is_some_and(|k| i % k == 0) {
                    vec!["other".into()]
                } else {
                    vec!["f".into()]
                },
                position: vec![0.001 * i as f64],
                ..Default::default()
            }
            .to_cdr();
            let msgs = [(ch[0], &pose), (ch[1], &pose), (ch[2], &pose), (g, &joint)];
            for (channel_id, data) in msgs {
                let h = mcap::records::MessageHeader {
                    channel_id,
                    sequence: i as u32,
                    log_time: t,
                    publish_time: t,
                };
                w.write_to_known_channel(&h, data).expect("msg");
            }
        }
        for r in bag.records.iter().filter(|r| !r.2) {
            record(&mut w, r);
        }
        w.finish().expect("finish");
    }

    /// The episode as `Debug` text, or its error.
    fn shown(r: Result<Episode>) -> String {
        match r {
            Ok(e) => format!("{:?}\n{:?}\n{:?}", e.demo, e.report, e.topics),
            Err(e) => format!("error: {e}"),
        }
    }

    /// (decoded while scanning, from kept payloads, whether the scan decoded anything).
    fn both(path: &Path, with: Option<&TopicMap>) -> (String, String, bool) {
        let kept = || -> Result<Episode> {
            let mut scan = scan::scan_file(path, scan::Payloads::SkipImages, Predecode::Off)?;
            assert_eq!(scan.message_count(), scan.messages.len());
            let ep = match with {
                Some(m) => interpret(path, &mut scan, m, None)?,
                None => episode_from_scan(path, &mut scan)?,
            };
            Ok(ep.expect("a scan that kept payloads decodes"))
        };
        let plan = match with {
            Some(m) => Predecode::Wants(wants_of(m)),
            None => Predecode::EpisodeRecord,
        };
        let scan = scan::scan_file(path, scan::Payloads::SkipImages, plan).expect("scan");
        let decoded = scan.message_count() > scan.messages.len();
        let streamed = match with {
            Some(m) => read_episode_with(path, m).map(|e| Episode { status: None, ..e }),
            None => read_episode(path),
        };
        (shown(streamed), shown(kept()), decoded)
    }

    fn in_order(n: usize) -> Vec<usize> {
        (0..n).collect()
    }

    #[test]
    fn an_episode_decoded_while_scanned_is_the_one_decoded_afterwards() {
        let dir = tempfile::tempdir().expect("tmp");
        let p = dir.path().join("e.mcap");
        let m = map("/ee");
        write(
            &p,
            &Bag {
                order: in_order(600),
                records: vec![(m.clone(), "recording", true), (m, "complete", false)],
                ..Bag::default()
            },
        );
        let (a, b, decoded) = both(&p, None);
        assert!(decoded, "the episode record precedes the messages");
        assert!(!a.starts_with("error"), "{a}");
        assert_eq!(a, b);
    }

    #[test]
    fn out_of_order_files_errors_and_lacking_joints_read_the_same_both_ways() {
        let dir = tempfile::tempdir().expect("tmp");
        let m = map("/ee");
        let mut shuffled: Vec<usize> = (0..300).step_by(7).collect();
        shuffled.extend((0..300).rev().filter(|i| i % 7 != 0));
        let cases = [
            (
                "shuffled",
                Bag {
                    order: shuffled,
                    ..Bag::default()
                },
            ),
            (
                "bad",
                Bag {
                    order: in_order(300),
                    bad_at: Some(123),
                    ..Bag::default()
                },
            ),
            (
                "lacking",
                Bag {
                    order: in_order(300),
                    lacking_every: Some(10),
                    ..Bag::default()
                },
            ),
        ];
        for (name, bag) in cases {
            let p = dir.path().join(format!("{name}.mcap"));
            write(&p, &bag);
            let (a, b, decoded) = both(&p, Some(&m));
            assert!(decoded, "{name}");
            assert_eq!(a, b, "{name}");
            if name == "bad" {
                assert!(a.contains("message 123"), "{a}");
            } else {
                assert!(!a.starts_with("error"), "{name}: {a}");
            }
        }
    }

    #[test]
    fn a_file_whose_last_episode_record_maps_other_topics_is_read_again() {
        let dir = tempfile::tempdir().expect("tmp");
        let p = dir.path().join("e.mcap");
        write(
            &p,
            &Bag {
                order: in_order(300),
                records: vec![
                    (map("/ee"), "recording", true),
                    (map("/ee2"), "complete", false),
                ],
                ..Bag::default()
            },
        );
        let (a, b, decoded) = both(&p, None);
        assert!(decoded, "decoded with the first record's map");
        assert!(a.contains("/ee2"), "{a}");
        assert_eq!(a, b);
    }

    #[test]
    fn a_file_without_an_episode_record_before_its_messages_keeps_payloads() {
        let dir = tempfile::tempdir().expect("tmp");
        let p = dir.path().join("e.mcap");
        let m = map("/ee");
        write(
            &p,
            &Bag {
                order: in_order(300),
                records: vec![(m, "complete", false)],
                ..Bag::default()
            },
        );
        let (a, b, decoded) = both(&p, None);
        assert!(!decoded);
        assert!(!a.starts_with("error"), "{a}");
        assert_eq!(a, b);
    }
}
