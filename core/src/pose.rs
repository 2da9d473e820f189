//! R3×S3: end-effector and frame poses, the product manifold the policies live on.
//!
//! A [`Pose`] is an `Isometry3<f64>`. Its 6-D tangent vectors are `[px, py, pz, rx, ry, rz]`:
//! the position part is a plain world-frame difference, the rotation part is a body-frame
//! half-angle vector of [`crate::quat`].

use nalgebra::{Isometry3, Matrix6, Translation3, Vector3, Vector6};

use crate::error::GeometryError;
use crate::quat::{self, Quat};

/// A pose on R3×S3.
pub type Pose = Isometry3<f64>;
/// A tangent vector of R3×S3 `[px, py, pz, rx, ry, rz]`.
pub type Tangent = Vector6<f64>;

/// Builds a pose from a position and a unit quaternion.
pub fn pose(p: Vector3<f64>, q: Quat) -> Pose {
    Isometry3::from_parts(Translation3::from(p), q)
}

/// `Log_g(x)`: position difference and `Log_{q_g}(q_x)`.
pub fn log_at(g: &Pose, x: &Pose) -> Tangent {
    let dp = x.translation.vector - g.translation.vector;
    let dr = quat::log_at(&g.rotation, &x.rotation);
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// `Exp_g(u)`.
pub fn exp_at(g: &Pose, u: &Tangent) -> Pose {
    let p = g.translation.vector + u.fixed_rows::<3>(0);
    let q = quat::exp_at(&g.rotation, &u.fixed_rows::<3>(3).into_owned());
    pose(p, q)
}

/// Parallel transport of tangent vectors from `g` to `h` (identity on R3, [`quat::transport`]
/// on S3), as the 6×6 block-diagonal matrix `T` with `v_h = T v_g`.
pub fn transport(g: &Pose, h: &Pose) -> Matrix6<f64> {
    let mut t = Matrix6::identity();
    t.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&quat::transport(&g.rotation, &h.rotation));
    t
}

/// The end-effector pose expressed in frame `f` (paper eq. 1/4):
/// `x = q_f⁻¹ (x_ee − x_f) q_f`, `q = q_f⁻¹ q_ee`. Frames may move, so callers evaluate this
/// per time step with the frame's pose at that step.
pub fn to_local(frame: &Pose, ee: &Pose) -> Pose {
    frame.inv_mul(ee)
}

/// Inverse of [`to_local`]: a local pose moved into the world by the frame's pose.
pub fn to_world(frame: &Pose, local: &Pose) -> Pose {
    frame * local
}

/// Checks and builds a pose from a position and a `[w, x, y, z]` quaternion.
pub fn from_parts_checked(
    what: impl Fn() -> String,
    p: [f64; 3],
    q: [f64; 4],
) -> Result<Pose, GeometryError> {
    for v in p {
        GeometryError::check_finite(&what, v)?;
    }
    let q = quat::from_wxyz(&what, q)?;
    Ok(pose(Vector3::from(p), q))
}

/// Distance used in success checks and reports: position error in metres and rotation angle
/// (full angle, radians) between two poses.
///
/// # Example
///
/// ```
/// use dynamac_core::pose::{distance, pose};
/// use nalgebra::{UnitQuaternion, Vector3};
///
/// let a = pose(Vector3::new(0.3, 0.0, 0.2), UnitQuaternion::identity());
/// // 5 cm away and turned by 0.2 rad about x.
/// let b = pose(
///     Vector3::new(0.3, 0.03, 0.24),
///     UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2),
/// );
/// let (dp, dr) = distance(&a, &b);
/// assert!((dp - 0.05).abs() < 1e-12);
/// assert!((dr - 0.2).abs() < 1e-12, "the full angle, not the log's half");
/// ```
pub fn distance(a: &Pose, b: &Pose) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = 2.0 * quat::log_at(&a.rotation, &b.rotation).norm();
    (dp, dr)
}

/// Serde for a single pose as `{ "p": [x, y, z], "q": [w, x, y, z] }`; deserialisation checks
/// finiteness and unit norm.
pub mod serde_pose {
    use super::*;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// The on-disk form of a pose.
    #[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
    pub struct PoseRepr {
        /// Position, metres.
        pub p: [f64; 3],
        /// Orientation `[w, x, y, z]`.
        pub q: [f64; 4],
    }

    impl From<&Pose> for PoseRepr {
        fn from(x: &Pose) -> Self {
            let t = x.translation.vector;
            PoseRepr {
                p: [t.x, t.y, t.z],
                q: quat::to_wxyz(&x.rotation),
            }
        }
    }

    impl TryFrom<PoseRepr> for Pose {
        type Error = GeometryError;
        fn try_from(r: PoseRepr) -> Result<Self, Self::Error> {
            from_parts_checked(|| "pose".to_string(), r.p, r.q)
        }
    }

    /// Writes a pose as `{p, q}`.
    pub fn serialize<S: Serializer>(x: &Pose, s: S) -> Result<S::Ok, S::Error> {
        PoseRepr::from(x).serialize(s)
    }

    /// Reads a pose, refusing a non-finite position or a non-unit quaternion.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Pose, D::Error> {
        let r = PoseRepr::deserialize(d)?;
        Pose::try_from(r).map_err(serde::de::Error::custom)
    }
}

/// Serde for a list of poses, each as [`serde_pose::PoseRepr`].
pub mod serde_poses {
    use super::serde_pose::PoseRepr;
    use super::*;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Writes poses as a list of `{p, q}`.
    pub fn serialize<S: Serializer>(x: &[Pose], s: S) -> Result<S::Ok, S::Error> {
        let v: Vec<PoseRepr> = x.iter().map(PoseRepr::from).collect();
        v.serialize(s)
    }

    /// Reads poses, naming the index of the first invalid one.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Pose>, D::Error> {
        let v = Vec::<PoseRepr>::deserialize(d)?;
        v.into_iter()
            .enumerate()
            .map(|(i, r)| {
                from_parts_checked(|| format!("pose {i}"), r.p, r.q)
                    .map_err(serde::de::Error::custom)
            })
            .collect()
    }
}
