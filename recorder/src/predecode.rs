//! Decoding the pose and gripper topics while the file is scanned, so that their payloads
//! are never held.
//!
//! An episode at 1 kHz holds ~550k such messages, ~48 MB of payloads and ~31 MB of message
//! records; kept until the scan ends, they were two thirds of what opening a dataset took in
//! memory (docs/perf.md). Decoded as each chunk is read, an episode holds only its samples.
//!
//! The same [`TopicDecoders`] decode the messages a scan kept (a file whose topic map is not
//! known before its first message), so both ways give the same samples, errors and counts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{RecorderError, Result};
use crate::msg::{JointState, MESSAGE_ENCODING, MsgType, PoseStamped, RosPose};
use crate::topics::{ObjectSource, TopicMap};

/// How a topic is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Reading {
    /// `PoseStamped`: stamp and pose.
    Pose,
    /// `JointState`: stamp and the sum of the arm's gripper joints.
    GripperSum,
}

impl Reading {
    /// The message type a topic read so has.
    fn msg_type(self) -> MsgType {
        match self {
            Reading::Pose => MsgType::PoseStamped,
            Reading::GripperSum => MsgType::JointState,
        }
    }
}

/// The samples of one topic read as a [`Reading`]: (header stamp, or log time when the
/// stamp is zero, in ns; value).
pub(crate) enum Samples {
    Poses(Vec<(i64, RosPose)>),
    Gripper {
        samples: Vec<(i64, f64)>,
        /// Messages without every gripper joint.
        lacking: usize,
    },
}

/// A topic's samples, or its first decoding error.
pub(crate) type Decoded = Result<Samples>;

/// One topic to decode and how.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Want {
    pub topic: String,
    pub reading: Reading,
    /// The gripper joints summed ([`Reading::GripperSum`]).
    pub joints: Vec<String>,
}

/// The topics of `map` read by decoding in file order: every arm's pose and gripper, and the
/// objects published as poses (TF topics are read per topic).
pub(crate) fn wants_of(map: &TopicMap) -> Vec<Want> {
    let mut wants = Vec::new();
    for t in map.arms.values() {
        wants.push(Want {
            topic: t.ee_pose.clone(),
            reading: Reading::Pose,
            joints: Vec::new(),
        });
        if let Some(g) = &t.gripper {
            wants.push(Want {
                topic: g.clone(),
                reading: Reading::GripperSum,
                joints: t.gripper_joints.clone(),
            });
        }
    }
    for src in map.objects.values() {
        if let ObjectSource::Pose { topic } = src {
            wants.push(Want {
                topic: topic.clone(),
                reading: Reading::Pose,
                joints: Vec::new(),
            });
        }
    }
    wants
}

/// The decoding state of one [`Want`].
struct WantState {
    /// Messages of the topic seen so far (the index an error names).
    index: usize,
    samples: Decoded,
    /// Log times of the kept samples, to sort them when the file is out of log-time order.
    log_times: Vec<u64>,
    in_order: bool,
}

/// Several topics decoded from their messages fed in file order, each into the samples it
/// is read for; a topic's first error is kept for it, so each caller still sees the error of
/// its own topic when it asks for it.
pub(crate) struct TopicDecoders {
    path: PathBuf,
    wants: Vec<Want>,
    /// Distinct topics; each want reads one.
    topics: Vec<String>,
    want_topic: Vec<usize>,
    states: Vec<WantState>,
    zero_stamps: usize,
    /// Messages fed.
    fed: usize,
}

impl TopicDecoders {
    pub fn new(path: &Path, wants: Vec<Want>) -> Self {
        let mut topics: Vec<String> = wants.iter().map(|w| w.topic.clone()).collect();
        topics.sort();
        topics.dedup();
        let want_topic = wants
            .iter()
            .map(|w| {
                topics
                    .iter()
                    .position(|t| *t == w.topic)
                    .unwrap_or(usize::MAX)
            })
            .collect();
        let states = wants
            .iter()
            .map(|w| WantState {
                index: 0,
                samples: Ok(match w.reading {
                    Reading::Pose => Samples::Poses(Vec::new()),
                    Reading::GripperSum => Samples::Gripper {
                        samples: Vec::new(),
                        lacking: 0,
                    },
                }),
                log_times: Vec::new(),
                in_order: true,
            })
            .collect();
        Self {
            path: path.to_path_buf(),
            wants,
            topics,
            want_topic,
            states,
            zero_stamps: 0,
            fed: 0,
        }
    }

    pub fn wants(&self) -> &[Want] {
        &self.wants
    }

    /// The slot of `topic`, if it is decoded.
    pub fn slot(&self, topic: &str) -> Option<usize> {
        self.topics.iter().position(|t| t == topic)
    }

    /// Whether a channel of `topic` with schema `schema` and `encoding` is one these
    /// decoders read: its topic is wanted, and with the type and encoding its wants expect.
    /// (A channel that is not is left to the reader's channel check, which names the problem.)
    pub fn accepts(&self, topic: &str, schema: &str, encoding: &str) -> Option<usize> {
        let slot = self.slot(topic)?;
        let typed = self
            .wants
            .iter()
            .filter(|w| w.topic == topic)
            .all(|w| MsgType::from_name(schema) == Some(w.reading.msg_type()));
        (typed && encoding == MESSAGE_ENCODING).then_some(slot)
    }

    /// Makes room for `n` more messages of topic `slot`.
    pub fn reserve(&mut self, slot: usize, n: usize) {
        for (st, _) in self
            .states
            .iter_mut()
            .zip(&self.want_topic)
            .filter(|(_, t)| **t == slot)
        {
            st.log_times.reserve(n);
            match &mut st.samples {
                Ok(Samples::Poses(v)) => v.reserve(n),
                Ok(Samples::Gripper { samples, .. }) => samples.reserve(n),
                Err(_) => {}
            }
        }
    }

    /// Decodes one message of topic `slot`.
    pub fn feed(&mut self, slot: usize, log_time: u64, data: &[u8]) {
        self.fed += 1;
        let zero_stamps = &mut self.zero_stamps;
        for ((st, want), _) in self
            .states
            .iter_mut()
            .zip(&self.wants)
            .zip(&self.want_topic)
            .filter(|(_, t)| **t == slot)
        {
            let Ok(samples) = &mut st.samples else {
                continue;
            };
            let r = match samples {
                Samples::Poses(v) => PoseStamped::stamp_and_pose(data).map(|(s, p)| {
                    v.push((stamp_or_log(s.as_nanos(), log_time, zero_stamps), p));
                    true
                }),
                Samples::Gripper { samples, lacking } => {
                    JointState::stamp_and_position_sum(data, &want.joints).map(|(s, sum)| match sum
                    {
                        Some(x) => {
                            samples.push((stamp_or_log(s.as_nanos(), log_time, zero_stamps), x));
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
                Ok(true) => {
                    if st.log_times.last().is_some_and(|l| log_time < *l) {
                        st.in_order = false;
                    }
                    st.log_times.push(log_time);
                }
                Ok(false) => {}
                Err(source) => {
                    st.samples = Err(RecorderError::Cdr {
                        path: self.path.clone(),
                        topic: want.topic.clone(),
                        index: st.index,
                        log_time_ns: log_time,
                        source,
                    })
                }
            }
            st.index += 1;
        }
    }

    /// Messages fed so far.
    pub fn fed(&self) -> usize {
        self.fed
    }

    /// Per (topic, reading), the samples in log-time order (stable for equal log times, as
    /// the file's order), and how many stamps were zero and replaced by the log time.
    pub fn finish(self) -> (BTreeMap<(String, Reading), Decoded>, usize) {
        let out = self
            .wants
            .into_iter()
            .zip(self.states)
            .map(|(w, st)| {
                let mut samples = st.samples;
                if !st.in_order
                    && let Ok(s) = &mut samples
                {
                    s.sort_by_log_time(&st.log_times);
                }
                ((w.topic, w.reading), samples)
            })
            .collect();
        (out, self.zero_stamps)
    }
}

impl Samples {
    /// Puts samples in the order of their log times `l` (stable).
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

/// A header stamp in ns, or the log time when the publisher left it zero (counted).
pub(crate) fn stamp_or_log(stamp_ns: i64, log_time: u64, zero_stamps: &mut usize) -> i64 {
    if stamp_ns == 0 {
        *zero_stamps += 1;
        i64::try_from(log_time).unwrap_or(i64::MAX)
    } else {
        stamp_ns
    }
}
