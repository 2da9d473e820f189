//! The studio window: a row of tabs over one open dataset, a status line, and a help
//! screen. Each screen lives in `screens/` behind the [`Screen`] trait and owns its state;
//! what they share is the [`StudioContext`]. The window loops over them and names none but
//! for the keys. Everything they do is a `dynamac-workflows` call, so a headless user can do
//! the same.

use std::path::PathBuf;

use egui::{Color32, RichText};

use crate::context::StudioContext;
use crate::screens::{
    Screen, datasets::DatasetsState, evaluate::EvalState, record::RecordState, review::ReviewState,
    teleop::TeleopState, train::TrainState,
};

/// The screens' tabs, in the order of the work.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tab {
    /// Open or create a dataset; episodes.
    Datasets,
    /// Record episodes from the sim robot.
    Record,
    /// Fig. 3 / Fig. 5 live, with corrections.
    Review,
    /// Train and read the report.
    Train,
    /// Save the model, run DynaBench.
    Evaluate,
    /// Drive an arm of the sim robot and record.
    Teleoperate,
}

impl Tab {
    /// Every screen, in tab order.
    pub const ALL: [Tab; 6] = [
        Tab::Datasets,
        Tab::Record,
        Tab::Review,
        Tab::Train,
        Tab::Evaluate,
        Tab::Teleoperate,
    ];

    /// Tab label.
    pub fn label(self) -> &'static str {
        match self {
            Tab::Datasets => "Datasets",
            Tab::Record => "Record",
            Tab::Review => "Review",
            Tab::Train => "Train",
            Tab::Evaluate => "Export & evaluate",
            Tab::Teleoperate => "Teleoperate",
        }
    }

    fn key(self) -> egui::Key {
        match self {
            Tab::Datasets => egui::Key::F2,
            Tab::Record => egui::Key::F3,
            Tab::Review => egui::Key::F4,
            Tab::Train => egui::Key::F5,
            Tab::Evaluate => egui::Key::F6,
            Tab::Teleoperate => egui::Key::F7,
        }
    }
}

/// How the studio starts.
#[derive(Debug, Clone, Default)]
pub struct StudioOptions {
    /// Dataset to open at start.
    pub dataset: Option<PathBuf>,
    /// File of recently opened datasets (default: none is kept).
    pub recent_file: Option<PathBuf>,
    /// Seed of sim scenes and evaluation episodes.
    pub seed: u64,
    /// Screen shown first.
    pub screen: Option<Tab>,
}

/// The studio's state: the tab shown, what the screens share, and each screen.
#[derive(Debug)]
pub struct Studio {
    /// Tab shown.
    pub tab: Tab,
    /// What the screens share.
    pub ctx: StudioContext,
    /// Whether the help screen is shown.
    pub help_open: bool,
    /// Datasets screen.
    pub datasets: DatasetsState,
    /// Record screen.
    pub record: RecordState,
    /// Review screen.
    pub review: ReviewState,
    /// Train screen.
    pub train: TrainState,
    /// Export & evaluate screen.
    pub evaluate: EvalState,
    /// Teleoperate screen.
    pub teleop: TeleopState,
}

/// Colour of an arm in every plot and view.
pub fn arm_color(arm: &str) -> Color32 {
    match arm {
        "left" => Color32::from_rgb(235, 140, 40),
        "right" => Color32::from_rgb(40, 170, 200),
        _ => Color32::from_rgb(180, 120, 220),
    }
}

impl Studio {
    /// A studio in `ctx`, opening `options.dataset` if given.
    pub fn new(ctx: &egui::Context, options: StudioOptions) -> Self {
        // egui's own font has no arrows, τ or ●; DejaVu Sans (bundled) fills in.
        for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
            ctx.add_font(egui::epaint::text::FontInsert::new(
                &format!("DejaVuSans-{family:?}"),
                egui::FontData::from_static(dynamac_annotator::figures::FONT),
                vec![egui::epaint::text::InsertFontFamily {
                    family,
                    priority: egui::epaint::text::FontPriority::Lowest,
                }],
            ));
        }
        let seed = options.seed;
        let mut s = Self {
            tab: options.screen.unwrap_or(Tab::Datasets),
            help_open: false,
            datasets: DatasetsState::default(),
            record: RecordState::default(),
            review: ReviewState::default(),
            train: TrainState::default(),
            evaluate: EvalState::new(seed),
            teleop: TeleopState::default(),
            ctx: StudioContext::new(ctx, options),
        };
        if let Some(p) = s.ctx.options.dataset.clone() {
            s.ctx.open_dataset(&p);
        }
        s
    }

    /// The context and every screen with its tab, in tab order (as egui's demo app hands
    /// out its demos).
    pub fn screens_mut(&mut self) -> (&mut StudioContext, [(Tab, &mut dyn Screen); 6]) {
        let Self {
            ctx,
            datasets,
            record,
            review,
            train,
            evaluate,
            teleop,
            ..
        } = self;
        (
            ctx,
            [
                (Tab::Datasets, datasets as &mut dyn Screen),
                (Tab::Record, record),
                (Tab::Review, review),
                (Tab::Train, train),
                (Tab::Evaluate, evaluate),
                (Tab::Teleoperate, teleop),
            ],
        )
    }

    /// Every screen, in tab order.
    fn screens(&self) -> [&dyn Screen; 6] {
        [
            &self.datasets,
            &self.record,
            &self.review,
            &self.train,
            &self.evaluate,
            &self.teleop,
        ]
    }

    /// Whether background work is running (opening, or any screen's jobs: creating,
    /// reviewing, training, evaluating); tests step the window until this is false.
    pub fn busy(&self) -> bool {
        self.ctx.busy() || self.screens().iter().any(|s| s.busy())
    }

    /// What runs every frame before anything is drawn: the dataset being opened, the sim
    /// robot's outcomes, then every screen's jobs.
    fn logic(&mut self) {
        let opened = self.ctx.poll_opening();
        self.ctx.poll_sim();
        let (ctx, screens) = self.screens_mut();
        for (_, s) in screens {
            if let Some(same) = opened {
                s.opened(same);
            }
            s.logic(ctx);
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let typing = ctx.egui_wants_keyboard_input();
        ctx.input_mut(|i| {
            if i.consume_key(egui::Modifiers::NONE, egui::Key::F1) {
                self.help_open = !self.help_open;
            }
            for s in Tab::ALL {
                if i.consume_key(egui::Modifiers::NONE, s.key()) {
                    self.tab = s;
                }
            }
        });
        if typing {
            return;
        }
        if ctx.input_mut(|i| i.consume_key(egui::Modifiers::CTRL, egui::Key::T))
            && self.tab != Tab::Record
        {
            self.train.start_training(&mut self.ctx);
        }
    }

    fn tabs(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("DynaMAC Studio");
            ui.separator();
            for s in Tab::ALL {
                let key = format!("{:?}", s.key());
                if ui
                    .selectable_label(self.tab == s, s.label())
                    .on_hover_text(format!("{} ({key})", s.label()))
                    .clicked()
                {
                    self.tab = s;
                }
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui
                    .button("Help")
                    .on_hover_text("Keys and screens (F1)")
                    .clicked()
                {
                    self.help_open = !self.help_open;
                }
                match &self.ctx.open {
                    Some(o) => {
                        ui.label(
                            RichText::new(format!(
                                "{} · {} · {} episodes",
                                o.path.display(),
                                o.loaded.dataset.task,
                                o.loaded.dir.episodes().len()
                            ))
                            .monospace(),
                        );
                    }
                    None => {
                        ui.label("no dataset open");
                    }
                }
            });
        });
    }

    fn status(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some(o) = &self.ctx.opening {
                // A ticking clock rather than a spinner: a spinner repaints every frame, and
                // on a software renderer that took a core from the decode (a lab-scale first
                // open: 5.8 s with it, docs/perf.md).
                ui.label(format!(
                    "{} {} … {:.1} s",
                    o.job.what,
                    o.path.display(),
                    o.job.elapsed_s()
                ));
                ui.ctx()
                    .request_repaint_after(std::time::Duration::from_millis(250));
            }
            match self.ctx.messages.last() {
                Some(m) if m.error => {
                    ui.colored_label(ui.visuals().error_fg_color, &m.text);
                }
                Some(m) => {
                    ui.label(&m.text);
                }
                None if self.ctx.open.is_none() => {
                    ui.weak("Open a dataset (Datasets, F2), or create one from the sim.");
                }
                None => {
                    ui.weak("F1: keys and screens");
                }
            }
        });
    }

    fn help(&mut self, ctx: &egui::Context) {
        let mut open = self.help_open;
        egui::Window::new("Help: keys and screens")
            .open(&mut open)
            .default_width(560.0)
            .show(ctx, |ui| {
                egui::Grid::new("help-keys").striped(true).show(ui, |ui| {
                    for (k, what) in crate::HELP_KEYS {
                        ui.monospace(*k);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
                ui.separator();
                ui.label(
                    "Everything the studio does is a dynamac-workflows call; the headless \
                     command for each result is shown beside it.",
                );
            });
        self.help_open = open;
    }

    /// One frame of the window.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let egui_ctx = ui.ctx().clone();
        self.logic();
        self.shortcuts(&egui_ctx);
        egui::Panel::top("tabs").show(ui, |ui| self.tabs(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status(ui));
        let shown = self.tab;
        egui::CentralPanel::default().show(ui, |ui| {
            let (ctx, screens) = self.screens_mut();
            for (tab, s) in screens {
                if tab == shown {
                    s.ui(ui, ctx);
                }
            }
        });
        if let Some(t) = self.ctx.goto.take() {
            self.tab = t;
        }
        if self.help_open {
            self.help(&egui_ctx);
        }
        if self.ctx.recording.sim.is_some() || self.screens().iter().any(|s| s.live()) {
            // Live data: redraw at ~30 fps.
            egui_ctx.request_repaint_after(std::time::Duration::from_millis(30));
        } else if self.busy() {
            // A background job: its clock and progress need a few frames a second, and each
            // job asks for a frame when it finishes. At 30 fps a software renderer took a core
            // from the job itself (a lab-scale first open: 4.8 s at 30 fps, docs/perf.md).
            egui_ctx.request_repaint_after(std::time::Duration::from_millis(250));
        }
    }

    /// Ends what runs in the background; a recording in progress is saved first.
    pub fn shut_down(&mut self) {
        let (ctx, screens) = self.screens_mut();
        for (_, s) in screens {
            s.shut_down(ctx);
        }
        self.ctx.recording.shut_down();
    }
}

impl eframe::App for Studio {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        self.shut_down();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_screens_come_in_tab_order() {
        let mut studio = Studio::new(&egui::Context::default(), StudioOptions::default());
        let (_, screens) = studio.screens_mut();
        let tabs: Vec<Tab> = screens.iter().map(|(t, _)| *t).collect();
        assert_eq!(tabs, Tab::ALL);
    }
}
