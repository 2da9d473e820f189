//! A dataset exported as a LeRobot dataset (format v3.0, lerobot ≥ 0.4), so a lab that
//! records once can train DynaMAC and LeRobot's policies (ACT, Diffusion Policy, pi0) on the
//! same demonstrations. What each feature means is in `docs/lerobot.md`.
//!
//! ```text
//! OUT/meta/info.json                                 version, fps, features, totals, paths
//! OUT/meta/stats.json                                per feature min, max, mean, std, count, q01–q99
//! OUT/meta/tasks.parquet                             task_index by task text
//! OUT/meta/episodes/chunk-000/file-000.parquet       per episode: tasks, length, spans, stats
//! OUT/data/chunk-000/file-000.parquet                one row per frame
//! OUT/videos/<camera key>/chunk-000/file-000.mp4     per camera every episode's frames
//! ```
//!
//! The episodes are resampled at the export's rate by the resampler training uses
//! ([`crate::dataset::open_at`]), so an export holds the same samples a model at that rate is
//! trained on. Everything is written into a temporary folder beside `OUT` and renamed into
//! place at the end: a failed export leaves nothing behind.

mod features;
mod parquet;
pub mod stats;
mod video;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dynamac_core::Control;
use dynamac_recorder::JointTrack;
use serde_json::{Value, json};

pub use features::{ACTION, ENVIRONMENT, JOINTS, STATE, environment_names, state_names};
use stats::{FeatureStats, StatsShape};

use crate::{Error, Result};

/// The format version LeRobot checks (`CODEBASE_VERSION` of lerobot 0.4 and 0.6).
pub const CODEBASE_VERSION: &str = "v3.0";
/// The default frame rate, Hz.
pub const DEFAULT_FPS: u32 = 30;
/// Where a camera's frames go: LeRobot's policies find cameras by this prefix.
pub const CAMERA_PREFIX: &str = "observation.images.";

const DATA_FILE: &str = "data/chunk-000/file-000.parquet";
const EPISODES_FILE: &str = "meta/episodes/chunk-000/file-000.parquet";
const TASKS_FILE: &str = "meta/tasks.parquet";

/// What to export and how.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// Frames per second of the export.
    pub fps: u32,
    /// The task's text (LeRobot conditions language policies on it); default the dataset's
    /// task name.
    pub task_text: Option<String>,
    /// Only these episode files (of `dataset.toml`), in this order; default every episode
    /// that `annotations.toml` does not exclude.
    pub episodes: Option<Vec<String>>,
    /// Whether camera frames become videos (`false`: cameras are left out).
    pub videos: bool,
    /// `robot_type` of `info.json` (LeRobot's policies do not read it).
    pub robot_type: Option<String>,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions {
            fps: DEFAULT_FPS,
            task_text: None,
            episodes: None,
            videos: true,
            robot_type: None,
        }
    }
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSummary {
    /// The export's folder.
    pub out: PathBuf,
    /// The episode files exported, in LeRobot's episode order.
    pub episodes: Vec<String>,
    /// Episodes left out because `annotations.toml` excludes them, with the reason given.
    pub excluded: Vec<(String, String)>,
    /// Frames written.
    pub frames: usize,
    /// Per feature its key and width (cameras as `height × width × 3`).
    pub features: Vec<(String, String)>,
    /// What the export could not carry and why (a camera's frames, joints some episodes
    /// lack).
    pub notes: Vec<String>,
    /// Bytes written.
    pub bytes: u64,
}

fn export_error(path: &Path, problem: impl Into<String>) -> Error {
    Error::Export {
        path: path.to_path_buf(),
        problem: problem.into(),
    }
}

/// Refuses an output that exists and is not an empty folder (nothing is overwritten).
fn check_output(out: &Path) -> Result<()> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                return Err(export_error(
                    out,
                    "is not empty: export into a new or empty folder (nothing was written)",
                ));
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) if out.is_file() => Err(export_error(
            out,
            format!("is a file, not a folder ({e}); nothing was written"),
        )),
        Err(e) => Err(Error::io(out, "reading the output folder", e)),
    }
}

/// Exports the dataset at `dataset` to `out` as a LeRobot v3.0 dataset.
///
/// Refused, with nothing written: a dataset with no episodes (or none left after
/// `annotations.toml`'s exclusions), an episode in `options.episodes` that the dataset does
/// not list or excludes, an output that is not empty, a rate of 0, and cameras without
/// `ffmpeg` (unless `options.videos` is off).
pub fn export(
    dataset: &Path,
    out: &Path,
    options: &ExportOptions,
    control: Control<'_>,
) -> Result<ExportSummary> {
    if options.fps == 0 {
        return Err(Error::Invalid {
            field: "fps",
            problem: "must be at least 1".into(),
        });
    }
    check_output(out)?;
    // The request is checked against dataset.toml before any episode is read.
    let listed: Vec<String> = dynamac_recorder::DatasetDir::open(dataset)?
        .episodes()
        .iter()
        .map(|e| e.file.clone())
        .collect();
    if listed.is_empty() {
        return Err(export_error(
            dataset,
            "has no episodes to export (record or import some first)",
        ));
    }
    for n in options.episodes.iter().flatten() {
        if !listed.contains(n) {
            return Err(export_error(
                dataset,
                format!("has no episode {n} (its episodes: {})", listed.join(", ")),
            ));
        }
    }
    let loaded = crate::dataset::open_at(dataset, Some(f64::from(options.fps)))?;
    let excluded = loaded.excluded();
    let chosen: Vec<usize> = match &options.episodes {
        None => (0..loaded.episodes.len()).collect(),
        Some(names) => names
            .iter()
            .map(|n| {
                if let Some(i) = loaded.episodes.iter().position(|e| e == n) {
                    return Ok(i);
                }
                let why = excluded
                    .iter()
                    .find(|(e, _)| e == n)
                    .map_or("no reason given", |(_, why)| why.as_str());
                Err(export_error(
                    dataset,
                    format!("episode {n} is excluded in annotations.toml ({why})"),
                ))
            })
            .collect::<Result<_>>()?,
    };
    if chosen.is_empty() {
        return Err(export_error(
            dataset,
            "has no episodes left to export: annotations.toml excludes all of them",
        ));
    }
    let cfg = loaded.dir.config();
    let cameras: Vec<String> = if options.videos {
        cfg.topics.camera_names()
    } else {
        Vec::new()
    };
    if !cameras.is_empty() {
        video::check_encoder(out)?;
    }
    let names: Vec<String> = chosen.iter().map(|&i| loaded.episodes[i].clone()).collect();
    let paths: Vec<PathBuf> = names
        .iter()
        .map(|n| loaded.dir.episodes_dir().join(n))
        .collect();
    let total_steps = chosen.len() * (1 + cameras.len()) + 1;
    let mut step = 0;
    let mut tick = |control: &Control<'_>| -> Result<()> {
        step += 1;
        control.report(step, total_steps);
        if control.is_cancelled() {
            Err(Error::Cancelled)
        } else {
            Ok(())
        }
    };

    // Joints, where the map records them: a second read of each file, which keeps payloads.
    let wants_joints = cfg.topics.arms.values().any(|a| a.joint_states.is_some());
    let mut notes = Vec::new();
    let joints: Option<Vec<(f64, BTreeMap<String, JointTrack>)>> = if wants_joints {
        let read = read_joint_states(&paths, &cfg.topics)?;
        let mut all = Vec::with_capacity(chosen.len());
        for (&i, js) in chosen.iter().zip(read) {
            all.push((loaded.raw_spans[i].0, js));
            tick(&control)?;
        }
        Some(all)
    } else {
        for _ in &chosen {
            tick(&control)?;
        }
        None
    };
    let demos: Vec<&dynamac_core::Demonstration> =
        chosen.iter().map(|&i| &loaded.dataset.demos[i]).collect();
    let columns = features::columns(&demos, joints.as_deref(), f64::from(options.fps));
    if let Some(js) = &joints
        && !columns.features.iter().any(|f| f.key == JOINTS)
    {
        let with = js.iter().filter(|(_, j)| !j.is_empty()).count();
        notes.push(if with == 0 {
            "observation.joints left out: the topic map names joint_states topics, but no \
             episode holds a message of them"
                .to_string()
        } else {
            format!(
                "observation.joints left out: {with} of {} episodes hold joint_states, and \
                 only an export where every episode has every arm's same joints carries them",
                js.len()
            )
        });
    }

    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, "creating the folder", e))?;
    let staging = tempfile::Builder::new()
        .prefix(".lerobot-export-")
        .tempdir_in(parent)
        .map_err(|e| Error::io(parent, "creating a temporary folder", e))?;
    let root = staging.path();

    // Cameras: one video per camera over every episode.
    let mut camera_features = Vec::new();
    let mut camera_spans: Vec<Vec<parquet::VideoSpan>> = Vec::new();
    let mut camera_stats: Vec<Vec<FeatureStats>> = Vec::new();
    if !cameras.is_empty() {
        let mut pictures = Vec::with_capacity(chosen.len());
        for (&i, p) in chosen.iter().zip(&paths) {
            pictures.push(crate::review::camera_pictures(p, loaded.raw_spans[i].0)?);
        }
        for cam in &cameras {
            let key = format!("{CAMERA_PREFIX}{cam}");
            let mut per_episode: Vec<Vec<video::Rgb>> = Vec::new();
            for ((pics, name), &n) in pictures.iter().zip(&names).zip(&columns.lengths) {
                let mine: Vec<&dynamac_annotator::pictures::Picture> =
                    pics.iter().filter(|p| &p.camera == cam).collect();
                if mine.is_empty() {
                    per_episode.clear();
                    notes.push(format!(
                        "camera {cam} left out: episode {name} has no frame of it"
                    ));
                    break;
                }
                let rgb: Vec<video::Rgb> = mine
                    .iter()
                    .map(|p| video::to_rgb(p, name))
                    .collect::<Result<_>>()?;
                let times: Vec<f64> = mine.iter().map(|p| p.t).collect();
                let picks = video::frame_choice(&times, n, options.fps);
                per_episode.push(picks.into_iter().map(|k| rgb[k].clone()).collect());
                tick(&control)?;
            }
            let Some(first) = per_episode.first().and_then(|e| e.first()) else {
                continue;
            };
            let (w, h) = (first.width, first.height);
            let file = root.join(format!("videos/{key}/chunk-000/file-000.mp4"));
            video::encode(&file, cam, per_episode.iter().flatten(), w, h, options.fps)?;
            let mut at = 0.0;
            camera_spans.push(
                per_episode
                    .iter()
                    .map(|e| {
                        let from = at;
                        at += e.len() as f64 / f64::from(options.fps);
                        parquet::VideoSpan { from, to: at }
                    })
                    .collect(),
            );
            camera_stats.push(
                per_episode
                    .iter()
                    .map(|e| video::episode_stats(&e.iter().collect::<Vec<_>>()))
                    .collect(),
            );
            camera_features.push((key, w, h));
        }
    }

    // The frames.
    let vectors: Vec<parquet::VectorColumn<'_>> = columns
        .features
        .iter()
        .map(|f| parquet::VectorColumn {
            key: f.key,
            dim: f.names.len(),
            episodes: &f.episodes,
        })
        .collect();
    parquet::write_data(
        &root.join(DATA_FILE),
        &vectors,
        &columns.lengths,
        options.fps,
        0,
    )?;
    let task = options
        .task_text
        .clone()
        .unwrap_or_else(|| loaded.dataset.task.clone());
    let tasks = vec![task];
    parquet::write_tasks(&root.join(TASKS_FILE), &tasks)?;

    // Statistics per episode, then all together.
    let mut rows = Vec::with_capacity(chosen.len());
    let mut first_index = 0usize;
    for (e, &n) in columns.lengths.iter().enumerate() {
        let mut st: Vec<(&str, StatsShape, FeatureStats)> = Vec::new();
        for f in &columns.features {
            let v: Vec<f64> = f.episodes[e].iter().map(|x| f64::from(*x)).collect();
            st.push((
                f.key,
                StatsShape::Float,
                FeatureStats::of(&v, f.names.len(), n as u64),
            ));
        }
        for (k, (key, _, _)) in camera_features.iter().enumerate() {
            st.push((key.as_str(), StatsShape::Image, camera_stats[k][e].clone()));
        }
        let ints = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
        let fps = f64::from(options.fps);
        let ts: Vec<f64> = ints(&|i| f64::from((i as f64 / fps) as f32));
        st.push((
            "timestamp",
            StatsShape::Float,
            FeatureStats::of(&ts, 1, n as u64),
        ));
        for (key, v) in [
            ("frame_index", ints(&|i| i as f64)),
            ("episode_index", ints(&|_| e as f64)),
            ("index", ints(&|i| (first_index + i) as f64)),
            ("task_index", ints(&|_| 0.0)),
        ] {
            st.push((key, StatsShape::Int, FeatureStats::of(&v, 1, n as u64)));
        }
        first_index += n;
        rows.push(parquet::EpisodeRow {
            length: n,
            tasks: &tasks,
            videos: camera_features
                .iter()
                .enumerate()
                .map(|(k, (key, _, _))| (key.as_str(), camera_spans[k][e]))
                .collect(),
            stats: st,
        });
    }
    parquet::write_episodes(&root.join(EPISODES_FILE), &rows)?;
    let mut all_stats = serde_json::Map::new();
    if let Some(first) = rows.first() {
        for (k, (key, shape, _)) in first.stats.iter().enumerate() {
            let parts: Vec<FeatureStats> = rows.iter().map(|r| r.stats[k].2.clone()).collect();
            if let Some(s) = FeatureStats::aggregate(&parts) {
                all_stats.insert((*key).to_string(), s.to_json(*shape));
            }
        }
    }
    write_json(&root.join("meta/stats.json"), &Value::Object(all_stats))?;

    // info.json.
    let mut feats = serde_json::Map::new();
    let mut summary_features = Vec::new();
    for f in &columns.features {
        feats.insert(
            f.key.to_string(),
            json!({"dtype": "float32", "shape": [f.names.len()], "names": f.names}),
        );
        summary_features.push((f.key.to_string(), f.names.len().to_string()));
    }
    for (key, w, h) in &camera_features {
        feats.insert(
            key.clone(),
            json!({
                "dtype": "video",
                "shape": [h, w, 3],
                "names": ["height", "width", "channels"],
                "info": {
                    "video.height": h,
                    "video.width": w,
                    "video.codec": "av1",
                    "video.pix_fmt": "yuv420p",
                    "video.is_depth_map": false,
                    "video.fps": options.fps,
                    "video.channels": 3,
                    "has_audio": false
                }
            }),
        );
        summary_features.push((key.clone(), format!("{h} × {w} × 3")));
    }
    feats.insert(
        "timestamp".into(),
        json!({"dtype": "float32", "shape": [1], "names": null}),
    );
    for k in ["frame_index", "episode_index", "index", "task_index"] {
        feats.insert(
            k.into(),
            json!({"dtype": "int64", "shape": [1], "names": null}),
        );
    }
    let frames: usize = columns.lengths.iter().sum();
    let info = json!({
        "codebase_version": CODEBASE_VERSION,
        "robot_type": options.robot_type,
        "total_episodes": chosen.len(),
        "total_frames": frames,
        "total_tasks": tasks.len(),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": options.fps,
        "splits": {"train": format!("0:{}", chosen.len())},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": if camera_features.is_empty() { Value::Null } else {
            json!("videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4")
        },
        "features": feats,
    });
    write_json(&root.join("meta/info.json"), &info)?;
    tick(&control)?;

    let bytes = folder_bytes(root);
    let staged = staging.keep();
    if out.exists() {
        // An empty folder, checked above: replaced by the finished export.
        std::fs::remove_dir(out).map_err(|e| Error::io(out, "replacing the empty folder", e))?;
    }
    dynamac_core::atomic::rename_durable(&staged, out)
        .map_err(|e| export_error(out, format!("moving the finished export into place: {e}")))?;
    Ok(ExportSummary {
        out: out.to_path_buf(),
        episodes: names,
        excluded,
        frames,
        features: summary_features,
        notes,
        bytes,
    })
}

/// The arms' joints of every episode file, read on every core (a file is scanned whole even
/// though only its joint topics are kept, so one thread leaves the others idle).
fn read_joint_states(
    paths: &[PathBuf],
    topics: &dynamac_recorder::TopicMap,
) -> Result<Vec<BTreeMap<String, JointTrack>>> {
    let threads = std::thread::available_parallelism()
        .map_or(1, usize::from)
        .min(paths.len())
        .max(1);
    let mut done: Vec<(usize, Result<BTreeMap<String, JointTrack>>)> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|w| {
                s.spawn(move || {
                    (w..paths.len())
                        .step_by(threads)
                        .map(|i| {
                            let r = dynamac_recorder::read_joint_states(&paths[i], topics);
                            (i, r.map_err(Error::from))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|h| match h.join() {
                Ok(v) => v,
                Err(p) => std::panic::resume_unwind(p),
            })
            .collect()
    });
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

fn write_json(path: &Path, v: &Value) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "creating the folder", e))?;
    }
    let text = serde_json::to_string_pretty(v).map_err(|e| Error::Serialise {
        path: path.to_path_buf(),
        what: "JSON",
        problem: e.to_string(),
    })?;
    // Inside the staging folder, which is renamed into place whole: a plain write and a
    // sync are enough.
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(path)?;
        std::io::Write::write_all(&mut f, text.as_bytes())?;
        f.sync_all()
    };
    write().map_err(|e| Error::io(path, "writing", e))
}

fn folder_bytes(dir: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .filter_map(|e| e.ok())
        .map(|e| {
            let p = e.path();
            if p.is_dir() {
                folder_bytes(&p)
            } else {
                e.metadata().map_or(0, |m| m.len())
            }
        })
        .sum()
}
