//! Record from a ROS 2 robot (feature `ros2`): a topic-map preset, the DDS domain, the live
//! health of every topic (rate, age, drops, with the role each topic plays), and the same
//! start / save / discard buttons and keys as the sim robot. The DDS participant and the
//! episode writer run on the recorder's own threads, so a stalled window loses no message.

use std::path::PathBuf;

use dynamac_recorder::live::DdsOptions;
use dynamac_workflows::record::{RecordSetup, Saved, Session};
use egui::RichText;

use crate::context::StudioContext;
use crate::screens::record::RecordState;

/// A ROS 2 recording session.
#[derive(Debug)]
pub struct RosRecording {
    /// The session.
    pub session: Session,
    /// Its dataset folder.
    pub dataset: PathBuf,
}

impl RecordState {
    /// Subscribes to the preset's topics and opens (or creates) the dataset.
    pub fn connect_ros(&mut self, ctx: &mut StudioContext) {
        let (dataset, task) = match &ctx.open {
            Some(o) => (o.path.clone(), Some(o.loaded.dataset.task.clone())),
            None => (
                PathBuf::from(ctx.recording.new_path.trim()),
                Some(ctx.recording.task.clone()),
            ),
        };
        let setup = RecordSetup {
            dataset: dataset.clone(),
            preset: self.preset.clone(),
            task,
            objects: None,
            rate_hz: dynamac_workflows::sim_data::SIM_RATE_HZ,
            ground_truth: self.ground_truth,
            calibration: None,
            use_sim_time: false,
        };
        let dds = DdsOptions {
            domain_id: self.domain_id,
            loopback_only: self.loopback,
        };
        match Session::open(&setup, dds, &ctx.recording.operator) {
            Ok(session) => {
                ctx.info(format!(
                    "listening on ROS 2 domain {} ({}); recording into {}",
                    self.domain_id,
                    if self.loopback {
                        "loopback"
                    } else {
                        "all interfaces"
                    },
                    dataset.display()
                ));
                self.ros = Some(RosRecording { session, dataset });
            }
            Err(e) => ctx.error(format!("could not start recording from ROS 2: {e}")),
        }
    }

    /// Ends the ROS 2 session; an episode in progress is saved.
    pub fn disconnect_ros(&mut self, ctx: &mut StudioContext) {
        let Some(r) = self.ros.take() else {
            return;
        };
        match r.session.finish() {
            Ok(Some(saved)) => Self::saved_ros(ctx, &r.dataset, saved),
            Ok(None) => {}
            Err(e) => ctx.error(e.to_string()),
        }
    }

    fn saved_ros(ctx: &mut StudioContext, dataset: &std::path::Path, saved: Saved) {
        match saved {
            Saved::Episode(s) => {
                ctx.recording.saved += 1;
                match dynamac_workflows::check::check_saved(dataset, &s.entry.file) {
                    Ok(v) => {
                        ctx.info(v.to_string());
                        ctx.recording.verdicts.push(v);
                    }
                    Err(e) => ctx.error(format!("could not check {}: {e}", s.entry.file)),
                }
                let p = dataset.to_path_buf();
                ctx.open_dataset(&p);
            }
            Saved::Discarded { path, silent } => ctx.error(format!(
                "episode discarded to {}: required topics silent: {}",
                path.display(),
                silent.join(", ")
            )),
        }
    }

    /// Start (`Some(true)`), save (`Some(false)`) or drop (`None`) an episode.
    pub(crate) fn ros_action(&mut self, ctx: &mut StudioContext, what: Option<bool>) {
        let Some(r) = self.ros.as_mut() else {
            return;
        };
        let dataset = r.dataset.clone();
        match what {
            Some(true) => {
                if let Err(e) = r.session.start_episode() {
                    ctx.error(e.to_string());
                }
            }
            Some(false) => match r.session.save() {
                Ok(saved) => Self::saved_ros(ctx, &dataset, saved),
                Err(e) => ctx.error(e.to_string()),
            },
            None => match r.session.discard() {
                Ok(Some(f)) => ctx.info(format!("{f} discarded")),
                Ok(None) => {}
                Err(e) => ctx.error(e.to_string()),
            },
        }
    }

    pub(crate) fn ros_settings_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let connected = self.ros.is_some();
        egui::Grid::new("ros-settings")
            .num_columns(2)
            .show(ui, |ui| {
                ui.label("Preset");
                ui.add_enabled_ui(!connected, |ui| {
                    egui::ComboBox::from_id_salt("ros-preset")
                        .selected_text(&self.preset)
                        .show_ui(ui, |ui| {
                            for p in dynamac_recorder::Preset::builtin_names() {
                                ui.selectable_value(&mut self.preset, p.to_string(), p);
                            }
                        });
                });
                ui.end_row();
                ui.label("Domain");
                ui.add_enabled(
                    !connected,
                    egui::DragValue::new(&mut self.domain_id).range(0..=232),
                )
                .on_hover_text("ROS_DOMAIN_ID");
                ui.end_row();
            });
        ui.add_enabled(
            !connected,
            egui::Checkbox::new(
                &mut self.loopback,
                "loopback only (a robot on this machine)",
            ),
        );
        ui.add_enabled(
            !connected,
            egui::Checkbox::new(&mut self.ground_truth, "record a simulator's ground truth"),
        );
        if connected {
            if ui
                .button("Disconnect")
                .on_hover_text("An episode in progress is saved")
                .clicked()
            {
                self.disconnect_ros(ctx);
            }
        } else if ui.button("Connect to ROS 2").clicked() {
            self.connect_ros(ctx);
        }
    }

    pub(crate) fn ros_status_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let Some(r) = &self.ros else { return };
        let h = r.session.health();
        let episodes = r.session.dataset().episodes().len();
        let recording = h.recording;
        let big = |t: &str| {
            egui::Button::new(RichText::new(t).size(20.0)).min_size(egui::vec2(150.0, 44.0))
        };
        let mut act: Option<Option<bool>> = None;
        ui.horizontal(|ui| {
            if ui
                .add_enabled(!recording, big("● Start"))
                .on_hover_text("Start an episode (Space)")
                .clicked()
            {
                act = Some(Some(true));
            }
            if ui
                .add_enabled(recording, big("■ Stop & save"))
                .on_hover_text("Stop and save the episode (→)")
                .clicked()
            {
                act = Some(Some(false));
            }
        });
        if ui
            .add_enabled(recording, big("✖ Discard"))
            .on_hover_text("Drop the episode being recorded (asks first)")
            .clicked()
        {
            ctx.recording.confirm_discard = Some(false);
        }
        let state = if recording {
            RichText::new(format!(
                "● REC {:.1} s",
                h.episode_elapsed.map_or(0.0, |d| d.as_secs_f64())
            ))
            .color(egui::Color32::from_rgb(220, 60, 60))
        } else {
            RichText::new("idle: press Space to start")
        };
        ui.label(state.size(16.0));
        ui.label(format!(
            "episode counter: {} in the dataset · {} saved this session",
            episodes, ctx.recording.saved
        ));
        if let Some(e) = &h.write_error {
            ui.colored_label(ui.visuals().error_fg_color, format!("writing: {e}"));
        }
        if let Some(a) = act {
            self.ros_action(ctx, a);
        }
    }

    pub(crate) fn ros_topics_ui(ui: &mut egui::Ui, r: &RosRecording) {
        let h = r.session.health();
        egui::Grid::new("ros-topics")
            .striped(true)
            .num_columns(5)
            .show(ui, |ui| {
                for head in ["role", "topic", "rate", "age", "drops"] {
                    ui.label(RichText::new(head).strong());
                }
                ui.end_row();
                for t in &h.topics {
                    ui.label(t.roles.join(", "));
                    ui.monospace(&t.topic);
                    ui.label(format!("{:.0} Hz", t.rate_hz));
                    match t.newest_age {
                        Some(a) if a.as_secs_f64() > 0.1 => {
                            ui.colored_label(
                                ui.visuals().warn_fg_color,
                                format!("{:.0} ms", a.as_secs_f64() * 1000.0),
                            );
                        }
                        Some(a) => {
                            ui.label(format!("{:.0} ms", a.as_secs_f64() * 1000.0));
                        }
                        None if t.required => {
                            ui.colored_label(ui.visuals().error_fg_color, "silent");
                        }
                        None => {
                            ui.label("—");
                        }
                    }
                    ui.label(t.drops.to_string());
                    ui.end_row();
                }
            });
    }
}
