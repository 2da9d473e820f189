//! Shared scene layout: the table, arm homes and reaches, and expert building blocks.

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

use rand::Rng;

use super::Config;
use crate::GRIPPER_OPEN;
use crate::agent::Observation;
use crate::error::SimError;
use crate::geometry::{Aabb, down, random_offset, translation};
use crate::record::DemoOptions;
use crate::script::{Segment, Timing, hold};
use crate::world::{Arm, World};

/// Arm names of unimanual tasks.
pub const UNIMANUAL: &[&str] = &["arm"];
/// Arm names of bimanual tasks.
pub const BIMANUAL: &[&str] = &["left", "right"];

/// Reach of the single arm.
pub const ARM_BOUNDS: Aabb = Aabb::new([0.15, -0.55, 0.0], [0.85, 0.55, 0.7]);
/// Reach of the left arm (mounted on the +y side, reaching a little past the middle).
pub const LEFT_BOUNDS: Aabb = Aabb::new([0.15, -0.3, 0.0], [0.85, 0.6, 0.7]);
/// Reach of the right arm.
pub const RIGHT_BOUNDS: Aabb = Aabb::new([0.15, -0.6, 0.0], [0.85, 0.3, 0.7]);

/// Adds the arms of a task at their home poses (grippers down, open).
pub fn add_arms(world: &mut World, arms: &[&str]) {
    for &name in arms {
        let (home, bounds) = match name {
            "left" => (pose(Vector3::new(0.4, 0.3, 0.35), down(0.0)), LEFT_BOUNDS),
            "right" => (pose(Vector3::new(0.4, -0.3, 0.35), down(0.0)), RIGHT_BOUNDS),
            _ => (pose(Vector3::new(0.4, 0.0, 0.35), down(0.0)), ARM_BOUNDS),
        };
        world.add_arm(Arm::new(name, home, bounds));
    }
}

/// A human-like grasp offset: 2–4 mm in a random direction, ~0.02 rad, times
/// `opts.grasp_noise_scale`. The draws are the same whatever the scale (only their size
/// changes), and at scale 1 the result is bit-identical to the unscaled offset.
pub fn grasp_noise(rng: &mut ChaCha8Rng, opts: &DemoOptions) -> Pose {
    let s = opts.grasp_noise_scale;
    random_offset(rng, (0.002 * s, 0.004 * s), 0.02 * s)
}

/// `d` metres back along the gripper's approach axis (EE −z), in the EE frame.
pub fn backoff(d: f64) -> Pose {
    translation(0.0, 0.0, -d)
}

/// A pose raised by `dz` in the world.
pub fn raised(p: &Pose, dz: f64) -> Pose {
    let mut q = *p;
    q.translation.vector.z += dz;
    q
}

/// Of the `n`-fold symmetric variants of a top-down `site` (world pose), the one whose
/// jaw axis is closest to `ee_yaw`, so the expert does not spin the wrist needlessly.
pub fn nearest_fold(site: &Pose, n: u32, ee: &Pose) -> Pose {
    let step = std::f64::consts::TAU / f64::from(n.max(1));
    (0..n.max(1))
        .map(|k| {
            site * Pose::from_parts(
                nalgebra::Translation3::identity(),
                crate::geometry::rz(step * f64::from(k)),
            )
        })
        .min_by(|a, b| {
            let da = a.rotation.angle_to(&ee.rotation);
            let db = b.rotation.angle_to(&ee.rotation);
            da.total_cmp(&db)
        })
        .unwrap_or(*site)
}

/// A uniformly random `(x, y)` inside `region`: where object placements are drawn.
pub fn uniform_xy(rng: &mut ChaCha8Rng, region: &Aabb) -> (f64, f64) {
    (
        rng.random_range(region.min[0]..=region.max[0]),
        rng.random_range(region.min[1]..=region.max[1]),
    )
}

/// How every expert takes hold of a grasp site: reach to 10 cm behind `grasp` (0.25 m/s, at
/// least `reach_min` s), move onto it in 0.8 s, close the gripper in 0.5 s. `labels` name the
/// first two segments.
pub fn take_hold<G>(labels: [&'static str; 2], grasp: G, reach_min: f64) -> [Segment; 3]
where
    G: Fn(&Observation, &Observation) -> Option<Pose> + Send + Clone + 'static,
{
    let behind = grasp.clone();
    [
        Segment::new(
            labels[0],
            Timing::Speed {
                speed: 0.25,
                min: reach_min,
            },
            GRIPPER_OPEN,
            Box::new(move |o, s| Some(behind(o, s)? * backoff(0.1))),
        ),
        Segment::new(labels[1], Timing::Fixed(0.8), GRIPPER_OPEN, Box::new(grasp)),
        Segment::new("close", Timing::Fixed(0.5), 0.0, hold()),
    ]
}

/// Each segment with its own timing jitter (±15 %), drawn in order: how every expert varies
/// its pace like a human demonstrator does.
pub fn jittered(segments: Vec<Segment>, rng: &mut ChaCha8Rng) -> Vec<Segment> {
    segments
        .into_iter()
        .map(|s| s.jitter(crate::script::jitter(rng)))
        .collect()
}

/// The end-effector goal that puts the object `object`, held by `arm`, at `target`: the
/// grasp offset is the one observed when the segment starts, so grasp imprecision carries
/// into the placement exactly as it would for a human.
pub fn held_at<F>(
    arm: &'static str,
    object: &'static str,
    target: F,
) -> impl Fn(&Observation, &Observation) -> Option<Pose> + Send + Clone + 'static
where
    F: Fn(&Observation, &Observation) -> Option<Pose> + Send + Clone + 'static,
{
    move |o, s| {
        let (obj0, ee0) = (s.frames.get(object)?, s.ee.get(arm)?);
        Some(target(o, s)? * obj0.inv_mul(ee0))
    }
}

/// Whether `p` is within an arm's reach `bounds` with `margin` to spare horizontally (and
/// inside it vertically): table-level points must not fail a margin meant for the sides.
pub fn reachable(bounds: &Aabb, p: &Vector3<f64>, margin: f64) -> bool {
    (0..2).all(|i| p[i] >= bounds.min[i] + margin && p[i] <= bounds.max[i] - margin)
        && p.z >= bounds.min[2]
        && p.z <= bounds.max[2]
}

/// The placement of `name` in a task's sampled configuration, or an error naming the task and
/// the missing object (a configuration built by hand, or for another task).
pub fn placed(config: &Config, task: &str, name: &str) -> Result<Pose, SimError> {
    config.get(name).copied().ok_or_else(|| SimError::World {
        what: format!("{task} config lacks `{name}`"),
    })
}

/// `lift`: straight up by `dz` from where the arm was when the segment started, for `seconds`,
/// jaws closed (what every expert does right after a grasp).
pub fn lift(arm: &'static str, seconds: f64, dz: f64) -> Segment {
    Segment::new(
        "lift",
        Timing::Fixed(seconds),
        0.0,
        Box::new(move |_, s| Some(raised(s.ee.get(arm)?, dz))),
    )
}
