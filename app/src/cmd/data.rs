//! Dataset folders as the trainer sees them: demonstrations read from the episodes' MCAP
//! files, the dataset's rate, and the human overrides of `annotations.toml`.

use std::path::Path;

use anyhow::{Context, Result};
use dynamac_core::Dataset;
use dynamac_recorder::DatasetDir;
use dynamac_trainer::Overrides;

/// A dataset folder loaded for training.
#[derive(Debug)]
pub struct Loaded {
    /// The folder.
    pub dir: DatasetDir,
    /// Its demonstrations.
    pub dataset: Dataset,
    /// Its overrides (empty when there is no `annotations.toml`).
    pub overrides: Overrides,
}

/// Opens a dataset folder and reads every episode.
pub fn load(path: &Path) -> Result<Loaded> {
    let dir =
        DatasetDir::open(path).with_context(|| format!("opening dataset {}", path.display()))?;
    let cfg = dir.config();
    let demos = dir
        .load_demonstrations()
        .with_context(|| format!("reading the episodes of {}", path.display()))?;
    let overrides = match dir.annotations()? {
        Some(table) => table.try_into().with_context(|| {
            format!(
                "{}: not valid annotations (boundaries, links, frames)",
                dir.annotations_path().display()
            )
        })?,
        None => Overrides::default(),
    };
    let dataset = Dataset {
        task: cfg.task.clone(),
        rate_hz: cfg.rate_hz,
        demos: demos.into_iter().map(|(_, d)| d).collect(),
    };
    Ok(Loaded {
        dir,
        dataset,
        overrides,
    })
}
