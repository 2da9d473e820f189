//! `dynamac bench`: DynaBench tables in the paper's layout.

use std::path::PathBuf;

use anyhow::{Context, Result};
use dynamac_core::Control;
use dynamac_trainer::Method;
use dynamac_trainer::stream::BaseConfig;
use dynamac_workflows::bench::{self, BenchSpec};
use dynamac_workflows::evaluate::Study;

use crate::progress;

/// Arguments of `bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Comma-separated tasks (default: every task the sim offers).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Vec<String>,
    /// Static demonstrations per task to train on.
    #[arg(long, default_value_t = 5)]
    pub demos: usize,
    /// Evaluation episodes per cell.
    #[arg(long, default_value_t = 200)]
    pub episodes: usize,
    /// Seed of demos and episodes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Comma-separated methods (default: the paper's five, every one but vanilla_dynamic).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub methods: Vec<Method>,
    /// Base policy behind every method: midigap (per-step Gaussians) or tapas-gmm (a mixture
    /// over time and pose, regressed on time); static_frames is then vanilla TAPAS-GMM.
    #[arg(long, value_parser = crate::cmd::parse_base, default_value = "midigap")]
    pub base: BaseConfig,
    /// Hold the policy's step while an end-effector lags the command by more than this many
    /// metres (TAPAS-style waiting; all arms hold together).
    #[arg(long, default_value_t = 0.02)]
    pub wait_when_lagging: f64,
    /// Step purely by time instead (no waiting, the gripper acts on the clock).
    #[arg(long)]
    pub no_wait: bool,
    /// Hold before a gripper event while the end-effector is further than this many metres
    /// from the command.
    #[arg(long, default_value_t = 0.005)]
    pub settle: f64,
    /// Let the gripper act on the clock even while waiting is on.
    #[arg(long)]
    pub no_settle: bool,
    /// Scale of the demonstrator's grasp offsets: 1 is human-like (2–4 mm, 0.02 rad),
    /// 0.1 nearly repeatable (0.2–0.4 mm), for the no-link-analysis study.
    #[arg(long, default_value_t = 1.0)]
    pub grasp_noise_scale: f64,
    /// Declare this n-fold jaw symmetry instead of the task's (1: the gripper may not be
    /// turned; see the trainer's `hand` module).
    #[arg(long)]
    pub jaw_symmetry: Option<u32>,
    /// Model the end-effector in carrying skills, as the paper does, instead of the carried
    /// object (the default).
    #[arg(long)]
    pub end_effector_streams: bool,
    /// Also split skills where the end-effector pauses (when every demo pauses alike).
    #[arg(long)]
    pub split_at_pauses: bool,
    /// Output folder for results.csv and results.md.
    #[arg(long)]
    pub out: PathBuf,
}

impl Args {
    /// The flags as a benchmark spec.
    fn spec(&self) -> BenchSpec {
        BenchSpec {
            tasks: self.tasks.clone(),
            methods: self.methods.clone(),
            demos: self.demos,
            episodes: self.episodes,
            seed: self.seed,
            wait: (!self.no_wait).then_some(self.wait_when_lagging),
            settle: (!self.no_settle).then_some(self.settle),
            grasp_noise_scale: self.grasp_noise_scale,
            study: Study {
                jaw_symmetry: self.jaw_symmetry,
                end_effector_streams: self.end_effector_streams,
                split_at_pauses: self.split_at_pauses,
                base: self.base,
            },
        }
    }
}

/// Runs `bench`.
pub fn run(a: Args) -> Result<()> {
    let spec = a.spec();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let pb = progress::bar(0, "bench");
    let rows = bench::run(
        &spec,
        Control::none().with_progress(&|done, total| {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        }),
    )?;
    pb.finish_and_clear();
    let md = bench::to_markdown(&rows, &spec);
    let (csv_path, md_path) = (a.out.join("results.csv"), a.out.join("results.md"));
    dynamac_core::write_atomic(&csv_path, bench::to_csv(&rows).as_bytes())
        .with_context(|| format!("writing {}", csv_path.display()))?;
    dynamac_core::write_atomic(&md_path, md.as_bytes())
        .with_context(|| format!("writing {}", md_path.display()))?;
    print!("{md}");
    println!("\nwrote {} and {}", csv_path.display(), md_path.display());
    Ok(())
}
