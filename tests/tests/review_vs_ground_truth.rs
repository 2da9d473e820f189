//! `dynamac review` scored against the simulator's ground truth, read back from disk: every
//! task on three demo sets. The truth travels in each episode's MCAP metadata; training never
//! sees it.

use dynamac_core::Control;
use dynamac_sim::DemoOptions;
use dynamac_workflows::{dataset, review, sim_data, training};

#[test]
fn links_and_boundaries_match_the_truth_on_every_task_and_seed() {
    let (mut tp, mut fp, mut fn_) = (0, 0, 0);
    let mut errors = Vec::new();
    let (mut missed, mut extra) = (0, 0);
    for seed in [0, 7, 21] {
        for name in dynamac_sim::task_names() {
            let task = dynamac_sim::task(name).expect("task");
            let dir = tempfile::tempdir().expect("tmp");
            sim_data::simulate_dataset(dir.path(), task.as_ref(), 5, seed, &DemoOptions::default())
                .expect("dataset");
            let loaded = dataset::open(dir.path()).expect("open");
            let (rev, _) =
                review::review(&loaded, &training::TrainOptions::default(), Control::none())
                    .expect("review");
            let s = rev.scores.expect("sim episodes carry ground truth");
            eprintln!(
                "{name:<15} seed {seed:>2}: links {}/{}/{} (tp/fp/fn) · boundaries median {:.3} s p95 {:.3} s ({} missed, {} extra)",
                s.links.true_positives,
                s.links.false_positives,
                s.links.false_negatives,
                s.boundaries.median_s,
                s.boundaries.p95_s,
                s.boundaries.missed,
                s.boundaries.extra
            );
            tp += s.links.true_positives;
            fp += s.links.false_positives;
            fn_ += s.links.false_negatives;
            errors.extend(s.boundaries.errors_s);
            missed += s.boundaries.missed;
            extra += s.boundaries.extra;
        }
    }
    let f1 = 2.0 * tp as f64 / (2 * tp + fp + fn_) as f64;
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2];
    let p95 = errors[(errors.len() * 95).div_ceil(100) - 1];
    eprintln!(
        "all: links tp {tp} fp {fp} fn {fn_} F1 {f1:.4} · boundaries median {median:.3} s p95 {p95:.3} s over {} ({missed} missed, {extra} extra)",
        errors.len()
    );
    assert!(tp >= 24, "every task holds something: {tp} links found");
    assert!(f1 >= 0.99, "link F1 {f1:.4}");
    assert!(median <= 0.05, "median boundary error {median:.3} s");
}
