//! Train: one button, training off the UI thread with progress and cancel, the report as a
//! table of selected frames and links per skill per arm, and what changed since the last
//! model.

use dynamac_trainer::{Model, TrainReport};
use dynamac_workflows::describe::{self, ModelDescription};
use dynamac_workflows::training::TrainOptions;
use egui::RichText;

use crate::context::{StudioContext, Trained};
use crate::jobs::{Job, progress_ui};
use crate::screens::Screen;

/// State of the Train screen (the model it trains goes to the context, for Export &
/// evaluate).
#[derive(Debug, Default)]
pub struct TrainState {
    /// Training running.
    pub job: Option<Job<Result<(Model, TrainReport), String>>>,
    previous: Option<ModelDescription>,
    /// The open dataset's saved model and report, read once it is open (the inner `None`:
    /// it has no model file).
    pub(crate) saved: Option<Option<dynamac_workflows::training::Saved>>,
}

impl Screen for TrainState {
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        self.train_ui(ui, ctx);
    }

    fn logic(&mut self, ctx: &mut StudioContext) {
        self.poll_training(ctx);
    }

    fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// The saved model and report are read again (they may have changed on disk).
    fn opened(&mut self, same: bool) {
        if !same {
            *self = Self::default();
        }
        self.saved = None;
    }

    fn shut_down(&mut self, _ctx: &mut StudioContext) {
        if let Some(j) = &self.job {
            j.cancel();
        }
    }
}

impl TrainState {
    /// Trains the open dataset with the Review screen's settings, off the UI thread.
    pub fn start_training(&mut self, ctx: &mut StudioContext) {
        if self.job.is_some() {
            return;
        }
        let Some(o) = &ctx.open else {
            ctx.error("open a dataset first (Datasets, F2)");
            return;
        };
        self.previous = match &ctx.trained {
            Some(t) => Some(describe::describe(&t.model)),
            None => {
                let p =
                    dynamac_workflows::dataset::model_path(&o.loaded.dir, &o.loaded.dataset.task);
                Model::load(&p).ok().map(|m| describe::describe(&m))
            }
        };
        let options = TrainOptions {
            config: Some(ctx.settings.config_for(o.loaded.dataset.rate_hz)),
            method: None,
            base: None,
        };
        // A copy of the demos: the window keeps showing (and editing) the dataset meanwhile.
        let dataset = o.loaded.dataset.clone();
        let overrides = o.loaded.overrides.clone();
        self.job = Some(Job::spawn("training", ctx.repaint(), move |control| {
            let cfg = options.config_for(dataset.rate_hz);
            dynamac_trainer::train_with(
                &dynamac_trainer::stream::ConfiguredBase::from(&cfg),
                &dataset,
                &cfg,
                &overrides,
                control,
            )
            .map_err(|e| e.to_string())
        }));
    }

    fn poll_training(&mut self, ctx: &mut StudioContext) {
        let Some(job) = self.job.as_mut() else {
            return;
        };
        let Some(r) = job.poll() else { return };
        let seconds = job.elapsed_s();
        self.job = None;
        match r {
            Ok((model, report)) => {
                let changes = self
                    .previous
                    .as_ref()
                    .map(|old| describe::changes(old, &describe::describe(&model)));
                ctx.info(format!(
                    "trained {} demos in {seconds:.2} s (fit {:.0} ms)",
                    report.n_demos, report.fit_ms
                ));
                ctx.trained = Some(Trained {
                    model,
                    report,
                    seconds,
                    changes,
                });
            }
            Err(e) => ctx.error(format!("training failed: {e}")),
        }
    }

    fn train_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        if ui.input(|i| i.key_pressed(egui::Key::Escape))
            && let Some(j) = &self.job
        {
            j.cancel();
        }
        ui.horizontal(|ui| {
            let enabled = ctx.open.is_some() && self.job.is_none();
            if ui
                .add_enabled(
                    enabled,
                    egui::Button::new(RichText::new("▶ Train").size(20.0))
                        .min_size(egui::vec2(140.0, 40.0)),
                )
                .on_hover_text("Train the open dataset with the Review screen's settings (Ctrl+T)")
                .clicked()
            {
                self.start_training(ctx);
            }
            if let Some(o) = &ctx.open {
                ui.monospace(format!("headless: dynamac train {}", o.path.display()));
            }
        });
        let changed = ctx.settings.changed();
        ui.horizontal(|ui| {
            if changed.is_empty() {
                ui.weak("Trains with the Review screen's settings (the defaults).");
            } else {
                let rate = ctx.open.as_ref().map_or(20.0, |o| o.loaded.dataset.rate_hz);
                ui.label(format!(
                    "Trains with the Review screen's settings; headless, put them in a --config TOML: rate_hz = {rate}, {}",
                    changed.join(", ")
                ));
            }
        });
        if let Some(j) = &self.job {
            progress_ui(ui, j);
        }
        let Some(t) = &ctx.trained else {
            self.saved_ui(ui, ctx);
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
    fn saved_ui(&mut self, ui: &mut egui::Ui, ctx: &StudioContext) {
        let Some(o) = &ctx.open else {
            ui.weak("Open a dataset to train it.");
            return;
        };
        let saved = self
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
