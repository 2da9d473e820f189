//! What training found, scored against a simulator's ground truth stored with the episodes:
//! link decisions (precision, recall, F1) and skill boundaries (error in seconds).

use dynamac_core::{Demonstration, GroundTruth};
use dynamac_trainer::TrainReport;
use serde::{Deserialize, Serialize};

/// A held fraction at or above this in every demo makes a frame truly linked in a skill.
pub const HELD: f64 = 0.8;
/// A held fraction at or below this in every demo makes a frame truly free in a skill.
pub const FREE: f64 = 0.2;
/// A true skill change further than this from every detected boundary is missed, seconds.
pub const BOUNDARY_TOLERANCE_S: f64 = 0.5;

/// One link decision next to the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkJudgement {
    /// Arm.
    pub arm: String,
    /// Skill index.
    pub skill: usize,
    /// Object frame.
    pub frame: String,
    /// Per demo, the fraction of the skill during which the arm held the object.
    pub held: Vec<f64>,
    /// `Some(true)`: held throughout in every demo; `Some(false)`: free throughout; `None`: a
    /// grasp or release inside the skill, not judged.
    pub truth: Option<bool>,
    /// What training decided.
    pub linked: bool,
}

/// Link detection against the truth, over the judged decisions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkScore {
    /// True links found.
    pub true_positives: usize,
    /// Links found where the object was free.
    pub false_positives: usize,
    /// True links missed.
    pub false_negatives: usize,
    /// Free frames left unlinked.
    pub true_negatives: usize,
    /// `tp / (tp + fp)` (1 when nothing was linked).
    pub precision: f64,
    /// `tp / (tp + fn)` (1 when nothing was truly linked).
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
}

/// Detected skill boundaries against the true skill changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundaryScore {
    /// Per matched pair, `|detected − true|`, seconds.
    pub errors_s: Vec<f64>,
    /// Median of `errors_s` (NaN when nothing matched).
    pub median_s: f64,
    /// 95th percentile of `errors_s` (NaN when nothing matched).
    pub p95_s: f64,
    /// True skill changes with no detected boundary within [`BOUNDARY_TOLERANCE_S`].
    pub missed: usize,
    /// Detected boundaries matched to no true skill change.
    pub extra: usize,
}

/// Everything scored for one training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Links.
    pub links: LinkScore,
    /// Boundaries.
    pub boundaries: BoundaryScore,
    /// Every link decision with its truth.
    pub judgements: Vec<LinkJudgement>,
}

/// Scores a report against the ground truth of the demos it was trained on, resampled as the
/// trainer resampled them (their times start at 0). `None` when a demo has no ground truth.
pub fn score(report: &TrainReport, resampled: &[Demonstration]) -> Option<Scores> {
    let truths: Vec<&GroundTruth> = resampled
        .iter()
        .map(|d| d.ground_truth.as_ref())
        .collect::<Option<_>>()?;
    let judgements = judge_links(report, resampled, &truths);
    Some(Scores {
        links: link_score(&judgements),
        boundaries: boundary_score(report, &truths),
        judgements,
    })
}

/// Fraction of `span` during which `arm` held what `frame` is attached to. A grasp of an
/// articulated object holds its moving links (`microwave_door`), not its fixed base
/// (`microwave`); the simulator reports the grasp by the object's name.
pub fn held_fraction(
    demo: &Demonstration,
    truth: &GroundTruth,
    arm: &str,
    frame: &str,
    (a, b): (f64, f64),
) -> f64 {
    let articulated = |o: &str| demo.frames.keys().any(|k| k.starts_with(&format!("{o}_")));
    let holds = |o: &str| {
        if articulated(o) {
            frame.starts_with(&format!("{o}_"))
        } else {
            frame == o
        }
    };
    let held: f64 = truth
        .grasps
        .iter()
        .filter(|g| g.arm == arm && holds(&g.object))
        .map(|g| (g.end.min(b) - g.start.max(a)).max(0.0))
        .sum();
    held / (b - a).max(1e-9)
}

/// Every object frame's link decision in every skill, next to the truth.
fn judge_links(
    report: &TrainReport,
    demos: &[Demonstration],
    truths: &[&GroundTruth],
) -> Vec<LinkJudgement> {
    let mut out = Vec::new();
    let Some(first) = demos.first() else {
        return out;
    };
    for arm in &report.arms {
        for sk in &arm.skills {
            for f in sk
                .frames
                .iter()
                .filter(|f| f.evidence.is_some() && first.frames.contains_key(&f.name))
            {
                let held: Vec<f64> = demos
                    .iter()
                    .zip(truths)
                    .zip(&sk.spans)
                    .map(|((d, t), span)| held_fraction(d, t, &arm.arm, &f.name, *span))
                    .collect();
                let truth = if held.iter().all(|h| *h >= HELD) {
                    Some(true)
                } else if held.iter().all(|h| *h <= FREE) {
                    Some(false)
                } else {
                    None
                };
                out.push(LinkJudgement {
                    arm: arm.arm.clone(),
                    skill: sk.index,
                    frame: f.name.clone(),
                    held,
                    truth,
                    linked: f.linked(),
                });
            }
        }
    }
    out
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 1.0 } else { a as f64 / b as f64 }
}

/// Precision, recall and F1 over the judged decisions.
pub fn link_score(judgements: &[LinkJudgement]) -> LinkScore {
    let count = |truth: bool, linked: bool| {
        judgements
            .iter()
            .filter(|j| j.truth == Some(truth) && j.linked == linked)
            .count()
    };
    let (tp, fp, fn_, tn) = (
        count(true, true),
        count(false, true),
        count(true, false),
        count(false, false),
    );
    let precision = ratio(tp, tp + fp);
    let recall = ratio(tp, tp + fn_);
    let f1 = if precision + recall > 0.0 {
        2.0 * precision * recall / (precision + recall)
    } else {
        0.0
    };
    LinkScore {
        true_positives: tp,
        false_positives: fp,
        false_negatives: fn_,
        true_negatives: tn,
        precision,
        recall,
        f1,
    }
}

/// Per arm and demo, each true skill change matched to the nearest unmatched detected
/// boundary within [`BOUNDARY_TOLERANCE_S`].
fn boundary_score(report: &TrainReport, truths: &[&GroundTruth]) -> BoundaryScore {
    let mut errors = Vec::new();
    let (mut missed, mut extra) = (0, 0);
    for arm in &report.arms {
        for (n, truth) in truths.iter().enumerate() {
            let mut detected: Vec<f64> = arm
                .skills
                .iter()
                .take(arm.skills.len().saturating_sub(1))
                .filter_map(|s| s.spans.get(n).map(|sp| sp.1))
                .collect();
            for c in truth.skill_changes.iter().filter(|c| c.arm == arm.arm) {
                let nearest = detected
                    .iter()
                    .enumerate()
                    .map(|(i, t)| (i, (t - c.t).abs()))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                match nearest {
                    Some((i, e)) if e <= BOUNDARY_TOLERANCE_S => {
                        errors.push(e);
                        detected.remove(i);
                    }
                    _ => missed += 1,
                }
            }
            extra += detected.len();
        }
    }
    let mut sorted = errors.clone();
    sorted.sort_by(f64::total_cmp);
    BoundaryScore {
        median_s: quantile(&sorted, 0.5),
        p95_s: quantile(&sorted, 0.95),
        errors_s: errors,
        missed,
        extra,
    }
}

/// Nearest-rank quantile of sorted values (NaN for none).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_quantiles() {
        let v = [0.01, 0.02, 0.03, 0.04];
        assert_eq!(quantile(&v, 0.5), 0.02);
        assert_eq!(quantile(&v, 0.95), 0.04);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn f1_of_perfect_and_of_half_found() {
        let j = |truth: bool, linked: bool| LinkJudgement {
            arm: "a".into(),
            skill: 0,
            frame: "f".into(),
            held: vec![],
            truth: Some(truth),
            linked,
        };
        assert_eq!(link_score(&[j(true, true), j(false, false)]).f1, 1.0);
        let s = link_score(&[j(true, true), j(true, false)]);
        assert_eq!((s.precision, s.recall), (1.0, 0.5));
        assert!((s.f1 - 2.0 / 3.0).abs() < 1e-12);
    }
}
