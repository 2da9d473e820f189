//! `dynamac-annotator`: review data (precision curves, links, boundaries, ω per skill), human
//! overrides and rerun `.rrd` export.
//!
//! Not started yet. Its inputs exist: `dynamac_trainer::TrainReport` carries every curve and
//! decision, and `dynamac_trainer::Overrides` is the `annotations.toml` schema it will write.
#![warn(missing_docs)]
