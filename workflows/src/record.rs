//! A live recording session over ROS 2: wait for the topics, start, save, discard, re-record,
//! with the silent-topic outcome as a value the front end reports once.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use std::collections::VecDeque;

use dynamac_core::Control;
use dynamac_recorder::live::{DdsOptions, Health, LiveConfig, LiveRecorder, SavedEpisode};
use dynamac_recorder::{
    CalibrationFile, DatasetConfig, DatasetDir, EpisodeMarker, EpisodeMeta, MarkerEvent,
    RecorderError, TASK_TOPIC, TaskAnnouncement,
};

use crate::dataset;
use crate::{Error, Result};

/// What to record into.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSetup {
    /// Dataset folder (created if absent; an existing one must have the same setup).
    pub dataset: PathBuf,
    /// Topic-map preset (`franka-bimanual`, `franka-single`).
    pub preset: String,
    /// Task (default: the existing dataset's). For a dynamac-sim task its objects are the
    /// frames unless `objects` is given.
    pub task: Option<String>,
    /// Object (frame) names.
    pub objects: Option<Vec<String>>,
    /// Control rate of a new dataset, Hz.
    pub rate_hz: f64,
    /// Also record a simulator's ground truth ([`dynamac_recorder::GROUND_TRUTH_TOPIC`]).
    pub ground_truth: bool,
    /// Explicit base calibrations (`[bases.<arm>]`), over the preset's and `/tf_static`
    /// (see [`dynamac_recorder::calibration`]).
    pub calibration: Option<PathBuf>,
    /// Follow `/clock`: `--duration` counts simulated seconds.
    pub use_sim_time: bool,
}

/// How long a new dataset's recorder listens at most for the robot side's task announcement
/// on [`TASK_TOPIC`] (transient-local: it arrives as soon as discovery has matched).
pub const ANNOUNCE_WAIT: Duration = Duration::from_millis(1500);

/// After the robot's first pose has arrived, how much longer an announcement is waited for:
/// a robot side that announces does so from the same participant, discovered by then.
pub const ANNOUNCE_AFTER_POSE: Duration = Duration::from_millis(200);

/// Listens on [`TASK_TOPIC`] for an announcement of `task`: until it comes, or
/// [`ANNOUNCE_AFTER_POSE`] after the first message on one of `poses` (the robot is up and
/// did not announce), or `wait`.
pub fn announced(
    dds: &DdsOptions,
    task: &str,
    poses: &[String],
    wait: Duration,
) -> Result<Option<TaskAnnouncement>> {
    use dynamac_recorder::live::{Payload, SubQos, TopicSubscriber};
    use dynamac_recorder::msg::MsgType;
    let mut topics = vec![(TASK_TOPIC.to_string(), MsgType::String, SubQos::Latched)];
    topics.extend(
        poses
            .iter()
            .map(|t| (t.clone(), MsgType::PoseStamped, SubQos::Stream)),
    );
    let sub = TopicSubscriber::with_qos(dds, "dynamac_recorder_task", &topics)?;
    let t0 = Instant::now();
    let mut found = None;
    let mut robot_up: Option<Instant> = None;
    while found.is_none()
        && t0.elapsed() < wait
        && robot_up.is_none_or(|t| t.elapsed() < ANNOUNCE_AFTER_POSE)
    {
        sub.drain(&mut |topic, p| match p {
            Payload::Text(m) if topic == TASK_TOPIC => match TaskAnnouncement::parse(&m.data) {
                Ok(a) if a.task == task => found = Some(a),
                Ok(a) => {
                    tracing::info!(announced = %a.task, wanted = %task, "another task announced")
                }
                Err(e) => tracing::warn!("{e}"),
            },
            Payload::Pose(_) => {
                robot_up.get_or_insert_with(Instant::now);
            }
            _ => {}
        });
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(found)
}

impl RecordSetup {
    /// The dataset configuration this setup asks for, checked against an existing dataset's.
    pub fn config(&self) -> Result<DatasetConfig> {
        self.config_with(None)
    }

    /// [`RecordSetup::config`] with the robot side's announcement of the task: its objects
    /// and arms are the dataset's (a DynaBench task of the same name is not consulted: the
    /// robot on the wire says what it tracks).
    pub fn config_with(&self, announced: Option<&TaskAnnouncement>) -> Result<DatasetConfig> {
        let existing = if dataset::exists(&self.dataset) {
            Some(DatasetDir::open(&self.dataset)?.config())
        } else {
            None
        };
        let task = match (&self.task, &existing) {
            (Some(t), _) => t.clone(),
            (None, Some(e)) => e.task.clone(),
            (None, None) => {
                return Err(Error::Invalid {
                    field: "task",
                    problem: format!(
                        "{} is not a dataset yet: give a task to create it",
                        self.dataset.display()
                    ),
                });
            }
        };
        let objects: Vec<String> = match (&self.objects, dynamac_sim::task(&task), &existing) {
            (Some(o), ..) => o.clone(),
            (None, ..) if announced.is_some() => {
                announced.map(|a| a.objects.clone()).unwrap_or_default()
            }
            (None, Ok(t), _) => t.objects(),
            (None, Err(_), Some(e)) => e.frames.clone(),
            (None, Err(_), None) => Vec::new(),
        };
        let objs: Vec<&str> = objects.iter().map(String::as_str).collect();
        let arms: Vec<&str> = announced
            .map(|a| a.arms.iter().map(String::as_str).collect())
            .unwrap_or_default();
        let mut topics = crate::deploy::node::load_preset(&self.preset)?.topic_map(&arms, &objs)?;
        if let Some(path) = &self.calibration {
            let cal = CalibrationFile::load(path)?;
            cal.check_arms(path, &topics.arm_names())?;
            topics.bases.extend(cal.bases);
        }
        if self.ground_truth {
            topics.ground_truth = Some(dynamac_recorder::GROUND_TRUTH_TOPIC.into());
        }
        let rate = existing.as_ref().map_or(self.rate_hz, |e| e.rate_hz);
        Ok(DatasetConfig::new(&task, rate, topics))
    }
}

/// Writes an announcement's symmetries as the dataset's declarations, unless the dataset
/// already has an `annotations.toml` (a person's file is never overwritten).
fn declare(ds: &DatasetDir, a: &TaskAnnouncement) -> Result<()> {
    let path = ds.annotations_path();
    if path.exists() {
        return Ok(());
    }
    let decl = dynamac_trainer::Overrides {
        symmetries: a.symmetries.clone(),
        jaw_symmetry: a.jaw_symmetry,
        ..Default::default()
    };
    let text = toml::to_string(&decl).map_err(|e| Error::Serialise {
        path: path.clone(),
        what: "the announced task's declarations",
        problem: e.to_string(),
    })?;
    tracing::info!(source = %a.source, task = %a.task, "declarations from the task announcement");
    dynamac_core::write_atomic(&path, text.as_bytes())
        .map_err(|e| Error::io(path, "writing", e.into()))
}

/// How [`Session::save`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Saved {
    /// The episode is in the dataset.
    Episode(SavedEpisode),
    /// A required topic delivered nothing: the file went to `discarded/`.
    Discarded {
        /// Where the file is now.
        path: PathBuf,
        /// The silent topics.
        silent: Vec<String>,
    },
}

/// How [`Session::record_marked`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Marked {
    /// The episode between a start and an end marker was saved (or discarded for a silent
    /// topic, as [`Session::save`] does).
    Saved(Saved),
    /// Required topics began only after the start marker (they were still being discovered):
    /// the file went to `discarded/`.
    Late {
        /// Where the file is now.
        path: PathBuf,
        /// The late topics.
        topics: Vec<String>,
        /// How late the latest began, seconds.
        late_s: f64,
    },
}

/// Something [`Session::record_marked`] tells while it waits or records.
#[derive(Debug, Clone, PartialEq)]
pub enum MarkedEvent<'a> {
    /// No start marker yet (about every 5 s).
    Waiting,
    /// A start marker began an episode.
    Started(&'a EpisodeMarker),
    /// The health while recording (about once a second).
    Recording(&'a Health),
    /// A marker that did not fit (an end without its start: the start was published before
    /// this recorder subscribed; a start while recording: the end was lost, and the
    /// unfinished episode went to `discarded/`).
    Ignored(String),
}

/// A recording session on one dataset.
#[derive(Debug)]
pub struct Session {
    rec: LiveRecorder,
    meta: EpisodeMeta,
    saved: usize,
    /// Markers taken from the recorder and not yet acted on.
    markers: VecDeque<EpisodeMarker>,
    /// The markers last acted on: a copy of one (a robot side re-sends its start while a
    /// recorder may still be discovering it) is ignored.
    acted: Vec<EpisodeMarker>,
    use_sim_time: bool,
}

/// How long (wall time) an episode's end waits for every required topic to deliver a message
/// stamped at its end marker; after it, the episode is saved with what arrived.
pub const END_WAIT: Duration = Duration::from_secs(2);

impl Session {
    /// Opens (or creates) the dataset and subscribes to its topics. A new dataset of a named
    /// task without `objects` first listens for the robot side's announcement of the task
    /// ([`announced`]: until the robot's first pose and 200 ms more, at most
    /// [`ANNOUNCE_WAIT`]): its objects become the dataset's frames and
    /// its symmetries the dataset's declarations in `annotations.toml` (never over a file
    /// that is there), so `dynamac train DATASET` uses them.
    pub fn open(setup: &RecordSetup, dds: DdsOptions, operator: &str) -> Result<Self> {
        let announcement = match (&setup.task, &setup.objects) {
            (Some(task), None) if !dataset::exists(&setup.dataset) => {
                let poses: Vec<String> = crate::deploy::node::load_preset(&setup.preset)?
                    .topic_map(&[], &[])?
                    .arms
                    .values()
                    .map(|t| t.ee_pose.clone())
                    .collect();
                announced(&dds, task, &poses, ANNOUNCE_WAIT)?
            }
            _ => None,
        };
        let config = setup.config_with(announcement.as_ref())?;
        let ds = dataset::open_or_create(&setup.dataset, &config)?;
        if let Some(a) = &announcement {
            declare(&ds, a)?;
        }
        let rec = LiveRecorder::start(
            ds,
            LiveConfig {
                dds,
                use_sim_time: setup.use_sim_time,
                ..LiveConfig::default()
            },
        )?;
        let mut meta = EpisodeMeta::new(&config.task, &config.topics);
        meta.operator = operator.into();
        Ok(Self {
            rec,
            meta,
            saved: 0,
            markers: VecDeque::new(),
            acted: Vec::new(),
            use_sim_time: setup.use_sim_time,
        })
    }

    /// The dataset being recorded into.
    pub fn dataset(&self) -> &DatasetDir {
        self.rec.dataset()
    }

    /// The dataset's folder.
    pub fn root(&self) -> &Path {
        self.rec.dataset().root()
    }

    /// Every topic's rate, age and drops now.
    pub fn health(&self) -> Health {
        self.rec.health()
    }

    /// The robot as its newest messages show it (poses, grippers, objects).
    pub fn latest_poses(&self) -> dynamac_recorder::live::LivePoses {
        self.rec.latest_poses()
    }

    /// Whether an episode is being recorded.
    pub fn is_recording(&self) -> bool {
        self.rec.is_recording()
    }

    /// Episodes saved in this session (less those discarded again).
    pub fn saved(&self) -> usize {
        self.saved
    }

    /// Waits until every required topic is alive. `on_waiting` gets the silent topics about
    /// once a second. Fails with [`Error::SilentTopics`] after `timeout`, or
    /// [`Error::Cancelled`].
    pub fn wait_for_topics(
        &self,
        timeout: Duration,
        control: Control<'_>,
        on_waiting: &mut dyn FnMut(&[String]),
    ) -> Result<()> {
        let t0 = Instant::now();
        let mut last = Instant::now();
        loop {
            let silent = self.rec.health().silent_required;
            // Every arm's base must be known too (its /tf_static may come a moment later).
            let uncalibrated = self.rec.calibration_problems();
            if silent.is_empty() && uncalibrated.is_empty() {
                return Ok(());
            }
            if control.is_cancelled() {
                return Err(Error::Cancelled);
            }
            if t0.elapsed() > timeout {
                if silent.is_empty() {
                    return Err(Error::Invalid {
                        field: "calibration",
                        problem: uncalibrated.join("; "),
                    });
                }
                return Err(Error::SilentTopics {
                    waited_s: timeout.as_secs_f64(),
                    topics: silent,
                });
            }
            let mut silent = silent;
            silent.extend(uncalibrated);
            if last.elapsed() >= Duration::from_secs(1) {
                last = Instant::now();
                on_waiting(&silent);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Starts an episode; refused while a required topic is silent (it could not be trained
    /// on).
    pub fn start_episode(&mut self) -> Result<PathBuf> {
        let silent = self.rec.health().silent_required;
        if !silent.is_empty() {
            return Err(Error::SilentTopics {
                waited_s: 0.0,
                topics: silent,
            });
        }
        Ok(self.rec.start_episode(&self.meta)?)
    }

    /// Stops the episode and adds it to the dataset, or moves it to `discarded/` when a
    /// required topic delivered nothing.
    pub fn save(&mut self) -> Result<Saved> {
        match self.rec.stop_and_save() {
            Ok(s) => {
                self.saved += 1;
                Ok(Saved::Episode(s))
            }
            Err(RecorderError::SilentTopics { path, topics }) => Ok(Saved::Discarded {
                path,
                silent: topics,
            }),
            Err(e) => Err(e.into()),
        }
    }

    /// Throws away the episode being recorded, or else the last one saved (to `discarded/`,
    /// never deleted). Returns the file name, `None` when there was nothing to discard.
    pub fn discard(&mut self) -> Result<Option<String>> {
        let was_recording = self.rec.is_recording();
        let gone = self.rec.discard()?;
        if !was_recording && gone.is_some() {
            self.saved = self.saved.saturating_sub(1);
        }
        Ok(gone)
    }

    /// Discards the current or last episode and starts a new one.
    pub fn rerecord(&mut self) -> Result<(Option<String>, PathBuf)> {
        let gone = self.discard()?;
        Ok((gone, self.start_episode()?))
    }

    /// Records one episode of `length` (shorter when cancelled) and saves it. `on_status`
    /// sees the health about once a second.
    pub fn record_for(
        &mut self,
        length: Duration,
        control: Control<'_>,
        on_status: &mut dyn FnMut(&Health),
    ) -> Result<Saved> {
        // In sim time the length is simulated seconds: /clock, not the wall clock, says
        // when it has passed (a twin running 8x faster than real time, or paused).
        let sim_start = if self.use_sim_time {
            Some(self.wait_for_clock(control)?)
        } else {
            None
        };
        self.start_episode()?;
        let started = Instant::now();
        let mut last = Instant::now();
        let elapsed = |rec: &LiveRecorder| match sim_start {
            Some(t0) => {
                Duration::from_nanos(u64::try_from(rec.sim_now().unwrap_or(t0) - t0).unwrap_or(0))
            }
            None => started.elapsed(),
        };
        while elapsed(&self.rec) < length && !control.is_cancelled() {
            std::thread::sleep(Duration::from_millis(5));
            if last.elapsed() >= Duration::from_secs(1) {
                last = Instant::now();
                on_status(&self.rec.health());
            }
        }
        self.save()
    }

    /// The newest /clock (ns), waiting for a first one (`--use-sim-time` without a
    /// simulator publishing /clock would otherwise never end an episode).
    fn wait_for_clock(&self, control: Control<'_>) -> Result<i64> {
        let t0 = Instant::now();
        loop {
            if let Some(t) = self.rec.sim_now() {
                return Ok(t);
            }
            if control.is_cancelled() {
                return Err(Error::Cancelled);
            }
            if t0.elapsed() > Duration::from_secs(10) {
                return Err(Error::Invalid {
                    field: "use_sim_time",
                    problem: "no /clock (rosgraph_msgs/msg/Clock) arrived in 10 s: is the \
                              simulator running, or drop --use-sim-time"
                        .into(),
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Records one episode cut by markers on [`dynamac_recorder::EPISODE_TOPIC`]: waits for a
    /// start (markers that arrived earlier, even while the topics were being discovered,
    /// are kept and acted on now), records every message stamped from the start marker's
    /// stamp on (those received before are in the recorder's pre-roll), leaves out those
    /// stamped after the end marker's, and saves. Cancelled while recording, the unfinished
    /// episode goes to `discarded/` and [`Error::Cancelled`] is returned.
    pub fn record_marked(
        &mut self,
        control: Control<'_>,
        on_event: &mut dyn FnMut(MarkedEvent<'_>),
    ) -> Result<Marked> {
        let mut last = Instant::now();
        let mut ending: Option<(i64, Instant)> = None;
        loop {
            if control.is_cancelled() {
                if self.rec.is_recording() {
                    let gone = self.rec.discard()?;
                    tracing::info!(file = ?gone, "cancelled: the unfinished episode was discarded");
                }
                return Err(Error::Cancelled);
            }
            self.markers.extend(self.rec.take_markers());
            if ending.is_none()
                && let Some(m) = self.markers.pop_front()
            {
                if self.acted.contains(&m) {
                    continue;
                }
                self.acted.push(m);
                if self.acted.len() > 16 {
                    self.acted.remove(0);
                }
                match (m.event, self.rec.is_recording()) {
                    (MarkerEvent::Start, false) => {
                        self.rec.start_episode_at(&self.meta, m.stamp_ns)?;
                        on_event(MarkedEvent::Started(&m));
                    }
                    (MarkerEvent::Start, true) => {
                        let gone = self.rec.discard()?;
                        on_event(MarkedEvent::Ignored(format!(
                            "episode {}: a start while recording (the last end marker was \
                             lost); the unfinished episode {} went to discarded/",
                            m.episode,
                            gone.unwrap_or_default()
                        )));
                        self.rec.start_episode_at(&self.meta, m.stamp_ns)?;
                        on_event(MarkedEvent::Started(&m));
                    }
                    (MarkerEvent::End, true) => {
                        self.rec.end_at(m.stamp_ns)?;
                        ending = Some((m.stamp_ns, Instant::now()));
                    }
                    (MarkerEvent::End, false) => on_event(MarkedEvent::Ignored(format!(
                        "episode {}: an end without its start (the start was published \
                         before this recorder subscribed): not recorded",
                        m.episode
                    ))),
                }
                continue;
            }
            if let Some((end, at)) = ending
                && (self.rec.required_reached(end) || at.elapsed() > END_WAIT)
            {
                return match self.rec.stop_and_save() {
                    Ok(s) => {
                        self.saved += 1;
                        Ok(Marked::Saved(Saved::Episode(s)))
                    }
                    Err(RecorderError::SilentTopics { path, topics }) => {
                        Ok(Marked::Saved(Saved::Discarded {
                            path,
                            silent: topics,
                        }))
                    }
                    Err(RecorderError::LateTopics {
                        path,
                        topics,
                        late_s,
                    }) => Ok(Marked::Late {
                        path,
                        topics,
                        late_s,
                    }),
                    Err(e) => Err(e.into()),
                };
            }
            if self.rec.is_recording() {
                if last.elapsed() >= Duration::from_secs(1) {
                    last = Instant::now();
                    on_event(MarkedEvent::Recording(&self.rec.health()));
                }
            } else if last.elapsed() >= Duration::from_secs(5) {
                last = Instant::now();
                on_event(MarkedEvent::Waiting);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// The file name of the last episode this session saved (cleared by a discard).
    pub fn last_saved(&self) -> Option<&str> {
        self.rec.last_saved()
    }

    /// Saves the episode in progress (if any) and stops the threads.
    pub fn finish(mut self) -> Result<Option<Saved>> {
        let last = if self.rec.is_recording() {
            Some(self.save()?)
        } else {
            None
        };
        self.rec.close();
        Ok(last)
    }
}

pub use crate::keys::{Action, Key, action};
