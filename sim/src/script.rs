//! Scripted experts: per-arm sequences of min-jerk segments towards goals that are
//! re-evaluated from the live observation every control step.
//!
//! Why closed-loop goals: a goal is a function of the observation (for example "the cube's
//! grasp site", "10 cm behind the left gripper"), so the expert is itself a valid [`Agent`]
//! that sees only what a policy sees, and it keeps tracking frames that move.
//! Why min-jerk: human demonstrations are smooth point-to-point reaches; the trainer's
//! segmentation looks for speed minima, which min-jerk segments produce at their ends.

use dynamac_core::Pose;
use rand::Rng;

use crate::agent::{Agent, ArmCommand, Command, GRIPPER_OPEN, Observation};
use crate::geometry::{interpolate, min_jerk};

/// A goal: the end-effector pose wanted now, given the current observation and the one at
/// the segment's start (for quantities captured once, such as the grasp offset of a held
/// object). `None` when a frame is missing: the arm then holds still.
pub type Goal = Box<dyn Fn(&Observation, &Observation) -> Option<Pose> + Send>;

/// How long a segment takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Timing {
    /// A fixed duration, seconds.
    Fixed(f64),
    /// Proportional to the distance to the goal at the start (`distance / speed`), at least
    /// `min` seconds, so long reaches do not saturate the controller.
    Speed {
        /// Average speed, m/s.
        speed: f64,
        /// Minimum duration, seconds.
        min: f64,
    },
}

/// One segment of one arm's script.
pub struct Segment {
    /// Name (for debugging and logs).
    pub label: &'static str,
    /// Goal end-effector pose.
    pub goal: Goal,
    /// Duration rule.
    pub timing: Timing,
    /// Timing jitter factor applied to the duration (human variation).
    pub jitter: f64,
    /// Gripper command from the segment's start.
    pub gripper: f64,
    /// Do not start before arm `.0` (index into the script's arms) finished segment `.1`.
    pub after: Option<(usize, usize)>,
}

impl std::fmt::Debug for Segment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Segment")
            .field("label", &self.label)
            .field("timing", &self.timing)
            .field("jitter", &self.jitter)
            .field("gripper", &self.gripper)
            .field("after", &self.after)
            .finish_non_exhaustive()
    }
}

impl Segment {
    /// A segment with no jitter, no dependency.
    pub fn new(label: &'static str, timing: Timing, gripper: f64, goal: Goal) -> Self {
        Self {
            label,
            goal,
            timing,
            jitter: 1.0,
            gripper,
            after: None,
        }
    }

    /// Waits for segment `seg` of arm `arm` (script arm index) to finish first.
    pub fn after(mut self, arm: usize, seg: usize) -> Self {
        self.after = Some((arm, seg));
        self
    }

    /// Sets the timing jitter factor.
    pub fn jitter(mut self, factor: f64) -> Self {
        self.jitter = factor;
        self
    }
}

/// A goal holding the pose commanded when the segment started (used for grasp/release).
pub fn hold() -> Goal {
    Box::new(|_, _| None)
}

#[derive(Debug)]
struct Running {
    start_t: f64,
    start_obs: Observation,
    from: Pose,
    duration: f64,
}

#[derive(Debug)]
struct ArmScript {
    name: String,
    segments: Vec<Segment>,
    next: usize,
    running: Option<Running>,
    last: Option<ArmCommand>,
    /// When the last segment that moves the arm (anything but a trailing `hold`) finished,
    /// simulated seconds.
    moved_until: Option<f64>,
}

/// A scripted expert over one or more arms.
#[derive(Debug)]
pub struct ScriptedAgent {
    arms: Vec<ArmScript>,
}

/// A timing jitter factor, uniform in ±15 %.
pub fn jitter<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.random_range(0.85..=1.15)
}

impl ScriptedAgent {
    /// A script; `arms` pairs each arm name with its segments. Dependencies (`after`) refer
    /// to indices into this list.
    pub fn new(arms: Vec<(String, Vec<Segment>)>) -> Self {
        Self {
            arms: arms
                .into_iter()
                .map(|(name, segments)| ArmScript {
                    name,
                    segments,
                    next: 0,
                    running: None,
                    last: None,
                    moved_until: None,
                })
                .collect(),
        }
    }

    /// Whether every arm finished its script.
    pub fn is_done(&self) -> bool {
        self.arms.iter().all(|a| a.next >= a.segments.len())
    }

    /// Per arm that is done, when its script last moved it: the end of its last segment
    /// other than a trailing `hold` (simulated seconds). From then on the arm rests.
    pub fn rests_from(&self) -> Vec<(String, f64)> {
        self.arms
            .iter()
            .filter(|a| a.next >= a.segments.len())
            .filter_map(|a| a.moved_until.map(|t| (a.name.clone(), t)))
            .collect()
    }

    fn finished(&self, arm: usize) -> usize {
        self.arms.get(arm).map_or(usize::MAX, |a| a.next)
    }

    /// Advances arm `i` at `obs`; returns whether a segment started or finished (so
    /// dependent arms can start in the same control step).
    fn advance(&mut self, i: usize, obs: &Observation) -> bool {
        let mut progressed = false;
        loop {
            let ready = {
                let a = &self.arms[i];
                if a.next >= a.segments.len() {
                    return progressed;
                }
                a.running.is_some()
                    || a.segments[a.next]
                        .after
                        .is_none_or(|(arm, seg)| self.finished(arm) > seg)
            };
            if !ready {
                return progressed;
            }
            let a = &mut self.arms[i];
            let seg = &a.segments[a.next];
            if a.running.is_none() {
                let from = a
                    .last
                    .map_or_else(|| obs.ee.get(&a.name).copied(), |c| Some(c.target));
                let Some(from) = from else { return progressed };
                let goal = (seg.goal)(obs, obs).unwrap_or(from);
                let base = match seg.timing {
                    Timing::Fixed(d) => d,
                    Timing::Speed { speed, min } => {
                        ((goal.translation.vector - from.translation.vector).norm() / speed)
                            .max(min)
                    }
                };
                a.running = Some(Running {
                    start_t: obs.t,
                    start_obs: obs.clone(),
                    from,
                    duration: base * seg.jitter,
                });
                a.last = Some(ArmCommand {
                    target: from,
                    gripper: seg.gripper,
                });
                progressed = true;
            }
            let Some(run) = a.running.as_ref() else {
                return progressed;
            };
            let tau = if run.duration > 0.0 {
                (obs.t - run.start_t) / run.duration
            } else {
                1.0
            };
            let goal = (seg.goal)(obs, &run.start_obs).unwrap_or(run.from);
            let target = interpolate(&run.from, &goal, min_jerk(tau));
            a.last = Some(ArmCommand {
                target,
                gripper: seg.gripper,
            });
            // Finish one control step early so the next segment starts exactly at the goal.
            if tau + 1e-9 >= 1.0 {
                a.running = None;
                if seg.label != "hold" {
                    a.moved_until = Some(obs.t);
                }
                a.next += 1;
                progressed = true;
                continue;
            }
            return progressed;
        }
    }
}

impl Agent for ScriptedAgent {
    fn reset(&mut self, _obs: &Observation) {
        for a in &mut self.arms {
            a.next = 0;
            a.running = None;
            a.last = None;
            a.moved_until = None;
        }
    }

    fn act(&mut self, obs: &Observation) -> Command {
        // Iterate to a fixed point so an arm waiting on another starts in the same step the
        // other finishes (synchronised bimanual lifts).
        for _ in 0..=self.arms.len() * 4 {
            let mut any = false;
            for i in 0..self.arms.len() {
                any |= self.advance(i, obs);
            }
            if !any {
                break;
            }
        }
        self.arms
            .iter()
            .filter_map(|a| {
                let c = a.last.or_else(|| {
                    obs.ee.get(&a.name).map(|p| ArmCommand {
                        target: *p,
                        gripper: GRIPPER_OPEN,
                    })
                })?;
                Some((a.name.clone(), c))
            })
            .collect()
    }
}
