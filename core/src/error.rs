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
    NotFinite {
        /// What the value belongs to, for the message.
        what: String,
        /// The offending value.
        value: f64,
    },
    /// A quaternion whose norm is not 1 (beyond tolerance); poses must carry unit quaternions.
    #[error("{what}: quaternion [w,x,y,z] = {q:?} has norm {norm}, expected 1 (tolerance 1e-6)")]
    NonUnitQuaternion {
        /// What the value belongs to, for the message.
        what: String,
        /// The quaternion as given.
        q: [f64; 4],
        /// Its norm.
        norm: f64,
    },
    /// A covariance that is not symmetric positive definite (Cholesky failed).
    #[error("{what}: covariance is not symmetric positive definite")]
    NotPositiveDefinite {
        /// What the value belongs to, for the message.
        what: String,
    },
    /// A sequence of timestamps that is empty.
    #[error("{what}: no samples")]
    Empty {
        /// What the value belongs to, for the message.
        what: String,
    },
    /// Timestamps that do not strictly increase.
    #[error("{what}: timestamps must strictly increase, but t[{index}] = {next} follows {prev}")]
    NonMonotonicTime {
        /// What the value belongs to, for the message.
        what: String,
        /// Index of the offending sample or message.
        index: usize,
        /// The previous timestamp.
        prev: f64,
        /// The timestamp that does not follow it.
        next: f64,
    },
    /// Two sequences that must have the same length do not.
    #[error("{what}: {left} timestamps but {right} values")]
    LengthMismatch {
        /// What the value belongs to, for the message.
        what: String,
        /// Number of timestamps.
        left: usize,
        /// Number of values.
        right: usize,
    },
    /// A request outside of what the data covers.
    #[error("{what}")]
    Invalid {
        /// What the value belongs to, for the message.
        what: String,
    },
    /// A product of no Gaussians, or an empty sample set.
    #[error("{what}: needs at least {needed}, got {got}")]
    TooFew {
        /// What the value belongs to, for the message.
        what: String,
        /// How many are needed.
        needed: usize,
        /// How many there are.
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
