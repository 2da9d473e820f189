//! Demonstrations and datasets: what the recorder produces and the trainer consumes.
//!
//! A [`Demonstration`] holds, per arm, the timestamped end-effector poses and gripper
//! opening, and per frame (object, tracked by name) its timestamped poses. Streams may be
//! sampled at different rates (arms at 1 kHz, a tracker at 100 Hz); [`Demonstration::resample`]
//! puts everything on one grid at the control rate, interpolating poses by slerp.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::GeometryError;
use crate::pose::{self, Pose};
use crate::quat;

/// Timestamped poses (seconds, strictly increasing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseTrack {
    /// Times in seconds.
    pub t: Vec<f64>,
    /// Poses at those times.
    #[serde(with = "crate::pose::serde_poses")]
    pub poses: Vec<Pose>,
}

/// Timestamped scalars (gripper opening in metres, for instance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScalarTrack {
    /// Times in seconds.
    pub t: Vec<f64>,
    /// Values at those times.
    pub v: Vec<f64>,
}

/// One arm of a demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmTrack {
    /// End-effector poses in the world.
    pub ee: PoseTrack,
    /// Gripper opening (metres between the jaws).
    pub gripper: ScalarTrack,
}

/// A ground-truth grasp from a simulator: `arm` held `object` from `start` to `end` (seconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspInterval {
    /// Arm name.
    pub arm: String,
    /// Frame name of the held object.
    pub object: String,
    /// Start time, seconds.
    pub start: f64,
    /// End time, seconds.
    pub end: f64,
}

/// Why a skill of a simulated demonstration ended, in the simulator's own terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SkillChangeKind {
    /// The jaws settled after a close command (on an object or empty).
    Closed,
    /// The jaws settled after an open command.
    Opened,
    /// The arm came to its final rest (for at least a second).
    Rest,
}

/// A true skill change of one arm: `arm` changed skill at `t` seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkillChange {
    /// Arm name.
    pub arm: String,
    /// Time, seconds.
    pub t: f64,
    /// What happened.
    pub kind: SkillChangeKind,
}

/// Annotations a simulator knows for certain; used by tests and reviews to score what
/// training found, never by training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct GroundTruth {
    /// True grasp intervals.
    pub grasps: Vec<GraspInterval>,
    /// True skill changes per arm, in time order.
    #[serde(default)]
    pub skill_changes: Vec<SkillChange>,
}

/// One demonstration of a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// Per arm (`left`, `right`, or a single `arm`).
    pub arms: BTreeMap<String, ArmTrack>,
    /// Per frame (object name) its poses.
    pub frames: BTreeMap<String, PoseTrack>,
    /// Optional simulator ground truth.
    #[serde(default)]
    pub ground_truth: Option<GroundTruth>,
}

/// A set of demonstrations of one task, sharing arms and frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dataset {
    /// Task name.
    pub task: String,
    /// Control rate the demos are resampled to before training, Hz.
    pub rate_hz: f64,
    /// The demonstrations.
    pub demos: Vec<Demonstration>,
}

fn check_times(what: &dyn Fn() -> String, t: &[f64], n_values: usize) -> Result<(), GeometryError> {
    if t.is_empty() {
        return Err(GeometryError::Empty { what: what() });
    }
    if t.len() != n_values {
        return Err(GeometryError::LengthMismatch {
            what: what(),
            left: t.len(),
            right: n_values,
        });
    }
    for (i, w) in t.windows(2).enumerate() {
        GeometryError::check_finite(what, w[1])?;
        if !(w[1] > w[0]) {
            return Err(GeometryError::NonMonotonicTime {
                what: what(),
                index: i + 1,
                prev: w[0],
                next: w[1],
            });
        }
    }
    GeometryError::check_finite(what, t[0])
}

/// Index `i` with `t[i] <= x < t[i+1]` and the fraction in between (clamped at the ends).
fn bracket(t: &[f64], x: f64) -> (usize, f64) {
    if x <= t[0] || t.len() == 1 {
        return (0, 0.0);
    }
    let last = t.len() - 1;
    if x >= t[last] {
        return (last, 0.0);
    }
    let i = t.partition_point(|v| *v <= x) - 1;
    let a = (x - t[i]) / (t[i + 1] - t[i]);
    (i, a)
}

/// Sample `i` and the fraction towards `i + 1` of a fractional index, clamped to `len`
/// samples (a fraction within 1e-12 of a sample snaps to it).
fn split_index(x: f64, len: usize) -> (usize, f64) {
    let i = (x.floor() as usize).min(len.saturating_sub(1));
    let a = x - i as f64;
    if a <= 1e-12 || i + 1 >= len {
        (i, 0.0)
    } else {
        (i, a)
    }
}

impl PoseTrack {
    /// A checked track: times strictly increasing, poses finite with unit quaternions, made
    /// sign-continuous.
    pub fn new(what: &str, t: Vec<f64>, mut poses: Vec<Pose>) -> Result<Self, GeometryError> {
        let mut qs: Vec<quat::Quat> = poses.iter().map(|p| p.rotation).collect();
        quat::make_sign_continuous(&mut qs);
        for (p, q) in poses.iter_mut().zip(qs) {
            p.rotation = q;
        }
        let track = PoseTrack { t, poses };
        track.validate(what)?;
        Ok(track)
    }

    /// Checks times and poses.
    pub fn validate(&self, what: &str) -> Result<(), GeometryError> {
        check_times(&|| what.to_string(), &self.t, self.poses.len())?;
        for (i, p) in self.poses.iter().enumerate() {
            let w = || format!("{what}: pose {i}");
            for v in p.translation.vector.iter().chain(p.rotation.coords.iter()) {
                GeometryError::check_finite(w, *v)?;
            }
            let n = p.rotation.coords.norm();
            if (n - 1.0).abs() > quat::UNIT_TOLERANCE {
                return Err(GeometryError::NonUnitQuaternion {
                    what: w(),
                    q: quat::to_wxyz(&p.rotation),
                    norm: n,
                });
            }
        }
        Ok(())
    }

    /// Pose at time `x`: linear in position, slerp in orientation, held at the ends.
    pub fn sample(&self, x: f64) -> Pose {
        let (i, a) = bracket(&self.t, x);
        self.interpolate(i, a)
    }

    /// Pose at a fractional sample index (on a resampled grid), interpolated as
    /// [`PoseTrack::sample`]: what time normalisation of skills needs.
    pub fn at_index(&self, x: f64) -> Pose {
        let (i, a) = split_index(x, self.poses.len());
        self.interpolate(i, a)
    }

    fn interpolate(&self, i: usize, a: f64) -> Pose {
        if a == 0.0 {
            return self.poses[i];
        }
        let (p0, p1) = (&self.poses[i], &self.poses[i + 1]);
        let p = p0.translation.vector.lerp(&p1.translation.vector, a);
        let q = p0
            .rotation
            .try_slerp(&p1.rotation, a, 1e-12)
            .unwrap_or(p0.rotation);
        pose::pose(Vector3::from(p), q)
    }

    /// First and last time.
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }
}

impl ScalarTrack {
    /// Checks times and finiteness.
    pub fn validate(&self, what: &str) -> Result<(), GeometryError> {
        check_times(&|| what.to_string(), &self.t, self.v.len())?;
        for v in &self.v {
            GeometryError::check_finite(|| what.to_string(), *v)?;
        }
        Ok(())
    }

    /// Value at time `x`, linear, held at the ends.
    pub fn sample(&self, x: f64) -> f64 {
        let (i, a) = bracket(&self.t, x);
        self.interpolate(i, a)
    }

    /// Value at a fractional sample index, interpolated as [`ScalarTrack::sample`].
    pub fn at_index(&self, x: f64) -> f64 {
        let (i, a) = split_index(x, self.v.len());
        self.interpolate(i, a)
    }

    fn interpolate(&self, i: usize, a: f64) -> f64 {
        if a == 0.0 {
            self.v[i]
        } else {
            self.v[i] * (1.0 - a) + self.v[i + 1] * a
        }
    }

    /// First and last time.
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }
}

impl Demonstration {
    /// Checks every track.
    pub fn validate(&self) -> Result<(), GeometryError> {
        if self.arms.is_empty() {
            return Err(GeometryError::Invalid {
                what: "demonstration has no arms".into(),
            });
        }
        for (name, arm) in &self.arms {
            arm.ee.validate(&format!("arm {name}: end-effector"))?;
            arm.gripper.validate(&format!("arm {name}: gripper"))?;
        }
        for (name, f) in &self.frames {
            f.validate(&format!("frame {name}"))?;
        }
        Ok(())
    }

    /// The time span every track covers.
    pub fn common_span(&self) -> (f64, f64) {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        let mut take = |(a, b): (f64, f64)| {
            lo = lo.max(a);
            hi = hi.min(b);
        };
        for arm in self.arms.values() {
            take(arm.ee.span());
            take(arm.gripper.span());
        }
        for f in self.frames.values() {
            take(f.span());
        }
        (lo, hi)
    }

    /// Number of samples (of the first arm's end-effector track).
    pub fn len(&self) -> usize {
        self.arms.values().next().map_or(0, |a| a.ee.t.len())
    }

    /// Whether the demonstration holds no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// All tracks on one grid at `rate_hz` over the span they all cover, starting at 0 s.
    pub fn resample(&self, rate_hz: f64) -> Result<Demonstration, GeometryError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(GeometryError::Invalid {
                what: format!("resample rate must be positive, got {rate_hz}"),
            });
        }
        self.validate()?;
        let (lo, hi) = self.common_span();
        if !(hi > lo) {
            return Err(GeometryError::Invalid {
                what: format!("tracks share no time span (common span {lo:.3}..{hi:.3} s)"),
            });
        }
        let n = ((hi - lo) * rate_hz + 1e-9).floor() as usize + 1;
        if n < 2 {
            return Err(GeometryError::TooFew {
                what: "samples after resampling".into(),
                needed: 2,
                got: n,
            });
        }
        let grid: Vec<f64> = (0..n).map(|i| lo + i as f64 / rate_hz).collect();
        let rebased: Vec<f64> = grid.iter().map(|x| x - lo).collect();
        let pose_track = |tr: &PoseTrack| PoseTrack {
            t: rebased.clone(),
            poses: grid.iter().map(|x| tr.sample(*x)).collect(),
        };
        let scalar_track = |tr: &ScalarTrack| ScalarTrack {
            t: rebased.clone(),
            v: grid.iter().map(|x| tr.sample(*x)).collect(),
        };
        let arms = self
            .arms
            .iter()
            .map(|(k, a)| {
                (
                    k.clone(),
                    ArmTrack {
                        ee: pose_track(&a.ee),
                        gripper: scalar_track(&a.gripper),
                    },
                )
            })
            .collect();
        let frames = self
            .frames
            .iter()
            .map(|(k, f)| (k.clone(), pose_track(f)))
            .collect();
        let ground_truth = self.ground_truth.as_ref().map(|gt| GroundTruth {
            grasps: gt
                .grasps
                .iter()
                .map(|g| GraspInterval {
                    start: g.start - lo,
                    end: g.end - lo,
                    ..g.clone()
                })
                .collect(),
            skill_changes: gt
                .skill_changes
                .iter()
                .map(|c| SkillChange {
                    t: c.t - lo,
                    ..c.clone()
                })
                .collect(),
        });
        Ok(Demonstration {
            arms,
            frames,
            ground_truth,
        })
    }
}

impl Dataset {
    /// Checks that there are demos, that each is valid, and that all share arms and frames;
    /// errors name the demo (0-based) and what differs.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let first = self.demos.first().ok_or_else(|| GeometryError::TooFew {
            what: "dataset demonstrations".into(),
            needed: 1,
            got: 0,
        })?;
        let arms: Vec<&String> = first.arms.keys().collect();
        let frames: Vec<&String> = first.frames.keys().collect();
        for (i, d) in self.demos.iter().enumerate() {
            d.validate().map_err(|e| GeometryError::Invalid {
                what: format!("demo {i}: {e}"),
            })?;
            let a: Vec<&String> = d.arms.keys().collect();
            let f: Vec<&String> = d.frames.keys().collect();
            if a != arms {
                return Err(GeometryError::Invalid {
                    what: format!("demo {i} has arms {a:?}, demo 0 has {arms:?}"),
                });
            }
            if f != frames {
                return Err(GeometryError::Invalid {
                    what: format!("demo {i} has frames {f:?}, demo 0 has {frames:?}"),
                });
            }
        }
        Ok(())
    }

    /// Every demo resampled to the dataset's rate.
    pub fn resampled(&self) -> Result<Dataset, GeometryError> {
        self.validate()?;
        let demos = self
            .demos
            .iter()
            .enumerate()
            .map(|(i, d)| {
                d.resample(self.rate_hz)
                    .map_err(|e| GeometryError::Invalid {
                        what: format!("demo {i}: {e}"),
                    })
            })
            .collect::<Result<_, _>>()?;
        Ok(Dataset {
            task: self.task.clone(),
            rate_hz: self.rate_hz,
            demos,
        })
    }
}
