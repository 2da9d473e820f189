#![allow(clippy::unwrap_used)]
//! Property tests of the geometry (proptest).

use dynamac_core::gaussian::{Gaussian, ProductOptions};
use dynamac_core::pose::{self, Pose};
use dynamac_core::quat;
use nalgebra::{Matrix6, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;

fn arb_vec3(scale: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_map(move |(a, b, c)| Vector3::new(a, b, c) * scale)
}

fn arb_quat() -> impl Strategy<Value = quat::Quat> {
    arb_vec3(3.0).prop_map(UnitQuaternion::from_scaled_axis)
}

fn arb_pose() -> impl Strategy<Value = Pose> {
    (arb_vec3(1.0), arb_quat()).prop_map(|(p, q)| pose::pose(p, q))
}

/// A random symmetric positive-definite covariance with stds between 1 mm and 0.3.
fn arb_cov() -> impl Strategy<Value = Matrix6<f64>> {
    (
        proptest::collection::vec(-1.0..1.0f64, 36),
        proptest::collection::vec(0.001..0.3f64, 6),
    )
        .prop_map(|(a, s)| {
            let a = Matrix6::from_column_slice(&a);
            let q = a.qr().q();
            let d = Matrix6::from_diagonal(&Vector6::from_iterator(s.iter().map(|x| x * x)));
            let c = q * d * q.transpose();
            (c + c.transpose()) * 0.5
        })
}

proptest! {
    #[test]
    fn exp_after_log_is_identity(g in arb_pose(), x in arb_pose()) {
        let u = pose::log_at(&g, &x);
        let y = pose::exp_at(&g, &u);
        let (dp, dr) = pose::distance(&x, &y);
        prop_assert!(dp < 1e-12 && dr < 1e-9, "dp {dp}, dr {dr}");
    }

    #[test]
    fn log_after_exp_is_identity_within_injectivity(g in arb_pose(), u in arb_vec3(1.5)) {
        // |u| < π/2 is where the shortest Log inverts Exp.
        let u = if u.norm() >= 1.5 { u * (1.5 / u.norm()) } else { u };
        let x = quat::exp_at(&g.rotation, &u);
        let back = quat::log_at(&g.rotation, &x);
        prop_assert!((back - u).norm() < 1e-9);
    }

    #[test]
    fn transport_preserves_inner_products(g in arb_quat(), h in arb_quat(), a in arb_vec3(1.0), b in arb_vec3(1.0)) {
        let t = quat::transport(&g, &h);
        prop_assert!(((t * a).dot(&(t * b)) - a.dot(&b)).abs() < 1e-12);
        prop_assert!((t.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn transport_maps_the_geodesic_direction_onto_itself(g in arb_quat(), h in arb_quat()) {
        // The velocity of the geodesic g→h, transported to h, is minus Log_h(g).
        let v = quat::log_at(&g, &h);
        let w = quat::log_at(&h, &g);
        prop_assert!((quat::transport(&g, &h) * v + w).norm() < 1e-9);
    }

    #[test]
    fn product_with_itself_halves_the_covariance(m in arb_pose(), c in arb_cov()) {
        let g = Gaussian::new(m, c).unwrap();
        let p = Gaussian::product(&[g.clone(), g.clone()], &ProductOptions::default()).unwrap();
        prop_assert!((p.cov - c * 0.5).amax() < 1e-9 * c.amax().max(1.0));
        let (dp, dr) = pose::distance(&p.mean, &m);
        prop_assert!(dp < 1e-12 && dr < 1e-9);
    }

    #[test]
    fn frame_transform_then_inverse_is_identity(f in arb_pose(), m in arb_pose(), c in arb_cov()) {
        let g = Gaussian::new(m, c).unwrap();
        let back = g.to_world(&f).to_local(&f);
        prop_assert!((back.cov - c).amax() < 1e-12);
        let (dp, dr) = pose::distance(&back.mean, &m);
        prop_assert!(dp < 1e-12 && dr < 1e-9);
        let local = pose::to_local(&f, &m);
        let (dp, dr) = pose::distance(&pose::to_world(&f, &local), &m);
        prop_assert!(dp < 1e-12 && dr < 1e-9);
    }

    #[test]
    fn moving_into_the_world_commutes_with_the_product(f in arb_pose(), m1 in arb_pose(), c1 in arb_cov(), c2 in arb_cov(), d in arb_vec3(0.05)) {
        // Fusing in the frame and then moving equals moving both and fusing: the product is
        // equivariant under frame motion, which is what lets streams be fused in the world.
        let m2 = pose::exp_at(&m1, &Vector6::new(d.x, d.y, d.z, d.z, d.x, d.y));
        let a = Gaussian::new(m1, c1).unwrap();
        let b = Gaussian::new(m2, c2).unwrap();
        let opts = ProductOptions::default();
        let local = Gaussian::product(&[a.clone(), b.clone()], &opts).unwrap().to_world(&f);
        let world = Gaussian::product(&[a.to_world(&f), b.to_world(&f)], &opts).unwrap();
        let (dp, dr) = pose::distance(&local.mean, &world.mean);
        prop_assert!(dp < 1e-9 && dr < 1e-8, "dp {dp} dr {dr}");
        prop_assert!((local.cov - world.cov).amax() < 1e-9);
    }

    #[test]
    fn karcher_mean_of_symmetric_samples_is_the_centre(m in arb_pose(), u in arb_vec3(0.3)) {
        let du = Vector6::new(u.x, u.y, u.z, u.y, u.z, u.x);
        let s = [pose::exp_at(&m, &du), pose::exp_at(&m, &-du)];
        let g = Gaussian::estimate(&s, None, &Default::default()).unwrap();
        let (dp, dr) = pose::distance(&g.mean, &m);
        prop_assert!(dp < 1e-9 && dr < 1e-8, "dp {dp} dr {dr}");
    }
}

proptest! {
    /// `right_mul`'s Jacobian matches finite differences of the exact map `x ↦ x · offset`,
    /// and it moves the mean exactly.
    #[test]
    fn right_mul_is_the_push_forward(mu in arb_pose(), offset in arb_pose()) {
        let eps = 1e-6;
        let g = Gaussian::new(mu, Matrix6::identity()).unwrap();
        let moved = g.right_mul(&offset);
        let (dp, dr) = pose::distance(&moved.mean, &(mu * offset));
        prop_assert!(dp < 1e-12 && dr < 1e-9);
        // With Σ = I, the pushed covariance is J Jᵀ; compare J column by column.
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            let mut u = Vector6::zeros();
            u[i] = eps;
            let x = pose::exp_at(&mu, &u) * offset;
            j.set_column(i, &(pose::log_at(&moved.mean, &x) / eps));
        }
        let err = (j * j.transpose() - moved.cov).amax();
        prop_assert!(err < 1e-4, "J Jᵀ vs right_mul: {err}");
    }
}

proptest! {
    /// Two and three samples give one variance per block (their differences say little about
    /// how the axes compare); four give one per axis.
    #[test]
    fn fewer_than_four_samples_give_isotropic_blocks_four_give_axes(m in arb_pose(), u in arb_vec3(0.05), v in arb_vec3(0.05)) {
        let opts = dynamac_core::gaussian::Estimation::default();
        let d = Vector6::new(u.x, u.y, u.z, v.x, v.y, v.z);
        let two = [pose::exp_at(&m, &d), pose::exp_at(&m, &-d)];
        let three = [pose::exp_at(&m, &d), m, pose::exp_at(&m, &-d)];
        for samples in [&two[..], &three[..]] {
            let g = Gaussian::estimate(samples, None, &opts).unwrap();
            for b in [0, 3] {
                let axes = [g.cov[(b, b)], g.cov[(b + 1, b + 1)], g.cov[(b + 2, b + 2)]];
                prop_assert!((axes[0] - axes[1]).abs() <= 1e-12 * axes[0].abs().max(1e-12));
                prop_assert!((axes[0] - axes[2]).abs() <= 1e-12 * axes[0].abs().max(1e-12));
            }
        }
        // Position: the unbiased variance of ±d is 2|d|², shared by three axes.
        let g = Gaussian::estimate(&two, None, &opts).unwrap();
        let want = 2.0 * u.norm_squared() / 3.0 + opts.floor;
        prop_assert!((g.cov[(0, 0)] - want).abs() < 1e-9 * want.max(1e-12), "{} vs {want}", g.cov[(0, 0)]);
        // Four samples along x only: y and z keep the floor.
        let x = Vector6::new(u.norm() + 1e-3, 0.0, 0.0, 0.0, 0.0, 0.0);
        let four = [pose::exp_at(&m, &x), m, pose::exp_at(&m, &-x), m];
        let g = Gaussian::estimate(&four, None, &opts).unwrap();
        prop_assert!(g.cov[(0, 0)] > 1e3 * g.cov[(1, 1)]);
        prop_assert!((g.cov[(1, 1)] - opts.floor).abs() < 1e-15);
    }
}
