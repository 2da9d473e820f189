//! `dynamac studio [DATASET]`: the desktop window (feature `gui`).

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use dynamac_studio::{StudioOptions, Tab};

/// Arguments of `studio`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset folder to open.
    pub dataset: Option<PathBuf>,
    /// Seed of sim scenes and evaluation episodes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Screen to show first.
    #[arg(long, value_enum)]
    pub screen: Option<ScreenArg>,
}

/// The screens, as a flag.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ScreenArg {
    /// Datasets.
    Datasets,
    /// Record.
    Record,
    /// Review.
    Review,
    /// Train.
    Train,
    /// Export & evaluate.
    Evaluate,
    /// Teleoperate.
    Teleoperate,
}

/// Runs `studio`.
pub fn run(a: Args) -> Result<()> {
    let screen = a.screen.map(|s| match s {
        ScreenArg::Datasets => Tab::Datasets,
        ScreenArg::Record => Tab::Record,
        ScreenArg::Review => Tab::Review,
        ScreenArg::Train => Tab::Train,
        ScreenArg::Evaluate => Tab::Evaluate,
        ScreenArg::Teleoperate => Tab::Teleoperate,
    });
    dynamac_studio::run(StudioOptions {
        dataset: a.dataset,
        recent_file: dynamac_studio::recent::default_file(),
        seed: a.seed,
        screen,
    })
    .map_err(|e| anyhow!("the studio window: {e}"))
}
