//! Dataset folders as every front end sees them: the episodes' demonstrations, the dataset's
//! rate and the human overrides of `annotations.toml`; and where models and reports go.

use std::path::{Path, PathBuf};

use dynamac_annotator::annotations::{self, DatasetContext, Resolved};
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
    /// Its demonstrations, in episode order, without the excluded episodes, resampled at
    /// `dataset.rate_hz` (each starting at 0 s).
    pub dataset: Dataset,
    /// Per demonstration of `dataset`, the span its full-rate tracks covered in the episode
    /// file's time (camera frames and other full-rate data are placed with its start).
    pub raw_spans: Vec<(f64, f64)>,
    /// The episode file of each demonstration of `dataset`.
    pub episodes: Vec<String>,
    /// Its overrides (empty when there is no `annotations.toml`), by position in `dataset`.
    pub overrides: Overrides,
    /// `annotations.toml` resolved against the dataset: what was excluded, and where each
    /// correction stands in the file.
    pub annotations: Resolved,
    /// Every episode (excluded ones too) with its duration, the arms and frames: what an
    /// edit of `annotations.toml` is checked against before it is saved.
    pub context: DatasetContext,
}

impl Loaded {
    /// A training error as the annotation that caused it, with its file and line, when one
    /// did.
    pub fn explain(&self, e: dynamac_trainer::TrainError) -> Error {
        match self.annotations.locate(&e) {
            Some(a) => Error::Annotation(Box::new(a)),
            None => crate::training::train_error(&self.dataset.task, e),
        }
    }
}

impl Loaded {
    /// The excluded episodes with the reason given, as a review lists them.
    pub fn excluded(&self) -> Vec<(String, String)> {
        self.annotations
            .excluded
            .iter()
            .map(|e| (e.episode.clone(), e.reason.clone()))
            .collect()
    }

    /// Takes edited annotations (from [`dynamac_annotator::annotations::Editor::save`]) into
    /// the loaded dataset. Returns `false`, changing nothing, when they keep other episodes
    /// than before: the demos must then be read again with [`open`].
    pub fn reannotate(&mut self, resolved: Resolved) -> bool {
        if resolved.kept != self.annotations.kept {
            return false;
        }
        self.episodes = resolved.overrides.demo_names.clone();
        self.overrides = resolved.overrides.clone();
        self.annotations = resolved;
        true
    }
}

/// Opens a dataset folder, reads every episode resampled at the dataset's rate, and applies
/// `annotations.toml` (checked against the episodes: nothing is trained on a file that does
/// not fit).
pub fn open(path: &Path) -> Result<Loaded> {
    open_at(path, None)
}

/// [`open`] with the demonstrations resampled at `rate_hz` instead of the dataset's rate
/// (a training configuration of another rate).
///
/// Why resample at open: training uses the control rate (20 Hz), but episodes are recorded
/// at robot rates (1 kHz). Episodes are decoded in parallel and each is resampled as soon as
/// it is read, so a lab-scale dataset does not sit in memory at full rate. Resampling the
/// result again at the same rate (as training does) reproduces it exactly when the episode's
/// tracks start together, as recorded and simulated episodes do.
pub fn open_at(path: &Path, rate_hz: Option<f64>) -> Result<Loaded> {
    let dir = DatasetDir::open(path)?;
    let cfg = dir.config();
    let rate = rate_hz.unwrap_or(cfg.rate_hz);
    let demos = dir.load_resampled(rate)?;
    let names: Vec<String> = dir.episodes().iter().map(|e| e.file.clone()).collect();
    let ctx = DatasetContext {
        episodes: names
            .iter()
            .zip(&demos)
            .map(|(n, e)| (n.clone(), e.raw_span.1 - e.raw_span.0))
            .collect(),
        arms: demos
            .first()
            .map(|e| e.demo.arms.keys().cloned().collect())
            .unwrap_or_else(|| cfg.arms.clone()),
        frames: cfg.frames.clone(),
    };
    let annotations = annotations::load(&dir.annotations_path(), &ctx)
        .map_err(|e| Error::Annotation(Box::new(e)))?;
    let mut demos: Vec<Option<_>> = demos.into_iter().map(Some).collect();
    let (kept, raw_spans): (Vec<_>, Vec<_>) = annotations
        .kept
        .iter()
        .filter_map(|i| demos.get_mut(*i).and_then(Option::take))
        .map(|e| (e.demo, e.raw_span))
        .unzip();
    let dataset = Dataset {
        task: cfg.task.clone(),
        rate_hz: rate,
        demos: kept,
    };
    Ok(Loaded {
        dir,
        dataset,
        raw_spans,
        episodes: annotations.overrides.demo_names.clone(),
        overrides: annotations.overrides.clone(),
        annotations,
        context: ctx,
    })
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
