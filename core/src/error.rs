//! Typed errors of the geometry and the data model.
//!
//! Every numeric precondition (unit quaternions, finite values, positive-definite
//! covariances, increasing timestamps) is checked at the boundary and reported here, so no
//! NaN travels silently into a fitted model or a robot command.

use thiserror::Error;

/// What went wrong in geometry or demonstration handling.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    /// A value that must be finite was NaN or infinite.
    #[error("{what} is not finite: {value}")]
    NotFinite { what: String, value: f64 },
    /// A quaternion whose norm is not 1 (beyond tolerance); poses must carry unit quaternions.
    #[error("{what}: quaternion [w,x,y,z] = {q:?} has norm {norm}, expected 1 (tolerance 1e-6)")]
    NonUnitQuaternion {
        what: String,
        q: [f64; 4],
        norm: f64,
    },
    /// A covariance that is not symmetric positive definite (Cholesky failed).
    #[error("{what}: covariance is not symmetric positive definite")]
    NotPositiveDefinite { what: String },
    /// A sequence of timestamps that is empty.
    #[error("{what}: no samples")]
    Empty { what: String },
    /// Timestamps that do not strictly increase.
    #[error("{what}: timestamps must strictly increase, but t[{index}] = {next} follows {prev}")]
    NonMonotonicTime {
        what: String,
        index: usize,
        prev: f64,
        next: f64,
    },
    /// Two sequences that must have the same length do not.
    #[error("{what}: {left} timestamps but {right} values")]
    LengthMismatch {
        what: String,
        left: usize,
        right: usize,
    },
    /// A request outside of what the data covers.
    #[error("{what}")]
    Invalid { what: String },
    /// A product of no Gaussians, or an empty sample set.
    #[error("{what}: needs at least {needed}, got {got}")]
    TooFew {
        what: String,
        needed: usize,
        got: usize,
    },
}

impl GeometryError {
    pub(crate) fn check_finite(what: impl Fn() -> String, value: f64) -> Result<(), Self> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(Self::NotFinite {
                what: what(),
                value,
            })
        }
    }
}
