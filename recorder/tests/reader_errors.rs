//! The reader's errors name file, topic and problem; damaged files are recovered.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use dynamac_recorder::msg::{Header, MsgType, PoseStamped, RosMessage, RosPose};
use dynamac_recorder::{
    EpisodeWriter, RecorderError, read_episode, read_episode_with, write_demonstration,
};

#[test]
fn not_an_mcap() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("0000.mcap");
    std::fs::write(&p, b"hello, this is not a bag").expect("write");
    let e = read_episode(&p).expect_err("not mcap");
    assert!(matches!(e, RecorderError::NotMcap { .. }));
    assert!(
        e.to_string().contains("0000.mcap") && e.to_string().contains("not an MCAP"),
        "{e}"
    );
}

#[test]
fn missing_required_topic_is_named() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let p = dir.path().join("0000.mcap");
    let mut w = EpisodeWriter::create(&p, &common::meta(&topics), &topics).expect("create");
    let pose = dynamac_core::Pose::identity();
    w.write_pose(&topics.arms["left"].ee_pose, 10, 10, &pose)
        .expect("pose");
    w.finish().expect("finish");
    let e = read_episode(&p).expect_err("missing");
    let s = e.to_string();
    assert!(
        s.contains("0000.mcap")
            && s.contains("arm left gripper")
            && s.contains("/left/franka_gripper/joint_states")
            && s.contains("no message"),
        "{s}"
    );
}

/// Writes a raw MCAP with one PoseStamped channel holding `payloads`.
fn raw_bag(path: &Path, topic: &str, schema: &str, payloads: &[Vec<u8>]) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(f)
        .expect("writer");
    let sid = w
        .add_schema(
            schema,
            "ros2msg",
            MsgType::PoseStamped.definition().as_bytes(),
        )
        .expect("schema");
    let cid = w
        .add_channel(sid, topic, "cdr", &BTreeMap::new())
        .expect("channel");
    for (i, p) in payloads.iter().enumerate() {
        let t = 1_000_000 * (i as u64 + 1);
        let h = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h, p).expect("msg");
    }
    w.finish().expect("finish");
}

fn single_arm_map(ee: &str) -> dynamac_recorder::TopicMap {
    let text =
        format!("[arms.arm]\nee_pose = \"{ee}\"\ngripper = \"/g\"\ngripper_joints = [\"f\"]\n");
    dynamac_recorder::TopicMap::from_toml_str(&text, Path::new("map.toml")).expect("map")
}

fn pose_msg(stamp: i64, q: [f64; 4]) -> Vec<u8> {
    let mut m = PoseStamped {
        header: Header::new(stamp, "world"),
        pose: RosPose::default(),
    };
    m.pose.orientation = dynamac_recorder::msg::Quat {
        w: q[0],
        x: q[1],
        y: q[2],
        z: q[3],
    };
    m.to_cdr()
}

#[test]
fn malformed_cdr_names_topic_and_offset() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("bad.mcap");
    let good = pose_msg(5, [1.0, 0.0, 0.0, 0.0]);
    raw_bag(
        &p,
        "/ee",
        "geometry_msgs/msg/PoseStamped",
        &[good.clone(), good[..30].to_vec()],
    );
    let e = read_episode_with(&p, &single_arm_map("/ee")).expect_err("cdr");
    let s = e.to_string();
    assert!(matches!(e, RecorderError::Cdr { index: 1, .. }), "{s}");
    assert!(
        s.contains("bad.mcap") && s.contains("topic /ee") && s.contains("malformed CDR at byte"),
        "{s}"
    );
}

#[test]
fn wrong_type_is_named() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("t.mcap");
    raw_bag(
        &p,
        "/ee",
        "geometry_msgs/msg/PointStamped",
        &[pose_msg(1, [1.0, 0.0, 0.0, 0.0])],
    );
    let e = read_episode_with(&p, &single_arm_map("/ee")).expect_err("type");
    assert!(
        e.to_string()
            .contains("geometry_msgs/msg/PointStamped, expected geometry_msgs/msg/PoseStamped"),
        "{e}"
    );
}

fn bag_with_gripper(path: &Path, poses: &[Vec<u8>]) {
    // ee on /ee plus a gripper on /g, written by our writer's generic API.
    let map = single_arm_map("/ee");
    let mut meta = dynamac_recorder::EpisodeMeta::new("t", &map);
    meta.time_origin_ns = Some(0);
    let mut w = EpisodeWriter::create(path, &meta, &map).expect("create");
    for (i, p) in poses.iter().enumerate() {
        let m = PoseStamped::from_cdr(p).expect("decode");
        w.write_message("/ee", 1000 + i as u64, m.header.stamp.as_nanos() as u64, &m)
            .expect("write");
    }
    w.write_joint_state("/g", 1000, 1, &["f".to_string()], &[0.02])
        .expect("js");
    w.finish().expect("finish");
}

#[test]
fn nan_and_non_unit_quaternions_are_refused() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("0000.mcap");
    bag_with_gripper(
        &p,
        &[
            pose_msg(1, [1.0, 0.0, 0.0, 0.0]),
            pose_msg(2, [f64::NAN, 0.0, 0.0, 0.0]),
        ],
    );
    let e = read_episode(&p).expect_err("nan");
    assert!(
        e.to_string().contains("topic /ee") && e.to_string().contains("not finite"),
        "{e}"
    );
    let p = dir.path().join("0001.mcap");
    bag_with_gripper(
        &p,
        &[
            pose_msg(1, [1.0, 0.0, 0.0, 0.0]),
            pose_msg(2, [0.9, 0.0, 0.0, 0.0]),
        ],
    );
    let e = read_episode(&p).expect_err("non-unit");
    assert!(
        e.to_string().contains("norm") && e.to_string().contains("message 1"),
        "{e}"
    );
}

#[test]
fn out_of_order_stamps_are_dropped_with_a_warning() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("0000.mcap");
    let q = [1.0, 0.0, 0.0, 0.0];
    bag_with_gripper(
        &p,
        &[
            pose_msg(10, q),
            pose_msg(20, q),
            pose_msg(15, q),
            pose_msg(20, q),
            pose_msg(30, q),
        ],
    );
    let ep = read_episode(&p).expect("read");
    assert_eq!(ep.demo.arms["arm"].ee.t.len(), 3);
    assert_eq!(ep.report.dropped_out_of_order["/ee"], 2);
    assert_eq!(ep.report.warnings.len(), 1, "{:?}", ep.report.warnings);
}

#[test]
fn extra_topics_are_ignored_and_reported() {
    let dir = tempfile::tempdir().expect("tmp");
    let mut topics = common::topic_map();
    let demo = common::demo(0.5, 100.0);
    let p = dir.path().join("0000.mcap");
    write_demonstration(&p, &demo, &topics, &common::meta(&topics)).expect("write");
    topics.objects.remove("cup");
    let ep = read_episode_with(&p, &topics).expect("read");
    assert_eq!(ep.report.ignored_topics, vec!["/objects/cup/pose"]);
    assert!(!ep.demo.frames.contains_key("cup"));
}

#[test]
fn zero_stamps_fall_back_to_log_time() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("0000.mcap");
    let q = [1.0, 0.0, 0.0, 0.0];
    // Log times are 1000, 1001, 1002 ns; stamps 0 (unset), 0, 5000.
    bag_with_gripper(&p, &[pose_msg(0, q), pose_msg(0, q), pose_msg(5000, q)]);
    let ep = read_episode(&p).expect("read");
    let t = &ep.demo.arms["arm"].ee.t;
    for (got, want) in t.iter().zip([1000e-9, 1001e-9, 5000e-9]) {
        assert!((got - want).abs() < 1e-15, "{t:?}");
    }
    assert!(
        ep.report
            .warnings
            .iter()
            .any(|w| w.contains("2 messages had a zero header stamp")),
        "{:?}",
        ep.report.warnings
    );
}

#[test]
fn forward_clock_jumps_are_kept_with_a_warning() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("0000.mcap");
    let q = [1.0, 0.0, 0.0, 0.0];
    // 100 Hz for 0.5 s, then the stamps jump 3 s ahead, then 100 Hz again.
    let ms = 1_000_000;
    let stamps: Vec<i64> = (0..50)
        .map(|i| i * 10 * ms)
        .chain((0..50).map(|i| 3_490 * ms + i * 10 * ms))
        .collect();
    bag_with_gripper(
        &p,
        &stamps.iter().map(|s| pose_msg(*s, q)).collect::<Vec<_>>(),
    );
    let ep = read_episode(&p).expect("read");
    assert_eq!(ep.demo.arms["arm"].ee.t.len(), 100, "nothing is dropped");
    let w: Vec<&String> = ep
        .report
        .warnings
        .iter()
        .filter(|w| w.contains("jump forward"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", ep.report.warnings);
    assert!(w[0].contains("/ee") && w[0].contains("3.000 s"), "{}", w[0]);
}

/// A bag whose file order is not log-time order (some rosbag2 writers): `order` lists the
/// message indices in the order they are written; message `i` has log time and stamp `i`.
fn shuffled_bag(path: &Path, order: &[usize]) {
    use dynamac_recorder::msg::JointState;
    let f = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(f)
        .expect("writer");
    let ps = w
        .add_schema(
            MsgType::PoseStamped.name(),
            "ros2msg",
            MsgType::PoseStamped.definition().as_bytes(),
        )
        .expect("schema");
    let js = w
        .add_schema(
            MsgType::JointState.name(),
            "ros2msg",
            MsgType::JointState.definition().as_bytes(),
        )
        .expect("schema");
    let ee = w
        .add_channel(ps, "/ee", "cdr", &BTreeMap::new())
        .expect("channel");
    let g = w
        .add_channel(js, "/g", "cdr", &BTreeMap::new())
        .expect("channel");
    for &i in order {
        let t = 1_000_000_000 + 10_000_000 * i as u64;
        let pose = pose_msg(
            t as i64,
            [(0.1 * i as f64).cos(), 0.0, 0.0, (0.1 * i as f64).sin()],
        );
        let joint = JointState {
            header: Header::new(t as i64, ""),
            name: vec!["f".into()],
            position: vec![0.001 * i as f64],
            ..Default::default()
        }
        .to_cdr();
        for (channel_id, data) in [(ee, pose), (g, joint)] {
            let h = mcap::records::MessageHeader {
                channel_id,
                sequence: i as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&h, &data).expect("msg");
        }
    }
    w.finish().expect("finish");
}

#[test]
fn messages_out_of_log_time_order_in_the_file_are_read_in_log_time_order() {
    let dir = tempfile::tempdir().expect("tmp");
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    let n = 40;
    shuffled_bag(&a, &(0..n).collect::<Vec<_>>());
    // A fixed shuffle: every 7th index first, then the rest backwards.
    let mut order: Vec<usize> = (0..n).step_by(7).collect();
    order.extend((0..n).rev().filter(|i| i % 7 != 0));
    shuffled_bag(&b, &order);
    let map = single_arm_map("/ee");
    let ea = read_episode_with(&a, &map).expect("in order");
    let eb = read_episode_with(&b, &map).expect("shuffled");
    assert_eq!(ea.demo.arms["arm"].ee.t.len(), n);
    assert_eq!(eb.report.dropped_out_of_order.len(), 0, "{:?}", eb.report);
    assert_eq!(ea.demo.arms["arm"].ee.t, eb.demo.arms["arm"].ee.t);
    assert_eq!(ea.demo.arms["arm"].ee.poses, eb.demo.arms["arm"].ee.poses);
    assert_eq!(ea.demo.arms["arm"].gripper.v, eb.demo.arms["arm"].gripper.v);
}
