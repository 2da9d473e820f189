//! DynaBench dynamics: the scene changes while the policy acts (evaluation only; demos are
//! static).
//!
//! Following the paper, a move goes from the current object poses to a *second,
//! independently sampled and verified* configuration, either smoothly (min-jerk over a
//! window) or abruptly (teleport). Since both ends are feasible and object regions are
//! boxes, every intermediate pose is in the workspace too; positions are clamped anyway.
//! Objects held by a gripper (or resting on one that is) are never moved by the
//! environment. `PerturbArm` pushes one arm off its commanded pose for a while.

use std::str::FromStr;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::geometry::{interpolate, min_jerk, random_unit, uniform};
use crate::tasks::{Config, Task};
use crate::world::World;

/// The evaluation condition of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// No dynamics: the demonstrated setting.
    Static,
    /// Objects glide to a second configuration.
    Smooth,
    /// Objects jump to a second configuration.
    Teleport,
    /// One arm is pushed off its commanded pose for a while (bimanual tasks).
    PerturbArm,
}

impl Condition {
    /// All conditions.
    pub const ALL: [Condition; 4] = [
        Condition::Static,
        Condition::Smooth,
        Condition::Teleport,
        Condition::PerturbArm,
    ];

    /// The snake-case name.
    pub fn as_str(&self) -> &'static str {
        match self {
            Condition::Static => "static",
            Condition::Smooth => "smooth",
            Condition::Teleport => "teleport",
            Condition::PerturbArm => "perturb_arm",
        }
    }

    /// The conditions that apply to a task (arm perturbations only make sense bimanually:
    /// the point is whether the *other* arm re-coordinates).
    pub fn for_task(task: &dyn Task) -> Vec<Condition> {
        let mut v = vec![Condition::Static, Condition::Smooth, Condition::Teleport];
        if task.arms().len() > 1 {
            v.push(Condition::PerturbArm);
        }
        v
    }
}

impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Condition {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Condition::ALL
            .into_iter()
            .find(|c| c.as_str() == s || (s == "perturb" && *c == Condition::PerturbArm))
            .ok_or_else(|| SimError::UnknownCondition {
                name: s.to_string(),
            })
    }
}

/// How one move of the scene happens.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MoveKind {
    /// Min-jerk interpolation over `duration` seconds.
    Smooth {
        /// Duration, seconds.
        duration: f64,
    },
    /// An instantaneous jump.
    Teleport,
}

/// One environment move: starts at a time drawn uniformly from `start`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MoveSpec {
    /// Start time range, seconds.
    pub start: (f64, f64),
    /// Smooth or teleport.
    pub kind: MoveKind,
}

/// When an arm perturbation begins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Trigger {
    /// At a time drawn from the range, seconds.
    Time((f64, f64)),
    /// `delay` seconds after `arm` first grasps `object` (timing relative to task progress,
    /// so it hits the same phase whatever the policy's speed).
    AfterGrasp {
        /// Arm.
        arm: String,
        /// Object.
        object: String,
        /// Delay, seconds.
        delay: f64,
    },
}

/// An arm perturbation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerturbSpec {
    /// Perturbed arm.
    pub arm: String,
    /// When it starts.
    pub trigger: Trigger,
    /// How long it lasts, seconds.
    pub duration: f64,
    /// Offset magnitude range, metres (direction uniformly random).
    pub magnitude: (f64, f64),
}

/// The dynamics of one condition: a chain of moves and an optional arm perturbation.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DynamicsSpec {
    /// Scene moves, applied in order of their start times.
    pub moves: Vec<MoveSpec>,
    /// Arm perturbation.
    pub perturb: Option<PerturbSpec>,
}

impl DynamicsSpec {
    /// No dynamics.
    pub fn none() -> Self {
        Self::default()
    }

    /// A single move of every free object.
    pub fn single(start: (f64, f64), kind: MoveKind) -> Self {
        Self {
            moves: vec![MoveSpec { start, kind }],
            perturb: None,
        }
    }

    /// The chain of pick-and-place tasks: everything moves while the arm reaches for the
    /// object (starting at 0.5–1.5 s), then the free objects move again while it is carried
    /// (starting at 3.5–4.5 s); the held object never moves with the scene.
    pub fn reach_then_carry(condition: Condition) -> Self {
        let chain = |a, b| Self {
            moves: vec![
                MoveSpec {
                    start: (0.5, 1.5),
                    kind: a,
                },
                MoveSpec {
                    start: (3.5, 4.5),
                    kind: b,
                },
            ],
            perturb: None,
        };
        match condition {
            Condition::Static | Condition::PerturbArm => Self::none(),
            Condition::Smooth => chain(
                MoveKind::Smooth { duration: 2.0 },
                MoveKind::Smooth { duration: 1.5 },
            ),
            Condition::Teleport => chain(MoveKind::Teleport, MoveKind::Teleport),
        }
    }
}

#[derive(Debug, Clone)]
struct ActiveMove {
    start: f64,
    duration: f64,
    target: Config,
    done: f64,
}

#[derive(Debug, Clone)]
struct ActivePerturb {
    arm: String,
    trigger: Trigger,
    start: Option<f64>,
    duration: f64,
    offset: Vector3<f64>,
    finished: bool,
}

/// Dynamics realised for one episode (times and second configurations drawn).
#[derive(Debug, Clone, Default)]
pub struct Dynamics {
    moves: Vec<ActiveMove>,
    perturb: Option<ActivePerturb>,
    workspace: Option<crate::geometry::Aabb>,
}

impl Dynamics {
    /// Draws times, targets and offsets for `spec`.
    pub fn realise(
        task: &dyn Task,
        spec: &DynamicsSpec,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> Result<Self, SimError> {
        let mut moves = Vec::new();
        for m in &spec.moves {
            let start = uniform(rng, m.start);
            let duration = match m.kind {
                MoveKind::Smooth { duration } => duration.max(0.0),
                MoveKind::Teleport => 0.0,
            };
            let target = task.sample_config(rng)?;
            moves.push(ActiveMove {
                start,
                duration,
                target,
                done: 0.0,
            });
        }
        moves.sort_by(|a, b| a.start.total_cmp(&b.start));
        let perturb = spec.perturb.as_ref().map(|p| {
            let start = match p.trigger {
                Trigger::Time(r) => Some(uniform(rng, r)),
                Trigger::AfterGrasp { .. } => None,
            };
            ActivePerturb {
                arm: p.arm.clone(),
                trigger: p.trigger.clone(),
                start,
                duration: p.duration,
                offset: random_unit(rng) * uniform(rng, p.magnitude),
                finished: false,
            }
        });
        Ok(Self {
            moves,
            perturb,
            workspace: Some(task.object_workspace()),
        })
    }

    /// Applies the dynamics for the physics step starting at `world.t`.
    pub fn apply(&mut self, world: &mut World) {
        let t = world.t + crate::world::DT;
        let free = world.free_objects();
        for m in &mut self.moves {
            if t < m.start || m.done >= 1.0 {
                continue;
            }
            let a = if m.duration <= 0.0 {
                1.0
            } else {
                min_jerk((t - m.start) / m.duration)
            };
            // Fraction of the *remaining* way to go this step: equals the absolute
            // interpolation for an object that was free throughout, and continues smoothly
            // from wherever an object was released.
            let f = if m.done >= 1.0 {
                1.0
            } else {
                ((a - m.done) / (1.0 - m.done)).clamp(0.0, 1.0)
            };
            m.done = a;
            for name in &free {
                let Some(target) = m.target.get(name) else {
                    continue;
                };
                let Some(obj) = world.objects.get_mut(name) else {
                    continue;
                };
                let mut p = interpolate(&obj.pose, target, f);
                if let Some(ws) = &self.workspace {
                    p.translation.vector = ws.clamp(&p.translation.vector);
                }
                obj.pose = p;
            }
        }
        if let Some(p) = &mut self.perturb {
            if p.start.is_none()
                && let Trigger::AfterGrasp { arm, object, delay } = &p.trigger
                && let Some(e) = world
                    .events
                    .iter()
                    .find(|e| e.attached && &e.arm == arm && &e.object == object)
            {
                p.start = Some(e.t + delay);
            }
            if let (Some(start), Some(arm)) = (p.start, world.arms.get_mut(&p.arm)) {
                if !p.finished && t >= start && t < start + p.duration {
                    arm.offset = p.offset;
                } else if t >= start + p.duration {
                    arm.offset = Vector3::zeros();
                    p.finished = true;
                }
            }
        }
    }
}
