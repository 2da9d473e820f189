//! Link analysis against the simulator's ground truth, on every DynaBench task's expert demos
//! (2–4 mm grasp noise, ±15 % timing): the evidence behind the default τ_M and link rule.
//!
//! A frame counts as truly linked in a skill when the ground truth has that object held by
//! the arm for ≥ 80 % of the skill's span in every demo, and truly free when it is held for
//! ≤ 20 % in every demo; skills in between (a grasp inside the skill) are not judged.

use dynamac_trainer::{LinkRule, Method, Overrides, TrainConfig, train};

struct Tally {
    true_pos: usize,
    false_neg: Vec<String>,
    false_pos: Vec<String>,
    true_neg: usize,
}

/// Fraction of `span` during which `arm` held `frame` (the review's own measure).
fn held_fraction(
    demo: &dynamac_core::Demonstration,
    arm: &str,
    frame: &str,
    span: (f64, f64),
) -> f64 {
    let gt = demo
        .ground_truth
        .as_ref()
        .expect("sim demos carry ground truth");
    dynamac_annotator::truth::held_fraction(demo, gt, arm, frame, span)
}

fn tally(cfg: &TrainConfig) -> (Tally, Vec<String>) {
    let mut t = Tally {
        true_pos: 0,
        false_neg: vec![],
        false_pos: vec![],
        true_neg: 0,
    };
    let mut lines = Vec::new();
    for name in dynamac_sim::task_names() {
        let task = dynamac_sim::task(name).expect("task");
        let demos = dynamac_sim::demonstrations(task.as_ref(), 5, 3).expect("demos");
        let ds = dynamac_core::Dataset {
            task: name.to_string(),
            rate_hz: 20.0,
            demos,
        };
        let resampled = ds.resampled().expect("resample");
        let (_, report) = train(&ds, cfg, &Overrides::default()).expect("train");
        for arm in &report.arms {
            for sk in &arm.skills {
                for f in sk.frames.iter().filter(|f| {
                    f.evidence.is_some() && resampled.demos[0].frames.contains_key(&f.name)
                }) {
                    let fr: Vec<f64> = resampled
                        .demos
                        .iter()
                        .zip(&sk.spans)
                        .map(|(d, span)| held_fraction(d, &arm.arm, &f.name, *span))
                        .collect();
                    let ev = f.evidence.as_ref().expect("evidence");
                    let tag = format!("{name}/{}/skill{}/{}", arm.arm, sk.index, f.name);
                    lines.push(format!(
                        "{tag:<40} held {:>4.0}%  min M {:.4}  sustained {:>3.0}%  moving {:>3.0}%  co-motion {:>3.0}%  linked {}",
                        100.0 * fr.iter().cloned().fold(f64::INFINITY, f64::min),
                        ev.min_m,
                        100.0 * ev.sustained_fraction,
                        100.0 * ev.frame_moving_fraction,
                        100.0 * ev.co_motion_fraction,
                        f.linked()
                    ));
                    if fr.iter().all(|h| *h >= 0.8) {
                        if f.linked() {
                            t.true_pos += 1
                        } else {
                            t.false_neg.push(tag)
                        }
                    } else if fr.iter().all(|h| *h <= 0.2) {
                        if f.linked() {
                            t.false_pos.push(tag)
                        } else {
                            t.true_neg += 1
                        }
                    }
                }
            }
        }
    }
    (t, lines)
}

#[test]
fn default_link_analysis_matches_ground_truth_on_every_task() {
    let (t, lines) = tally(&TrainConfig::for_method(Method::Dynamac));
    eprintln!("{}", lines.join("\n"));
    eprintln!(
        "true links found {}, free frames kept {}, missed {:?}, false {:?}",
        t.true_pos, t.true_neg, t.false_neg, t.false_pos
    );
    assert!(
        t.true_pos >= 5,
        "every task has held objects: {} found",
        t.true_pos
    );
    assert!(t.false_neg.is_empty(), "missed links: {:?}", t.false_neg);
    assert!(t.false_pos.is_empty(), "false links: {:?}", t.false_pos);
}

#[test]
fn the_paper_threshold_alone_misses_links_of_human_like_grasps() {
    // τ_M = 1 mm with the precision signal only (the paper's setting): grasps that vary by
    // 2–4 mm keep M above it while carrying, so held objects go undetected.
    let mut cfg = TrainConfig::for_method(Method::Dynamac);
    cfg.links.tau_m = 1e-3;
    cfg.links.rule = LinkRule::Precision;
    let (t, _) = tally(&cfg);
    eprintln!(
        "paper setting: found {}, missed {:?}",
        t.true_pos, t.false_neg
    );
    assert!(
        !t.false_neg.is_empty(),
        "expected the 1 mm threshold to miss links with mm-level grasp noise"
    );
}
