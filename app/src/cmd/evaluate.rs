//! `dynamac evaluate MODEL`: a model file on DynaBench in every condition of its task (what
//! the studio's Export & evaluate screen runs).

use std::path::PathBuf;

use anyhow::{Context, Result};
use dynamac_core::Control;
use dynamac_sim::Condition;
use dynamac_trainer::{Method, Model, PolicyOptions};
use dynamac_workflows::evaluate;

use crate::progress;

/// Arguments of `evaluate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (*.dynamac.json) of a DynaBench task.
    pub model: PathBuf,
    /// Evaluation episodes per condition.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Seed of the evaluation episodes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also evaluate static frames (vanilla MiDiGaP) trained on the same dataset; needs the
    /// dataset folder the model sits in (`DATASET/models/…`).
    #[arg(long)]
    pub baseline: bool,
    /// Also write every episode's result to this CSV (`method,condition,episode,seed,
    /// success,steps,failure`): episode `i` of `--seed S` is the scene of
    /// `dynamac_sim::geometry::episode_seed(S, i)`, what the Python environment plays after
    /// `reset(seed=S)` (docs/python.md).
    #[arg(long)]
    pub per_episode: Option<PathBuf>,
}

/// Runs `evaluate`.
pub fn run(a: Args) -> Result<()> {
    let model = Model::load(&a.model)?;
    let task = dynamac_sim::task(&model.task).with_context(|| {
        format!(
            "{}: DynaBench has no task {:?}",
            a.model.display(),
            model.task
        )
    })?;
    let mut models = vec![("dynamac (this model)".to_string(), model)];
    if a.baseline {
        let dir = a
            .model
            .parent()
            .and_then(|p| p.parent())
            .context("--baseline needs the model inside DATASET/models/")?;
        let loaded = dynamac_workflows::dataset::open(dir)?;
        let (m, _) = evaluate::fit(
            task.as_ref(),
            &loaded.dataset.demos,
            Method::StaticFrames,
            loaded.dataset.rate_hz,
            evaluate::Study::default(),
        )?;
        models.push(("static frames (vanilla)".into(), m));
    }
    let conditions = Condition::for_task(task.as_ref());
    println!(
        "{:<24} {}",
        "method",
        conditions
            .iter()
            .map(|c| format!("{:<20}", c.as_str()))
            .collect::<String>()
    );
    let mut csv = String::from("method,condition,episode,seed,success,steps,failure\n");
    for (name, m) in &models {
        let mut line = format!("{name:<24} ");
        for c in &conditions {
            let bar = progress::bar(a.episodes as u64, &format!("{name} · {}", c.as_str()));
            let report = |d: usize, _: usize| bar.set_position(d as u64);
            let s = evaluate::evaluate(
                task.as_ref(),
                m,
                *c,
                a.episodes,
                a.seed,
                PolicyOptions::default(),
                Control::none().with_progress(&report),
            )?;
            bar.finish_and_clear();
            line.push_str(&format!("{:<20}", evaluate::cell(&s)));
            for (i, r) in s.results.iter().enumerate() {
                let seed = dynamac_sim::geometry::episode_seed(a.seed, i as u64);
                let failure = r.failure.as_deref().unwrap_or("").replace('"', "'");
                csv.push_str(&format!(
                    "{name},{},{i},{seed},{},{},\"{failure}\"\n",
                    c.as_str(),
                    r.success,
                    r.steps
                ));
            }
        }
        println!("{line}");
    }
    println!(
        "(success rate [Wilson 95% interval], {} episodes per condition, seed {})",
        a.episodes, a.seed
    );
    if let Some(path) = &a.per_episode {
        dynamac_core::atomic::write_atomic(path, csv.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        println!("per-episode results: {}", path.display());
    }
    Ok(())
}
