#![allow(clippy::unwrap_used)]
//! Bad input gives typed errors, never a panic or a silent NaN.

use dynamac_core::demo::{ArmTrack, Demonstration, PoseTrack, ScalarTrack};
use dynamac_core::gaussian::{Estimation, Gaussian, ProductOptions};
use dynamac_core::pose::{self, Pose};
use dynamac_core::{GeometryError, quat};
use nalgebra::{Matrix6, Quaternion, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

#[test]
fn non_unit_and_nan_quaternions_are_refused() {
    let e = quat::from_wxyz(|| "cup".into(), [1.0, 0.1, 0.0, 0.0]).unwrap_err();
    assert!(matches!(e, GeometryError::NonUnitQuaternion { .. }), "{e}");
    assert!(e.to_string().contains("cup"));
    let e = quat::from_wxyz(|| "cup".into(), [f64::NAN, 0.0, 0.0, 0.0]).unwrap_err();
    assert!(matches!(e, GeometryError::NotFinite { .. }), "{e}");
    let e = pose::from_parts_checked(
        || "p".into(),
        [0.0, f64::INFINITY, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    )
    .unwrap_err();
    assert!(matches!(e, GeometryError::NotFinite { .. }), "{e}");
}

#[test]
fn singular_covariances_are_refused() {
    let e = Gaussian::new(Pose::identity(), Matrix6::zeros()).unwrap_err();
    assert!(
        matches!(e, GeometryError::NotPositiveDefinite { .. }),
        "{e}"
    );
    let mut c = Matrix6::identity();
    c[(0, 0)] = f64::NAN;
    assert!(Gaussian::new(Pose::identity(), c).is_err());
    // A product of nothing is an error too.
    assert!(Gaussian::product(&[], &ProductOptions::default()).is_err());
    assert!(Gaussian::estimate(&[], None, &Estimation::default()).is_err());
}

#[test]
fn identical_samples_are_regularised_not_singular() {
    let p = Pose::identity();
    let g = Gaussian::estimate(&[p, p, p], None, &Estimation::default()).unwrap();
    assert!(g.gmsd() > 0.0 && g.gmsd().is_finite());
    assert!(
        (g.gmsd() - 1e-5).abs() < 1e-9,
        "floor 1e-10 gives M = 1e-5, got {}",
        g.gmsd()
    );
}

fn track(t: Vec<f64>) -> PoseTrack {
    let n = t.len();
    PoseTrack {
        t,
        poses: vec![Pose::identity(); n],
    }
}

#[test]
fn empty_and_non_monotonic_timestamps_are_refused() {
    let e = track(vec![]).validate("left ee").unwrap_err();
    assert!(matches!(e, GeometryError::Empty { .. }), "{e}");
    let e = track(vec![0.0, 0.1, 0.1]).validate("left ee").unwrap_err();
    assert!(
        matches!(e, GeometryError::NonMonotonicTime { index: 2, .. }),
        "{e}"
    );
    let e = track(vec![0.0, f64::NAN]).validate("left ee").unwrap_err();
    assert!(
        matches!(
            e,
            GeometryError::NotFinite { .. } | GeometryError::NonMonotonicTime { .. }
        ),
        "{e}"
    );
    let bad = PoseTrack {
        t: vec![0.0, 1.0],
        poses: vec![Pose::identity()],
    };
    assert!(matches!(
        bad.validate("x").unwrap_err(),
        GeometryError::LengthMismatch { .. }
    ));
}

#[test]
fn resampling_interpolates_by_slerp_and_aligns_tracks() {
    let q0 = UnitQuaternion::identity();
    let q1 = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0);
    let ee = PoseTrack::new(
        "ee",
        vec![0.0, 1.0],
        vec![
            pose::pose(Vector3::zeros(), q0),
            pose::pose(Vector3::new(1.0, 0.0, 0.0), q1),
        ],
    )
    .unwrap();
    let gripper = ScalarTrack {
        t: vec![0.0, 1.0],
        v: vec![0.08, 0.0],
    };
    let mut frames = BTreeMap::new();
    // The tracker starts later: the common span is 0.5..1.0.
    frames.insert("cup".to_string(), track(vec![0.5, 1.0]));
    let mut arms = BTreeMap::new();
    arms.insert("arm".to_string(), ArmTrack { ee, gripper });
    let d = Demonstration {
        arms,
        frames,
        ground_truth: None,
    };
    let r = d.resample(10.0).unwrap();
    let a = &r.arms["arm"];
    assert_eq!(a.ee.t.len(), 6);
    assert!((a.ee.t[0]).abs() < 1e-12 && (a.ee.t[5] - 0.5).abs() < 1e-12);
    let mid = a.ee.poses[2]; // t = 0.7
    assert!((mid.translation.x - 0.7).abs() < 1e-12);
    assert!((mid.rotation.angle() - 0.7).abs() < 1e-12);
    assert!((a.gripper.v[0] - 0.04).abs() < 1e-12);
    assert!(r.frames["cup"].t.len() == 6);
    // A negative quaternion sheet is fixed by PoseTrack::new.
    let neg = UnitQuaternion::new_unchecked(-Quaternion::identity());
    let t = PoseTrack::new(
        "x",
        vec![0.0, 1.0],
        vec![Pose::identity(), pose::pose(Vector3::zeros(), neg)],
    )
    .unwrap();
    assert!(t.poses[1].rotation.w > 0.0);
    assert!(d.resample(0.0).is_err());
}
