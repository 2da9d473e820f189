//! The input watchdog: stale, jumping or non-finite inputs.
//!
//! A policy is only as good as its inputs. If the tracker that reports a frame stalls, the
//! policy keeps steering toward where the object *was*; if the tracker swaps two markers, the
//! frame teleports and the policy with it. The watchdog notices both: every required input
//! must have been heard within [`WatchdogConfig::timeout_s`] (like MoveIt Servo's
//! `incoming_command_timeout`), and consecutive pose samples of one input must not differ by
//! more than a plausible jump.
//!
//! A stale input is a *hold* (it clears by itself once the input is fresh again); what to do
//! about a jump is the caller's decision (the [`SafetyLayer`](crate::SafetyLayer) latches a
//! stop unless told to follow jumps), so [`Watchdog::feed_pose`] returns it rather than
//! keeping it.

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};
use tracing::{debug, warn};

use dynamac_core::Pose;
use dynamac_core::pose::distance;

use crate::error::SafetyError;
use crate::limits::pose_is_finite;

/// Thresholds of the [`Watchdog`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WatchdogConfig {
    /// An input older than this (seconds) is stale. Default 0.1 s, MoveIt Servo's
    /// `incoming_command_timeout`.
    pub timeout_s: f64,
    /// A displacement larger than this (metres) between consecutive samples of one input is a
    /// jump. Default 0.05 m.
    pub max_jump_m: f64,
    /// A rotation larger than this (radians, full angle) between consecutive samples is a
    /// jump. Default 0.5 rad.
    pub max_jump_rad: f64,
    /// Follow jumps instead of latching a stop (count them only). Default `false`: a frame
    /// that teleports is usually a tracking error, and a human should look before the arm
    /// follows it.
    pub follow_jumps: bool,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self {
            timeout_s: 0.1,
            max_jump_m: 0.05,
            max_jump_rad: 0.5,
            follow_jumps: false,
        }
    }
}

impl WatchdogConfig {
    /// Checks that the timeout and both jump thresholds are finite and positive.
    pub fn validate(&self) -> Result<(), SafetyError> {
        SafetyError::check_positive("watchdog.timeout_s", self.timeout_s)?;
        SafetyError::check_positive("watchdog.max_jump_m", self.max_jump_m)?;
        SafetyError::check_positive("watchdog.max_jump_rad", self.max_jump_rad)?;
        Ok(())
    }
}

/// An implausible change between two consecutive pose samples of one input.
#[derive(Debug, Clone, PartialEq)]
pub struct Jump {
    /// The input's name.
    pub input: String,
    /// Displacement between the samples, metres.
    pub metres: f64,
    /// Rotation between the samples, radians (full angle).
    pub radians: f64,
    /// The displacement limit in force, metres.
    pub limit_m: f64,
    /// The rotation limit in force, radians.
    pub limit_rad: f64,
}

impl fmt::Display for Jump {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} jumped {:.2} m / {:.2} rad between samples (limit {:.2} m / {:.2} rad)",
            self.input, self.metres, self.radians, self.limit_m, self.limit_rad
        )
    }
}

/// Why the inputs cannot be trusted right now.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// A required input is older than the timeout, or was never heard.
    Stale {
        /// The input's name.
        input: String,
        /// Seconds since it was last heard; `None` if it never was.
        age_s: Option<f64>,
        /// The timeout in force, seconds.
        limit_s: f64,
    },
    /// An implausible jump between consecutive samples.
    Jump(Jump),
    /// The latest sample of an input had a NaN or infinite component (it was not used).
    NonFinite {
        /// The input's name.
        input: String,
    },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::Stale {
                input,
                age_s: Some(age),
                limit_s,
            } => write!(f, "{input} is {age:.2} s old (limit {limit_s:.2} s)"),
            Fault::Stale {
                input, age_s: None, ..
            } => write!(f, "{input} never heard"),
            Fault::Jump(jump) => jump.fmt(f),
            Fault::NonFinite { input } => write!(f, "{input} sent a non-finite pose"),
        }
    }
}

impl std::error::Error for Fault {}

/// What the watchdog knows about one input.
#[derive(Debug, Clone, Default)]
struct Input {
    /// Registered with [`Watchdog::expect`]: staleness is checked.
    required: bool,
    /// Receipt time of the latest good sample.
    last_seen: Option<f64>,
    /// The latest good pose, the baseline for jump detection.
    last_pose: Option<Pose>,
    /// The latest pose sample was not finite.
    non_finite: bool,
}

/// Tracks named inputs ("frame cube", "ee left", "teleop") for staleness, jumps and NaN.
///
/// Times are seconds on the caller's monotonic clock. A non-finite `now` is never recorded as
/// a receipt time (it would make the input look fresh forever) and makes [`check`]
/// report every required input stale.
///
/// [`check`]: Watchdog::check
#[derive(Debug, Clone)]
pub struct Watchdog {
    config: WatchdogConfig,
    inputs: BTreeMap<String, Input>,
}

impl Watchdog {
    /// A watchdog with no inputs.
    pub fn new(config: WatchdogConfig) -> Self {
        Self {
            config,
            inputs: BTreeMap::new(),
        }
    }

    /// The thresholds in force.
    pub fn config(&self) -> &WatchdogConfig {
        &self.config
    }

    /// Registers a required input. Until it is first heard it is stale, so nothing moves on
    /// inputs that never arrived.
    pub fn expect(&mut self, name: &str) {
        self.inputs.entry(name.to_string()).or_default().required = true;
    }

    /// Stops tracking an input (e.g. teleoperation ended), required or not.
    pub fn forget(&mut self, name: &str) {
        self.inputs.remove(name);
    }

    /// The names of the required inputs.
    pub fn expected(&self) -> impl Iterator<Item = &str> {
        self.inputs
            .iter()
            .filter(|(_, i)| i.required)
            .map(|(n, _)| n.as_str())
    }

    /// Records a pose sample of `name` received at `now`, and returns a [`Jump`] if it moved
    /// implausibly far from the previous sample of that input.
    ///
    /// The sample becomes the new baseline either way (with `follow_jumps`, the next sample is
    /// compared against where the input is now). A non-finite pose is not recorded: the input
    /// reports [`Fault::NonFinite`] from [`check`](Self::check) until a finite sample arrives
    /// (and goes stale meanwhile). Inputs that were never [`expect`](Self::expect)ed are
    /// tracked too, but only for jumps and NaN, not for staleness.
    pub fn feed_pose(&mut self, name: &str, pose: &Pose, now: f64) -> Option<Jump> {
        if !now.is_finite() {
            debug!(
                input = name,
                now, "watchdog: sample with non-finite time ignored"
            );
            return None;
        }
        let input = self.inputs.entry(name.to_string()).or_default();
        if !pose_is_finite(pose) {
            if !input.non_finite {
                warn!(input = name, "watchdog: non-finite pose rejected");
            }
            input.non_finite = true;
            return None;
        }
        input.non_finite = false;
        input.last_seen = Some(now);
        let previous = input.last_pose.replace(*pose);
        let (metres, radians) = distance(&previous?, pose);
        if metres <= self.config.max_jump_m && radians <= self.config.max_jump_rad {
            return None;
        }
        Some(Jump {
            input: name.to_string(),
            metres,
            radians,
            limit_m: self.config.max_jump_m,
            limit_rad: self.config.max_jump_rad,
        })
    }

    /// Records a receipt of `name` at `now` for an input without a pose (teleop commands).
    pub fn feed(&mut self, name: &str, now: f64) {
        if !now.is_finite() {
            debug!(
                input = name,
                now, "watchdog: receipt with non-finite time ignored"
            );
            return;
        }
        self.inputs.entry(name.to_string()).or_default().last_seen = Some(now);
    }

    /// Forgets every previous pose, so the next sample of each input is never a jump (after a
    /// scene reset, objects are *meant* to be somewhere else). Receipt times are kept.
    pub fn rebaseline(&mut self) {
        for input in self.inputs.values_mut() {
            input.last_pose = None;
        }
    }

    /// Seconds since `name` was last heard at `now`; `None` if it never was (or is unknown).
    pub fn age(&self, name: &str, now: f64) -> Option<f64> {
        self.inputs
            .get(name)
            .and_then(|i| i.last_seen)
            .map(|t| now - t)
    }

    /// The first fault at `now`, inputs in name order: a non-finite latest sample, or a
    /// required input that is older than the timeout or was never heard.
    pub fn check(&self, now: f64) -> Option<Fault> {
        self.faults_iter(now).next()
    }

    /// Every fault at `now` (for a status display that lists all of them).
    pub fn faults(&self, now: f64) -> Vec<Fault> {
        self.faults_iter(now).collect()
    }

    fn faults_iter(&self, now: f64) -> impl Iterator<Item = Fault> + '_ {
        self.inputs.iter().filter_map(move |(name, input)| {
            if input.non_finite {
                return Some(Fault::NonFinite {
                    input: name.clone(),
                });
            }
            if !input.required {
                return None;
            }
            let age = input.last_seen.map(|t| now - t);
            match age {
                // NaN-safe: a NaN age (non-finite `now`) is stale.
                Some(a) if a <= self.config.timeout_s => None,
                _ => Some(Fault::Stale {
                    input: name.clone(),
                    age_s: age,
                    limit_s: self.config.timeout_s,
                }),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn at(x: f64, yaw: f64) -> Pose {
        Pose::from_parts(
            Translation3::new(x, 0.0, 0.5),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        )
    }

    #[test]
    fn stale_after_timeout() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        w.expect("frame cube");
        assert_eq!(w.feed_pose("frame cube", &at(0.0, 0.0), 0.0), None);
        assert_eq!(w.check(0.05), None);
        assert_eq!(w.check(0.1), None, "exactly at the timeout is still fresh");
        let fault = w.check(0.15).expect("stale at 0.15 s");
        match &fault {
            Fault::Stale {
                input,
                age_s: Some(age),
                ..
            } => {
                assert_eq!(input, "frame cube");
                assert!((age - 0.15).abs() < 1e-12);
            }
            other => panic!("expected stale, got {other:?}"),
        }
        assert_eq!(fault.to_string(), "frame cube is 0.15 s old (limit 0.10 s)");
        // Fresh again.
        w.feed_pose("frame cube", &at(0.0, 0.0), 0.2);
        assert_eq!(w.check(0.25), None);
    }

    #[test]
    fn never_heard_is_stale_and_unexpected_inputs_are_not_required() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        w.feed("teleop", 0.0);
        assert_eq!(w.check(10.0), None, "teleop was never expected");
        w.expect("frame cube");
        let fault = w.check(0.0).expect("never heard");
        assert_eq!(
            fault,
            Fault::Stale {
                input: "frame cube".into(),
                age_s: None,
                limit_s: 0.1
            }
        );
        assert_eq!(fault.to_string(), "frame cube never heard");
        w.forget("frame cube");
        assert_eq!(w.check(0.0), None);
    }

    #[test]
    fn non_finite_now_is_stale() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        w.expect("teleop");
        w.feed("teleop", 0.0);
        w.feed("teleop", f64::NAN);
        assert_eq!(w.age("teleop", 0.01), Some(0.01));
        assert!(w.check(f64::NAN).is_some());
    }

    #[test]
    fn jumps_are_reported_and_rebaseline_forgets() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        assert_eq!(w.feed_pose("frame cube", &at(0.0, 0.0), 0.0), None);
        assert_eq!(w.feed_pose("frame cube", &at(0.04, 0.4), 0.01), None);
        let jump = w
            .feed_pose("frame cube", &at(0.35, 0.4), 0.02)
            .expect("0.31 m jump");
        assert_eq!(jump.input, "frame cube");
        assert!((jump.metres - 0.31).abs() < 1e-12);
        assert!(jump.radians.abs() < 1e-12);
        assert_eq!(
            Fault::Jump(jump).to_string(),
            "frame cube jumped 0.31 m / 0.00 rad between samples (limit 0.05 m / 0.50 rad)"
        );
        // The jumped-to pose is the new baseline.
        assert_eq!(w.feed_pose("frame cube", &at(0.36, 0.4), 0.03), None);
        // Rotation alone can jump.
        assert!(w.feed_pose("frame cube", &at(0.36, 1.0), 0.04).is_some());
        w.rebaseline();
        assert_eq!(w.feed_pose("frame cube", &at(-0.5, -1.0), 0.05), None);
        // Inputs are independent.
        assert_eq!(w.feed_pose("ee left", &at(0.9, 0.0), 0.05), None);
    }

    #[test]
    fn non_finite_pose_is_rejected_until_a_good_sample() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        w.expect("frame cube");
        w.feed_pose("frame cube", &at(0.0, 0.0), 0.0);
        assert_eq!(w.feed_pose("frame cube", &at(f64::NAN, 0.0), 0.01), None);
        let fault = w.check(0.02).expect("NaN");
        assert_eq!(
            fault,
            Fault::NonFinite {
                input: "frame cube".into()
            }
        );
        assert_eq!(
            w.age("frame cube", 0.02),
            Some(0.02),
            "NaN is not a receipt"
        );
        // The NaN did not replace the baseline either.
        assert_eq!(w.feed_pose("frame cube", &at(0.01, 0.0), 0.03), None);
        assert_eq!(w.check(0.04), None);
    }
}
