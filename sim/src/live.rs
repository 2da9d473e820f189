//! A world that runs one physics step at a time, for front ends that show it live and record
//! from it: the studio's built-in sim robot, driven by the task's scripted expert or by a
//! person through teleoperation.
//!
//! Why a second driver beside [`crate::demonstrate`]: a recording is started and stopped by a
//! person, and the world must be drawable between steps. The steps themselves are the same —
//! commands at the control rate, held in between, one physics step of [`DT`] — so episode `k`
//! played by the expert from its first step records the same demonstration as
//! `demonstrate(task, episode_seed(seed, k))` up to where the person stopped.

use dynamac_core::Demonstration;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::agent::{Agent, Command, Observation};
use crate::dynamics::Dynamics;
use crate::episode::Recorder;
use crate::error::SimError;
use crate::geometry::{episode_seed, mix64};
use crate::record::{DemoOptions, add_final_rests};
use crate::script::ScriptedAgent;
use crate::tasks::Task;
use crate::world::{CONTROL_EVERY, DT, World};

/// Who moves the arms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Driver {
    /// The task's scripted expert, from the first step of the recording.
    Expert,
    /// Commands given to [`LiveSim::step`] (a person teleoperating).
    Teleop,
}

/// A task's world, stepped one physics step at a time, with an optional recording.
pub struct LiveSim {
    task: Box<dyn Task>,
    seed: u64,
    episode: u64,
    world: World,
    rng: ChaCha8Rng,
    expert: Option<ScriptedAgent>,
    recorder: Option<Recorder>,
    steps: usize,
}

impl std::fmt::Debug for LiveSim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveSim")
            .field("task", &self.task.name())
            .field("seed", &self.seed)
            .field("episode", &self.episode)
            .field("t", &self.world.t)
            .field("recording", &self.recorder.is_some())
            .finish()
    }
}

impl LiveSim {
    /// The scene of episode 0 of `task` under `seed`, arms at home, nothing recording.
    pub fn new(task: Box<dyn Task>, seed: u64) -> Result<Self, SimError> {
        let (world, rng) = scene(task.as_ref(), seed, 0)?;
        Ok(Self {
            task,
            seed,
            episode: 0,
            world,
            rng,
            expert: None,
            recorder: None,
            steps: 0,
        })
    }

    /// The task.
    pub fn task(&self) -> &dyn Task {
        self.task.as_ref()
    }

    /// The world as it is now.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// What an agent would observe now.
    pub fn observe(&self) -> Observation {
        self.world.observe()
    }

    /// Index of the scene being shown (it advances with [`LiveSim::next_scene`]).
    pub fn episode(&self) -> u64 {
        self.episode
    }

    /// Sets up the next scene (objects placed anew, arms at home); any recording is dropped.
    pub fn next_scene(&mut self) -> Result<(), SimError> {
        let (world, rng) = scene(self.task.as_ref(), self.seed, self.episode + 1)?;
        self.episode += 1;
        self.world = world;
        self.rng = rng;
        self.expert = None;
        self.recorder = None;
        self.steps = 0;
        Ok(())
    }

    /// Starts recording from the world as it is; with [`Driver::Expert`] the scene is set up
    /// afresh first (the expert's script starts at time 0 from home) and the expert starts.
    pub fn start(&mut self, driver: Driver) -> Result<(), SimError> {
        if driver == Driver::Expert {
            if self.steps > 0 {
                let (world, rng) = scene(self.task.as_ref(), self.seed, self.episode)?;
                self.world = world;
                self.rng = rng;
                self.steps = 0;
            }
            let mut expert = self.task.expert(&mut self.rng, &DemoOptions::default());
            expert.reset(&self.world.observe());
            self.expert = Some(expert);
        } else {
            self.expert = None;
        }
        let mut recorder = Recorder::default();
        recorder.t0 = self.world.t;
        recorder.record(&self.world);
        self.recorder = Some(recorder);
        Ok(())
    }

    /// Whether a recording runs.
    pub fn is_recording(&self) -> bool {
        self.recorder.is_some()
    }

    /// Who drives the recording, when one runs.
    pub fn driver(&self) -> Option<Driver> {
        self.recorder.as_ref().map(|_| {
            if self.expert.is_some() {
                Driver::Expert
            } else {
                Driver::Teleop
            }
        })
    }

    /// Seconds recorded so far.
    pub fn recorded_s(&self) -> f64 {
        self.recorder.as_ref().map_or(0.0, |r| self.world.t - r.t0)
    }

    /// Whether the expert (if it drives) has finished its script.
    pub fn expert_done(&self) -> bool {
        self.expert.as_ref().is_some_and(ScriptedAgent::is_done)
    }

    /// One physics step. At control steps the expert acts, or `teleop` is commanded when
    /// given (arms missing from it keep their command).
    pub fn step(&mut self, teleop: Option<&Command>) {
        if self.steps.is_multiple_of(CONTROL_EVERY) {
            if let Some(expert) = self.expert.as_mut() {
                let cmd = expert.act(&self.world.observe());
                self.world.command(&cmd);
            } else if let Some(cmd) = teleop {
                self.world.command(cmd);
            }
        }
        Dynamics::default().apply(&mut self.world);
        self.world.step();
        self.steps += 1;
        if let Some(r) = self.recorder.as_mut() {
            r.record(&self.world);
        }
    }

    /// Ends the recording and returns it as a demonstration with the simulator's ground
    /// truth (times from the start of the recording), or `None` when nothing was recording.
    /// The next scene is set up.
    pub fn finish(&mut self) -> Option<Result<Demonstration, SimError>> {
        let recorder = self.recorder.take()?;
        let t0 = recorder.t0;
        let end = self.world.t - t0;
        let demo = recorder.finish(&self.world).map(|mut d| {
            if let Some(expert) = &self.expert {
                let rests: Vec<(String, f64)> = expert
                    .rests_from()
                    .into_iter()
                    .map(|(a, t)| (a, t - t0))
                    .collect();
                add_final_rests(&mut d, &rests, end);
            }
            d
        });
        if let Err(e) = self.next_scene() {
            return Some(Err(e));
        }
        Some(demo)
    }

    /// Drops the recording (the world stays as it is).
    pub fn cancel(&mut self) {
        self.recorder = None;
        self.expert = None;
    }
}

/// The world and the demonstrator's random stream of scene `episode`, drawn as
/// [`crate::demonstrate`] draws them.
fn scene(task: &dyn Task, seed: u64, episode: u64) -> Result<(World, ChaCha8Rng), SimError> {
    let mut rng = ChaCha8Rng::seed_from_u64(mix64(episode_seed(seed, episode)));
    let config = task.sample_config(&mut rng)?;
    let world = task.build_world(&config)?;
    Ok((world, rng))
}

/// Physics steps per second of simulated time.
pub const STEPS_PER_SECOND: f64 = 1.0 / DT;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::task;

    /// The live expert records the same demonstration as `demonstrate` for the same scene.
    #[test]
    fn live_expert_records_what_demonstrate_records() {
        let t = task("handover").expect("task");
        let reference = crate::demonstrate(t.as_ref(), episode_seed(3, 0)).expect("demo");
        let mut live = LiveSim::new(task("handover").expect("task"), 3).expect("live");
        live.start(Driver::Expert).expect("start");
        let n = reference.arms["left"].ee.t.len() - 1;
        for _ in 0..n {
            live.step(None);
        }
        let demo = live.finish().expect("recording").expect("demo");
        let (a, b) = (&demo.arms["left"].ee, &reference.arms["left"].ee);
        assert_eq!(a.t.len(), b.t.len());
        let last = a.poses.len() - 1;
        let err = (a.poses[last].translation.vector - b.poses[last].translation.vector).norm();
        assert!(err < 1e-12, "final pose differs by {err} m");
        assert_eq!(
            demo.ground_truth.as_ref().map(|g| g.grasps.len()),
            reference.ground_truth.as_ref().map(|g| g.grasps.len())
        );
        assert_eq!(live.episode(), 1, "finishing sets up the next scene");
    }

    /// Teleop recordings start at time 0 wherever the world's clock was.
    #[test]
    fn teleop_recording_starts_at_zero() {
        let mut live = LiveSim::new(task("handover").expect("task"), 1).expect("live");
        for _ in 0..50 {
            live.step(None);
        }
        live.start(Driver::Teleop).expect("start");
        for _ in 0..100 {
            live.step(None);
        }
        assert!((live.recorded_s() - 1.0).abs() < 1e-9);
        let demo = live.finish().expect("recording").expect("demo");
        let t = &demo.arms["left"].ee.t;
        assert!(t[0].abs() < 1e-12 && (t[t.len() - 1] - 1.0).abs() < 1e-9);
    }
}
