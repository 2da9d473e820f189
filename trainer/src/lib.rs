//! `dynamac-trainer`: DynaMAC (paper Algorithm 1) on MiDiGaP-style streams, the model file
//! and the policy runtime.
//!
//! * [`segment`] — skill segmentation and time normalisation;
//! * [`stream`] — the seam: a per-step Gaussian marginal per frame ([`stream::StreamModel`]),
//!   with two base policies behind it: MiDiGaP's per-step Gaussians and TAPAS-GMM
//!   ([`gmm`]: mixtures on R × R3 × S3, EM and regression on time);
//! * [`links`], [`select`] — kinematic links and relative-precision selection, generic over
//!   the stream; [`stale`] — other arms' frames that only copy the past;
//! * [`fit`] — Algorithm 1 per arm, virtual frames, bimanual coupling (the other arm's
//!   end-effector is a candidate frame; no leader anywhere);
//! * [`hand`] — what point a skill models (jaw variants, the carried object);
//! * [`model`] — the versioned model file; [`policy`] — the runtime a robot links;
//! * [`report`] — what training found, for review; [`decision`] — why each frame is in or
//!   out of a skill, as one value.
//!
//! # Training, then running the model as a robot does
//!
//! Demonstrations come from a dataset folder (`dynamac-workflows`) or, as here, from memory:
//! three reaches to a cup placed differently each time. Training returns the model and the
//! report of what it decided; the model file is what a robot loads, with nothing but this crate
//! and `dynamac-core`.
//!
//! ```
//! use std::collections::BTreeMap;
//! use dynamac_core::{ArmTrack, Dataset, Demonstration, Pose, PoseTrack, ScalarTrack};
//! use dynamac_trainer::{Model, Observation, Overrides, Policy, PolicyOptions, TrainConfig};
//! use nalgebra::{Translation3, UnitQuaternion};
//!
//! let at = |x: f64, y: f64, z: f64| {
//!     Pose::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
//! };
//! let reach = |cup_y: f64| {
//!     let t: Vec<f64> = (0..=60).map(|i| i as f64 / 20.0).collect();
//!     let ee = t.iter().map(|s| at(0.3 + 0.1 * s / 3.0, cup_y * s / 3.0, 0.4 - 0.1 * s)).collect();
//!     let cup = PoseTrack::new("cup", t.clone(), vec![at(0.4, cup_y, 0.1); t.len()])?;
//!     let arm = ArmTrack {
//!         ee: PoseTrack::new("ee", t.clone(), ee)?,
//!         gripper: ScalarTrack { t: t.clone(), v: vec![0.08; t.len()] },
//!     };
//!     Ok::<_, dynamac_core::GeometryError>(Demonstration {
//!         arms: BTreeMap::from([("arm".to_string(), arm)]),
//!         frames: BTreeMap::from([("cup".to_string(), cup)]),
//!         ground_truth: None,
//!     })
//! };
//! let dataset = Dataset {
//!     task: "reach".into(),
//!     rate_hz: 20.0,
//!     demos: vec![reach(-0.1)?, reach(0.0)?, reach(0.15)?],
//! };
//! let (model, report) = dynamac_trainer::train(&dataset, &TrainConfig::default(), &Overrides::default())?;
//! print!("{}", report.summary());
//!
//! // On the robot: load, build the runtime, reset at the episode's start, step at the rate.
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("reach.dynamac.json");
//! model.save(&path)?;
//! let model = Model::load(&path)?;
//! let mut policy = Policy::new(&model, PolicyOptions::default())?;
//! let obs = Observation {
//!     ee: BTreeMap::from([("arm".to_string(), at(0.3, 0.0, 0.4))]),
//!     frames: BTreeMap::from([("cup".to_string(), at(0.4, 0.05, 0.1))]),
//! };
//! policy.reset(&obs)?;
//! let commands = policy.step(&obs)?;
//! let cmd = &commands["arm"];
//! assert!(cmd.target.translation.vector.iter().all(|v| v.is_finite()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod config;
pub mod decision;
pub mod error;
pub mod fit;
pub mod gmm;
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
pub use decision::Decision;
pub use error::{ModelError, OverrideError, PolicyError, ReportError, TrainError};
pub use fit::{FitCache, candidate_names, train, train_cached, train_with};
pub use model::{FrameKind, Model};
pub use overrides::Overrides;
pub use policy::{Command, Observation, Policy, PolicyOptions};
pub use report::TrainReport;
