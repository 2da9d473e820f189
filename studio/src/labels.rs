//! Text labels placed in lanes so that none covers another.
//!
//! egui_plot writes a span's name inside the span, so the "… linked" names of two frames
//! linked in one skill printed over each other. Labels are placed here instead: each as near
//! its anchor as the area allows, in the first lane where it clears every label already
//! there.

use egui::{Pos2, Rect, Vec2};

/// Space between two labels in one lane, points.
pub const GAP: f32 = 6.0;

/// Where one label went: its lane (0 = the first) and its left edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    /// Lane, from the top.
    pub lane: usize,
    /// Left edge, points.
    pub x: f32,
}

/// Places labels of `widths` anchored at `anchors` (their wanted left edges) between `left`
/// and `right`: each is moved inside the area (a label wider than the area starts at `left`;
/// callers elide text first), then takes the first lane where it clears every label there by
/// [`GAP`]. Labels are placed in order of their anchors, so lanes fill left to right.
pub fn place(anchors: &[f32], widths: &[f32], left: f32, right: f32) -> Vec<Placed> {
    let mut order: Vec<usize> = (0..anchors.len().min(widths.len())).collect();
    order.sort_by(|&a, &b| anchors[a].total_cmp(&anchors[b]));
    let mut lane_ends: Vec<f32> = Vec::new();
    let mut out = vec![Placed { lane: 0, x: left }; order.len()];
    for i in order {
        let x = anchors[i].min(right - widths[i]).max(left);
        let lane = match lane_ends.iter().position(|end| *end + GAP <= x) {
            Some(l) => l,
            None => {
                lane_ends.push(f32::NEG_INFINITY);
                lane_ends.len() - 1
            }
        };
        lane_ends[lane] = x + widths[i];
        out[i] = Placed { lane, x };
    }
    out
}

/// How many lanes a placement uses.
pub fn lanes(placed: &[Placed]) -> usize {
    placed.iter().map(|p| p.lane + 1).max().unwrap_or(0)
}

/// A label as drawn, kept for tests (and nothing else): its text, the rectangle it covers
/// and the area it had to stay in.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    /// The text as shown (elided if it did not fit).
    pub text: String,
    /// Where it was painted.
    pub rect: Rect,
    /// The area it belongs to (a plot's strip, a chart); outside it, it was clipped.
    pub area: Rect,
}

impl Drawn {
    /// A label of `size` at `min` in `area`.
    pub fn new(text: impl Into<String>, min: Pos2, size: Vec2, area: Rect) -> Self {
        Self {
            text: text.into(),
            rect: Rect::from_min_size(min, size),
            area,
        }
    }
}

/// `text` shortened with "…" until `width_of` it is at most `max` (at least the ellipsis).
pub fn elide(text: &str, max: f32, width_of: impl Fn(&str) -> f32) -> String {
    if width_of(text) <= max {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    for n in (0..chars.len()).rev() {
        let s: String = chars[..n].iter().chain(std::iter::once(&'…')).collect();
        if width_of(&s) <= max {
            return s;
        }
    }
    "…".to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_at_one_anchor_take_lanes_of_their_own() {
        // lift_tray's right arm, skill 2: "right_ee linked" and "tray linked" at one span.
        let p = place(&[100.0, 100.0, 400.0], &[110.0, 80.0, 90.0], 50.0, 900.0);
        assert_eq!(p[0], Placed { lane: 0, x: 100.0 });
        assert_eq!(p[1], Placed { lane: 1, x: 100.0 });
        assert_eq!(p[2], Placed { lane: 0, x: 400.0 });
        assert_eq!(lanes(&p), 2);
    }

    #[test]
    fn labels_stay_inside_and_clear_each_other() {
        let anchors: Vec<f32> = (0..30).map(|i| (i * 37 % 500) as f32).collect();
        let widths: Vec<f32> = (0..30).map(|i| 40.0 + (i * 13 % 90) as f32).collect();
        let p = place(&anchors, &widths, 20.0, 480.0);
        for (i, a) in p.iter().enumerate() {
            assert!(a.x >= 20.0 && a.x + widths[i] <= 480.0, "{i}: {a:?}");
            for (j, b) in p.iter().enumerate().skip(i + 1) {
                let apart = a.x + widths[i] + GAP <= b.x || b.x + widths[j] + GAP <= a.x;
                assert!(
                    a.lane != b.lane || apart,
                    "{i} and {j} overlap: {a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn elides_to_fit() {
        let w = |s: &str| s.chars().count() as f32 * 10.0;
        assert_eq!(elide("right_ee linked", 200.0, w), "right_ee linked");
        assert_eq!(elide("right_ee linked", 50.0, w), "righ…");
        assert_eq!(elide("right_ee linked", 5.0, w), "…");
    }
}
