//! `dynamac demo`: the first thing a newcomer runs. Everything is real except the robot: the
//! sim's scripted expert demonstrates, the recorder writes rosbag2-compatible MCAP episodes,
//! training reads them back from disk, the model file is exported and re-validated, and
//! DynaBench evaluates it in static and dynamic scenes.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use dynamac_core::Control;
use dynamac_sim::{Condition, DemoOptions};
use dynamac_trainer::{Method, Model, PolicyOptions};
use dynamac_workflows::evaluate::{self, Study};
use dynamac_workflows::{dataset, describe, sim_data, training};

/// Arguments of `demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Simulated task (see `dynamac bench --help` for the list).
    #[arg(long, default_value = "handover")]
    pub task: String,
    /// Seed of the demonstrations and evaluation episodes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of demonstrations.
    #[arg(long, default_value_t = 5)]
    pub demos: usize,
    /// Evaluation episodes per condition.
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Scale of the demonstrator's grasp offsets: 1 is human-like (2–4 mm, 0.02 rad),
    /// 0.1 nearly repeatable (0.2–0.4 mm).
    #[arg(long, default_value_t = 1.0)]
    pub grasp_noise_scale: f64,
    /// Output folder (default: a fresh `dynamac-demo-<time>` in the current folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn fresh_out() -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    PathBuf::from(format!("dynamac-demo-{secs}"))
}

/// Runs `demo`.
pub fn run(a: Args) -> Result<()> {
    let t0 = Instant::now();
    let out = a.out.clone().unwrap_or_else(fresh_out);
    let task = dynamac_sim::task(&a.task)?;
    println!(
        "== 1/5 demonstrate: {} scripted demos of `{}` (seed {})",
        a.demos, a.task, a.seed
    );
    println!("== 2/5 record: MCAP episodes through the recorder's episode writer");
    let ds_dir = out.join("dataset");
    let options = DemoOptions {
        grasp_noise_scale: a.grasp_noise_scale,
    };
    let (dir, _) = sim_data::simulate_dataset(&ds_dir, task.as_ref(), a.demos, a.seed, &options)?;
    for e in dir.episodes() {
        println!(
            "   {} · {:.1} s · {} messages",
            dir.episodes_dir().join(&e.file).display(),
            e.duration_s,
            e.messages
        );
    }

    println!(
        "== 3/5 review: segmentation, kinematic links and selected frames (read back from the MCAP files)"
    );
    // The task's symmetries come from the dataset's annotations.toml, as for `dynamac train`.
    let loaded = dataset::open(&ds_dir)?;
    let (model, report) =
        training::train(&loaded, &training::TrainOptions::default(), Control::none())?;
    print!("{}", indent(&report.summary()));
    if let Some(gt) = loaded
        .dataset
        .demos
        .first()
        .and_then(|d| d.ground_truth.as_ref())
    {
        for g in &gt.grasps {
            println!(
                "   ground truth (demo 0): {} holds {} from {:.2} s to {:.2} s",
                g.arm, g.object, g.start, g.end
            );
        }
    }

    println!("== 4/5 export: model file");
    let model_path = dataset::model_path(&dir, &a.task);
    training::save_model(&model, &model_path)?;
    let reloaded = Model::load(&model_path)?;
    print!("{}", indent(&describe::describe(&reloaded).to_string()));
    let report_path = dataset::report_path(&dir, &a.task);
    training::save_report(&report, &report_path)?;

    println!(
        "== 5/5 evaluate: DynaMAC vs. static frames, {} episodes per condition",
        a.episodes
    );
    let (static_model, _) = evaluate::fit(
        task.as_ref(),
        &loaded.dataset.demos,
        Method::StaticFrames,
        loaded.dataset.rate_hz,
        Study::default(),
    )?;
    let conditions = Condition::for_task(task.as_ref());
    println!(
        "   {:<14} {}",
        "method",
        conditions
            .iter()
            .map(|c| format!("{:<20}", c.as_str()))
            .collect::<String>()
    );
    for (name, m) in [("dynamac", &reloaded), ("static_frames", &static_model)] {
        let mut line = format!("   {name:<14} ");
        for c in &conditions {
            let s = evaluate::evaluate(
                task.as_ref(),
                m,
                *c,
                a.episodes,
                a.seed.wrapping_add(1),
                PolicyOptions::default(),
                Control::none(),
            )?;
            line.push_str(&format!("{:<20}", evaluate::cell(&s)));
        }
        println!("{line}");
    }
    println!(
        "   (rate [Wilson 95% interval]; static_frames is vanilla MiDiGaP/TAPAS with frames frozen at t=0)"
    );

    println!("\noutputs:");
    println!("   dataset   {}", ds_dir.display());
    println!("   episodes  {}", dir.episodes_dir().display());
    println!("   model     {}", model_path.display());
    println!("   report    {}", report_path.display());
    println!("done in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}

fn indent(s: &str) -> String {
    s.lines().map(|l| format!("   {l}\n")).collect()
}
