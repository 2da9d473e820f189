//! The M plot: `M_t` of every frame of the shown arm's skills on a log axis, the τ_M line,
//! linked skills shaded, the "… linked" names in lanes above the plot, and the legend in a
//! column beside it (`legend`).
//!
//! egui_plot writes a span's name inside the span, so two frames linked in one skill (tray
//! and right_ee in lift_tray) printed their names over each other. The spans are drawn
//! unnamed and the names placed by [`labels::place`] in a strip above the plot, each at its
//! span's start, in lanes that never overlap.

use egui::{Color32, FontId, Pos2, Rect, Sense, Vec2};
use egui_plot::{HLine, Line, LineStyle, Plot, PlotPoints, PlotTransform, Span, VLine};

use super::legend;
use super::{CURVE_POINTS, ReviewState};
use crate::context::Settings;
use crate::decimate;
use crate::labels::{self, Drawn};
use crate::palette;

/// Height of one lane of link names, points.
const LANE_H: f32 = 16.0;
/// Size of the link names.
const LABEL_FONT: f32 = 12.0;
/// The plot's smallest height, points.
const MIN_PLOT_H: f32 = 120.0;
/// The plot's smallest width, points.
const MIN_PLOT_W: f32 = 200.0;
/// The most of the width the legend may take (longer names are elided).
const MAX_LEGEND_SHARE: f32 = 0.3;

/// A linked skill of one frame, in the shown demo's time.
struct LinkSpan {
    from: f64,
    to: f64,
    text: String,
    color: Color32,
}

impl ReviewState {
    /// The M plot in `height` points (the lanes of link names included).
    pub(super) fn m_plot(&mut self, ui: &mut egui::Ui, settings: &Settings, height: f32) {
        let Some(r) = &self.review else { return };
        let Some(arm) = r.arms.get(self.arm) else {
            return;
        };
        let palette = &self.palette;
        let demo = self.demo;
        let episode = r.episodes.get(demo).cloned().unwrap_or_default();
        let log_tau = settings.tau_m.log10();
        let cursor = self.cursor_t;
        let links: Vec<LinkSpan> = arm
            .skills
            .iter()
            .flat_map(|sk| {
                let (from, to) = sk.spans.get(demo).copied().unwrap_or((0.0, 0.0));
                sk.frames
                    .iter()
                    .filter(|f| f.linked())
                    .map(move |f| LinkSpan {
                        from,
                        to,
                        text: format!("{} linked", f.name),
                        color: palette.color(&f.name),
                    })
            })
            .collect();
        let duration = arm.demos.get(demo).map_or(1.0, |d| d.duration_s);
        let entries = legend::entries(palette, arm);
        let full_width = ui.available_width();
        // The plot's x axis is known once it is shown: the lanes come from the previous
        // frame's axis (or, at first, the demo across the whole width); a change of lanes
        // asks for one more frame.
        let guess = self.m_transform.unwrap_or_else(|| {
            let left = ui.cursor().left();
            PlotTransform::new(
                Rect::from_min_size(Pos2::new(left, 0.0), Vec2::new(full_width, 100.0)),
                egui_plot::PlotBounds::from_min_max([0.0, 0.0], [duration.max(1e-3), 1.0]),
                egui::Vec2b::FALSE,
            )
        });
        let font = FontId::proportional(LABEL_FONT);
        let lanes_of = |v: &[(usize, String, labels::Placed)]| {
            v.iter().map(|x| x.2.lane + 1).max().unwrap_or(0)
        };
        let n_lanes = lanes_of(&lay_out(ui, &links, &guess, &font));
        let (strip, _) = ui.allocate_exact_size(
            Vec2::new(full_width, n_lanes as f32 * LANE_H),
            Sense::hover(),
        );
        let plot_h = (height - strip.height()).max(MIN_PLOT_H);
        let legend_w = legend::width(ui, &entries, plot_h, full_width * MAX_LEGEND_SHARE);
        let plot_w = (full_width - legend_w - ui.spacing().item_spacing.x).max(MIN_PLOT_W);
        let hidden = &self.hidden;
        let (resp, legend_rect) = ui
            .horizontal_top(|ui| {
                let resp = Plot::new(("m-curves", self.arm))
                    .width(plot_w)
                    .height(plot_h)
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
                                let color = palette.color(&f.name);
                                if f.linked() {
                                    // Unnamed: its name goes in the lanes above the plot.
                                    plot.span(
                                        Span::new("", a..=b)
                                            .fill(color.gamma_multiply(0.12))
                                            .border_width(0.0),
                                    );
                                }
                                if hidden.contains(&f.name) {
                                    continue;
                                }
                                let pts: Vec<[f64; 2]> = f
                                    .m_curve
                                    .iter()
                                    .enumerate()
                                    .map(|(s, m)| [sk.time_of(demo, s), m.max(1e-6).log10()])
                                    .collect();
                                let pts = decimate::min_max(&pts, CURVE_POINTS);
                                let mut line =
                                    Line::new(f.name.clone(), PlotPoints::new(pts)).color(color);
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
                                        .color(palette::BOUNDARY)
                                        .style(LineStyle::dotted_dense()),
                                );
                            }
                        }
                        plot.hline(HLine::new("τ_M", log_tau).color(palette::TAU));
                        plot.vline(VLine::new("cursor", cursor).color(palette::CURSOR));
                        plot.pointer_coordinate()
                    });
                let (legend_rect, _) =
                    ui.allocate_exact_size(Vec2::new(legend_w, plot_h), Sense::hover());
                (resp, legend_rect)
            })
            .inner;
        legend::show(
            ui,
            legend_rect,
            &entries,
            &mut self.hidden,
            &mut self.labels,
        );
        let placed = lay_out(ui, &links, &resp.transform, &font);
        if lanes_of(&placed) != n_lanes {
            ui.ctx().request_repaint();
        }
        let frame = *resp.transform.frame();
        let area = Rect::from_x_y_ranges(frame.x_range(), strip.y_range());
        let painter = ui.painter_at(area);
        for (i, text, p) in &placed {
            let Some(link) = links.get(*i) else { continue };
            if p.lane >= n_lanes {
                continue;
            }
            let galley = painter.layout_no_wrap(text.clone(), font.clone(), link.color);
            let min = Pos2::new(p.x, strip.top() + p.lane as f32 * LANE_H);
            let size = galley.size();
            painter.rect_filled(
                Rect::from_min_size(min, size).expand(1.0),
                2.0,
                link.color.gamma_multiply(0.15),
            );
            painter.galley(min, galley, link.color);
            self.labels.push(Drawn::new(text.clone(), min, size, area));
        }
        self.m_frame = Some(frame);
        self.m_transform = Some(resp.transform);
        if resp.response.clicked()
            && let Some(p) = resp.inner
        {
            self.cursor_t = p.x.max(0.0);
        }
    }
}

/// The names of the link spans visible on the plot's x axis `t`: for each its index in
/// `links`, its text elided to the plot's width, and where it goes.
fn lay_out(
    ui: &egui::Ui,
    links: &[LinkSpan],
    t: &PlotTransform,
    font: &FontId,
) -> Vec<(usize, String, labels::Placed)> {
    let frame = *t.frame();
    let bounds = t.bounds();
    let width_of = |s: &str| {
        ui.painter()
            .layout_no_wrap(s.to_string(), font.clone(), Color32::WHITE)
            .size()
            .x
    };
    let visible: Vec<(usize, String)> = links
        .iter()
        .enumerate()
        .filter(|(_, l)| l.to >= bounds.min()[0] && l.from <= bounds.max()[0])
        .map(|(i, l)| (i, labels::elide(&l.text, frame.width(), width_of)))
        .collect();
    let anchors: Vec<f32> = visible
        .iter()
        .map(|(i, _)| t.position_from_point_x(links[*i].from))
        .collect();
    let widths: Vec<f32> = visible.iter().map(|(_, s)| width_of(s)).collect();
    let placed = labels::place(&anchors, &widths, frame.left(), frame.right());
    visible
        .into_iter()
        .zip(placed)
        .map(|((i, s), p)| (i, s, p))
        .collect()
}
