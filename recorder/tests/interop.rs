//! Interop with third-party ROS tooling, run only when `DYNAMAC_INTEROP_PYTHON` names a
//! Python with `mcap`, `mcap-ros2-support` and `rosbags` installed (CI creates that venv).
//!
//! (a) Episodes we write are decoded by Foxglove's `mcap` + `mcap-ros2-support` and by
//!     `rosbags`, every message compared to what was written (`interop/check_written.py`).
//! (b) A bag written by `rosbags`' rosbag2 writer (MCAP storage) is imported by
//!     [`import_bag`] and compared to the values the script wrote (`interop/write_rosbags.py`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use dynamac_recorder::{ObjectSource, TopicMap, import_bag, write_demonstration};
use serde_json::{Value, json};

fn python() -> Option<PathBuf> {
    match std::env::var_os("DYNAMAC_INTEROP_PYTHON") {
        Some(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ => {
            eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipping interop test");
            None
        }
    }
}

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("interop")
        .join(name)
}

fn run(py: &Path, args: &[&Path]) -> String {
    let out = Command::new(py).args(args).output().expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stdout}{stderr}");
    assert!(
        out.status.success(),
        "{} failed:\n{stdout}\n{stderr}",
        args[0].display()
    );
    stdout
}

fn pose_json(stamp: i64, p: &dynamac_core::Pose) -> Value {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    json!({"stamp_ns": stamp, "p": [t.x, t.y, t.z], "q": [q.i, q.j, q.k, q.w]})
}

#[test]
fn third_party_readers_decode_our_episodes() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let demo = common::demo(2.0, 200.0);
    let meta = common::meta(&topics);
    let path = dir.path().join("0000.mcap");
    write_demonstration(&path, &demo, &topics, &meta).expect("write");
    let origin = meta.start_wall_time_ns;
    let stamp = |t: f64| origin + (t * 1e9).round() as i64;

    let mut out = serde_json::Map::new();
    let mut total = 0usize;
    for (arm, track) in &demo.arms {
        let a = &topics.arms[arm];
        let ee: Vec<Value> = track
            .ee
            .t
            .iter()
            .zip(&track.ee.poses)
            .map(|(t, p)| pose_json(stamp(*t), p))
            .collect();
        let n = a.gripper_joints.len() as f64;
        let g: Vec<Value> = track
            .gripper
            .t
            .iter()
            .zip(&track.gripper.v)
            .map(|(t, v)| json!({"stamp_ns": stamp(*t), "name": a.gripper_joints, "position": vec![v / n; a.gripper_joints.len()]}))
            .collect();
        total += ee.len() + g.len();
        out.insert(
            a.ee_pose.clone(),
            json!({"type": "geometry_msgs/msg/PoseStamped", "count": ee.len(), "messages": ee}),
        );
        out.insert(
            a.gripper.clone(),
            json!({"type": "sensor_msgs/msg/JointState", "count": g.len(), "messages": g}),
        );
    }
    for (name, track) in &demo.frames {
        let msgs: Vec<Value> = track
            .t
            .iter()
            .zip(&track.poses)
            .map(|(t, p)| pose_json(stamp(*t), p))
            .collect();
        total += msgs.len();
        match &topics.objects[name] {
            ObjectSource::Pose { topic } => {
                out.insert(topic.clone(), json!({"type": "geometry_msgs/msg/PoseStamped", "count": msgs.len(), "messages": msgs}));
            }
            ObjectSource::Tf {
                topic, child_frame, ..
            } => {
                let msgs: Vec<Value> = msgs
                    .into_iter()
                    .map(|mut m| {
                        m["child"] = json!(child_frame);
                        m["parent"] = json!("world");
                        m
                    })
                    .collect();
                out.insert(topic.clone(), json!({"type": "tf2_msgs/msg/TFMessage", "count": msgs.len(), "messages": msgs}));
            }
        }
    }
    let expected =
        json!({"task": meta.task, "arms": ["left", "right"], "total": total, "topics": out});
    let exp_path = dir.path().join("expected.json");
    std::fs::write(&exp_path, serde_json::to_string(&expected).expect("json")).expect("write json");
    let stdout = run(&py, &[&script("check_written.py"), &path, &exp_path]);
    assert!(stdout.contains("all interop checks passed"));
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn bags_written_by_rosbags_are_imported() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().expect("tmp");
    run(&py, &[&script("write_rosbags.py"), dir.path()]);
    let expected: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("expected.json")).expect("json"),
    )
    .expect("parse");

    let mut topics = TopicMap::from_preset("franka-bimanual", &[], &[]).expect("preset");
    for name in ["cup", "bowl"] {
        topics.objects.insert(
            name.into(),
            ObjectSource::Tf {
                topic: "/tf".into(),
                child_frame: name.into(),
                parent_frame: Some("world".into()),
            },
        );
    }
    // The rosbags bag has no arm joint_states topic; the preset's is optional.
    for a in topics.arms.values_mut() {
        a.joint_states = None;
    }
    let demo = import_bag(&dir.path().join("bag"), &topics).expect("import");

    let check_pose_track = |track: &dynamac_core::PoseTrack, want: &Value, what: &str| {
        let want = want.as_array().expect("array");
        assert_eq!(track.t.len(), want.len(), "{what}: sample count");
        for (i, w) in want.iter().enumerate() {
            let t = w["t"].as_f64().expect("t");
            assert!(
                (track.t[i] - t).abs() < 1e-9,
                "{what}[{i}]: t {} vs {t}",
                track.t[i]
            );
            let p = f64s(&w["p"]);
            let q = f64s(&w["q"]); // x, y, z, w
            let got = &track.poses[i];
            let gq = got.rotation.quaternion();
            // Quaternions may be sign-flipped for continuity; compare up to sign.
            let sign = if gq.w * q[3] + gq.i * q[0] + gq.j * q[1] + gq.k * q[2] < 0.0 {
                -1.0
            } else {
                1.0
            };
            let dq = [
                (gq.i - sign * q[0]),
                (gq.j - sign * q[1]),
                (gq.k - sign * q[2]),
                (gq.w - sign * q[3]),
            ];
            assert!(
                dq.iter().all(|d| d.abs() < 1e-12),
                "{what}[{i}]: q {gq:?} vs {q:?}"
            );
            let gp = got.translation.vector;
            assert!(
                (gp.x - p[0]).abs() < 1e-12
                    && (gp.y - p[1]).abs() < 1e-12
                    && (gp.z - p[2]).abs() < 1e-12,
                "{what}[{i}]: p"
            );
        }
    };
    for arm in ["left", "right"] {
        let want = &expected["arms"][arm];
        check_pose_track(&demo.arms[arm].ee, &want["ee"], &format!("{arm} ee"));
        let g = &demo.arms[arm].gripper;
        let wg = want["gripper"].as_array().expect("gripper");
        assert_eq!(g.v.len(), wg.len());
        for (i, w) in wg.iter().enumerate() {
            assert!((g.t[i] - w["t"].as_f64().expect("t")).abs() < 1e-9);
            assert!(
                (g.v[i] - w["v"].as_f64().expect("v")).abs() < 1e-12,
                "{arm} gripper[{i}]"
            );
        }
    }
    for name in ["cup", "bowl"] {
        check_pose_track(&demo.frames[name], &expected["frames"][name], name);
    }
    assert_eq!(demo.frames.len(), 2, "the distractor frame is not imported");
}
