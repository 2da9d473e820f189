//! `dynamac-annotator`: what training decided, arranged for a person to check and correct.
//!
//! * [`annotations`] — `annotations.toml`, a human's corrections by episode, checked against
//!   the dataset (file, line and name in every error) and written back keeping comments;
//! * [`review`] — the [`review::Review`]: per arm the skill boundaries of every demo with their
//!   cause, per skill and candidate frame `M_t`, the local pose and its spread, links with
//!   evidence, ω and selection;
//! * [`truth`] — links and boundaries scored against a simulator's ground truth;
//! * [`table`] — the review as a compact text table;
//! * [`figures`] — the paper's Fig. 3 (precision curves, links) and Fig. 5 (ω per skill) as
//!   PNG and SVG;
//! * `recording` (feature `rerun`) — the review as a rerun `.rrd` recording.
#![warn(missing_docs)]

pub mod annotations;
pub mod figures;
pub mod pictures;
#[cfg(feature = "rerun")]
pub mod recording;
pub mod review;
pub mod table;
pub mod truth;

pub use review::{Review, Reviewer, review};
