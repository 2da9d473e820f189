#![allow(clippy::unwrap_used)]
//! Reproduces every value of `core/tests/data/riemannian-geometry.json` (computed with
//! riepybdlib, an independent implementation) to 1e-9.
//!
//! A copy of the file lives in `core/tests/data/` so the test runs on a bare clone; when the
//! shared folder is beside the checkout, the copy must equal it.

use dynamac_core::gaussian::{Gaussian, ProductOptions};
use dynamac_core::pose::{self, Pose};
use dynamac_core::quat::{self, Quat};
use nalgebra::{Matrix3, Matrix6, Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

const TOL: f64 = 1e-9;

fn reference() -> Value {
    let here = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/riemannian-geometry.json"
    );
    let text = std::fs::read_to_string(here).expect("reference copy in core/tests/data");
    let shared = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/reference/riemannian-geometry.json"
    );
    if let Ok(s) = std::fs::read_to_string(shared) {
        assert_eq!(
            s, text,
            "core/tests/data copy differs from shared/reference: refresh it"
        );
    }
    serde_json::from_str(&text).expect("valid JSON")
}

fn vecf(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn q(v: &Value) -> Quat {
    let a = vecf(v);
    UnitQuaternion::new_unchecked(Quaternion::new(a[0], a[1], a[2], a[3]))
}

fn v3(v: &Value) -> Vector3<f64> {
    let a = vecf(v);
    Vector3::new(a[0], a[1], a[2])
}

fn m3(v: &Value) -> Matrix3<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(vecf).collect();
    Matrix3::from_fn(|i, j| rows[i][j])
}

fn m6(v: &Value) -> Matrix6<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(vecf).collect();
    Matrix6::from_fn(|i, j| rows[i][j])
}

fn pose_of(v: &Value) -> Pose {
    let a = v.as_array().expect("[p, q]");
    pose::pose(v3(&a[0]), q(&a[1]))
}

fn assert_q(got: &Quat, want: &Value, what: &str) {
    let w = vecf(want);
    let g = quat::to_wxyz(got);
    for k in 0..4 {
        assert!((g[k] - w[k]).abs() < TOL, "{what}: got {g:?}, want {w:?}");
    }
}

fn assert_v(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (a, b) in got.iter().zip(want) {
        assert!((a - b).abs() < TOL, "{what}: got {got:?}, want {want:?}");
    }
}

#[test]
fn quaternion_maps() {
    let r = reference();
    let qs = &r["quat"];
    let (g, h, k) = (q(&qs["g"]), q(&qs["h"]), q(&qs["k"]));
    assert_v(
        quat::log_e(&g).as_slice(),
        &vecf(&qs["log_e(g)"]),
        "log_e(g)",
    );
    assert_v(
        quat::log_e_full(&k).as_slice(),
        &vecf(&qs["log_e(k)_default_arccos"]),
        "log_e(k) full",
    );
    assert_v(
        quat::log_e(&k).as_slice(),
        &vecf(&qs["log_e(k)_arccos_star"]),
        "log_e(k) star",
    );
    let minus_k = UnitQuaternion::new_unchecked(-k.into_inner());
    assert_v(
        quat::log_e(&minus_k).as_slice(),
        &vecf(&qs["log_e(-k)_arccos_star"]),
        "log_e(-k) star",
    );
    let u = Vector3::new(0.1, -0.2, 0.3);
    assert_q(&quat::exp_e(&u), &qs["exp_e([0.1,-0.2,0.3])"], "exp_e");
    assert_v(
        quat::log_at(&g, &h).as_slice(),
        &vecf(&qs["Log_g(h)=log_e(g^-1 h)"]),
        "Log_g(h)",
    );
    assert_q(
        &quat::exp_at(&g, &u),
        &qs["Exp_g([0.1,-0.2,0.3])=g*exp_e(u)"],
        "Exp_g(u)",
    );
    assert_q(
        &quat::action(&g, &Quat::identity(), &h),
        &qs["action_e->h(g)=h*e^-1*g"],
        "action",
    );
}

#[test]
fn parallel_transport() {
    let r = reference();
    let qs = &r["quat"];
    let (g, h) = (q(&qs["g"]), q(&qs["h"]));
    let t = quat::transport(&g, &h);
    // The reference lists the transported basis vectors as rows, i.e. Tᵀ.
    let want = m3(&qs["PT_g->h(I3) (rows = transported basis)"]);
    assert!(
        (t.transpose() - want).amax() < TOL,
        "PT matrix: got {t}, want transpose of {want}"
    );
    let v = t * Vector3::new(0.1, -0.2, 0.3);
    assert_v(
        v.as_slice(),
        &vecf(&qs["PT_g->h([0.1,-0.2,0.3])"]),
        "PT vector",
    );
}

#[test]
fn product_on_s3() {
    // The S3 product is the rotation block of an R3×S3 product whose position parts agree.
    let r = reference();
    let qs = &r["quat"];
    let p = &r["product_S3"];
    let (g, h) = (q(&qs["g"]), q(&qs["h"]));
    let mut c1 = Matrix6::identity() * 0.05;
    let mut c2 = Matrix6::identity() * 0.1;
    c1.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
    c2.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
    let a = Gaussian::new(pose::pose(Vector3::zeros(), g), c1).unwrap();
    let b = Gaussian::new(pose::pose(Vector3::zeros(), h), c2).unwrap();
    let prod = Gaussian::product(&[a, b], &ProductOptions::RIEPYBDLIB).unwrap();
    assert_q(&prod.mean.rotation, &p["mu"], "S3 product mean");
    let want = m3(&p["Sigma"]);
    let got = prod.cov.fixed_view::<3, 3>(3, 3).into_owned();
    assert!(
        (got - want).amax() < TOL,
        "S3 product Sigma: got {got}, want {want}"
    );
}

#[test]
fn product_on_r3xs3() {
    let r = reference();
    let p = &r["product_R3xS3"];
    let a = Gaussian::new(pose_of(&p["mu1"]), m6(&p["Sigma1"])).unwrap();
    let b = Gaussian::new(pose_of(&p["mu2"]), m6(&p["Sigma2"])).unwrap();
    let prod = Gaussian::product(&[a.clone(), b.clone()], &ProductOptions::RIEPYBDLIB).unwrap();
    let mu = p["mu_prod"].as_array().unwrap();
    assert_v(
        prod.mean.translation.vector.as_slice(),
        &vecf(&mu[0]),
        "product position",
    );
    assert_q(&prod.mean.rotation, &mu[1], "product rotation");
    let want = m6(&p["Sigma_prod"]);
    assert!(
        (prod.cov - want).amax() < TOL,
        "product Sigma: got {}, want {want}",
        prod.cov
    );

    // Our default (converged) iteration differs from riepybdlib's loose stop only by the
    // step riepybdlib does not take.
    let tight = Gaussian::product(&[a, b], &ProductOptions::default()).unwrap();
    let (dp, dr) = pose::distance(&tight.mean, &prod.mean);
    assert!(
        dp < 1e-6 && dr < 1e-3,
        "converged product moved by {dp} m / {dr} rad"
    );
}

#[test]
fn moving_a_gaussian_by_a_frame() {
    let r = reference();
    let ht = &r["homogeneous_trans"];
    let src = &r["product_R3xS3"];
    // A = blockdiag(R(z, 45°), I3), b = frame pose; the Gaussian is mu1/Sigma1 of the product case.
    let frame = pose_of(&ht["b"]);
    let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_4);
    assert!((frame.rotation.to_rotation_matrix().into_inner() - rz.into_inner()).amax() < TOL);
    let local = Gaussian::new(pose_of(&src["mu1"]), m6(&src["Sigma1"])).unwrap();
    let world = local.to_world(&frame);
    let mu = ht["mu"].as_array().unwrap();
    assert_v(
        world.mean.translation.vector.as_slice(),
        &vecf(&mu[0]),
        "moved position",
    );
    assert_q(&world.mean.rotation, &mu[1], "moved rotation");
    let want = m6(&ht["Sigma"]);
    assert!(
        (world.cov - want).amax() < TOL,
        "moved Sigma: got {}, want {want}",
        world.cov
    );
    // And back.
    let back = world.to_local(&frame);
    assert!((back.cov - local.cov).amax() < 1e-15);
    let (dp, dr) = pose::distance(&back.mean, &local.mean);
    assert!(dp < 1e-15 && dr < 1e-12);
}
