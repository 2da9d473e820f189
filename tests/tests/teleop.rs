//! Teleoperation over ROS 2 on loopback: scripted keys drive the closed-loop sim robot's arm
//! within the safety limits and record episodes that train (across processes, through the
//! `dynamac` binary); and, in process, releasing the deadman freezes the published target
//! within one period.
#![cfg(feature = "ros2")]
#![allow(clippy::unwrap_used)]

use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use dynamac_core::{Cancel, Control, Pose};
use dynamac_recorder::live::{DdsOptions, Payload, TopicPublisher, TopicSubscriber};
use dynamac_recorder::msg::{Header, MsgType, PoseStamped, RosPose};
use dynamac_recorder::writer::wall_now_ns;
use dynamac_safety::GateCommand;
use dynamac_workflows::teleop::TeleopInput;
use dynamac_workflows::teleop_node::{self, TeleopEvent, TeleopSpec};

struct Reap(Child);
impl Drop for Reap {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Two scripted episodes of the left arm: reach toward the cube, close, lift, open, back.
const SCRIPT: &str = "\
0.5 start
1.0 space
1.2 move 1 -0.3 -0.5 0 0 0 1.5
2.8 close
3.2 move 0 0 1 0 0 0 0.8
4.2 open
4.4 move -1 0.3 0 0 0 0 1.0
5.6 right
6.5 space
6.7 move 1 -0.2 -0.5 0 0 0 1.4
8.2 close
8.6 move 0 0 1 0 0 0 0.8
9.6 open
9.8 move -1 0.2 0 0 0 0 1.0
11.0 right
11.5 quit
";

#[test]
fn scripted_teleop_moves_the_sim_arm_within_the_limits_and_records_episodes_that_train() {
    let bin = dynamac_e2e::dynamac_bin("teleop", "ros2");
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("teleop.txt");
    std::fs::write(&script, SCRIPT).unwrap();
    let ds = dir.path().join("teleop-ds");
    let _sim = Reap(
        Command::new(&bin)
            .args([
                "sim-robot",
                "--closed-loop",
                "--task",
                "handover",
                "--episodes",
                "1",
            ])
            .args(["--time-limit", "600", "--loopback", "--domain-id", "88"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let out = Command::new(&bin)
        .arg("teleop")
        .arg("--script")
        .arg(&script)
        .arg("--record")
        .arg(&ds)
        .args([
            "--task",
            "handover",
            "--arm",
            "left",
            "--loopback",
            "--domain-id",
            "88",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("0000.mcap, 0001.mcap"), "{text}");

    // Within the limits: the left end-effector moved, never faster than 0.25 m/s (over
    // 100 ms windows of the 100 Hz state, with 10 % for the sim arm's tracking).
    for file in ["0000.mcap", "0001.mcap"] {
        let ep = dynamac_recorder::read_episode(&ds.join("episodes").join(file)).unwrap();
        let track = &ep.demo.arms["left"].ee;
        let p: Vec<_> = track.poses.iter().map(|x| x.translation.vector).collect();
        let travel = (0..p.len())
            .map(|i| (p[i] - p[0]).norm())
            .fold(0.0, f64::max);
        assert!(
            travel > 0.1,
            "{file}: the left arm moved only {travel:.3} m"
        );
        let mut top: f64 = 0.0;
        for i in 10..p.len() {
            let dt = track.t[i] - track.t[i - 10];
            if dt > 0.05 {
                top = top.max((p[i] - p[i - 10]).norm() / dt);
            }
        }
        assert!(
            top <= 0.25 * 1.1,
            "{file}: {top:.3} m/s over the 0.25 m/s limit"
        );
        assert!(top > 0.1, "{file}: top speed only {top:.3} m/s");
        let right = &ep.demo.arms["right"].ee.poses;
        let still = right
            .iter()
            .map(|x| (x.translation.vector - right[0].translation.vector).norm())
            .fold(0.0, f64::max);
        assert!(
            still < 1e-6,
            "{file}: the right arm was not driven but moved {still} m"
        );
    }

    // The teleoperated episodes train like kinesthetic ones.
    let train = Command::new(&bin).arg("train").arg(&ds).output().unwrap();
    assert!(
        train.status.success(),
        "training the teleoperated dataset: {}",
        String::from_utf8_lossy(&train.stderr)
    );
    assert!(ds.join("models/handover.dynamac.json").is_file());
}

#[test]
fn releasing_the_deadman_freezes_the_target_within_one_period() {
    let domain = 96u16;
    let dds = DdsOptions {
        domain_id: domain,
        loopback_only: true,
    };
    let preset = dynamac_recorder::Preset::builtin("franka-bimanual").unwrap();
    let topics = preset.topic_map(&[], &[]).unwrap();
    let commands = preset.command_topics(&[]).unwrap();
    let stop = Cancel::new();
    let targets: Arc<Mutex<Vec<(i64, Pose)>>> = Arc::default();
    // A robot whose end-effectors are where their last targets put them.
    let robot = {
        let (stop, targets, dds) = (stop.clone(), targets.clone(), dds.clone());
        let (topics, commands) = (topics.clone(), commands.clone());
        std::thread::spawn(move || {
            let pubs: Vec<_> = topics
                .arms
                .values()
                .map(|t| (t.ee_pose.clone(), MsgType::PoseStamped, true))
                .collect();
            let publisher = TopicPublisher::new(&dds, "test_robot", &pubs).unwrap();
            let subs: Vec<_> = commands
                .values()
                .map(|c| (c.target_pose.clone(), MsgType::PoseStamped))
                .collect();
            let sub = TopicSubscriber::new(&dds, "test_robot_in", &subs).unwrap();
            let mut ee: std::collections::BTreeMap<String, Pose> = topics
                .arms
                .keys()
                .map(|a| {
                    let y = if a == "left" { 0.3 } else { -0.3 };
                    (a.clone(), Pose::translation(0.4, y, 0.35))
                })
                .collect();
            while !stop.is_cancelled() {
                sub.drain(&mut |topic, m| {
                    let Payload::Pose(m) = m else { return };
                    let (p, q) = m.pose.parts();
                    let pose = dynamac_core::pose::from_parts_checked(String::new, p, q).unwrap();
                    if topic == commands["left"].target_pose {
                        targets
                            .lock()
                            .unwrap()
                            .push((m.header.stamp.as_nanos(), pose));
                        ee.insert("left".into(), pose);
                    }
                });
                let stamp = wall_now_ns();
                for (arm, t) in &topics.arms {
                    let m = PoseStamped {
                        header: Header::new(stamp, "world"),
                        pose: RosPose::from_pose(&ee[arm]),
                    };
                    publisher.publish(&t.ee_pose, Payload::Pose(m)).unwrap();
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        })
    };
    let (tx, rx) = mpsc::channel();
    let node = {
        let (stop, dds) = (stop.clone(), dds.clone());
        std::thread::spawn(move || {
            let mut spec = TeleopSpec::new("franka-bimanual");
            spec.teleop.max_speed = 0.25;
            teleop_node::run(
                &spec,
                &dds,
                Control::none().with_cancel(&stop),
                &rx,
                &mut |_| {},
            )
            .unwrap()
        })
    };
    std::thread::sleep(Duration::from_secs(2));
    tx.send(TeleopEvent::Gate(GateCommand::Start)).unwrap();
    let held = TeleopEvent::Input(TeleopInput {
        deadman: true,
        linear: nalgebra::Vector3::new(1.0, 0.0, 0.0),
        ..Default::default()
    });
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(1500) {
        tx.send(held.clone()).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let t_release = wall_now_ns();
    tx.send(TeleopEvent::Input(TeleopInput::default())).unwrap();
    std::thread::sleep(Duration::from_millis(600));
    stop.cancel();
    let _ = node.join();
    let _ = robot.join();
    let all = targets.lock().unwrap().clone();
    let moving: Vec<_> = all
        .iter()
        .filter(|(s, _)| *s < t_release && *s > t_release - 1_000_000_000)
        .map(|(_, p)| p.translation.vector)
        .collect();
    assert!(
        moving.len() > 20,
        "too few targets while moving: {}",
        moving.len()
    );
    let moved = (moving[moving.len() - 1] - moving[0]).norm();
    assert!(
        moved > 0.05,
        "the target moved only {moved:.3} m in a second"
    );
    // One 10 ms period, plus 5 ms for the event to cross the channel and DDS.
    let after: Vec<_> = all
        .iter()
        .filter(|(s, _)| *s > t_release + 15_000_000)
        .map(|(_, p)| p.translation.vector)
        .collect();
    assert!(
        after.len() > 20,
        "too few targets after the release: {}",
        after.len()
    );
    for p in &after {
        assert_eq!(
            *p, after[0],
            "the target moved after the deadman was released"
        );
    }
}
