//! Skill segmentation (TAPAS-style): gripper open/close events, optionally end-effector
//! speed minima; the same number of skills in every demo; time normalisation of each skill to
//! its mean length.
//!
//! Boundaries are sample indices on the resampled (control-rate) grid. Skill `k` of a demo
//! covers samples `b[k] ..= b[k+1]`: the boundary sample is shared, so the end pose of one
//! skill is the start pose of the next.

use dynamac_core::ArmTrack;
use dynamac_core::pose::{self, Pose};
use serde::{Deserialize, Serialize};

use crate::config::SegmentationConfig;
use crate::error::{OverrideError, TrainError};

/// Per demo: `[0, b_1, …, b_{K-1}, last]`, the same length for every demo.
pub type Boundaries = Vec<Vec<usize>>;

/// Where a skill boundary came from, so a reviewer knows what to trust and what to move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryCause {
    /// The jaws settled after opening or closing.
    Gripper,
    /// The end-effector paused (speed minima, when configured).
    SpeedMinimum,
    /// The final rest of the demo (the terminal hold).
    TerminalHold,
    /// A human placed it (`annotations.toml`).
    Human,
}

/// Per demo, the cause of each interior boundary of `bounds` found by [`segment_arm`]: a
/// gripper event where the demo has one, the last boundary when it starts the terminal hold,
/// a speed minimum otherwise.
pub fn boundary_causes(
    tracks: &[&ArmTrack],
    bounds: &Boundaries,
    cfg: &SegmentationConfig,
) -> Vec<Vec<BoundaryCause>> {
    tracks
        .iter()
        .zip(bounds)
        .map(|(t, b)| {
            let events = gripper_events(&t.gripper.v, cfg);
            let interior = &b[1..b.len().saturating_sub(1).max(1)];
            interior
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    if events.contains(x) {
                        BoundaryCause::Gripper
                    } else if cfg.terminal_hold.is_some() && i + 1 == interior.len() {
                        BoundaryCause::TerminalHold
                    } else {
                        BoundaryCause::SpeedMinimum
                    }
                })
                .collect()
        })
        .collect()
}

/// Smallest and largest gripper opening of a demo: the range its closed/open test is relative
/// to.
pub fn opening_range(gripper: &[f64]) -> (f64, f64) {
    gripper
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        })
}

/// Per sample, whether the operator had commanded the gripper closed: the measured opening is
/// below the midpoint of the demo's range, with every transition moved back to the last sample
/// before the jaws started moving. The measured opening crosses the midpoint only half-way through a close,
/// so a command taken from it would close late and a policy would move on before the jaws
/// reach the object.
pub fn commanded_closed(gripper: &[f64]) -> Vec<bool> {
    let (lo, hi) = opening_range(gripper);
    let mid = 0.5 * (lo + hi);
    let mut out: Vec<bool> = gripper.iter().map(|v| hi - lo > 1e-3 && *v < mid).collect();
    for c in 1..out.len() {
        if out[c] != out[c - 1] {
            let state = out[c];
            let mut j = c;
            while j > 0 && (gripper[j] - gripper[j - 1]).abs() > 1e-4 && out[j - 1] != state {
                out[j - 1] = state;
                j -= 1;
            }
        }
    }
    out
}

/// Indices where the gripper has finished closing or opening.
///
/// Closing is a fall below the midpoint of the demo's own opening range (a gripper that closes
/// on an object stops at the object's width, not at zero), or below `gripper_closed_below`
/// where that lies inside the range. Opening is a rise back above the midpoint between the
/// narrowest the jaws were while closed and fully open: a held object that turns or slips in
/// the jaws widens them by millimetres, and an object as wide as `gripper_closed_below` (the
/// twin's 4 cm item) sits right at that threshold, so one threshold both ways would cut a
/// carry in two where the jaws never let go. The boundary is placed where the jaws settle, so that a held
/// object is attached for the whole of the next skill.
pub fn gripper_events(gripper: &[f64], cfg: &SegmentationConfig) -> Vec<usize> {
    let (lo, hi) = opening_range(gripper);
    if !(hi - lo > 1e-3) {
        return Vec::new();
    }
    let close_below = if cfg.gripper_closed_below > lo && cfg.gripper_closed_below < hi {
        cfg.gripper_closed_below.min(0.5 * (lo + hi))
    } else {
        0.5 * (lo + hi)
    };
    let mut events = Vec::new();
    // While closed: the narrowest opening since the jaws closed.
    let mut narrowest = (gripper[0] < close_below).then_some(gripper[0]);
    let mut i = 1;
    while i < gripper.len() {
        let v = gripper[i];
        let crossed = match narrowest.as_mut() {
            None => v < close_below,
            Some(n) => {
                *n = n.min(v);
                v > 0.5 * (*n + hi)
            }
        };
        if crossed {
            // Settle: the first step after the crossing where the jaws stop moving.
            let mut j = i;
            while j + 1 < gripper.len() && (gripper[j + 1] - gripper[j]).abs() > 1e-4 {
                j += 1;
            }
            events.push(j);
            narrowest = match narrowest {
                None => Some(gripper[i..=j].iter().copied().fold(f64::INFINITY, f64::min)),
                Some(_) => None,
            };
            i = j + 1;
        } else {
            i += 1;
        }
    }
    events
}

/// Indices of the middles of pauses (speed below `threshold × peak` for `min_pause`) strictly
/// inside `lo..hi`, at least `min_gap` samples away from either end.
fn speed_minima(
    poses: &[Pose],
    rate_hz: f64,
    lo: usize,
    hi: usize,
    cfg: &SegmentationConfig,
) -> Vec<usize> {
    if hi <= lo + 2 {
        return Vec::new();
    }
    let speed: Vec<f64> = (lo..hi)
        .map(|i| {
            let (dp, _) = pose::distance(&poses[i], &poses[i + 1]);
            dp * rate_hz
        })
        .collect();
    let peak = speed.iter().cloned().fold(0.0, f64::max);
    if peak <= 0.0 {
        return Vec::new();
    }
    let min_len = (cfg.min_pause * rate_hz).ceil() as usize;
    let min_gap = (cfg.min_skill_duration * rate_hz).ceil() as usize;
    let mut out = Vec::new();
    let mut run_start = None;
    for (k, s) in speed
        .iter()
        .enumerate()
        .chain(std::iter::once((speed.len(), &f64::INFINITY)))
    {
        let slow = *s < cfg.speed_threshold * peak;
        match (slow, run_start) {
            (true, None) => run_start = Some(k),
            (false, Some(a)) => {
                if k - a >= min_len {
                    let mid = lo + (a + k) / 2;
                    if mid >= lo + min_gap && mid + min_gap <= hi {
                        out.push(mid);
                    }
                }
                run_start = None;
            }
            _ => {}
        }
    }
    out
}

/// The demos whose count differs from the most common one (the first of equally common
/// ones): the odd ones a person re-records or annotates.
fn odd_ones(counts: &[usize]) -> Vec<usize> {
    let common = counts
        .iter()
        .copied()
        .max_by_key(|c| {
            (
                counts.iter().filter(|d| *d == c).count(),
                std::cmp::Reverse(counts.iter().position(|d| d == c)),
            )
        })
        .unwrap_or_default();
    (0..counts.len()).filter(|n| counts[*n] != common).collect()
}

/// Segments one arm across all demos: gripper events first (they must agree in count across
/// demos), then speed minima between them where every demo has the same number.
pub fn segment_arm(
    arm: &str,
    tracks: &[&ArmTrack],
    rate_hz: f64,
    cfg: &SegmentationConfig,
) -> Result<Boundaries, TrainError> {
    let events: Vec<Vec<usize>> = tracks
        .iter()
        .map(|t| gripper_events(&t.gripper.v, cfg))
        .collect();
    let counts: Vec<usize> = events.iter().map(Vec::len).collect();
    if counts.windows(2).any(|w| w[0] != w[1]) {
        return Err(TrainError::Segmentation {
            arm: arm.into(),
            problem: format!(
                "demos have different numbers of gripper open/close events {counts:?}; \
                 re-record the odd ones or set boundaries in annotations.toml"
            ),
            odd: odd_ones(&counts),
            names: Vec::new(),
        });
    }
    let min_gap = (cfg.min_skill_duration * rate_hz).ceil() as usize;
    let mut out = Vec::with_capacity(tracks.len());
    for (t, ev) in tracks.iter().zip(&events) {
        let last = t.ee.t.len() - 1;
        let mut b = vec![0];
        for e in ev {
            // An event in the first or last moments would make an empty skill.
            if *e >= min_gap && *e + min_gap <= last {
                b.push(*e);
            }
        }
        b.push(last);
        out.push(b);
    }
    let lens: Vec<usize> = out.iter().map(Vec::len).collect();
    if lens.windows(2).any(|w| w[0] != w[1]) {
        return Err(TrainError::Segmentation {
            arm: arm.into(),
            problem: format!(
                "a gripper event falls too close to the start or end in some demos ({lens:?} boundaries)"
            ),
            odd: odd_ones(&lens),
            names: Vec::new(),
        });
    }
    if cfg.speed_minima {
        let k = out[0].len() - 1;
        let mut refined: Vec<Vec<usize>> = out.iter().map(|b| vec![b[0]]).collect();
        for s in 0..k {
            let minima: Vec<Vec<usize>> = tracks
                .iter()
                .zip(&out)
                .map(|(t, b)| speed_minima(&t.ee.poses, rate_hz, b[s], b[s + 1], cfg))
                .collect();
            let same = minima.windows(2).all(|w| w[0].len() == w[1].len());
            for (r, (m, b)) in refined.iter_mut().zip(minima.iter().zip(&out)) {
                if same {
                    r.extend(m);
                }
                r.push(b[s + 1]);
            }
        }
        out = refined;
    }
    if let Some(hold) = cfg.terminal_hold {
        let starts: Vec<Option<usize>> = tracks
            .iter()
            .zip(&out)
            .map(|(t, b)| {
                let (lo, hi) = (b[b.len() - 2], b[b.len() - 1]);
                terminal_rest(
                    &t.ee.poses,
                    rate_hz,
                    lo,
                    hi,
                    cfg.speed_threshold,
                    hold,
                    min_gap,
                )
            })
            .collect();
        if starts.iter().all(Option::is_some) {
            for (b, s) in out.iter_mut().zip(starts.into_iter().flatten()) {
                let last = b.len() - 1;
                b.insert(last, s);
            }
        }
    }
    Ok(out)
}

/// Where a rest that lasts to `hi` begins inside `lo..hi` (speed below `threshold` × the
/// demo's peak speed), if it lasts at least `hold` seconds and starts `min_gap` samples after
/// `lo`.
fn terminal_rest(
    poses: &[Pose],
    rate_hz: f64,
    lo: usize,
    hi: usize,
    threshold: f64,
    hold: f64,
    min_gap: usize,
) -> Option<usize> {
    let speed = |i: usize| pose::distance(&poses[i], &poses[i + 1]).0 * rate_hz;
    let peak = (0..poses.len().saturating_sub(1))
        .map(speed)
        .fold(0.0, f64::max);
    if peak <= 0.0 || hi <= lo + 1 {
        return None;
    }
    let mut start = hi;
    while start > lo && speed(start - 1) < threshold * peak {
        start -= 1;
    }
    let long = (hi - start) as f64 / rate_hz >= hold;
    (long && start >= lo + min_gap && start < hi).then_some(start)
}

/// Checks human-edited boundaries (times in seconds, interior only) and turns them into
/// indices.
pub fn boundaries_from_times(
    arm: &str,
    tracks: &[&ArmTrack],
    times: &[Vec<f64>],
    rate_hz: f64,
) -> Result<Boundaries, TrainError> {
    if times.len() != tracks.len() {
        return Err(boundary_error(
            arm,
            format!(
                "boundaries given for {} demos, dataset has {}",
                times.len(),
                tracks.len()
            ),
        ));
    }
    let mut out = Vec::new();
    for (n, (t, ts)) in tracks.iter().zip(times).enumerate() {
        let last = t.ee.t.len() - 1;
        let mut b = vec![0];
        for x in ts {
            let i = (x * rate_hz).round();
            if !(i > 0.0 && (i as usize) < last) || (i as usize) <= *b.last().unwrap_or(&0) {
                return Err(boundary_error(
                    arm,
                    format!("demo {n}: boundary at {x} s is outside the demo or not increasing"),
                ));
            }
            b.push(i as usize);
        }
        b.push(last);
        out.push(b);
    }
    if out.windows(2).any(|w| w[0].len() != w[1].len()) {
        return Err(boundary_error(
            arm,
            "every demo needs the same number of boundaries".into(),
        ));
    }
    Ok(out)
}

fn boundary_error(arm: &str, problem: String) -> TrainError {
    TrainError::Override(OverrideError::Boundaries {
        arm: arm.into(),
        problem,
    })
}

/// Applies a human's edits to one demo's detected boundaries `b` (`[0, …, last]`) and their
/// causes; every boundary an edit places is [`BoundaryCause::Human`]. Fails naming the demo
/// when an edit falls outside it, onto another boundary, or finds nothing to move or remove
/// within `tolerance_s`.
pub fn apply_edits(
    b: &mut Vec<usize>,
    causes: &mut Vec<BoundaryCause>,
    edits: &[crate::overrides::BoundaryEdit],
    rate_hz: f64,
    tolerance_s: f64,
) -> Result<(), String> {
    use crate::overrides::BoundaryEdit;
    let last = *b.last().unwrap_or(&0);
    let index = |t: f64| -> Result<usize, String> {
        let i = (t * rate_hz).round();
        if t.is_finite() && i > 0.0 && (i as usize) < last {
            Ok(i as usize)
        } else {
            Err(format!(
                "boundary at {t} s is outside the demo (0 to {:.2} s)",
                last as f64 / rate_hz
            ))
        }
    };
    let nearest = |b: &[usize], t: f64| -> Result<usize, String> {
        let interior = 1..b.len().saturating_sub(1);
        interior
            .map(|k| (k, (b[k] as f64 / rate_hz - t).abs()))
            .filter(|(_, d)| *d <= tolerance_s)
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(k, _)| k)
            .ok_or_else(|| format!("no detected boundary within {tolerance_s} s of {t} s"))
    };
    let mut interior: Vec<(usize, BoundaryCause)> = b[1..b.len().saturating_sub(1)]
        .iter()
        .copied()
        .zip(causes.iter().copied())
        .collect();
    for e in edits {
        let current: Vec<usize> = std::iter::once(0)
            .chain(interior.iter().map(|(i, _)| *i))
            .chain(std::iter::once(last))
            .collect();
        match e {
            BoundaryEdit::Move { from, to } => {
                let k = nearest(&current, *from)?;
                interior[k - 1] = (index(*to)?, BoundaryCause::Human);
            }
            BoundaryEdit::Add(t) => interior.push((index(*t)?, BoundaryCause::Human)),
            BoundaryEdit::Remove(t) => {
                let k = nearest(&current, *t)?;
                interior.remove(k - 1);
            }
            BoundaryEdit::Set(ts) => {
                interior = ts
                    .iter()
                    .map(|t| index(*t).map(|i| (i, BoundaryCause::Human)))
                    .collect::<Result<_, _>>()?;
            }
        }
        interior.sort_by_key(|(i, _)| *i);
        if let Some(w) = interior.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(format!(
                "two boundaries at {:.2} s: skills may not overlap or be empty",
                w[0].0 as f64 / rate_hz
            ));
        }
    }
    *b = std::iter::once(0)
        .chain(interior.iter().map(|(i, _)| *i))
        .chain(std::iter::once(last))
        .collect();
    *causes = interior.into_iter().map(|(_, c)| c).collect();
    Ok(())
}

/// The skill of a demo (its boundaries `bounds`) that sample `x` falls in; the last skill
/// from its start on.
pub fn skill_at(bounds: &[usize], x: f64) -> usize {
    bounds
        .windows(2)
        .position(|w| x < w[1] as f64)
        .unwrap_or(bounds.len().saturating_sub(2))
}

/// Fractional sample indices of each demo's skill `k`, resampled to the mean length over demos.
pub fn normalised_indices(bounds: &Boundaries, k: usize) -> Vec<Vec<f64>> {
    let lens: Vec<usize> = bounds.iter().map(|b| b[k + 1] - b[k] + 1).collect();
    let mean = (lens.iter().sum::<usize>() as f64 / lens.len() as f64)
        .round()
        .max(2.0) as usize;
    bounds
        .iter()
        .zip(&lens)
        .map(|(b, l)| {
            (0..mean)
                .map(|j| b[k] as f64 + j as f64 * (*l as f64 - 1.0) / (mean as f64 - 1.0))
                .collect()
        })
        .collect()
}
