//! Export & evaluate: save the model file, run DynaBench for it in static and dynamic scenes
//! off the UI thread, show the success table with Wilson intervals, and the command lines that
//! do the same headless.

use std::path::PathBuf;

use dynamac_sim::Condition;
use dynamac_trainer::{Model, PolicyOptions};
use dynamac_workflows::evaluate;
use egui::RichText;

use crate::context::StudioContext;
use crate::jobs::{Job, progress_ui};
use crate::screens::Screen;

/// One row of the success table.
#[derive(Debug, Clone)]
pub struct EvalRow {
    /// What was evaluated.
    pub name: String,
    /// Per condition: its name and the cell text (`rate [low–high]`).
    pub cells: Vec<(String, String, f64)>,
}

/// State of the Export & evaluate screen.
#[derive(Debug)]
pub struct EvalState {
    /// Episodes per condition.
    pub episodes: usize,
    /// Seed of the evaluation episodes.
    pub seed: u64,
    /// Also evaluate static frames (vanilla MiDiGaP) for comparison.
    pub baseline: bool,
    /// Evaluation running.
    pub job: Option<Job<Result<Vec<EvalRow>, String>>>,
    /// The last table.
    pub rows: Vec<EvalRow>,
    /// Where the model was saved.
    pub saved: Option<(PathBuf, u64)>,
    /// The dataset exported as a LeRobot dataset.
    #[cfg(feature = "lerobot")]
    pub lerobot: crate::screens::lerobot::LerobotExport,
}

impl EvalState {
    /// Defaults with evaluation seed `seed + 1` (as `dynamac demo` uses).
    pub fn new(seed: u64) -> Self {
        Self {
            episodes: 20,
            seed: seed.wrapping_add(1),
            baseline: true,
            job: None,
            rows: Vec::new(),
            saved: None,
            #[cfg(feature = "lerobot")]
            lerobot: Default::default(),
        }
    }
}

impl Screen for EvalState {
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        self.evaluate_ui(ui, ctx);
    }

    fn logic(&mut self, ctx: &mut StudioContext) {
        self.poll_evaluation(ctx);
        #[cfg(feature = "lerobot")]
        self.lerobot.poll(ctx);
    }

    fn busy(&self) -> bool {
        #[cfg(feature = "lerobot")]
        if self.lerobot.job.is_some() {
            return true;
        }
        self.job.is_some()
    }

    fn shut_down(&mut self, _ctx: &mut StudioContext) {
        if let Some(j) = &self.job {
            j.cancel();
        }
        #[cfg(feature = "lerobot")]
        if let Some(j) = &self.lerobot.job {
            j.cancel();
        }
    }
}

impl EvalState {
    /// Saves the trained model (and its report) into the dataset's `models/`.
    pub fn export_model(&mut self, ctx: &mut StudioContext) {
        let (Some(o), Some(t)) = (&ctx.open, &ctx.trained) else {
            ctx.error("train a model first (Train, F5)");
            return;
        };
        let path = dynamac_workflows::dataset::model_path(&o.loaded.dir, &o.loaded.dataset.task);
        let report = dynamac_workflows::dataset::report_path(&o.loaded.dir, &o.loaded.dataset.task);
        let r = dynamac_workflows::training::save_model(&t.model, &path)
            .and_then(|()| dynamac_workflows::training::save_report(&t.report, &report))
            .and_then(|()| Model::load(&path).map_err(Into::into));
        match r {
            Ok(_) => {
                let size = std::fs::metadata(&path).map_or(0, |m| m.len());
                ctx.info(format!(
                    "model saved to {} ({size} bytes, re-read and checked)",
                    path.display()
                ));
                self.saved = Some((path, size));
            }
            Err(e) => ctx.error(e.to_string()),
        }
    }

    /// Runs DynaBench for the trained model (and static frames) off the UI thread.
    pub fn start_evaluation(&mut self, ctx: &mut StudioContext) {
        let (Some(o), Some(t)) = (&ctx.open, &ctx.trained) else {
            ctx.error("train a model first (Train, F5)");
            return;
        };
        let task_name = o.loaded.dataset.task.clone();
        let model = t.model.clone();
        let demos = o.loaded.dataset.demos.clone();
        let rate = o.loaded.dataset.rate_hz;
        let (episodes, seed, baseline) = (self.episodes, self.seed, self.baseline);
        self.job = Some(Job::spawn("evaluating", ctx.repaint(), move |control| {
            let task = dynamac_sim::task(&task_name)
                .map_err(|e| format!("DynaBench has no task {task_name:?}: {e}"))?;
            let conditions = Condition::for_task(task.as_ref());
            let mut models = vec![("dynamac (this model)".to_string(), model)];
            if baseline {
                let (m, _) = evaluate::fit(
                    task.as_ref(),
                    &demos,
                    dynamac_trainer::Method::StaticFrames,
                    rate,
                    evaluate::Study::default(),
                )
                .map_err(|e| e.to_string())?;
                models.push(("static frames (vanilla)".into(), m));
            }
            let total = models.len() * conditions.len() * episodes;
            let mut rows = Vec::new();
            for (mi, (name, m)) in models.iter().enumerate() {
                let mut cells = Vec::new();
                for (ci, c) in conditions.iter().enumerate() {
                    let base = (mi * conditions.len() + ci) * episodes;
                    let progress = |d: usize, _n: usize| control.report(base + d, total);
                    let inner = dynamac_core::Control::none().with_progress(&progress);
                    let inner = match control.cancel_flag() {
                        Some(flag) => inner.with_cancel(flag),
                        None => inner,
                    };
                    let s = evaluate::evaluate(
                        task.as_ref(),
                        m,
                        *c,
                        episodes,
                        seed,
                        PolicyOptions::default(),
                        inner,
                    )
                    .map_err(|e| e.to_string())?;
                    cells.push((c.as_str().to_string(), evaluate::cell(&s), s.rate));
                }
                rows.push(EvalRow {
                    name: name.clone(),
                    cells,
                });
            }
            Ok(rows)
        }));
    }

    fn poll_evaluation(&mut self, ctx: &mut StudioContext) {
        let Some(job) = self.job.as_mut() else {
            return;
        };
        let Some(r) = job.poll() else { return };
        let secs = job.elapsed_s();
        self.job = None;
        match r {
            Ok(rows) => {
                ctx.info(format!("evaluated in {secs:.1} s"));
                self.rows = rows;
            }
            Err(e) => ctx.error(format!("evaluation stopped: {e}")),
        }
    }

    fn evaluate_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        if ui.input(|i| i.key_pressed(egui::Key::Escape))
            && let Some(j) = &self.job
        {
            j.cancel();
        }
        let trained = ctx.trained.is_some();
        ui.heading("Export");
        ui.horizontal(|ui| {
            if ui
                .add_enabled(trained, egui::Button::new("Save model"))
                .on_hover_text(
                    "Writes models/<task>.dynamac.json and the report, then re-reads the file",
                )
                .clicked()
            {
                self.export_model(ctx);
            }
            match &self.saved {
                Some((p, size)) => {
                    ui.monospace(format!("{} · {size} bytes", p.display()));
                }
                None if !trained => {
                    ui.weak("Train a model first (Train, F5).");
                }
                None => {}
            }
        });
        #[cfg(feature = "lerobot")]
        {
            ui.add_space(4.0);
            self.lerobot.ui(ui, ctx);
        }
        ui.separator();
        ui.heading("Evaluate on DynaBench");
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut self.episodes, 5..=100).text("episodes per condition"));
            ui.add(egui::DragValue::new(&mut self.seed).prefix("seed "))
                .on_hover_text("Seed of the evaluation episodes");
            ui.checkbox(&mut self.baseline, "also static frames (vanilla)");
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(trained && self.job.is_none(), egui::Button::new("Evaluate"))
                .on_hover_text("Static and dynamic scenes, off the UI thread (Esc cancels)")
                .clicked()
            {
                self.start_evaluation(ctx);
            }
            if let Some(j) = &self.job {
                progress_ui(ui, j);
            }
        });
        if let Some(o) = &ctx.open {
            let model =
                dynamac_workflows::dataset::model_path(&o.loaded.dir, &o.loaded.dataset.task);
            ui.label("Headless:");
            ui.monospace(format!("dynamac train {}", o.path.display()));
            ui.monospace(format!(
                "dynamac evaluate {} --episodes {} --seed {}{}",
                model.display(),
                self.episodes,
                self.seed,
                if self.baseline { " --baseline" } else { "" }
            ));
        }
        if self.rows.is_empty() {
            return;
        }
        ui.separator();
        let conditions: Vec<String> = self.rows[0].cells.iter().map(|c| c.0.clone()).collect();
        egui::Grid::new("eval")
            .striped(true)
            .num_columns(conditions.len() + 1)
            .show(ui, |ui| {
                ui.label(RichText::new("method").strong());
                for c in &conditions {
                    ui.label(RichText::new(c).strong());
                }
                ui.end_row();
                for r in &self.rows {
                    ui.label(&r.name);
                    for (_, text, rate) in &r.cells {
                        let color = if *rate >= 0.9 {
                            egui::Color32::from_rgb(60, 170, 80)
                        } else if *rate >= 0.5 {
                            ui.visuals().warn_fg_color
                        } else {
                            ui.visuals().error_fg_color
                        };
                        ui.colored_label(color, text);
                    }
                    ui.end_row();
                }
            });
        ui.weak("success rate [Wilson 95 % interval]");
    }
}
