//! What the Record and Teleoperate screens share: the built-in sim robot (one, whichever
//! screen connected it), where episodes go when no dataset is open, who records them, what was
//! saved this session, and the start / save / discard controls and keys both show. It lives
//! in the [`StudioContext`], since either screen may connect, drive or disconnect the robot.
//!
//! The sim robot runs on its own thread (`dynamac_workflows::sim_session`): the window only
//! draws its latest snapshot and sends it requests.

use std::path::PathBuf;

use dynamac_sim::Driver;
use dynamac_workflows::check::Verdict;
use dynamac_workflows::keys::{Action, Key, action};
use dynamac_workflows::sim_session::{Outcome, SimSession, SimSessionSpec, Snapshot};
use egui::{Color32, RichText, Vec2};

use crate::context::StudioContext;
use crate::view3d::Camera;

/// The recording set-up of the Record and Teleoperate screens.
#[derive(Debug)]
pub struct Recording {
    /// The running sim robot.
    pub sim: Option<SimSession>,
    /// Simulated seconds per wall-clock second.
    pub speed: f64,
    /// Folder recorded into when no dataset is open.
    pub new_path: String,
    /// Task recorded when no dataset is open.
    pub task: String,
    /// The operator's name, written into each episode.
    pub operator: String,
    /// Verdicts of the episodes saved this session, newest last.
    pub verdicts: Vec<Verdict>,
    /// Episodes saved this session.
    pub saved: usize,
    /// Waiting for the confirmation of a discard (and whether to start again after it).
    pub confirm_discard: Option<bool>,
    /// Camera of the 3D view (one for both screens: the scene is the same robot).
    pub camera: Camera,
}

impl Default for Recording {
    fn default() -> Self {
        Self {
            sim: None,
            speed: 1.0,
            new_path: "dynamac-recorded".into(),
            task: "handover".into(),
            operator: std::env::var("USER").unwrap_or_default(),
            verdicts: Vec::new(),
            saved: 0,
            confirm_discard: None,
            camera: Camera::default(),
        }
    }
}

impl Recording {
    /// Stops the sim robot, saving an episode in progress.
    pub fn shut_down(&mut self) {
        if let Some(s) = self.sim.take() {
            for o in s.shutdown() {
                if let Outcome::Saved { verdict, .. } = o {
                    self.verdicts.push(verdict);
                }
            }
        }
    }

    /// Drops the episode being recorded on the sim robot, and starts another if `again`.
    pub fn discard_sim(&self, again: bool, driver: Driver) {
        if let Some(s) = &self.sim {
            s.discard();
            if again {
                s.start(driver);
            }
        }
    }

    /// Does what a recording key means now on the sim robot.
    pub fn act(&mut self, a: Action, driver: Driver) {
        let Some(s) = &self.sim else {
            return;
        };
        match a {
            Action::Start => s.start(driver),
            Action::Save => s.stop(),
            Action::Rerecord => self.confirm_discard = Some(true),
            Action::Quit | Action::Ignore => {}
        }
    }

    /// The sim robot's recording keys (Space, →, ←), unless a text field has the keyboard
    /// or a discard waits for its answer.
    pub fn keys(&mut self, ui: &egui::Ui, driver: Driver) {
        if ui.ctx().egui_wants_keyboard_input() || self.confirm_discard.is_some() {
            return;
        }
        let recording = self
            .sim
            .as_ref()
            .is_some_and(|s| s.snapshot().recording.is_some());
        if let Some(k) = recording_key(ui) {
            self.act(action(k, recording), driver);
        }
    }

    /// The big start / save / discard / re-record buttons and the recording state.
    pub fn buttons(&mut self, ui: &mut egui::Ui, snap: &Snapshot, driver: Driver) {
        let big = |t: &str| {
            egui::Button::new(RichText::new(t).size(20.0)).min_size(Vec2::new(150.0, 44.0))
        };
        let recording = snap.recording.is_some();
        ui.horizontal(|ui| {
            if ui
                .add_enabled(!recording, big("● Start"))
                .on_hover_text("Start an episode (Space)")
                .clicked()
            {
                self.act(Action::Start, driver);
            }
            if ui
                .add_enabled(recording, big("■ Stop & save"))
                .on_hover_text("Stop and save the episode (→)")
                .clicked()
            {
                self.act(Action::Save, driver);
            }
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(recording, big("✖ Discard"))
                .on_hover_text("Drop the episode being recorded (asks first)")
                .clicked()
            {
                self.confirm_discard = Some(false);
            }
            if ui
                .add_enabled(recording, big("↺ Re-record"))
                .on_hover_text("Drop the episode and start again (←, asks first)")
                .clicked()
            {
                self.confirm_discard = Some(true);
            }
        });
        let by = |d: &Driver| match d {
            Driver::Expert => "the expert drives",
            Driver::Teleop => "you drive",
        };
        let state = match &snap.recording {
            Some(d) if snap.expert_done => RichText::new(format!(
                "● REC {:.1} s · {} · it has finished: press → to save",
                snap.recorded_s,
                by(d)
            ))
            .color(Color32::from_rgb(220, 60, 60)),
            Some(d) => RichText::new(format!("● REC {:.1} s · {}", snap.recorded_s, by(d)))
                .color(Color32::from_rgb(220, 60, 60)),
            None => RichText::new("idle: press Space to start"),
        };
        ui.label(state.size(16.0));
        ui.label(format!(
            "episode counter: {} in the dataset · {} saved this session",
            snap.episodes, self.saved
        ));
    }

    /// The "Discard this episode?" dialog while one is asked for. `Some(again)` once the
    /// discard is confirmed (`again`: start a new episode after it); the caller drops the
    /// episode of whichever source records.
    pub fn discard_dialog(&mut self, ui: &mut egui::Ui) -> Option<bool> {
        let again = self.confirm_discard?;
        let mut decided: Option<bool> = None;
        egui::Modal::new(egui::Id::unique("confirm-discard")).show(ui.ctx(), |ui| {
            ui.heading("Discard this episode?");
            ui.label(if again {
                "It is dropped and a new one starts."
            } else {
                "It is dropped; nothing is written."
            });
            ui.horizontal(|ui| {
                if ui.button("Discard").clicked() {
                    decided = Some(true);
                }
                if ui.button("Keep recording").clicked() {
                    decided = Some(false);
                }
            });
        });
        let d = decided?;
        self.confirm_discard = None;
        d.then_some(again)
    }
}

/// The recording key pressed this frame (Space, →, ←), taken from the input so nothing else
/// acts on it.
pub fn recording_key(ui: &egui::Ui) -> Option<Key> {
    ui.input_mut(|i| {
        [
            (egui::Key::Space, Key::Space),
            (egui::Key::ArrowRight, Key::Right),
            (egui::Key::ArrowLeft, Key::Left),
        ]
        .into_iter()
        .find(|(k, _)| i.consume_key(egui::Modifiers::NONE, *k))
        .map(|(_, k)| k)
    })
}

impl StudioContext {
    /// Starts the sim robot on the open dataset (or a new one at the recording's folder).
    pub fn connect_sim(&mut self) {
        if self.recording.sim.is_some() {
            return;
        }
        let (dataset, task) = match &self.open {
            Some(o) => (o.path.clone(), o.loaded.dataset.task.clone()),
            None => (
                PathBuf::from(self.recording.new_path.trim()),
                self.recording.task.clone(),
            ),
        };
        let spec = SimSessionSpec {
            task,
            seed: self.options.seed,
            dataset,
            operator: self.recording.operator.clone(),
            speed: self.recording.speed,
        };
        match SimSession::spawn(spec) {
            Ok(s) => {
                self.info(format!(
                    "sim robot running; recording into {}",
                    s.dataset().display()
                ));
                self.recording.sim = Some(s);
            }
            Err(e) => self.error(format!("could not start the sim robot: {e}")),
        }
    }

    /// Stops the sim robot (an episode in progress is saved).
    pub fn disconnect_sim(&mut self) {
        let had = self.recording.verdicts.len();
        self.recording.shut_down();
        if self.recording.verdicts.len() > had {
            self.recording.saved += self.recording.verdicts.len() - had;
            self.after_save();
        }
    }

    /// Opens the dataset an episode was saved into, so every screen sees it.
    fn after_save(&mut self) {
        let path = self
            .open
            .as_ref()
            .map(|o| o.path.clone())
            .unwrap_or_else(|| PathBuf::from(self.recording.new_path.trim()));
        self.open_dataset(&path);
    }

    /// Polls the sim robot's outcomes into the status log and verdict list.
    pub fn poll_sim(&mut self) {
        let outcomes = match &self.recording.sim {
            Some(s) => s.outcomes(),
            None => return,
        };
        for o in outcomes {
            match o {
                Outcome::Saved { entry, verdict } => {
                    self.info(verdict.to_string());
                    tracing::info!(file = %entry.file, "episode saved");
                    self.recording.verdicts.push(verdict);
                    self.recording.saved += 1;
                    self.after_save();
                }
                Outcome::Discarded => self.info("episode discarded"),
                Outcome::Failed(e) => self.error(e),
            }
        }
    }
}
