//! `dynamac train DATASET -o MODEL`.

use std::path::PathBuf;

use anyhow::Result;
use dynamac_core::Control;
use dynamac_trainer::Method;
use dynamac_trainer::stream::BaseConfig;
use dynamac_workflows::{dataset, training};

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
    /// Method or ablation (default: the configuration's, dynamac).
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Base policy behind DynaMAC's layer: midigap (per-step Gaussians) or tapas-gmm (a
    /// mixture over time and pose, regressed on time). Default: the configuration's, midigap.
    #[arg(long, value_parser = crate::cmd::parse_base)]
    pub base: Option<BaseConfig>,
    /// Also write the full training report (M curves, ω, links, each frame's decision) as
    /// JSON here (default without -o: DATASET/models/<task>.report.json, beside the model,
    /// where the studio's Train screen finds it).
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Runs `train`.
pub fn run(a: Args) -> Result<()> {
    let options = training::TrainOptions {
        config: a.config.as_deref().map(training::load_config).transpose()?,
        method: a.method,
        base: a.base,
    };
    // A configuration may train at another rate than the dataset's: read the demos at it.
    let loaded = dataset::open_at(&a.dataset, options.config.as_ref().map(|c| c.rate_hz))?;
    // The number of skills is known only after segmentation; the callback sets the length.
    let pb = progress::bar(0, "training");
    let (model, report) = training::train(
        &loaded,
        &options,
        Control::none().with_progress(&|done, total| {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        }),
    )?;
    pb.finish_and_clear();
    print!("{}", report.summary());
    let task = &loaded.dataset.task;
    let report_out = match (&a.report, &a.output) {
        (Some(r), _) => Some(r.clone()),
        (None, None) => Some(dataset::report_path(&loaded.dir, task)),
        (None, Some(_)) => None,
    };
    let out = a
        .output
        .unwrap_or_else(|| dataset::model_path(&loaded.dir, task));
    training::save_model(&model, &out)?;
    println!("model: {}", out.display());
    if let Some(r) = report_out {
        training::save_report(&report, &r)?;
        println!("report: {}", r.display());
    }
    Ok(())
}
