//! The dataset folder:
//!
//! ```text
//! dataset.toml        task, arms, frames, topic map, rate, episode list
//! episodes/NNNN.mcap  one rosbag2-layout MCAP per demonstration (NNNN.mcap.partial while recording)
//! annotations.toml    human overrides (owned by the annotator; may be absent)
//! models/             trained model files
//! discarded/          episodes taken out of the dataset (kept, never deleted)
//! ```
//!
//! `dataset.toml` is rewritten atomically (temp file, fsync, rename), so a crash while adding
//! an episode leaves either the old list or the new one, never half a file. A recording whose
//! setup (task, arms, frames, topics, rate) differs from the dataset's is refused before
//! anything is written, with every difference named: mixing setups silently would poison
//! training in ways that are very hard to trace back.

use std::path::{Path, PathBuf};

use dynamac_core::Demonstration;
use serde::{Deserialize, Serialize};

use crate::error::{RecorderError, Result};
use crate::reader::{self, Episode};
use crate::recover::{self, RecoveryReport};
use crate::topics::TopicMap;
use crate::writer::{EpisodeMeta, EpisodeWriter, PARTIAL_SUFFIX};

/// File name of the dataset description.
pub const DATASET_FILE: &str = "dataset.toml";
/// File name of the annotations.
pub const ANNOTATIONS_FILE: &str = "annotations.toml";
/// Format tag in `dataset.toml`.
pub const FORMAT: &str = "dynamac-dataset";
/// Format version in `dataset.toml`.
pub const FORMAT_VERSION: u32 = 1;

/// The recording setup a dataset's episodes share.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetConfig {
    /// Task name.
    pub task: String,
    /// Control rate demonstrations are resampled to, Hz.
    pub rate_hz: f64,
    /// Arm names (the topic map's arms).
    pub arms: Vec<String>,
    /// Frame names (the topic map's objects).
    pub frames: Vec<String>,
    /// The wiring.
    pub topics: TopicMap,
}

impl DatasetConfig {
    /// A config whose arms and frames are those of `topics`.
    pub fn new(task: &str, rate_hz: f64, topics: TopicMap) -> Self {
        Self {
            task: task.to_string(),
            rate_hz,
            arms: topics.arm_names(),
            frames: topics.frame_names(),
            topics,
        }
    }

    /// Checks the rate and that arms/frames agree with the topic map.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(format!("rate_hz must be positive, got {}", self.rate_hz));
        }
        if self.task.trim().is_empty() {
            return Err("task is empty".into());
        }
        self.topics.validate().map_err(|e| e.to_string())?;
        if self.arms != self.topics.arm_names() {
            return Err(format!(
                "arms {:?} but the topic map has arms {:?}",
                self.arms,
                self.topics.arm_names()
            ));
        }
        if self.frames != self.topics.frame_names() {
            return Err(format!(
                "frames {:?} but the topic map has objects {:?}",
                self.frames,
                self.topics.frame_names()
            ));
        }
        Ok(())
    }

    /// Every difference from `other`, human-readable (empty when the setups match).
    pub fn differences(&self, other: &DatasetConfig) -> Vec<String> {
        let mut d = Vec::new();
        if self.task != other.task {
            d.push(format!("task {:?} vs {:?}", self.task, other.task));
        }
        if self.rate_hz != other.rate_hz {
            d.push(format!("rate {} Hz vs {} Hz", self.rate_hz, other.rate_hz));
        }
        if self.arms != other.arms {
            d.push(format!("arms {:?} vs {:?}", self.arms, other.arms));
        }
        if self.frames != other.frames {
            d.push(format!("frames {:?} vs {:?}", self.frames, other.frames));
        }
        d.extend(self.topics.differences(&other.topics));
        d
    }
}

/// One episode in `dataset.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeEntry {
    /// File name inside `episodes/`.
    pub file: String,
    /// Who demonstrated.
    #[serde(default)]
    pub operator: String,
    /// Free text.
    #[serde(default)]
    pub notes: String,
    /// Wall-clock start, ns since the Unix epoch.
    pub start_wall_time_ns: i64,
    /// Length of the demonstration (common span of all tracks), seconds.
    pub duration_s: f64,
    /// Messages in the file.
    pub messages: u64,
    /// Whether the file was recovered from a crash.
    #[serde(default)]
    pub recovered: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct DatasetFile {
    format: String,
    version: u32,
    task: String,
    rate_hz: f64,
    arms: Vec<String>,
    frames: Vec<String>,
    topics: TopicMap,
    #[serde(default)]
    episodes: Vec<EpisodeEntry>,
}

impl DatasetFile {
    fn config(&self) -> DatasetConfig {
        DatasetConfig {
            task: self.task.clone(),
            rate_hz: self.rate_hz,
            arms: self.arms.clone(),
            frames: self.frames.clone(),
            topics: self.topics.clone(),
        }
    }
}

/// Folder of resampled copies of the episodes, beside `episodes/`: opening a dataset reads
/// them instead of decoding every full-rate message again. Each is valid while its episode
/// file has the size and modification time it was made from; deleting the folder is safe.
pub const CACHE_DIR: &str = "cache";
/// Version of the cache files; a change of the reader or of resampling bumps it.
const CACHE_VERSION: u32 = 1;

/// What a cached copy was made from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct CacheKey {
    version: u32,
    len: u64,
    mtime_ns: u128,
    rate_hz: f64,
}

impl CacheKey {
    fn of(path: &Path, rate_hz: f64) -> Option<Self> {
        let m = std::fs::metadata(path).ok()?;
        let mtime_ns = m
            .modified()
            .ok()?
            .duration_since(std::time::UNIX_EPOCH)
            .ok()?
            .as_nanos();
        Some(Self {
            version: CACHE_VERSION,
            len: m.len(),
            mtime_ns,
            rate_hz,
        })
    }
}

#[derive(Serialize, Deserialize)]
struct CacheFile {
    key: CacheKey,
    raw_span: (f64, f64),
    demo: RawDemo,
}

/// A track as plain numbers: `[x, y, z, w, i, j, k]` per pose, read back with the
/// quaternion as stored (no renormalisation), so a cached demo is bit-identical to the one
/// it was made from.
#[derive(Serialize, Deserialize)]
struct RawTrack {
    t: Vec<f64>,
    poses: Vec<[f64; 7]>,
}

#[derive(Serialize, Deserialize)]
struct RawDemo {
    arms: std::collections::BTreeMap<String, (RawTrack, dynamac_core::ScalarTrack)>,
    frames: std::collections::BTreeMap<String, RawTrack>,
    ground_truth: Option<dynamac_core::GroundTruth>,
}

impl RawTrack {
    fn of(track: &dynamac_core::PoseTrack) -> Self {
        Self {
            t: track.t.clone(),
            poses: track
                .poses
                .iter()
                .map(|p| {
                    let v = p.translation.vector;
                    let q = p.rotation.quaternion();
                    [v.x, v.y, v.z, q.w, q.i, q.j, q.k]
                })
                .collect(),
        }
    }

    fn track(self) -> dynamac_core::PoseTrack {
        use nalgebra::{Quaternion, Translation3, UnitQuaternion};
        dynamac_core::PoseTrack {
            t: self.t,
            poses: self
                .poses
                .into_iter()
                .map(|[x, y, z, w, i, j, k]| {
                    dynamac_core::Pose::from_parts(
                        Translation3::new(x, y, z),
                        UnitQuaternion::new_unchecked(Quaternion::new(w, i, j, k)),
                    )
                })
                .collect(),
        }
    }
}

impl RawDemo {
    fn of(d: &Demonstration) -> Self {
        Self {
            arms: d
                .arms
                .iter()
                .map(|(n, a)| (n.clone(), (RawTrack::of(&a.ee), a.gripper.clone())))
                .collect(),
            frames: d
                .frames
                .iter()
                .map(|(n, f)| (n.clone(), RawTrack::of(f)))
                .collect(),
            ground_truth: d.ground_truth.clone(),
        }
    }

    fn demo(self) -> Demonstration {
        Demonstration {
            arms: self
                .arms
                .into_iter()
                .map(|(n, (ee, gripper))| {
                    (
                        n,
                        dynamac_core::ArmTrack {
                            ee: ee.track(),
                            gripper,
                        },
                    )
                })
                .collect(),
            frames: self
                .frames
                .into_iter()
                .map(|(n, f)| (n, f.track()))
                .collect(),
            ground_truth: self.ground_truth,
        }
    }
}

/// The cached copy (its demo and raw span) when it was made from this very file; anything
/// else (absent, stale, unreadable, invalid) is a miss.
fn read_cache(path: &Path, key: &CacheKey) -> Option<(Demonstration, (f64, f64))> {
    let bytes = std::fs::read(path).ok()?;
    let c: CacheFile = serde_json::from_slice(&bytes).ok()?;
    if c.key != *key {
        return None;
    }
    let demo = c.demo.demo();
    demo.validate().is_ok().then_some((demo, c.raw_span))
}

/// Writes a cached copy through [`dynamac_core::write_atomic`] (a half-written copy after a
/// power cut would be read as the episode); a failure only costs the next open time.
fn write_cache(path: &Path, key: CacheKey, raw_span: (f64, f64), demo: &Demonstration) {
    let write = || -> std::io::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let file = CacheFile {
            key,
            raw_span,
            demo: RawDemo::of(demo),
        };
        let text = serde_json::to_vec(&file).map_err(std::io::Error::other)?;
        Ok(dynamac_core::write_atomic(path, &text)?)
    };
    if let Err(e) = write() {
        tracing::warn!(path = %path.display(), "could not cache the resampled episode: {e}");
    }
}

/// An episode read for training: resampled, with the span its full-rate tracks covered.
#[derive(Debug, Clone, PartialEq)]
pub struct ResampledEpisode {
    /// The file.
    pub path: PathBuf,
    /// The demonstration on a grid starting at 0 s.
    pub demo: Demonstration,
    /// `common_span()` of the full-rate demonstration (its first sample is the resampled 0 s).
    pub raw_span: (f64, f64),
}

/// An open dataset folder.
#[derive(Debug)]
pub struct DatasetDir {
    root: PathBuf,
    file: DatasetFile,
}

fn mkdir(p: &Path) -> Result<()> {
    std::fs::create_dir_all(p).map_err(|e| RecorderError::io(p, "creating directory", e))
}

/// `NNNN` of `NNNN.mcap` / `NNNN.mcap.partial` / `NNNN.recovered.mcap`.
fn episode_index(name: &str) -> Option<u32> {
    let digits: String = name.chars().take_while(|c| c.is_ascii_digit()).collect();
    if digits.is_empty() || !name[digits.len()..].starts_with('.') {
        return None;
    }
    digits.parse().ok()
}

impl DatasetDir {
    /// Creates the folder layout and `dataset.toml`; refuses if a dataset is already there.
    pub fn create(dir: &Path, config: &DatasetConfig) -> Result<Self> {
        config.validate().map_err(|problem| RecorderError::Config {
            path: dir.join(DATASET_FILE),
            problem,
        })?;
        let toml_path = dir.join(DATASET_FILE);
        if toml_path.exists() {
            return Err(RecorderError::Config {
                path: toml_path,
                problem: "a dataset already exists here".into(),
            });
        }
        for sub in ["episodes", "models", "discarded"] {
            mkdir(&dir.join(sub))?;
        }
        let file = DatasetFile {
            format: FORMAT.into(),
            version: FORMAT_VERSION,
            task: config.task.clone(),
            rate_hz: config.rate_hz,
            arms: config.arms.clone(),
            frames: config.frames.clone(),
            topics: config.topics.clone(),
            episodes: Vec::new(),
        };
        let ds = Self {
            root: dir.to_path_buf(),
            file,
        };
        ds.save()?;
        tracing::info!(path = %dir.display(), task = %config.task, "dataset created");
        Ok(ds)
    }

    /// Opens an existing dataset; creates missing subfolders.
    pub fn open(dir: &Path) -> Result<Self> {
        let path = dir.join(DATASET_FILE);
        let text =
            std::fs::read_to_string(&path).map_err(|e| RecorderError::io(&path, "reading", e))?;
        let file: DatasetFile = toml::from_str(&text).map_err(|e| RecorderError::Config {
            path: path.clone(),
            problem: e.to_string(),
        })?;
        if file.format != FORMAT || file.version != FORMAT_VERSION {
            return Err(RecorderError::Config {
                path,
                problem: format!(
                    "format {:?} version {}, this recorder reads {FORMAT:?} version {FORMAT_VERSION}",
                    file.format, file.version
                ),
            });
        }
        file.config()
            .validate()
            .map_err(|problem| RecorderError::Config {
                path: path.clone(),
                problem,
            })?;
        for sub in ["episodes", "models", "discarded"] {
            mkdir(&dir.join(sub))?;
        }
        Ok(Self {
            root: dir.to_path_buf(),
            file,
        })
    }

    /// Writes `dataset.toml` through [`dynamac_core::write_atomic`]: the episode list is
    /// what makes the episodes a dataset.
    fn save(&self) -> Result<()> {
        let path = self.root.join(DATASET_FILE);
        let text = toml::to_string(&self.file).map_err(|e| RecorderError::Config {
            path: path.clone(),
            problem: format!("cannot serialise: {e}"),
        })?;
        dynamac_core::write_atomic(&path, text.as_bytes())
            .map_err(|e| RecorderError::io(&path, "replacing", e.into()))
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The shared setup.
    pub fn config(&self) -> DatasetConfig {
        self.file.config()
    }

    /// The episodes in `dataset.toml`, in recording order.
    pub fn episodes(&self) -> &[EpisodeEntry] {
        &self.file.episodes
    }

    /// `episodes/`.
    pub fn episodes_dir(&self) -> PathBuf {
        self.root.join("episodes")
    }

    /// `models/`.
    pub fn models_dir(&self) -> PathBuf {
        self.root.join("models")
    }

    /// `discarded/`.
    pub fn discarded_dir(&self) -> PathBuf {
        self.root.join("discarded")
    }

    /// `annotations.toml` (may not exist).
    pub fn annotations_path(&self) -> PathBuf {
        self.root.join(ANNOTATIONS_FILE)
    }

    /// The annotations as a TOML table, `None` when the file is absent. The annotator owns
    /// their schema; the recorder only carries them.
    pub fn annotations(&self) -> Result<Option<toml::Table>> {
        let p = self.annotations_path();
        match std::fs::read_to_string(&p) {
            Ok(t) => toml::from_str(&t)
                .map(Some)
                .map_err(|e| RecorderError::Config {
                    path: p,
                    problem: e.to_string(),
                }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(RecorderError::io(p, "reading", e)),
        }
    }

    fn used_indices(&self) -> Vec<u32> {
        let mut out: Vec<u32> = self
            .file
            .episodes
            .iter()
            .filter_map(|e| episode_index(&e.file))
            .collect();
        for dir in [self.episodes_dir(), self.discarded_dir()] {
            if let Ok(rd) = std::fs::read_dir(&dir) {
                out.extend(
                    rd.filter_map(|e| e.ok())
                        .filter_map(|e| episode_index(&e.file_name().to_string_lossy())),
                );
            }
        }
        out
    }

    /// `episodes/NNNN.mcap` with NNNN one past every index in use (listed, on disk, partial or
    /// discarded), so a number is never reused.
    pub fn next_episode_path(&self) -> PathBuf {
        let next = self.used_indices().into_iter().max().map_or(0, |m| m + 1);
        self.episodes_dir().join(format!("{next:04}.mcap"))
    }

    /// Refuses a setup that differs from the dataset's, naming every difference.
    pub fn check_setup(&self, setup: &DatasetConfig) -> Result<()> {
        let d = self.config().differences(setup);
        if d.is_empty() {
            Ok(())
        } else {
            Err(RecorderError::SetupMismatch {
                path: self.root.join(DATASET_FILE),
                differences: d.join("; "),
            })
        }
    }

    /// Checks the setup and starts the next episode's writer. The topic map written into the
    /// episode is the dataset's.
    pub fn start_episode(
        &self,
        setup: &DatasetConfig,
        meta: &EpisodeMeta,
    ) -> Result<EpisodeWriter> {
        self.start_episode_with_bases(setup, meta, &setup.topics.bases)
    }

    /// [`DatasetDir::start_episode`] with the arms' bases this episode is recorded with
    /// (resolved from the lab's calibration when it starts): the episode's topic map is the
    /// dataset's with these bases, so the episode reads as world poses on its own.
    pub fn start_episode_with_bases(
        &self,
        setup: &DatasetConfig,
        meta: &EpisodeMeta,
        bases: &std::collections::BTreeMap<String, crate::calibration::BasePose>,
    ) -> Result<EpisodeWriter> {
        self.check_setup(setup)?;
        let mut meta = meta.clone();
        meta.task = self.file.task.clone();
        meta.arms = self.file.arms.clone();
        meta.frames = self.file.frames.clone();
        let mut topics = self.file.topics.clone();
        topics.bases = bases.clone();
        EpisodeWriter::create(&self.next_episode_path(), &meta, &topics)
    }

    /// Writes a demonstration (from a simulator, or converted) as the next episode with the
    /// dataset's topic map and adds it; `meta`'s task, arms and frames are the dataset's.
    pub fn add_demonstration(
        &mut self,
        demo: &Demonstration,
        meta: &EpisodeMeta,
    ) -> Result<EpisodeEntry> {
        let mut meta = meta.clone();
        meta.task = self.file.task.clone();
        meta.arms = self.file.arms.clone();
        meta.frames = self.file.frames.clone();
        let written = crate::writer::write_demonstration(
            &self.next_episode_path(),
            demo,
            &self.file.topics,
            &meta,
        )?;
        self.add_episode(&written)
    }

    /// Adds a finished episode file. A file outside `episodes/` is copied in under the next
    /// number. The file is read (so a broken one is refused now, not at training time) and its
    /// embedded setup must match the dataset's.
    pub fn add_episode(&mut self, path: &Path) -> Result<EpisodeEntry> {
        let ep = reader::read_episode(path)?;
        let d = self.episode_differences(&ep);
        if !d.is_empty() {
            return Err(RecorderError::SetupMismatch {
                path: path.to_path_buf(),
                differences: d.join("; "),
            });
        }
        let inside = path.parent().and_then(|p| p.canonicalize().ok())
            == self.episodes_dir().canonicalize().ok();
        let file_name = path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let target = if inside
            && episode_index(&file_name).is_some()
            && !file_name.ends_with(PARTIAL_SUFFIX)
        {
            path.to_path_buf()
        } else {
            let t = self.next_episode_path();
            std::fs::copy(path, &t)
                .map_err(|e| RecorderError::io(&t, "copying episode into the dataset", e))?;
            t
        };
        let file = target
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        if self.file.episodes.iter().any(|e| e.file == file) {
            return Err(RecorderError::Config {
                path: self.root.join(DATASET_FILE),
                problem: format!("episode {file} is already listed"),
            });
        }
        let (lo, hi) = ep.demo.common_span();
        let meta = ep.meta.clone();
        let entry = EpisodeEntry {
            file,
            operator: meta
                .as_ref()
                .map(|m| m.operator.clone())
                .unwrap_or_default(),
            notes: meta.as_ref().map(|m| m.notes.clone()).unwrap_or_default(),
            start_wall_time_ns: meta.as_ref().map_or(0, |m| m.start_wall_time_ns),
            duration_s: (hi - lo).max(0.0),
            messages: ep.report.messages_total as u64,
            recovered: !ep.report.complete || ep.status.as_deref() == Some("recovered"),
        };
        self.file.episodes.push(entry.clone());
        self.save()?;
        tracing::info!(path = %target.display(), "episode added to dataset");
        // The episode was just read in full: keep its resampled copy, so the first open of
        // the dataset is as fast as the later ones.
        let rate = self.file.rate_hz;
        if let (Some(key), Ok(demo)) = (CacheKey::of(&target, rate), ep.demo.resample(rate)) {
            write_cache(&self.cache_path(&entry.file, rate), key, (lo, hi), &demo);
        }
        Ok(entry)
    }

    fn episode_differences(&self, ep: &Episode) -> Vec<String> {
        let mut d = self.file.topics.differences(&ep.topics);
        if let Some(m) = &ep.meta {
            if m.task != self.file.task {
                d.push(format!("task {:?} vs {:?}", self.file.task, m.task));
            }
            if m.arms != self.file.arms {
                d.push(format!("arms {:?} vs {:?}", self.file.arms, m.arms));
            }
            if m.frames != self.file.frames {
                d.push(format!("frames {:?} vs {:?}", self.file.frames, m.frames));
            }
        }
        d
    }

    /// Moves an episode to `discarded/` and removes it from the list.
    pub fn discard_episode(&mut self, file: &str) -> Result<()> {
        let idx = self
            .file
            .episodes
            .iter()
            .position(|e| e.file == file)
            .ok_or_else(|| RecorderError::Config {
                path: self.root.join(DATASET_FILE),
                problem: format!("no episode {file} in the dataset"),
            })?;
        let from = self.episodes_dir().join(file);
        let to = self.discarded_dir().join(file);
        std::fs::rename(&from, &to)
            .map_err(|e| RecorderError::io(&from, "moving to discarded/", e))?;
        self.file.episodes.remove(idx);
        self.save()
    }

    /// Brings an episode back from `discarded/` (undoing [`DatasetDir::discard_episode`]):
    /// under its old name when that is free, else under the next number.
    pub fn restore_episode(&mut self, file: &str) -> Result<EpisodeEntry> {
        let from = self.discarded_dir().join(file);
        let back = self.episodes_dir().join(file);
        let to = if back.exists() || episode_index(file).is_none() {
            self.next_episode_path()
        } else {
            back
        };
        std::fs::rename(&from, &to)
            .map_err(|e| RecorderError::io(&from, "moving back from discarded/", e))?;
        match self.add_episode(&to) {
            Ok(entry) => Ok(entry),
            Err(e) => {
                // Leave the file where it was rather than half-restored.
                let _ = std::fs::rename(&to, &from);
                Err(e)
            }
        }
    }

    /// Recovers every `episodes/*.mcap.partial` left by a crash, adds the result to the
    /// dataset and moves the partial file to `discarded/`.
    pub fn recover_partials(&mut self) -> Result<Vec<RecoveryReport>> {
        let dir = self.episodes_dir();
        let rd = std::fs::read_dir(&dir).map_err(|e| RecorderError::io(&dir, "listing", e))?;
        let mut partials: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.to_string_lossy().ends_with(PARTIAL_SUFFIX))
            .collect();
        partials.sort();
        let mut out = Vec::new();
        for p in partials {
            let report = recover::recover(&p)?;
            let name = p.file_name().map(|s| s.to_os_string()).unwrap_or_default();
            let to = self.discarded_dir().join(name);
            std::fs::rename(&p, &to)
                .map_err(|e| RecorderError::io(&p, "moving to discarded/", e))?;
            self.add_episode(&report.output)?;
            out.push(report);
        }
        Ok(out)
    }

    /// Every listed episode resampled at `rate_hz`, in list order, decoded in parallel (the
    /// first error in list order is returned). A
    /// full-rate episode is held only while it is resampled, so memory follows the resampled
    /// size and not the recording rate (a 90 s episode at 1 kHz is 40 MB decoded, 0.3 MB at
    /// 20 Hz).
    pub fn load_resampled(&self, rate_hz: f64) -> Result<Vec<ResampledEpisode>> {
        let n = self.file.episodes.len();
        let threads = std::thread::available_parallelism()
            .map_or(1, usize::from)
            .min(n.max(1));
        let next = std::sync::atomic::AtomicUsize::new(0);
        let work = || {
            let mut done = Vec::new();
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(e) = self.file.episodes.get(i) else {
                    return done;
                };
                let r = self.load_resampled_one(&e.file, rate_hz);
                if r.is_err() {
                    // The first error is the answer; the others need not decode theirs.
                    next.store(n, std::sync::atomic::Ordering::Relaxed);
                }
                done.push((i, r));
            }
        };
        // The calling thread decodes too, not only helpers: the ~100 MB an episode's decode
        // frees stays in the allocator arena of the thread that freed it, and what the caller
        // does next (training, the studio's review) reuses it there instead of growing the
        // process (a lab-scale first open peaked at 301 MB with pool threads only, 227 MB so;
        // docs/perf.md).
        let mut all = std::thread::scope(|s| {
            let helpers: Vec<_> = (1..threads).map(|_| s.spawn(work)).collect();
            let mut all = work();
            for h in helpers {
                match h.join() {
                    Ok(d) => all.extend(d),
                    Err(p) => std::panic::resume_unwind(p),
                }
            }
            all
        });
        all.sort_by_key(|(i, _)| *i);
        // An episode after a failed one may be missing; the failure comes first in order.
        all.into_iter().map(|(_, r)| r).collect()
    }

    /// One episode resampled at `rate_hz`, from its cached copy when that is current.
    fn load_resampled_one(&self, file: &str, rate_hz: f64) -> Result<ResampledEpisode> {
        let path = self.episodes_dir().join(file);
        let cache = self.cache_path(file, rate_hz);
        let key = CacheKey::of(&path, rate_hz);
        if let Some((demo, raw_span)) = key.as_ref().and_then(|k| read_cache(&cache, k)) {
            return Ok(ResampledEpisode {
                path,
                demo,
                raw_span,
            });
        }
        let ep = reader::read_episode(&path)?;
        let raw_span = ep.demo.common_span();
        let demo = ep
            .demo
            .resample(rate_hz)
            .map_err(|err| RecorderError::Config {
                path: path.clone(),
                problem: format!("resampling at {rate_hz} Hz: {err}"),
            })?;
        if let Some(k) = key {
            write_cache(&cache, k, raw_span, &demo);
        }
        Ok(ResampledEpisode {
            path,
            demo,
            raw_span,
        })
    }

    /// Where the resampled copy of episode `file` at `rate_hz` is kept.
    pub fn cache_path(&self, file: &str, rate_hz: f64) -> PathBuf {
        self.root
            .join(CACHE_DIR)
            .join(format!("{file}.{rate_hz}hz.json"))
    }

    /// Every listed episode as a demonstration, in list order.
    pub fn load_demonstrations(&self) -> Result<Vec<(PathBuf, Demonstration)>> {
        self.file
            .episodes
            .iter()
            .map(|e| {
                let p = self.episodes_dir().join(&e.file);
                reader::read_episode(&p).map(|ep| (p, ep.demo))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::episode_index;

    #[test]
    fn episode_indices_parse_from_all_file_forms() {
        assert_eq!(episode_index("0007.mcap"), Some(7));
        assert_eq!(episode_index("0012.mcap.partial"), Some(12));
        assert_eq!(episode_index("0003.recovered.mcap"), Some(3));
        assert_eq!(episode_index("notes.txt"), None);
        assert_eq!(episode_index("12abc"), None);
    }
}
