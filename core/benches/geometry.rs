#![allow(clippy::unwrap_used)]
//! Geometry hot paths of the policy step: fusing 8 R3×S3 Gaussians and moving one Gaussian
//! into the world. Target (issue 2): both under 2 µs median on one core.

use criterion::{Criterion, criterion_group, criterion_main};
use dynamac_core::gaussian::{Gaussian, ProductOptions, expert_to_world, fuse};
use dynamac_core::pose;
use nalgebra::{Matrix6, UnitQuaternion, Vector3, Vector6};
use std::hint::black_box;

fn gaussians(n: usize) -> Vec<Gaussian> {
    (0..n)
        .map(|i| {
            let f = i as f64;
            let mean = pose::pose(
                Vector3::new(0.4 + 0.01 * f, -0.1 + 0.005 * f, 0.3 - 0.004 * f),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.02 * f, -0.01 * f, 1.0 + 0.03 * f)),
            );
            let s = Vector6::new(1e-4, 2e-4, 1.5e-4, 1e-3, 2e-3, 1e-3) * (1.0 + 0.3 * f);
            Gaussian::new(mean, Matrix6::from_diagonal(&s)).expect("valid")
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let gs = gaussians(8);
    let experts: Vec<_> = gs.iter().map(|g| g.expert().expect("pd")).collect();
    let opts = ProductOptions::default();
    c.bench_function("product of 8 R3xS3 Gaussians (experts)", |b| {
        b.iter(|| fuse(black_box(&experts), &opts).expect("product"))
    });
    c.bench_function("product of 8 R3xS3 Gaussians (from covariances)", |b| {
        b.iter(|| Gaussian::product(black_box(&gs), &opts).expect("product"))
    });
    let frame = pose::pose(
        Vector3::new(0.5, -0.1, 0.2),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7),
    );
    c.bench_function("move one Gaussian into the world", |b| {
        b.iter(|| black_box(&gs[0]).to_world(black_box(&frame)))
    });
    c.bench_function("move one expert (precision) into the world", |b| {
        b.iter(|| expert_to_world(black_box(&experts[0]), black_box(&frame)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
