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
    let (mut review, report) = dynamac_annotator::review(
        &loaded.dataset,
        &loaded.episodes,
        &loaded.overrides,
        &cfg,
        control,
    )
    .map_err(|e| loaded.explain(e))?;
    review.excluded = loaded
        .annotations
        .excluded
        .iter()
        .map(|e| (e.episode.clone(), e.reason.clone()))
        .collect();
    Ok((review, report))
}

/// Writes the review's figures (Fig. 3 per arm, Fig. 5) as PNG and SVG into `dir`.
pub fn write_figures(review: &Review, dir: &Path) -> Result<Vec<Written>> {
    figures::write_all(review, dir).map_err(|e| Error::Figure(Box::new(e)))
}

/// Writes the review as a rerun recording (feature `rerun`): every demo of the dataset on its
/// own timeline with poses, paths, gripper, `M_t`, ω and skill and link events.
#[cfg(feature = "rerun")]
pub fn write_rrd(loaded: &Loaded, review: &Review, path: &Path) -> Result<()> {
    let resampled = dynamac_core::Dataset {
        rate_hz: review.rate_hz,
        ..loaded.dataset.clone()
    }
    .resampled()
    .map_err(|source| {
        loaded.explain(dynamac_trainer::TrainError::Resample {
            rate_hz: review.rate_hz,
            source,
        })
    })?;
    dynamac_annotator::recording::write_rrd(review, &resampled.demos, path)
        .map_err(|e| Error::Recording(Box::new(e)))
}

/// Opens a recording in an installed rerun viewer (`rerun` on `PATH`, e.g. from PyPI's
/// `rerun-sdk`) without waiting for it.
pub fn spawn_viewer(path: &Path) -> Result<()> {
    std::process::Command::new("rerun")
        .arg(path)
        .stdin(std::process::Stdio::null())
        .spawn()
        .map(drop)
        .map_err(|e| Error::Invalid {
            field: "spawn",
            problem: format!(
                "could not start the rerun viewer ({e}); install it with `pip install rerun-sdk==0.36.*` and open {} with `rerun`",
                path.display()
            ),
        })
}
