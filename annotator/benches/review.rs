//! Reviewing after a threshold change (τ_M, τ_ω, segmentation): the whole review is computed
//! again. Target: ≤ 50 ms for 10 demos × 2 arms × 8 candidate frames × 1000 steps.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dynamac_core::{Control, Dataset, Pose, PoseTrack};
use dynamac_trainer::{Overrides, TrainConfig};
use nalgebra::{Translation3, UnitQuaternion};

/// Ten handover demos at 100 Hz (~1000 steps each) with five static distractors: world, cube,
/// the other arm and five distractors are eight candidate frames per arm.
fn dataset() -> (Dataset, Vec<String>) {
    let task = dynamac_sim::task("handover").unwrap();
    let mut demos = dynamac_sim::demonstrations(task.as_ref(), 10, 0).unwrap();
    for (i, d) in demos.iter_mut().enumerate() {
        let t = d.frames["cube"].t.clone();
        for k in 0..5 {
            let pose = Pose::from_parts(
                Translation3::new(0.2 + 0.1 * k as f64, -0.4 + 0.01 * i as f64, 0.0),
                UnitQuaternion::identity(),
            );
            d.frames.insert(
                format!("distractor{k}"),
                PoseTrack::new("d", t.clone(), vec![pose; t.len()]).unwrap(),
            );
        }
    }
    let names = (0..demos.len()).map(|i| format!("{i:04}.mcap")).collect();
    (
        Dataset {
            task: "handover".into(),
            rate_hz: 100.0,
            demos,
        },
        names,
    )
}

fn bench(c: &mut Criterion) {
    let (ds, names) = dataset();
    let steps = ds.demos[0].resample(100.0).unwrap().len();
    eprintln!("demo 0 has {steps} steps at 100 Hz");
    let mut cfg = TrainConfig {
        rate_hz: 100.0,
        jaw_symmetry: 2,
        ..TrainConfig::default()
    };
    let ov = Overrides::default();
    if std::env::var_os("REVIEW_PARTS").is_some() {
        c.bench_function("part: resample", |b| {
            b.iter(|| black_box(&ds).resampled().unwrap())
        });
        let one = TrainConfig {
            jaw_symmetry: 1,
            ..cfg.clone()
        };
        c.bench_function("part: train, jaw symmetry 1", |b| {
            b.iter(|| dynamac_trainer::train(black_box(&ds), &one, &ov).unwrap())
        });
    }
    c.bench_function("first review (10 demos, ~1000 steps, 8 frames/arm)", |b| {
        b.iter(|| {
            dynamac_annotator::review(black_box(&ds), &names, &ov, &cfg, Control::none()).unwrap()
        })
    });
    let reviewer = dynamac_annotator::Reviewer::new();
    let mut flip = false;
    c.bench_function(
        "review after a τ_ω change (same demos, reused streams)",
        |b| {
            b.iter(|| {
                flip = !flip;
                cfg.tau_omega = if flip { 0.1 } else { 0.2 };
                reviewer
                    .review(black_box(&ds), &names, &ov, &cfg, Control::none())
                    .unwrap()
            })
        },
    );
    let mut flip = false;
    c.bench_function(
        "review after a τ_M change (same demos, reused streams)",
        |b| {
            b.iter(|| {
                flip = !flip;
                cfg.links.tau_m = if flip { 0.01 } else { 0.02 };
                reviewer
                    .review(black_box(&ds), &names, &ov, &cfg, Control::none())
                    .unwrap()
            })
        },
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
