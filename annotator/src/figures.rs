//! The review as figures a person reads without the code: the paper's Fig. 3 (per candidate
//! frame, the local pose with its spread and the precision `M_t` on a log axis, coloured by
//! link, skill boundaries dashed) and Fig. 5 (ω per skill and frame, the τ_ω line, selected
//! frames filled). Each is written as PNG and SVG.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use plotters::style::FontStyle;
use thiserror::Error;

use crate::review::{ArmReview, Review};
use dynamac_trainer::FrameKind;

/// DejaVu Sans (bundled, so figures and the studio draw the same glyphs on every machine:
/// arrows, Greek, symbols).
pub static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// A figure could not be drawn or written.
#[derive(Debug, Error)]
#[error("{path}: drawing the figure: {problem}")]
pub struct FigureError {
    /// The file.
    pub path: PathBuf,
    /// What failed.
    pub problem: String,
}

const LINK: RGBColor = RGBColor(230, 120, 20);
const NO_LINK: RGBColor = RGBColor(31, 119, 180);
const POSE: RGBColor = RGBColor(44, 160, 44);
const THRESHOLD: RGBColor = RGBColor(200, 30, 30);
const BOUNDARY: RGBColor = RGBColor(90, 90, 90);
const UNSELECTED: RGBColor = RGBColor(200, 200, 200);

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font parses (a unit test renders with it); a failure would show as
        // missing text, not as a crash.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// The files a figure was written to.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The PNG.
    pub png: PathBuf,
    /// The SVG.
    pub svg: PathBuf,
}

/// Writes every figure of a review into `dir` (`<task>-<arm>-links.{png,svg}` per arm and
/// `<task>-selection.{png,svg}`).
pub fn write_all(review: &Review, dir: &Path) -> Result<Vec<Written>, FigureError> {
    std::fs::create_dir_all(dir).map_err(|e| FigureError {
        path: dir.into(),
        problem: e.to_string(),
    })?;
    let mut out = Vec::new();
    for arm in &review.arms {
        let stem = dir.join(format!("{}-{}-links", review.task, arm.arm));
        out.push(write_both(review, Figure::Links(arm), &stem)?);
    }
    let stem = dir.join(format!("{}-selection", review.task));
    out.push(write_both(review, Figure::Selection, &stem)?);
    Ok(out)
}

type DrawResult = Result<(), String>;

/// Which figure to draw.
#[derive(Clone, Copy)]
enum Figure<'a> {
    /// Fig. 3 of one arm.
    Links(&'a ArmReview),
    /// Fig. 5.
    Selection,
}

impl Figure<'_> {
    fn size(self, review: &Review) -> (u32, u32) {
        match self {
            Figure::Links(arm) => links_size(arm),
            Figure::Selection => selection_size(review),
        }
    }

    fn draw<DB: DrawingBackend>(
        self,
        review: &Review,
        area: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        match self {
            Figure::Links(arm) => draw_links(review, arm, area),
            Figure::Selection => draw_selection(review, area),
        }
    }
}

fn write_both(review: &Review, figure: Figure<'_>, stem: &Path) -> Result<Written, FigureError> {
    register_font();
    let size = figure.size(review);
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let fail = |path: &Path, problem: String| FigureError {
        path: path.into(),
        problem,
    };
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        figure.draw(review, &root).map_err(|e| fail(&png, e))?;
        root.present().map_err(|e| fail(&png, e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        figure.draw(review, &root).map_err(|e| fail(&svg, e))?;
        root.present().map_err(|e| fail(&svg, e.to_string()))?;
    }
    Ok(Written { png, svg })
}

/// The frames Fig. 3 shows: every candidate but the virtual frames (which exist only from
/// their skill on; Fig. 5 shows their ω).
fn link_frames(arm: &ArmReview) -> Vec<String> {
    arm.skills
        .first()
        .map(|s| {
            s.frames
                .iter()
                .filter(|f| f.kind != FrameKind::Virtual)
                .map(|f| f.name.clone())
                .collect()
        })
        .unwrap_or_default()
}

const PANEL_H: u32 = 230;
const TITLE_H: u32 = 70;

fn links_size(arm: &ArmReview) -> (u32, u32) {
    (
        1300,
        TITLE_H + PANEL_H * link_frames(arm).len().max(1) as u32,
    )
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Fig. 3 for one arm, on demo 0's own time axis.
fn draw_links<DB: DrawingBackend>(
    review: &Review,
    arm: &ArmReview,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let frames = link_frames(arm);
    let demo0 = arm.demos.first().map(|d| d.episode.as_str()).unwrap_or("");
    let (title, body) = root.split_vertically(TITLE_H);
    title
        .titled(
            &format!(
                "{} · arm {}: link analysis per candidate frame (demo {demo0})",
                review.task, arm.arm
            ),
            (FAMILY, 24),
        )
        .map_err(err)?;
    let tau = format!("τ_M = {} (right axis)", review.tau_m);
    let legend: [(&str, RGBColor, bool); 5] = [
        (
            "local end-effector position in the frame, mean of x, y, z (left axis) ± total std",
            POSE,
            false,
        ),
        ("precision M_t, no link (right axis, log)", NO_LINK, false),
        ("M_t, linked", LINK, false),
        (&tau, THRESHOLD, true),
        ("skill boundary", BOUNDARY, true),
    ];
    let style = (FAMILY, 14).into_text_style(&title);
    let mut x = 12;
    for (text, colour, dashed) in legend {
        let y = 48;
        if dashed {
            for k in 0..3 {
                title
                    .draw(&PathElement::new(
                        vec![(x + 8 * k, y), (x + 8 * k + 5, y)],
                        colour.stroke_width(2),
                    ))
                    .map_err(err)?;
            }
        } else {
            title
                .draw(&PathElement::new(
                    vec![(x, y), (x + 22, y)],
                    colour.stroke_width(3),
                ))
                .map_err(err)?;
        }
        title
            .draw_text(text, &style, (x + 28, y - 8))
            .map_err(err)?;
        let w = title
            .estimate_text_size(text, &style)
            .map_or(200, |(w, _)| w as i32);
        x += 28 + w + 24;
    }
    let duration = arm.demos.first().map_or(1.0, |d| d.duration_s.max(1e-3));
    let panels = body.split_evenly((frames.len().max(1), 1));
    for (name, panel) in frames.iter().zip(&panels) {
        draw_link_panel(review, arm, name, (demo0, duration), panel)?;
    }
    Ok(())
}

fn draw_link_panel<DB: DrawingBackend>(
    review: &Review,
    arm: &ArmReview,
    name: &str,
    (demo0, duration): (&str, f64),
    panel: &DrawingArea<DB, Shift>,
) -> DrawResult {
    // Demo 0's curves, skill after skill.
    let mut pose: Vec<(f64, f64, f64)> = Vec::new();
    let mut m_segments: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
    for s in &arm.skills {
        let Some(f) = s.frames.iter().find(|f| f.name == name) else {
            continue;
        };
        let mut seg = Vec::with_capacity(f.m_curve.len());
        for (step, m) in f.m_curve.iter().enumerate() {
            let t = s.time_of(0, step);
            seg.push((t, m.max(1e-12)));
            if let (Some(mean), Some(std)) = (f.local_mean.get(step), f.local_std.get(step)) {
                pose.push((t, *mean, *std));
            }
        }
        m_segments.push((f.linked(), seg));
    }
    let (lo, hi) = pose
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, m, s)| {
            (a.min(m - s), b.max(m + s))
        });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        let pad = 0.08 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (-1.0, 1.0)
    };
    let m_all = m_segments.iter().flat_map(|(_, s)| s.iter().map(|p| p.1));
    let (m_lo, m_hi) = m_all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), m| {
        (a.min(m), b.max(m))
    });
    let m_lo = (m_lo.min(review.tau_m) / 3.0).max(1e-9);
    let m_hi = (m_hi.max(review.tau_m) * 3.0).max(m_lo * 10.0);

    let mut chart = ChartBuilder::on(panel)
        .caption(format!("frame {name}"), (FAMILY, 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(80)
        .right_y_label_area_size(80)
        .build_cartesian_2d(0.0..duration, lo..hi)
        .map_err(err)?
        .set_secondary_coord(0.0..duration, (m_lo..m_hi).log_scale());
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(format!("time in demo {demo0} [s]"))
        .y_desc("local position [m]")
        // Two decimals, and no "-0.00" for a tick at zero.
        .y_label_formatter(&|v| format!("{:.2}", if v.abs() < 5e-3 { 0.0 } else { *v }))
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .draw()
        .map_err(err)?;
    chart
        .configure_secondary_axes()
        .y_desc("M_t [m, rad]")
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(err)?;

    let band: Vec<(f64, f64)> = pose
        .iter()
        .map(|(t, m, s)| (*t, m + s))
        .chain(pose.iter().rev().map(|(t, m, s)| (*t, m - s)))
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(band, POSE.mix(0.2).filled())))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            pose.iter().map(|(t, m, _)| (*t, *m)),
            POSE.stroke_width(2),
        ))
        .map_err(err)?;
    for (linked, seg) in &m_segments {
        let colour = if *linked { LINK } else { NO_LINK };
        chart
            .draw_secondary_series(LineSeries::new(seg.iter().copied(), colour.stroke_width(2)))
            .map_err(err)?;
    }
    chart
        .draw_secondary_series(DashedLineSeries::new(
            [(0.0, review.tau_m), (duration, review.tau_m)],
            6,
            4,
            THRESHOLD.stroke_width(1),
        ))
        .map_err(err)?;
    if let Some(d) = arm.demos.first() {
        for b in &d.boundaries {
            chart
                .draw_series(DashedLineSeries::new(
                    [(b.t, lo), (b.t, hi)],
                    5,
                    5,
                    BOUNDARY.stroke_width(1),
                ))
                .map_err(err)?;
        }
    }
    Ok(())
}

const CELL_W: u32 = 420;
const ROW_H: u32 = 26;

fn selection_rows(review: &Review) -> usize {
    review
        .arms
        .iter()
        .flat_map(|a| a.skills.iter().map(|s| s.frames.len()))
        .max()
        .unwrap_or(1)
}

fn selection_size(review: &Review) -> (u32, u32) {
    let cols = review
        .arms
        .iter()
        .map(|a| a.skills.len())
        .max()
        .unwrap_or(1);
    let cell_h = 90 + ROW_H * selection_rows(review) as u32;
    (
        (CELL_W * cols as u32).max(900),
        TITLE_H + cell_h * review.arms.len().max(1) as u32,
    )
}

/// Fig. 5: one panel per arm and skill, a bar of ω per candidate frame.
fn draw_selection<DB: DrawingBackend>(
    review: &Review,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let (title, body) = root.split_vertically(TITLE_H);
    title
        .titled(
            &format!("{}: frame selection by relative precision ω", review.task),
            (FAMILY, 24),
        )
        .map_err(err)?;
    // Two lines, so the legend fits the narrowest figure (three skills, 900 px).
    let legend = [
        format!(
            "blue bars: selected (ω > τ_ω = {}, red line, or pinned) · grey: not selected · linked: moves with the end-effector, not a candidate",
            review.tau_omega
        ),
        "stale: another arm that copies the past, relays an object this skill follows, or follows it on its way · ✎: a human decided".to_string(),
    ];
    for (i, line) in legend.iter().enumerate() {
        title
            .draw_text(
                line,
                &(FAMILY, 14).into_text_style(&title),
                (12, 38 + 18 * i as i32),
            )
            .map_err(err)?;
    }
    let cols = review
        .arms
        .iter()
        .map(|a| a.skills.len())
        .max()
        .unwrap_or(1);
    let rows = body.split_evenly((review.arms.len().max(1), 1));
    for (arm, row) in review.arms.iter().zip(&rows) {
        let cells = row.split_evenly((1, cols));
        for (skill, cell) in arm.skills.iter().zip(&cells) {
            let names: Vec<String> = skill
                .frames
                .iter()
                .map(|f| {
                    let mark = if f.by_human() { " ✎" } else { "" };
                    format!("{}{mark}", f.name)
                })
                .collect();
            let n = names.len();
            let mut chart = ChartBuilder::on(cell)
                .caption(
                    format!(
                        "arm {} · skill {} · models {}",
                        arm.arm,
                        skill.index,
                        skill.hand.describe()
                    ),
                    (FAMILY, 15),
                )
                .margin(10)
                .x_label_area_size(34)
                .y_label_area_size(170)
                .build_cartesian_2d(0.0..1.12, (0..n.saturating_sub(1)).into_segmented())
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_y_mesh()
                .x_desc("ω")
                .x_labels(7)
                .x_label_formatter(&|v| {
                    if *v <= 1.0 + 1e-9 {
                        format!("{v:.1}")
                    } else {
                        String::new()
                    }
                })
                .y_labels(n)
                .label_style((FAMILY, 12))
                .axis_desc_style((FAMILY, 13))
                .y_label_formatter(&|v| match v {
                    SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                    _ => String::new(),
                })
                .draw()
                .map_err(err)?;
            chart
                .draw_series(skill.frames.iter().enumerate().map(|(i, f)| {
                    let colour = if f.selected() {
                        NO_LINK.filled()
                    } else {
                        UNSELECTED.filled()
                    };
                    let mut bar = Rectangle::new(
                        [
                            (0.0, SegmentValue::Exact(i)),
                            (f.omega.clamp(0.0, 1.0), SegmentValue::Exact(i + 1)),
                        ],
                        colour,
                    );
                    bar.set_margin(4, 4, 0, 0);
                    bar
                }))
                .map_err(err)?;
            // Each bar's ω right of it and clear of the τ_ω line, with the decision when ω
            // alone did not make it; a linked frame says how it is linked.
            chart
                .draw_series(skill.frames.iter().enumerate().map(|(i, f)| {
                    if f.linked() {
                        return Text::new(
                            format!("{:#}", f.decision),
                            (0.02, SegmentValue::CenterOf(i)),
                            (FAMILY, 12).into_font().color(&LINK),
                        );
                    }
                    let x = f.omega.clamp(0.0, 1.0);
                    let x = if x < review.tau_omega + 0.1 {
                        x.max(review.tau_omega) + 0.02
                    } else {
                        x + 0.01
                    };
                    let text = if f.decision.by_omega() {
                        format!("{:.2}", f.omega)
                    } else {
                        format!("{:.2} · {:#}", f.omega, f.decision)
                    };
                    Text::new(
                        text,
                        (x, SegmentValue::CenterOf(i)),
                        (FAMILY, 11).into_font(),
                    )
                }))
                .map_err(err)?;
            chart
                .draw_series(DashedLineSeries::new(
                    [
                        (review.tau_omega, SegmentValue::Exact(0)),
                        (review.tau_omega, SegmentValue::Last),
                    ],
                    5,
                    4,
                    THRESHOLD.stroke_width(2),
                ))
                .map_err(err)?;
        }
    }
    Ok(())
}
