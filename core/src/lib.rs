//! `dynamac-core`: the geometry and data model every other DynaMAC Studio crate stands on.
//!
//! * [`quat`] — the unit-quaternion sphere S3 with riepybdlib's conventions (half-angle
//!   tangent vectors, body-frame `Log_g(x) = Log_e(g⁻¹x)`), so reference values from that
//!   independent library apply directly.
//! * [`pose`] — R3×S3 as a product manifold: Exp/Log, parallel transport, the local-pose
//!   transform of the paper's eq. 1/4 and sign continuity.
//! * [`gaussian`] — Riemannian Gaussians on R3×S3: Karcher-mean estimation, moving a local
//!   Gaussian into the world (eq. 2) and the Gauss–Newton product of experts (eq. 3).
//! * [`control`] — progress reports and cancellation for long calls.
//! * [`demo`] — demonstrations and datasets, validated and resampled to the control rate.
//! * [`atomic`] — [`write_atomic`], the one way any crate replaces a file.
//!
//! The crate does no other I/O beyond serde derives, so a robot can link it alone.
#![warn(missing_docs)]

pub mod atomic;
pub mod control;
pub mod demo;
pub mod error;
pub mod gaussian;
pub mod pose;
pub mod quat;

pub use atomic::{WriteError, write_atomic};
pub use control::{Cancel, Control};
pub use demo::{
    ArmTrack, Dataset, Demonstration, GraspInterval, GroundTruth, PoseTrack, ScalarTrack,
    SkillChange, SkillChangeKind,
};
pub use error::GeometryError;
pub use gaussian::{CovarianceKind, Estimation, Gaussian, ProductOptions};
pub use pose::{Pose, Tangent};
