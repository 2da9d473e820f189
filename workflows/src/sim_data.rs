//! Simulated demonstrations as a dataset, written the way a recording would be: MCAP episodes
//! through the recorder's writer, and the task's declarations in `annotations.toml`.

use std::path::Path;

use dynamac_core::Demonstration;
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, TopicMap};
use dynamac_sim::{DemoOptions, Task};
use dynamac_trainer::Overrides;

use crate::{Error, Result};

/// The control rate of simulated datasets, Hz.
pub const SIM_RATE_HZ: f64 = 20.0;

/// The topic-map preset that fits the demos' arms: bimanual for two arms, single otherwise.
pub fn preset_for(demo: &Demonstration) -> &'static str {
    if demo.arms.len() > 1 {
        "franka-bimanual"
    } else {
        "franka-single"
    }
}

/// The topic map of `preset` for the demo's arms and objects.
pub fn topic_map(demo: &Demonstration, preset: &str) -> Result<TopicMap> {
    let arms: Vec<&str> = demo.arms.keys().map(String::as_str).collect();
    let objects: Vec<&str> = demo.frames.keys().map(String::as_str).collect();
    Ok(TopicMap::from_preset(preset, &arms, &objects)?)
}

/// Writes demonstrations as a new dataset folder of MCAP episodes (one per demo).
pub fn write_dataset(dir: &Path, task: &str, demos: &[Demonstration]) -> Result<DatasetDir> {
    let first = demos.first().ok_or(Error::Invalid {
        field: "demos",
        problem: "no demonstrations to write".into(),
    })?;
    let topics = topic_map(first, preset_for(first))?;
    let config = DatasetConfig::new(task, SIM_RATE_HZ, topics.clone());
    let mut ds = DatasetDir::create(dir, &config)?;
    let mut meta = EpisodeMeta::new(task, &topics);
    meta.operator = "dynamac-sim expert".into();
    for d in demos {
        ds.add_demonstration(d, &meta)?;
    }
    Ok(ds)
}

/// The task's declarations (symmetric objects and jaws), as the person setting up the
/// recording would write them.
pub fn declarations(task: &dyn Task) -> Overrides {
    Overrides {
        symmetries: task.symmetries(),
        jaw_symmetry: Some(task.jaw_symmetry()),
        ..Default::default()
    }
}

/// Writes the task's [`declarations`] into the dataset's `annotations.toml`, so that training
/// the folder trains the same model as training the demos with the task's setup.
pub fn declare_task(dir: &DatasetDir, task: &dyn Task) -> Result<()> {
    let path = dir.annotations_path();
    let text = toml::to_string(&declarations(task)).map_err(|e| Error::Serialise {
        path: path.clone(),
        what: "the task's declarations",
        problem: e.to_string(),
    })?;
    dynamac_core::write_atomic(&path, text.as_bytes())
        .map_err(|e| Error::io(path, "writing", e.into()))
}

/// `n` scripted demonstrations of `task` (seed `seed`) written as a dataset at `dir`, with
/// the task's declarations.
pub fn simulate_dataset(
    dir: &Path,
    task: &dyn Task,
    n: usize,
    seed: u64,
    options: &DemoOptions,
) -> Result<(DatasetDir, Vec<Demonstration>)> {
    let demos = dynamac_sim::demonstrations_with(task, n, seed, options)?;
    let ds = write_dataset(dir, task.name(), &demos)?;
    declare_task(&ds, task)?;
    Ok((ds, demos))
}
