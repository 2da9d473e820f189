//! `dynamac review DATASET`: what training decided, as a table and figures.

use std::path::PathBuf;

use anyhow::Result;
use dynamac_core::Control;
use dynamac_trainer::Model;
use dynamac_workflows::{dataset, review, training};

/// Arguments of `review`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset folder (with dataset.toml and episodes/).
    pub dataset: PathBuf,
    /// Review with this model's training configuration (default: the trainer's defaults, as
    /// `train` uses them).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Training configuration (TOML with the fields of the model file's `config`).
    #[arg(long, conflicts_with = "model")]
    pub config: Option<PathBuf>,
    /// Folder for the figures (default: DATASET/review).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also save the review as a rerun recording (.rrd).
    #[cfg(feature = "rerun")]
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// Open the recording in an installed rerun viewer (needs --rrd).
    #[cfg(feature = "rerun")]
    #[arg(long, requires = "rrd")]
    pub spawn: bool,
}

/// Runs `review`.
pub fn run(a: Args) -> Result<()> {
    let config = match (&a.model, &a.config) {
        (Some(m), _) => Some(Model::load(m)?.config),
        (None, Some(c)) => Some(training::load_config(c)?),
        (None, None) => None,
    };
    let loaded = dataset::open_at(&a.dataset, config.as_ref().map(|c| c.rate_hz))?;
    let options = training::TrainOptions {
        config,
        method: None,
        base: None,
    };
    let (rev, _) = review::review(&loaded, &options, Control::none())?;
    print!("{rev}");
    let out = a.out.unwrap_or_else(|| a.dataset.join("review"));
    println!("\nfigures:");
    for w in review::write_figures(&rev, &out)? {
        println!("   {}  {}", w.png.display(), w.svg.display());
    }
    #[cfg(feature = "rerun")]
    if let Some(rrd) = &a.rrd {
        review::write_rrd(&loaded, &rev, rrd)?;
        println!("rerun recording: {}", rrd.display());
        if a.spawn {
            review::spawn_viewer(rrd)?;
        }
    }
    Ok(())
}
