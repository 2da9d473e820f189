//! The policy's targets as a moving reference: a first-order hold.
//!
//! The policy proposes a pose once per model period (50 ms at 20 Hz) and the loop runs at
//! 100 Hz to 1 kHz. Handing the limiter each sample as a target that stands still makes it
//! brake toward every one, so the arm trails by centimetres what the policy asks for, and
//! two arms that follow each other's measured poses start to oscillate. The hold instead
//! moves the reference from where it was to the new target over one model period, at a
//! constant velocity the limiter follows: the same interpolation DynaBench's arms apply to
//! the policy's commands, so the deployed loop moves as the evaluated one does.

use dynamac_core::Pose;
use dynamac_safety::Velocity;

/// One arm's reference between two policy steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderHold {
    from: Pose,
    to: Pose,
    /// When the newest target arrived (seconds).
    since: f64,
    /// Seconds over which the reference moves from `from` to `to` (the model's period).
    period: f64,
}

impl FirstOrderHold {
    /// A reference standing at `target` from `now`: the first target after a start or a
    /// scene reset, with nothing to interpolate from.
    pub fn at(target: Pose, now: f64, period: f64) -> Self {
        Self {
            from: target,
            to: target,
            since: now,
            period,
        }
    }

    /// A new target at `now`: the reference moves from where it is now to `target` over one
    /// period.
    pub fn retarget(&mut self, target: Pose, now: f64) {
        self.from = self.sample(now).0;
        self.to = target;
        self.since = now;
    }

    /// The reference at time `t` and its velocity there (zero once it has reached the
    /// newest target, and for a period that is not positive).
    pub fn sample(&self, t: f64) -> (Pose, Velocity) {
        if !(self.period > 0.0 && self.period.is_finite()) {
            return (self.to, Velocity::default());
        }
        let s = (t - self.since) / self.period;
        if !(s < 1.0) {
            return (self.to, Velocity::default());
        }
        let s = s.max(0.0);
        let step = self.to.rotation * self.from.rotation.inverse();
        let p = self
            .from
            .translation
            .vector
            .lerp(&self.to.translation.vector, s);
        // The shorter way round, as the limiter measures its error.
        let turn = dynamac_core::quat::log_e(&step) * 2.0;
        let q = dynamac_core::quat::exp_e(&(turn * (0.5 * s))) * self.from.rotation;
        let velocity = Velocity {
            linear: (self.to.translation.vector - self.from.translation.vector) / self.period,
            angular: turn / self.period,
        };
        (dynamac_core::pose::pose(p, q), velocity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    fn at(x: f64, yaw: f64) -> Pose {
        dynamac_core::pose::pose(
            Vector3::new(x, 0.0, 0.3),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        )
    }

    #[test]
    fn the_reference_moves_from_the_last_to_the_new_target_over_one_period() {
        let mut h = FirstOrderHold::at(at(0.0, 0.0), 0.0, 0.05);
        h.retarget(at(0.01, 0.1), 1.0);
        let (mid, v) = h.sample(1.025);
        assert!((mid.translation.x - 0.005).abs() < 1e-12);
        assert!((mid.rotation.angle() - 0.05).abs() < 1e-12);
        assert!((v.linear.x - 0.2).abs() < 1e-12);
        assert!((v.angular.z - 2.0).abs() < 1e-9);
        let (end, v) = h.sample(1.05);
        assert_eq!(end, at(0.01, 0.1));
        assert_eq!(v, Velocity::default());
        // A new target half-way: the reference leaves from where it was, not from the old
        // target's end.
        h.retarget(at(0.02, 0.1), 1.025);
        let (start, _) = h.sample(1.025);
        assert!((start.translation.x - 0.005).abs() < 1e-12);
    }

    #[test]
    fn the_shorter_way_round_is_taken() {
        let mut h = FirstOrderHold::at(at(0.0, 3.0), 0.0, 0.05);
        h.retarget(at(0.0, -3.0), 0.0);
        let (_, v) = h.sample(0.0);
        // 6 rad one way is 0.28 rad the other.
        let short = std::f64::consts::TAU - 6.0;
        assert!((v.angular.norm() - short / 0.05).abs() < 1e-9, "{v:?}");
    }
}
