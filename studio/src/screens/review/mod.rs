//! Review: the paper's Fig. 3 and Fig. 5, live. Per arm a skill timeline whose boundaries are
//! dragged (written to `annotations.toml`), `M_t` per frame on a log axis with the τ_M line
//! and linked skills shaded, ω bars of a skill with the τ_ω line, sliders that recompute, a
//! menu per frame to force or suppress a link or to pin or exclude it, and one demo cursor
//! moved by a scrubber through every plot and the 3D view.
//!
//! The parts are submodules: `timeline` (skills per demo, boundaries to drag), `m_plot`
//! with its `legend`, `omega` (the ω chart), `scene` (the 3D view), `camera` (camera
//! frames), `settings` (the left panel: sliders and the frames' decisions).
//!
//! Every recompute is `Reviewer::review` on a background thread; the reviewer keeps the
//! streams whose local poses did not change, so a slider move refits almost nothing.

use std::collections::BTreeSet;
use std::sync::Arc;

use dynamac_annotator::annotations::Editor;
use dynamac_annotator::pictures::Picture;
use dynamac_annotator::review::{Review, Reviewer};
use dynamac_trainer::TrainReport;
use dynamac_trainer::overrides::BoundaryEdit;
use egui::{RichText, Vec2};

use crate::app::arm_color;
use crate::context::StudioContext;
use crate::jobs::Job;
use crate::labels::Drawn;
use crate::palette::FramePalette;
use crate::screens::Screen;
use crate::view3d::{self, Camera};

mod camera;
mod legend;
mod m_plot;
mod omega;
mod scene;
mod settings;
mod timeline;

/// Points per curve drawn (curves are decimated to this, keeping extremes).
const CURVE_POINTS: usize = 600;

/// The camera frames of one demo: (demo index, frames).
pub type DemoPictures = (usize, Vec<Picture>);

/// State of the Review screen (its sliders' settings are the context's, which Train trains
/// with).
#[derive(Debug)]
pub struct ReviewState {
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
    /// Frames whose M curve the legend hid (a click on its entry).
    pub hidden: BTreeSet<String>,
    /// Where the last frame drew the M plot's curves: no label (the legend's included) may
    /// lie on it.
    pub m_frame: Option<egui::Rect>,
    m_transform: Option<egui_plot::PlotTransform>,
    texture: Option<camera::Shown>,
    reviewer: Arc<Reviewer>,
    camera: Camera,
}

impl Default for ReviewState {
    fn default() -> Self {
        Self {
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
            hidden: BTreeSet::new(),
            m_frame: None,
            m_transform: None,
            texture: None,
            reviewer: Arc::new(Reviewer::new()),
            camera: Camera::default(),
        }
    }
}

impl Screen for ReviewState {
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        self.review_ui(ui, ctx);
    }

    /// The review is recomputed when asked for, and the camera frames of the demo under
    /// the cursor are read.
    fn logic(&mut self, ctx: &mut StudioContext) {
        self.poll_review(ctx);
        self.poll_pictures(ctx);
    }

    fn busy(&self) -> bool {
        self.job.is_some() || self.pending || self.pictures_job.is_some()
    }

    /// Reviewed again; another dataset starts from a fresh screen.
    fn opened(&mut self, same: bool) {
        if !same {
            *self = Self::default();
        }
        self.pending = true;
    }
}

impl ReviewState {
    /// Asks for a recompute of the review (it runs when the current one ends).
    pub fn request_review(&mut self) {
        self.pending = true;
    }

    fn poll_review(&mut self, ctx: &mut StudioContext) {
        if let Some(job) = self.job.as_mut()
            && let Some(r) = job.poll()
        {
            self.job = None;
            match r {
                Ok((review, _)) => {
                    let arms = review.arms.len().max(1);
                    self.arm = self.arm.min(arms - 1);
                    self.demo = self.demo.min(review.episodes.len().saturating_sub(1));
                    self.palette = FramePalette::of_review(&review);
                    self.review = Some(review);
                }
                Err(e) => ctx.error(format!("review: {e}")),
            }
        }
        if self.pending && self.job.is_none() && ctx.opening.is_none() {
            self.pending = false;
            let Some(o) = &ctx.open else { return };
            if o.loaded.dataset.demos.is_empty() {
                return;
            }
            let dataset = o.loaded.dataset.clone();
            let episodes = o.loaded.episodes.clone();
            let overrides = o.loaded.overrides.clone();
            let excluded = o.loaded.excluded();
            let cfg = ctx.settings.config_for(dataset.rate_hz);
            let reviewer = Arc::clone(&self.reviewer);
            self.job = Some(Job::spawn("reviewing", ctx.repaint(), move |control| {
                let (mut review, report) = reviewer
                    .review(&dataset, &episodes, &overrides, &cfg, control)
                    .map_err(|e| e.to_string())?;
                review.excluded = excluded;
                Ok((review, report))
            }));
        }
    }

    /// Writes one edit of `annotations.toml` (checked, then saved atomically) and recomputes.
    fn annotate(
        &mut self,
        ctx: &mut StudioContext,
        what: &str,
        edit: impl FnOnce(&mut Editor) -> Result<(), String>,
    ) {
        let Some(o) = ctx.open.as_mut() else { return };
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
                ctx.info(format!("{what} (saved {})", path.display()));
                if in_place {
                    self.request_review();
                } else {
                    ctx.open_dataset(&p);
                }
            }
            Err(e) => ctx.error(format!("{what}: {e}")),
        }
    }

    /// Moves a boundary of `episode` for `arm` from `from` to `to` seconds.
    pub fn move_boundary(
        &mut self,
        ctx: &mut StudioContext,
        episode: &str,
        arm: &str,
        from: f64,
        to: f64,
    ) {
        let (episode, arm) = (episode.to_string(), arm.to_string());
        self.annotate(
            ctx,
            &format!("{arm} boundary of {episode} moved {from:.2} s → {to:.2} s"),
            |ed| {
                ed.edit_boundary(&episode, &arm, &BoundaryEdit::Move { from, to })
                    .map_err(|e| e.to_string())
            },
        );
    }

    /// Sets (`Some`) or clears a link decision.
    pub fn decide_link(
        &mut self,
        ctx: &mut StudioContext,
        arm: &str,
        skill: usize,
        frame: &str,
        linked: Option<bool>,
    ) {
        let (a, f) = (arm.to_string(), frame.to_string());
        let what = match linked {
            Some(true) => format!("{arm} skill {skill}: link to {frame} forced"),
            Some(false) => format!("{arm} skill {skill}: link to {frame} suppressed"),
            None => format!("{arm} skill {skill}: link to {frame} decided by training"),
        };
        self.annotate(ctx, &what, |ed| {
            match linked {
                Some(l) => ed.set_link(&a, skill, &f, l),
                None => ed.clear_link(&a, skill, &f).map(|_| ()),
            }
            .map_err(|e| e.to_string())
        });
    }

    /// Pins (`Some(true)`), excludes (`Some(false)`) or frees a frame.
    pub fn decide_frame(
        &mut self,
        ctx: &mut StudioContext,
        arm: &str,
        skill: usize,
        frame: &str,
        selected: Option<bool>,
    ) {
        let (a, f) = (arm.to_string(), frame.to_string());
        let what = match selected {
            Some(true) => format!("{arm} skill {skill}: {frame} pinned"),
            Some(false) => format!("{arm} skill {skill}: {frame} excluded"),
            None => format!("{arm} skill {skill}: {frame} selected by ω"),
        };
        self.annotate(ctx, &what, |ed| {
            match selected {
                Some(s) => ed.set_frame(&a, skill, &f, s),
                None => ed.clear_frame(&a, skill, &f).map(|_| ()),
            }
            .map_err(|e| e.to_string())
        });
    }

    fn review_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        self.labels.clear();
        if ctx.open.is_none() && self.review.is_none() {
            ui.weak("Open a dataset first (Datasets, F2).");
            return;
        }
        egui::Panel::left("review-settings")
            .resizable(false)
            .exact_size(330.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.settings_ui(ui, ctx);
                    ui.separator();
                    self.frames_ui(ui, ctx);
                    self.camera_ui(ui);
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            let Some(r) = &self.review else {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("reviewing…");
                });
                return;
            };
            let arms: Vec<String> = r.arms.iter().map(|a| a.arm.clone()).collect();
            let episodes = r.episodes.clone();
            let n_skills = r.arms.get(self.arm).map_or(0, |a| a.skills.len());
            let duration = r
                .arms
                .get(self.arm)
                .and_then(|a| a.demos.get(self.demo))
                .map_or(1.0, |d| d.duration_s);
            ui.horizontal(|ui| {
                ui.label("Arm:");
                for (i, a) in arms.iter().enumerate() {
                    if ui
                        .selectable_label(self.arm == i, RichText::new(a).color(arm_color(a)))
                        .clicked()
                    {
                        self.arm = i;
                        self.skill = 0;
                    }
                }
                ui.separator();
                ui.label("Skill:");
                for k in 0..n_skills {
                    if ui
                        .selectable_label(self.skill == k, format!("skill {k}"))
                        .clicked()
                    {
                        self.skill = k;
                    }
                }
            });
            self.timeline_ui(ui, ctx);
            ui.horizontal(|ui| {
                let demo_label = ui.label("Demo:");
                egui::ComboBox::from_id_salt("review-demo")
                    .selected_text(episodes.get(self.demo).cloned().unwrap_or_default())
                    .show_ui(ui, |ui| {
                        for (i, e) in episodes.iter().enumerate() {
                            ui.selectable_value(&mut self.demo, i, e);
                        }
                    })
                    .response
                    .labelled_by(demo_label.id);
                ui.spacing_mut().slider_width = (ui.available_width() - 120.0).max(100.0);
                ui.add(
                    egui::Slider::new(&mut self.cursor_t, 0.0..=duration)
                        .text("cursor (s)")
                        .fixed_decimals(2),
                )
                .on_hover_text("Moves the cursor on every plot and in the 3D view");
            });
            let h = ui.available_height();
            let m_h = (h * 0.55).max(160.0);
            self.m_plot(ui, &ctx.settings, m_h);
            let w = ui.available_width();
            let bottom = (ui.available_height() - 8.0).max(140.0);
            ui.horizontal(|ui| {
                self.omega_chart(ui, &ctx.settings, w * 0.5, bottom);
                let scene = self.scene_at_cursor(ctx);
                view3d::show(
                    ui,
                    &scene,
                    &mut self.camera,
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
