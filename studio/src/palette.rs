//! Frame colours: every frame of a review gets its own, far apart from the others.
//!
//! A colour picked by hashing the frame's name gave two frames of one review the same
//! colour (`left_ee@skill2` and `right_ee` in lift_tray), so the M curves could not be told
//! apart. A review's frames are instead numbered (`world` first, the others by name) and
//! take the palette's entries in turn; the palette's entries are at least
//! [`MIN_DELTA_E`] apart in CIELAB and from the colours the plots keep for other things
//! ([`TAU`], [`CURSOR`], [`BOUNDARY`]), and [`MIN_DELTA_E_TAU`] from the τ lines' red.

use egui::Color32;

/// The smallest CIE76 ΔE between two entries of [`PALETTE`] (a ΔE near 2 is the smallest
/// difference a person notices side by side; curves on a dark plot need far more).
pub const MIN_DELTA_E: f32 = 25.0;

/// How far every entry stays from the τ lines' red: a τ_M line runs across the M plot as
/// the curves do, and Okabe–Ito's vermillion (ΔE 32 from it) read as the same line where a
/// curve ran along τ_M (stack_wine's rack, store_bottle's `left_ee@skill0`).
pub const MIN_DELTA_E_TAU: f32 = 40.0;

/// The τ_M and τ_ω threshold lines (and their labels).
pub const TAU: Color32 = Color32::from_rgb(220, 60, 60);
/// The demo cursor on the timeline and the M plot: white, so it is told from the τ_M line
/// (both were red).
pub const CURSOR: Color32 = Color32::from_rgb(235, 235, 235);
/// Skill boundaries on the M plot (dotted): a darker grey than `world`'s, which they
/// shared.
pub const BOUNDARY: Color32 = Color32::from_rgb(80, 80, 80);

/// Colours for frames on a dark background: grey for `world`, six of Okabe–Ito's
/// colour-blind-safe colours (its vermillion, too near the τ lines' red, gave way to a
/// brown: a green there ran beside `right_ee`'s lime in store_bottle and read as one),
/// then eight chosen greedily to be as far as possible from all before them and
/// from the plots' own colours (a unit test checks the spread).
pub const PALETTE: [Color32; 16] = [
    Color32::from_rgb(150, 150, 150),
    Color32::from_rgb(86, 180, 233),
    Color32::from_rgb(230, 159, 0),
    Color32::from_rgb(0, 158, 115),
    Color32::from_rgb(204, 121, 167),
    Color32::from_rgb(160, 100, 50),
    Color32::from_rgb(240, 228, 66),
    Color32::from_rgb(0, 114, 178),
    Color32::from_rgb(204, 0, 255),
    Color32::from_rgb(0, 255, 0),
    Color32::from_rgb(136, 119, 255),
    Color32::from_rgb(255, 0, 170),
    Color32::from_rgb(153, 255, 136),
    Color32::from_rgb(119, 136, 34),
    Color32::from_rgb(255, 170, 136),
    Color32::from_rgb(0, 255, 255),
];

/// The colours the plots use for other things, which no frame may look like.
pub const RESERVED: [Color32; 3] = [TAU, CURSOR, BOUNDARY];

/// The colour of each frame of one review.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FramePalette {
    /// Frame names in the order they take colours: `world` first, then by name.
    names: Vec<String>,
}

impl FramePalette {
    /// A palette over these frame names (repeats are one frame).
    pub fn new<'a>(names: impl IntoIterator<Item = &'a str>) -> Self {
        let mut names: Vec<String> = names.into_iter().map(str::to_string).collect();
        names.sort_by(|a, b| (a != "world", a).cmp(&(b != "world", b)));
        names.dedup();
        Self { names }
    }

    /// The palette of every frame of every arm and skill of a review, so a frame keeps its
    /// colour across skills, arms and plots.
    pub fn of_review(review: &dynamac_annotator::review::Review) -> Self {
        Self::new(
            review
                .arms
                .iter()
                .flat_map(|a| &a.skills)
                .flat_map(|s| &s.frames)
                .map(|f| f.name.as_str()),
        )
    }

    /// The frames it colours, in palette order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The colour of `name`; a frame the palette does not know (a review being replaced)
    /// is grey.
    pub fn color(&self, name: &str) -> Color32 {
        match self.names.iter().position(|n| n == name) {
            Some(i) => nth_color(i),
            None => Color32::GRAY,
        }
    }
}

/// The `i`-th colour: the palette, then (more than 16 frames) hues a golden angle apart at
/// alternating lightness, which are still distinct colours though closer together.
fn nth_color(i: usize) -> Color32 {
    if let Some(c) = PALETTE.get(i) {
        return *c;
    }
    let k = (i - PALETTE.len()) as f32;
    let hue = (k * 0.618_034).fract();
    let value = if i.is_multiple_of(2) { 0.95 } else { 0.7 };
    egui::ecolor::Hsva::new(hue, 0.6, value, 1.0).into()
}

/// CIE76 ΔE between two colours (CIELAB from sRGB, D65): how different they look.
pub fn delta_e(a: Color32, b: Color32) -> f32 {
    let (la, lb) = (lab(a), lab(b));
    ((la[0] - lb[0]).powi(2) + (la[1] - lb[1]).powi(2) + (la[2] - lb[2]).powi(2)).sqrt()
}

fn lab(c: Color32) -> [f32; 3] {
    let lin = |v: u8| {
        let v = f32::from(v) / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let (r, g, b) = (lin(c.r()), lin(c.g()), lin(c.b()));
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
    let f = |t: f32| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_entries_are_far_apart_and_from_the_plots_own_colours() {
        for (i, a) in PALETTE.iter().enumerate() {
            for b in &PALETTE[i + 1..] {
                assert!(delta_e(*a, *b) >= MIN_DELTA_E, "{a:?} vs {b:?}");
            }
            for r in RESERVED {
                assert!(delta_e(*a, r) >= MIN_DELTA_E, "{a:?} vs the plots' {r:?}");
            }
            assert!(delta_e(*a, TAU) >= MIN_DELTA_E_TAU, "{a:?} vs the τ red");
        }
        for (i, a) in RESERVED.iter().enumerate() {
            for b in &RESERVED[i + 1..] {
                assert!(delta_e(*a, *b) >= MIN_DELTA_E, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn lift_trays_frames_get_distinct_colours() {
        // The pair the hash put on one orange.
        let p = FramePalette::new(["world", "tray", "left_ee", "right_ee", "left_ee@skill2"]);
        assert_ne!(p.color("left_ee@skill2"), p.color("right_ee"));
        assert_eq!(p.color("world"), PALETTE[0]);
        assert_eq!(p.names()[0], "world");
        let many: Vec<String> = (0..40).map(|i| format!("f{i}")).collect();
        let p = FramePalette::new(many.iter().map(String::as_str));
        let mut colours: Vec<Color32> = many.iter().map(|n| p.color(n)).collect();
        colours.sort_by_key(|c| c.to_array());
        colours.dedup();
        assert_eq!(colours.len(), 40, "every one of 40 frames its own colour");
    }
}
