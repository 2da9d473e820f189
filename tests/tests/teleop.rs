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

/// A robot whose end-effectors are where their last targets put them; every left target is
/// kept with its stamp.
fn follower_robot(
    dds: &DdsOptions,
    stop: &Cancel,
    targets: &Arc<Mutex<Vec<(i64, Pose)>>>,
) -> std::thread::JoinHandle<()> {
    let preset = dynamac_recorder::Preset::builtin("franka-bimanual").unwrap();
    let topics = preset.topic_map(&[], &[]).unwrap();
    let commands = preset.command_topics(&[]).unwrap();
    let (stop, targets, dds) = (stop.clone(), targets.clone(), dds.clone());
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
}

/// The teleop node on its own thread, driven by `rx`.
fn teleop_thread(
    dds: &DdsOptions,
    stop: &Cancel,
    rx: mpsc::Receiver<TeleopEvent>,
) -> std::thread::JoinHandle<()> {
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
        .unwrap();
    })
}

/// Left targets stamped in `(from, to)`, positions only.
fn between(
    targets: &Arc<Mutex<Vec<(i64, Pose)>>>,
    from: i64,
    to: i64,
) -> Vec<nalgebra::Vector3<f64>> {
    targets
        .lock()
        .unwrap()
        .iter()
        .filter(|(s, _)| *s > from && *s < to)
        .map(|(_, p)| p.translation.vector)
        .collect()
}

fn assert_frozen(after: &[nalgebra::Vector3<f64>], what: &str) {
    assert!(after.len() > 20, "{what}: too few targets: {}", after.len());
    for p in after {
        assert_eq!(*p, after[0], "{what}: the target moved");
    }
}

#[test]
fn releasing_the_deadman_freezes_the_target_within_one_period() {
    let dds = DdsOptions {
        domain_id: 96,
        loopback_only: true,
    };
    let stop = Cancel::new();
    let targets: Arc<Mutex<Vec<(i64, Pose)>>> = Arc::default();
    let robot = follower_robot(&dds, &stop, &targets);
    let (tx, rx) = mpsc::channel();
    let node = teleop_thread(&dds, &stop, rx);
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
    let moving = between(&targets, t_release - 1_000_000_000, t_release);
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
    assert_frozen(
        &between(&targets, t_release + 15_000_000, i64::MAX),
        "after the deadman was released",
    );
}

#[test]
fn a_spacemouse_moves_the_arm_only_while_its_enable_button_is_held() {
    use dynamac_recorder::msg::{Joy, Twist, Vector3 as V3};
    use dynamac_workflows::teleop_input::{self, SPACENAV_JOY, SPACENAV_TWIST};
    let dds = DdsOptions {
        domain_id: 97,
        loopback_only: true,
    };
    let stop = Cancel::new();
    let targets: Arc<Mutex<Vec<(i64, Pose)>>> = Arc::default();
    let robot = follower_robot(&dds, &stop, &targets);
    let (tx, rx) = mpsc::channel();
    tx.send(TeleopEvent::Gate(GateCommand::Start)).unwrap();
    let _pad = teleop_input::spawn_spacenav(&dds, Default::default(), tx, stop.clone()).unwrap();
    let node = teleop_thread(&dds, &stop, rx);
    // spacenav_node stand-in.
    let nav = TopicPublisher::new(
        &dds,
        "spacenav_node",
        &[
            (SPACENAV_TWIST.into(), MsgType::Twist, true),
            (SPACENAV_JOY.into(), MsgType::Joy, false),
        ],
    )
    .unwrap();
    let cap = |x: f64| {
        nav.publish(
            SPACENAV_TWIST,
            Payload::BareTwist(Twist {
                linear: V3 { x, y: 0.0, z: 0.0 },
                angular: V3::default(),
            }),
        )
        .unwrap()
    };
    let button = |b: i32| {
        nav.publish(
            SPACENAV_JOY,
            Payload::Joy(Joy {
                header: Header::new(wall_now_ns(), "spacenav"),
                axes: vec![0.0; 6],
                buttons: vec![b, 0],
            }),
        )
        .unwrap()
    };
    std::thread::sleep(Duration::from_secs(2));
    let push = |secs: f64| {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            cap(1.0);
            std::thread::sleep(Duration::from_millis(10));
        }
    };
    let t_free = wall_now_ns();
    push(1.0);
    let t_enable = wall_now_ns();
    button(1);
    std::thread::sleep(Duration::from_millis(50));
    push(1.0);
    let t_release = wall_now_ns();
    button(0);
    push(0.6);
    stop.cancel();
    let _ = node.join();
    let _ = robot.join();
    assert_frozen(
        &between(&targets, t_free, t_enable),
        "the cap pushed without the button",
    );
    let moving = between(&targets, t_enable + 100_000_000, t_release);
    assert!(
        moving.len() > 20,
        "too few targets while enabled: {}",
        moving.len()
    );
    let moved = (moving[moving.len() - 1] - moving[0]).norm();
    assert!(
        moved > 0.05,
        "the enabled cap moved the target only {moved:.3} m"
    );
    assert_frozen(
        &between(&targets, t_release + 20_000_000, i64::MAX),
        "after the enable button was released",
    );
}
