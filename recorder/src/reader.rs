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
//! * **Camera payloads are never loaded.** The file is scanned record by record from disk
//!   and image messages keep only their times: the demonstration has no pixels, and holding
//!   a minute of raw frames (1.6 GB at 640×480×30 fps) to build it would be absurd.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dynamac_core::pose::from_parts_checked;
use dynamac_core::{ArmTrack, Demonstration, GroundTruth, Pose, PoseTrack, ScalarTrack};

use crate::error::{RecorderError, Result};
use crate::msg::{
    JointState, MESSAGE_ENCODING, MsgType, PoseStamped, RosMessage, RosPose, StringMsg, TfMessage,
};
use crate::scan::{self, Scan, ScannedMessage};
use crate::topics::{ObjectSource, TopicMap};
use crate::writer::{EPISODE_METADATA, EpisodeMeta, GROUND_TRUTH_METADATA};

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
    let mut scan = scan::scan_file(path, scan::Payloads::All)?;
    let ep = episode_from_scan(path, &mut scan)?;
    let frames = camera_frames(path, &scan, &ep.topics, ep.time_origin_ns)?;
    Ok((ep, frames))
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
        let stamp = if stamp == 0 {
            i64::try_from(m.log_time).unwrap_or(i64::MAX)
        } else {
            stamp
        };
        out.push(CameraFrame {
            camera: (*name).clone(),
            t: stamp.saturating_sub(origin) as f64 * 1e-9,
            image,
        });
    }
    Ok(out)
}

/// Reads an episode written by this crate, interpreting it with the topic map stored in its
/// `dynamac_episode` metadata.
pub fn read_episode(path: &Path) -> Result<Episode> {
    let mut scan = scan::scan_file(path, scan::Payloads::SkipImages)?;
    episode_from_scan(path, &mut scan)
}

fn episode_from_scan(path: &Path, scan: &mut Scan) -> Result<Episode> {
    let (meta, topics, status) =
        episode_meta(path, scan)?.ok_or_else(|| RecorderError::Metadata {
            path: path.to_path_buf(),
            problem: format!(
                "no {EPISODE_METADATA} record (not written by dynamac; import it with a topic map)"
            ),
        })?;
    let mut ep = interpret(path, scan, &topics, Some(meta))?;
    ep.status = Some(status);
    Ok(ep)
}

/// Reads an episode (or any rosbag2 MCAP) with an explicit topic map.
pub fn read_episode_with(path: &Path, topics: &TopicMap) -> Result<Episode> {
    let mut scan = scan::scan_file(path, scan::Payloads::SkipImages)?;
    let (meta, status) = match episode_meta(path, &scan) {
        Ok(Some((m, _, st))) => (Some(m), Some(st)),
        Ok(None) => (None, None),
        Err(e) => {
            tracing::warn!(path = %path.display(), error = %e, "ignoring unreadable episode metadata");
            (None, None)
        }
    };
    let mut ep = interpret(path, &mut scan, topics, meta)?;
    ep.status = status;
    Ok(ep)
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
    let channels: Vec<u16> = scan
        .channels
        .iter()
        .filter(|(_, c)| &c.topic == topic)
        .map(|(id, _)| *id)
        .collect();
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

/// How [`ByTopic::decode_in_file_order`] reads a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Reading {
    /// `PoseStamped`: stamp and pose.
    Pose,
    /// `JointState`: stamp and the sum of the arm's gripper joints.
    GripperSum,
}

/// The samples of one topic read as a [`Reading`]: (header stamp, or log time when the
/// stamp is zero, in ns; value).
enum Samples {
    Poses(Vec<(i64, RosPose)>),
    Gripper {
        samples: Vec<(i64, f64)>,
        /// Messages without every gripper joint.
        lacking: usize,
    },
}

type Decoded = Result<Samples>;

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

/// Several topics decoded in one pass over the messages in file order, each into the
/// samples it is read for, in log-time order; the payloads decoded are taken out of the scan.
///
/// File order walks the payloads front to back; decoding one topic at a time jumped through
/// ~50 MB of them per topic, and the cache misses were a third of the decode time. Taking
/// each payload frees a chunk's buffer as soon as its last message is read, so an episode
/// never holds its payloads and its samples whole at once. A topic's first error is kept
/// for it, so each caller still sees the error of its own topic when it asks for it.
fn decode_in_file_order(
    path: &Path,
    scan: &mut Scan,
    channel_topic: &BTreeMap<u16, String>,
    wants: &[(String, Reading, &[String])],
    zero_stamps: &mut usize,
) -> BTreeMap<(String, Reading), Decoded> {
    // Slots are distinct topics; each want reads one slot.
    let mut topics: Vec<&String> = wants.iter().map(|(t, _, _)| t).collect();
    topics.sort();
    topics.dedup();
    let slot_of = slot_table(channel_topic, |t| topics.iter().position(|n| *n == t));
    let want_slot: Vec<usize> = wants
        .iter()
        .map(|(t, _, _)| topics.iter().position(|n| *n == t).unwrap_or(usize::MAX))
        .collect();
    let mut count = vec![0usize; topics.len()];
    let mut in_order = vec![true; topics.len()];
    let mut last = vec![0u64; topics.len()];
    for m in &scan.messages {
        let s = slot_of[usize::from(m.channel_id)];
        if s != usize::MAX {
            count[s] += 1;
            in_order[s] &= m.log_time >= last[s];
            last[s] = m.log_time;
        }
    }
    struct Out {
        index: usize,
        samples: Decoded,
        /// Log times of the samples, kept only for a topic out of log-time order in the file.
        log_times: Option<Vec<u64>>,
    }
    let mut out: Vec<Out> = wants
        .iter()
        .zip(&want_slot)
        .map(|((_, reading, _), s)| {
            let n = count.get(*s).copied().unwrap_or(0);
            let samples = match reading {
                Reading::Pose => Samples::Poses(Vec::with_capacity(n)),
                Reading::GripperSum => Samples::Gripper {
                    samples: Vec::with_capacity(n),
                    lacking: 0,
                },
            };
            let log_times = (!in_order.get(*s).copied().unwrap_or(true)).then(Vec::new);
            Out {
                index: 0,
                samples: Ok(samples),
                log_times,
            }
        })
        .collect();
    for m in &mut scan.messages {
        let s = slot_of[usize::from(m.channel_id)];
        if s == usize::MAX {
            continue;
        }
        for (((topic, _, joints), o), _) in wants
            .iter()
            .zip(out.iter_mut())
            .zip(&want_slot)
            .filter(|(_, ws)| **ws == s)
        {
            let Ok(samples) = &mut o.samples else {
                continue;
            };
            let r = match samples {
                Samples::Poses(v) => PoseStamped::stamp_and_pose(&m.data).map(|(st, p)| {
                    v.push((stamp_or_log(st.as_nanos(), m.log_time, zero_stamps), p));
                    true
                }),
                Samples::Gripper { samples, lacking } => {
                    JointState::stamp_and_position_sum(&m.data, joints).map(|(st, sum)| match sum {
                        Some(x) => {
                            samples.push((stamp_or_log(st.as_nanos(), m.log_time, zero_stamps), x));
                            true
                        }
                        None => {
                            *lacking += 1;
                            false
                        }
                    })
                }
            };
            match r {
                Ok(kept) => {
                    if kept && let Some(l) = &mut o.log_times {
                        l.push(m.log_time);
                    }
                }
                Err(source) => {
                    o.samples = Err(RecorderError::Cdr {
                        path: path.to_path_buf(),
                        topic: topic.clone(),
                        index: o.index,
                        log_time_ns: m.log_time,
                        source,
                    })
                }
            }
            o.index += 1;
        }
        m.data = bytes::Bytes::new();
    }
    wants
        .iter()
        .zip(out)
        .map(|((t, r, _), o)| {
            let mut samples = o.samples;
            if let (Ok(s), Some(l)) = (&mut samples, o.log_times) {
                s.sort_by_log_time(&l);
            }
            ((t.clone(), *r), samples)
        })
        .collect()
}

impl Samples {
    /// Puts samples in the order of their log times `l` (stable, as the per-topic lists).
    fn sort_by_log_time(&mut self, l: &[u64]) {
        fn permute<T: Clone>(v: &mut Vec<T>, l: &[u64]) {
            let mut order: Vec<usize> = (0..v.len()).collect();
            order.sort_by_key(|i| l.get(*i).copied().unwrap_or(u64::MAX));
            *v = order.iter().map(|i| v[*i].clone()).collect();
        }
        match self {
            Samples::Poses(v) => permute(v, l),
            Samples::Gripper { samples, .. } => permute(samples, l),
        }
    }
}

/// Raw samples of one track before rebasing: (stamp ns, value).
struct Raw<T> {
    what: String,
    topic: String,
    samples: Vec<(i64, T)>,
}

fn stamp_or_log(stamp_ns: i64, log_time: u64, zero_stamps: &mut usize) -> i64 {
    if stamp_ns == 0 {
        *zero_stamps += 1;
        i64::try_from(log_time).unwrap_or(i64::MAX)
    } else {
        stamp_ns
    }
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

    fn pose_track(&mut self, raw: &mut Raw<RosPose>, origin: i64) -> Result<PoseTrack> {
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
) -> Result<Episode> {
    let mut cx = Ctx {
        path,
        report: ReadReport {
            complete: scan.complete,
            damage: scan.damage.clone(),
            chunks: scan.chunks_kept,
            messages_total: scan.messages.len(),
            ..Default::default()
        },
    };
    if !scan.complete {
        let d = scan.damage.clone().unwrap_or_default();
        cx.warn(format!(
            "damaged or unfinished file recovered: kept {} messages from {} complete chunks ({d})",
            scan.messages.len(),
            scan.chunks_kept
        ));
    }
    let (channel_topic, ignored) = ByTopic::check(path, scan, map)?;
    cx.report.ignored_topics = ignored;
    let mut zero_stamps = 0usize;
    let mut wants: Vec<(String, Reading, &[String])> = Vec::new();
    for t in map.arms.values() {
        wants.push((t.ee_pose.clone(), Reading::Pose, &[]));
        wants.push((t.gripper.clone(), Reading::GripperSum, &t.gripper_joints));
    }
    for src in map.objects.values() {
        if let ObjectSource::Pose { topic } = src {
            wants.push((topic.clone(), Reading::Pose, &[]));
        }
    }
    let mut decoded = decode_in_file_order(path, scan, &channel_topic, &wants, &mut zero_stamps);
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
        let g_what = format!("arm {arm} gripper");
        if !by.present(&t.gripper) {
            return Err(cx.missing(&t.gripper, &g_what, "is not in the file"));
        }
        let mut lacking = 0usize;
        let mut samples = Vec::new();
        if let Samples::Gripper {
            samples: s,
            lacking: l,
        } = take(&t.gripper, Reading::GripperSum)?
        {
            samples = s;
            lacking = l;
        }
        if samples.is_empty() {
            let problem = format!(
                "has no message with all of the joints {:?}",
                t.gripper_joints
            );
            return Err(cx.missing(&t.gripper, &g_what, &problem));
        }
        if lacking > 0 {
            cx.warn(format!(
                "{g_what}: topic {}: skipped {lacking} messages lacking joints {:?}",
                t.gripper, t.gripper_joints
            ));
        }
        arm_raw.push((
            arm.clone(),
            ee,
            Raw {
                what: g_what,
                topic: t.gripper.clone(),
                samples,
            },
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
                        g.samples.first().map(|s| s.0),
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
        let ee_track = cx.pose_track(ee, origin)?;
        let (t, v) = cx.finish_raw(g, origin);
        let gripper = ScalarTrack { t, v };
        gripper
            .validate(&g.what)
            .map_err(|source| RecorderError::InvalidData {
                path: path.to_path_buf(),
                topic: g.topic.clone(),
                source,
            })?;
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
        frames.insert(name.clone(), cx.pose_track(raw, origin)?);
    }
    let demo = Demonstration {
        arms,
        frames,
        ground_truth: match ground_truth(path, scan)? {
            Some(gt) => Some(gt),
            None => ground_truth_topic(path, scan, map, origin)?,
        },
    };
    Ok(Episode {
        path: path.to_path_buf(),
        demo,
        meta,
        status: None,
        topics: map.clone(),
        time_origin_ns: origin,
        report: cx.report,
    })
}
