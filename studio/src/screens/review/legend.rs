//! The M plot's legend, in a column beside the plot. egui_plot draws its legend inside the
//! plot's corner, where it covered the curves of the last skill in every task; beside the
//! plot it covers nothing. Each entry shows its mark as the plot draws it (a curve, the τ_M
//! line, the cursor, a dotted skill boundary), and a frame's entry hides or shows its curve
//! on a click, as egui_plot's legend did. When the entries do not fit the plot's height they
//! go on in another column.

use std::collections::BTreeSet;

use egui::{Color32, FontId, Pos2, Rect, Sense, Stroke, Vec2};

use dynamac_annotator::review::ArmReview;

use crate::labels::{self, Drawn, GAP};
use crate::palette::{self, FramePalette};

/// Height of one entry, points.
const ROW_H: f32 = 16.0;
/// Size of the entries' names.
const FONT: f32 = 12.0;
/// Width of an entry's mark, points.
const MARK_W: f32 = 18.0;
/// Room around the entries, points.
const PAD: f32 = 6.0;

/// How an entry's mark is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Mark {
    /// A frame's `M_t` curve (a click hides it).
    Curve,
    /// The τ_M line, across the plot.
    Threshold,
    /// The demo cursor, up the plot.
    Cursor,
    /// A skill boundary, dotted up the plot.
    Boundary,
}

/// One entry.
#[derive(Debug, Clone)]
pub(super) struct Entry {
    pub name: String,
    pub color: Color32,
    pub mark: Mark,
}

/// The legend of `arm`'s M plot: its frames in palette order (`world` first), then the
/// plot's own lines (skill boundaries only when there are skills to bound).
pub(super) fn entries(frames: &FramePalette, arm: &ArmReview) -> Vec<Entry> {
    let shown = |n: &str| {
        arm.skills
            .iter()
            .any(|sk| sk.frames.iter().any(|f| f.name == n))
    };
    let mut entries: Vec<Entry> = frames
        .names()
        .iter()
        .filter(|n| shown(n))
        .map(|n| Entry {
            name: n.clone(),
            color: frames.color(n),
            mark: Mark::Curve,
        })
        .collect();
    entries.push(Entry {
        name: "τ_M".into(),
        color: palette::TAU,
        mark: Mark::Threshold,
    });
    entries.push(Entry {
        name: "cursor".into(),
        color: palette::CURSOR,
        mark: Mark::Cursor,
    });
    if arm.skills.len() > 1 {
        entries.push(Entry {
            name: "skill boundary".into(),
            color: palette::BOUNDARY,
            mark: Mark::Boundary,
        });
    }
    entries
}

fn font() -> FontId {
    FontId::proportional(FONT)
}

/// Entries per column in a legend `height` tall.
fn rows_per_column(height: f32) -> usize {
    (((height - 2.0 * PAD) / ROW_H).floor() as usize).max(1)
}

/// The width the legend of `entries` takes beside a plot `height` tall: one column per
/// `rows_per_column` entries, each as wide as the longest name, at most `max_w` (names are
/// elided then).
pub(super) fn width(ui: &egui::Ui, entries: &[Entry], height: f32, max_w: f32) -> f32 {
    let longest = entries
        .iter()
        .map(|e| text_width(ui, &e.name))
        .fold(0.0, f32::max);
    let columns = entries.len().div_ceil(rows_per_column(height)).max(1);
    (columns as f32 * (MARK_W + GAP + longest + GAP) + 2.0 * PAD).min(max_w)
}

fn text_width(ui: &egui::Ui, s: &str) -> f32 {
    ui.painter()
        .layout_no_wrap(s.to_string(), font(), Color32::WHITE)
        .size()
        .x
}

/// Draws the legend in `rect`; a click on a curve's entry adds its name to `hidden` or
/// takes it out. Every name drawn goes to `drawn`, with `rect` as the area it must stay in.
pub(super) fn show(
    ui: &mut egui::Ui,
    rect: Rect,
    entries: &[Entry],
    hidden: &mut BTreeSet<String>,
    drawn: &mut Vec<Drawn>,
) {
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
    let rows = rows_per_column(rect.height());
    let columns = entries.len().div_ceil(rows).max(1);
    let col_w = (rect.width() - 2.0 * PAD) / columns as f32;
    let weak = ui.visuals().weak_text_color();
    for (i, e) in entries.iter().enumerate() {
        let (col, row) = (i / rows, i % rows);
        let cell = Rect::from_min_size(
            Pos2::new(
                rect.left() + PAD + col as f32 * col_w,
                rect.top() + PAD + row as f32 * ROW_H,
            ),
            Vec2::new(col_w, ROW_H),
        );
        let off = hidden.contains(&e.name);
        let color = if off { weak } else { e.color };
        mark(&painter, cell, e.mark, color);
        // A frame's name in its colour, as everywhere in the screen; the plot's own lines
        // in the text colour (the boundaries' dark grey was hard to read as text).
        let text_color = match (off, e.mark) {
            (true, _) => weak,
            (false, Mark::Curve) => e.color,
            (false, _) => ui.visuals().text_color(),
        };
        let text_x = cell.left() + MARK_W + GAP;
        let name = labels::elide(&e.name, cell.right() - text_x - GAP, |s| text_width(ui, s));
        let galley = painter.layout_no_wrap(name.clone(), font(), text_color);
        let size = galley.size();
        let min = Pos2::new(text_x, cell.center().y - size.y * 0.5);
        painter.galley(min, galley, text_color);
        drawn.push(Drawn::new(name, min, size, rect));
        if e.mark == Mark::Curve {
            let id = ui.scope_id().with(("m-legend", &e.name));
            let resp = ui.interact(cell, id, Sense::click());
            let what = if off { "show" } else { "hide" };
            resp.widget_info(|| {
                egui::WidgetInfo::labeled(
                    egui::Role::Button,
                    true,
                    format!("{what} the M curve of {}", e.name),
                )
            });
            if resp
                .on_hover_text(format!("{}: click to {what} its curve", e.name))
                .clicked()
                && !hidden.remove(&e.name)
            {
                hidden.insert(e.name.clone());
            }
        }
    }
}

/// An entry's mark in the left of `cell`, as the plot draws it.
fn mark(painter: &egui::Painter, cell: Rect, mark: Mark, color: Color32) {
    let x0 = cell.left() + 2.0;
    let x1 = cell.left() + MARK_W - 2.0;
    let (cx, cy) = (0.5 * (x0 + x1), cell.center().y);
    let up = [
        Pos2::new(cx, cell.top() + 2.0),
        Pos2::new(cx, cell.bottom() - 2.0),
    ];
    match mark {
        Mark::Curve => {
            painter.line_segment(
                [Pos2::new(x0, cy), Pos2::new(x1, cy)],
                Stroke::new(2.5, color),
            );
        }
        Mark::Threshold => {
            painter.line_segment(
                [Pos2::new(x0, cy), Pos2::new(x1, cy)],
                Stroke::new(1.5, color),
            );
        }
        Mark::Cursor => {
            painter.line_segment(up, Stroke::new(1.5, color));
        }
        Mark::Boundary => {
            painter.extend(egui::Shape::dotted_line(&up, color, 3.0, 1.0));
        }
    }
}
