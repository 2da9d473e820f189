//! Teleoperate: drive either arm of the sim robot from the keyboard or by dragging in the 3D
//! view, behind a deadman, and record while doing so; demos made this way train like
//! kinesthetic ones.
//!
//! Input becomes targets in `dynamac_workflows::teleop` on the sim robot's thread, at the
//! control rate, through the safety layer (`dynamac-safety`); input older than 100 ms counts
//! as released, so a stalled window stops the arm. With feature `ros2` the same input drives
//! real arms (or `dynamac sim-robot --closed-loop`) over ROS 2 through `dynamac teleop`'s
//! session: nothing moves until Start, stops are latched until Restart.

use dynamac_sim::Driver;
use dynamac_workflows::teleop::{CommandFrame, Teleop, TeleopInput};
use nalgebra::Vector3;

use crate::context::StudioContext;
use crate::screens::Screen;
use crate::screens::record::scene_of;
use crate::view3d;

/// State of the Teleoperate screen.
#[derive(Debug)]
pub struct TeleopState {
    /// Arm driven.
    pub arm: String,
    /// Axes of the input.
    pub frame: CommandFrame,
    /// Speed scaling in (0, 1].
    pub speed_scale: f64,
    /// Gripper command (open).
    pub gripper_open: bool,
    /// The settings the sim robot was last given.
    sent: Option<(String, CommandFrame, f64)>,
    /// A world-space drag of the gizmo this frame, metres.
    drag: Vector3<f64>,
    /// The last input sent.
    pub last_input: TeleopInput,
    /// The gamepad subsystem, opened on first use (feature `gamepad`).
    #[cfg(feature = "gamepad")]
    pad: Option<Result<crate::gamepad::Pad, String>>,
    /// What the gamepad line says.
    pub pad_status: String,
    /// Real arms over ROS 2 (feature `ros2`), when connected.
    #[cfg(feature = "ros2")]
    pub ros: Option<crate::screens::teleop_ros::RosTeleop>,
    /// Preset of the ROS 2 arms.
    #[cfg(feature = "ros2")]
    pub ros_preset: String,
    /// ROS 2 domain.
    #[cfg(feature = "ros2")]
    pub ros_domain: u16,
    /// Loopback only (a sim robot on this machine).
    #[cfg(feature = "ros2")]
    pub ros_loopback: bool,
    /// The settings the ROS 2 session was last given.
    #[cfg(feature = "ros2")]
    ros_sent: Option<(CommandFrame, f64)>,
}

impl Default for TeleopState {
    fn default() -> Self {
        Self {
            arm: "left".into(),
            frame: CommandFrame::World,
            speed_scale: 0.5,
            gripper_open: true,
            sent: None,
            drag: Vector3::zeros(),
            last_input: TeleopInput::default(),
            #[cfg(feature = "gamepad")]
            pad: None,
            pad_status: if cfg!(feature = "gamepad") {
                "gamepad: none connected".into()
            } else {
                "gamepad: not in this build (feature `gamepad`)".into()
            },
            #[cfg(feature = "ros2")]
            ros: None,
            #[cfg(feature = "ros2")]
            ros_preset: "franka-bimanual".into(),
            #[cfg(feature = "ros2")]
            ros_domain: 0,
            #[cfg(feature = "ros2")]
            ros_loopback: false,
            #[cfg(feature = "ros2")]
            ros_sent: None,
        }
    }
}

impl Screen for TeleopState {
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        self.teleop_ui(ui, ctx);
    }

    /// Ends the ROS 2 session, if any (the sim robot is the context's).
    fn shut_down(&mut self, _ctx: &mut StudioContext) {
        #[cfg(feature = "ros2")]
        if let Some(mut r) = self.ros.take() {
            r.shut_down();
        }
    }
}

/// Held keys → input. The deadman is Shift.
fn keyboard_input(i: &egui::InputState) -> TeleopInput {
    let axis = |pos: egui::Key, neg: egui::Key| -> f64 {
        f64::from(u8::from(i.key_down(pos))) - f64::from(u8::from(i.key_down(neg)))
    };
    use egui::Key as K;
    TeleopInput {
        deadman: i.modifiers.shift,
        linear: Vector3::new(axis(K::W, K::S), axis(K::A, K::D), axis(K::R, K::F)),
        angular: Vector3::new(axis(K::L, K::J), axis(K::I, K::K), axis(K::Q, K::E)),
        gripper_open: None,
    }
}

impl TeleopState {
    fn teleop_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        // One snapshot of the sim robot for the whole frame.
        let snap = ctx.recording.sim.as_ref().map(|s| s.snapshot());
        let arms: Vec<String> = snap
            .as_ref()
            .map(|s| s.ee.keys().cloned().collect())
            .unwrap_or_default();
        if !arms.is_empty() && !arms.contains(&self.arm) {
            self.arm = arms[0].clone();
        }
        // Settings and input go to the sim robot's thread every frame.
        let typing = ui.ctx().egui_wants_keyboard_input();
        let mut input = if typing {
            TeleopInput::default()
        } else {
            ui.input(keyboard_input)
        };
        if !typing {
            ui.input_mut(|i| {
                if i.consume_key(egui::Modifiers::NONE, egui::Key::O) {
                    self.gripper_open = true;
                }
                if i.consume_key(egui::Modifiers::NONE, egui::Key::C) {
                    self.gripper_open = false;
                }
                if i.consume_key(egui::Modifiers::NONE, egui::Key::T) {
                    self.frame = match self.frame {
                        CommandFrame::World => CommandFrame::Tool,
                        CommandFrame::Tool => CommandFrame::World,
                    };
                }
                if i.consume_key(egui::Modifiers::NONE, egui::Key::Plus)
                    || i.consume_key(egui::Modifiers::NONE, egui::Key::Equals)
                {
                    self.speed_scale = (self.speed_scale * 1.25).min(1.0);
                }
                if i.consume_key(egui::Modifiers::NONE, egui::Key::Minus) {
                    self.speed_scale = (self.speed_scale / 1.25).max(0.05);
                }
            });
        }
        #[cfg(feature = "gamepad")]
        if ctx.recording.sim.is_some() {
            let pad = self.pad.get_or_insert_with(crate::gamepad::Pad::new);
            match pad {
                Ok(pad) => match pad.state() {
                    Some((name, state)) => {
                        self.pad_status =
                            format!("gamepad: {name} (hold LB to move; A open, B close)");
                        let pad_input = crate::gamepad::input_of(&state);
                        if let Some(open) = pad_input.gripper_open {
                            self.gripper_open = open;
                        }
                        if pad_input.deadman {
                            input = pad_input;
                        }
                    }
                    None => self.pad_status = "gamepad: none connected".into(),
                },
                Err(e) => self.pad_status = e.clone(),
            }
        }
        if self.drag.norm() > 0.0 {
            // A gizmo drag moves the target at the speed the hand moved, within the limits.
            let dt = ui.input(|i| i.stable_dt).max(1e-3) as f64;
            let top = 0.25 * self.speed_scale.max(1e-3);
            input.linear = (self.drag / dt / top).map(|x| x.clamp(-1.0, 1.0));
            input.deadman = true;
            self.drag = Vector3::zeros();
        }
        input.gripper_open = Some(self.gripper_open);
        #[cfg(feature = "ros2")]
        let ros_driving = self.drive_ros(ui, ctx, input);
        #[cfg(not(feature = "ros2"))]
        let ros_driving = false;
        if ros_driving {
            self.sent = None;
        } else if let Some(s) = &ctx.recording.sim {
            let want = (self.arm.clone(), self.frame, self.speed_scale);
            if self.sent.as_ref() != Some(&want) {
                let mut t = Teleop::new(&want.0);
                t.frame = want.1;
                t.speed_scale = want.2;
                s.set_teleop(t);
                self.sent = Some(want);
            }
            s.input(input);
            ctx.recording.keys(ui, Driver::Teleop);
        } else {
            self.sent = None;
        }
        self.last_input = input;

        egui::Panel::left("teleop-controls")
            .resizable(false)
            .exact_size(380.0)
            .show(ui, |ui| {
                ui.heading("Sim robot");
                match &ctx.recording.sim {
                    None => {
                        ui.label("Teleoperate the built-in sim robot and record what you do.");
                        if ui.button("Connect to the sim robot").clicked() {
                            ctx.connect_sim();
                        }
                    }
                    Some(_) => {
                        if ui.button("Disconnect").clicked() {
                            ctx.disconnect_sim();
                        }
                    }
                }
                #[cfg(feature = "ros2")]
                self.ros_panel(ui);
                #[cfg(not(feature = "ros2"))]
                ui.weak("Real arms: with feature `ros2` (or `dynamac teleop` from a terminal).");
                ui.separator();
                ui.heading("Input");
                egui::Grid::new("teleop-settings")
                    .num_columns(2)
                    .show(ui, |ui| {
                        let arm_label = ui.label("Arm");
                        egui::ComboBox::from_id_salt("teleop-arm")
                            .selected_text(&self.arm)
                            .show_ui(ui, |ui| {
                                for a in &arms {
                                    ui.selectable_value(&mut self.arm, a.clone(), a);
                                }
                            })
                            .response
                            .labelled_by(arm_label.id);
                        ui.end_row();
                        ui.label("Command frame");
                        ui.horizontal(|ui| {
                            ui.selectable_value(&mut self.frame, CommandFrame::World, "world")
                                .on_hover_text("Keys move along world axes (T toggles)");
                            ui.selectable_value(&mut self.frame, CommandFrame::Tool, "tool")
                                .on_hover_text("Keys move along the tool's axes (T toggles)");
                        });
                        ui.end_row();
                        ui.label("Speed");
                        ui.add(
                            egui::Slider::new(&mut self.speed_scale, 0.05..=1.0)
                                .text("× top")
                                .fixed_decimals(2),
                        )
                        .on_hover_text(
                            "Fraction of the top speed, 0.25 m/s and 0.5 rad/s (+ / − change it)",
                        );
                        ui.end_row();
                        ui.label("Gripper");
                        ui.horizontal(|ui| {
                            ui.selectable_value(&mut self.gripper_open, true, "open")
                                .on_hover_text("O");
                            ui.selectable_value(&mut self.gripper_open, false, "closed")
                                .on_hover_text("C");
                        });
                        ui.end_row();
                    });
                let enabled = snap.as_ref().is_some_and(|s| s.teleop_enabled);
                if enabled {
                    ui.colored_label(egui::Color32::from_rgb(60, 180, 60), "deadman held: moving");
                } else {
                    ui.label("deadman released: the arm holds (hold Shift to move)");
                }
                ui.label(
                    "Keys: W/S x, A/D y, R/F z; J/L roll, I/K pitch, Q/E yaw; O/C gripper; \
                     Shift-drag in the view moves the target.",
                );
                ui.weak(&self.pad_status);
                ui.separator();
                if let Some(snap) = &snap {
                    ctx.recording.buttons(ui, snap, Driver::Teleop);
                }
            });
        egui::CentralPanel::default().show(ui, |ui| {
            let Some(snap) = &snap else {
                ui.weak("Connect to the sim robot to drive it.");
                return;
            };
            let mut scene = scene_of(snap);
            if let Some(p) = snap.ee.get(&self.arm) {
                scene.marker = Some((*p, format!("driving {}", self.arm)));
            }
            let size = ui.available_size();
            let mut drag = Vector3::zeros();
            let mut on_drag = |d: Vector3<f64>| drag += d;
            view3d::show(
                ui,
                &scene,
                &mut ctx.recording.camera,
                size,
                Some(&mut on_drag),
            );
            self.drag += drag;
            if let Some(again) = ctx.recording.discard_dialog(ui) {
                ctx.recording.discard_sim(again, Driver::Teleop);
            }
        });
    }
}

#[cfg(feature = "ros2")]
impl TeleopState {
    /// Sends this frame's input to the ROS 2 session; whether one is driving.
    fn drive_ros(&mut self, ui: &egui::Ui, ctx: &mut StudioContext, input: TeleopInput) -> bool {
        use dynamac_workflows::keys::Key;
        use dynamac_workflows::teleop_node::TeleopEvent;
        let Some(r) = self.ros.as_mut() else {
            return false;
        };
        if r.poll_ended() {
            let why = r.ended.clone().unwrap_or_default();
            ctx.error(format!("ROS 2 teleoperation: {why}"));
            self.ros = None;
            return false;
        }
        let want = (self.frame, self.speed_scale);
        if self.ros_sent != Some(want) {
            r.send(TeleopEvent::Settings {
                frame: want.0,
                speed_scale: want.1,
            });
            self.ros_sent = Some(want);
        }
        r.send(TeleopEvent::Input(input));
        let keys: Vec<Key> = ui.input_mut(|i| {
            [
                (egui::Key::Space, Key::Space),
                (egui::Key::ArrowRight, Key::Right),
                (egui::Key::ArrowLeft, Key::Left),
            ]
            .into_iter()
            .filter(|(k, _)| i.consume_key(egui::Modifiers::NONE, *k))
            .map(|(_, key)| key)
            .collect()
        });
        for k in keys {
            r.send(TeleopEvent::Record(k));
        }
        let msgs = r.take_messages();
        for m in msgs {
            ctx.info(m);
        }
        true
    }

    /// The "Real arms (ROS 2)" part of the controls: connect, the gate, the state.
    fn ros_panel(&mut self, ui: &mut egui::Ui) {
        use dynamac_safety::GateCommand;
        use dynamac_workflows::teleop_node::TeleopEvent;
        ui.separator();
        ui.heading("Real arms (ROS 2)");
        match &self.ros {
            None => {
                egui::Grid::new("teleop-ros").num_columns(2).show(ui, |ui| {
                    let l = ui.label("Preset");
                    egui::ComboBox::from_id_salt("teleop-ros-preset")
                        .selected_text(&self.ros_preset)
                        .show_ui(ui, |ui| {
                            for p in dynamac_recorder::Preset::builtin_names() {
                                ui.selectable_value(&mut self.ros_preset, p.into(), p);
                            }
                        })
                        .response
                        .labelled_by(l.id);
                    ui.end_row();
                    let l = ui.label("Domain");
                    ui.add(egui::DragValue::new(&mut self.ros_domain).range(0..=232))
                        .labelled_by(l.id);
                    ui.end_row();
                    ui.label("Network");
                    ui.checkbox(&mut self.ros_loopback, "loopback only");
                    ui.end_row();
                });
                if ui
                    .button("Connect to ROS 2 arms")
                    .on_hover_text(
                        "Drive the selected arm through the safety layer: nothing moves until Start",
                    )
                    .clicked()
                {
                    let dds = dynamac_recorder::live::DdsOptions {
                        domain_id: self.ros_domain,
                        loopback_only: self.ros_loopback,
                    };
                    self.ros = Some(crate::screens::teleop_ros::RosTeleop::connect(
                        &self.ros_preset,
                        &self.arm,
                        dds,
                        None,
                    ));
                    self.ros_sent = None;
                }
            }
            Some(r) => {
                let status = r.status();
                ui.label(format!("{} · arm {}", r.preset, r.arm));
                match &status {
                    Some(s) => {
                        let color = if s.state.starts_with("running") {
                            egui::Color32::from_rgb(60, 180, 60)
                        } else if s.state.starts_with("stopped") || s.state.starts_with("holding") {
                            egui::Color32::from_rgb(220, 80, 60)
                        } else {
                            ui.visuals().text_color()
                        };
                        ui.colored_label(color, &s.state);
                        ui.label(if s.enabled {
                            "deadman held: moving"
                        } else {
                            "deadman released: the arm holds"
                        });
                    }
                    None => {
                        ui.label("connecting…");
                    }
                }
                let mut gate = None;
                ui.horizontal(|ui| {
                    if ui
                        .button("Start")
                        .on_hover_text("Let the arm move")
                        .clicked()
                    {
                        gate = Some(GateCommand::Start);
                    }
                    if ui
                        .button("Pause")
                        .on_hover_text("Hold; Start resumes")
                        .clicked()
                    {
                        gate = Some(GateCommand::Pause);
                    }
                    if ui
                        .button("Stop")
                        .on_hover_text("Hold, latched until Restart")
                        .clicked()
                    {
                        gate = Some(GateCommand::Stop);
                    }
                    if ui
                        .button("Restart")
                        .on_hover_text("Clear a latched stop (then Start)")
                        .clicked()
                    {
                        gate = Some(GateCommand::Restart);
                    }
                });
                if let Some(c) = gate {
                    r.send(TeleopEvent::Gate(c));
                }
                if ui.button("Disconnect ROS 2").clicked()
                    && let Some(mut r) = self.ros.take()
                {
                    r.shut_down();
                }
            }
        }
    }
}
