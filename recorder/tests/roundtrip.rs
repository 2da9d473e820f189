//! Writer → reader round trips and the rosbag2 layout of what we write.

mod common;

use std::collections::BTreeMap;

use dynamac_recorder::writer::{CHUNK_INTERVAL_NS, partial_path};
use dynamac_recorder::{EpisodeWriter, read_episode, write_demonstration};

#[test]
fn demonstration_round_trips_exactly() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let demo = common::demo(2.0, 1000.0);
    let path = dir.path().join("0000.mcap");
    let out = write_demonstration(&path, &demo, &topics, &common::meta(&topics)).expect("write");
    assert_eq!(out, path);
    assert!(path.exists());
    assert!(
        !partial_path(&path).exists(),
        "partial file must be renamed"
    );
    let ep = read_episode(&path).expect("read");
    common::assert_demo_eq(&demo, &ep.demo);
    assert!(ep.report.complete);
    assert!(ep.report.warnings.is_empty(), "{:?}", ep.report.warnings);
    let meta = ep.meta.expect("metadata");
    assert_eq!(meta.task, "pour");
    assert_eq!(meta.operator, "ada");
    assert_eq!(meta.arms, vec!["left", "right"]);
    assert_eq!(meta.frames, vec!["bowl", "cup"]);
    assert!(meta.stop_wall_time_ns.is_some());
    assert_eq!(ep.topics, topics);
}

#[test]
fn file_has_the_rosbag2_layout() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let demo = common::demo(3.0, 1000.0);
    let path = dir.path().join("0000.mcap");
    write_demonstration(&path, &demo, &topics, &common::meta(&topics)).expect("write");
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has summary");

    // Schemas: ros2msg with full definition text.
    let mut names: Vec<_> = summary.schemas.values().map(|s| s.name.clone()).collect();
    names.sort();
    assert_eq!(
        names,
        vec![
            "geometry_msgs/msg/PoseStamped",
            "sensor_msgs/msg/JointState",
            "tf2_msgs/msg/TFMessage"
        ]
    );
    for s in summary.schemas.values() {
        assert_eq!(s.encoding, "ros2msg");
        let text = std::str::from_utf8(&s.data).expect("utf8");
        assert!(text.contains("MSG: std_msgs/Header"));
    }
    // Channels: cdr with offered QoS.
    for c in summary.channels.values() {
        assert_eq!(c.message_encoding, "cdr");
        let qos = &c.metadata["offered_qos_profiles"];
        assert!(
            qos.starts_with("- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n"),
            "{qos}"
        );
    }
    // Chunks: zstd, each spanning at most the chunk interval of log time.
    assert!(
        summary.chunk_indexes.len() >= 12,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    for ci in &summary.chunk_indexes {
        assert_eq!(ci.compression, "zstd");
        assert!(ci.message_end_time - ci.message_start_time < CHUNK_INTERVAL_NS);
    }
    // Metadata records: ours (twice: at start and at finish) and rosbag2's.
    let mut md: BTreeMap<String, usize> = BTreeMap::new();
    for mi in &summary.metadata_indexes {
        *md.entry(mi.name.clone()).or_insert(0) += 1;
        let m = mcap::read::metadata(&bytes, mi).expect("metadata");
        if m.name == "rosbag2" {
            let y = &m.metadata["serialized_metadata"];
            assert!(
                y.starts_with("version: 8\nstorage_identifier: mcap\n"),
                "{y}"
            );
            assert!(y.contains("name: \"/left/franka_robot_state_broadcaster/current_pose\""));
            assert!(y.contains("relative_file_paths:\n  - \"0000.mcap\""));
        }
    }
    assert_eq!(md["dynamac_episode"], 2);
    assert_eq!(md["rosbag2"], 1);
    // Header.
    let header = mcap::read::LinearReader::new(&bytes)
        .expect("reader")
        .next()
        .expect("first")
        .expect("record");
    match header {
        mcap::records::Record::Header(h) => assert_eq!(h.profile, "ros2"),
        other => panic!("first record is {other:?}"),
    }
    // publish_time = header stamp, log_time = receive time (equal for written demos).
    for m in mcap::MessageStream::new(&bytes).expect("stream").take(100) {
        let m = m.expect("message");
        assert_eq!(m.publish_time, m.log_time);
    }
}

#[test]
fn live_writer_refuses_unknown_topics_and_wrong_types() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let path = dir.path().join("0001.mcap");
    let mut w = EpisodeWriter::create(&path, &common::meta(&topics), &topics).expect("create");
    assert!(partial_path(&path).exists());
    let p = dynamac_core::Pose::identity();
    let e = w.write_pose("/nope", 1, 1, &p).expect_err("unknown topic");
    assert!(
        e.to_string().contains("/nope") && e.to_string().contains("0001.mcap.partial"),
        "{e}"
    );
    let e = w
        .write_pose("/left/franka_gripper/joint_states", 1, 1, &p)
        .expect_err("wrong type");
    assert!(e.to_string().contains("sensor_msgs/msg/JointState"), "{e}");
    // Creating the same episode twice is refused.
    assert!(EpisodeWriter::create(&path, &common::meta(&topics), &topics).is_err());
    w.write_pose(
        "/left/franka_robot_state_broadcaster/current_pose",
        5,
        3,
        &p,
    )
    .expect("ok");
    let out = w.finish().expect("finish");
    assert_eq!(out, path);
}

#[test]
fn write_throughput_and_size_are_reasonable() {
    let dir = tempfile::tempdir().expect("tmp");
    let topics = common::topic_map();
    let demo = common::demo(30.0, 1000.0);
    let path = dir.path().join("0000.mcap");
    let t0 = std::time::Instant::now();
    write_demonstration(&path, &demo, &topics, &common::meta(&topics)).expect("write");
    let write_s = t0.elapsed().as_secs_f64();
    let size = std::fs::metadata(&path).expect("stat").len();
    let t1 = std::time::Instant::now();
    let ep = read_episode(&path).expect("read");
    let read_s = t1.elapsed().as_secs_f64();
    let msgs = ep.report.messages_total;
    // 30 s bimanual at 1 kHz + grippers at 100 Hz + 2 objects at 100 Hz.
    assert_eq!(msgs, 2 * 30001 + 2 * 3000 + 2 * 3001);
    eprintln!(
        "30 s episode: {msgs} messages, {size} bytes ({:.1} B/msg), write {write_s:.3} s, read {read_s:.3} s",
        size as f64 / msgs as f64
    );
    assert!(size < 8_000_000, "{size} bytes");
}

/// With the bases apart and turned ±20° (as the twin mounts them), the episode holds each
/// arm's poses in its base frame, as franka_ros2 publishes them, and reads back as world
/// poses; the topic map without bases (every file written before them) still reads as is.
#[test]
fn base_frame_poses_read_back_as_world_poses() {
    use dynamac_recorder::BasePose;
    use nalgebra::{Translation3, UnitQuaternion};
    let dir = tempfile::tempdir().expect("tmp");
    let mut topics = common::topic_map();
    let base = |y: f64, yaw_deg: f64| {
        dynamac_core::Pose::from_parts(
            Translation3::new(-0.1, y, 0.02),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians()),
        )
    };
    let (left, right) = (base(0.45, -20.0), base(-0.45, 20.0));
    topics
        .bases
        .insert("left".into(), BasePose::from_pose(&left));
    topics
        .bases
        .insert("right".into(), BasePose::from_pose(&right));
    let demo = common::demo(1.0, 200.0);
    let path = dir.path().join("0000.mcap");
    write_demonstration(&path, &demo, &topics, &common::meta(&topics)).expect("write");
    let ep = read_episode(&path).expect("read");
    assert_eq!(ep.topics.bases, topics.bases, "the episode keeps its bases");
    common::assert_demo_eq(&demo, &ep.demo);
    // On the wire: base-frame poses, not world poses.
    let mut raw = topics.clone();
    raw.bases.clear();
    let as_recorded = dynamac_recorder::read_episode_with(&path, &raw).expect("raw read");
    let (w, b) = (
        &demo.arms["left"].ee.poses[0],
        &as_recorded.demo.arms["left"].ee.poses[0],
    );
    let want = left.inverse() * w;
    assert!((b.translation.vector - want.translation.vector).norm() < 1e-9);
    assert!((b.translation.vector - w.translation.vector).norm() > 0.1);
}
