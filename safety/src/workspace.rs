//! The workspace box: where an arm's commanded position may go.
//!
//! A learned policy extrapolates: a frame seen in an unusual place can put the target through
//! the table or behind the robot. Clamping the *target* to an axis-aligned box in the world
//! frame keeps the setpoint inside it too (the box is convex and the setpoint moves straight
//! toward the target), without refusing the whole command.

use nalgebra::{Translation3, Vector3};
use serde::{Deserialize, Serialize};

use dynamac_core::Pose;

use crate::error::SafetyError;

/// An axis-aligned box in the world frame (metres), per arm.
///
/// The default `[-1, -1, 0] .. [1, 1, 1.5]` only keeps a target above the world's `z = 0`
/// plane and within reach of a table-top arm; it knows nothing about the lab. **Every lab must
/// set its own box** (table height, walls, the other arm) in the safety config.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Workspace {
    /// Lower corner `[x, y, z]`, metres.
    pub min: [f64; 3],
    /// Upper corner `[x, y, z]`, metres.
    pub max: [f64; 3],
}

impl Default for Workspace {
    fn default() -> Self {
        Self {
            min: [-1.0, -1.0, 0.0],
            max: [1.0, 1.0, 1.5],
        }
    }
}

impl Workspace {
    /// Whether `p` lies in the box (bounds included). NaN is never inside.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// The pose with its position clamped into the box (orientation untouched), and whether
    /// anything was changed. A non-finite position is left as it is (the caller must reject
    /// it; the [`SafetyLayer`](crate::SafetyLayer) does before clamping).
    pub fn clamp(&self, pose: &Pose) -> (Pose, bool) {
        let p = pose.translation.vector;
        let mut q = p;
        for i in 0..3 {
            q[i] = p[i].clamp(self.min[i], self.max[i]);
        }
        let clamped = (0..3).any(|i| q[i] != p[i]);
        (
            Pose::from_parts(Translation3::from(q), pose.rotation),
            clamped,
        )
    }

    /// Checks that the corners are finite and `min < max` on every axis.
    pub fn validate(&self) -> Result<(), SafetyError> {
        self.validate_as("workspace")
    }

    /// [`validate`](Self::validate) with the field path used in messages
    /// (`workspaces.left`).
    pub(crate) fn validate_as(&self, field: &str) -> Result<(), SafetyError> {
        const AXES: [&str; 3] = ["x", "y", "z"];
        for (i, axis) in AXES.iter().enumerate() {
            let (lo, hi) = (self.min[i], self.max[i]);
            if !lo.is_finite() {
                return Err(SafetyError::invalid(
                    format!("{field}.min[{i}]"),
                    format!("must be finite, got {lo}"),
                ));
            }
            if !hi.is_finite() {
                return Err(SafetyError::invalid(
                    format!("{field}.max[{i}]"),
                    format!("must be finite, got {hi}"),
                ));
            }
            if !(lo < hi) {
                return Err(SafetyError::invalid(
                    field,
                    format!("min {axis} = {lo} must be below max {axis} = {hi}"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn at(x: f64, y: f64, z: f64) -> Pose {
        Pose::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
        )
    }

    #[test]
    fn inside_is_untouched() {
        let w = Workspace::default();
        let p = at(0.3, -0.2, 0.4);
        assert!(w.contains(&p.translation.vector));
        let (q, clamped) = w.clamp(&p);
        assert!(!clamped);
        assert_eq!(q, p);
    }

    #[test]
    fn outside_is_clamped_per_axis_keeping_orientation() {
        let w = Workspace {
            min: [0.0, -0.5, 0.1],
            max: [0.8, 0.5, 1.0],
        };
        let p = at(1.2, -0.7, 0.05);
        assert!(!w.contains(&p.translation.vector));
        let (q, clamped) = w.clamp(&p);
        assert!(clamped);
        assert_eq!(q.translation.vector, Vector3::new(0.8, -0.5, 0.1));
        assert_eq!(q.rotation, p.rotation);
        assert!(w.contains(&q.translation.vector));
        // Bounds are inside.
        assert!(w.contains(&Vector3::new(0.0, 0.5, 1.0)));
        assert!(!w.contains(&Vector3::new(f64::NAN, 0.0, 0.5)));
    }

    #[test]
    fn validate_refuses_empty_or_non_finite_boxes() {
        assert_eq!(Workspace::default().validate(), Ok(()));
        let flat = Workspace {
            min: [0.0, 0.0, 0.5],
            max: [1.0, 1.0, 0.5],
        };
        let err = flat.validate().expect_err("min z == max z");
        assert!(err.to_string().contains("min z"), "{err}");
        let nan = Workspace {
            min: [0.0, f64::NAN, 0.0],
            max: [1.0, 1.0, 1.0],
        };
        let err = nan.validate().expect_err("NaN");
        assert!(err.to_string().contains("workspace.min[1]"), "{err}");
    }
}
