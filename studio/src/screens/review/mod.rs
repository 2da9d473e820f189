//! Review: the paper's Fig. 3 and Fig. 5, live. Per arm a skill timeline whose boundaries are
//! dragged (written to `annotations.toml`), `M_t` per frame on a log axis with the τ_M line
//! and linked skills shaded, ω bars of a skill with the τ_ω line, sliders that recompute, a
//! menu per frame to force or suppress a link or to pin or exclude it, and one demo cursor
//! moved by a scrubber through every plot and the 3D view.
//!
//! The parts are submodules: `timeline` (skills per demo, boundaries to drag), `m_plot`,
//! `omega` (the ω chart), `scene` (the 3D view), `camera` (camera frames), `settings` (the
//! left panel: sliders and the frames' decisions).
//!
//! Every recompute is `Reviewer::review` on a background thread; the reviewer keeps the
//! streams whose local poses did not change, so a slider move refits almost nothing.

use std::sync::Arc;

use dynamac_annotator::annotations::Editor;
use dynamac_annotator::pictures::Picture;
use dynamac_annotator::review::{Review, Reviewer};
use dynamac_trainer::overrides::BoundaryEdit;
use dynamac_trainer::{TrainConfig, TrainReport};
use egui::{RichText, Vec2};

use crate::app::{Studio, arm_color};
use crate::jobs::Job;
use crate::labels::Drawn;
use crate::palette::FramePalette;
use crate::view3d::{self, Camera};

mod camera;
mod m_plot;
mod omega;
mod scene;
mod settings;
mod timeline;

/// Points per curve drawn (curves are decimated to this, keeping extremes).
const CURVE_POINTS: usize = 600;

/// The camera frames of one demo: (demo index, frames).
pub type DemoPictures = (usize, Vec<Picture>);

/// State of the Review screen.
#[derive(Debug)]
pub struct ReviewState {
    /// τ_M, the link threshold on `M_t` (m / rad).
    pub tau_m: f64,
    /// τ_ω, the selection threshold on relative precision.
    pub tau_omega: f64,
    /// Also split skills at end-effector speed minima.
    pub speed_minima: bool,
    /// Shortest skill, seconds.
    pub min_skill_duration: f64,
    /// The review being computed.
    pub job: Option<Job<Result<(Review, TrainReport), String>>>,
    /// A recompute is wanted (settings or annotations changed).
    pub pending: bool,
    /// The latest review.
    pub review: Option<Review>,
    /// Arm shown (index into the review's arms).
    pub arm: usize,
    /// Skill whose ω bars and frame decisions are shown.
    pub skill: usize,
    /// Demo under the cursor (index into the review's episodes).
    pub demo: usize,
    /// Cursor time in that demo, seconds.
    pub cursor_t: f64,
    /// A boundary being dragged: (demo, boundary index, time now).
    pub dragging: Option<(usize, usize, f64)>,
    /// Camera frames of one demo (demo index, frames), for datasets with cameras.
    pub pictures: Option<DemoPictures>,
    /// Camera frames being read.
    pub pictures_job: Option<Job<Result<DemoPictures, String>>>,
    /// Each frame of the review its colour.
    pub palette: FramePalette,
    /// The text labels the last frame drew in the M plot's lanes and the ω chart, with the
    /// area each had to stay in: tests check that none overlaps or is clipped.
    pub labels: Vec<Drawn>,
    m_transform: Option<egui_plot::PlotTransform>,
    texture: Option<camera::Shown>,
    reviewer: Arc<Reviewer>,
    camera: Camera,
}

impl Default for ReviewState {
    fn default() -> Self {
        let d = TrainConfig::default();
        Self {
            tau_m: d.links.tau_m,
            tau_omega: d.tau_omega,
            speed_minima: d.segmentation.speed_minima,
            min_skill_duration: d.segmentation.min_skill_duration,
            job: None,
            pending: false,
            review: None,
            arm: 0,
            skill: 0,
            demo: 0,
            cursor_t: 0.0,
            dragging: None,
            pictures: None,
            pictures_job: None,
            palette: FramePalette::default(),
            labels: Vec::new(),
            m_transform: None,
            texture: None,
            reviewer: Arc::new(Reviewer::new()),
            camera: Camera::default(),
        }
    }
}

impl ReviewState {
    /// The training configuration the sliders give for a dataset at `rate_hz` (Train uses it
    /// too, so the model is the one reviewed).
    pub fn config_for(&self, rate_hz: f64) -> TrainConfig {
        let mut cfg = TrainConfig {
            rate_hz,
            ..TrainConfig::default()
        };
        cfg.links.tau_m = self.tau_m;
        cfg.tau_omega = self.tau_omega;
        cfg.segmentation.speed_minima = self.speed_minima;
        cfg.segmentation.min_skill_duration = self.min_skill_duration;
        cfg
    }
}

impl Studio {
    /// Asks for a recompute of the review (it runs when the current one ends).
    pub fn request_review(&mut self) {
        self.review.pending = true;
    }

    pub(crate) fn poll_review(&mut self) {
        if let Some(job) = self.review.job.as_mut()
            && let Some(r) = job.poll()
        {
            self.review.job = None;
            match r {
                Ok((review, _)) => {
                    let arms = review.arms.len().max(1);
                    self.review.arm = self.review.arm.min(arms - 1);
                    self.review.demo = self
                        .review
                        .demo
                        .min(review.episodes.len().saturating_sub(1));
                    self.review.palette = FramePalette::of_review(&review);
                    self.review.review = Some(review);
                }
                Err(e) => self.error(format!("review: {e}")),
            }
        }
        if self.review.pending && self.review.job.is_none() && self.opening.is_none() {
            self.review.pending = false;
            let Some(o) = &self.open else { return };
            if o.loaded.dataset.demos.is_empty() {
                return;
            }
            let dataset = o.loaded.dataset.clone();
            let episodes = o.loaded.episodes.clone();
            let overrides = o.loaded.overrides.clone();
            let excluded = o.loaded.excluded();
            let cfg = self.review.config_for(dataset.rate_hz);
            let reviewer = Arc::clone(&self.review.reviewer);
            let ctx = self.ctx.clone();
            self.review.job = Some(Job::spawn(
                "reviewing",
                move || ctx.request_repaint(),
                move |control| {
                    let (mut review, report) = reviewer
                        .review(&dataset, &episodes, &overrides, &cfg, control)
                        .map_err(|e| e.to_string())?;
                    review.excluded = excluded;
                    Ok((review, report))
                },
            ));
        }
    }

    /// Reads the camera frames of the demo under the cursor (off the UI thread) when the
    /// dataset has cameras.
    /// Writes one edit of `annotations.toml` (checked, then saved atomically) and recomputes.
    fn annotate(&mut self, what: &str, edit: impl FnOnce(&mut Editor) -> Result<(), String>) {
        let Some(o) = self.open.as_mut() else { return };
        let path = o.loaded.dir.annotations_path();
        let result = Editor::open(&path)
            .map_err(|e| e.to_string())
            .and_then(|mut ed| {
                edit(&mut ed)?;
                ed.save(&o.loaded.context).map_err(|e| e.to_string())
            });
        match result {
            Ok(resolved) => {
                let in_place = o.loaded.reannotate(resolved);
                let p = o.path.clone();
                self.info(format!("{what} (saved {})", path.display()));
                if in_place {
                    self.request_review();
                } else {
                    self.open_dataset(&p);
                }
            }
            Err(e) => self.error(format!("{what}: {e}")),
        }
    }

    /// Moves a boundary of `episode` for `arm` from `from` to `to` seconds.
    pub fn move_boundary(&mut self, episode: &str, arm: &str, from: f64, to: f64) {
        let (episode, arm) = (episode.to_string(), arm.to_string());
        self.annotate(
            &format!("{arm} boundary of {episode} moved {from:.2} s → {to:.2} s"),
            |ed| {
                ed.edit_boundary(&episode, &arm, &BoundaryEdit::Move { from, to })
                    .map_err(|e| e.to_string())
            },
        );
    }

    /// Sets (`Some`) or clears a link decision.
    pub fn decide_link(&mut self, arm: &str, skill: usize, frame: &str, linked: Option<bool>) {
        let (a, f) = (arm.to_string(), frame.to_string());
        let what = match linked {
            Some(true) => format!("{arm} skill {skill}: link to {frame} forced"),
            Some(false) => format!("{arm} skill {skill}: link to {frame} suppressed"),
            None => format!("{arm} skill {skill}: link to {frame} decided by training"),
        };
        self.annotate(&what, |ed| {
            match linked {
                Some(l) => ed.set_link(&a, skill, &f, l),
                None => ed.clear_link(&a, skill, &f).map(|_| ()),
            }
            .map_err(|e| e.to_string())
        });
    }

    /// Pins (`Some(true)`), excludes (`Some(false)`) or frees a frame.
    pub fn decide_frame(&mut self, arm: &str, skill: usize, frame: &str, selected: Option<bool>) {
        let (a, f) = (arm.to_string(), frame.to_string());
        let what = match selected {
            Some(true) => format!("{arm} skill {skill}: {frame} pinned"),
            Some(false) => format!("{arm} skill {skill}: {frame} excluded"),
            None => format!("{arm} skill {skill}: {frame} selected by ω"),
        };
        self.annotate(&what, |ed| {
            match selected {
                Some(s) => ed.set_frame(&a, skill, &f, s),
                None => ed.clear_frame(&a, skill, &f).map(|_| ()),
            }
            .map_err(|e| e.to_string())
        });
    }

    pub(crate) fn review_ui(&mut self, ui: &mut egui::Ui) {
        self.review.labels.clear();
        if self.open.is_none() && self.review.review.is_none() {
            ui.weak("Open a dataset first (Datasets, F2).");
            return;
        }
        egui::Panel::left("review-settings")
            .resizable(false)
            .exact_size(330.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.settings_ui(ui);
                    ui.separator();
                    self.frames_ui(ui);
                    self.camera_ui(ui);
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            let Some(r) = &self.review.review else {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("reviewing…");
                });
                return;
            };
            let arms: Vec<String> = r.arms.iter().map(|a| a.arm.clone()).collect();
            let episodes = r.episodes.clone();
            let n_skills = r.arms.get(self.review.arm).map_or(0, |a| a.skills.len());
            let duration = r
                .arms
                .get(self.review.arm)
                .and_then(|a| a.demos.get(self.review.demo))
                .map_or(1.0, |d| d.duration_s);
            ui.horizontal(|ui| {
                ui.label("Arm:");
                for (i, a) in arms.iter().enumerate() {
                    if ui
                        .selectable_label(
                            self.review.arm == i,
                            RichText::new(a).color(arm_color(a)),
                        )
                        .clicked()
                    {
                        self.review.arm = i;
                        self.review.skill = 0;
                    }
                }
                ui.separator();
                ui.label("Skill:");
                for k in 0..n_skills {
                    if ui
                        .selectable_label(self.review.skill == k, format!("skill {k}"))
                        .clicked()
                    {
                        self.review.skill = k;
                    }
                }
            });
            self.timeline_ui(ui);
            ui.horizontal(|ui| {
                let demo_label = ui.label("Demo:");
                egui::ComboBox::from_id_salt("review-demo")
                    .selected_text(episodes.get(self.review.demo).cloned().unwrap_or_default())
                    .show_ui(ui, |ui| {
                        for (i, e) in episodes.iter().enumerate() {
                            ui.selectable_value(&mut self.review.demo, i, e);
                        }
                    })
                    .response
                    .labelled_by(demo_label.id);
                ui.spacing_mut().slider_width = (ui.available_width() - 120.0).max(100.0);
                ui.add(
                    egui::Slider::new(&mut self.review.cursor_t, 0.0..=duration)
                        .text("cursor (s)")
                        .fixed_decimals(2),
                )
                .on_hover_text("Moves the cursor on every plot and in the 3D view");
            });
            let h = ui.available_height();
            let m_h = (h * 0.55).max(160.0);
            self.m_plot(ui, m_h);
            let w = ui.available_width();
            let bottom = (ui.available_height() - 8.0).max(140.0);
            ui.horizontal(|ui| {
                self.omega_chart(ui, w * 0.5, bottom);
                let scene = self.scene_at_cursor();
                view3d::show(
                    ui,
                    &scene,
                    &mut self.review.camera,
                    Vec2::new(w * 0.5 - 8.0, bottom),
                    None,
                );
            });
        });
    }
}

fn cause_text(c: dynamac_trainer::segment::BoundaryCause) -> &'static str {
    use dynamac_trainer::segment::BoundaryCause as C;
    match c {
        C::Gripper => "the gripper",
        C::SpeedMinimum => "a speed minimum",
        C::TerminalHold => "the terminal hold",
        C::Human => "you (annotations.toml)",
    }
}

#[derive(Debug, Clone, Copy)]
pub(super) enum Decision {
    Link(Option<bool>),
    Frame(Option<bool>),
}
