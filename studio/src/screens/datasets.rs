//! Datasets: open a recent one or create one from the sim; the episode list with duration,
//! rate, health, operator, notes and whether training uses it; exclude (written to
//! `annotations.toml`) and delete (moved to `discarded/`, undoable).

use std::path::PathBuf;

use dynamac_annotator::annotations::Editor;
use dynamac_sim::DemoOptions;
use dynamac_workflows::sim_data;
use egui::RichText;

use crate::app::Tab;
use crate::context::StudioContext;
use crate::jobs::Job;
use crate::screens::Screen;

/// State of the Datasets screen.
#[derive(Debug)]
pub struct DatasetsState {
    /// Path typed into the open field.
    pub path: String,
    /// Task of a new sim dataset.
    pub task: String,
    /// Demos of a new sim dataset.
    pub demos: usize,
    /// Folder of a new sim dataset.
    pub new_path: String,
    pub(crate) creating: Option<Job<Result<PathBuf, String>>>,
    /// Episode asked to be deleted (waiting for the confirmation).
    pub confirm_delete: Option<String>,
    /// Episodes deleted this session, newest last (for undo).
    pub deleted: Vec<String>,
}

impl Default for DatasetsState {
    fn default() -> Self {
        Self {
            path: String::new(),
            task: "handover".into(),
            demos: 5,
            new_path: "dynamac-dataset".into(),
            creating: None,
            confirm_delete: None,
            deleted: Vec::new(),
        }
    }
}

impl Screen for DatasetsState {
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        self.datasets_ui(ui, ctx);
    }

    /// A dataset made from the sim is opened once written.
    fn logic(&mut self, ctx: &mut StudioContext) {
        self.poll_creating(ctx);
    }

    fn busy(&self) -> bool {
        self.creating.is_some()
    }
}

impl DatasetsState {
    /// Creates a dataset of `demos` scripted demos of `task` at `path` and opens it.
    pub fn create_sim_dataset(
        &mut self,
        ctx: &StudioContext,
        path: PathBuf,
        task: &str,
        demos: usize,
    ) {
        let task = task.to_string();
        let seed = ctx.options.seed;
        self.creating = Some(Job::spawn("creating", ctx.repaint(), move |_| {
            let t = dynamac_sim::task(&task).map_err(|e| e.to_string())?;
            sim_data::simulate_dataset(&path, t.as_ref(), demos, seed, &DemoOptions::default())
                .map_err(|e| e.to_string())?;
            Ok(path)
        }));
    }

    fn poll_creating(&mut self, ctx: &mut StudioContext) {
        let Some(r) = self.creating.as_mut().and_then(Job::poll) else {
            return;
        };
        self.creating = None;
        match r {
            Ok(p) => {
                ctx.info(format!("created {}", p.display()));
                ctx.open_dataset(&p);
            }
            Err(e) => ctx.error(format!("could not create the dataset: {e}")),
        }
    }

    /// Excludes (`true`) or includes an episode, through `annotations.toml`.
    pub fn set_excluded(ctx: &mut StudioContext, episode: &str, excluded: bool) {
        let Some(o) = &ctx.open else { return };
        let path = o.loaded.dir.annotations_path();
        let context = o.loaded.context.clone();
        let result = Editor::open(&path).and_then(|mut ed| {
            if excluded {
                ed.exclude(episode, "marked in the studio")?;
            } else {
                ed.include(episode)?;
            }
            ed.save(&context)
        });
        match result {
            Ok(_) => {
                ctx.info(format!(
                    "{episode} {} ({})",
                    if excluded { "excluded" } else { "included" },
                    path.display()
                ));
                ctx.reopen();
            }
            Err(e) => ctx.error(e.to_string()),
        }
    }

    /// Moves an episode to `discarded/`. Refused while `annotations.toml` names it (those
    /// entries would no longer fit the dataset).
    pub fn delete_episode(&mut self, ctx: &mut StudioContext, episode: &str) {
        let Some(o) = ctx.open.as_mut() else { return };
        let ann = o.loaded.dir.annotations_path();
        let text = std::fs::read_to_string(&ann).unwrap_or_default();
        if let Some(line) = text
            .lines()
            .position(|l| l.contains(&format!("\"{episode}\"")))
        {
            ctx.error(format!(
                "{}:{}: names {episode}; remove those entries first, or exclude the episode instead",
                ann.display(),
                line + 1
            ));
            return;
        }
        match o.loaded.dir.discard_episode(episode) {
            Ok(()) => {
                self.deleted.push(episode.to_string());
                ctx.info(format!(
                    "{episode} moved to discarded/ (Undo brings it back)"
                ));
                ctx.reopen();
            }
            Err(e) => ctx.error(e.to_string()),
        }
    }

    /// Brings the last deleted episode back.
    pub fn undo_delete(&mut self, ctx: &mut StudioContext) {
        let Some(file) = self.deleted.pop() else {
            return;
        };
        let Some(o) = ctx.open.as_mut() else { return };
        match o.loaded.dir.restore_episode(&file) {
            Ok(e) => {
                ctx.info(format!("{file} restored as {}", e.file));
                ctx.reopen();
            }
            Err(e) => {
                self.deleted.push(file);
                ctx.error(e.to_string());
            }
        }
    }

    fn datasets_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        ui.columns(2, |cols| {
            let ui = &mut cols[0];
            ui.heading("Open");
            ui.horizontal(|ui| {
                let label = ui.label("Folder:");
                ui.add(
                    egui::TextEdit::singleline(&mut self.path)
                        .hint_text("path/to/dataset")
                        .desired_width(280.0),
                )
                .labelled_by(label.id);
                if ui.button("Open").clicked() && !self.path.trim().is_empty() {
                    let p = PathBuf::from(self.path.trim());
                    ctx.open_dataset(&p);
                }
            });
            if !ctx.recent.is_empty() {
                ui.label("Recent:");
                for p in ctx.recent.clone() {
                    if ui
                        .link(p.display().to_string())
                        .on_hover_text("Open this dataset")
                        .clicked()
                    {
                        ctx.open_dataset(&p);
                    }
                }
            }
            let ui = &mut cols[1];
            ui.heading("Create from the sim");
            egui::Grid::new("create").num_columns(2).show(ui, |ui| {
                let task_label = ui.label("Task");
                egui::ComboBox::from_id_salt("task")
                    .selected_text(&self.task)
                    .show_ui(ui, |ui| {
                        for t in dynamac_sim::task_names() {
                            ui.selectable_value(&mut self.task, t.to_string(), *t);
                        }
                    })
                    .response
                    .labelled_by(task_label.id);
                ui.end_row();
                ui.label("Scripted demos");
                ui.add(egui::Slider::new(&mut self.demos, 1..=20).text("demos"));
                ui.end_row();
                let label = ui.label("Folder");
                ui.add(egui::TextEdit::singleline(&mut self.new_path).desired_width(220.0))
                    .labelled_by(label.id);
                ui.end_row();
            });
            if let Some(j) = &self.creating {
                crate::jobs::progress_ui(ui, j);
            } else if ui
                .add(egui::Button::new("Create and open").min_size(egui::vec2(140.0, 0.0)))
                .on_hover_text(format!(
                    "Headless: dynamac demo --task {} --demos {} --out DIR",
                    self.task, self.demos
                ))
                .clicked()
            {
                let p = PathBuf::from(self.new_path.trim());
                let task = self.task.clone();
                self.create_sim_dataset(ctx, p, &task, self.demos);
            }
            ui.weak("Or record episodes yourself on the Record or Teleoperate screen.");
        });
        ui.separator();
        self.episode_table(ui, ctx);
        self.delete_dialog(ui, ctx);
    }

    fn episode_table(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let Some(o) = &ctx.open else {
            ui.weak("No dataset open.");
            return;
        };
        let excluded = o.loaded.excluded();
        let entries = o.loaded.dir.episodes().to_vec();
        let title = format!("Episodes of {}", o.path.display());
        ui.horizontal(|ui| {
            ui.heading(title);
            if !self.deleted.is_empty()
                && ui
                    .button(format!(
                        "Undo delete of {}",
                        self.deleted.last().map_or("", |s| s.as_str())
                    ))
                    .clicked()
            {
                self.undo_delete(ctx);
            }
            if ui
                .button("Review →")
                .on_hover_text("Review screen (F4)")
                .clicked()
            {
                ctx.goto = Some(Tab::Review);
            }
        });
        let mut toggle: Option<(String, bool)> = None;
        let mut delete: Option<String> = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            egui::Grid::new("episodes")
                .striped(true)
                .num_columns(9)
                .show(ui, |ui| {
                    for h in [
                        "episode", "duration", "rate", "health", "operator", "notes", "training",
                        "", "",
                    ] {
                        ui.label(RichText::new(h).strong());
                    }
                    ui.end_row();
                    for e in &entries {
                        ui.monospace(&e.file);
                        ui.label(format!("{:.1} s", e.duration_s));
                        let rate = if e.duration_s > 0.0 {
                            e.messages as f64 / e.duration_s
                        } else {
                            0.0
                        };
                        ui.label(format!("{rate:.0} msg/s"))
                            .on_hover_text(format!("{} messages", e.messages));
                        if e.recovered {
                            ui.colored_label(ui.visuals().warn_fg_color, "recovered")
                                .on_hover_text("Recovered after a crash: the end may be missing");
                        } else {
                            ui.label("complete");
                        }
                        ui.label(&e.operator);
                        ui.label(&e.notes);
                        let ex = excluded.iter().find(|(n, _)| n == &e.file);
                        match ex {
                            Some((_, why)) => {
                                ui.colored_label(ui.visuals().warn_fg_color, "excluded")
                                    .on_hover_text(why);
                            }
                            None => {
                                ui.label("good");
                            }
                        }
                        let label = if ex.is_some() { "Include" } else { "Exclude" };
                        if ui
                            .button(label)
                            .on_hover_text("Writes annotations.toml; training follows it")
                            .clicked()
                        {
                            toggle = Some((e.file.clone(), ex.is_none()));
                        }
                        if ui
                            .button(format!("Delete {}", e.file))
                            .on_hover_text("Moves the file to discarded/ (asks first; undoable)")
                            .clicked()
                        {
                            delete = Some(e.file.clone());
                        }
                        ui.end_row();
                    }
                });
        });
        if let Some((ep, ex)) = toggle {
            Self::set_excluded(ctx, &ep, ex);
        }
        if delete.is_some() {
            self.confirm_delete = delete;
        }
    }

    fn delete_dialog(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let Some(ep) = self.confirm_delete.clone() else {
            return;
        };
        let mut decided: Option<bool> = None;
        egui::Modal::new(egui::Id::unique("confirm-delete")).show(ui.ctx(), |ui| {
            ui.heading(format!("Delete {ep}?"));
            ui.label("The file moves to discarded/; Undo brings it back.");
            ui.horizontal(|ui| {
                if ui.button("Delete").clicked() {
                    decided = Some(true);
                }
                if ui.button("Keep").clicked() {
                    decided = Some(false);
                }
            });
        });
        if let Some(d) = decided {
            self.confirm_delete = None;
            if d {
                self.delete_episode(ctx, &ep);
            }
        }
    }
}
