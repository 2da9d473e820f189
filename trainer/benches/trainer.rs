//! Trainer hot paths (issue 3 targets, one core):
//! * full bimanual fit, 5 demos × ~400 steps × 6 candidate frames per arm: median < 100 ms;
//! * `Policy::step` for both arms with 6 frames each: median < 10 µs, p99 < 50 µs
//!   (with symmetric jaws declared, as the sim does);
//! * the same fit and step with TAPAS-GMM streams (issue 13): fit ≤ 100 ms, step ≤ 10 µs.
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::collections::BTreeMap;
use std::hint::black_box;

use common::*;
use criterion::{Criterion, criterion_group, criterion_main};
use dynamac_core::PoseTrack;
use dynamac_trainer::stream::BaseConfig;
use dynamac_trainer::{Method, Observation, Overrides, Policy, PolicyOptions, TrainConfig, train};
use nalgebra::UnitQuaternion;

/// Handover demos (world, cube, other arm's end-effector) plus three static distractors: six
/// candidate frames per arm; at 40 Hz the ~10 s demos give ~400 steps.
fn dataset6() -> dynamac_core::Dataset {
    let mut ds = dataset("handover", 5, 5, |r| handover(r, 0.003));
    for (i, d) in ds.demos.iter_mut().enumerate() {
        let t = d.frames["cube"].t.clone();
        for k in 0..3 {
            let pose = p(
                0.2 + 0.1 * k as f64,
                -0.4 + 0.01 * i as f64,
                0.0,
                UnitQuaternion::identity(),
            );
            d.frames.insert(
                format!("distractor{k}"),
                PoseTrack::new("d", t.clone(), vec![pose; t.len()]).unwrap(),
            );
        }
    }
    ds
}

fn bench(c: &mut Criterion) {
    let ds = dataset6();
    let cfg = TrainConfig {
        rate_hz: 40.0,
        ..TrainConfig::default()
    };
    let steps = ds.demos[0].resample(40.0).unwrap().len();
    eprintln!("demo 0 has {steps} steps at 40 Hz");
    c.bench_function("bimanual fit (5 demos, ~400 steps, 6 frames/arm)", |b| {
        b.iter(|| train(black_box(&ds), &cfg, &Overrides::default()).unwrap())
    });
    // Declaring symmetric jaws aligns each open-jaw skill and fits a second pass with the
    // other arm's jaw turns (see `hand`, `fit`).
    let jaws = TrainConfig {
        jaw_symmetry: 2,
        ..cfg.clone()
    };
    c.bench_function("bimanual fit, jaw symmetry 2", |b| {
        b.iter(|| train(black_box(&ds), &jaws, &Overrides::default()).unwrap())
    });
    let tapas = TrainConfig {
        base: BaseConfig::TapasGmm(Default::default()),
        ..cfg.clone()
    };
    c.bench_function("bimanual fit, TAPAS-GMM", |b| {
        b.iter(|| train(black_box(&ds), &tapas, &Overrides::default()).unwrap())
    });

    for (name, base) in [
        ("", BaseConfig::Midigap),
        (", TAPAS-GMM", BaseConfig::TapasGmm(Default::default())),
    ] {
        step(c, &ds, name, base);
    }
}

/// `Policy::step` of both arms with every unlinked candidate kept (no selection) so each arm
/// fuses ≥ 6 streams; symmetric jaws, so each skill start also chooses the jaw turn.
fn step(c: &mut Criterion, ds: &dynamac_core::Dataset, name: &str, base: BaseConfig) {
    let cfg = TrainConfig {
        rate_hz: 40.0,
        jaw_symmetry: 2,
        base,
        ..TrainConfig::for_method(Method::NoSelection)
    };
    let (model, _) = train(ds, &cfg, &Overrides::default()).unwrap();
    let frames_per_arm: Vec<usize> = model
        .arms
        .iter()
        .map(|a| a.skills[0].frames.iter().filter(|f| f.selected).count())
        .collect();
    eprintln!("selected frames in skill 0 per arm{name}: {frames_per_arm:?}");
    let obs = Observation {
        ee: BTreeMap::from([
            ("left".into(), p(0.3, 0.3, 0.4, down(0.0))),
            ("right".into(), p(0.3, -0.3, 0.4, down(0.0))),
        ]),
        frames: ds.demos[0]
            .frames
            .iter()
            .map(|(k, v)| (k.clone(), v.poses[0]))
            .collect(),
    };
    let mut policy = Policy::new(&model, PolicyOptions::default()).unwrap();
    policy.reset(&obs).unwrap();
    let mut out = Vec::new();
    c.bench_function(
        &format!("Policy::step, both arms, >= 6 frames each{name}"),
        |b| {
            b.iter(|| {
                // Stay in skill 0 so every iteration fuses the same number of streams.
                if policy.arms()[0].progress().is_some_and(|(s, _)| s > 0) {
                    policy.reset(&obs).unwrap();
                }
                policy.step_into(black_box(&obs), &mut out).unwrap();
            })
        },
    );

    // p99 by direct timing of individual steps (criterion reports means/medians of batches).
    let mut times = Vec::with_capacity(20000);
    policy.reset(&obs).unwrap();
    for _ in 0..20000 {
        if policy.arms()[0].progress().is_some_and(|(s, _)| s > 0) {
            policy.reset(&obs).unwrap();
        }
        let t = std::time::Instant::now();
        policy.step_into(&obs, &mut out).unwrap();
        times.push(t.elapsed().as_nanos() as f64 / 1e3);
    }
    times.sort_by(f64::total_cmp);
    eprintln!(
        "Policy::step both arms{name}: median {:.2} µs, p99 {:.2} µs, max {:.2} µs over {} steps",
        times[times.len() / 2],
        times[times.len() * 99 / 100],
        times[times.len() - 1],
        times.len()
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
