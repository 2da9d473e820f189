//! Dataset folders as every front end sees them: the episodes' demonstrations, the dataset's
//! rate and the human overrides of `annotations.toml`; and where models and reports go.

use std::path::{Path, PathBuf};

use dynamac_core::Dataset;
use dynamac_recorder::dataset::DATASET_FILE;
use dynamac_recorder::{DatasetConfig, DatasetDir};
use dynamac_trainer::Overrides;

use crate::{Error, Result};

/// A dataset folder loaded for training and review.
#[derive(Debug)]
pub struct Loaded {
    /// The folder.
    pub dir: DatasetDir,
    /// Its demonstrations, in episode order.
    pub dataset: Dataset,
    /// Its overrides (empty when there is no `annotations.toml`).
    pub overrides: Overrides,
}

/// Opens a dataset folder and reads every episode and the overrides.
pub fn open(path: &Path) -> Result<Loaded> {
    let dir = DatasetDir::open(path)?;
    let cfg = dir.config();
    let demos = dir.load_demonstrations()?;
    let overrides = overrides(&dir)?;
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

/// The human overrides of a dataset (empty when it has no `annotations.toml`).
pub fn overrides(dir: &DatasetDir) -> Result<Overrides> {
    match dir.annotations()? {
        Some(table) => table.try_into().map_err(|source| Error::Toml {
            path: dir.annotations_path(),
            what: "not valid annotations (boundaries, links, frames)",
            source: Box::new(source),
        }),
        None => Ok(Overrides::default()),
    }
}

/// Whether `dir` already is a dataset folder.
pub fn exists(dir: &Path) -> bool {
    dir.join(DATASET_FILE).exists()
}

/// Opens `dir` and checks that it was set up as `setup` (same task, arms, frames and topics),
/// or creates it with `setup`.
pub fn open_or_create(dir: &Path, setup: &DatasetConfig) -> Result<DatasetDir> {
    if exists(dir) {
        let ds = DatasetDir::open(dir)?;
        ds.check_setup(setup)?;
        Ok(ds)
    } else {
        Ok(DatasetDir::create(dir, setup)?)
    }
}

/// Where a dataset's model of `task` goes by default: `models/<task>.dynamac.json`.
pub fn model_path(dir: &DatasetDir, task: &str) -> PathBuf {
    dir.models_dir().join(format!("{task}.dynamac.json"))
}

/// Where the training report beside [`model_path`] goes: `models/<task>.report.json`.
pub fn report_path(dir: &DatasetDir, task: &str) -> PathBuf {
    dir.models_dir().join(format!("{task}.report.json"))
}
