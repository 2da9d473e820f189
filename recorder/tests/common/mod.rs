//! Synthetic demonstrations shared by the integration tests.
#![allow(dead_code)]

use std::collections::BTreeMap;

use dynamac_core::{ArmTrack, Demonstration, Pose, PoseTrack, ScalarTrack};
use dynamac_recorder::{EpisodeMeta, ObjectSource, TopicMap};
use nalgebra::{Translation3, UnitQuaternion};

/// Bimanual preset with a PoseStamped `cup` and a TF `bowl`.
pub fn topic_map() -> TopicMap {
    let mut m = TopicMap::from_preset("franka-bimanual", &[], &["cup"]).expect("preset");
    m.objects.insert(
        "bowl".into(),
        ObjectSource::Tf {
            topic: "/tf".into(),
            child_frame: "bowl".into(),
            parent_frame: Some("world".into()),
        },
    );
    m
}

fn pose_at(k: f64, phase: f64) -> Pose {
    let q =
        UnitQuaternion::from_euler_angles(0.3 * (k + phase).sin(), 0.2 * k.cos(), 1.7 * k + phase);
    Pose::from_parts(
        Translation3::new(0.4 + 0.1 * k.sin(), -0.2 + phase * 0.05, 0.3 + 0.01 * k),
        q,
    )
}

fn track(n: usize, dt: f64, phase: f64) -> PoseTrack {
    let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
    let poses = t.iter().map(|x| pose_at(*x, phase)).collect();
    PoseTrack::new("synthetic", t, poses).expect("valid track")
}

/// `seconds` of a bimanual demo: arms at `arm_hz`, objects at 100 Hz.
pub fn demo(seconds: f64, arm_hz: f64) -> Demonstration {
    let n = (seconds * arm_hz) as usize + 1;
    let mut arms = BTreeMap::new();
    for (i, name) in ["left", "right"].iter().enumerate() {
        let ee = track(n, 1.0 / arm_hz, i as f64);
        let gt: Vec<f64> = (0..n / 10).map(|k| k as f64 * 10.0 / arm_hz).collect();
        let gv = gt
            .iter()
            .map(|x| 0.04 + 0.035 * (x * 2.0 + i as f64).sin())
            .collect();
        arms.insert(
            name.to_string(),
            ArmTrack {
                ee,
                gripper: ScalarTrack { t: gt, v: gv },
            },
        );
    }
    let m = (seconds * 100.0) as usize + 1;
    let mut frames = BTreeMap::new();
    frames.insert("cup".to_string(), track(m, 0.01, 3.0));
    frames.insert("bowl".to_string(), track(m, 0.01, 5.0));
    Demonstration {
        arms,
        frames,
        ground_truth: None,
    }
}

pub fn meta(topics: &TopicMap) -> EpisodeMeta {
    let mut m = EpisodeMeta::new("pour", topics);
    m.operator = "ada".into();
    m.notes = "synthetic".into();
    m.start_wall_time_ns = 1_700_000_000_000_000_000;
    m
}

/// Largest position and quaternion-coefficient difference between two pose tracks.
pub fn max_pose_error(a: &PoseTrack, b: &PoseTrack) -> f64 {
    assert_eq!(a.poses.len(), b.poses.len(), "track lengths");
    let mut e: f64 = 0.0;
    for (p, q) in a.poses.iter().zip(&b.poses) {
        e = e.max((p.translation.vector - q.translation.vector).norm());
        e = e.max((p.rotation.coords - q.rotation.coords).norm());
    }
    e
}

pub fn max_time_error(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

pub fn assert_demo_eq(a: &Demonstration, b: &Demonstration) {
    assert_eq!(
        a.arms.keys().collect::<Vec<_>>(),
        b.arms.keys().collect::<Vec<_>>()
    );
    assert_eq!(
        a.frames.keys().collect::<Vec<_>>(),
        b.frames.keys().collect::<Vec<_>>()
    );
    for (k, x) in &a.arms {
        let y = &b.arms[k];
        assert!(max_pose_error(&x.ee, &y.ee) < 1e-12, "arm {k} poses");
        assert!(max_time_error(&x.ee.t, &y.ee.t) < 1e-9, "arm {k} times");
        assert!(max_time_error(&x.gripper.t, &y.gripper.t) < 1e-9);
        assert!(
            max_time_error(&x.gripper.v, &y.gripper.v) < 1e-12,
            "arm {k} gripper"
        );
    }
    for (k, x) in &a.frames {
        assert!(max_pose_error(x, &b.frames[k]) < 1e-12, "frame {k}");
        assert!(max_time_error(&x.t, &b.frames[k].t) < 1e-9);
    }
}
