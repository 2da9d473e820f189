//! The rate limiter against its contract: hard speed and acceleration limits over random
//! targets and periods, exact arrival on a static target within the trapezoid time, no
//! overshoot, and holding on invalid input.

use dynamac_core::Pose;
use dynamac_safety::{Limits, RateLimiter, Velocity};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

/// Deterministic SplitMix64, so a failure reproduces exactly.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    fn vector(&mut self, r: f64) -> Vector3<f64> {
        Vector3::new(
            self.uniform(-r, r),
            self.uniform(-r, r),
            self.uniform(-r, r),
        )
    }
    fn pose(&mut self) -> Pose {
        Pose::from_parts(
            Translation3::from(self.vector(1.0)),
            UnitQuaternion::from_scaled_axis(self.vector(1.8)),
        )
    }
}

/// World-frame rotation vector of `q` (full angle), accurate for small angles.
fn rotvec(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    dynamac_core::quat::log_e(q) * 2.0
}

/// Finite-difference velocities of the step `a → b` over `dt`: (linear, angular).
fn velocities(a: &Pose, b: &Pose, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
    let v = (b.translation.vector - a.translation.vector) / dt;
    let w = rotvec(&(b.rotation * a.rotation.inverse())) / dt;
    (v, w)
}

/// `x ≤ limit` up to relative rounding (1e-9) plus an absolute 1e-10 (m/s or rad/s): finite
/// differences of metre-sized coordinates over sub-millisecond periods carry ~1e-13 of
/// rounding, far below anything a robot could feel.
fn within(x: f64, limit: f64) -> bool {
    x <= limit * (1.0 + 1e-9) + 1e-10
}

/// Asserts that the step `prev → sp` over `dt` keeps speed and acceleration (against the
/// previous step's velocities) within `limits`, and returns its velocities for the next step.
fn assert_within_limits(
    prev: &Pose,
    sp: &Pose,
    (v_prev, w_prev): (Vector3<f64>, Vector3<f64>),
    dt: f64,
    limits: &Limits,
    ctx: &str,
) -> (Vector3<f64>, Vector3<f64>) {
    let (v, w) = velocities(prev, sp, dt);
    assert!(
        within(v.norm(), limits.max_speed),
        "{ctx}: speed {}",
        v.norm()
    );
    assert!(
        within(w.norm(), limits.max_ang_speed),
        "{ctx}: angular speed {}",
        w.norm()
    );
    let dv = (v - v_prev).norm();
    let dw = (w - w_prev).norm();
    assert!(within(dv, limits.max_accel * dt), "{ctx}: Δv {dv}");
    assert!(within(dw, limits.max_ang_accel * dt), "{ctx}: Δω {dw}");
    (v, w)
}

fn random_limits(rng: &mut Rng) -> Limits {
    Limits {
        max_speed: rng.uniform(0.02, 3.0),
        max_ang_speed: rng.uniform(0.05, 2.5),
        max_accel: rng.uniform(0.1, 9.0),
        max_ang_accel: rng.uniform(0.2, 17.0),
    }
}

#[test]
fn never_exceeds_speed_or_acceleration_over_random_targets_and_periods() {
    let mut rng = Rng(0x0005_AFE7);
    let mut snaps = 0usize;
    let mut at_speed_limit = 0usize;
    let mut at_accel_limit = 0usize;
    for trial in 0..200 {
        let limits = random_limits(&mut rng);
        let mut lim = RateLimiter::new(rng.pose());
        let mut target = rng.pose();
        let (mut v_prev, mut w_prev) = (Vector3::zeros(), Vector3::zeros());
        let mut prev = lim.setpoint();
        for step in 0..1500 {
            // Targets: mostly held for a while (so the setpoint arrives), sometimes a leap
            // anywhere, sometimes a short move, sometimes a nudge while moving.
            let r = rng.uniform(0.0, 1.0);
            if r < 0.01 {
                target = rng.pose();
            } else if r < 0.04 {
                target = Pose::from_parts(
                    Translation3::from(target.translation.vector + rng.vector(0.03)),
                    UnitQuaternion::from_scaled_axis(rng.vector(0.05)) * target.rotation,
                );
            } else if r < 0.07 {
                target = Pose::from_parts(
                    Translation3::from(target.translation.vector + rng.vector(0.002)),
                    UnitQuaternion::from_scaled_axis(rng.vector(0.004)) * target.rotation,
                );
            }
            // Periods from 0.5 ms to 20 ms, sometimes constant for a stretch.
            let dt = if trial % 3 == 0 {
                0.001
            } else {
                rng.uniform(0.0005, 0.02)
            };
            let sp = lim.step(&target, dt, &limits);
            assert!(
                sp.translation.vector.iter().all(|x| x.is_finite())
                    && sp.rotation.coords.iter().all(|x| x.is_finite()),
                "trial {trial} step {step}: non-finite setpoint"
            );
            let ctx = format!("trial {trial} step {step} dt {dt} limits {limits:?}");
            let (v, w) = assert_within_limits(&prev, &sp, (v_prev, w_prev), dt, &limits, &ctx);
            // The limiter's own velocity is the one the robot sees.
            let (s, a) = lim.velocity();
            assert!(
                (s - v.norm()).abs() < 1e-9 && (a - w.norm()).abs() < 1e-9,
                "{ctx}"
            );
            if sp == target && prev != target {
                snaps += 1;
            }
            if v.norm() > limits.max_speed * (1.0 - 1e-6) {
                at_speed_limit += 1;
            }
            if (v - v_prev).norm() > limits.max_accel * dt * (1.0 - 1e-6) {
                at_accel_limit += 1;
            }
            prev = sp;
            v_prev = v;
            w_prev = w;
        }
    }
    // The sweep must actually exercise the limits and the arrival, or it proves nothing.
    assert!(snaps > 400, "only {snaps} arrivals");
    assert!(
        at_speed_limit > 10_000,
        "only {at_speed_limit} steps at the speed limit"
    );
    assert!(
        at_accel_limit > 10_000,
        "only {at_accel_limit} steps at the accel limit"
    );
}

#[test]
fn a_moving_target_never_makes_it_exceed_speed_or_acceleration() {
    let mut rng = Rng(0x00F0_11A5);
    let mut arrivals = 0usize;
    for trial in 0..200 {
        let limits = random_limits(&mut rng);
        let mut lim = RateLimiter::new(rng.pose());
        let mut target = rng.pose();
        // Velocities up to twice the limits, changing abruptly now and then (the corners of
        // a first-order hold, a policy that changes its mind), and sometimes not finite.
        let mut velocity = Velocity::default();
        let (mut v_prev, mut w_prev) = (Vector3::zeros(), Vector3::zeros());
        let mut prev = lim.setpoint();
        for step in 0..1500 {
            let r = rng.uniform(0.0, 1.0);
            if r < 0.002 {
                target = rng.pose();
            } else if r < 0.006 {
                velocity = Velocity {
                    linear: rng.vector(2.0 * limits.max_speed / 3f64.sqrt()),
                    angular: rng.vector(2.0 * limits.max_ang_speed / 3f64.sqrt()),
                };
            } else if r < 0.007 {
                velocity = Velocity::default();
            } else if r < 0.0072 {
                velocity.linear.x = f64::NAN;
            }
            let dt = if trial % 3 == 0 {
                0.001
            } else {
                rng.uniform(0.0005, 0.02)
            };
            // The target moves on by its velocity (a non-finite one stands still).
            if velocity
                .linear
                .iter()
                .chain(velocity.angular.iter())
                .all(|x| x.is_finite())
            {
                target = Pose::from_parts(
                    Translation3::from(target.translation.vector + velocity.linear * dt),
                    UnitQuaternion::from_scaled_axis(velocity.angular * dt) * target.rotation,
                );
            }
            let sp = lim.follow(&target, &velocity, dt, &limits);
            let ctx = format!("trial {trial} step {step} dt {dt} limits {limits:?}");
            assert!(
                sp.translation.vector.iter().all(|x| x.is_finite())
                    && sp.rotation.coords.iter().all(|x| x.is_finite()),
                "{ctx}: non-finite setpoint"
            );
            let (v, w) = assert_within_limits(&prev, &sp, (v_prev, w_prev), dt, &limits, &ctx);
            if sp == target {
                arrivals += 1;
            }
            prev = sp;
            v_prev = v;
            w_prev = w;
        }
    }
    assert!(
        arrivals > 10_000,
        "only {arrivals} steps on the moving target"
    );
}

#[test]
fn a_reference_within_the_limits_is_tracked_exactly_once_caught_up() {
    // The closed-loop sim robot's limits, a 100 Hz loop, and a reference moving at 0.2 m/s
    // and 1 rad/s, as a policy's interpolated targets do.
    let limits = Limits {
        max_speed: 0.5,
        max_ang_speed: 2.0,
        max_accel: 2.0,
        max_ang_accel: 8.0,
    };
    let dt = 0.01;
    let velocity = Velocity {
        linear: Vector3::new(0.2, 0.0, 0.0),
        angular: Vector3::new(0.0, 0.0, 1.0),
    };
    let reference = |t: f64| {
        Pose::from_parts(
            Translation3::new(0.2 * t, 0.0, 0.3),
            UnitQuaternion::from_scaled_axis(velocity.angular * t),
        )
    };
    let mut following = RateLimiter::new(reference(0.0));
    let mut stepping = RateLimiter::new(reference(0.0));
    for k in 1..=200 {
        let r = reference(k as f64 * dt);
        let f = following.follow(&r, &velocity, dt, &limits);
        let s = stepping.step(&r, dt, &limits);
        if k > 50 {
            let (pf, af) = dynamac_core::pose::distance(&f, &r);
            assert!(pf < 1e-9 && af < 1e-9, "step {k}: {pf} m, {af} rad behind");
            // Braking toward every sample as if it stood still trails it.
            let (ps, _) = dynamac_core::pose::distance(&s, &r);
            assert!(ps > 1e-3, "step {k}: stepping {ps} m behind");
        }
    }
}

/// Time of the continuous trapezoid (or triangle) profile over distance `d` from rest to rest.
fn trapezoid_time(d: f64, vmax: f64, a: f64) -> f64 {
    if d >= vmax * vmax / a {
        d / vmax + vmax / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

#[test]
fn converges_exactly_within_the_trapezoid_time() {
    let limits = Limits::default();
    let start = Pose::from_parts(
        Translation3::new(0.4, -0.1, 0.3),
        UnitQuaternion::from_euler_angles(3.0, 0.1, -0.2),
    );
    let cases = [
        (Vector3::new(0.5, 0.0, 0.0), Vector3::zeros()),
        (Vector3::new(0.0, 0.003, -0.001), Vector3::zeros()),
        (Vector3::new(-0.2, 0.3, 0.1), Vector3::new(0.0, 0.0, 1.2)),
        (Vector3::zeros(), Vector3::new(0.3, -0.5, 2.0)),
        (Vector3::new(1e-7, 0.0, 0.0), Vector3::new(1e-7, 0.0, 0.0)),
    ];
    for dt in [0.001, 0.004, 0.01, 0.05] {
        for (dp, dr) in cases {
            let target = Pose::from_parts(
                Translation3::from(start.translation.vector + dp),
                UnitQuaternion::from_scaled_axis(dr) * start.rotation,
            );
            let t_lin = trapezoid_time(dp.norm(), limits.max_speed, limits.max_accel);
            let t_rot = trapezoid_time(dr.norm(), limits.max_ang_speed, limits.max_ang_accel);
            let predicted = t_lin.max(t_rot);
            let mut lim = RateLimiter::new(start);
            let mut steps = 0usize;
            while lim.setpoint() != target {
                lim.step(&target, dt, &limits);
                steps += 1;
                assert!(
                    steps as f64 * dt <= predicted + 3.0 * dt,
                    "dt {dt} dp {dp:?} dr {dr:?}: not there after {steps} steps \
                     (predicted {predicted} s)"
                );
            }
            let took = steps as f64 * dt;
            // The limits bite: no faster than the profile either.
            assert!(
                took >= predicted - 2.0 * dt,
                "dt {dt}: arrived in {took} s, faster than the {predicted} s profile"
            );
            // It stays, bit for bit, at rest.
            for _ in 0..10 {
                assert_eq!(lim.step(&target, dt, &limits), target);
            }
            assert_eq!(lim.velocity(), (0.0, 0.0));
        }
    }
}

#[test]
fn no_overshoot_along_a_straight_line() {
    let limits = Limits::default();
    let start = Pose::from_parts(
        Translation3::new(0.1, 0.2, 0.3),
        UnitQuaternion::from_euler_angles(0.2, -0.4, 1.0),
    );
    for dt in [0.001, 0.0123, 0.05, 0.2] {
        for (dp, dr) in [
            (
                Vector3::new(0.37, -0.21, 0.05),
                Vector3::new(0.9, 0.2, -0.4),
            ),
            (Vector3::new(0.0, 0.0, 0.02), Vector3::new(0.0, 0.05, 0.0)),
        ] {
            let target = Pose::from_parts(
                Translation3::from(start.translation.vector + dp),
                UnitQuaternion::from_scaled_axis(dr) * start.rotation,
            );
            let dir = dp.normalize();
            let predicted = trapezoid_time(dp.norm(), limits.max_speed, limits.max_accel).max(
                trapezoid_time(dr.norm(), limits.max_ang_speed, limits.max_ang_accel),
            );
            let steps = ((predicted + 1.0) / dt).ceil() as usize;
            let mut lim = RateLimiter::new(start);
            let (mut along_prev, mut angle_prev) = (0.0, dr.norm());
            for step in 0..steps {
                let sp = lim.step(&target, dt, &limits);
                let off = sp.translation.vector - start.translation.vector;
                let along = off.dot(&dir);
                let across = (off - dir * along).norm();
                let angle = rotvec(&(target.rotation * sp.rotation.inverse())).norm();
                let ctx = format!("dt {dt} step {step}");
                assert!(along <= dp.norm() + 1e-12, "{ctx}: overshoot {along}");
                assert!(along >= along_prev - 1e-12, "{ctx}: went back");
                assert!(across < 1e-12, "{ctx}: left the line by {across}");
                assert!(angle <= angle_prev + 1e-12, "{ctx}: rotation went back");
                along_prev = along;
                angle_prev = angle;
            }
            assert_eq!(lim.setpoint(), target, "dt {dt}: did not arrive");
        }
    }
}

#[test]
fn arrives_after_the_target_stops_moving() {
    // Random motion leaves the setpoint with a velocity in any direction; once the target is
    // static it must still land exactly (no limit cycle around the target).
    let mut rng = Rng(42);
    for trial in 0..100 {
        let limits = random_limits(&mut rng);
        let mut lim = RateLimiter::new(rng.pose());
        let dt = rng.uniform(0.001, 0.02);
        for _ in 0..200 {
            let target = rng.pose();
            lim.step(&target, dt, &limits);
        }
        let target = rng.pose();
        let mut steps = 0;
        while lim.setpoint() != target {
            lim.step(&target, dt, &limits);
            steps += 1;
            assert!(
                (steps as f64) * dt < 120.0,
                "trial {trial}: no arrival after {steps} steps, {limits:?}"
            );
        }
    }
}

#[test]
fn holds_on_invalid_input_and_never_emits_nan() {
    let limits = Limits::default();
    let start = Pose::from_parts(Translation3::new(0.3, 0.0, 0.4), UnitQuaternion::identity());
    let target = Pose::from_parts(Translation3::new(0.6, 0.0, 0.4), UnitQuaternion::identity());
    let mut lim = RateLimiter::new(start);
    for _ in 0..50 {
        lim.step(&target, 0.001, &limits);
    }
    let moving = lim.setpoint();
    assert!(lim.velocity().0 > 0.0);

    let nan_target = Pose::from_parts(
        Translation3::new(f64::NAN, 0.0, 0.4),
        UnitQuaternion::identity(),
    );
    assert_eq!(lim.step(&nan_target, 0.001, &limits), moving);
    assert_eq!(lim.velocity(), (0.0, 0.0));

    for dt in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        lim.step(&target, 0.001, &limits);
        let before = lim.setpoint();
        assert_eq!(lim.step(&target, dt, &limits), before, "dt {dt}");
        assert_eq!(lim.velocity(), (0.0, 0.0), "dt {dt}");
    }

    let broken = Limits {
        max_speed: f64::NAN,
        ..limits
    };
    let before = lim.setpoint();
    assert_eq!(lim.step(&target, 0.001, &broken), before);

    // A non-finite reset is ignored.
    lim.reset(nan_target);
    assert_eq!(lim.setpoint(), before);
}

#[test]
fn hold_stops_and_reset_moves_without_velocity() {
    let limits = Limits::default();
    let start = Pose::identity();
    let target = Pose::from_parts(Translation3::new(0.0, 0.0, 0.5), UnitQuaternion::identity());
    let mut lim = RateLimiter::new(start);
    for _ in 0..100 {
        lim.step(&target, 0.001, &limits);
    }
    let here = lim.setpoint();
    lim.hold();
    assert_eq!(lim.setpoint(), here);
    assert_eq!(lim.velocity(), (0.0, 0.0));
    // After a hold it accelerates again from rest.
    let next = lim.step(&target, 0.001, &limits);
    let dz = next.translation.z - here.translation.z;
    assert!(dz > 0.0 && dz <= limits.max_accel * 0.001 * 0.001 * (1.0 + 1e-9));

    let elsewhere = Pose::from_parts(Translation3::new(0.2, 0.2, 0.2), UnitQuaternion::identity());
    lim.reset(elsewhere);
    assert_eq!(lim.setpoint(), elsewhere);
    assert_eq!(lim.velocity(), (0.0, 0.0));
}
