//! Review: the paper's Fig. 3 and Fig. 5, live. Per arm a skill timeline whose boundaries are
//! dragged (written to `annotations.toml`), `M_t` per frame on a log axis with the τ_M line
//! and linked skills shaded, ω bars of a skill with the τ_ω line, sliders that recompute, a
//! menu per frame to force or suppress a link or to pin or exclude it, and one demo cursor
//! moved by a scrubber through every plot and the 3D view.
//!
//! Every recompute is `Reviewer::review` on a background thread; the reviewer keeps the
//! streams whose local poses did not change, so a slider move refits almost nothing.

use std::sync::Arc;

use dynamac_annotator::annotations::Editor;
use dynamac_annotator::pictures::{Picture, Pixels};
use dynamac_annotator::review::{Review, Reviewer};
use dynamac_trainer::overrides::BoundaryEdit;
use dynamac_trainer::{TrainConfig, TrainReport};
use egui::{Color32, Pos2, Rect, RichText, Sense, Stroke, Vec2};
use egui_plot::{Bar, BarChart, HLine, Legend, Line, LineStyle, Plot, PlotPoints, Span, VLine};
use nalgebra::Point3;

use crate::app::{Studio, arm_color, frame_color};
use crate::decimate;
use crate::jobs::Job;
use crate::view3d::{self, Camera, Gripper, Scene};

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
    texture: Option<Shown>,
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
    pub(crate) fn poll_pictures(&mut self) {
        if let Some(job) = self.review.pictures_job.as_mut()
            && let Some(r) = job.poll()
        {
            self.review.pictures_job = None;
            match r {
                Ok(p) => self.review.pictures = Some(p),
                Err(e) => self.error(format!("camera frames: {e}")),
            }
        }
        let Some(o) = &self.open else { return };
        if o.loaded.dir.config().topics.cameras.is_empty() || self.review.pictures_job.is_some() {
            return;
        }
        let demo = self.review.demo;
        if self.review.pictures.as_ref().is_some_and(|p| p.0 == demo) {
            return;
        }
        let Some(episode) = o.loaded.episodes.get(demo) else {
            return;
        };
        let path = o.loaded.dir.episodes_dir().join(episode);
        let start = o.loaded.raw_spans.get(demo).map_or(0.0, |s| s.0);
        let ctx = self.ctx.clone();
        self.review.pictures_job = Some(Job::spawn(
            "reading camera frames",
            move || ctx.request_repaint(),
            move |_| {
                dynamac_workflows::review::camera_pictures(&path, start)
                    .map(|p| (demo, p))
                    .map_err(|e| e.to_string())
            },
        ));
    }

    /// The camera frame nearest the cursor, per camera.
    fn camera_ui(&mut self, ui: &mut egui::Ui) {
        let Some((demo, pictures)) = &self.review.pictures else {
            if self.review.pictures_job.is_some() {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("reading camera frames…");
                });
            }
            return;
        };
        if *demo != self.review.demo || pictures.is_empty() {
            return;
        }
        let demo = *demo;
        let t = self.review.cursor_t;
        let mut cameras: Vec<&str> = pictures.iter().map(|p| p.camera.as_str()).collect();
        cameras.sort_unstable();
        cameras.dedup();
        let mut show: Vec<(usize, String)> = Vec::new();
        for cam in cameras {
            if let Some((i, _)) = pictures
                .iter()
                .enumerate()
                .filter(|(_, p)| p.camera == cam)
                .min_by(|a, b| (a.1.t - t).abs().total_cmp(&(b.1.t - t).abs()))
            {
                show.push((i, cam.to_string()));
            }
        }
        ui.separator();
        for (i, cam) in show {
            let p = &pictures[i];
            ui.label(format!(
                "camera {cam} · frame at {:.2} s (cursor {t:.2} s)",
                p.t
            ));
            let key = (demo, i);
            if self.review.texture.as_ref().map(|x| x.0) != Some(key) {
                match color_image(&p.pixels) {
                    Ok(img) => {
                        let tex = ui.ctx().load_texture(
                            format!("camera-{cam}"),
                            img,
                            egui::TextureOptions::LINEAR,
                        );
                        self.review.texture = Some(Shown(key, tex));
                    }
                    Err(e) => {
                        ui.colored_label(ui.visuals().error_fg_color, e);
                        continue;
                    }
                }
            }
            if let Some(Shown(_, tex)) = &self.review.texture {
                let size = tex.size_vec2();
                let w = ui.available_width().min(300.0);
                let scale = if size.x > 0.0 { w / size.x } else { 1.0 };
                ui.add(egui::Image::new((tex.id(), size * scale)))
                    .on_hover_text(format!("{cam}: {} × {} px", size.x, size.y));
            }
        }
    }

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

    fn settings_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Settings");
        let mut changed = false;
        changed |= ui
            .add(
                egui::Slider::new(&mut self.review.tau_m, 1e-4..=0.1)
                    .logarithmic(true)
                    .text("τ_M (links)")
                    .custom_formatter(|v, _| format!("{v:.4}")),
            )
            .on_hover_text(
                "Link threshold: a frame whose M_t stays below τ_M (m) moves with the hand",
            )
            .changed();
        changed |= ui
            .add(egui::Slider::new(&mut self.review.tau_omega, 0.0..=1.0).text("τ_ω (selection)"))
            .on_hover_text("Selection threshold on relative precision ω")
            .changed();
        changed |= ui
            .checkbox(&mut self.review.speed_minima, "split at speed minima")
            .changed();
        changed |= ui
            .add(
                egui::Slider::new(&mut self.review.min_skill_duration, 0.1..=3.0)
                    .text("shortest skill (s)"),
            )
            .changed();
        if changed {
            self.request_review();
        }
        if let Some(j) = &self.review.job {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("recomputing… {:.2} s", j.elapsed_s()));
            });
        } else if let Some(r) = &self.review.review {
            ui.label(format!(
                "fit {:.0} ms · {} demos at {} Hz",
                r.fit_ms,
                r.episodes.len(),
                r.rate_hz
            ));
        }
        if let Some(s) = self.review.review.as_ref().and_then(|r| r.scores.as_ref()) {
            ui.label(format!(
                "vs simulator truth: links {} found, {} false, {} missed · boundaries median {:.3} s, p95 {:.3} s, {} missed, {} extra",
                s.links.true_positives,
                s.links.false_positives,
                s.links.false_negatives,
                s.boundaries.median_s,
                s.boundaries.p95_s,
                s.boundaries.missed,
                s.boundaries.extra
            ));
        }
        if let Some(o) = &self.open {
            ui.monospace(format!("headless: dynamac review {}", o.path.display()));
        }
        #[cfg(feature = "rerun")]
        if ui
            .button("Open in rerun")
            .on_hover_text(
                "Saves review.rrd beside the dataset and opens the rerun viewer if installed",
            )
            .clicked()
        {
            self.open_in_rerun();
        }
    }

    #[cfg(feature = "rerun")]
    fn open_in_rerun(&mut self) {
        let (Some(o), Some(r)) = (&self.open, &self.review.review) else {
            return;
        };
        let path = o.path.join("review.rrd");
        let result = dynamac_workflows::review::write_rrd(&o.loaded, r, &path)
            .and_then(|()| dynamac_workflows::review::spawn_viewer(&path));
        match result {
            Ok(()) => self.info(format!(
                "wrote {} and started the rerun viewer",
                path.display()
            )),
            Err(e) => self.error(format!(
                "rerun: {e} (the recording is at {})",
                path.display()
            )),
        }
    }

    fn frames_ui(&mut self, ui: &mut egui::Ui) {
        let Some(r) = &self.review.review else { return };
        let Some(arm) = r.arms.get(self.review.arm) else {
            return;
        };
        let Some(skill) = arm.skills.get(self.review.skill) else {
            return;
        };
        let arm_name = arm.arm.clone();
        let k = skill.index;
        ui.heading(format!("{arm_name} skill {k}: frames"));
        let mut decision: Option<(String, Decision)> = None;
        egui::Grid::new("frames").striped(true).num_columns(2).show(ui, |ui| {
            for f in &skill.frames {
                let name = RichText::new(&f.name).color(frame_color(&f.name));
                let menu = ui.menu_button(name, |ui| {
                    for (label, d) in [
                        ("Force link", Decision::Link(Some(true))),
                        ("Suppress link", Decision::Link(Some(false))),
                        ("Link: let training decide", Decision::Link(None)),
                        ("Pin (always follow)", Decision::Frame(Some(true))),
                        ("Exclude (never follow)", Decision::Frame(Some(false))),
                        ("Selection: let ω decide", Decision::Frame(None)),
                    ] {
                        if ui.button(label).clicked() {
                            decision = Some((f.name.clone(), d));
                            ui.close();
                        }
                    }
                });
                menu.response.on_hover_text("Click to force or suppress a link, or to pin or exclude the frame (saved to annotations.toml)");
                // The decision in the words of the report's summary (its one `Display`); what
                // else applied, on hover.
                let label = ui.label(format!("ω {:.2} · {}", f.omega, f.decision));
                if !f.history.is_empty() {
                    let also: Vec<String> = f.history.iter().map(ToString::to_string).collect();
                    label.on_hover_text(format!("also: {}", also.join("; ")));
                }
                ui.end_row();
            }
        });
        match decision {
            Some((f, Decision::Link(l))) => self.decide_link(&arm_name, k, &f, l),
            Some((f, Decision::Frame(s))) => self.decide_frame(&arm_name, k, &f, s),
            None => {}
        }
    }

    /// The skill timeline of one arm: one row per demo, skills as coloured spans, boundaries
    /// as handles to drag, the simulator's true skill changes as ticks, the cursor as a line.
    fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let Some(r) = &self.review.review else { return };
        let Some(arm) = r.arms.get(self.review.arm) else {
            return;
        };
        let row_h = 22.0;
        let label_w = 90.0;
        let max_t = arm.demos.iter().map(|d| d.duration_s).fold(1.0, f64::max);
        let width = ui.available_width();
        let (rect, bg) = ui.allocate_exact_size(
            Vec2::new(width, row_h * arm.demos.len() as f32 + 18.0),
            Sense::click(),
        );
        let plot_x0 = rect.left() + label_w;
        let plot_w = (rect.width() - label_w - 8.0).max(10.0);
        let x_of = |t: f64| plot_x0 + (t / max_t) as f32 * plot_w;
        let t_of = |x: f32| ((x - plot_x0) / plot_w).clamp(0.0, 1.0) as f64 * max_t;
        let painter = ui.painter_at(rect);
        let weak = ui.visuals().weak_text_color();
        let skill_fill = [
            Color32::from_rgb(70, 90, 130),
            Color32::from_rgb(90, 120, 80),
            Color32::from_rgb(130, 90, 70),
            Color32::from_rgb(110, 80, 130),
        ];
        let arm_name = arm.arm.clone();
        let mut moved: Option<(String, f64, f64)> = None;
        let mut pick: Option<(usize, f64)> = None;
        for (n, d) in arm.demos.iter().enumerate() {
            let y0 = rect.top() + n as f32 * row_h;
            let row =
                Rect::from_min_size(Pos2::new(plot_x0, y0 + 2.0), Vec2::new(plot_w, row_h - 4.0));
            painter.text(
                Pos2::new(rect.left() + 2.0, y0 + row_h * 0.5),
                egui::Align2::LEFT_CENTER,
                &d.episode,
                egui::FontId::monospace(11.0),
                if n == self.review.demo {
                    ui.visuals().strong_text_color()
                } else {
                    weak
                },
            );
            let mut edges = vec![0.0];
            edges.extend(d.boundaries.iter().map(|b| b.t));
            edges.push(d.duration_s);
            for k in 0..edges.len() - 1 {
                let (a, b) = (edges[k], edges[k + 1]);
                let seg = Rect::from_x_y_ranges(x_of(a)..=x_of(b), row.y_range());
                let mut fill = skill_fill[k % skill_fill.len()];
                if k == self.review.skill {
                    fill = fill.gamma_multiply(1.4);
                }
                painter.rect_filled(seg, 2.0, fill);
                if seg.width() > 40.0 {
                    painter.text(
                        seg.center(),
                        egui::Align2::CENTER_CENTER,
                        format!("skill {k}"),
                        egui::FontId::proportional(11.0),
                        Color32::WHITE,
                    );
                }
            }
            for t in &d.truth {
                let x = x_of(*t);
                painter.line_segment(
                    [Pos2::new(x, row.bottom()), Pos2::new(x, row.bottom() + 4.0)],
                    Stroke::new(2.0, Color32::from_rgb(240, 200, 40)),
                );
            }
            for (i, b) in d.boundaries.iter().enumerate() {
                let dragging_this = self.review.dragging.filter(|g| g.0 == n && g.1 == i);
                let t = dragging_this.map_or(b.t, |g| g.2);
                let x = x_of(t);
                let handle =
                    Rect::from_center_size(Pos2::new(x, row.center().y), Vec2::new(9.0, row_h));
                let id = ui.scope_id().with(("boundary", &arm_name, n, i));
                let resp = ui.interact(handle, id, Sense::drag());
                let label = format!("boundary {i} of {} ({arm_name})", d.episode);
                resp.widget_info(|| {
                    egui::WidgetInfo::labeled(egui::Role::Splitter, true, label.clone())
                });
                let resp = resp.on_hover_text(format!(
                    "{label}: {:.2} s, from {}. Drag to move it (saved to annotations.toml).",
                    b.t,
                    cause_text(b.cause)
                ));
                if resp.drag_started() {
                    self.review.dragging = Some((n, i, b.t));
                }
                if resp.dragged()
                    && let Some(p) = resp.interact_pointer_pos()
                {
                    self.review.dragging = Some((n, i, t_of(p.x)));
                }
                if resp.drag_stopped()
                    && let Some((_, _, to)) = self.review.dragging.take()
                    && (to - b.t).abs() > 0.5 / r.rate_hz
                {
                    moved = Some((d.episode.clone(), b.t, to));
                }
                let color = if resp.hovered() || dragging_this.is_some() {
                    Color32::WHITE
                } else {
                    Color32::from_gray(20)
                };
                painter.line_segment(
                    [Pos2::new(x, row.top()), Pos2::new(x, row.bottom())],
                    Stroke::new(3.0, color),
                );
            }
            if n == self.review.demo {
                let x = x_of(self.review.cursor_t);
                painter.line_segment(
                    [
                        Pos2::new(x, row.top() - 2.0),
                        Pos2::new(x, row.bottom() + 2.0),
                    ],
                    Stroke::new(1.5, Color32::from_rgb(255, 80, 80)),
                );
            }
        }
        let axis_y = rect.top() + row_h * arm.demos.len() as f32 + 2.0;
        let step = if max_t > 20.0 {
            5.0
        } else if max_t > 8.0 {
            2.0
        } else {
            1.0
        };
        let mut t = 0.0;
        while t <= max_t + 1e-9 {
            painter.text(
                Pos2::new(x_of(t), axis_y),
                egui::Align2::CENTER_TOP,
                format!("{t:.0} s"),
                egui::FontId::proportional(10.0),
                weak,
            );
            t += step;
        }
        if bg.clicked()
            && let Some(p) = bg.interact_pointer_pos()
        {
            let n = ((p.y - rect.top()) / row_h).floor() as usize;
            if n < arm.demos.len() && p.x >= plot_x0 {
                pick = Some((n, t_of(p.x)));
            }
        }
        if let Some((n, t)) = pick {
            self.review.demo = n;
            self.review.cursor_t = t;
            if let Some(k) = arm
                .skills
                .iter()
                .position(|s| s.spans.get(n).is_some_and(|sp| t >= sp.0 && t <= sp.1))
            {
                self.review.skill = k;
            }
        }
        if let Some((ep, from, to)) = moved {
            self.move_boundary(&ep, &arm_name, from, to);
        }
    }

    fn m_plot(&mut self, ui: &mut egui::Ui, height: f32) {
        let Some(r) = &self.review.review else { return };
        let Some(arm) = r.arms.get(self.review.arm) else {
            return;
        };
        let demo = self.review.demo;
        let episode = r.episodes.get(demo).cloned().unwrap_or_default();
        let log_tau = self.review.tau_m.log10();
        let cursor = self.review.cursor_t;
        let resp = Plot::new(("m-curves", self.review.arm))
            .height(height)
            .legend(Legend::default())
            .x_axis_label(format!("time in {episode} (s)"))
            .y_axis_label("M_t (m, log scale)")
            .y_grid_spacer(egui_plot::uniform_grid_spacer(|_| [0.5, 1.0, 2.0]))
            .y_axis_formatter(|m, _| {
                if (m.value - m.value.round()).abs() < 1e-9 {
                    format!("{}", 10f64.powi(m.value.round() as i32))
                } else {
                    String::new()
                }
            })
            .label_formatter(|hover| {
                let (name, p) = match hover {
                    egui_plot::HoverPosition::NearDataPoint {
                        plot_name,
                        position,
                        ..
                    } => (*plot_name, *position),
                    egui_plot::HoverPosition::Elsewhere { position } => ("", *position),
                };
                Some(format!(
                    "{name}\nt = {:.2} s\nM = {:.4}",
                    p.x,
                    10f64.powf(p.y)
                ))
            })
            .allow_scroll(false)
            .show(ui, |plot| {
                for sk in &arm.skills {
                    let (a, b) = sk.spans.get(demo).copied().unwrap_or((0.0, 0.0));
                    for f in &sk.frames {
                        let color = frame_color(&f.name);
                        if f.linked() {
                            plot.span(
                                Span::new(format!("{} linked", f.name), a..=b)
                                    .fill(color.gamma_multiply(0.12))
                                    .border_width(0.0),
                            );
                        }
                        let pts: Vec<[f64; 2]> = f
                            .m_curve
                            .iter()
                            .enumerate()
                            .map(|(s, m)| [sk.time_of(demo, s), m.max(1e-6).log10()])
                            .collect();
                        let pts = decimate::min_max(&pts, CURVE_POINTS);
                        let mut line = Line::new(f.name.clone(), PlotPoints::new(pts)).color(color);
                        if f.linked() {
                            line = line.style(LineStyle::dashed_loose());
                        }
                        if f.selected() {
                            line = line.width(2.5);
                        }
                        plot.line(line);
                    }
                    if sk.index > 0 {
                        plot.vline(
                            VLine::new("skill boundary", a)
                                .color(Color32::from_gray(120))
                                .style(LineStyle::dotted_dense()),
                        );
                    }
                }
                plot.hline(HLine::new("τ_M", log_tau).color(Color32::from_rgb(220, 60, 60)));
                plot.vline(VLine::new("cursor", cursor).color(Color32::from_rgb(255, 80, 80)));
                plot.pointer_coordinate()
            });
        if resp.response.clicked()
            && let Some(p) = resp.inner
        {
            self.review.cursor_t = p.x.max(0.0);
        }
    }

    fn omega_plot(&mut self, ui: &mut egui::Ui, width: f32, height: f32) {
        let Some(r) = &self.review.review else { return };
        let Some(arm) = r.arms.get(self.review.arm) else {
            return;
        };
        let Some(sk) = arm.skills.get(self.review.skill) else {
            return;
        };
        let names: Vec<String> = sk.frames.iter().map(|f| f.name.clone()).collect();
        let bars: Vec<Bar> = sk
            .frames
            .iter()
            .enumerate()
            .map(|(j, f)| {
                let c = frame_color(&f.name);
                let fill = if f.selected() {
                    c
                } else {
                    c.gamma_multiply(0.35)
                };
                Bar::new(j as f64, f.omega)
                    .fill(fill)
                    .name(format!("{} · {:#}", f.name, f.decision))
            })
            .collect();
        let tau = self.review.tau_omega;
        let names_fmt = names.clone();
        Plot::new(("omega", self.review.arm, self.review.skill))
            .width(width)
            .height(height)
            .x_axis_label(format!("{} skill {}: frames", arm.arm, sk.index))
            .y_axis_label("ω")
            .include_y(0.0)
            .include_y(1.05)
            .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 1.0, 1.0]))
            .x_axis_formatter(move |m, _| {
                let j = m.value.round();
                if (m.value - j).abs() < 1e-9 && j >= 0.0 {
                    names_fmt.get(j as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .allow_scroll(false)
            .allow_drag(false)
            .allow_zoom(false)
            .show(ui, |plot| {
                plot.bar_chart(BarChart::new("ω", bars).width(0.6));
                plot.hline(HLine::new("τ_ω", tau).color(Color32::from_rgb(220, 60, 60)));
            });
    }

    fn scene_at_cursor(&self) -> Scene {
        let mut scene = Scene::default();
        let Some(o) = &self.open else { return scene };
        let Some(d) = o.loaded.dataset.demos.get(self.review.demo) else {
            return scene;
        };
        // Loaded demos are resampled: their time is the review's.
        let t = self.review.cursor_t;
        for (name, a) in &d.arms {
            scene.grippers.push(Gripper {
                name: name.clone(),
                pose: a.ee.sample(t),
                opening: a.gripper.sample(t),
                color: arm_color(name),
            });
            let step = (a.ee.poses.len() / 300).max(1);
            scene.paths.push((
                a.ee.poses
                    .iter()
                    .step_by(step)
                    .map(|p| Point3::from(p.translation.vector))
                    .collect(),
                arm_color(name),
            ));
        }
        for (name, f) in &d.frames {
            scene.frames.push((name.clone(), f.sample(t)));
        }
        scene
    }

    pub(crate) fn review_ui(&mut self, ui: &mut egui::Ui) {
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
                self.omega_plot(ui, w * 0.5, bottom);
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

/// The camera frame on screen: (demo, frame index) and its texture.
struct Shown((usize, usize), egui::TextureHandle);

impl std::fmt::Debug for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Shown").field(&self.0).finish()
    }
}

/// A picture as an egui image; a frame whose size does not match its bytes, or that does
/// not decode, is an error (never a panic).
fn color_image(p: &Pixels) -> Result<egui::ColorImage, String> {
    match p {
        Pixels::Rgb8 {
            width,
            height,
            data,
        } => {
            let size = [*width as usize, *height as usize];
            if data.len() != size[0] * size[1] * 3 {
                return Err(format!(
                    "rgb8 frame of {}×{} has {} bytes",
                    size[0],
                    size[1],
                    data.len()
                ));
            }
            Ok(egui::ColorImage::from_rgb(size, data))
        }
        Pixels::Mono8 {
            width,
            height,
            data,
        } => {
            let size = [*width as usize, *height as usize];
            if data.len() != size[0] * size[1] {
                return Err(format!(
                    "mono8 frame of {}×{} has {} bytes",
                    size[0],
                    size[1],
                    data.len()
                ));
            }
            Ok(egui::ColorImage::from_gray(size, data))
        }
        Pixels::Encoded(bytes) => {
            let img = image::load_from_memory(bytes)
                .map_err(|e| format!("compressed frame: {e}"))?
                .to_rgba8();
            let size = [img.width() as usize, img.height() as usize];
            Ok(egui::ColorImage::from_rgba_unmultiplied(size, img.as_raw()))
        }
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
enum Decision {
    Link(Option<bool>),
    Frame(Option<bool>),
}
