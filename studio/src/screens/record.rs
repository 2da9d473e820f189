//! Record: episodes from the built-in sim robot (its scripted expert demonstrates), with big
//! start / save / discard / re-record buttons and LeRobot's keys, the live rate and age of
//! every stream, a live 3D view, and the check of each saved episode against the others.
//!
//! The sim robot, where episodes go and what was saved are shared with the Teleoperate
//! screen (`crate::recording`, in the context); this screen owns the choice of source and the
//! ROS 2 session.

use dynamac_sim::Driver;
use dynamac_workflows::sim_session::{SimSession, Snapshot};
use egui::RichText;

use crate::app::arm_color;
use crate::context::StudioContext;
use crate::screens::Screen;
use crate::view3d::{self, Gripper, Scene};

/// Where episodes come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The built-in sim robot (its scripted expert demonstrates).
    Sim,
    /// A robot on ROS 2 (feature `ros2`).
    Ros,
}

/// State of the Record screen.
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
        }
    }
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

impl Screen for RecordState {
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        self.record_ui(ui, ctx);
    }

    fn live(&self) -> bool {
        self.ros_connected()
    }

    /// An episode in progress on ROS 2 is saved.
    fn shut_down(&mut self, _ctx: &mut StudioContext) {
        #[cfg(feature = "ros2")]
        self.disconnect_ros(_ctx);
    }
}

impl RecordState {
    /// Whether a ROS 2 session is open.
    pub fn ros_connected(&self) -> bool {
        #[cfg(feature = "ros2")]
        {
            self.ros.is_some()
        }
        #[cfg(not(feature = "ros2"))]
        {
            false
        }
    }

    #[cfg(feature = "ros2")]
    fn ros_keys(&mut self, ui: &egui::Ui, ctx: &mut StudioContext) {
        use dynamac_workflows::keys::{Action, action};
        if ui.ctx().egui_wants_keyboard_input() || ctx.recording.confirm_discard.is_some() {
            return;
        }
        let recording = self.ros.as_ref().is_some_and(|r| r.session.is_recording());
        let pressed = crate::recording::recording_key(ui);
        match pressed.map(|k| action(k, recording)) {
            Some(Action::Start) => self.ros_action(ctx, Some(true)),
            Some(Action::Save) => self.ros_action(ctx, Some(false)),
            Some(Action::Rerecord) => ctx.recording.confirm_discard = Some(true),
            _ => {}
        }
    }

    /// The discard dialog; a confirmed discard drops the episode of the source recording.
    fn discard_dialog(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let Some(again) = ctx.recording.discard_dialog(ui) else {
            return;
        };
        #[cfg(feature = "ros2")]
        if self.ros.is_some() {
            self.ros_action(ctx, None);
            if again {
                self.ros_action(ctx, Some(true));
            }
            return;
        }
        ctx.recording.discard_sim(again, Driver::Expert);
    }

    fn streams_table(ui: &mut egui::Ui, snap: &Snapshot) {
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

    fn record_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        #[cfg(feature = "ros2")]
        if self.ros.is_some() {
            self.ros_keys(ui, ctx);
        }
        if ctx.recording.sim.is_some() {
            ctx.recording.keys(ui, Driver::Expert);
        }
        egui::Panel::left("record-controls")
            .resizable(false)
            .exact_size(380.0)
            .show(ui, |ui| {
                ui.heading("Source");
                let busy = ctx.recording.sim.is_some() || self.ros_connected();
                ui.add_enabled_ui(!busy, |ui| {
                    ui.horizontal(|ui| {
                        ui.selectable_value(&mut self.source, Source::Sim, "Built-in sim robot");
                        if cfg!(feature = "ros2") {
                            ui.selectable_value(&mut self.source, Source::Ros, "ROS 2 robot");
                        }
                    });
                });
                ui.add_enabled_ui(!busy, |ui| {
                    if ctx.open.is_none() {
                        let rec = &mut ctx.recording;
                        egui::Grid::new("rec-new").num_columns(2).show(ui, |ui| {
                            let task_label = ui.label("Task");
                            egui::ComboBox::from_id_salt("rec-task")
                                .selected_text(&rec.task)
                                .show_ui(ui, |ui| {
                                    for t in dynamac_sim::task_names() {
                                        ui.selectable_value(&mut rec.task, t.to_string(), *t);
                                    }
                                })
                                .response
                                .labelled_by(task_label.id);
                            ui.end_row();
                            let l = ui.label("New dataset");
                            ui.text_edit_singleline(&mut rec.new_path).labelled_by(l.id);
                            ui.end_row();
                        });
                    }
                });
                #[cfg(feature = "ros2")]
                if self.source == Source::Ros {
                    self.ros_settings_ui(ui, ctx);
                    ui.separator();
                    self.ros_status_ui(ui, ctx);
                }
                if self.source == Source::Sim {
                    ui.label("The task's scripted expert demonstrates.");
                }
                if self.source == Source::Sim {
                    ui.add_enabled(
                        ctx.recording.sim.is_none(),
                        egui::Slider::new(&mut ctx.recording.speed, 0.5..=10.0)
                            .logarithmic(true)
                            .text("× real time"),
                    );
                    match &ctx.recording.sim {
                        None => {
                            if ui.button("Connect to the sim robot").clicked() {
                                ctx.connect_sim();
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
                                ctx.disconnect_sim();
                            }
                        }
                    }
                    ui.separator();
                    let snap = ctx.recording.sim.as_ref().map(SimSession::snapshot);
                    if let Some(snap) = &snap {
                        ctx.recording.buttons(ui, snap, Driver::Expert);
                    }
                }
                ui.separator();
                ui.heading("Checks of saved episodes");
                egui::ScrollArea::vertical().show(ui, |ui| {
                    for v in ctx.recording.verdicts.iter().rev() {
                        let text = v.to_string();
                        if v.ok() {
                            ui.label(text);
                        } else {
                            ui.colored_label(ui.visuals().warn_fg_color, text);
                        }
                    }
                    if ctx.recording.verdicts.is_empty() {
                        ui.weak("Each saved episode is checked against the others here.");
                    }
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            #[cfg(feature = "ros2")]
            if let Some(r) = &self.ros {
                ui.heading("Topics");
                Self::ros_topics_ui(ui, r);
                ui.separator();
                let live = r.session.latest_poses();
                let scene = scene_from(&live.ee, &live.gripper, &live.frames);
                let size = ui.available_size();
                view3d::show(ui, &scene, &mut ctx.recording.camera, size, None);
                self.discard_dialog(ui, ctx);
                return;
            }
            let Some(snap) = ctx.recording.sim.as_ref().map(SimSession::snapshot) else {
                ui.weak("Connect to the sim robot to see its streams and the scene.");
                self.discard_dialog(ui, ctx);
                return;
            };
            ui.heading(format!(
                "Streams · scene {} · t = {:.1} s",
                snap.scene, snap.t
            ));
            Self::streams_table(ui, &snap);
            ui.separator();
            let size = ui.available_size();
            view3d::show(ui, &scene_of(&snap), &mut ctx.recording.camera, size, None);
            self.discard_dialog(ui, ctx);
        });
    }
}
