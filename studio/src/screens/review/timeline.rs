//! The skill timeline of the Review screen: per demo a row of skills, boundaries to drag.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use super::{ReviewState, cause_text};
use crate::context::StudioContext;

impl ReviewState {
    /// The skill timeline of one arm: one row per demo, skills as coloured spans, boundaries
    /// as handles to drag, the simulator's true skill changes as ticks, the cursor as a line.
    pub(super) fn timeline_ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext) {
        let Some(r) = &self.review else { return };
        let Some(arm) = r.arms.get(self.arm) else {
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
                if n == self.demo {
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
                if k == self.skill {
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
                let dragging_this = self.dragging.filter(|g| g.0 == n && g.1 == i);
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
                    self.dragging = Some((n, i, b.t));
                }
                if resp.dragged()
                    && let Some(p) = resp.interact_pointer_pos()
                {
                    self.dragging = Some((n, i, t_of(p.x)));
                }
                if resp.drag_stopped()
                    && let Some((_, _, to)) = self.dragging.take()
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
            if n == self.demo {
                let x = x_of(self.cursor_t);
                painter.line_segment(
                    [
                        Pos2::new(x, row.top() - 2.0),
                        Pos2::new(x, row.bottom() + 2.0),
                    ],
                    Stroke::new(1.5, crate::palette::CURSOR),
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
            self.demo = n;
            self.cursor_t = t;
            if let Some(k) = arm
                .skills
                .iter()
                .position(|s| s.spans.get(n).is_some_and(|sp| t >= sp.0 && t <= sp.1))
            {
                self.skill = k;
            }
        }
        if let Some((ep, from, to)) = moved {
            self.move_boundary(ctx, &ep, &arm_name, from, to);
        }
    }
}
