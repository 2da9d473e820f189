//! The ω chart: per frame of the shown skill one horizontal bar of its relative precision
//! ω, the τ_ω line, selected frames solid and the others faint.
//!
//! egui_plot's bar chart wrote the frame names under the bars along the x axis, where long
//! names (`right_ee@skill0 right_ee@skill1`) ran into each other. Here every frame has a row
//! of its own with its name at the left, in a column as wide as the longest name (elided
//! with the full name on hover when the chart is narrow), so names never meet.

use egui::{Color32, FontId, Pos2, Rect, Sense, Stroke, Vec2};

use super::ReviewState;
use crate::context::Settings;
use crate::labels::{self, Drawn, GAP};

/// Tallest row, points.
const MAX_ROW_H: f32 = 24.0;
/// Smallest row: the chart grows to this rather than squeeze names together.
pub(super) const MIN_ROW_H: f32 = 16.0;
/// Room above and below the rows (title and ticks), points.
pub(super) const CHROME_H: f32 = 48.0;

impl ReviewState {
    /// The ω chart of the shown skill in `width` × `height` points (taller when its rows
    /// need it).
    pub(super) fn omega_chart(
        &mut self,
        ui: &mut egui::Ui,
        settings: &Settings,
        width: f32,
        height: f32,
    ) {
        let Some(r) = &self.review else { return };
        let Some(arm) = r.arms.get(self.arm) else {
            return;
        };
        let Some(sk) = arm.skills.get(self.skill) else {
            return;
        };
        let palette = &self.palette;
        let tau = settings.tau_omega;
        let n = sk.frames.len().max(1);
        let height = height.max(CHROME_H + n as f32 * MIN_ROW_H);
        let (rect, _) = ui.allocate_exact_size(Vec2::new(width, height), Sense::hover());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
        let inner = rect.shrink(6.0);
        let text = ui.visuals().text_color();
        let weak = ui.visuals().weak_text_color();
        let red = crate::palette::TAU;
        let mut drawn: Vec<Drawn> = Vec::new();
        let width_of = |s: &str, font: &FontId| {
            painter
                .layout_no_wrap(s.to_string(), font.clone(), text)
                .size()
                .x
        };
        let mut put = |s: String, font: &FontId, color: Color32, min: Pos2| {
            let g = painter.layout_no_wrap(s.clone(), font.clone(), color);
            let size = g.size();
            painter.galley(min, g, color);
            drawn.push(Drawn::new(s, min, size, rect));
            size
        };

        // Title at the left, τ_ω at the right of the same row.
        let title_font = FontId::proportional(13.0);
        let small = FontId::proportional(11.0);
        let tau_text = format!("τ_ω {tau:.2}");
        let tau_w = width_of(&tau_text, &small);
        put(
            tau_text,
            &small,
            red,
            Pos2::new(inner.right() - tau_w, inner.top() + 1.0),
        );
        let title = labels::elide(
            &format!("{} skill {}: ω per frame", arm.arm, sk.index),
            inner.width() - tau_w - GAP,
            |s| width_of(s, &title_font),
        );
        let title_h = put(title, &title_font, text, inner.min).y;

        // Columns: names, bars, values.
        let top = inner.top() + title_h + 6.0;
        let tick_h = 14.0;
        let bottom = inner.bottom() - tick_h - 2.0;
        let row_h = ((bottom - top) / n as f32).min(MAX_ROW_H);
        let font = FontId::proportional((row_h * 0.7).clamp(9.0, 13.0));
        let longest = sk
            .frames
            .iter()
            .map(|f| width_of(&f.name, &font))
            .fold(0.0, f32::max);
        let name_w = longest.min(inner.width() * 0.45);
        let value_w = width_of("0.00", &small) + GAP;
        let x0 = inner.left() + name_w + GAP;
        let x1 = (inner.right() - value_w).max(x0 + 1.0);
        let x_of = |v: f64| x0 + v.clamp(0.0, 1.0) as f32 * (x1 - x0);

        for (j, f) in sk.frames.iter().enumerate() {
            let y = top + j as f32 * row_h;
            let row = Rect::from_min_max(
                Pos2::new(inner.left(), y),
                Pos2::new(inner.right(), y + row_h),
            );
            let c = palette.color(&f.name);
            let name = labels::elide(&f.name, name_w, |s| width_of(s, &font));
            let name_h = painter
                .layout_no_wrap(name.clone(), font.clone(), c)
                .size()
                .y;
            put(
                name,
                &font,
                c,
                Pos2::new(inner.left(), row.center().y - name_h * 0.5),
            );
            let bar = Rect::from_x_y_ranges(
                x0..=x_of(f.omega).max(x0 + 1.0),
                (row.center().y - row_h * 0.3)..=(row.center().y + row_h * 0.3),
            );
            if f.selected() {
                painter.rect_filled(bar, 2.0, c);
            } else {
                painter.rect_filled(bar, 2.0, c.gamma_multiply(0.3));
                painter.rect_stroke(bar, 2.0, Stroke::new(1.0, c), egui::StrokeKind::Inside);
            }
            let value = format!("{:.2}", f.omega);
            let value_size = painter
                .layout_no_wrap(value.clone(), small.clone(), weak)
                .size();
            // After the bar, and after the τ_ω line when the text would sit on it (an ω
            // just below τ_ω printed "0.04" across the line).
            let mut value_x = bar.right() + 3.0;
            let xt = x_of(tau);
            if value_x - 1.5 <= xt && xt <= value_x + value_size.x + 1.5 {
                value_x = xt + 3.0;
            }
            put(
                value,
                &small,
                weak,
                Pos2::new(value_x, row.center().y - value_size.y * 0.5),
            );
            let label = format!("ω of {}: {:.2}, {}", f.name, f.omega, f.decision);
            let mut hover = format!("{}: ω {:.2} · {:#}", f.name, f.omega, f.decision);
            if !f.history.is_empty() {
                let also: Vec<String> = f.history.iter().map(ToString::to_string).collect();
                hover.push_str(&format!("\nalso: {}", also.join("; ")));
            }
            let id = ui.scope_id().with(("omega-row", self.arm, sk.index, j));
            let resp = ui.interact(row, id, Sense::hover());
            resp.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Label, true, &label));
            resp.on_hover_text(hover);
        }

        // τ_ω across the rows, ticks under them.
        let xt = x_of(tau);
        painter.line_segment(
            [Pos2::new(xt, top - 2.0), Pos2::new(xt, bottom + 2.0)],
            Stroke::new(1.5, red),
        );
        for (v, s) in [(0.0, "0"), (0.5, "0.5"), (1.0, "1")] {
            let w = width_of(s, &small);
            let x = x_of(v);
            painter.line_segment(
                [Pos2::new(x, bottom), Pos2::new(x, bottom + 3.0)],
                Stroke::new(1.0, weak),
            );
            put(
                s.to_string(),
                &small,
                weak,
                Pos2::new(x - w * 0.5, bottom + 3.0),
            );
        }
        self.labels.extend(drawn);
    }
}
