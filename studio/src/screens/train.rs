//! Train: one button, training off the UI thread with progress and cancel, the report as a
//! table of selected frames and links per skill per arm, and what changed since the last
//! model.

use dynamac_trainer::{Model, TrainReport};
use dynamac_workflows::describe::{self, ModelDescription};
use dynamac_workflows::training::TrainOptions;
use egui::RichText;

use crate::app::Studio;
use crate::jobs::{Job, progress_ui};

/// A finished training.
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

/// State of the Train screen.
#[derive(Debug, Default)]
pub struct TrainState {
    /// Training running.
    pub job: Option<Job<Result<(Model, TrainReport), String>>>,
    /// The last result.
    pub result: Option<Trained>,
    previous: Option<ModelDescription>,
    /// The open dataset's saved model and report, read once it is open (the inner `None`:
    /// it has no model file).
    pub(crate) saved: Option<Option<dynamac_workflows::training::Saved>>,
}

impl Studio {
    /// Trains the open dataset with the Review screen's settings, off the UI thread.
    pub fn start_training(&mut self) {
        if self.train.job.is_some() {
            return;
        }
        let Some(o) = &self.open else {
            self.error("open a dataset first (Datasets, F2)");
            return;
        };
        self.train.previous = match &self.train.result {
            Some(t) => Some(describe::describe(&t.model)),
            None => {
                let p =
                    dynamac_workflows::dataset::model_path(&o.loaded.dir, &o.loaded.dataset.task);
                Model::load(&p).ok().map(|m| describe::describe(&m))
            }
        };
        let options = TrainOptions {
            config: Some(self.review.config_for(o.loaded.dataset.rate_hz)),
            method: None,
            base: None,
        };
        // A copy of the demos: the window keeps showing (and editing) the dataset meanwhile.
        let dataset = o.loaded.dataset.clone();
        let overrides = o.loaded.overrides.clone();
        let ctx = self.ctx.clone();
        self.train.job = Some(Job::spawn(
            "training",
            move || ctx.request_repaint(),
            move |control| {
                let cfg = options.config_for(dataset.rate_hz);
                dynamac_trainer::train_with(
                    &dynamac_trainer::stream::ConfiguredBase::from(&cfg),
                    &dataset,
                    &cfg,
                    &overrides,
                    control,
                )
                .map_err(|e| e.to_string())
            },
        ));
    }

    pub(crate) fn poll_training(&mut self) {
        let Some(job) = self.train.job.as_mut() else {
            return;
        };
        let Some(r) = job.poll() else { return };
        let seconds = job.elapsed_s();
        self.train.job = None;
        match r {
            Ok((model, report)) => {
                let changes = self
                    .train
                    .previous
                    .as_ref()
                    .map(|old| describe::changes(old, &describe::describe(&model)));
                self.info(format!(
                    "trained {} demos in {seconds:.2} s (fit {:.0} ms)",
                    report.n_demos, report.fit_ms
                ));
                self.train.result = Some(Trained {
                    model,
                    report,
                    seconds,
                    changes,
                });
            }
            Err(e) => self.error(format!("training failed: {e}")),
        }
    }

    pub(crate) fn train_ui(&mut self, ui: &mut egui::Ui) {
        if ui.input(|i| i.key_pressed(egui::Key::Escape))
            && let Some(j) = &self.train.job
        {
            j.cancel();
        }
        ui.horizontal(|ui| {
            let enabled = self.open.is_some() && self.train.job.is_none();
            if ui
                .add_enabled(
                    enabled,
                    egui::Button::new(RichText::new("▶ Train").size(20.0))
                        .min_size(egui::vec2(140.0, 40.0)),
                )
                .on_hover_text("Train the open dataset with the Review screen's settings (Ctrl+T)")
                .clicked()
            {
                self.start_training();
            }
            if let Some(o) = &self.open {
                ui.monospace(format!("headless: dynamac train {}", o.path.display()));
            }
        });
        let d = crate::screens::review::ReviewState::default();
        let r = &self.review;
        let mut changed = Vec::new();
        if r.tau_m != d.tau_m {
            changed.push(format!("links.tau_m = {}", r.tau_m));
        }
        if r.tau_omega != d.tau_omega {
            changed.push(format!("tau_omega = {}", r.tau_omega));
        }
        if r.speed_minima != d.speed_minima {
            changed.push(format!("segmentation.speed_minima = {}", r.speed_minima));
        }
        if r.min_skill_duration != d.min_skill_duration {
            changed.push(format!(
                "segmentation.min_skill_duration = {}",
                r.min_skill_duration
            ));
        }
        ui.horizontal(|ui| {
            if changed.is_empty() {
                ui.weak("Trains with the Review screen's settings (the defaults).");
            } else {
                let rate = self.open.as_ref().map_or(20.0, |o| o.loaded.dataset.rate_hz);
                ui.label(format!(
                    "Trains with the Review screen's settings; headless, put them in a --config TOML: rate_hz = {rate}, {}",
                    changed.join(", ")
                ));
            }
        });
        if let Some(j) = &self.train.job {
            progress_ui(ui, j);
        }
        let Some(t) = &self.train.result else {
            self.saved_ui(ui);
            return;
        };
        ui.separator();
        ui.label(format!(
            "Report: task {} · method {} · {} demos at {} Hz · fit {:.0} ms · {:.2} s wall",
            t.report.task,
            t.report.method.as_str(),
            t.report.n_demos,
            t.report.rate_hz,
            t.report.fit_ms,
            t.seconds
        ));
        match &t.changes {
            None => {
                ui.label("First model of this dataset.");
            }
            Some(c) if c.is_empty() => {
                ui.label("Same decisions as the previous model.");
            }
            Some(c) => {
                ui.label(RichText::new("Changed since the previous model:").strong());
                for line in c {
                    ui.label(format!("• {line}"));
                }
            }
        }
        ui.separator();
        report_table(ui, &t.report);
    }

    /// Before anything is trained in this session: the dataset's saved model and its report,
    /// so a dataset that has a model does not look untrained.
    fn saved_ui(&mut self, ui: &mut egui::Ui) {
        let Some(o) = &self.open else {
            ui.weak("Open a dataset to train it.");
            return;
        };
        let saved = self
            .train
            .saved
            .get_or_insert_with(|| dynamac_workflows::training::saved(&o.loaded));
        let Some(s) = saved else {
            ui.weak("This dataset has no model yet: ▶ Train makes one.");
            return;
        };
        ui.separator();
        match &s.model {
            Ok(m) => {
                let skills: usize = m.arms.iter().map(|a| a.skills.len()).sum();
                ui.label(format!(
                    "Saved model: {} ({}, {} arms, {skills} skills); ▶ Train trains again.",
                    s.model_path.display(),
                    m.created_by,
                    m.arms.len()
                ));
            }
            Err(e) => {
                ui.colored_label(ui.visuals().error_fg_color, format!("Saved model: {e}"));
            }
        }
        match &s.report {
            Some(Ok(r)) => {
                ui.label(format!(
                    "Its report ({}): task {} · method {} · {} demos at {} Hz · fit {:.0} ms",
                    s.report_path.display(),
                    r.task,
                    r.method.as_str(),
                    r.n_demos,
                    r.rate_hz,
                    r.fit_ms
                ));
                ui.separator();
                report_table(ui, r);
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().warn_fg_color, format!("Its report: {e}"));
            }
            None => {
                ui.weak(format!(
                    "No report beside it ({}): ▶ Train shows one.",
                    s.report_path.display()
                ));
            }
        }
    }
}

/// Per arm and skill: duration, what it models, the selected frames with ω, the links.
fn report_table(ui: &mut egui::Ui, report: &TrainReport) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        egui::Grid::new("report")
            .striped(true)
            .num_columns(6)
            .show(ui, |ui| {
                for h in [
                    "arm",
                    "skill",
                    "duration",
                    "models",
                    "selected (ω)",
                    "linked",
                ] {
                    ui.label(RichText::new(h).strong());
                }
                ui.end_row();
                for arm in &report.arms {
                    for sk in &arm.skills {
                        ui.label(&arm.arm);
                        ui.label(sk.index.to_string());
                        let d: Vec<f64> = sk.spans.iter().map(|(a, b)| b - a).collect();
                        let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
                        ui.label(format!("{mean:.2} s"));
                        ui.label(sk.hand.describe());
                        let sel: Vec<String> = sk
                            .frames
                            .iter()
                            .filter(|f| f.selected())
                            .map(|f| format!("{} ({:.2})", f.name, f.omega))
                            .collect();
                        ui.label(sel.join(", "));
                        ui.label(sk.linked().join(", "));
                        ui.end_row();
                    }
                }
            });
    });
}
