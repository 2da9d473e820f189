//! The episode loop shared by demonstration recording and evaluation: agent at 20 Hz,
//! dynamics and physics at 100 Hz, optional recording of every physics step.

use std::collections::BTreeMap;

use dynamac_core::{
    ArmTrack, Demonstration, GraspInterval, GroundTruth, Pose, PoseTrack, ScalarTrack, SkillChange,
    SkillChangeKind,
};
use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::dynamics::Dynamics;
use crate::error::SimError;
use crate::tasks::Task;
use crate::world::{CONTROL_EVERY, DT, World};

/// The outcome of one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Whether the task's success predicate held.
    pub success: bool,
    /// Why not, when it failed (a task failure such as "cube dropped", or a timeout with a
    /// description of the final state).
    pub failure: Option<String>,
    /// The task's goal position error at the end, metres.
    pub final_position_error: f64,
    /// Physics steps simulated.
    pub steps: usize,
}

/// Records every physics step of a world into a demonstration.
#[derive(Debug, Default)]
pub(crate) struct Recorder {
    /// World time of the first recorded step: recorded times start at 0 there.
    pub(crate) t0: f64,
    t: Vec<f64>,
    ee: BTreeMap<String, Vec<Pose>>,
    gripper: BTreeMap<String, Vec<f64>>,
    /// Commanded gripper opening per step, for the true skill changes.
    gripper_cmd: BTreeMap<String, Vec<f64>>,
    frames: BTreeMap<String, Vec<Pose>>,
}

impl Recorder {
    pub(crate) fn record(&mut self, world: &World) {
        self.t.push(world.t - self.t0);
        for (name, arm) in &world.arms {
            self.ee.entry(name.clone()).or_default().push(arm.pose);
            self.gripper
                .entry(name.clone())
                .or_default()
                .push(arm.opening);
            self.gripper_cmd
                .entry(name.clone())
                .or_default()
                .push(arm.gripper_cmd);
        }
        for (name, p) in world.frames() {
            self.frames.entry(name).or_default().push(p);
        }
    }

    pub(crate) fn finish(self, world: &World) -> Result<Demonstration, SimError> {
        let mut truth = ground_truth(world);
        for g in &mut truth.grasps {
            g.start = (g.start - self.t0).max(0.0);
            g.end -= self.t0;
        }
        truth.grasps.retain(|g| g.end > 0.0);
        for (name, cmd) in &self.gripper_cmd {
            let Some(opening) = self.gripper.get(name) else {
                continue;
            };
            truth
                .skill_changes
                .extend(skill_changes(name, &self.t, cmd, opening));
        }
        truth.skill_changes.sort_by(|a, b| a.t.total_cmp(&b.t));
        let mut arms = BTreeMap::new();
        for (name, poses) in self.ee {
            let ee = PoseTrack::new(&format!("arm {name}"), self.t.clone(), poses)?;
            let v = self.gripper.get(&name).cloned().unwrap_or_default();
            arms.insert(
                name,
                ArmTrack {
                    ee,
                    gripper: ScalarTrack {
                        t: self.t.clone(),
                        v,
                    },
                },
            );
        }
        let mut frames = BTreeMap::new();
        for (name, poses) in self.frames {
            let track = PoseTrack::new(&format!("frame {name}"), self.t.clone(), poses)?;
            frames.insert(name, track);
        }
        let demo = Demonstration {
            arms,
            frames,
            ground_truth: Some(truth),
        };
        demo.validate()?;
        Ok(demo)
    }
}

/// One arm's true skill changes at the gripper: where the jaws settle after each change of the
/// gripper command (the skill the command began is over once the jaws are where they were
/// sent). The final rest is added by the demonstrator, who knows when its script ended.
fn skill_changes(arm: &str, t: &[f64], cmd: &[f64], opening: &[f64]) -> Vec<SkillChange> {
    let mut out = Vec::new();
    let n = t.len().min(cmd.len()).min(opening.len());
    let mut i = 1;
    while i < n {
        if cmd[i] != cmd[i - 1] {
            let kind = if cmd[i] < cmd[i - 1] {
                SkillChangeKind::Closed
            } else {
                SkillChangeKind::Opened
            };
            // The jaws start moving on the next step; they have settled once a step moves
            // them no more (or the command changes again).
            let mut j = i + 1;
            while j < n && cmd[j] == cmd[i] && (opening[j] - opening[j - 1]).abs() > 1e-9 {
                j += 1;
            }
            let settled = (j - 1).max(i);
            out.push(SkillChange {
                arm: arm.into(),
                t: t[settled],
                kind,
            });
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

/// Grasp intervals from the world's attach/detach events (open ones end now).
pub(crate) fn ground_truth(world: &World) -> GroundTruth {
    let mut open: BTreeMap<(String, String), f64> = BTreeMap::new();
    let mut grasps = Vec::new();
    for e in &world.events {
        let key = (e.arm.clone(), e.object.clone());
        if e.attached {
            open.insert(key, e.t);
        } else if let Some(start) = open.remove(&key) {
            grasps.push(GraspInterval {
                arm: e.arm.clone(),
                object: e.object.clone(),
                start,
                end: e.t,
            });
        }
    }
    for ((arm, object), start) in open {
        grasps.push(GraspInterval {
            arm,
            object,
            start,
            end: world.t,
        });
    }
    grasps.sort_by(|a, b| a.start.total_cmp(&b.start));
    GroundTruth {
        grasps,
        skill_changes: Vec::new(),
    }
}

/// How an episode ends.
pub(crate) struct StopRule<'a, A: ?Sized> {
    /// Stop as soon as the task succeeds (evaluation) rather than when the agent is done.
    pub on_success: bool,
    /// The agent finished its own plan (scripted experts); the episode ends `tail` seconds
    /// later.
    pub finished: Option<&'a dyn Fn(&A) -> bool>,
    /// Seconds simulated after `finished`.
    pub tail: f64,
}

/// Runs `agent` in `world` until success/failure/finish/time limit.
pub(crate) fn run<A: Agent + ?Sized>(
    task: &dyn Task,
    world: &mut World,
    agent: &mut A,
    dynamics: &mut Dynamics,
    stop: &StopRule<'_, A>,
    mut recorder: Option<&mut Recorder>,
) -> EpisodeResult {
    let max_steps = (task.time_limit() / DT).round() as usize;
    let mut tail_left: Option<usize> = None;
    agent.reset(&world.observe());
    if let Some(r) = recorder.as_deref_mut() {
        r.record(world);
    }
    let mut step = 0;
    let mut failure = None;
    loop {
        if step % CONTROL_EVERY == 0 {
            if stop.on_success && task.success(world) {
                break;
            }
            if tail_left.is_none() && stop.finished.is_some_and(|f| f(agent)) {
                tail_left = Some((stop.tail / DT).round() as usize);
            }
            let cmd = agent.act(&world.observe());
            world.command(&cmd);
        }
        if step >= max_steps || tail_left == Some(0) {
            break;
        }
        if let Some(n) = tail_left.as_mut() {
            *n -= 1;
        }
        dynamics.apply(world);
        world.step();
        step += 1;
        if let Some(r) = recorder.as_deref_mut() {
            r.record(world);
        }
        if let Some(f) = task.failure(world) {
            failure = Some(f);
            break;
        }
    }
    outcome(task, world, step, max_steps, failure)
}

/// How an episode that ended after `step` physics steps went: success, or the failure the
/// task reported, or a timeout / unsolved state described by the task.
pub(crate) fn outcome(
    task: &dyn Task,
    world: &World,
    step: usize,
    max_steps: usize,
    failure: Option<String>,
) -> EpisodeResult {
    let success = failure.is_none() && task.success(world);
    let failure = if success {
        None
    } else {
        Some(failure.unwrap_or_else(|| {
            let why = task.diagnose(world);
            if step >= max_steps {
                format!("timeout after {:.1} s: {why}", world.t)
            } else {
                format!("not solved: {why}")
            }
        }))
    };
    EpisodeResult {
        success,
        failure,
        final_position_error: task.goal_error(world),
        steps: step,
    }
}
