//! The DynaBench evaluation harness: episodes of a task under a condition, in parallel,
//! reproducible from one seed, with success rates and Wilson 95 % intervals.

use std::sync::atomic::{AtomicUsize, Ordering};

use dynamac_core::{Control, Demonstration};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::{Agent, Command, Observation};
use crate::dynamics::{Condition, Dynamics};
use crate::episode::{EpisodeResult, Recorder, StopRule, run};
use crate::error::SimError;
use crate::geometry::episode_seed;
use crate::script::ScriptedAgent;
use crate::tasks::{Task, task};

/// Aggregate results of [`evaluate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    /// Task name.
    pub task: String,
    /// Condition.
    pub condition: Condition,
    /// Episodes run.
    pub episodes: usize,
    /// Successful episodes.
    pub successes: usize,
    /// `successes / episodes` (0 for no episodes).
    pub rate: f64,
    /// Wilson score 95 % interval of the rate.
    pub wilson95: (f64, f64),
    /// Per-episode results, in episode order.
    pub results: Vec<EpisodeResult>,
}

/// Wilson score interval at 95 % (z = 1.96): honest for small n and rates near 0 or 1,
/// where the normal approximation collapses to a point.
pub fn wilson_interval(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let n_f = n as f64;
    let p = successes.min(n) as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

fn setup(
    task: &dyn Task,
    condition: Condition,
    seed: u64,
) -> Result<(crate::world::World, Dynamics), SimError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let config = task.sample_config(&mut rng)?;
    let world = task.build_world(&config)?;
    let dynamics = Dynamics::realise(task, &task.dynamics(condition), &mut rng)?;
    Ok((world, dynamics))
}

fn setup_failure(e: &SimError) -> EpisodeResult {
    EpisodeResult {
        success: false,
        failure: Some(format!("setup failed: {e}")),
        final_position_error: f64::NAN,
        steps: 0,
    }
}

/// One evaluation episode with its own seed (see [`evaluate`] for how seeds are derived).
pub fn run_episode(
    task: &dyn Task,
    condition: Condition,
    seed: u64,
    agent: &mut dyn Agent,
) -> EpisodeResult {
    match setup(task, condition, seed) {
        Ok((mut world, mut dynamics)) => {
            let stop = StopRule {
                on_success: true,
                finished: None,
                tail: 0.0,
            };
            run(task, &mut world, agent, &mut dynamics, &stop, None)
        }
        Err(e) => setup_failure(&e),
    }
}

/// One evaluation episode, also recorded at 100 Hz (for viewing and debugging).
pub fn rollout(
    task: &dyn Task,
    condition: Condition,
    seed: u64,
    agent: &mut dyn Agent,
) -> Result<(EpisodeResult, Demonstration), SimError> {
    let (mut world, mut dynamics) = setup(task, condition, seed)?;
    let stop = StopRule {
        on_success: true,
        finished: None,
        tail: 0.0,
    };
    let mut rec = Recorder::default();
    let result = run(
        task,
        &mut world,
        agent,
        &mut dynamics,
        &stop,
        Some(&mut rec),
    );
    Ok((result, rec.finish(&world)?))
}

/// Evaluates `episodes` episodes of `task` under `condition`, in parallel. Episode `i` is
/// seeded with a hash of `seed` and `i`, so results do not depend on thread scheduling and
/// two runs with the same seed are identical. Each episode gets a fresh agent.
pub fn evaluate(
    task: &dyn Task,
    condition: Condition,
    episodes: usize,
    seed: u64,
    make_agent: &(dyn Fn() -> Box<dyn Agent> + Sync),
) -> EvalSummary {
    let results = run_episodes(task, condition, episodes, seed, make_agent, Control::none());
    summarise(task, condition, results)
}

/// [`evaluate`], reporting `(episodes done, episodes)` to `control` and stopping when it is
/// cancelled: episodes not yet started are skipped and the call returns
/// [`SimError::Cancelled`].
pub fn evaluate_with(
    task: &dyn Task,
    condition: Condition,
    episodes: usize,
    seed: u64,
    make_agent: &(dyn Fn() -> Box<dyn Agent> + Sync),
    control: Control<'_>,
) -> Result<EvalSummary, SimError> {
    let results = run_episodes(task, condition, episodes, seed, make_agent, control);
    if control.is_cancelled() {
        return Err(SimError::Cancelled);
    }
    Ok(summarise(task, condition, results))
}

/// Runs the episodes in parallel; `None` for an episode skipped after a cancel.
fn run_episodes(
    task: &dyn Task,
    condition: Condition,
    episodes: usize,
    seed: u64,
    make_agent: &(dyn Fn() -> Box<dyn Agent> + Sync),
    control: Control<'_>,
) -> Vec<Option<EpisodeResult>> {
    let done = AtomicUsize::new(0);
    (0..episodes)
        .into_par_iter()
        .map(|i| {
            if control.is_cancelled() {
                return None;
            }
            let mut agent = make_agent();
            let r = run_episode(
                task,
                condition,
                episode_seed(seed, i as u64),
                agent.as_mut(),
            );
            control.report(done.fetch_add(1, Ordering::Relaxed) + 1, episodes);
            Some(r)
        })
        .collect()
}

/// The summary of the episodes that ran.
fn summarise(
    task: &dyn Task,
    condition: Condition,
    results: Vec<Option<EpisodeResult>>,
) -> EvalSummary {
    let results: Vec<EpisodeResult> = results.into_iter().flatten().collect();
    let episodes = results.len();
    let successes = results.iter().filter(|r| r.success).count();
    EvalSummary {
        task: task.name().to_string(),
        condition,
        episodes,
        successes,
        rate: if episodes == 0 {
            0.0
        } else {
            successes as f64 / episodes as f64
        },
        wilson95: wilson_interval(successes, episodes),
        results,
    }
}

/// One evaluation episode stepped from outside, one physics step at a time, with commands
/// applied whenever they arrive: what the closed-loop sim robot runs in real time while a
/// policy commands it over ROS 2. Seeded, built and ended as [`run_episode`] does, so its
/// successes mean what DynaBench's mean.
pub struct SteppedEpisode {
    task: Box<dyn Task>,
    world: crate::world::World,
    dynamics: Dynamics,
    step: usize,
    max_steps: usize,
    result: Option<EpisodeResult>,
}

impl std::fmt::Debug for SteppedEpisode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SteppedEpisode")
            .field("task", &self.task.name())
            .field("step", &self.step)
            .field("result", &self.result)
            .finish_non_exhaustive()
    }
}

impl SteppedEpisode {
    /// The scene of `task` under `condition` for episode seed `seed` (see [`episode_seed`]).
    pub fn new(task: Box<dyn Task>, condition: Condition, seed: u64) -> Result<Self, SimError> {
        let (world, dynamics) = setup(task.as_ref(), condition, seed)?;
        let max_steps = (task.time_limit() / crate::world::DT).round() as usize;
        Ok(Self {
            task,
            world,
            dynamics,
            step: 0,
            max_steps,
            result: None,
        })
    }

    /// The same episode with another time limit (seconds of simulated time): a person
    /// teleoperating takes longer than the task's limit allows a policy.
    pub fn with_time_limit(mut self, seconds: f64) -> Self {
        if seconds.is_finite() && seconds > 0.0 {
            self.max_steps = (seconds / crate::world::DT).round() as usize;
        }
        self
    }

    /// The world as it is now.
    pub fn world(&self) -> &crate::world::World {
        &self.world
    }

    /// What a policy would see now.
    pub fn observe(&self) -> Observation {
        self.world.observe()
    }

    /// Physics steps simulated so far.
    pub fn steps(&self) -> usize {
        self.step
    }

    /// Applies a command (arms it does not name keep theirs).
    pub fn command(&mut self, cmd: &Command) {
        self.world.command(cmd);
    }

    /// Applies one setpoint of a stream that arrives every physics step (a deploy loop's
    /// output): each is reached within the step, not interpolated over a control period.
    pub fn stream(&mut self, cmd: &Command) {
        self.world.command_over(cmd, crate::world::DT);
    }

    /// Advances one physics step ([`crate::world::DT`] seconds of simulated time) unless the
    /// episode is over; the result once it is. Success is checked at the control rate, as
    /// in [`run_episode`].
    pub fn step(&mut self) -> Option<&EpisodeResult> {
        if self.result.is_some() {
            return self.result.as_ref();
        }
        if self.end_if_due() {
            return self.result.as_ref();
        }
        let task = self.task.as_ref();
        self.dynamics.apply(&mut self.world);
        self.world.step();
        self.step += 1;
        if let Some(f) = task.failure(&self.world) {
            self.result = Some(crate::episode::outcome(
                task,
                &self.world,
                self.step,
                self.max_steps,
                Some(f),
            ));
        }
        self.result.as_ref()
    }

    /// The result, once the episode is over.
    pub fn result(&self) -> Option<&EpisodeResult> {
        self.result.as_ref()
    }

    /// Ends the episode, as [`run_episode`]'s loop does before a physics step, when it is
    /// solved at a control step or has reached its time limit; whether it ended.
    fn end_if_due(&mut self) -> bool {
        let task = self.task.as_ref();
        let solved =
            self.step.is_multiple_of(crate::world::CONTROL_EVERY) && task.success(&self.world);
        if solved || self.step >= self.max_steps {
            self.result = Some(crate::episode::outcome(
                task,
                &self.world,
                self.step,
                self.max_steps,
                None,
            ));
        }
        self.result.is_some()
    }
}

/// One evaluation episode stepped one control period at a time by a policy that lives
/// outside this crate's agent loop (a Python environment's `step`). It is [`run_episode`]
/// turned inside out: the same scene for the same seed, the same physics between commands,
/// success checked at the same control steps, failures and the time limit the same, so its
/// results equal [`run_episode`]'s for the same commands.
#[derive(Debug)]
pub struct ControlledEpisode {
    inner: SteppedEpisode,
}

impl ControlledEpisode {
    /// The scene of `task` under `condition` for episode seed `seed` (see [`episode_seed`]),
    /// at its first control step.
    pub fn new(task: Box<dyn Task>, condition: Condition, seed: u64) -> Result<Self, SimError> {
        let mut inner = SteppedEpisode::new(task, condition, seed)?;
        inner.end_if_due();
        Ok(Self { inner })
    }

    /// What the policy sees now.
    pub fn observe(&self) -> Observation {
        self.inner.observe()
    }

    /// Physics steps simulated so far.
    pub fn steps(&self) -> usize {
        self.inner.steps()
    }

    /// The result, once the episode is over.
    pub fn result(&self) -> Option<&EpisodeResult> {
        self.inner.result()
    }

    /// Applies the policy's command for this control period (arms it does not name keep
    /// theirs) and simulates up to the next control step, where a solved episode ends before
    /// the policy acts again; the result once the episode is over (then commands change
    /// nothing).
    pub fn act(&mut self, cmd: &Command) -> Option<&EpisodeResult> {
        if self.inner.result().is_some() {
            return self.inner.result();
        }
        self.inner.command(cmd);
        while self.inner.step().is_none() {
            if self
                .inner
                .steps()
                .is_multiple_of(crate::world::CONTROL_EVERY)
            {
                self.inner.end_if_due();
                break;
            }
        }
        self.inner.result()
    }
}

/// The task's scripted expert as an [`Agent`]: it re-plans its human-like variation at
/// every reset from `seed` and the first observation, so it sees only what a policy sees.
/// In static scenes it solves every task; under dynamics it is a reactive upper baseline.
pub struct ExpertAgent {
    task: Box<dyn Task>,
    seed: u64,
    script: Option<ScriptedAgent>,
}

impl std::fmt::Debug for ExpertAgent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExpertAgent")
            .field("task", &self.task.name())
            .field("seed", &self.seed)
            .finish()
    }
}

impl ExpertAgent {
    /// The expert of the task called `name`.
    pub fn new(name: &str, seed: u64) -> Result<Self, SimError> {
        Ok(Self {
            task: task(name)?,
            seed,
            script: None,
        })
    }
}

fn observation_hash(obs: &Observation) -> u64 {
    obs.frames
        .values()
        .flat_map(|p| p.translation.vector.iter().copied())
        .fold(0u64, |h, v| crate::geometry::mix64(h ^ v.to_bits()))
}

impl Agent for ExpertAgent {
    fn reset(&mut self, obs: &Observation) {
        let mut rng =
            ChaCha8Rng::seed_from_u64(crate::geometry::mix64(self.seed ^ observation_hash(obs)));
        let mut script = self
            .task
            .expert(&mut rng, &crate::record::DemoOptions::default());
        script.reset(obs);
        self.script = Some(script);
    }

    fn act(&mut self, obs: &Observation) -> Command {
        match self.script.as_mut() {
            Some(s) => s.act(obs),
            None => {
                self.reset(obs);
                self.script
                    .as_mut()
                    .map_or_else(Command::new, |s| s.act(obs))
            }
        }
    }
}

#[cfg(test)]
mod controlled_tests {
    use super::*;

    /// Driven by the same agent, a controlled episode ends exactly as [`run_episode`] does:
    /// the scripted expert (which re-plans from what it observes) in every condition of two
    /// tasks, and the agent that never moves (which times out).
    #[test]
    fn a_controlled_episode_ends_as_the_agent_loop_does() {
        for name in ["handover", "lift_tray"] {
            let task = crate::task(name).expect("task");
            for condition in Condition::for_task(task.as_ref()) {
                for i in 0..3 {
                    let seed = episode_seed(5, i);
                    let make = |k: usize| -> Box<dyn Agent> {
                        if k == 0 {
                            Box::new(ExpertAgent::new(name, seed).expect("expert"))
                        } else {
                            Box::new(crate::agent::NullAgent::new())
                        }
                    };
                    for k in 0..2 {
                        let want = run_episode(task.as_ref(), condition, seed, make(k).as_mut());
                        let mut agent = make(k);
                        let mut ep = ControlledEpisode::new(
                            crate::task(name).expect("task"),
                            condition,
                            seed,
                        )
                        .expect("episode");
                        agent.reset(&ep.observe());
                        while ep.result().is_none() {
                            let cmd = agent.act(&ep.observe());
                            ep.act(&cmd);
                        }
                        assert_eq!(ep.result(), Some(&want), "{name} {condition:?} {i} {k}");
                    }
                }
            }
        }
    }
}
