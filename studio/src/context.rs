//! What the screens share, and all they see of each other: how the studio was started, the
//! open dataset (and one being opened), the status log, the training settings that the Review
//! screen sets and the Train screen trains with, the model trained this session, and the
//! recording set-up that Record and Teleoperate share (`recording`). Everything else a screen
//! shows is its own state, in `screens/`.

use std::path::{Path, PathBuf};

use dynamac_trainer::{Model, TrainConfig, TrainReport};
use dynamac_workflows::dataset::{self, Loaded};

use crate::app::{StudioOptions, Tab};
use crate::jobs::Job;
use crate::recording::Recording;

/// One line of the status log.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// Whether it reports a failure.
    pub error: bool,
    /// The text (errors name the file and the problem).
    pub text: String,
}

/// The open dataset.
#[derive(Debug)]
pub struct OpenDataset {
    /// Its folder.
    pub path: PathBuf,
    /// Its episodes, annotations and demos.
    pub loaded: Loaded,
}

/// A dataset being opened off the UI thread.
#[derive(Debug)]
pub struct Opening {
    /// Its folder.
    pub path: PathBuf,
    /// The reading.
    pub job: Job<Result<Loaded, String>>,
}

/// A finished training: the Train screen shows it, Export & evaluate saves and runs it.
#[derive(Debug)]
pub struct Trained {
    /// The model.
    pub model: Model,
    /// Its report.
    pub report: TrainReport,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Differences to the model before it (this session's or the saved file).
    pub changes: Option<Vec<String>>,
}

/// The training settings of the Review screen's sliders. Train trains with them, so the
/// model is the one reviewed.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// τ_M, the link threshold on `M_t` (m / rad).
    pub tau_m: f64,
    /// τ_ω, the selection threshold on relative precision.
    pub tau_omega: f64,
    /// Also split skills at end-effector speed minima.
    pub speed_minima: bool,
    /// Shortest skill, seconds.
    pub min_skill_duration: f64,
}

impl Default for Settings {
    fn default() -> Self {
        let d = TrainConfig::default();
        Self {
            tau_m: d.links.tau_m,
            tau_omega: d.tau_omega,
            speed_minima: d.segmentation.speed_minima,
            min_skill_duration: d.segmentation.min_skill_duration,
        }
    }
}

impl Settings {
    /// The training configuration for a dataset at `rate_hz`.
    pub fn config_for(&self, rate_hz: f64) -> TrainConfig {
        let mut cfg = TrainConfig {
            rate_hz,
            ..TrainConfig::default()
        };
        cfg.links.tau_m = self.tau_m;
        cfg.tau_omega = self.tau_omega;
        cfg.segmentation.speed_minima = self.speed_minima;
        cfg.segmentation.min_skill_duration = self.min_skill_duration;
        cfg
    }

    /// The settings that differ from the defaults, as lines of a `--config` TOML.
    pub fn changed(&self) -> Vec<String> {
        let d = Self::default();
        let mut changed = Vec::new();
        if self.tau_m != d.tau_m {
            changed.push(format!("links.tau_m = {}", self.tau_m));
        }
        if self.tau_omega != d.tau_omega {
            changed.push(format!("tau_omega = {}", self.tau_omega));
        }
        if self.speed_minima != d.speed_minima {
            changed.push(format!("segmentation.speed_minima = {}", self.speed_minima));
        }
        if self.min_skill_duration != d.min_skill_duration {
            changed.push(format!(
                "segmentation.min_skill_duration = {}",
                self.min_skill_duration
            ));
        }
        changed
    }
}

/// What every screen is given.
#[derive(Debug)]
pub struct StudioContext {
    /// How the studio was started.
    pub options: StudioOptions,
    /// Recently opened datasets, newest first.
    pub recent: Vec<PathBuf>,
    /// The open dataset.
    pub open: Option<OpenDataset>,
    /// A dataset being opened.
    pub opening: Option<Opening>,
    /// Status log, oldest first.
    pub messages: Vec<Message>,
    /// The Review screen's training settings.
    pub settings: Settings,
    /// The model trained in this session on the open dataset.
    pub trained: Option<Trained>,
    /// What Record and Teleoperate share: the sim robot, where episodes go, what was saved.
    pub recording: Recording,
    /// A screen to show from the next frame on (a screen's "… →" button).
    pub goto: Option<Tab>,
    /// The window's context, for background jobs to wake it.
    pub egui: egui::Context,
}

impl StudioContext {
    /// A context in `egui`, with the recent list read from `options.recent_file`.
    pub fn new(egui: &egui::Context, options: StudioOptions) -> Self {
        let recent = options
            .recent_file
            .as_deref()
            .map(crate::recent::load)
            .unwrap_or_default();
        Self {
            options,
            recent,
            open: None,
            opening: None,
            messages: Vec::new(),
            settings: Settings::default(),
            trained: None,
            recording: Recording::default(),
            goto: None,
            egui: egui.clone(),
        }
    }

    /// Adds a status line.
    pub fn info(&mut self, text: impl Into<String>) {
        let text = text.into();
        tracing::info!("{text}");
        self.messages.push(Message { error: false, text });
    }

    /// Adds an error line.
    pub fn error(&mut self, text: impl Into<String>) {
        let text = text.into();
        tracing::warn!("{text}");
        self.messages.push(Message { error: true, text });
    }

    /// A closure that wakes the window, for a job to call when it is done.
    pub fn repaint(&self) -> impl Fn() + Send + 'static {
        let ctx = self.egui.clone();
        move || ctx.request_repaint()
    }

    /// Starts opening the dataset at `path` off the UI thread.
    pub fn open_dataset(&mut self, path: &Path) {
        let p = path.to_path_buf();
        self.opening = Some(Opening {
            path: path.to_path_buf(),
            job: Job::spawn("opening", self.repaint(), move |_| {
                dataset::open(&p).map_err(|e| e.to_string())
            }),
        });
    }

    /// Opens the open dataset again (its files changed).
    pub fn reopen(&mut self) {
        if let Some(p) = self.open.as_ref().map(|o| o.path.clone()) {
            self.open_dataset(&p);
        }
    }

    /// Takes the dataset being opened once it is read. `Some(same)` when one was opened
    /// (`same`: the dataset that was open, read again), so the screens can forget what
    /// belonged to another dataset; the settings and this session's model are forgotten
    /// here.
    pub fn poll_opening(&mut self) -> Option<bool> {
        let opening = self.opening.as_mut()?;
        let result = opening.job.poll()?;
        let took = opening.job.elapsed_s();
        let path = opening.path.clone();
        self.opening = None;
        match result {
            Ok(loaded) => {
                self.info(format!(
                    "opened {} in {took:.1} s ({} episodes, {} trained on)",
                    path.display(),
                    loaded.dir.episodes().len(),
                    loaded.dataset.demos.len()
                ));
                let same = self.open.as_ref().is_some_and(|o| o.path == path);
                self.open = Some(OpenDataset {
                    path: path.clone(),
                    loaded,
                });
                if !same {
                    self.settings = Settings::default();
                    self.trained = None;
                }
                self.recent.retain(|r| r != &path);
                self.recent.insert(0, path);
                self.recent.truncate(10);
                if let Some(f) = self.options.recent_file.clone()
                    && let Err(e) = crate::recent::save(&f, &self.recent)
                {
                    self.error(e);
                }
                Some(same)
            }
            Err(e) => {
                self.error(format!("could not open {}: {e}", path.display()));
                None
            }
        }
    }

    /// Whether a dataset is being opened.
    pub fn busy(&self) -> bool {
        self.opening.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_name_only_what_differs_from_the_defaults() {
        let mut s = Settings::default();
        assert!(s.changed().is_empty());
        s.tau_omega = 0.0;
        assert_eq!(s.changed(), vec!["tau_omega = 0".to_string()]);
        let cfg = s.config_for(50.0);
        assert_eq!(cfg.tau_omega, 0.0);
        assert_eq!(cfg.rate_hz, 50.0);
        assert_eq!(cfg.links.tau_m, TrainConfig::default().links.tau_m);
    }
}
