//! Live recording over DDS on loopback (feature `ros2`): an in-process ros2-client publisher
//! stands in for two franka_ros2 arms, the [`LiveRecorder`] writes the episode, and the file
//! read back must hold every message with its exact values.
#![cfg(feature = "ros2")]

use std::time::{Duration, Instant};

use dynamac_recorder::live::{DdsOptions, LiveConfig, LiveRecorder, Payload, TopicPublisher};
use dynamac_recorder::msg::{Header, JointState, MsgType, PoseStamped, Quat, RosPose, Vector3};
use dynamac_recorder::{
    DatasetConfig, DatasetDir, EpisodeMeta, RecorderError, TopicMap, read_episode,
};

/// Polls `f` every 20 ms until it holds or `timeout` passes.
fn wait_until(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < timeout {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    f()
}

fn arm_pose(arm: usize, i: usize) -> RosPose {
    let k = i as f64 * 1e-3;
    let (half, ax) = (0.5 * (0.3 + 0.4 * (k + arm as f64).sin()), [0.6, 0.0, 0.8]);
    let s = half.sin();
    RosPose {
        position: Vector3 {
            x: 0.4 + 0.1 * (2.0 * k).sin() + arm as f64 * 1e-7,
            y: -0.2 + 0.3 * arm as f64 + 1e-9 * i as f64,
            z: 0.3 + 0.05 * k.cos(),
        },
        orientation: Quat {
            w: half.cos(),
            x: ax[0] * s,
            y: ax[1] * s,
            z: ax[2] * s,
        },
    }
}

fn publisher_topics(topics: &TopicMap) -> Vec<(String, MsgType, bool)> {
    let objects: Vec<String> = topics
        .objects
        .values()
        .map(|o| o.topic().to_string())
        .collect();
    topics
        .channels()
        .into_iter()
        .map(|(t, ty)| {
            let fast = !objects.contains(&t);
            (t, ty, fast)
        })
        .collect()
}

fn setup(domain: u16, dir: &std::path::Path) -> (TopicMap, LiveRecorder, TopicPublisher) {
    let topics = TopicMap::from_preset("franka-bimanual", &[], &["cup"]).expect("preset");
    let ds = DatasetDir::create(dir, &DatasetConfig::new("live", 20.0, topics.clone()))
        .expect("dataset");
    let dds = DdsOptions {
        domain_id: domain,
        loopback_only: true,
    };
    let rec = LiveRecorder::start(
        ds,
        LiveConfig {
            dds: dds.clone(),
            ..LiveConfig::default()
        },
    )
    .expect("recorder");
    let pubs =
        TopicPublisher::new(&dds, "test_robot", &publisher_topics(&topics)).expect("publisher");
    (topics, rec, pubs)
}

fn gripper(stamp: i64, width: f64) -> Payload {
    Payload::Joints(JointState {
        header: Header::new(stamp, ""),
        name: vec!["fr3_finger_joint1".into(), "fr3_finger_joint2".into()],
        position: vec![width / 2.0, width / 2.0],
        velocity: vec![],
        effort: vec![],
    })
}

fn pose(stamp: i64, p: RosPose) -> Payload {
    Payload::Pose(PoseStamped {
        header: Header::new(stamp, "world"),
        pose: p,
    })
}

/// Publishes one message on every topic (old stamps) until the recorder has heard them all.
fn discover(topics: &TopicMap, rec: &LiveRecorder, pubs: &TopicPublisher) {
    let heard_all = wait_until(Duration::from_secs(20), || {
        for (t, ty) in topics.channels() {
            let m = match ty {
                MsgType::PoseStamped => pose(1, arm_pose(0, 0)),
                _ => gripper(1, 0.08),
            };
            pubs.publish(&t, m).expect("publish");
        }
        std::thread::sleep(Duration::from_millis(30));
        rec.health().topics.iter().all(|t| t.received > 0)
    });
    assert!(
        heard_all,
        "discovery on loopback failed: {:?}",
        rec.health()
    );
    // Let the warm-up samples drain before the episode starts.
    std::thread::sleep(Duration::from_millis(300));
}

#[test]
fn two_arms_at_1khz_for_3s_arrive_complete_and_exact() {
    let dir = tempfile::tempdir().expect("tmp");
    let (topics, mut rec, pubs) = setup(61, dir.path());
    discover(&topics, &rec, &pubs);

    rec.start_episode(&EpisodeMeta::new("live", &topics))
        .expect("start");
    let base: i64 = 1_700_000_000_000_000_000;
    let n = 3000usize;
    let t0 = Instant::now();
    let arms = ["left", "right"];
    for i in 0..n {
        let due = t0 + Duration::from_micros(1000 * i as u64);
        if let Some(d) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        let stamp = base + 1_000_000 * i as i64;
        for (a, arm) in arms.iter().enumerate() {
            pubs.publish(&topics.arms[*arm].ee_pose, pose(stamp, arm_pose(a, i)))
                .expect("publish pose");
        }
        if i % 10 == 0 {
            for arm in arms {
                pubs.publish(
                    topics.arms[arm].gripper.as_deref().expect("gripper"),
                    gripper(stamp, 0.08 - 1e-5 * i as f64),
                )
                .expect("publish gripper");
            }
            pubs.publish(
                topics.objects["cup"].topic(),
                pose(stamp, arm_pose(1, n - i)),
            )
            .expect("publish cup");
        }
    }
    let publish_s = t0.elapsed().as_secs_f64();
    let complete = wait_until(Duration::from_secs(10), || {
        let h = rec.health();
        arms.iter().all(|arm| {
            h.topics
                .iter()
                .find(|t| t.topic == topics.arms[*arm].ee_pose)
                .is_some_and(|t| t.episode_messages >= n as u64)
        })
    });
    let saved = rec.stop_and_save().expect("save");
    let h = &saved.health;
    eprintln!(
        "published {n} × 2 poses in {publish_s:.2} s; {}",
        h.status_line()
    );
    assert!(complete, "messages lost: {h:?}");
    assert_eq!(h.episode_drops(), 0, "queue drops: {h:?}");

    let ep = read_episode(&saved.path).expect("read back");
    assert!(ep.report.complete);
    assert_eq!(saved.entry.messages as usize, ep.report.messages_total);
    for (a, arm) in arms.iter().enumerate() {
        let track = &ep.demo.arms[*arm].ee;
        assert_eq!(track.poses.len(), n, "arm {arm}: messages lost");
        for (i, (t, p)) in track.t.iter().zip(&track.poses).enumerate() {
            let want = arm_pose(a, i);
            assert!(
                (t - i as f64 * 1e-3).abs() < 1e-12,
                "arm {arm} sample {i}: t = {t}"
            );
            let v = p.translation.vector;
            for (got, w) in [
                (v.x, want.position.x),
                (v.y, want.position.y),
                (v.z, want.position.z),
            ] {
                assert!(
                    (got - w).abs() <= 1e-12,
                    "arm {arm} sample {i}: {got} vs {w}"
                );
            }
            let q = p.rotation.quaternion();
            let o = want.orientation;
            let sign = if q.w * o.w + q.i * o.x + q.j * o.y + q.k * o.z < 0.0 {
                -1.0
            } else {
                1.0
            };
            for (got, w) in [(q.w, o.w), (q.i, o.x), (q.j, o.y), (q.k, o.z)] {
                assert!(
                    (sign * got - w).abs() <= 1e-12,
                    "arm {arm} sample {i}: quaternion"
                );
            }
        }
        assert_eq!(ep.demo.arms[*arm].gripper.v.len(), n / 10);
    }
    assert_eq!(ep.demo.frames["cup"].poses.len(), n / 10);
    assert_eq!(rec.dataset().episodes().len(), 1);
    rec.close();
}

#[test]
fn silent_topics_are_named_and_discard_rerecord_move_files_aside() {
    let dir = tempfile::tempdir().expect("tmp");
    let (topics, mut rec, pubs) = setup(62, dir.path());
    discover(&topics, &rec, &pubs);
    let meta = EpisodeMeta::new("live", &topics);

    // An episode in which only the left arm speaks: refused, file moved to discarded/.
    rec.start_episode(&meta).expect("start");
    let base: i64 = 1_000_000_000_000;
    for i in 0..50 {
        pubs.publish(
            &topics.arms["left"].ee_pose,
            pose(base + i * 1_000_000, arm_pose(0, i as usize)),
        )
        .expect("publish");
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(200));
    match rec.stop_and_save() {
        Err(RecorderError::SilentTopics {
            path,
            topics: silent,
        }) => {
            assert!(
                path.starts_with(dir.path().join("discarded")),
                "{}",
                path.display()
            );
            assert!(silent.contains(&topics.arms["right"].ee_pose), "{silent:?}");
            assert!(
                silent.contains(&topics.objects["cup"].topic().to_string()),
                "{silent:?}"
            );
            assert!(
                !silent
                    .iter()
                    .any(|s| s.ends_with("/joint_states") && !s.contains("gripper")),
                "joint states are optional: {silent:?}"
            );
        }
        other => panic!("expected SilentTopics, got {other:?}"),
    }
    assert!(rec.dataset().episodes().is_empty());

    // A full episode, saved, then discarded and re-recorded.
    let record_all = |rec: &mut LiveRecorder, base: i64| {
        for i in 0..100i64 {
            let stamp = base + i * 1_000_000;
            for (t, ty) in topics.channels() {
                let m = match ty {
                    MsgType::PoseStamped => pose(stamp, arm_pose(0, i as usize)),
                    _ => gripper(stamp, 0.05),
                };
                pubs.publish(&t, m).expect("publish");
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(200));
        rec.stop_and_save().expect("save")
    };
    rec.start_episode(&meta).expect("start");
    let first = record_all(&mut rec, base + 10_000_000_000);
    assert_eq!(rec.dataset().episodes().len(), 1);
    rec.rerecord_last(&meta).expect("rerecord");
    assert!(rec.dataset().episodes().is_empty());
    assert!(
        dir.path()
            .join("discarded")
            .join(&first.entry.file)
            .exists()
    );
    let second = record_all(&mut rec, base + 20_000_000_000);
    assert_ne!(first.entry.file, second.entry.file);
    assert_eq!(rec.dataset().episodes().len(), 1);

    // Discard while recording: nothing is added.
    rec.start_episode(&meta).expect("start");
    let name = rec.discard().expect("discard").expect("a file");
    assert!(dir.path().join("discarded").join(&name).exists());
    assert_eq!(rec.dataset().episodes().len(), 1);
    assert!(matches!(rec.stop_and_save(), Err(RecorderError::Live(_))));
    rec.close();
}

/// The twin's case: poses in each arm's base frame (bases apart and turned ±20°, placed by
/// `/tf_static`), a start marker handled only after the whole demonstration arrived (it came
/// while the recorder was busy), and an end marker. The episode holds exactly the messages
/// stamped from the start marker to the end marker, read back as world poses.
#[test]
fn a_late_start_marker_cuts_by_stamps_from_the_preroll_and_bases_come_from_tf_static() {
    use dynamac_core::Pose;
    use dynamac_recorder::live::dds;
    use dynamac_recorder::msg::{StringMsg, TfMessage, TransformStamped};
    use dynamac_recorder::{EPISODE_TOPIC, EpisodeMarker, MarkerEvent};
    use nalgebra::{Translation3, UnitQuaternion};
    let dir = tempfile::tempdir().expect("tmp");
    let (topics, mut rec, pubs) = setup(63, dir.path());
    let dds_opts = DdsOptions {
        domain_id: 63,
        loopback_only: true,
    };
    let extra = TopicPublisher::with_qos(
        &dds_opts,
        "test_lab",
        &[
            (
                "/tf_static".to_string(),
                MsgType::TfMessage,
                dds::latched_publisher_qos(),
            ),
            (
                EPISODE_TOPIC.to_string(),
                MsgType::String,
                dds::reliable_publisher_qos(),
            ),
        ],
    )
    .expect("lab publisher");
    let base = |y: f64, yaw: f64| {
        Pose::from_parts(
            Translation3::new(0.0, y, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw.to_radians()),
        )
    };
    let bases = [("left", base(0.45, -20.0)), ("right", base(-0.45, 20.0))];
    extra
        .publish(
            "/tf_static",
            Payload::Tf(TfMessage {
                transforms: bases
                    .iter()
                    .map(|(arm, b)| TransformStamped {
                        header: Header::new(0, "world"),
                        child_frame_id: format!("{arm}_fr3_link0"),
                        transform: RosPose::from_pose(b),
                    })
                    .collect(),
            }),
        )
        .expect("tf_static");
    discover(&topics, &rec, &pubs);
    // The warm-up poses were in the world frame; from now on in the base frames.
    let t0: i64 = 1_800_000_000_000_000_000;
    let ms = 1_000_000i64;
    let (start, end) = (t0 + 300 * ms, t0 + 800 * ms);
    let marker = |event, stamp_ns| {
        Payload::Text(StringMsg {
            data: EpisodeMarker {
                event,
                episode: 7,
                stamp_ns,
            }
            .to_json(),
        })
    };
    let n = 200usize; // 1 s at 200 Hz
    for i in 0..n {
        let stamp = t0 + 5 * ms * i as i64;
        if stamp == start {
            extra
                .publish(EPISODE_TOPIC, marker(MarkerEvent::Start, start))
                .expect("start");
        }
        for (a, (arm, _)) in bases.iter().enumerate() {
            let t = &topics.arms[*arm];
            let m = Payload::Pose(PoseStamped {
                header: Header::new(stamp, &format!("{arm}_fr3_link0")),
                pose: arm_pose(a, i),
            });
            pubs.publish(&t.ee_pose, m).expect("pose");
            pubs.publish(t.gripper.as_deref().expect("gripper"), gripper(stamp, 0.08))
                .expect("gripper");
        }
        pubs.publish(topics.objects["cup"].topic(), pose(stamp, arm_pose(1, i)))
            .expect("cup");
        if stamp == end {
            extra
                .publish(EPISODE_TOPIC, marker(MarkerEvent::End, end))
                .expect("end");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let mut markers = Vec::new();
    assert!(
        wait_until(Duration::from_secs(5), || {
            markers.extend(rec.take_markers());
            markers.len() >= 2 && rec.required_reached(t0 + 5 * ms * (n as i64 - 1))
        }),
        "markers: {markers:?}"
    );
    assert_eq!(markers[0].event, MarkerEvent::Start);
    assert_eq!(markers[1].event, MarkerEvent::End);
    assert!(
        rec.calibration_problems().is_empty(),
        "{:?}",
        rec.calibration_problems()
    );
    // Only now, with the whole demonstration long received, the start is acted on.
    rec.start_episode_at(&EpisodeMeta::new("live", &topics), markers[0].stamp_ns)
        .expect("start from the pre-roll");
    rec.end_at(markers[1].stamp_ns).expect("end");
    let saved = rec.stop_and_save().expect("save");
    let ep = read_episode(&saved.path).expect("read back");
    let rel = |stamp: i64| (stamp - t0) as f64 * 1e-9;
    for (a, (arm, b)) in bases.iter().enumerate() {
        let track = &ep.demo.arms[*arm].ee;
        assert_eq!(track.poses.len(), 101, "arm {arm}: 0.3 s … 0.8 s at 200 Hz");
        let first = ep.time_origin_ns + (track.t[0] * 1e9).round() as i64;
        assert!(
            (rel(first) - 0.3).abs() < 1e-6,
            "arm {arm} starts at {}",
            rel(first)
        );
        // World pose = base · the base-frame pose on the wire.
        let want = b * arm_pose(a, 60).to_pose_unchecked();
        let got = track.poses[0];
        assert!(
            (got.translation.vector - want.translation.vector).norm() < 1e-9,
            "arm {arm}: {got:?} vs {want:?}"
        );
        assert!(ep.topics.bases.contains_key(*arm), "{:?}", ep.topics.bases);
    }
}
