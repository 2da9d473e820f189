//! One control period of a deployed policy, without ROS: observation in, safe setpoints out.
//!
//! The policy runs at its model's rate (20 Hz for a dataset resampled at 20 Hz) while the
//! loop runs faster (100 Hz to 1 kHz): the safety layer moves each arm's setpoint toward the
//! latest policy target within the speed and acceleration limits every period, so the
//! controller gets a smooth stream. Each target is reached over one model period by a
//! [first-order hold](super::reference), which the limiter follows as a moving target. The
//! policy's clock only advances while the layer lets the arms move: a paused, holding or
//! stopped robot resumes the skill where it was.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use dynamac_core::Pose;
use dynamac_safety::{GateCommand, GateState, Output, Proposed, SafetyConfig, SafetyLayer};
use dynamac_trainer::{Command, Model, Observation, Policy, PolicyOptions};

use super::reference::FirstOrderHold;
use crate::{Error, Result};

/// What one arm's policy is doing, for the status line and topic.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ArmPhase {
    /// Arm name.
    pub arm: String,
    /// Current skill (0-based) and the number of skills.
    pub skill: usize,
    /// Skills of the arm.
    pub skills: usize,
    /// Step within the skill and the skill's steps.
    pub step: usize,
    /// Steps of the current skill.
    pub steps: usize,
    /// `waiting` (holding its step while the arm catches up), `running`, `held` (the
    /// safety layer holds the arms), `finished`, or `not started`.
    pub phase: &'static str,
    /// The frames the current skill fuses.
    pub frames: Vec<String>,
}

/// What one period produced.
#[derive(Debug, Clone)]
pub struct Tick {
    /// The safety layer's setpoints and status.
    pub output: Output,
    /// The policy's commands, when it stepped this period (its covariance is for a
    /// compliant controller).
    pub policy: Option<Vec<(String, Command)>>,
    /// How long the policy step took, when it stepped.
    pub policy_time: Option<Duration>,
}

/// One arm's latest policy command.
#[derive(Debug, Clone, Copy)]
struct Target {
    reference: FirstOrderHold,
    gripper: f64,
}

/// A deployed policy behind the safety layer.
#[derive(Debug)]
pub struct Controller {
    policy: Policy,
    safety: SafetyLayer,
    arms: Vec<String>,
    /// Seconds per policy step (the model's control period).
    policy_dt: f64,
    /// Seconds of running since the last policy step.
    since_policy: f64,
    /// Each arm's reference: the policy's targets, held first-order.
    targets: BTreeMap<String, Target>,
    /// What this period proposes to the safety layer, from `targets`.
    proposed: BTreeMap<String, Proposed>,
    /// The policy must restart from its first skill at the next period it may move (after
    /// a start from idle, or a scene reset).
    needs_reset: bool,
    /// When the scene was last reset (seconds): the policy restarts only on poses every
    /// input received after it.
    scene_at: Option<f64>,
    started: bool,
    buf: Vec<Command>,
}

impl Controller {
    /// A controller for `model` (already loaded and validated) with the given policy and
    /// safety options. Every arm's end-effector and every object frame the model uses is a
    /// watched input: while one is stale, nothing moves.
    pub fn new(model: &Model, opts: PolicyOptions, safety: SafetyConfig) -> Result<Self> {
        let policy = Policy::new(model, opts)?;
        let arms: Vec<String> = policy.arms().iter().map(|a| a.name().to_string()).collect();
        let mut layer = SafetyLayer::new(safety, &arms).map_err(|e| Error::Invalid {
            field: "safety",
            problem: e.to_string(),
        })?;
        for input in watched_inputs(model) {
            layer.watchdog_mut().expect(&input);
        }
        let rate = model.config.rate_hz;
        Ok(Self {
            policy,
            safety: layer,
            arms,
            policy_dt: 1.0 / rate,
            since_policy: 0.0,
            targets: BTreeMap::new(),
            proposed: BTreeMap::new(),
            needs_reset: true,
            scene_at: None,
            started: false,
            buf: Vec::new(),
        })
    }

    /// Arm names, in the model's order.
    pub fn arms(&self) -> &[String] {
        &self.arms
    }

    /// The safety layer (status, gate, counts).
    pub fn safety(&self) -> &SafetyLayer {
        &self.safety
    }

    /// Records a received pose of `input` (`ee <arm>` or `frame <name>`) at `now` seconds.
    pub fn feed_pose(&mut self, input: &str, pose: &Pose, now: f64) {
        self.safety.feed_pose(input, pose, now);
    }

    /// Applies a start / pause / stop / restart from `who` (the keyboard, the control
    /// topic). A start from idle restarts the policy at its first skill.
    pub fn gate(&mut self, cmd: GateCommand, who: &str) -> std::result::Result<(), String> {
        let was_idle = matches!(self.safety.gate().state(), GateState::Idle);
        self.safety
            .gate_mut()
            .apply(cmd, who)
            .map_err(|e| e.to_string())?;
        if was_idle && cmd == GateCommand::Start {
            self.needs_reset = true;
        }
        Ok(())
    }

    /// The scene was reset (a new episode on the sim robot, a person re-arranging the
    /// table): forget previous poses, so the new ones are not jumps, and restart the policy
    /// once every input is fresh again.
    pub fn scene_reset(&mut self, now: f64) {
        self.safety.watchdog_mut().rebaseline();
        self.safety.forget_grippers();
        self.needs_reset = true;
        self.scene_at = Some(now);
        self.targets.clear();
    }

    /// Whether the policy is waiting for every input to report from the new scene: each
    /// must have been received strictly after the reset, because samples of the old scene
    /// taken in the same period as the reset share its time.
    pub fn awaiting_scene(&self, now: f64) -> bool {
        let Some(at) = self.scene_at else {
            return false;
        };
        let wd = self.safety.watchdog();
        wd.expected()
            .any(|name| wd.age(name, now).is_none_or(|age| age >= now - at))
    }

    /// One period of `dt` seconds at `now`: step the policy if it is due and the arms may
    /// move, then the safety layer. A policy that refuses the observation (a missing or
    /// non-finite pose) is logged and the arms hold their targets: the loop never stops
    /// publishing a safe setpoint because of one bad sample.
    pub fn tick(&mut self, now: f64, dt: f64, obs: &Observation) -> Tick {
        let mut may_move =
            self.safety.gate().is_running() && self.safety.watchdog().check(now).is_none();
        let mut policy = None;
        let mut policy_time = None;
        if self.needs_reset && self.scene_at.is_some() {
            // Until the policy restarts on the new scene, hold each arm where it is measured:
            // a simulator's reset (or a person) moves an arm, and the old scene's setpoint
            // would pull it back across the table (the physics twin's arms tripped their
            // torque reflex on it).
            self.safety.reset_setpoints(&obs.ee);
        }
        if may_move && self.needs_reset {
            if self.awaiting_scene(now) {
                may_move = false;
            } else {
                match self.policy.reset(obs) {
                    Ok(()) => {
                        tracing::info!(at = now, "policy restarts at its first skill");
                        self.safety.reset_setpoints(&obs.ee);
                        self.needs_reset = false;
                        self.scene_at = None;
                        self.started = true;
                        self.since_policy = self.policy_dt;
                        self.targets.clear();
                    }
                    Err(e) => {
                        tracing::warn!("policy reset refused: {e}");
                        may_move = false;
                    }
                }
            }
        }
        if may_move {
            self.since_policy += dt;
            if self.since_policy + 1e-9 >= self.policy_dt {
                self.since_policy = (self.since_policy - self.policy_dt).min(self.policy_dt);
                let t0 = Instant::now();
                let stepped = self.policy.step_into(obs, &mut self.buf);
                policy_time = Some(t0.elapsed());
                match stepped {
                    Ok(()) => {
                        let cmds: Vec<(String, Command)> =
                            self.arms.iter().cloned().zip(self.buf.drain(..)).collect();
                        for (arm, c) in &cmds {
                            match self.targets.get_mut(arm) {
                                Some(t) => {
                                    t.reference.retarget(c.target, now);
                                    t.gripper = c.gripper;
                                }
                                None => {
                                    let reference =
                                        FirstOrderHold::at(c.target, now, self.policy_dt);
                                    self.targets.insert(
                                        arm.clone(),
                                        Target {
                                            reference,
                                            gripper: c.gripper,
                                        },
                                    );
                                }
                            }
                        }
                        policy = Some(cmds);
                    }
                    // A refused observation (a NaN pose): no new targets this step, the arms
                    // hold theirs; the error is counted by the caller's log.
                    Err(e) => tracing::warn!("policy step refused: {e}"),
                }
            }
        }
        // Where each reference is at the end of this period, and how it moves (updated in
        // place: this runs every period of a 1 kHz loop).
        self.proposed
            .retain(|arm, _| self.targets.contains_key(arm));
        for (arm, t) in &self.targets {
            let (target, velocity) = t.reference.sample(now + dt);
            let p = Proposed {
                target,
                gripper: t.gripper,
                velocity,
            };
            match self.proposed.get_mut(arm) {
                Some(slot) => *slot = p,
                None => {
                    self.proposed.insert(arm.clone(), p);
                }
            }
        }
        let output = self.safety.command(now, dt, &obs.ee, &self.proposed);
        Tick {
            output,
            policy,
            policy_time,
        }
    }

    /// Whether every arm has finished its last skill.
    pub fn finished(&self) -> bool {
        self.started && self.policy.finished()
    }

    /// Each arm's skill, step and frames; `moving` is whether the safety layer lets the arms
    /// move this period (a held policy says `held`, not `running`).
    pub fn phases(&self, moving: bool) -> Vec<ArmPhase> {
        self.policy
            .arms()
            .iter()
            .map(|a| {
                let (skill, step) = a.progress().unwrap_or((0, 0));
                let finished = self.started && self.policy.finished();
                ArmPhase {
                    arm: a.name().to_string(),
                    skill,
                    skills: a.n_skills(),
                    step,
                    steps: a.skill_steps(skill),
                    phase: if !self.started || a.progress().is_none() {
                        "not started"
                    } else if finished {
                        "finished"
                    } else if !moving {
                        "held"
                    } else if a.is_waiting() {
                        "waiting"
                    } else {
                        "running"
                    },
                    frames: a.active_frames(),
                }
            })
            .collect()
    }
}

/// The watchdog's name of an arm's end-effector input.
pub fn ee_input(arm: &str) -> String {
    format!("ee {arm}")
}

/// The watchdog's name of an object frame's input.
pub fn frame_input(frame: &str) -> String {
    format!("frame {frame}")
}

/// Every input the model's policy reads: each arm's end-effector (its own, and the other
/// arms' as moving frames) and each object frame any skill selected.
pub fn watched_inputs(model: &Model) -> Vec<String> {
    let mut out: Vec<String> = model.arms.iter().map(|a| ee_input(&a.name)).collect();
    for f in model_objects(model) {
        out.push(frame_input(&f));
    }
    out
}

/// The object frames the model's selected streams read, sorted and once each.
pub fn model_objects(model: &Model) -> Vec<String> {
    let mut names = std::collections::BTreeSet::new();
    for a in &model.arms {
        for s in &a.skills {
            for f in s.frames.iter().filter(|f| f.selected) {
                if f.kind == dynamac_trainer::model::FrameKind::Object {
                    names.insert(f.name.clone());
                }
            }
        }
    }
    names.into_iter().collect()
}
