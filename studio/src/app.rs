//! The studio window: a row of screens over one open dataset, a status line, and a help
//! screen. Each screen lives in `screens/`; everything they do is a `dynamac-workflows` call,
//! so a headless user can do the same.

use std::path::{Path, PathBuf};

use dynamac_workflows::dataset::{self, Loaded};
use egui::{Color32, RichText};

use crate::jobs::Job;
use crate::screens::{
    datasets::DatasetsState, evaluate::EvalState, record::RecordState, review::ReviewState,
    teleop::TeleopState, train::TrainState,
};

/// The screens, in the order of the work.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Screen {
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

impl Screen {
    /// Every screen, in tab order.
    pub const ALL: [Screen; 6] = [
        Screen::Datasets,
        Screen::Record,
        Screen::Review,
        Screen::Train,
        Screen::Evaluate,
        Screen::Teleoperate,
    ];

    /// Tab label.
    pub fn label(self) -> &'static str {
        match self {
            Screen::Datasets => "Datasets",
            Screen::Record => "Record",
            Screen::Review => "Review",
            Screen::Train => "Train",
            Screen::Evaluate => "Export & evaluate",
            Screen::Teleoperate => "Teleoperate",
        }
    }

    fn key(self) -> egui::Key {
        match self {
            Screen::Datasets => egui::Key::F2,
            Screen::Record => egui::Key::F3,
            Screen::Review => egui::Key::F4,
            Screen::Train => egui::Key::F5,
            Screen::Evaluate => egui::Key::F6,
            Screen::Teleoperate => egui::Key::F7,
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
    pub screen: Option<Screen>,
}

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

/// The studio's state.
#[derive(Debug)]
pub struct Studio {
    /// Screen shown.
    pub screen: Screen,
    /// How it was started.
    pub options: StudioOptions,
    /// Recently opened datasets, newest first.
    pub recent: Vec<PathBuf>,
    /// The open dataset.
    pub open: Option<OpenDataset>,
    /// A dataset being opened.
    pub opening: Option<Job<Result<Loaded, String>>>,
    /// Status log, oldest first.
    pub messages: Vec<Message>,
    /// Whether the help screen is shown.
    pub help_open: bool,
    /// Datasets screen.
    pub datasets: DatasetsState,
    /// Record screen (and the sim robot).
    pub record: RecordState,
    /// Review screen.
    pub review: ReviewState,
    /// Train screen.
    pub train: TrainState,
    /// Export & evaluate screen.
    pub evaluate: EvalState,
    /// Teleoperate screen.
    pub teleop: TeleopState,
    pub(crate) ctx: egui::Context,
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
        let recent = options
            .recent_file
            .as_deref()
            .map(crate::recent::load)
            .unwrap_or_default();
        let mut s = Self {
            screen: options.screen.unwrap_or(Screen::Datasets),
            recent,
            open: None,
            opening: None,
            messages: Vec::new(),
            help_open: false,
            datasets: DatasetsState::default(),
            record: RecordState::default(),
            review: ReviewState::default(),
            train: TrainState::default(),
            evaluate: EvalState::new(options.seed),
            teleop: TeleopState::default(),
            ctx: ctx.clone(),
            options,
        };
        if let Some(p) = s.options.dataset.clone() {
            s.open_dataset(&p);
        }
        s
    }

    /// Whether background work is running (opening, reviewing, training, evaluating); tests
    /// step the window until this is false.
    pub fn busy(&self) -> bool {
        self.opening.is_some()
            || self.review.job.is_some()
            || self.review.pending
            || self.review.pictures_job.is_some()
            || self.train.job.is_some()
            || self.evaluate.job.is_some()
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

    /// Starts opening the dataset at `path` off the UI thread.
    pub fn open_dataset(&mut self, path: &Path) {
        let p = path.to_path_buf();
        let ctx = self.ctx.clone();
        self.opening = Some(Job::spawn(
            "opening",
            move || ctx.request_repaint(),
            move |_| dataset::open(&p).map_err(|e| e.to_string()),
        ));
        self.datasets.opening_path = Some(path.to_path_buf());
    }

    fn poll_opening(&mut self) {
        let Some(job) = self.opening.as_mut() else {
            return;
        };
        let Some(result) = job.poll() else {
            return;
        };
        let took = job.elapsed_s();
        self.opening = None;
        let path = self.datasets.opening_path.take().unwrap_or_default();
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
                    self.review = ReviewState::default();
                    self.train = TrainState::default();
                }
                // Read the saved model and report again (they may have changed on disk).
                self.train.saved = None;
                self.review.pending = true;
                self.recent.retain(|r| r != &path);
                self.recent.insert(0, path);
                self.recent.truncate(10);
                if let Some(f) = self.options.recent_file.clone()
                    && let Err(e) = crate::recent::save(&f, &self.recent)
                {
                    self.error(e);
                }
            }
            Err(e) => self.error(format!("could not open {}: {e}", path.display())),
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let typing = ctx.egui_wants_keyboard_input();
        ctx.input_mut(|i| {
            if i.consume_key(egui::Modifiers::NONE, egui::Key::F1) {
                self.help_open = !self.help_open;
            }
            for s in Screen::ALL {
                if i.consume_key(egui::Modifiers::NONE, s.key()) {
                    self.screen = s;
                }
            }
        });
        if typing {
            return;
        }
        if ctx.input_mut(|i| i.consume_key(egui::Modifiers::CTRL, egui::Key::T))
            && self.screen != Screen::Record
        {
            self.start_training();
        }
    }

    fn tabs(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("DynaMAC Studio");
            ui.separator();
            for s in Screen::ALL {
                let key = format!("{:?}", s.key());
                if ui
                    .selectable_label(self.screen == s, s.label())
                    .on_hover_text(format!("{} ({key})", s.label()))
                    .clicked()
                {
                    self.screen = s;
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
                match &self.open {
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
            if let Some(job) = &self.opening {
                // A ticking clock rather than a spinner: a spinner repaints every frame, and
                // on a software renderer that took a core from the decode (a lab-scale first
                // open: 5.8 s with it, docs/perf.md).
                let what = match &self.datasets.opening_path {
                    Some(p) => format!("{} {}", job.what, p.display()),
                    None => job.what.to_string(),
                };
                ui.label(format!("{what} … {:.1} s", job.elapsed_s()));
                ui.ctx()
                    .request_repaint_after(std::time::Duration::from_millis(250));
            }
            match self.messages.last() {
                Some(m) if m.error => {
                    ui.colored_label(ui.visuals().error_fg_color, &m.text);
                }
                Some(m) => {
                    ui.label(&m.text);
                }
                None if self.open.is_none() => {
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
        let ctx = ui.ctx().clone();
        self.poll_opening();
        self.poll_review();
        self.poll_pictures();
        self.poll_training();
        self.poll_evaluation();
        self.poll_sim();
        self.shortcuts(&ctx);
        egui::Panel::top("tabs").show(ui, |ui| self.tabs(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status(ui));
        egui::CentralPanel::default().show(ui, |ui| match self.screen {
            Screen::Datasets => self.datasets_ui(ui),
            Screen::Record => self.record_ui(ui),
            Screen::Review => self.review_ui(ui),
            Screen::Train => self.train_ui(ui),
            Screen::Evaluate => self.evaluate_ui(ui),
            Screen::Teleoperate => self.teleop_ui(ui),
        });
        if self.help_open {
            self.help(&ctx);
        }
        if self.record.session.is_some() || self.ros_connected() {
            // Live data: redraw at ~30 fps.
            ctx.request_repaint_after(std::time::Duration::from_millis(30));
        } else if self.busy() {
            // A background job: its clock and progress need a few frames a second, and each
            // job asks for a frame when it finishes. At 30 fps a software renderer took a core
            // from the job itself (a lab-scale first open: 4.8 s at 30 fps, docs/perf.md).
            ctx.request_repaint_after(std::time::Duration::from_millis(250));
        }
    }

    /// Ends what runs in the background; a recording in progress is saved first.
    pub fn shut_down(&mut self) {
        #[cfg(feature = "ros2")]
        self.disconnect_ros();
        self.record.shut_down();
        self.teleop.shut_down();
        if let Some(j) = &self.train.job {
            j.cancel();
        }
        if let Some(j) = &self.evaluate.job {
            j.cancel();
        }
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
