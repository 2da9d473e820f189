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
            a.gripper.clone().expect("gripper"),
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

/// Our schema texts are exactly what `rosbags` generates from its bundled Humble message
/// definitions (the texts are hand-assembled in `msg::defs`; this keeps them honest), and
/// our RIHS01 hashes are the ones it computes.
#[test]
fn schema_texts_and_hashes_match_rosbags() {
    use dynamac_recorder::msg::MsgType;
    let Some(py) = python() else { return };
    let code = r#"
import json, sys
from rosbags.typesys import Stores, get_typestore
ts = get_typestore(Stores.ROS2_HUMBLE)
out = {t: [ts.generate_msgdef(t, ros_version=2)[0], ts.hash_rihs01(t)] for t in sys.argv[1:]}
print(json.dumps(out))
"#;
    let types = [
        MsgType::PoseStamped,
        MsgType::JointState,
        MsgType::TfMessage,
        MsgType::Image,
        MsgType::CompressedImage,
        MsgType::Clock,
    ];
    let out = Command::new(&py)
        .arg("-c")
        .arg(code)
        .args(types.iter().map(|t| t.name()))
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    for t in types {
        assert_eq!(
            v[t.name()][0].as_str(),
            Some(t.definition()),
            "{}: schema text",
            t.name()
        );
        assert_eq!(
            v[t.name()][1].as_str(),
            Some(t.type_hash()),
            "{}: type hash",
            t.name()
        );
    }
}

fn sha256_hex(py: &Path, data: &[u8], dir: &Path, name: &str) -> String {
    let f = dir.join(name);
    std::fs::write(&f, data).expect("write bytes");
    let out = Command::new(py)
        .args([
            "-c",
            "import hashlib,sys;print(hashlib.sha256(open(sys.argv[1],'rb').read()).hexdigest())",
        ])
        .arg(&f)
        .output()
        .expect("python sha256");
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// Camera topics (raw and compressed) in an episode decode in Foxglove's and rosbags'
/// readers byte for byte, and our reader builds the demonstration without touching them.
#[test]
fn third_party_readers_decode_our_images() {
    use dynamac_recorder::msg::{CompressedImage, Header, Image};
    use dynamac_recorder::{CameraKind, CameraTopic, EpisodeWriter, read_episode};
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().expect("tmp");
    let mut topics = TopicMap::from_preset("franka-single", &[], &[]).expect("preset");
    topics.cameras.insert(
        "scene".into(),
        CameraTopic {
            topic: "/scene/image_raw".into(),
            kind: CameraKind::Raw,
        },
    );
    topics.cameras.insert(
        "wrist".into(),
        CameraTopic {
            topic: "/wrist/image_raw/compressed".into(),
            kind: CameraKind::Compressed,
        },
    );
    let mut meta = common::meta(&topics);
    meta.time_origin_ns = Some(meta.start_wall_time_ns);
    let path = dir.path().join("0000.mcap");
    let mut w = EpisodeWriter::create(&path, &meta, &topics).expect("create");
    let a = &topics.arms["arm"];
    let origin = meta.start_wall_time_ns;
    let (mut ee, mut g, mut raw, mut comp) = (vec![], vec![], vec![], vec![]);
    for i in 0..60i64 {
        let stamp = origin + i * 10_000_000;
        let p = dynamac_core::Pose::translation(0.4, 0.01 * i as f64, 0.3);
        w.write_pose(&a.ee_pose, stamp as u64, stamp, &p)
            .expect("pose");
        ee.push(pose_json(stamp, &p));
        w.write_joint_state(
            a.gripper.as_deref().expect("gripper"),
            stamp as u64,
            stamp,
            &a.gripper_joints,
            &[0.02, 0.02],
        )
        .expect("gripper");
        g.push(json!({"stamp_ns": stamp, "name": a.gripper_joints, "position": [0.02, 0.02]}));
        if i % 6 == 0 {
            // 640×480 rgb8 with content that varies per frame and per pixel.
            let (wd, ht) = (640u32, 480u32);
            let data: Vec<u8> = (0..(wd * ht * 3) as usize)
                .map(|k| ((k * 7 + (k / 1920) * 3) as i64 + i * 11) as u8)
                .collect();
            let img = Image {
                header: Header::new(stamp, "scene_optical"),
                height: ht,
                width: wd,
                encoding: "rgb8".into(),
                is_bigendian: 0,
                step: wd * 3,
                data,
            };
            let sha = sha256_hex(&py, &img.data, dir.path(), "raw.bin");
            w.write_message("/scene/image_raw", stamp as u64, stamp as u64, &img)
                .expect("image");
            raw.push(
                json!({"stamp_ns": stamp, "frame": "scene_optical", "height": ht, "width": wd,
                "encoding": "rgb8", "is_bigendian": 0, "step": wd * 3, "sha256": sha}),
            );
            let c = CompressedImage {
                header: Header::new(stamp, "wrist_optical"),
                format: "jpeg".into(),
                data: (0..5000 + i as usize).map(|k| (k % 251) as u8).collect(),
            };
            let sha = sha256_hex(&py, &c.data, dir.path(), "c.bin");
            w.write_message(
                "/wrist/image_raw/compressed",
                stamp as u64,
                stamp as u64,
                &c,
            )
            .expect("compressed");
            comp.push(json!({"stamp_ns": stamp, "frame": "wrist_optical", "format": "jpeg", "sha256": sha}));
        }
    }
    w.finish().expect("finish");
    let total = ee.len() + g.len() + raw.len() + comp.len();
    let mut out = serde_json::Map::new();
    for (topic, ty, msgs) in [
        (a.ee_pose.as_str(), "geometry_msgs/msg/PoseStamped", ee),
        (
            a.gripper.as_deref().expect("gripper"),
            "sensor_msgs/msg/JointState",
            g,
        ),
        ("/scene/image_raw", "sensor_msgs/msg/Image", raw),
        (
            "/wrist/image_raw/compressed",
            "sensor_msgs/msg/CompressedImage",
            comp,
        ),
    ] {
        out.insert(
            topic.to_string(),
            json!({"type": ty, "count": msgs.len(), "messages": msgs}),
        );
    }
    let expected = json!({"task": meta.task, "arms": ["arm"], "total": total, "topics": out});
    let exp_path = dir.path().join("expected.json");
    std::fs::write(&exp_path, serde_json::to_string(&expected).expect("json")).expect("write json");
    let stdout = run(&py, &[&script("check_written.py"), &path, &exp_path]);
    assert!(stdout.contains("all interop checks passed"));

    let ep = read_episode(&path).expect("read");
    assert_eq!(ep.demo.arms["arm"].ee.poses.len(), 60);
    assert_eq!(ep.report.messages_total, total);
    assert!(ep.report.ignored_topics.is_empty());
    assert_eq!(ep.topics.camera_names(), vec!["scene", "wrist"]);
}
