//! `dynamac export lerobot DATASET -o OUT`.

use std::path::PathBuf;

use anyhow::Result;
use dynamac_core::Control;
use dynamac_workflows::lerobot::{self, ExportOptions};

use crate::progress;

/// Arguments of `export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The format.
    #[command(subcommand)]
    pub format: Format,
}

/// Formats a dataset exports to.
#[derive(Debug, clap::Subcommand)]
pub enum Format {
    /// A LeRobot v3.0 dataset (lerobot ≥ 0.4: `LeRobotDataset(repo_id, root=OUT)`), to train
    /// ACT, Diffusion Policy or pi0 on the same demonstrations; docs/lerobot.md says what each
    /// feature holds.
    Lerobot(LerobotArgs),
}

/// Arguments of `export lerobot`.
#[derive(Debug, clap::Args)]
pub struct LerobotArgs {
    /// Dataset folder.
    pub dataset: PathBuf,
    /// Output folder (new or empty).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Frames per second (episodes are resampled as for training).
    #[arg(long, default_value_t = lerobot::DEFAULT_FPS, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub fps: u32,
    /// The task's text (default: the dataset's task name).
    #[arg(long)]
    pub task_text: Option<String>,
    /// Only these episode files, comma-separated, in this order (default: every episode
    /// annotations.toml does not exclude).
    #[arg(long, value_delimiter = ',')]
    pub episodes: Option<Vec<String>>,
    /// Leave camera frames out (no videos, no ffmpeg needed).
    #[arg(long)]
    pub no_video: bool,
    /// `robot_type` written to meta/info.json.
    #[arg(long)]
    pub robot_type: Option<String>,
}

/// Runs `export`.
pub fn run(a: Args) -> Result<()> {
    match a.format {
        Format::Lerobot(a) => run_lerobot(a),
    }
}

fn run_lerobot(a: LerobotArgs) -> Result<()> {
    let options = ExportOptions {
        fps: a.fps,
        task_text: a.task_text,
        episodes: a.episodes,
        videos: !a.no_video,
        robot_type: a.robot_type,
    };
    let pb = progress::bar(0, "exporting");
    let started = std::time::Instant::now();
    let summary = lerobot::export(
        &a.dataset,
        &a.out,
        &options,
        Control::none().with_progress(&|done, total| {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        }),
    );
    pb.finish_and_clear();
    let s = summary?;
    println!(
        "exported {} episodes, {} frames at {} Hz to {} ({:.1} MB, {:.2} s)",
        s.episodes.len(),
        s.frames,
        a.fps,
        s.out.display(),
        s.bytes as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    for (key, width) in &s.features {
        println!("  {key:<32} {width}");
    }
    for (episode, why) in &s.excluded {
        println!("left out {episode}: excluded in annotations.toml ({why})");
    }
    for n in &s.notes {
        println!("note: {n}");
    }
    Ok(())
}
