//! Recording from the built-in sim robot: a [`LiveSim`] run in real time on its own thread,
//! driven by the task's expert or by teleoperation, saving episodes into a dataset with the
//! check of [`crate::check`].
//!
//! Why a thread of its own: the world must keep its clock whatever the front end does. A
//! window that stalls for a second loses no step of the recording; it only draws a later
//! snapshot.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use dynamac_core::{Demonstration, Pose};
use dynamac_recorder::{DatasetDir, EpisodeEntry, EpisodeMeta};
use dynamac_sim::{CONTROL_DT, CONTROL_EVERY, DT, Driver, LiveSim};
use dynamac_trainer::config::SegmentationConfig;

use crate::check::{Verdict, check_episode};
use crate::teleop::{Teleop, TeleopInput};
use crate::{Error, Result};
use dynamac_safety::{GateCommand, Proposed, SafetyConfig, SafetyLayer};

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSessionSpec {
    /// dynamac-sim task.
    pub task: String,
    /// Seed of the scenes.
    pub seed: u64,
    /// Dataset folder episodes are saved into (created for the task when absent).
    pub dataset: PathBuf,
    /// Who is recording, written into each episode.
    pub operator: String,
    /// Simulated seconds per wall-clock second (1 = real time).
    pub speed: f64,
}

/// Live statistics of one recorded stream.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamStats {
    /// What it is, for people (`left · end-effector pose`).
    pub label: String,
    /// The topic it is written as in the episode file.
    pub topic: String,
    /// Samples per second of simulated time, measured over the last wall-clock second (the
    /// wall rate divided by the session's speed).
    pub rate_hz: f64,
    /// Seconds since the last sample.
    pub age_s: f64,
    /// Steps the thread ran late for (more than one step behind the clock).
    pub late_steps: u64,
}

/// The world and the session as of the last step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// Simulated time of the scene, seconds.
    pub t: f64,
    /// Index of the scene shown.
    pub scene: u64,
    /// Whether an episode is being recorded, and by whom it is driven.
    pub recording: Option<Driver>,
    /// Seconds recorded so far.
    pub recorded_s: f64,
    /// The expert finished its script (the operator may stop).
    pub expert_done: bool,
    /// End-effector pose per arm.
    pub ee: BTreeMap<String, Pose>,
    /// Gripper opening per arm, metres.
    pub gripper: BTreeMap<String, f64>,
    /// Pose of every frame.
    pub frames: BTreeMap<String, Pose>,
    /// Per stream statistics.
    pub streams: Vec<StreamStats>,
    /// Episodes in the dataset.
    pub episodes: usize,
    /// Whether teleoperation is enabled right now (deadman held, input fresh).
    pub teleop_enabled: bool,
}

/// What happened to an episode.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Saved, with its check.
    Saved {
        /// The dataset entry.
        entry: EpisodeEntry,
        /// The check against the other episodes.
        verdict: Verdict,
    },
    /// Discarded by the operator.
    Discarded,
    /// Something failed; the message names the file.
    Failed(String),
}

enum Request {
    Start(Driver),
    Stop,
    Discard,
    Teleop(Box<Teleop>),
    Input(TeleopInput),
    Shutdown,
}

/// A running sim-robot session.
#[derive(Debug)]
pub struct SimSession {
    tx: Sender<Request>,
    outcomes: Receiver<Outcome>,
    shared: Arc<Mutex<Snapshot>>,
    handle: Option<JoinHandle<()>>,
    dataset: PathBuf,
}

fn lock(m: &Mutex<Snapshot>) -> std::sync::MutexGuard<'_, Snapshot> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl SimSession {
    /// Opens (or creates) the dataset and starts the world's thread; nothing records until
    /// [`SimSession::start`].
    pub fn spawn(spec: SimSessionSpec) -> Result<Self> {
        if !(spec.speed > 0.0 && spec.speed.is_finite()) {
            return Err(Error::Invalid {
                field: "speed",
                problem: format!("{} is not a positive number", spec.speed),
            });
        }
        let task = dynamac_sim::task(&spec.task)?;
        let live = LiveSim::new(task, spec.seed)?;
        let dir = open_dataset(&spec.dataset, &live)?;
        let demos: Vec<Demonstration> = dir
            .load_demonstrations()?
            .into_iter()
            .map(|(_, d)| d)
            .collect();
        let shared = Arc::new(Mutex::new(Snapshot::default()));
        let (tx, rx) = mpsc::channel();
        let (otx, outcomes) = mpsc::channel();
        let worker = Worker {
            streams: stream_names(&live, &dir),
            live,
            dir,
            demos,
            operator: spec.operator.clone(),
            teleop: None,
            safety: None,
            shared: Arc::clone(&shared),
            outcomes: otx,
            speed: spec.speed,
        };
        // The scene as it stands, before the first physics step: a window that asks at once
        // sees the robot, not an empty snapshot (the Teleoperate test read the arm's pose
        // three frames after connecting, before a loaded machine had run the thread).
        worker.publish(&Clock::default());
        let handle = std::thread::Builder::new()
            .name("dynamac-sim-robot".into())
            .spawn(move || worker.run(rx))
            .map_err(|e| Error::io(&spec.dataset, "starting the sim-robot thread", e))?;
        Ok(Self {
            tx,
            outcomes,
            shared,
            handle: Some(handle),
            dataset: spec.dataset,
        })
    }

    /// The dataset folder.
    pub fn dataset(&self) -> &Path {
        &self.dataset
    }

    /// The latest snapshot.
    pub fn snapshot(&self) -> Snapshot {
        lock(&self.shared).clone()
    }

    /// Starts an episode.
    pub fn start(&self, driver: Driver) {
        let _ = self.tx.send(Request::Start(driver));
    }

    /// Stops and saves the episode.
    pub fn stop(&self) {
        let _ = self.tx.send(Request::Stop);
    }

    /// Drops the episode being recorded.
    pub fn discard(&self) {
        let _ = self.tx.send(Request::Discard);
    }

    /// Drives an arm by teleoperation from now on (replacing the previous settings).
    pub fn set_teleop(&self, teleop: Teleop) {
        let _ = self.tx.send(Request::Teleop(Box::new(teleop)));
    }

    /// The latest teleoperation input.
    pub fn input(&self, input: TeleopInput) {
        let _ = self.tx.send(Request::Input(input));
    }

    /// Outcomes of episodes since the last call.
    pub fn outcomes(&self) -> Vec<Outcome> {
        self.outcomes.try_iter().collect()
    }

    /// Ends the session. An episode being recorded is saved first (closing a window never
    /// loses a recording); its outcome is returned.
    pub fn shutdown(mut self) -> Vec<Outcome> {
        let _ = self.tx.send(Request::Shutdown);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        self.outcomes()
    }
}

impl Drop for SimSession {
    fn drop(&mut self) {
        let _ = self.tx.send(Request::Shutdown);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn open_dataset(path: &Path, live: &LiveSim) -> Result<DatasetDir> {
    if crate::dataset::exists(path) {
        let dir = DatasetDir::open(path)?;
        let task = live.task().name();
        if dir.config().task != task {
            return Err(Error::Invalid {
                field: "dataset",
                problem: format!(
                    "{} holds task {:?}, the sim robot plays {task:?}",
                    path.display(),
                    dir.config().task
                ),
            });
        }
        return Ok(dir);
    }
    let obs = live.observe();
    let arms: Vec<&str> = obs.ee.keys().map(String::as_str).collect();
    let objects: Vec<&str> = obs.frames.keys().map(String::as_str).collect();
    let preset = if arms.len() > 1 {
        "franka-bimanual"
    } else {
        "franka-single"
    };
    let topics = dynamac_recorder::TopicMap::from_preset(preset, &arms, &objects)?;
    let config = dynamac_recorder::DatasetConfig::new(
        live.task().name(),
        crate::sim_data::SIM_RATE_HZ,
        topics,
    );
    let dir = crate::dataset::open_or_create(path, &config)?;
    crate::sim_data::declare_task(&dir, live.task())?;
    Ok(dir)
}

/// The label of every stream the sim robot records and the topic it is written as.
fn stream_names(live: &LiveSim, dir: &DatasetDir) -> Vec<(String, String)> {
    let topics = dir.config().topics;
    let w = live.world();
    let mut out = Vec::new();
    for arm in w.arms.keys() {
        let a = topics.arms.get(arm);
        out.push((
            format!("{arm} · end-effector pose"),
            a.map(|a| a.ee_pose.clone()).unwrap_or_default(),
        ));
        if let Some(g) = a.map_or(Some(String::new()), |a| a.gripper.clone()) {
            out.push((format!("{arm} · gripper"), g));
        }
    }
    for name in w.frames().keys() {
        out.push((
            format!("{name} · object pose"),
            topics
                .objects
                .get(name)
                .map(object_topic)
                .unwrap_or_default(),
        ));
    }
    out
}

/// The topic an object is recorded from, with the child frame for `/tf`.
fn object_topic(source: &dynamac_recorder::ObjectSource) -> String {
    match source {
        dynamac_recorder::ObjectSource::Tf {
            topic, child_frame, ..
        } => {
            format!("{topic} → {child_frame}")
        }
        other => other.topic().to_string(),
    }
}

/// A started safety layer for teleoperating `arm` of the sim (default limits), watching the
/// arm's end-effector; `None` (and no motion) if it cannot be built.
fn teleop_safety(arm: &str) -> Option<SafetyLayer> {
    let mut s = match SafetyLayer::new(SafetyConfig::default(), &[arm.to_string()]) {
        Ok(s) => s,
        Err(e) => {
            tracing::error!("teleoperation safety layer: {e}");
            return None;
        }
    };
    s.watchdog_mut()
        .expect(&crate::deploy::controller::ee_input(arm));
    // Choosing to teleoperate the sim robot is the start; a real arm waits for its own.
    s.gate_mut().apply(GateCommand::Start, "the studio").ok()?;
    Some(s)
}

/// One control period of teleoperation: the person's target (while the deadman is held with
/// fresh input) through the safety layer; released, the setpoint holds where it is.
fn through_safety(
    t: &mut Teleop,
    safety: &mut SafetyLayer,
    obs: &dynamac_sim::Observation,
    now_s: f64,
    now: Instant,
) -> dynamac_sim::Command {
    for (arm, p) in &obs.ee {
        safety.feed_pose(&crate::deploy::controller::ee_input(arm), p, now_s);
    }
    let enabled = t.enabled(now);
    let cmd = t.command(obs, CONTROL_DT, now);
    let mut proposed = BTreeMap::new();
    if enabled && let Some(c) = cmd.get(&t.arm) {
        proposed.insert(t.arm.clone(), Proposed::at(c.target, c.gripper));
    }
    let out = safety.command(now_s, CONTROL_DT, &obs.ee, &proposed);
    out.arms
        .into_iter()
        .map(|(arm, o)| {
            (
                arm,
                dynamac_sim::ArmCommand {
                    target: o.setpoint,
                    gripper: o.gripper,
                },
            )
        })
        .collect()
}

struct Worker {
    live: LiveSim,
    dir: DatasetDir,
    /// Every stream's label and the topic it is written as (fixed for the session).
    streams: Vec<(String, String)>,
    demos: Vec<Demonstration>,
    operator: String,
    teleop: Option<Teleop>,
    /// The same safety layer a real arm's teleoperation goes through (limits, workspace,
    /// watchdog), started when teleoperation is chosen: the sim arm is not a robot, but it
    /// should move as one would.
    safety: Option<SafetyLayer>,
    shared: Arc<Mutex<Snapshot>>,
    outcomes: Sender<Outcome>,
    speed: f64,
}

/// Per-stream wall-clock bookkeeping.
#[derive(Default)]
struct Clock {
    stamps: std::collections::VecDeque<Instant>,
    late: u64,
}

impl Worker {
    fn run(mut self, rx: Receiver<Request>) {
        let step = Duration::from_secs_f64(DT / self.speed);
        let mut next = Instant::now();
        let mut clock = Clock::default();
        let mut steps: u64 = 0;
        loop {
            for req in rx.try_iter() {
                match req {
                    Request::Start(d) => {
                        if !self.live.is_recording()
                            && let Err(e) = self.live.start(d)
                        {
                            let _ = self.outcomes.send(Outcome::Failed(e.to_string()));
                        }
                    }
                    Request::Stop => self.save(),
                    Request::Discard => {
                        if self.live.is_recording() {
                            self.live.cancel();
                            if let Err(e) = self.live.next_scene() {
                                let _ = self.outcomes.send(Outcome::Failed(e.to_string()));
                            }
                            let _ = self.outcomes.send(Outcome::Discarded);
                        }
                    }
                    Request::Teleop(t) => {
                        self.safety = teleop_safety(&t.arm);
                        self.teleop = Some(*t);
                    }
                    Request::Input(i) => {
                        if let Some(t) = self.teleop.as_mut() {
                            t.set_input(i, Instant::now());
                        }
                    }
                    Request::Shutdown => {
                        self.save();
                        return;
                    }
                }
            }
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
            } else if now - next > step {
                clock.late += 1;
            }
            next += step;
            // Never try to catch up more than a tenth of a second: after a long stall the
            // world resumes instead of racing.
            if Instant::now().saturating_duration_since(next) > Duration::from_millis(100) {
                next = Instant::now();
            }
            let teleop_cmd = if steps.is_multiple_of(CONTROL_EVERY as u64) {
                let obs = self.live.observe();
                let now_s = steps as f64 * DT;
                match (self.teleop.as_mut(), self.safety.as_mut()) {
                    (Some(t), Some(safety)) => {
                        Some(through_safety(t, safety, &obs, now_s, Instant::now()))
                    }
                    _ => None,
                }
            } else {
                None
            };
            self.live.step(teleop_cmd.as_ref());
            steps += 1;
            clock.stamps.push_back(Instant::now());
            while clock
                .stamps
                .front()
                .is_some_and(|s| s.elapsed() > Duration::from_secs(1))
            {
                clock.stamps.pop_front();
            }
            self.publish(&clock);
        }
    }

    fn publish(&self, clock: &Clock) {
        let w = self.live.world();
        let rate = clock.stamps.len() as f64 / self.speed;
        let age = clock
            .stamps
            .back()
            .map_or(f64::INFINITY, |s| s.elapsed().as_secs_f64());
        let streams = self
            .streams
            .iter()
            .map(|(label, topic)| StreamStats {
                label: label.clone(),
                topic: topic.clone(),
                rate_hz: rate,
                age_s: age,
                late_steps: clock.late,
            })
            .collect();
        let frames = w.frames();
        let now = Instant::now();
        let snap = Snapshot {
            t: w.t,
            scene: self.live.episode(),
            recording: self.live.driver(),
            recorded_s: self.live.recorded_s(),
            expert_done: self.live.expert_done(),
            ee: w.arms.iter().map(|(n, a)| (n.clone(), a.pose)).collect(),
            gripper: w.arms.iter().map(|(n, a)| (n.clone(), a.opening)).collect(),
            frames,
            streams,
            episodes: self.dir.episodes().len(),
            teleop_enabled: self.teleop.as_ref().is_some_and(|t| t.enabled(now)),
        };
        *lock(&self.shared) = snap;
    }

    fn save(&mut self) {
        let Some(result) = self.live.finish() else {
            return;
        };
        let outcome = match result {
            Err(e) => Outcome::Failed(e.to_string()),
            Ok(demo) => {
                let mut meta = EpisodeMeta::new(self.live.task().name(), &self.dir.config().topics);
                meta.operator = self.operator.clone();
                match self.dir.add_demonstration(&demo, &meta) {
                    Err(e) => Outcome::Failed(e.to_string()),
                    Ok(entry) => {
                        let verdict = check_episode(
                            &entry.file,
                            &demo,
                            &self.demos,
                            &crate::check::late_topics(&demo, &self.dir.config().topics),
                            &SegmentationConfig::default(),
                        );
                        self.demos.push(demo);
                        Outcome::Saved { entry, verdict }
                    }
                }
            }
        };
        let _ = self.outcomes.send(outcome);
    }
}
