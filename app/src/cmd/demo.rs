//! `dynamac demo`: the first thing a newcomer runs. Everything is real except the robot:
//! the sim's scripted expert demonstrates, the recorder writes rosbag2-compatible MCAP
//! episodes, training reads them back from disk, the model file is exported and re-validated,
//! and DynaBench evaluates it in static and dynamic scenes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, TopicMap};
use dynamac_sim::Condition;
use dynamac_trainer::{Method, Model, PolicyOptions, TrainConfig};

use crate::cmd::{data, evaluate, inspect};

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
    let demo_opts = dynamac_sim::DemoOptions {
        grasp_noise_scale: a.grasp_noise_scale,
    };
    let demos = dynamac_sim::demonstrations_with(task.as_ref(), a.demos, a.seed, &demo_opts)
        .context("simulating demonstrations")?;

    println!("== 2/5 record: MCAP episodes through the recorder's episode writer");
    let ds_dir = out.join("dataset");
    let dir = write_dataset(&ds_dir, &a.task, &demos)?;
    declare_symmetries(&dir, task.as_ref())?;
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
    let loaded = data::load(&ds_dir)?;
    // The task's symmetries come from the dataset's annotations.toml, as for `dynamac train`.
    let cfg = TrainConfig {
        rate_hz: loaded.dataset.rate_hz,
        ..TrainConfig::default()
    };
    let (model, report) = dynamac_trainer::train(&loaded.dataset, &cfg, &loaded.overrides)?;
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
    let model_path = dir.models_dir().join(format!("{}.dynamac.json", a.task));
    std::fs::create_dir_all(dir.models_dir())?;
    model.save(&model_path)?;
    let reloaded = Model::load(&model_path)?;
    print!("{}", indent(&inspect::describe(&reloaded)));
    let report_path = dir.models_dir().join(format!("{}.report.json", a.task));
    std::fs::write(&report_path, serde_json::to_string_pretty(&report)?)?;

    println!(
        "== 5/5 evaluate: DynaMAC vs. static frames, {} episodes per condition",
        a.episodes
    );
    let (static_model, _) = evaluate::fit(
        task.as_ref(),
        &loaded.dataset.demos,
        Method::StaticFrames,
        cfg.rate_hz,
        evaluate::Study::default(),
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
            let s = evaluate::eval(
                task.as_ref(),
                m,
                *c,
                a.episodes,
                a.seed.wrapping_add(1),
                PolicyOptions::default(),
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

/// Writes demonstrations as a dataset folder of MCAP episodes.
/// Writes the task's declarations (symmetric objects and jaws), as the person setting up the
/// recording would, into the dataset's `annotations.toml`, so that `dynamac train DATASET`
/// trains the same model as the demo.
fn declare_symmetries(dir: &DatasetDir, task: &dyn dynamac_sim::Task) -> Result<()> {
    let declared = dynamac_trainer::Overrides {
        symmetries: task.symmetries(),
        jaw_symmetry: Some(task.jaw_symmetry()),
        ..Default::default()
    };
    let path = dir.annotations_path();
    let text = toml::to_string(&declared).context("writing the task's declarations")?;
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
}

pub fn write_dataset(
    dir: &Path,
    task: &str,
    demos: &[dynamac_core::Demonstration],
) -> Result<DatasetDir> {
    let first = demos.first().context("no demonstrations")?;
    let arms: Vec<&str> = first.arms.keys().map(String::as_str).collect();
    let objects: Vec<&str> = first.frames.keys().map(String::as_str).collect();
    let preset = if arms.len() > 1 {
        "franka-bimanual"
    } else {
        "franka-single"
    };
    let topics = TopicMap::from_preset(preset, &arms, &objects)?;
    let config = DatasetConfig::new(task, 20.0, topics.clone());
    let mut ds = DatasetDir::create(dir, &config)
        .with_context(|| format!("creating dataset {}", dir.display()))?;
    let mut meta = EpisodeMeta::new(task, &topics);
    meta.operator = "dynamac-sim expert".into();
    for d in demos {
        ds.add_demonstration(d, &meta)?;
    }
    Ok(ds)
}
