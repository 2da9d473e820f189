//! Offline episode verbs: `recover` and `import`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use dynamac_workflows::import::{self, ImportSpec};

/// Arguments of `recover`.
#[derive(Debug, clap::Args)]
pub struct RecoverArgs {
    /// A crashed `NNNN.mcap.partial` (or a truncated `.mcap`).
    pub file: PathBuf,
    /// Output file (default: `NNNN.mcap` for a partial, `<stem>.recovered.mcap` otherwise).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Runs `recover`.
pub fn recover(a: RecoverArgs) -> Result<()> {
    let out = a
        .output
        .unwrap_or_else(|| dynamac_recorder::recover::recovered_path(&a.file));
    let r = dynamac_recorder::recover::recover_to(&a.file, &out)
        .with_context(|| format!("recovering {}", a.file.display()))?;
    println!(
        "{}: {} messages kept from {} complete chunks",
        r.output.display(),
        r.messages_kept,
        r.chunks_kept
    );
    match &r.damage {
        Some(d) => println!("damage: {d}"),
        None => println!("the input was complete"),
    }
    Ok(())
}

/// Arguments of `import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// rosbag2 MCAP bags (a `.mcap` file or a bag directory holding one), one episode each.
    #[arg(required = true)]
    pub bags: Vec<PathBuf>,
    /// Topic map (TOML): which topics are which arm's pose and gripper and which object.
    #[arg(long)]
    pub map: PathBuf,
    /// Dataset folder (created if absent).
    #[arg(short = 'o', long = "output")]
    pub dataset: PathBuf,
    /// Task name of a new dataset (default: the first bag's file stem).
    #[arg(long)]
    pub task: Option<String>,
    /// Control rate of a new dataset, Hz.
    #[arg(long, default_value_t = 20.0)]
    pub rate_hz: f64,
}

/// Runs `import`.
pub fn import(a: ImportArgs) -> Result<()> {
    let spec = ImportSpec {
        bags: a.bags,
        map: a.map,
        dataset: a.dataset,
        task: a.task,
        rate_hz: a.rate_hz,
    };
    let ds = import::import(&spec, &mut |bag, e| {
        println!("{} → {} ({:.1} s)", bag.display(), e.file, e.duration_s);
    })?;
    println!("{}: {} episodes", ds.root().display(), ds.episodes().len());
    Ok(())
}
