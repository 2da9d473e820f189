//! Demonstrations from rosbag2 MCAP bags recorded by other tools (`ros2 bag record -s mcap`,
//! `rosbags`), interpreted with a caller-supplied [`TopicMap`].
//!
//! Extra topics are ignored and times come from header stamps, as in [`crate::reader`]. A
//! rosbag2 bag is a directory (`metadata.yaml` plus `*.mcap`); a single-file bag is accepted
//! directly. Bags split over several files are refused with a clear error rather than read
//! partially.

use std::path::{Path, PathBuf};

use dynamac_core::Demonstration;

use crate::error::{RecorderError, Result};
use crate::reader::{self, Episode};
use crate::topics::TopicMap;

/// The `.mcap` file of a bag path (a file, or a bag directory holding exactly one).
pub fn bag_file(bag_path: &Path) -> Result<PathBuf> {
    if !bag_path.is_dir() {
        return Ok(bag_path.to_path_buf());
    }
    let entries = std::fs::read_dir(bag_path)
        .map_err(|e| RecorderError::io(bag_path, "listing bag directory", e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    match files.len() {
        1 => Ok(files.remove(0)),
        0 => Err(RecorderError::Config {
            path: bag_path.to_path_buf(),
            problem: "bag directory holds no .mcap file".into(),
        }),
        n => Err(RecorderError::Config {
            path: bag_path.to_path_buf(),
            problem: format!("bag is split over {n} .mcap files; split bags are not supported yet"),
        }),
    }
}

/// Imports a bag as a demonstration, with the full read report.
pub fn import_episode(bag_path: &Path, topics: &TopicMap) -> Result<Episode> {
    topics.validate()?;
    let file = bag_file(bag_path)?;
    let ep = reader::read_episode_with(&file, topics)?;
    if !ep.report.ignored_topics.is_empty() {
        tracing::info!(path = %file.display(), ignored = ?ep.report.ignored_topics, "topics not in the topic map were ignored");
    }
    Ok(ep)
}

/// Imports a bag as a demonstration (times in seconds from its earliest stamp).
pub fn import_bag(bag_path: &Path, topics: &TopicMap) -> Result<Demonstration> {
    import_episode(bag_path, topics).map(|e| e.demo)
}
