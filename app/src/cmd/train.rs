//! `dynamac train DATASET -o MODEL`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use dynamac_trainer::{Method, MiDiGaPExt as _, TrainConfig};

use crate::cmd::data;
use crate::progress;

/// Arguments of `train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset folder (with dataset.toml and episodes/).
    pub dataset: PathBuf,
    /// Where to write the model (default: DATASET/models/<task>.dynamac.json).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Training configuration (TOML with the fields of the model file's `config`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Method or ablation: dynamac, static_frames, no_link_analysis, no_virtual_frames,
    /// no_selection, vanilla_dynamic.
    #[arg(long)]
    pub method: Option<String>,
    /// Also write the full training report (M curves, ω, links) as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Runs `train`.
pub fn run(a: Args) -> Result<()> {
    let loaded = data::load(&a.dataset)?;
    let mut cfg = match &a.config {
        Some(p) => toml::from_str(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .with_context(|| format!("{}: not a training config", p.display()))?,
        None => TrainConfig {
            rate_hz: loaded.dataset.rate_hz,
            ..TrainConfig::default()
        },
    };
    if let Some(m) = &a.method {
        cfg.method = Method::parse(m).with_context(|| format!("unknown method `{m}`"))?;
    }
    // The number of skills is known only after segmentation; the callback sets the length.
    let pb = progress::bar(0, "training");
    let (model, report) = dynamac_trainer::train_with(
        &cfg.midigap(),
        &loaded.dataset,
        &cfg,
        &loaded.overrides,
        &mut |done, total| {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        },
    )?;
    pb.finish_and_clear();
    print!("{}", report.summary());
    let out = a.output.unwrap_or_else(|| {
        loaded
            .dir
            .models_dir()
            .join(format!("{}.dynamac.json", loaded.dataset.task))
    });
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    model.save(&out)?;
    println!("model: {}", out.display());
    if let Some(r) = a.report {
        std::fs::write(&r, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", r.display()))?;
        println!("report: {}", r.display());
    }
    Ok(())
}
