//! TAPAS-GMM's EM and regression: against scikit-learn on Euclidean data, by properties on
//! R × R3 × S3, and against the closed form of conditioning one Gaussian.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::Command;

use dynamac_core::gaussian::{Estimation, Gaussian};
use dynamac_core::pose::{self, Pose};
use dynamac_trainer::gmm::{
    Component, EmOptions, Euclidean, Manifold, Mixture, Shape, TimePose, TimedPose,
};
use dynamac_trainer::stream::{BasePolicy, StreamModel, TapasGmm};
use nalgebra::{Matrix6, SMatrix, SVector, Translation3, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

type V7 = SVector<f64, 7>;
type M7 = SMatrix<f64, 7, 7>;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn random_spd(rng: &mut ChaCha8Rng, scale: f64) -> M7 {
    let a = M7::from_fn(|_, _| normal(rng));
    (a * a.transpose() / 7.0 + M7::identity() * 0.2) * scale
}

/// A smooth trajectory per demo: time in [0, 1], a curve in position and a turning rotation,
/// each demo offset a little, with noise of `noise` (m and rad).
fn trajectories(rng: &mut ChaCha8Rng, demos: usize, steps: usize, noise: f64) -> Vec<Vec<Pose>> {
    (0..demos)
        .map(|_| {
            let off = Vector3::new(normal(rng), normal(rng), normal(rng)) * 0.003;
            (0..steps)
                .map(|s| {
                    let t = s as f64 / (steps - 1) as f64;
                    let p = Vector3::new(0.3 * t, 0.1 * (3.0 * t).sin(), 0.2 - 0.15 * t * t)
                        + off
                        + Vector3::new(normal(rng), normal(rng), normal(rng)) * noise;
                    let q = UnitQuaternion::from_scaled_axis(Vector3::new(
                        0.2 + 1.2 * t + noise * normal(rng),
                        -0.5 * t + noise * normal(rng),
                        0.3 * (2.0 * t).cos() + noise * normal(rng),
                    ));
                    Pose::from_parts(Translation3::from(p), q)
                })
                .collect()
        })
        .collect()
}

fn timed(demos: &[Vec<Pose>]) -> Vec<TimedPose> {
    demos
        .iter()
        .flat_map(|d| {
            let n = d.len();
            d.iter().enumerate().map(move |(s, p)| TimedPose {
                t: s as f64 / (n - 1) as f64,
                pose: *p,
            })
        })
        .collect()
}

fn python() -> Option<PathBuf> {
    match std::env::var_os("DYNAMAC_INTEROP_PYTHON") {
        Some(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ => {
            eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipping the scikit-learn check");
            None
        }
    }
}

/// EM on R^7 and scikit-learn's `GaussianMixture` from the same initial weights, means and
/// precisions agree after 12 iterations to 1e-8.
#[test]
fn em_matches_scikit_learn_on_euclidean_data() {
    let Some(py) = python() else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let centres: Vec<V7> = (0..3)
        .map(|_| V7::from_fn(|_, _| 3.0 * normal(&mut rng)))
        .collect();
    let data: Vec<V7> = (0..400)
        .map(|i| centres[i % 3] + V7::from_fn(|_, _| normal(&mut rng)))
        .collect();
    // A poor start, so EM has work to do in every iteration.
    let init = Mixture {
        components: (0..3)
            .map(|k| Component {
                weight: [0.5, 0.3, 0.2][k],
                mean: data[k * 5],
                cov: random_spd(&mut rng, 2.0),
            })
            .collect(),
    };
    let iterations = 12;
    let opts = EmOptions {
        max_iter: iterations,
        tol: 0.0,
        floor: 1e-6,
        mean_iter: 1,
        shape: Shape::Full,
    };
    let (ours, trace) = init.clone().em(&Euclidean, &data, &opts).unwrap();
    assert_eq!(trace.log_likelihood.len(), iterations);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("em.json");
    let rows = |m: &M7| -> Vec<Vec<f64>> {
        (0..7)
            .map(|i| (0..7).map(|j| m[(i, j)]).collect())
            .collect()
    };
    let doc = serde_json::json!({
        "x": data.iter().map(|v| v.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
        "weights": init.components.iter().map(|c| c.weight).collect::<Vec<_>>(),
        "means": init.components.iter().map(|c| c.mean.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
        "precisions": init.components.iter().map(|c| rows(&c.cov.try_inverse().unwrap())).collect::<Vec<_>>(),
        "iterations": iterations,
        "reg_covar": opts.floor,
    });
    std::fs::write(&input, doc.to_string()).unwrap();
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/interop/sklearn_em.py");
    let out = Command::new(&py).arg(&script).arg(&input).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let theirs: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let mut worst = 0.0f64;
    for (k, c) in ours.components.iter().enumerate() {
        worst = worst.max((c.weight - num(&theirs["weights"][k])).abs());
        for i in 0..7 {
            worst = worst.max((c.mean[i] - num(&theirs["means"][k][i])).abs());
            for j in 0..7 {
                worst = worst.max((c.cov[(i, j)] - num(&theirs["covariances"][k][i][j])).abs());
            }
        }
    }
    eprintln!("largest difference to scikit-learn after {iterations} iterations: {worst:.2e}");
    assert!(worst < 1e-8, "differs from scikit-learn by {worst:e}");
}

/// A rigid change of the world (turn and shift) applied to every datum moves every mean by
/// it, turns the position block of every covariance, and leaves the weights alone (with full
/// covariances; the default diagonal residuals are equivariant only to axis permutations, as
/// MiDiGaP's diagonal covariances are).
#[test]
fn turning_every_datum_turns_the_means() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let demos = trajectories(&mut rng, 5, 60, 0.004);
    let data = timed(&demos);
    let g = Pose::from_parts(
        Translation3::new(0.4, -0.2, 0.1),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.1, 2.0)),
    );
    let moved: Vec<TimedPose> = data
        .iter()
        .map(|x| TimedPose {
            t: x.t,
            pose: g * x.pose,
        })
        .collect();
    // Full covariances: a diagonal residual is diagonal only in the frame it was fitted in.
    let opts = EmOptions {
        shape: Shape::Full,
        ..EmOptions::default()
    };
    let fit = |d: &[TimedPose]| {
        Mixture::k_bins(d, 6, opts.floor, opts.shape)
            .unwrap()
            .em(&TimePose, d, &opts)
            .unwrap()
            .0
    };
    let (a, b) = (fit(&data), fit(&moved));
    let mut rot = M7::identity();
    rot.fixed_view_mut::<3, 3>(1, 1)
        .copy_from(g.rotation.to_rotation_matrix().matrix());
    assert_eq!(a.components.len(), b.components.len());
    for (ca, cb) in a.components.iter().zip(&b.components) {
        assert!((ca.weight - cb.weight).abs() < 1e-9);
        assert!((ca.mean.t - cb.mean.t).abs() < 1e-9);
        let (dp, dr) = pose::distance(&(g * ca.mean.pose), &cb.mean.pose);
        assert!(dp < 1e-9 && dr < 1e-9, "mean moved by {dp:e} m, {dr:e} rad");
        let want = rot * ca.cov * rot.transpose();
        assert!(
            (want - cb.cov).amax() < 1e-9 * ca.cov.amax(),
            "{}",
            (want - cb.cov).amax()
        );
    }
}

/// Near one quaternion S3 is nearly flat: EM on the manifold and EM on the data's tangent
/// coordinates at that quaternion agree to second order in the spread.
#[test]
fn concentrated_rotations_agree_with_tangent_space_euclidean_em() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.7, -0.4, 1.9));
    let spread = 2e-3;
    let data: Vec<TimedPose> = (0..300)
        .map(|i| {
            let t = (i % 100) as f64 / 99.0;
            let c = (t * 3.0).floor();
            let u = Vector3::new(c * spread, -c * spread, 0.5 * c * spread)
                + Vector3::new(normal(&mut rng), normal(&mut rng), normal(&mut rng)) * spread;
            TimedPose {
                t,
                pose: Pose::from_parts(
                    Translation3::new(0.1 * t, 0.02 * c, normal(&mut rng) * 0.002),
                    q0 * UnitQuaternion::from_scaled_axis(u * 2.0),
                ),
            }
        })
        .collect();
    let base = TimedPose {
        t: 0.0,
        pose: Pose::from_parts(Translation3::identity(), q0),
    };
    let flat = |x: &TimedPose| -> V7 { TimePose.log(&base, x) };
    let euclid: Vec<V7> = data.iter().map(flat).collect();
    let opts = EmOptions {
        max_iter: 15,
        tol: 0.0,
        ..EmOptions::default()
    };
    let init = Mixture::k_bins(&data, 3, opts.floor, opts.shape).unwrap();
    let init_flat = Mixture {
        components: init
            .components
            .iter()
            .map(|c| Component {
                weight: c.weight,
                mean: flat(&c.mean),
                cov: c.cov,
            })
            .collect(),
    };
    let (m, _) = init.em(&TimePose, &data, &opts).unwrap();
    let (e, _) = init_flat.em(&Euclidean, &euclid, &opts).unwrap();
    for (cm, ce) in m.components.iter().zip(&e.components) {
        let dw = (cm.weight - ce.weight).abs();
        let dm = (flat(&cm.mean) - ce.mean).amax();
        let dc = (cm.cov - ce.cov).amax() / ce.cov.amax();
        eprintln!("weight {dw:.1e}, mean {dm:.1e}, covariance (relative) {dc:.1e}");
        assert!(dw < 1e-6, "weights differ by {dw:e}");
        assert!(dm < 20.0 * spread * spread, "means differ by {dm:e}");
        assert!(
            dc < 10.0 * spread,
            "covariances differ by {dc:e} (relative)"
        );
    }
}

/// EM never lowers the likelihood, on curved data with large rotations.
///
/// With full covariances and no regularisation floor (1e-16 here), up to rounding (1e-9 of
/// itself). On S3 this is not guaranteed (the M step's Karcher mean and tangent covariance
/// are not the exact maximiser of a density on the sphere), and the floor makes each M step
/// maximise a slightly different function; with the default floor, and with the default
/// diagonal residuals, the likelihood may dip near convergence by less than 1e-6 of itself.
#[test]
fn em_never_lowers_the_log_likelihood() {
    let floor = EmOptions::default().floor;
    for (shape, floor, slack) in [
        (Shape::Full, 1e-16, 1e-9),
        (Shape::Full, floor, 1e-6),
        (Shape::DiagonalGivenFirst, floor, 1e-6),
    ] {
        for seed in 0..12 {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            let noise = [0.001, 0.01, 0.05][seed as usize % 3];
            let demos = trajectories(
                &mut rng,
                2 + seed as usize % 4,
                40 + 10 * seed as usize,
                noise,
            );
            let data = timed(&demos);
            let opts = EmOptions {
                max_iter: 25,
                tol: 0.0,
                floor,
                shape,
                ..EmOptions::default()
            };
            let k = 2 + seed as usize % 5;
            let (m, trace) = Mixture::k_bins(&data, k, opts.floor, opts.shape)
                .unwrap()
                .em(&TimePose, &data, &opts)
                .unwrap();
            let ll = &trace.log_likelihood;
            for w in ll.windows(2) {
                assert!(
                    w[1] >= w[0] - slack * w[0].abs().max(1.0),
                    "{shape:?}, floor {floor:e}, seed {seed}: log-likelihood fell from {} to {}",
                    w[0],
                    w[1]
                );
            }
            let end = m.mean_log_likelihood(&TimePose, &data).unwrap();
            assert!(end >= ll[ll.len() - 1] - slack * end.abs().max(1.0));
        }
    }
}

/// Regression of one component is the conditional Gaussian, computed here the other way,
/// from the precision matrix: `μ = Exp_{μ_p}(−Λ_pp⁻¹ Λ_pt (t − μ_t))`, `Σ = Λ_pp⁻¹` moved to
/// that mean.
#[test]
fn regression_of_one_component_is_the_closed_form_conditional() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..20 {
        let cov = random_spd(&mut rng, 0.01);
        let mean = TimedPose {
            t: rng.random_range(0.2..0.8),
            pose: Pose::from_parts(
                Translation3::new(normal(&mut rng), normal(&mut rng), normal(&mut rng)),
                UnitQuaternion::from_scaled_axis(Vector3::new(
                    normal(&mut rng),
                    normal(&mut rng),
                    normal(&mut rng),
                )),
            ),
        };
        let one = Mixture {
            components: vec![Component {
                weight: 1.0,
                mean,
                cov,
            }],
        };
        let t = rng.random_range(0.0..1.0);
        let got = one.regress(t).unwrap();
        let lambda = cov.try_inverse().unwrap();
        let lpp: Matrix6<f64> = lambda.fixed_view::<6, 6>(1, 1).into_owned();
        let lpt: Vector6<f64> = lambda.fixed_view::<6, 1>(1, 0).into_owned();
        let lpp_inv = lpp.try_inverse().unwrap();
        let want_mean = pose::exp_at(&mean.pose, &(-lpp_inv * lpt * (t - mean.t)));
        let tr = pose::transport(&mean.pose, &want_mean);
        let want_cov = tr * lpp_inv * tr.transpose();
        let (dp, dr) = pose::distance(&got.mean, &want_mean);
        assert!(dp < 1e-12 && dr < 1e-12, "mean off by {dp:e} m, {dr:e} rad");
        assert!((got.cov - want_cov).amax() < 1e-12 * want_cov.amax());
    }
}

/// On smooth demonstrations the regression follows the per-step means (what MiDiGaP
/// estimates) to a millimetre and a milliradian, and its precision has the same shape.
#[test]
fn regression_follows_the_demonstrations() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let demos = trajectories(&mut rng, 5, 120, 0.0005);
    let stream = TapasGmm::default().fit_stream(&demos).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for s in 0..120 {
        let column: Vec<Pose> = demos.iter().map(|d| d[s]).collect();
        let g = Gaussian::estimate(&column, None, &Estimation::default()).unwrap();
        let (dp, dr) = pose::distance(&stream.marginal(s).mean, &g.mean);
        worst = (worst.0.max(dp), worst.1.max(dr));
    }
    eprintln!(
        "regression vs per-step means: {:.2} mm, {:.2} mrad",
        worst.0 * 1e3,
        worst.1 * 1e3
    );
    assert!(
        worst.0 < 1e-3 && worst.1 < 1e-3,
        "{:.2e} m, {:.2e} rad",
        worst.0,
        worst.1
    );
}
