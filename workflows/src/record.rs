//! A live recording session over ROS 2: wait for the topics, start, save, discard, re-record,
//! with the silent-topic outcome as a value the front end reports once.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use dynamac_core::Control;
use dynamac_recorder::live::{DdsOptions, Health, LiveConfig, LiveRecorder, SavedEpisode};
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, RecorderError, TopicMap};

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
}

impl RecordSetup {
    /// The dataset configuration this setup asks for, checked against an existing dataset's.
    pub fn config(&self) -> Result<DatasetConfig> {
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
            (None, Ok(t), _) => t.objects(),
            (None, Err(_), Some(e)) => e.frames.clone(),
            (None, Err(_), None) => Vec::new(),
        };
        let objs: Vec<&str> = objects.iter().map(String::as_str).collect();
        let mut topics = TopicMap::from_preset(&self.preset, &[], &objs)?;
        if self.ground_truth {
            topics.ground_truth = Some(dynamac_recorder::GROUND_TRUTH_TOPIC.into());
        }
        let rate = existing.as_ref().map_or(self.rate_hz, |e| e.rate_hz);
        Ok(DatasetConfig::new(&task, rate, topics))
    }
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

/// A recording session on one dataset.
#[derive(Debug)]
pub struct Session {
    rec: LiveRecorder,
    meta: EpisodeMeta,
    saved: usize,
}

impl Session {
    /// Opens (or creates) the dataset and subscribes to its topics.
    pub fn open(setup: &RecordSetup, dds: DdsOptions, operator: &str) -> Result<Self> {
        let config = setup.config()?;
        let ds = dataset::open_or_create(&setup.dataset, &config)?;
        let rec = LiveRecorder::start(
            ds,
            LiveConfig {
                dds,
                ..LiveConfig::default()
            },
        )?;
        let mut meta = EpisodeMeta::new(&config.task, &config.topics);
        meta.operator = operator.into();
        Ok(Self {
            rec,
            meta,
            saved: 0,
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
            if silent.is_empty() {
                return Ok(());
            }
            if control.is_cancelled() {
                return Err(Error::Cancelled);
            }
            if t0.elapsed() > timeout {
                return Err(Error::SilentTopics {
                    waited_s: timeout.as_secs_f64(),
                    topics: silent,
                });
            }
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
        self.start_episode()?;
        let started = Instant::now();
        let mut last = Instant::now();
        while started.elapsed() < length && !control.is_cancelled() {
            std::thread::sleep(Duration::from_millis(20));
            if last.elapsed() >= Duration::from_secs(1) {
                last = Instant::now();
                on_status(&self.rec.health());
            }
        }
        self.save()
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
