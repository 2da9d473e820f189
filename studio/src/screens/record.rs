//! Record: episodes from the built-in sim robot (its scripted expert demonstrates), with big
//! start / save / discard / re-record buttons and LeRobot's keys, the live rate and age of
//! every stream, a live 3D view, and the check of each saved episode against the others.
//!
//! The sim robot runs on its own thread (`dynamac_workflows::sim_session`): the window only
//! draws its latest snapshot and sends it requests.

use std::path::PathBuf;

use dynamac_sim::Driver;
use dynamac_workflows::check::Verdict;
use dynamac_workflows::keys::{Action, Key, action};
use dynamac_workflows::sim_session::{Outcome, SimSession, SimSessionSpec, Snapshot};
use egui::{Color32, RichText, Vec2};

use crate::app::{Studio, arm_color};
use crate::view3d::{self, Camera, Gripper, Scene};

/// Where episodes come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The built-in sim robot (its scripted expert demonstrates).
    Sim,
    /// A robot on ROS 2 (feature `ros2`).
    Ros,
}

/// State of the Record screen (and the sim robot the Teleoperate screen shares).
#[derive(Debug)]
pub struct RecordState {
    /// Where episodes come from.
    pub source: Source,
    /// Topic-map preset of a ROS 2 robot.
    pub preset: String,
    /// ROS 2 domain.
    pub domain_id: u16,
    /// DDS on loopback only.
    pub loopback: bool,
    /// Record a simulator's ground truth topic too.
    pub ground_truth: bool,
    /// The ROS 2 session.
    #[cfg(feature = "ros2")]
    pub ros: Option<crate::screens::record_ros::RosRecording>,
    /// The running sim robot.
    pub session: Option<SimSession>,
    /// Simulated seconds per wall-clock second.
    pub speed: f64,
    /// Folder recorded into when no dataset is open.
    pub new_path: String,
    /// Task recorded when no dataset is open.
    pub task: String,
    /// Verdicts of the episodes saved this session, newest last.
    pub verdicts: Vec<Verdict>,
    /// The operator's name, written into each episode.
    pub operator: String,
    /// Waiting for the confirmation of a discard (and whether to start again after it).
    pub confirm_discard: Option<bool>,
    /// Camera of the 3D view.
    pub camera: Camera,
    /// Episodes saved this session.
    pub saved: usize,
}

impl Default for RecordState {
    fn default() -> Self {
        Self {
            source: Source::Sim,
            preset: "franka-bimanual".into(),
            domain_id: std::env::var("ROS_DOMAIN_ID")
                .ok()
                .and_then(|d| d.parse().ok())
                .unwrap_or(0),
            loopback: false,
            ground_truth: false,
            #[cfg(feature = "ros2")]
            ros: None,
            session: None,
            speed: 1.0,
            new_path: "dynamac-recorded".into(),
            task: "handover".into(),
            verdicts: Vec::new(),
            operator: std::env::var("USER").unwrap_or_default(),
            confirm_discard: None,
            camera: Camera::default(),
            saved: 0,
        }
    }
}

impl RecordState {
    /// Stops the sim robot, saving an episode in progress.
    pub fn shut_down(&mut self) {
        if let Some(s) = self.session.take() {
            for o in s.shutdown() {
                if let Outcome::Saved { verdict, .. } = o {
                    self.verdicts.push(verdict);
                }
            }
        }
    }
}

/// The recording key pressed this frame (Space, →, ←), taken from the input so nothing else
/// acts on it.
fn recording_key(ui: &egui::Ui) -> Option<Key> {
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

/// The scene of a snapshot for the 3D view.
pub fn scene_of(s: &Snapshot) -> Scene {
    scene_from(&s.ee, &s.gripper, &s.frames)
}

/// The 3D scene of end-effector poses, gripper openings and object poses (the sim robot's
/// snapshot, or a ROS 2 robot's newest messages).
pub fn scene_from(
    ee: &std::collections::BTreeMap<String, dynamac_core::Pose>,
    gripper: &std::collections::BTreeMap<String, f64>,
    frames: &std::collections::BTreeMap<String, dynamac_core::Pose>,
) -> Scene {
    Scene {
        grippers: ee
            .iter()
            .map(|(n, p)| Gripper {
                name: n.clone(),
                pose: *p,
                opening: gripper.get(n).copied().unwrap_or(0.0),
                color: arm_color(n),
            })
            .collect(),
        frames: frames.iter().map(|(n, p)| (n.clone(), *p)).collect(),
        paths: Vec::new(),
        marker: None,
    }
}

impl Studio {
    /// Starts the sim robot on the open dataset (or a new one at the Record screen's folder).
    pub fn connect_sim(&mut self) {
        if self.record.session.is_some() {
            return;
        }
        let (dataset, task) = match &self.open {
            Some(o) => (o.path.clone(), o.loaded.dataset.task.clone()),
            None => (
                PathBuf::from(self.record.new_path.trim()),
                self.record.task.clone(),
            ),
        };
        let spec = SimSessionSpec {
            task,
            seed: self.options.seed,
            dataset,
            operator: self.record.operator.clone(),
            speed: self.record.speed,
        };
        match SimSession::spawn(spec) {
            Ok(s) => {
                self.info(format!(
                    "sim robot running; recording into {}",
                    s.dataset().display()
                ));
                self.record.session = Some(s);
            }
            Err(e) => self.error(format!("could not start the sim robot: {e}")),
        }
    }

    /// Stops the sim robot (an episode in progress is saved).
    pub fn disconnect_sim(&mut self) {
        let had = self.record.verdicts.len();
        self.record.shut_down();
        if self.record.verdicts.len() > had {
            self.record.saved += self.record.verdicts.len() - had;
            self.after_save();
        }
    }

    fn after_save(&mut self) {
        let path = self
            .open
            .as_ref()
            .map(|o| o.path.clone())
            .unwrap_or_else(|| PathBuf::from(self.record.new_path.trim()));
        self.open_dataset(&path);
    }

    /// Whether a ROS 2 session is open.
    pub fn ros_connected(&self) -> bool {
        #[cfg(feature = "ros2")]
        {
            self.record.ros.is_some()
        }
        #[cfg(not(feature = "ros2"))]
        {
            false
        }
    }

    #[cfg(feature = "ros2")]
    fn ros_keys(&mut self, ui: &egui::Ui) {
        if ui.ctx().egui_wants_keyboard_input() || self.record.confirm_discard.is_some() {
            return;
        }
        let recording = self
            .record
            .ros
            .as_ref()
            .is_some_and(|r| r.session.is_recording());
        let pressed = recording_key(ui);
        match pressed.map(|k| action(k, recording)) {
            Some(Action::Start) => self.ros_action(Some(true)),
            Some(Action::Save) => self.ros_action(Some(false)),
            Some(Action::Rerecord) => self.record.confirm_discard = Some(true),
            _ => {}
        }
    }

    /// Polls the sim robot's outcomes into the status log and verdict list.
    pub(crate) fn poll_sim(&mut self) {
        let outcomes = match &self.record.session {
            Some(s) => s.outcomes(),
            None => return,
        };
        for o in outcomes {
            match o {
                Outcome::Saved { entry, verdict } => {
                    self.info(verdict.to_string());
                    tracing::info!(file = %entry.file, "episode saved");
                    self.record.verdicts.push(verdict);
                    self.record.saved += 1;
                    self.after_save();
                }
                Outcome::Discarded => self.info("episode discarded"),
                Outcome::Failed(e) => self.error(e),
            }
        }
    }

    /// Does what a recording key means now.
    pub(crate) fn recording_action(&mut self, a: Action, driver: Driver) {
        let Some(s) = &self.record.session else {
            return;
        };
        match a {
            Action::Start => s.start(driver),
            Action::Save => s.stop(),
            Action::Rerecord => self.record.confirm_discard = Some(true),
            Action::Quit | Action::Ignore => {}
        }
    }

    pub(crate) fn recording_keys(&mut self, ui: &egui::Ui, driver: Driver) {
        if ui.ctx().egui_wants_keyboard_input() || self.record.confirm_discard.is_some() {
            return;
        }
        let recording = self
            .record
            .session
            .as_ref()
            .is_some_and(|s| s.snapshot().recording.is_some());
        let pressed = recording_key(ui);
        if let Some(k) = pressed {
            self.recording_action(action(k, recording), driver);
        }
    }

    pub(crate) fn recording_buttons(&mut self, ui: &mut egui::Ui, snap: &Snapshot, driver: Driver) {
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
                self.recording_action(Action::Start, driver);
            }
            if ui
                .add_enabled(recording, big("■ Stop & save"))
                .on_hover_text("Stop and save the episode (→)")
                .clicked()
            {
                self.recording_action(Action::Save, driver);
            }
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(recording, big("✖ Discard"))
                .on_hover_text("Drop the episode being recorded (asks first)")
                .clicked()
            {
                self.record.confirm_discard = Some(false);
            }
            if ui
                .add_enabled(recording, big("↺ Re-record"))
                .on_hover_text("Drop the episode and start again (←, asks first)")
                .clicked()
            {
                self.record.confirm_discard = Some(true);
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
            snap.episodes, self.record.saved
        ));
    }

    pub(crate) fn discard_dialog(&mut self, ui: &mut egui::Ui, driver: Driver) {
        let Some(again) = self.record.confirm_discard else {
            return;
        };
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
        if let Some(d) = decided {
            self.record.confirm_discard = None;
            #[cfg(feature = "ros2")]
            if d && self.record.ros.is_some() {
                self.ros_action(None);
                if again {
                    self.ros_action(Some(true));
                }
                return;
            }
            if d && let Some(s) = &self.record.session {
                s.discard();
                if again {
                    s.start(driver);
                }
            }
        }
    }

    pub(crate) fn streams_table(ui: &mut egui::Ui, snap: &Snapshot) {
        egui::Grid::new("streams")
            .striped(true)
            .num_columns(5)
            .show(ui, |ui| {
                for h in ["stream", "topic", "rate (sim time)", "age", "late steps"] {
                    ui.label(RichText::new(h).strong());
                }
                ui.end_row();
                for s in &snap.streams {
                    ui.label(&s.label);
                    ui.monospace(&s.topic);
                    ui.label(format!("{:.0} Hz", s.rate_hz));
                    let stale = s.age_s > 0.1;
                    let age = format!("{:.0} ms", s.age_s * 1000.0);
                    if stale {
                        ui.colored_label(ui.visuals().warn_fg_color, age);
                    } else {
                        ui.label(age);
                    }
                    ui.label(s.late_steps.to_string());
                    ui.end_row();
                }
            });
    }

    pub(crate) fn record_ui(&mut self, ui: &mut egui::Ui) {
        #[cfg(feature = "ros2")]
        if self.record.ros.is_some() {
            self.ros_keys(ui);
        }
        if self.record.session.is_some() {
            self.recording_keys(ui, Driver::Expert);
        }
        egui::Panel::left("record-controls")
            .resizable(false)
            .exact_size(380.0)
            .show(ui, |ui| {
                ui.heading("Source");
                let busy = self.record.session.is_some() || self.ros_connected();
                ui.add_enabled_ui(!busy, |ui| {
                    ui.horizontal(|ui| {
                        ui.selectable_value(
                            &mut self.record.source,
                            Source::Sim,
                            "Built-in sim robot",
                        );
                        if cfg!(feature = "ros2") {
                            ui.selectable_value(
                                &mut self.record.source,
                                Source::Ros,
                                "ROS 2 robot",
                            );
                        }
                    });
                });
                ui.add_enabled_ui(!busy, |ui| {
                    if self.open.is_none() {
                        egui::Grid::new("rec-new").num_columns(2).show(ui, |ui| {
                            let task_label = ui.label("Task");
                            egui::ComboBox::from_id_salt("rec-task")
                                .selected_text(&self.record.task)
                                .show_ui(ui, |ui| {
                                    for t in dynamac_sim::task_names() {
                                        ui.selectable_value(
                                            &mut self.record.task,
                                            t.to_string(),
                                            *t,
                                        );
                                    }
                                })
                                .response
                                .labelled_by(task_label.id);
                            ui.end_row();
                            let l = ui.label("New dataset");
                            ui.text_edit_singleline(&mut self.record.new_path)
                                .labelled_by(l.id);
                            ui.end_row();
                        });
                    }
                });
                #[cfg(feature = "ros2")]
                if self.record.source == Source::Ros {
                    self.ros_settings_ui(ui);
                    ui.separator();
                    self.ros_status_ui(ui);
                }
                if self.record.source == Source::Sim {
                    ui.label("The task's scripted expert demonstrates.");
                }
                if self.record.source == Source::Sim {
                    ui.add_enabled(
                        self.record.session.is_none(),
                        egui::Slider::new(&mut self.record.speed, 0.5..=10.0)
                            .logarithmic(true)
                            .text("× real time"),
                    );
                    match &self.record.session {
                        None => {
                            if ui.button("Connect to the sim robot").clicked() {
                                self.connect_sim();
                            }
                        }
                        Some(_) => {
                            if ui
                                .button("Disconnect")
                                .on_hover_text(
                                    "Stops the sim robot; an episode in progress is saved",
                                )
                                .clicked()
                            {
                                self.disconnect_sim();
                            }
                        }
                    }
                    ui.separator();
                    let snap = self.record.session.as_ref().map(SimSession::snapshot);
                    if let Some(snap) = &snap {
                        self.recording_buttons(ui, snap, Driver::Expert);
                    }
                }
                ui.separator();
                ui.heading("Checks of saved episodes");
                egui::ScrollArea::vertical().show(ui, |ui| {
                    for v in self.record.verdicts.iter().rev() {
                        let text = v.to_string();
                        if v.ok() {
                            ui.label(text);
                        } else {
                            ui.colored_label(ui.visuals().warn_fg_color, text);
                        }
                    }
                    if self.record.verdicts.is_empty() {
                        ui.weak("Each saved episode is checked against the others here.");
                    }
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            #[cfg(feature = "ros2")]
            if let Some(r) = &self.record.ros {
                ui.heading("Topics");
                Self::ros_topics_ui(ui, r);
                ui.separator();
                let live = r.session.latest_poses();
                let scene = scene_from(&live.ee, &live.gripper, &live.frames);
                let size = ui.available_size();
                view3d::show(ui, &scene, &mut self.record.camera, size, None);
                self.discard_dialog(ui, Driver::Expert);
                return;
            }
            let Some(snap) = self.record.session.as_ref().map(SimSession::snapshot) else {
                ui.weak("Connect to the sim robot to see its streams and the scene.");
                self.discard_dialog(ui, Driver::Expert);
                return;
            };
            ui.heading(format!(
                "Streams · scene {} · t = {:.1} s",
                snap.scene, snap.t
            ));
            Self::streams_table(ui, &snap);
            ui.separator();
            let size = ui.available_size();
            view3d::show(ui, &scene_of(&snap), &mut self.record.camera, size, None);
            self.discard_dialog(ui, Driver::Expert);
        });
    }
}
