//! rosbag2 MCAP bags recorded by someone else, interpreted with a topic map and added to a
//! dataset as episodes.

use std::path::{Path, PathBuf};

use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeEntry, EpisodeMeta, TopicMap};

use crate::Result;
use crate::dataset;

/// What to import.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportSpec {
    /// Bags (a `.mcap` file or a bag directory holding one), one episode each.
    pub bags: Vec<PathBuf>,
    /// Topic map (TOML): which topics are which arm's pose and gripper and which object.
    pub map: PathBuf,
    /// Dataset folder (created if absent).
    pub dataset: PathBuf,
    /// Task of a new dataset (default: the existing dataset's, else the first bag's stem).
    pub task: Option<String>,
    /// Control rate of a new dataset, Hz.
    pub rate_hz: f64,
}

impl ImportSpec {
    /// The dataset setup: an existing dataset's task and rate (unless a task is given) with
    /// this topic map, else a new one.
    fn setup(&self, topics: &TopicMap) -> Result<DatasetConfig> {
        if dataset::exists(&self.dataset) && self.task.is_none() {
            let existing = DatasetDir::open(&self.dataset)?.config();
            return Ok(DatasetConfig::new(
                &existing.task,
                existing.rate_hz,
                topics.clone(),
            ));
        }
        let task = match (&self.task, self.bags.first()) {
            (Some(t), _) => t.clone(),
            (None, Some(b)) => b
                .file_stem()
                .map_or_else(|| "imported".into(), |s| s.to_string_lossy().into_owned()),
            (None, None) => "imported".into(),
        };
        Ok(DatasetConfig::new(&task, self.rate_hz, topics.clone()))
    }
}

/// Imports every bag; `on_episode` is told of each bag's new episode as it is added.
pub fn import(
    spec: &ImportSpec,
    on_episode: &mut dyn FnMut(&Path, &EpisodeEntry),
) -> Result<DatasetDir> {
    let topics = TopicMap::load(&spec.map)?;
    let setup = spec.setup(&topics)?;
    let mut ds = dataset::open_or_create(&spec.dataset, &setup)?;
    let mut meta = EpisodeMeta::new(&setup.task, &topics);
    for bag in &spec.bags {
        let demo = dynamac_recorder::import_bag(bag, &topics)?;
        meta.notes = format!("imported from {}", bag.display());
        let e = ds.add_demonstration(&demo, &meta)?;
        on_episode(bag, &e);
    }
    Ok(ds)
}
