//! Cartesian speed and acceleration limits, and the rate limiter that enforces them.
//!
//! A policy or a teleoperator proposes a *target* pose; what reaches the robot is a
//! *setpoint* that moves toward the target no faster than [`Limits`] allow. Doing this in the
//! setpoint rather than in the robot's own reflexes means an implausible proposal (a policy
//! glitch, a tracking jump, a teleop device slip) turns into a slow, bounded motion instead of
//! a libfranka "acceleration discontinuity" abort, or worse, a fast swing into the scene.
//!
//! # The profile
//!
//! Translation and rotation are limited independently (each has its own speed and
//! acceleration), each as a vector in the world frame:
//!
//! * translation: the error is `target.p − setpoint.p`;
//! * rotation: the error is the rotation vector (axis·angle, full angle, shortest way round)
//!   of `target.q · setpoint.q⁻¹`, i.e. a **world-frame** rotation error, and the setpoint is
//!   advanced as `exp(ω·dt) · setpoint.q`. (For a static target this is the same geodesic as
//!   the body-frame error `setpoint⁻¹·target`; the world frame is chosen because the angular
//!   velocity and its change are then plain world-frame vectors, like the linear ones.)
//!
//! Each period the desired velocity points at the target with the speed
//! `min(max_speed, stopping speed)`, where the stopping speed is the largest speed from which
//! the *discrete* deceleration ramp (`v, v − a·dt, v − 2a·dt, …`) still stops exactly on the
//! target. (This is the discrete-time counterpart of `sqrt(2·a·d)`; the continuous formula
//! overshoots by up to `a·dt²/8` per approach.) The velocity then moves toward the desired
//! one by at most `max_accel·dt`. When the target can be reached in this very period within
//! both limits, and the velocity left over can be stopped in one more period, the setpoint
//! snaps onto the target exactly, so a static target is reached bit for bit.
//!
//! The limits are hard: `|Δp|/dt ≤ max_speed` and `|Δv| ≤ max_accel·dt` for every step
//! (same for rotation). With a constant `dt` and a static target this also means no
//! overshoot. If `dt` shrinks sharply mid-approach, or the target moves, the setpoint may pass
//! the target and come back rather than break the acceleration limit.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use tracing::debug;

use dynamac_core::Pose;
use dynamac_core::quat;

use crate::error::SafetyError;

/// Franka FR3 maximum translational velocity of the end effector, m/s (libfranka
/// `rate_limiting.h`).
pub const FR3_MAX_SPEED: f64 = 3.0;
/// Franka FR3 maximum rotational velocity of the end effector, rad/s.
pub const FR3_MAX_ANG_SPEED: f64 = 2.5;
/// Franka FR3 maximum translational acceleration of the end effector, m/s².
pub const FR3_MAX_ACCEL: f64 = 9.0;
/// Franka FR3 maximum rotational acceleration of the end effector, rad/s².
pub const FR3_MAX_ANG_ACCEL: f64 = 17.0;

/// Relative slack on the snap test: the last step of an exact ramp sits on the acceleration
/// limit, and rounding must not turn that into one extra (equally limited) step.
const SNAP_TOLERANCE: f64 = 1e-10;

/// Cartesian limits on the commanded setpoint of one arm.
///
/// The defaults are a small fraction of the Franka FR3's Cartesian limits
/// ([`FR3_MAX_SPEED`] 3.0 m/s, [`FR3_MAX_ANG_SPEED`] 2.5 rad/s, [`FR3_MAX_ACCEL`] 9 m/s²,
/// [`FR3_MAX_ANG_ACCEL`] 17 rad/s², from libfranka's `rate_limiting.h`): a learned policy next
/// to people and objects should move like a careful human, not like the robot can.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Maximum linear speed of the setpoint, m/s.
    pub max_speed: f64,
    /// Maximum angular speed of the setpoint, rad/s.
    pub max_ang_speed: f64,
    /// Maximum change of the linear velocity, m/s².
    pub max_accel: f64,
    /// Maximum change of the angular velocity, rad/s².
    pub max_ang_accel: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_speed: 0.25,
            max_ang_speed: 0.5,
            max_accel: 2.0,
            max_ang_accel: 4.0,
        }
    }
}

impl Limits {
    /// Checks that every limit is finite, positive and within the FR3's own limit (a larger
    /// value would only move the rejection from here into the robot's reflexes).
    pub fn validate(&self) -> Result<(), SafetyError> {
        let checks = [
            ("limits.max_speed", self.max_speed, FR3_MAX_SPEED, "m/s"),
            (
                "limits.max_ang_speed",
                self.max_ang_speed,
                FR3_MAX_ANG_SPEED,
                "rad/s",
            ),
            ("limits.max_accel", self.max_accel, FR3_MAX_ACCEL, "m/s²"),
            (
                "limits.max_ang_accel",
                self.max_ang_accel,
                FR3_MAX_ANG_ACCEL,
                "rad/s²",
            ),
        ];
        for (field, value, fr3, unit) in checks {
            SafetyError::check_positive(field, value)?;
            if value > fr3 {
                return Err(SafetyError::invalid(
                    field,
                    format!("{value} {unit} exceeds the Franka FR3 limit of {fr3} {unit}"),
                ));
            }
        }
        Ok(())
    }

    /// Whether the limiter can work with these values at all (finite and positive); checked
    /// every step so that a corrupted value holds instead of producing NaN.
    fn usable(&self) -> bool {
        [
            self.max_speed,
            self.max_ang_speed,
            self.max_accel,
            self.max_ang_accel,
        ]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0)
    }
}

/// Whether every component of a pose is finite.
pub(crate) fn pose_is_finite(pose: &Pose) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
}

/// How a target moves, world frame: linear m/s and angular rad/s (a rotation vector per
/// second, applied on the left like the limiter's own angular velocity). Zero for a target
/// that stands still.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Velocity {
    /// Linear velocity, m/s.
    pub linear: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular: Vector3<f64>,
}

/// The commanded setpoint of one arm, moving toward a target within [`Limits`].
///
/// See the [module documentation](self) for the profile. The limiter keeps its own velocity
/// (world frame), which is what the acceleration limit applies to; it never reads the
/// measured pose, so a lagging robot does not make the command jump.
#[derive(Debug, Clone, PartialEq)]
pub struct RateLimiter {
    setpoint: Pose,
    /// Linear velocity of the setpoint, world frame, m/s.
    lin_vel: Vector3<f64>,
    /// Angular velocity of the setpoint, world frame, rad/s.
    ang_vel: Vector3<f64>,
}

impl RateLimiter {
    /// A limiter at rest at `start` (normally the measured pose of the arm).
    ///
    /// `start` must be finite; the [`SafetyLayer`](crate::SafetyLayer) only initialises from
    /// finite measured poses. A non-finite start holds forever (every step refuses to move).
    pub fn new(start: Pose) -> Self {
        Self {
            setpoint: start,
            lin_vel: Vector3::zeros(),
            ang_vel: Vector3::zeros(),
        }
    }

    /// The current setpoint: what should be sent to the robot.
    pub fn setpoint(&self) -> Pose {
        self.setpoint
    }

    /// Current speeds of the setpoint: `(linear m/s, angular rad/s)`.
    pub fn velocity(&self) -> (f64, f64) {
        (self.lin_vel.norm(), self.ang_vel.norm())
    }

    /// Linear velocity of the setpoint, world frame, m/s.
    pub fn linear_velocity(&self) -> Vector3<f64> {
        self.lin_vel
    }

    /// Angular velocity of the setpoint, world frame, rad/s.
    pub fn angular_velocity(&self) -> Vector3<f64> {
        self.ang_vel
    }

    /// Advances the setpoint by one period of `dt` seconds toward `target` and returns it.
    ///
    /// A `dt` that is not finite and positive, a non-finite target, unusable limits or a
    /// non-finite setpoint all [`hold`](Self::hold) instead: the output is never NaN.
    pub fn step(&mut self, target: &Pose, dt: f64, limits: &Limits) -> Pose {
        self.follow(target, &Velocity::default(), dt, limits)
    }

    /// Advances the setpoint by one period toward a *moving* target: `target` is where it is
    /// at the end of this period and `velocity` how it moves then.
    ///
    /// A policy's targets come at 20 Hz and a loop interpolates them into a reference that
    /// moves. Approaching each sample as if it stood still would brake toward it every
    /// period, and the setpoint would trail a reference that is well within the limits by
    /// centimetres; two arms that follow each other's measured poses then oscillate. Here
    /// the profile of [`step`](Self::step) runs in the frame moving with the target, so a
    /// reference within the limits is tracked exactly once caught up, and the speed and
    /// acceleration limits still hold in the world frame. A zero velocity is `step`.
    ///
    /// A non-finite velocity counts as zero; a velocity above the speed limit is followed at
    /// the limit.
    pub fn follow(&mut self, target: &Pose, velocity: &Velocity, dt: f64, limits: &Limits) -> Pose {
        if !(dt > 0.0 && dt.is_finite()) {
            debug!(dt, "rate limiter: invalid period, holding");
            self.hold();
            return self.setpoint;
        }
        if !pose_is_finite(target) || !pose_is_finite(&self.setpoint) || !limits.usable() {
            debug!("rate limiter: non-finite target, setpoint or limits, holding");
            self.hold();
            return self.setpoint;
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        let (v_lin, v_ang) = if finite(&velocity.linear) && finite(&velocity.angular) {
            (
                velocity.linear.cap_magnitude(limits.max_speed),
                velocity.angular.cap_magnitude(limits.max_ang_speed),
            )
        } else {
            debug!("rate limiter: non-finite target velocity, taken as zero");
            (Vector3::zeros(), Vector3::zeros())
        };

        // Translation.
        let e = target.translation.vector - self.setpoint.translation.vector;
        let (v, snap) = moving_approach(
            &e,
            &self.lin_vel,
            &v_lin,
            dt,
            limits.max_speed,
            limits.max_accel,
        );
        self.lin_vel = v;
        let p = if snap {
            target.translation.vector
        } else {
            self.setpoint.translation.vector + v * dt
        };

        // Rotation, as a world-frame rotation vector.
        // Exactly zero once arrived (`q·q⁻¹` leaves ~1e-16 of rounding, which would be a
        // residual angular velocity at rest).
        let err = if target.rotation == self.setpoint.rotation {
            Vector3::zeros()
        } else {
            rotation_vector(&(target.rotation * self.setpoint.rotation.inverse()))
        };
        let (w, snap) = moving_approach(
            &err,
            &self.ang_vel,
            &v_ang,
            dt,
            limits.max_ang_speed,
            limits.max_ang_accel,
        );
        self.ang_vel = w;
        let q = if snap {
            target.rotation
        } else {
            let q = exp_rotation_vector(&(w * dt)) * self.setpoint.rotation;
            // Renormalise: thousands of products per minute would otherwise drift off S3.
            UnitQuaternion::new_normalize(q.into_inner())
        };

        self.setpoint = Pose::from_parts(p.into(), q);
        self.setpoint
    }

    /// Stops the commanded motion immediately: zero velocity, setpoint unchanged.
    ///
    /// This is deliberately abrupt (no deceleration ramp): it is what a fault, a pause or a
    /// stop must do, and the robot's own controller turns it into a physical stop.
    pub fn hold(&mut self) {
        self.lin_vel = Vector3::zeros();
        self.ang_vel = Vector3::zeros();
    }

    /// Moves the setpoint to `pose` with zero velocity (e.g. at an episode reset, so the arm
    /// does not sweep back to an old setpoint). A non-finite `pose` is ignored and the limiter
    /// holds where it is.
    pub fn reset(&mut self, pose: Pose) {
        if pose_is_finite(&pose) {
            self.setpoint = pose;
        } else {
            debug!("rate limiter: non-finite reset pose ignored");
        }
        self.hold();
    }
}

/// The result of one period of [`approach`]: the new velocity, and whether the setpoint lands
/// exactly on the target (then the velocity is the exact displacement divided by `dt`).
#[derive(Debug, Clone, Copy)]
enum Approach {
    Snap(Vector3<f64>),
    Move(Vector3<f64>),
}

/// One period of bounded-speed, bounded-acceleration motion toward the error vector `e`
/// from the velocity `v`.
fn approach(e: &Vector3<f64>, v: &Vector3<f64>, dt: f64, vmax: f64, amax: f64) -> Approach {
    let h = amax * dt;
    let d = e.norm();

    // Reach the target in this period if that is within both limits and the velocity left
    // over can be stopped within one more period of the same length.
    let w = e / dt;
    let w_norm = w.norm();
    if w_norm <= vmax.min(h) * (1.0 + SNAP_TOLERANCE)
        && (w - v).norm() <= h * (1.0 + SNAP_TOLERANCE)
        && w.iter().all(|x| x.is_finite())
    {
        return Approach::Snap(w);
    }

    let desired = if d > 0.0 {
        e * (stopping_speed(d, dt, h, vmax) / d)
    } else {
        Vector3::zeros()
    };
    let change = (desired - v).cap_magnitude(h);
    // Only bites when the limits were lowered while moving: speed wins over acceleration.
    Approach::Move((v + change).cap_magnitude(vmax))
}

/// One period of [`approach`] in the frame moving with the target at `v_target`: the error
/// to close is what is left at the end of the period once the target's own motion is taken
/// out. Returns the world-frame velocity and whether the setpoint lands on the target. The
/// world-frame limits are then enforced on top (the target's velocity may change from one
/// period to the next by more than the acceleration limit), and a capped velocity no longer
/// lands.
fn moving_approach(
    e: &Vector3<f64>,
    v: &Vector3<f64>,
    v_target: &Vector3<f64>,
    dt: f64,
    vmax: f64,
    amax: f64,
) -> (Vector3<f64>, bool) {
    if *v_target == Vector3::zeros() {
        return match approach(e, v, dt, vmax, amax) {
            Approach::Snap(w) => (w, true),
            Approach::Move(w) => (w, false),
        };
    }
    let relative = approach(&(e - v_target * dt), &(v - v_target), dt, vmax, amax);
    let (u, snap) = match relative {
        Approach::Snap(u) => (u, true),
        Approach::Move(u) => (u, false),
    };
    let wanted = v_target + u;
    // Not `v + (wanted - v).cap_magnitude(h)`: under the limit that is not bit-equal to
    // `wanted`, and `kept` below asks whether the limits left `wanted` alone.
    let mut next = wanted;
    let change = next - v;
    let h = amax * dt;
    if change.norm() > h {
        next = v + change.cap_magnitude(h);
    }
    next = next.cap_magnitude(vmax);
    let kept = (next - wanted).norm() <= 1e-12 * (1.0 + wanted.norm());
    (if snap && kept { e / dt } else { next }, snap && kept)
}

/// Distance covered (in units of `dt`, i.e. the sum of speeds) by the discrete deceleration
/// ramp `u, u − h, u − 2h, …` (positive terms only).
fn ramp_sum(u: f64, h: f64) -> f64 {
    if u <= 0.0 {
        return 0.0;
    }
    // u = (m − 1 + f)·h with m terms and 0 < f ≤ 1.
    let m = (u / h).ceil().max(1.0);
    let f = u / h - (m - 1.0);
    h * (m * f + 0.5 * (m - 1.0) * m)
}

/// The largest speed `u ≤ vmax` from which the discrete ramp stops within distance `d`:
/// the inverse of [`ramp_sum`] at `d / dt`, capped at `vmax`.
fn stopping_speed(d: f64, dt: f64, h: f64, vmax: f64) -> f64 {
    let sum = d / dt;
    if !(ramp_sum(vmax, h) > sum) {
        return vmax;
    }
    // Here `sum < ramp_sum(vmax)`, so `x` and `m` are bounded by `vmax / h`.
    let x = sum / h;
    // Smallest m ≥ 1 with m(m+1)/2 ≥ x; the float estimate is off by at most one.
    let mut m = ((-1.0 + (1.0 + 8.0 * x).sqrt()) / 2.0).ceil().max(1.0);
    for _ in 0..4 {
        if 0.5 * m * (m + 1.0) < x {
            m += 1.0;
        } else if m > 1.0 && 0.5 * (m - 1.0) * m >= x {
            m -= 1.0;
        } else {
            break;
        }
    }
    let f = ((x - 0.5 * (m - 1.0) * m) / m).clamp(0.0, 1.0);
    (h * (m - 1.0 + f)).min(vmax)
}

/// Rotation vector (axis·full angle, angle in `[0, π]`) of a unit quaternion; accurate for
/// small angles (core's `log_e` uses `atan2`, not `acos`).
fn rotation_vector(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    quat::log_e(q) * 2.0
}

/// Inverse of [`rotation_vector`].
fn exp_rotation_vector(r: &Vector3<f64>) -> UnitQuaternion<f64> {
    quat::exp_e(&(r * 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_sum_and_stopping_speed_are_inverse() {
        let h = 0.002;
        for u in [1e-6, 0.001, 0.002, 0.0021, 0.01, 0.0999, 0.2] {
            let sum = ramp_sum(u, h);
            let dt = 0.001;
            let back = stopping_speed(sum * dt, dt, h, 1.0);
            assert!((back - u).abs() < 1e-12, "u {u} back {back}");
        }
    }

    #[test]
    fn ramp_sum_matches_explicit_sum() {
        let h = 0.3;
        for u in [0.1, 0.3, 0.31, 1.0, 2.05] {
            let mut s = 0.0;
            let mut x = u;
            while x > 0.0 {
                s += x;
                x -= h;
            }
            assert!((ramp_sum(u, h) - s).abs() < 1e-12, "u {u}");
        }
    }

    #[test]
    fn defaults_validate_and_fr3_bounds_are_enforced() {
        assert_eq!(Limits::default().validate(), Ok(()));
        let too_fast = Limits {
            max_speed: 3.5,
            ..Limits::default()
        };
        let err = too_fast.validate().expect_err("above FR3");
        assert!(err.to_string().contains("limits.max_speed"), "{err}");
        let nan = Limits {
            max_ang_accel: f64::NAN,
            ..Limits::default()
        };
        assert!(nan.validate().is_err());
        let zero = Limits {
            max_accel: 0.0,
            ..Limits::default()
        };
        assert!(zero.validate().is_err());
    }
}
