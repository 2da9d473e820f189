//! The Review screen's left panel: the sliders that recompute, the fit's figures, and per
//! frame of the shown skill its ω and decision with a menu to override it.

use egui::RichText;

use super::{Decision, ReviewState};
use crate::context::StudioContext;

impl ReviewState {
    pub(super) fn settings_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        ui.heading("Settings");
        let mut changed = false;
        changed |= ui
            .add(
                egui::Slider::new(&mut ctx.settings.tau_m, 1e-4..=0.1)
                    .logarithmic(true)
                    .text("τ_M (links)")
                    .custom_formatter(|v, _| format!("{v:.4}")),
            )
            .on_hover_text(
                "Link threshold: a frame whose M_t stays below τ_M (m) moves with the hand",
            )
            .changed();
        changed |= ui
            .add(egui::Slider::new(&mut ctx.settings.tau_omega, 0.0..=1.0).text("τ_ω (selection)"))
            .on_hover_text("Selection threshold on relative precision ω")
            .changed();
        changed |= ui
            .checkbox(&mut ctx.settings.speed_minima, "split at speed minima")
            .changed();
        changed |= ui
            .add(
                egui::Slider::new(&mut ctx.settings.min_skill_duration, 0.1..=3.0)
                    .text("shortest skill (s)"),
            )
            .changed();
        if changed {
            self.request_review();
        }
        if let Some(j) = &self.job {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("recomputing… {:.2} s", j.elapsed_s()));
            });
        } else if let Some(r) = &self.review {
            ui.label(format!(
                "fit {:.0} ms · {} demos at {} Hz",
                r.fit_ms,
                r.episodes.len(),
                r.rate_hz
            ));
        }
        if let Some(s) = self.review.as_ref().and_then(|r| r.scores.as_ref()) {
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
        if let Some(o) = &ctx.open {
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
            self.open_in_rerun(ctx);
        }
    }

    #[cfg(feature = "rerun")]
    fn open_in_rerun(&self, ctx: &mut StudioContext) {
        let (Some(o), Some(r)) = (&ctx.open, &self.review) else {
            return;
        };
        let path = o.path.join("review.rrd");
        let result = dynamac_workflows::review::write_rrd(&o.loaded, r, &path)
            .and_then(|()| dynamac_workflows::review::spawn_viewer(&path));
        match result {
            Ok(()) => ctx.info(format!(
                "wrote {} and started the rerun viewer",
                path.display()
            )),
            Err(e) => ctx.error(format!(
                "rerun: {e} (the recording is at {})",
                path.display()
            )),
        }
    }

    pub(super) fn frames_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let Some(r) = &self.review else { return };
        let Some(arm) = r.arms.get(self.arm) else {
            return;
        };
        let Some(skill) = arm.skills.get(self.skill) else {
            return;
        };
        let arm_name = arm.arm.clone();
        let k = skill.index;
        let palette = &self.palette;
        ui.heading(format!("{arm_name} skill {k}: frames"));
        let mut decision: Option<(String, Decision)> = None;
        egui::Grid::new("frames")
            .striped(true)
            .num_columns(2)
            .max_col_width(190.0)
            .show(ui, |ui| {
            for f in &skill.frames {
                let name = RichText::new(&f.name).color(palette.color(&f.name));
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
                // Wrapped: the panel is 330 points wide and a decision says its ω and τ_ω
                // (it ran off the panel's edge).
                let label = ui.add(egui::Label::new(f.decision.to_string()).wrap());
                if !f.history.is_empty() {
                    let also: Vec<String> = f.history.iter().map(ToString::to_string).collect();
                    label.on_hover_text(format!("also: {}", also.join("; ")));
                }
                ui.end_row();
            }
        });
        match decision {
            Some((f, Decision::Link(l))) => self.decide_link(ctx, &arm_name, k, &f, l),
            Some((f, Decision::Frame(s))) => self.decide_frame(ctx, &arm_name, k, &f, s),
            None => {}
        }
    }
}
