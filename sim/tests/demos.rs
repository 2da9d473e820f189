//! Demonstrations: valid, at 100 Hz from t = 0, with ground-truth grasps, varied across
//! demos and deterministic for a seed.

// Tests may unwrap: a panic with the value is the clearest failure report.
#![allow(clippy::unwrap_used)]

use dynamac_core::pose::distance;
use dynamac_sim::{DemoOptions, SimError, demonstrations, demonstrations_with, task, task_names};

#[test]
fn demos_are_deterministic_and_not_copies() {
    for name in task_names() {
        let t = task(name).unwrap();
        let a = demonstrations(t.as_ref(), 5, 42).unwrap();
        let b = demonstrations(t.as_ref(), 5, 42).unwrap();
        assert_eq!(a, b, "{name}: same seed, same demos");
        for (i, d) in a.iter().enumerate() {
            d.validate().unwrap();
            let arms: Vec<&str> = d.arms.keys().map(String::as_str).collect();
            let mut expected = t.arms().to_vec();
            expected.sort();
            assert_eq!(arms, expected);
            for f in t.objects() {
                assert!(d.frames.contains_key(&f), "{name}: frame {f}");
            }
            let ee = &d.arms.values().next().unwrap().ee;
            assert_eq!(ee.t[0], 0.0);
            assert!((ee.t[1] - 0.01).abs() < 1e-12, "100 Hz");
            let gt = d.ground_truth.as_ref().unwrap();
            assert!(!gt.grasps.is_empty(), "{name} demo {i}: no grasps");
            for g in &gt.grasps {
                assert!(
                    g.end > g.start && t.arms().contains(&g.arm.as_str()),
                    "{g:?}"
                );
            }
            for (j, other) in a.iter().enumerate().take(i) {
                // Different scenes and different motions: not copies, nor time-shifted copies.
                let differ = d.arms.iter().any(|(k, arm)| {
                    let tr = &arm.ee;
                    let o = &other.arms[k].ee;
                    tr.t.len() != o.t.len()
                        || distance(&tr.poses[tr.poses.len() / 2], &o.poses[o.poses.len() / 2]).0
                            > 0.01
                });
                assert!(differ, "{name}: demos {i} and {j} are copies");
                assert_ne!(
                    d.frames, other.frames,
                    "{name}: same scene in demos {i} and {j}"
                );
            }
        }
    }
}

#[test]
fn handover_point_is_random_and_right_arm_takes_the_cube() {
    let t = task("handover").unwrap();
    let demos = demonstrations(t.as_ref(), 5, 1).unwrap();
    let mut points = Vec::new();
    for d in &demos {
        let gt = d.ground_truth.as_ref().unwrap();
        let right = gt.grasps.iter().find(|g| g.arm == "right").unwrap();
        let left = gt.grasps.iter().find(|g| g.arm == "left").unwrap();
        assert!(
            left.start < right.start && right.start < left.end,
            "overlapping grasps at the handover"
        );
        points.push(d.arms["left"].ee.sample(right.start).translation.vector);
    }
    let spread = points
        .iter()
        .map(|p| (p - points[0]).norm())
        .fold(0.0, f64::max);
    assert!(spread > 0.03, "handover points barely vary: {spread}");
}

/// Position error of the gripper from the cup's rim site at the moment it grasped, per demo.
fn place_cup_grasp_errors(opts: &DemoOptions) -> Vec<f64> {
    let t = task("place_cup").unwrap();
    demonstrations_with(t.as_ref(), 10, 4, opts)
        .unwrap()
        .iter()
        .map(|d| {
            let g = &d.ground_truth.as_ref().unwrap().grasps[0];
            let ee = d.arms["arm"].ee.sample(g.start).translation.vector;
            let cup = d.frames["cup"].sample(g.start);
            let rim = (cup * nalgebra::Point3::new(0.0, 0.0, 0.07)).coords;
            (ee - rim).norm()
        })
        .collect()
}

#[test]
fn grasp_noise_scale_sizes_the_grasp_offsets_and_nothing_else() {
    let t = task("place_cup").unwrap();
    let default = demonstrations(t.as_ref(), 3, 4).unwrap();
    assert_eq!(
        default,
        demonstrations_with(t.as_ref(), 3, 4, &DemoOptions::default()).unwrap(),
        "the default options are the plain demonstrations"
    );
    let human = place_cup_grasp_errors(&DemoOptions::default());
    let fixture = place_cup_grasp_errors(&DemoOptions {
        grasp_noise_scale: 0.1,
    });
    // The offset plus well under a millimetre of controller lag at the moment of contact.
    for (h, f) in human.iter().zip(&fixture) {
        assert!((0.0015..=0.0045).contains(h), "human grasp off by {h}");
        assert!(*f <= 0.001, "scaled grasp off by {f}");
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(
        mean(&fixture) < 0.3 * mean(&human),
        "{fixture:?} vs {human:?}"
    );
    let scaled = demonstrations_with(
        t.as_ref(),
        3,
        4,
        &DemoOptions {
            grasp_noise_scale: 0.1,
        },
    )
    .unwrap();
    for (a, b) in default.iter().zip(&scaled) {
        for (k, f) in &a.frames {
            assert_eq!(f.poses[0], b.frames[k].poses[0], "same scene for {k}");
        }
    }
}

#[test]
fn invalid_grasp_noise_scales_are_rejected() {
    let t = task("handover").unwrap();
    for s in [-0.5, f64::NAN, f64::INFINITY] {
        let e = demonstrations_with(
            t.as_ref(),
            2,
            0,
            &DemoOptions {
                grasp_noise_scale: s,
            },
        );
        assert!(
            matches!(e, Err(SimError::InvalidOptions { .. })),
            "{s}: {e:?}"
        );
    }
}
