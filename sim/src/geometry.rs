//! Small geometric helpers the world, tasks and experts share.

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Height of the table top; everything rests on it unless supported by another object.
pub const TABLE_Z: f64 = 0.0;

/// An axis-aligned box, used for workspaces (arm reach, object regions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl Aabb {
    /// A box from its corners.
    pub const fn new(min: [f64; 3], max: [f64; 3]) -> Self {
        Self { min, max }
    }

    /// Whether `p` lies inside (with a tolerance `eps`).
    pub fn contains(&self, p: &Vector3<f64>, eps: f64) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] - eps && p[i] <= self.max[i] + eps)
    }

    /// `p` clamped into the box.
    pub fn clamp(&self, p: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from_fn(|i, _| p[i].clamp(self.min[i], self.max[i]))
    }
}

/// Rotation about world z.
pub fn rz(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
}

/// The orientation of a gripper pointing straight down (EE z = world −z) with jaw axis
/// (EE x) at `yaw` about world z.
pub fn down(yaw: f64) -> UnitQuaternion<f64> {
    rz(yaw) * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

/// A pose from a position and a yaw (objects stand upright on the table).
pub fn yaw_pose(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
    pose(Vector3::new(x, y, z), rz(yaw))
}

/// A pure translation.
pub fn translation(x: f64, y: f64, z: f64) -> Pose {
    Pose::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

/// Interpolates between two poses: linear in position, slerp in orientation.
pub fn interpolate(a: &Pose, b: &Pose, s: f64) -> Pose {
    let p = a.translation.vector.lerp(&b.translation.vector, s);
    let q = a
        .rotation
        .try_slerp(&b.rotation, s, 1e-9)
        .unwrap_or(b.rotation);
    pose(p, q)
}

/// The min-jerk time scaling `10τ³ − 15τ⁴ + 6τ⁵`: zero velocity and acceleration at both
/// ends, the profile of human point-to-point reaching.
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// Angle between the z axes of two orientations (tilt, ignoring rotation about z).
pub fn z_axis_angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let za = a * Vector3::z();
    let zb = b * Vector3::z();
    za.dot(&zb).clamp(-1.0, 1.0).acos()
}

/// A uniformly random unit vector.
pub fn random_unit<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A small random pose offset: position of magnitude in `pos` (metres) in a random direction
/// and a rotation of `rot` radians about a random axis. Used for human-like grasp variation.
pub fn random_offset<R: Rng + ?Sized>(rng: &mut R, pos: (f64, f64), rot: f64) -> Pose {
    let p = random_unit(rng) * rng.random_range(pos.0..=pos.1);
    let axis = nalgebra::Unit::new_normalize(random_unit(rng));
    pose(
        p,
        UnitQuaternion::from_axis_angle(&axis, rot * rng.random_range(0.5..=1.0)),
    )
}

/// Uniform sample in `[lo, hi]` (degenerate ranges allowed).
pub fn uniform<R: Rng + ?Sized>(rng: &mut R, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo {
        rng.random_range(lo..=hi)
    } else {
        lo
    }
}

/// A 64-bit mix (splitmix64 finaliser), so per-episode seeds derived from one run seed are
/// decorrelated and independent of thread scheduling.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of episode `index` of a run seeded with `seed`.
pub fn episode_seed(seed: u64, index: u64) -> u64 {
    mix64(seed ^ mix64(index))
}
