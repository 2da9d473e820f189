//! `dynamac-trainer`: DynaMAC (paper Algorithm 1) on MiDiGaP-style streams, the model file
//! and the policy runtime.
//!
//! * [`segment`] — skill segmentation and time normalisation;
//! * [`stream`] — the seam: a per-step Gaussian marginal per frame ([`stream::StreamModel`]),
//!   with MiDiGaP's per-step Gaussians as the first base policy;
//! * [`links`], [`select`] — kinematic links and relative-precision selection, generic over
//!   the stream; [`stale`] — other arms' frames that only copy the past;
//! * [`fit`] — Algorithm 1 per arm, virtual frames, bimanual coupling (the other arm's
//!   end-effector is a candidate frame; no leader anywhere);
//! * [`hand`] — what point a skill models (jaw variants, the carried object);
//! * [`model`] — the versioned model file; [`policy`] — the runtime a robot links;
//! * [`report`] — what training found, for review.

pub mod config;
pub mod error;
pub mod fit;
pub mod hand;
pub mod links;
pub mod model;
pub mod overrides;
pub mod policy;
pub mod report;
pub mod segment;
pub mod select;
pub mod stale;
pub mod stream;
pub mod symmetry;

pub use config::{LinkConfig, LinkRule, Method, SegmentationConfig, TrainConfig};
pub use error::{ModelError, OverrideError, PolicyError, TrainError};
pub use fit::{candidate_names, train, train_with};
pub use model::{FrameKind, Model};
pub use overrides::Overrides;
pub use policy::{Command, Observation, Policy, PolicyOptions};
pub use report::TrainReport;
