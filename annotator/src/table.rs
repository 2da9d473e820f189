//! The review as a compact text table, one block per arm: each demo's boundaries with their
//! cause, then per skill what it models, the links with their evidence, ω of every frame with
//! the selected ones marked, and what a human decided; last, the scores against the ground
//! truth where there is one.

use std::fmt::{self, Write as _};

use dynamac_trainer::segment::BoundaryCause;

use crate::review::{FrameReview, Review};

/// The one-letter code of a boundary's cause in the table.
pub fn cause_code(c: BoundaryCause) -> char {
    match c {
        BoundaryCause::Gripper => 'g',
        BoundaryCause::SpeedMinimum => 's',
        BoundaryCause::TerminalHold => 'r',
        BoundaryCause::Human => 'H',
    }
}

/// A candidate's cell: `*` when selected, name, ω, and the decision's short form when
/// anything but ω decided it (the decision's one `Display`, see `dynamac_trainer::decision`).
fn frame_cell(f: &FrameReview) -> String {
    let mut s = format!("{} {:.2}", f.name, f.omega);
    if f.selected() {
        s.insert(0, '*');
    }
    if !f.decision.by_omega() {
        let _ = write!(s, " {:#}", f.decision);
    }
    if f.by_human() && !f.decision.by_human() {
        s.push_str(" (human)");
    }
    s
}

impl fmt::Display for Review {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            out,
            "review of {} · {} demos at {} Hz · τ_M {} · τ_ω {} · fit {:.0} ms",
            self.task,
            self.episodes.len(),
            self.rate_hz,
            self.tau_m,
            self.tau_omega,
            self.fit_ms
        )?;
        for (episode, reason) in &self.excluded {
            writeln!(out, "excluded by a human: {episode} ({reason})")?;
        }
        writeln!(
            out,
            "boundaries in s (g gripper, s speed minimum, r final rest, H human) · frames: *selected, ω"
        )?;
        for arm in &self.arms {
            writeln!(out, "\narm {} · {} skills", arm.arm, arm.skills.len())?;
            for d in &arm.demos {
                let mut line = format!("  {:<12} {:>5.1} s |", d.episode, d.duration_s);
                for b in &d.boundaries {
                    let _ = write!(line, " {:6.2}{}", b.t, cause_code(b.cause));
                }
                if !d.truth.is_empty() {
                    let _ = write!(line, "   | truth");
                    for t in &d.truth {
                        let _ = write!(line, " {t:6.2}");
                    }
                }
                writeln!(out, "{line}")?;
            }
            for s in &arm.skills {
                let (lo, hi) = s.spans.iter().fold((f64::INFINITY, 0.0_f64), |(a, b), sp| {
                    (a.min(sp.1 - sp.0), b.max(sp.1 - sp.0))
                });
                writeln!(
                    out,
                    "  skill {} · {:.1}–{:.1} s · models {}",
                    s.index,
                    lo,
                    hi,
                    s.hand.describe()
                )?;
                for f in s.frames.iter().filter(|f| f.linked()) {
                    let how = match &f.evidence {
                        Some(e) => format!(
                            ": co-motion in {:.0}% of demos, min M {:.4}",
                            100.0 * e.co_motion_fraction,
                            e.min_m
                        ),
                        None => String::new(),
                    };
                    writeln!(out, "    {} {:#}{how}", f.name, f.decision)?;
                }
                let cells: Vec<String> = s
                    .frames
                    .iter()
                    .filter(|f| !f.linked())
                    .map(frame_cell)
                    .collect();
                writeln!(out, "    frames {}", cells.join(" · "))?;
            }
        }
        if let Some(sc) = &self.scores {
            let l = &sc.links;
            let b = &sc.boundaries;
            writeln!(
                out,
                "\nagainst the simulator's ground truth: links P {:.3} R {:.3} F1 {:.3} ({} true found, {} false, {} missed) · boundaries median {:.3} s, p95 {:.3} s over {} ({} missed, {} extra)",
                l.precision,
                l.recall,
                l.f1,
                l.true_positives,
                l.false_positives,
                l.false_negatives,
                b.median_s,
                b.p95_s,
                b.errors_s.len(),
                b.missed,
                b.extra
            )?;
        }
        Ok(())
    }
}
