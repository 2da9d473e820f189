//! Reviewing a dataset: train it as `train` would and arrange what training decided for a
//! person (table, figures), scored against the simulator's ground truth where the episodes
//! carry one.

use std::path::Path;

use dynamac_annotator::figures::{self, Written};
use dynamac_annotator::review::Review;
use dynamac_core::Control;
use dynamac_trainer::TrainReport;

use crate::dataset::Loaded;
use crate::training::TrainOptions;
use crate::{Error, Result};

/// Reviews a loaded dataset under `options` (the same configuration `train` would use).
pub fn review(
    loaded: &Loaded,
    options: &TrainOptions,
    control: Control<'_>,
) -> Result<(Review, TrainReport)> {
    let cfg = options.config_for(loaded.dataset.rate_hz);
    dynamac_annotator::review(
        &loaded.dataset,
        &loaded.episodes,
        &loaded.overrides,
        &cfg,
        control,
    )
    .map_err(|e| loaded.explain(e))
}

/// Writes the review's figures (Fig. 3 per arm, Fig. 5) as PNG and SVG into `dir`.
pub fn write_figures(review: &Review, dir: &Path) -> Result<Vec<Written>> {
    figures::write_all(review, dir).map_err(|e| Error::Figure(Box::new(e)))
}
