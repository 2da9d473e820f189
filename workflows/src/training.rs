//! Training a dataset folder: its demonstrations with its overrides, a training config from a
//! file or the dataset's rate, a method, and saving what came out.

use std::path::{Path, PathBuf};

use dynamac_core::Control;
use dynamac_trainer::stream::ConfiguredBase;
use dynamac_trainer::{Method, Model, TrainConfig, TrainError, TrainReport};

use crate::dataset::Loaded;
use crate::{Error, Result};

/// How to train a dataset.
#[derive(Debug, Clone, Default)]
pub struct TrainOptions {
    /// The configuration (default: the trainer's defaults at the dataset's rate).
    pub config: Option<TrainConfig>,
    /// The method or ablation, replacing the configuration's.
    pub method: Option<Method>,
    /// The base policy, replacing the configuration's.
    pub base: Option<dynamac_trainer::stream::BaseConfig>,
}

impl TrainOptions {
    /// The configuration these options give for a dataset recorded at `rate_hz`.
    pub fn config_for(&self, rate_hz: f64) -> TrainConfig {
        let mut cfg = self.config.clone().unwrap_or_else(|| TrainConfig {
            rate_hz,
            ..TrainConfig::default()
        });
        if let Some(m) = self.method {
            cfg.method = m;
        }
        if let Some(b) = self.base {
            cfg.base = b;
        }
        cfg
    }
}

/// Reads a training configuration (TOML with the fields of the model file's `config`).
pub fn load_config(path: &Path) -> Result<TrainConfig> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "reading", e))?;
    toml::from_str(&text).map_err(|source| Error::Toml {
        path: path.into(),
        what: "not a training config",
        source: Box::new(source),
    })
}

/// Trains a loaded dataset with the configured base policy (MiDiGaP by default). `control` receives `(skills done, skills)`.
pub fn train(
    loaded: &Loaded,
    options: &TrainOptions,
    control: Control<'_>,
) -> Result<(Model, TrainReport)> {
    let cfg = options.config_for(loaded.dataset.rate_hz);
    check_rate(loaded, &cfg)?;
    dynamac_trainer::train_with(
        &ConfiguredBase::from(&cfg),
        &loaded.dataset,
        &cfg,
        &loaded.overrides,
        control,
    )
    .map_err(|e| loaded.explain(e))
}

/// Refuses to train at a rate other than the one the demos were read at (they are resampled
/// when a dataset is opened; see [`crate::dataset::open_at`]).
pub(crate) fn check_rate(loaded: &Loaded, cfg: &TrainConfig) -> Result<()> {
    if loaded.dataset.rate_hz == cfg.rate_hz {
        return Ok(());
    }
    Err(Error::Invalid {
        field: "rate_hz",
        problem: format!(
            "{} was read at {} Hz but the configuration trains at {} Hz: open it with dataset::open_at",
            loaded.dir.root().display(),
            loaded.dataset.rate_hz,
            cfg.rate_hz
        ),
    })
}

/// A training error of `task` as a workflow error (a cancel stays a cancel).
pub(crate) fn train_error(task: &str, e: TrainError) -> Error {
    match e {
        TrainError::Cancelled => Error::Cancelled,
        source => Error::Train {
            task: task.into(),
            source,
        },
    }
}

/// Saves a model, creating its folder.
pub fn save_model(model: &Model, path: &Path) -> Result<()> {
    create_parent(path)?;
    Ok(model.save(path)?)
}

/// Saves a training report as JSON (`docs/report-format.md`), creating its folder, through
/// [`dynamac_core::write_atomic`] (the Train screen reads it back beside the model).
pub fn save_report(report: &TrainReport, path: &Path) -> Result<()> {
    create_parent(path)?;
    let text = report.to_json().map_err(|e| Error::Serialise {
        path: path.into(),
        what: "the training report",
        problem: e.to_string(),
    })?;
    dynamac_core::write_atomic(path, text.as_bytes())
        .map_err(|e| Error::io(path, "writing", e.into()))
}

/// What a dataset already has in `models/`: the model training saved for its task, and the
/// report beside it, each as read (or why not).
#[derive(Debug)]
pub struct Saved {
    /// `models/<task>.dynamac.json`.
    pub model_path: PathBuf,
    /// The model, or why it does not load.
    pub model: Result<Model>,
    /// `models/<task>.report.json`.
    pub report_path: PathBuf,
    /// The report (`None` when there is no file: `dynamac train` writes one with `--report`).
    pub report: Option<Result<TrainReport>>,
}

/// The saved model and report of a loaded dataset, when it has a model file: what a front end
/// shows before anything is trained in this session.
pub fn saved(loaded: &Loaded) -> Option<Saved> {
    let task = &loaded.dataset.task;
    let model_path = crate::dataset::model_path(&loaded.dir, task);
    if !model_path.exists() {
        return None;
    }
    let model = Model::load(&model_path).map_err(Error::from);
    let report_path = crate::dataset::report_path(&loaded.dir, task);
    let report = report_path.exists().then(|| {
        std::fs::read_to_string(&report_path)
            .map_err(|e| Error::io(&report_path, "reading", e))
            .and_then(|text| {
                TrainReport::from_json(&report_path.display().to_string(), &text)
                    .map_err(Error::from)
            })
    });
    Some(Saved {
        model_path,
        model,
        report_path,
        report,
    })
}

fn create_parent(path: &Path) -> Result<PathBuf> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, "creating", e))?;
    Ok(parent)
}
