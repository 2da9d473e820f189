//! The Export & evaluate screen's LeRobot export: the dataset as a LeRobot v3.0 dataset,
//! off the UI thread, through the same `dynamac_workflows::lerobot::export` as `dynamac
//! export lerobot`, with the command line that does it headless.

use std::path::{Path, PathBuf};

use dynamac_workflows::lerobot::{self, ExportOptions, ExportSummary};

use crate::context::StudioContext;
use crate::jobs::{Job, progress_ui};

/// State of the LeRobot export.
#[derive(Debug)]
pub struct LerobotExport {
    /// Output folder (new or empty); empty means `<dataset>-lerobot` beside the dataset.
    pub out: String,
    /// Frames per second.
    pub fps: u32,
    /// The task's text (empty: the dataset's task name).
    pub task_text: String,
    /// Whether cameras become videos.
    pub videos: bool,
    /// The export running.
    pub job: Option<Job<Result<ExportSummary, String>>>,
    /// The last export's summary.
    pub last: Option<ExportSummary>,
}

impl Default for LerobotExport {
    fn default() -> Self {
        Self {
            out: String::new(),
            fps: lerobot::DEFAULT_FPS,
            task_text: String::new(),
            videos: true,
            job: None,
            last: None,
        }
    }
}

/// Where an export of `dataset` goes when no folder is given: `<dataset>-lerobot` beside it.
pub fn default_out(dataset: &Path) -> PathBuf {
    let name = dataset
        .file_name()
        .map_or_else(|| "dataset".into(), |n| n.to_string_lossy().into_owned());
    dataset.with_file_name(format!("{name}-lerobot"))
}

impl LerobotExport {
    fn out_for(&self, dataset: &Path) -> PathBuf {
        if self.out.trim().is_empty() {
            default_out(dataset)
        } else {
            PathBuf::from(self.out.trim())
        }
    }

    fn options(&self) -> ExportOptions {
        ExportOptions {
            fps: self.fps,
            task_text: Some(self.task_text.trim().to_string()).filter(|t| !t.is_empty()),
            videos: self.videos,
            ..ExportOptions::default()
        }
    }

    /// Starts the export of the open dataset.
    pub fn start(&mut self, ctx: &mut StudioContext) {
        let Some(o) = &ctx.open else {
            ctx.error("open a dataset first (Datasets, F2)");
            return;
        };
        let dataset = o.path.clone();
        let out = self.out_for(&dataset);
        let options = self.options();
        self.job = Some(Job::spawn(
            "exporting to LeRobot",
            ctx.repaint(),
            move |control| {
                lerobot::export(&dataset, &out, &options, control).map_err(|e| e.to_string())
            },
        ));
    }

    /// Takes a finished export's result.
    pub fn poll(&mut self, ctx: &mut StudioContext) {
        let Some(job) = self.job.as_mut() else {
            return;
        };
        let Some(r) = job.poll() else { return };
        let secs = job.elapsed_s();
        self.job = None;
        match r {
            Ok(s) => {
                ctx.info(format!(
                    "exported {} episodes, {} frames to {} in {secs:.1} s",
                    s.episodes.len(),
                    s.frames,
                    s.out.display()
                ));
                for n in &s.notes {
                    ctx.info(format!("LeRobot export: {n}"));
                }
                self.last = Some(s);
            }
            Err(e) => ctx.error(format!("LeRobot export: {e}")),
        }
    }

    /// The export's controls, its result, and the command line.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let Some(dataset) = ctx.open.as_ref().map(|o| o.path.clone()) else {
            ui.weak("Open a dataset to export it (Datasets, F2).");
            return;
        };
        let out = self.out_for(&dataset);
        ui.horizontal(|ui| {
            ui.label("LeRobot dataset to");
            ui.add(
                egui::TextEdit::singleline(&mut self.out)
                    .hint_text(out.display().to_string())
                    .desired_width(360.0),
            )
            .on_hover_text("A new or empty folder");
            ui.add(
                egui::DragValue::new(&mut self.fps)
                    .range(1..=1000)
                    .suffix(" Hz"),
            )
            .on_hover_text("Frames per second; episodes are resampled as for training");
        });
        ui.horizontal(|ui| {
            ui.label("Task text");
            ui.add(
                egui::TextEdit::singleline(&mut self.task_text)
                    .hint_text("the dataset's task name")
                    .desired_width(300.0),
            );
            ui.checkbox(&mut self.videos, "cameras as videos (ffmpeg)");
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(self.job.is_none(), egui::Button::new("Export to LeRobot"))
                .on_hover_text(
                    "Writes a LeRobot v3.0 dataset (docs/lerobot.md): state, joints, objects, \
                     cameras, the next state as action",
                )
                .clicked()
            {
                self.start(ctx);
            }
            if let Some(j) = &self.job {
                progress_ui(ui, j);
            }
        });
        if let Some(s) = &self.last {
            let features: Vec<String> = s
                .features
                .iter()
                .map(|(k, w)| format!("{k} ({w})"))
                .collect();
            ui.label(format!(
                "{} episodes, {} frames, {:.1} MB in {}",
                s.episodes.len(),
                s.frames,
                s.bytes as f64 / 1e6,
                s.out.display()
            ));
            ui.label(features.join(" · "));
            for (e, why) in &s.excluded {
                ui.weak(format!("left out {e}: excluded ({why})"));
            }
        }
        let mut line = format!(
            "dynamac export lerobot {} -o {} --fps {}",
            dataset.display(),
            out.display(),
            self.fps
        );
        if !self.task_text.trim().is_empty() {
            line.push_str(&format!(" --task-text {:?}", self.task_text.trim()));
        }
        if !self.videos {
            line.push_str(" --no-video");
        }
        ui.monospace(line);
    }
}
