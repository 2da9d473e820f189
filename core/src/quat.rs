//! The unit-quaternion sphere S3 with riepybdlib's conventions.
//!
//! Tangent vectors are 3-vectors in *body* coordinates with the half-angle convention:
//! `Log_e(q) = acos(w)·v/|v|`, so `|Log_e(q)|` is half the rotation angle. The base-point maps
//! are `Log_g(x) = Log_e(g⁻¹x)` and `Exp_g(u) = g·Exp_e(u)`. This is the convention of
//! riepybdlib (used by TAPAS and MiDiGaP), which lets its reference values (`core/tests/data/`) check us directly.
//!
//! Quaternions double-cover rotations: [`log_e`] takes the shorter of `q` and `-q`
//! (riepybdlib's `arccos_star`), which is what statistics over rotations need;
//! [`log_e_full`] keeps the sign (plain `acos`), for when the sphere itself is meant.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

use crate::error::GeometryError;

/// Unit quaternion type used throughout (Hamilton convention).
pub type Quat = UnitQuaternion<f64>;

/// Tolerance on `| |q| - 1 |` for a quaternion read from outside to count as unit.
pub const UNIT_TOLERANCE: f64 = 1e-6;

/// Logarithm at the identity, shortest representative (`q` and `-q` give the same result).
///
/// riepybdlib's convention: the norm of the log is **half** the rotation angle.
///
/// # Example
///
/// ```
/// use dynamac_core::quat::{Quat, log_e};
/// use nalgebra::{Unit, UnitQuaternion, Vector3};
///
/// // A rotation of 1 rad about z has a log of norm 0.5, along z.
/// let q: Quat = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0);
/// let v = log_e(&q);
/// assert!((v.norm() - 0.5).abs() < 1e-12);
/// assert!((v - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-12);
/// // `q` and `-q` are the same rotation and give the same log.
/// let minus_q = Unit::new_unchecked(-q.into_inner());
/// assert!((log_e(&minus_q) - v).norm() < 1e-12);
/// ```
pub fn log_e(q: &Quat) -> Vector3<f64> {
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    log_from_parts(w, v)
}

/// Logarithm at the identity without antipodal folding (`|Log| ∈ [0, π]`).
pub fn log_e_full(q: &Quat) -> Vector3<f64> {
    log_from_parts(q.w, q.imag())
}

fn log_from_parts(w: f64, v: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n < 1e-300 {
        return Vector3::zeros();
    }
    // atan2(|v|, w) equals acos(w) on the unit sphere but stays accurate near w = ±1,
    // where acos loses half of the significant digits (small rotations matter here:
    // grasps repeat within a milliradian).
    v * (n.atan2(w) / n)
}

/// Exponential at the identity: `Exp_e(u) = [cos|u|, sin|u|·u/|u|]`.
pub fn exp_e(u: &Vector3<f64>) -> Quat {
    let theta = u.norm();
    let q = if theta < 1e-12 {
        // Second-order Taylor expansion keeps the map smooth (and exactly unit after
        // normalisation) at the identity.
        Quaternion::new(1.0 - 0.5 * theta * theta, u.x, u.y, u.z)
    } else {
        let s = theta.sin() / theta;
        Quaternion::new(theta.cos(), u.x * s, u.y * s, u.z * s)
    };
    UnitQuaternion::new_normalize(q)
}

/// `Log_g(x) = Log_e(g⁻¹ x)`.
pub fn log_at(g: &Quat, x: &Quat) -> Vector3<f64> {
    log_e(&(g.inverse() * x))
}

/// `Exp_g(u) = g · Exp_e(u)`.
pub fn exp_at(g: &Quat, u: &Vector3<f64>) -> Quat {
    g * exp_e(u)
}

/// The manifold action of riepybdlib: moves `x`, given relative to `g`, to the same place
/// relative to `h`: `h · g⁻¹ · x`.
pub fn action(x: &Quat, g: &Quat, h: &Quat) -> Quat {
    h * g.inverse() * x
}

/// Parallel transport of body-frame tangent vectors from `g` to `h` along the geodesic, as a
/// 3×3 matrix `R` with `v_h = R v_g`.
///
/// Closed form of riepybdlib's `quat_parallel_transport` (embedding in R4, the sphere's
/// transport, back to body coordinates): with `Log_e(g⁻¹h) = θ n`, the component of `v` along
/// `n` is kept and the orthogonal part turns about `n` by `−θ`. The closed form avoids 4×4
/// products on the policy's hot path.
pub fn transport(g: &Quat, h: &Quat) -> Matrix3<f64> {
    let w = log_e(&(g.inverse() * h));
    Rotation3::from_scaled_axis(-w).into_inner()
}

/// Checks and builds a unit quaternion from `[w, x, y, z]` as written in files.
pub fn from_wxyz(what: impl Fn() -> String, q: [f64; 4]) -> Result<Quat, GeometryError> {
    for v in q {
        GeometryError::check_finite(&what, v)?;
    }
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(GeometryError::NonUnitQuaternion {
            what: what(),
            q,
            norm,
        });
    }
    Ok(UnitQuaternion::new_normalize(Quaternion::new(
        q[0], q[1], q[2], q[3],
    )))
}

/// `[w, x, y, z]` of a unit quaternion, the order used in every file we write.
pub fn to_wxyz(q: &Quat) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// Flips signs so that consecutive quaternions have a non-negative dot product, keeping a
/// trajectory on one sheet of the double cover (interpolation and finite differences then
/// behave).
pub fn make_sign_continuous(qs: &mut [Quat]) {
    for i in 1..qs.len() {
        if qs[i].coords.dot(&qs[i - 1].coords) < 0.0 {
            qs[i] = UnitQuaternion::new_unchecked(-qs[i].into_inner());
        }
    }
}
