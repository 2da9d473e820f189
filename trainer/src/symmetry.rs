//! Symmetric objects: a frame that looks the same after an n-fold turn about its z axis.
//!
//! A tracker reports *some* pose of a symmetric object (a bottle, a sponge) and a person grasps
//! it at whichever symmetric side is convenient, so across demos the end-effector's pose in the
//! object frame falls into n clusters; one Gaussian per step averages them into a pose that
//! grasps nothing. Training therefore turns each demo's frame, per skill, by the variant that
//! aligns it best with demo 0 where the skill ends (its goal; the way there may differ); at
//! run time the policy picks, when a skill starts, the variant under which the skill's streams
//! agree best at its end: the person's habits (grasping a round bottle from the robot's side)
//! live in the other streams, and the chosen side reproduces them.

use dynamac_core::pose::{self, Pose};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

/// The turn of variant `v` of an `n`-fold symmetry about the frame's z axis.
pub fn variant(n: u32, v: u32) -> Pose {
    let angle = std::f64::consts::TAU * f64::from(v) / f64::from(n.max(1));
    Pose::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle),
    )
}

/// Share of a skill's last steps that decide a demo's variant.
const GOAL_SHARE: f64 = 0.1;

/// First step of the goal of a skill `n` steps long: its last [`GOAL_SHARE`], at least one
/// step (none for an empty skill). Where a skill ends is what it is about; symmetric frames,
/// hand variants and stale arms are all judged there.
pub(crate) fn goal_start(n: usize) -> usize {
    n - ((n as f64 * GOAL_SHARE).ceil() as usize).clamp(1.min(n), n)
}

/// Mismatch of two local pose sequences over their last [`GOAL_SHARE`] of steps: position in
/// units of 5 cm plus rotation angle, summed.
fn mismatch(a: &[Pose], b: &[Pose]) -> f64 {
    let n = a.len().min(b.len());
    a.iter()
        .zip(b)
        .skip(goal_start(n))
        .map(|(x, y)| {
            let (dp, dr) = pose::distance(x, y);
            dp / 0.05 + dr
        })
        .sum()
}

/// Turns every demo's frame poses (`frame_world[demo][step]`) by the variant of an `n`-fold
/// symmetry that makes the end-effector's local poses agree best with demo 0's; returns the
/// chosen variants.
pub fn align(frame_world: &mut [Vec<Pose>], ee_world: &[Vec<Pose>], n: u32) -> Vec<u32> {
    let local = |f: &[Pose], e: &[Pose], v: u32| -> Vec<Pose> {
        let turn = variant(n, v);
        f.iter()
            .zip(e)
            .map(|(f, e)| pose::to_local(&(f * turn), e))
            .collect()
    };
    let Some(first) = frame_world.first() else {
        return Vec::new();
    };
    let reference = local(first, &ee_world[0], 0);
    let mut chosen = vec![0];
    for (f, e) in frame_world.iter_mut().zip(ee_world).skip(1) {
        let best = (0..n.max(1))
            .min_by(|a, b| {
                mismatch(&local(f, e, *a), &reference)
                    .total_cmp(&mismatch(&local(f, e, *b), &reference))
            })
            .unwrap_or(0);
        let turn = variant(n, best);
        for p in f.iter_mut() {
            *p *= turn;
        }
        chosen.push(best);
    }
    chosen
}
