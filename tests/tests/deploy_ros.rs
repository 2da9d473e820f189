//! `dynamac deploy`'s node over ROS 2 on loopback, in one process: a minimal robot whose
//! end-effectors follow the published targets exactly and whose cube can go silent or jump;
//! the node behind the safety layer; and (with `DYNAMAC_INTEROP_PYTHON`) an independent
//! CycloneDDS subscriber decoding the command topics.
#![cfg(feature = "ros2")]
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use dynamac_core::{Cancel, Control, Pose};
use dynamac_recorder::live::{DdsOptions, Payload, TopicPublisher, TopicSubscriber};
use dynamac_recorder::msg::{Header, MsgType, PoseStamped, RosPose, StringMsg};
use dynamac_recorder::writer::wall_now_ns;
use dynamac_sim::{Condition, SteppedEpisode};
use dynamac_workflows::deploy::{self, DeploySpec, DeployStatus, node};
use dynamac_workflows::{dataset, sim_data, training};

/// The handover model of five sim demos, saved.
fn model_file(dir: &Path) -> PathBuf {
    let task = dynamac_sim::task("handover").unwrap();
    let ds = dir.join("dataset");
    sim_data::simulate_dataset(&ds, task.as_ref(), 5, 0, &Default::default()).unwrap();
    let loaded = dataset::open(&ds).unwrap();
    let (model, _) =
        training::train(&loaded, &training::TrainOptions::default(), Control::none()).unwrap();
    let path = dir.join("handover.dynamac.json");
    training::save_model(&model, &path).unwrap();
    path
}

/// What the test robot publishes for the cube.
#[derive(Debug, Clone, Copy)]
struct Cube {
    pose: Pose,
    silent: bool,
    /// Wall-clock stamp (ns) of the last cube message sent.
    last_ns: i64,
}

/// A robot at 100 Hz: each arm's end-effector is where its last target put it; the cube is
/// where the test says, or silent.
struct Rig {
    stop: Cancel,
    cube: Arc<Mutex<Cube>>,
    /// Every left-arm target received: (header stamp ns, pose).
    targets: Arc<Mutex<Vec<(i64, Pose)>>>,
    statuses: mpsc::Receiver<DeployStatus>,
    control: TopicPublisher,
    threads: Vec<std::thread::JoinHandle<()>>,
    last: Option<DeployStatus>,
}

impl Rig {
    fn start(domain: u16, model: &Path, follow_jumps: bool) -> Self {
        let dds = DdsOptions {
            domain_id: domain,
            loopback_only: true,
        };
        let scene =
            SteppedEpisode::new(dynamac_sim::task("handover").unwrap(), Condition::Static, 3)
                .unwrap()
                .observe();
        let plan = node::plan(model, "franka-bimanual").unwrap();
        let stop = Cancel::new();
        let cube = Arc::new(Mutex::new(Cube {
            pose: scene.frames["cube"],
            silent: false,
            last_ns: 0,
        }));
        let targets = Arc::new(Mutex::new(Vec::new()));
        let mut threads = Vec::new();
        {
            let (stop, cube, targets, dds, plan) = (
                stop.clone(),
                cube.clone(),
                targets.clone(),
                dds.clone(),
                plan.clone(),
            );
            let mut ee = scene.ee.clone();
            threads.push(std::thread::spawn(move || {
                let mut pubs: Vec<(String, MsgType, bool)> = plan
                    .topics
                    .arms
                    .values()
                    .map(|t| (t.ee_pose.clone(), MsgType::PoseStamped, true))
                    .collect();
                pubs.push(("/objects/cube/pose".into(), MsgType::PoseStamped, true));
                let publisher = TopicPublisher::new(&dds, "test_robot", &pubs).unwrap();
                let subs: Vec<(String, MsgType)> = plan
                    .commands
                    .values()
                    .map(|c| (c.target_pose.clone(), MsgType::PoseStamped))
                    .collect();
                let sub = TopicSubscriber::new(&dds, "test_robot_in", &subs).unwrap();
                let left_target = plan.commands["left"].target_pose.clone();
                while !stop.is_cancelled() {
                    sub.drain(&mut |topic, m| {
                        let Payload::Pose(m) = m else { return };
                        let (p, q) = m.pose.parts();
                        let pose =
                            dynamac_core::pose::from_parts_checked(String::new, p, q).unwrap();
                        for (arm, c) in &plan.commands {
                            if c.target_pose == topic {
                                ee.insert(arm.clone(), pose);
                            }
                        }
                        if topic == left_target {
                            targets
                                .lock()
                                .unwrap()
                                .push((m.header.stamp.as_nanos(), pose));
                        }
                    });
                    let stamp = wall_now_ns();
                    for (arm, t) in &plan.topics.arms {
                        let m = PoseStamped {
                            header: Header::new(stamp, "world"),
                            pose: RosPose::from_pose(&ee[arm]),
                        };
                        publisher.publish(&t.ee_pose, Payload::Pose(m)).unwrap();
                    }
                    let mut c = cube.lock().unwrap();
                    if !c.silent {
                        let m = PoseStamped {
                            header: Header::new(stamp, "world"),
                            pose: RosPose::from_pose(&c.pose),
                        };
                        publisher
                            .publish("/objects/cube/pose", Payload::Pose(m))
                            .unwrap();
                        c.last_ns = stamp;
                    }
                    drop(c);
                    std::thread::sleep(Duration::from_millis(10));
                }
            }));
        }
        let (tx, statuses) = mpsc::channel();
        {
            let stop = stop.clone();
            let mut spec = DeploySpec::new(model.to_path_buf(), "franka-bimanual");
            spec.autostart = true;
            spec.status_every_s = 0.02;
            spec.safety.watchdog.follow_jumps = follow_jumps;
            let dds = dds.clone();
            threads.push(std::thread::spawn(move || {
                node::run(
                    &spec,
                    &plan,
                    &dds,
                    Control::none().with_cancel(&stop),
                    None,
                    &mut |s| {
                        let _ = tx.send(s.clone());
                    },
                )
                .unwrap();
            }));
        }
        let control = TopicPublisher::new(
            &dds,
            "test_operator",
            &[(deploy::CONTROL_TOPIC.into(), MsgType::String, false)],
        )
        .unwrap();
        Rig {
            stop,
            cube,
            targets,
            statuses,
            control,
            threads,
            last: None,
        }
    }

    /// The newest status.
    fn status(&mut self) -> DeployStatus {
        while let Ok(s) = self.statuses.try_recv() {
            self.last = Some(s);
        }
        self.last.clone().expect("the node reported no status")
    }

    /// Waits until a status satisfies `f`; panics with the last one after `timeout`.
    fn wait_for(&mut self, what: &str, timeout: Duration, f: impl Fn(&DeployStatus) -> bool) {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            if let Ok(s) = self.statuses.recv_timeout(Duration::from_millis(50)) {
                let ok = f(&s);
                self.last = Some(s);
                if ok {
                    return;
                }
            }
        }
        panic!(
            "never {what}; last status: {:?}",
            self.last.as_ref().map(|s| s.line())
        );
    }

    fn send(&self, word: &str) {
        self.control
            .publish(
                deploy::CONTROL_TOPIC,
                Payload::Text(StringMsg { data: word.into() }),
            )
            .unwrap();
    }

    /// Left targets stamped in `[from, to)` ns.
    fn targets_between(&self, from: i64, to: i64) -> Vec<Pose> {
        self.targets
            .lock()
            .unwrap()
            .iter()
            .filter(|(s, _)| *s >= from && *s < to)
            .map(|(_, p)| *p)
            .collect()
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        self.stop.cancel();
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn spread(poses: &[Pose]) -> f64 {
    let Some(first) = poses.first() else {
        return 0.0;
    };
    poses
        .iter()
        .map(|p| (p.translation.vector - first.translation.vector).norm())
        .fold(0.0, f64::max)
}

const MS: i64 = 1_000_000;

#[test]
fn a_silent_frame_holds_within_a_period_and_a_jump_latches_a_stop() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(dir.path());
    let mut rig = Rig::start(93, &model, false);
    rig.wait_for("running", Duration::from_secs(20), |s| {
        s.moving && s.arms.iter().all(|a| a.phase != "not started")
    });
    std::thread::sleep(Duration::from_millis(1500));

    // The cube's tracker stops.
    rig.cube.lock().unwrap().silent = true;
    std::thread::sleep(Duration::from_millis(30));
    let t_stop = rig.cube.lock().unwrap().last_ns;
    rig.wait_for("holding on the silent cube", Duration::from_secs(2), |s| {
        s.state.starts_with("holding") && s.state.contains("frame cube")
    });
    std::thread::sleep(Duration::from_millis(400));
    let before = rig.targets_between(t_stop - 1000 * MS, t_stop);
    assert!(
        spread(&before) > 1e-3,
        "the arm was not moving before the cube went silent (spread {:.4} m)",
        spread(&before)
    );
    // Hold within one 10 ms period of the 100 ms limit (+ 5 ms for delivery).
    let after = rig.targets_between(t_stop + 125 * MS, i64::MAX);
    assert!(
        after.len() > 20,
        "no targets while holding: {}",
        after.len()
    );
    assert_eq!(spread(&after), 0.0, "the setpoint moved while holding");
    eprintln!("holding: {}", rig.status().line());

    // The tracker comes back: the hold clears by itself.
    rig.cube.lock().unwrap().silent = false;
    rig.wait_for("running again", Duration::from_secs(2), |s| {
        s.state == "running"
    });

    // A teleport beyond the plausibility limit latches a stop and is not followed.
    std::thread::sleep(Duration::from_millis(500));
    let t_jump = wall_now_ns();
    rig.cube.lock().unwrap().pose.translation.vector.x -= 0.3;
    rig.wait_for("stopped by the jump", Duration::from_secs(2), |s| {
        s.state.starts_with("stopped") && s.state.contains("jumped")
    });
    std::thread::sleep(Duration::from_millis(500));
    let after = rig.targets_between(t_jump + 25 * MS, i64::MAX);
    assert_eq!(spread(&after), 0.0, "the setpoint followed the jump");
    let stopped = rig.status();
    assert!(stopped.state.starts_with("stopped"), "{}", stopped.line());
    assert_eq!(stopped.jumps_followed, 0);
    eprintln!("stopped: {}", stopped.line());

    // A start alone is refused while latched; restart then start resumes.
    rig.send("start");
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        rig.status().state.starts_with("stopped"),
        "{}",
        rig.status().line()
    );
    rig.send("restart");
    std::thread::sleep(Duration::from_millis(200));
    rig.wait_for("idle after restart", Duration::from_secs(2), |s| {
        s.state.starts_with("idle")
    });
    rig.send("start");
    rig.wait_for("running after restart", Duration::from_secs(2), |s| {
        s.state == "running"
    });
}

#[test]
fn a_configured_node_follows_a_teleported_frame_and_counts_it() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(dir.path());
    let mut rig = Rig::start(94, &model, true);
    rig.wait_for("running", Duration::from_secs(20), |s| {
        s.moving && s.arms.iter().all(|a| a.phase != "not started")
    });
    std::thread::sleep(Duration::from_millis(500));
    rig.cube.lock().unwrap().pose.translation.vector.x -= 0.3;
    rig.wait_for("the jump counted", Duration::from_secs(2), |s| {
        s.jumps_followed == 1
    });
    std::thread::sleep(Duration::from_millis(300));
    let s = rig.status();
    assert_eq!(s.state, "running", "{}", s.line());
}

#[test]
fn an_independent_cyclonedds_subscriber_decodes_the_command_topics() {
    let Some(py) = std::env::var_os("DYNAMAC_INTEROP_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipping the CycloneDDS subscriber test");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(dir.path());
    let mut rig = Rig::start(95, &model, false);
    rig.wait_for("running", Duration::from_secs(20), |s| {
        s.moving && s.arms.iter().all(|a| a.phase != "not started")
    });
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("interop/cyclonedds_sub.py");
    let out = std::process::Command::new(py)
        .arg(&script)
        .args(["--domain", "95", "--seconds", "6", "--namespace", "/left"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    eprintln!("cyclonedds saw: {v}");
    let topic = |t: &str| &v[format!("/left/{t}")];
    let counts: BTreeMap<&str, u64> = [
        "cartesian_impedance_controller/equilibrium_pose",
        "servo_node/delta_twist_cmds",
        "dynamac/gripper_command",
        "dynamac/target_covariance",
    ]
    .into_iter()
    .map(|t| (t, topic(t)["count"].as_u64().unwrap()))
    .collect();
    for (t, n) in &counts {
        assert!(*n > 0, "{t}: nothing decoded ({counts:?})");
    }
    let pose = &topic("cartesian_impedance_controller/equilibrium_pose")["last"];
    assert_eq!(pose["frame_id"], "world");
    let q: Vec<f64> = pose["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (q.iter().map(|x| x * x).sum::<f64>().sqrt() - 1.0).abs() < 1e-9,
        "{q:?}"
    );
    let grip = topic("dynamac/gripper_command")["last"]["data"]
        .as_f64()
        .unwrap();
    assert!((0.0..=0.08).contains(&grip), "gripper {grip}");
    let cov = &topic("dynamac/target_covariance")["last"];
    assert_eq!(
        cov["dims"],
        serde_json::json!([["rows", 6, 36], ["cols", 6, 6]])
    );
    let data: Vec<f64> = cov["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(data.len(), 36);
    for i in 0..6 {
        assert!(
            data[i * 6 + i] > 0.0,
            "covariance diagonal {i}: {}",
            data[i * 6 + i]
        );
        for j in 0..6 {
            assert!(
                (data[i * 6 + j] - data[j * 6 + i]).abs() < 1e-12,
                "asymmetric"
            );
        }
    }
    // The node's own count of what it published agrees that it was running meanwhile.
    assert!(rig.status().timing.periods > 500);
}

#[test]
fn a_model_the_preset_cannot_serve_is_refused_before_anything_is_published() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(dir.path());
    // A newer model-file version.
    let text = std::fs::read_to_string(&model).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["version"] = serde_json::json!(99);
    let future = dir.path().join("future.dynamac.json");
    std::fs::write(&future, v.to_string()).unwrap();
    let e = node::plan(&future, "franka-bimanual")
        .unwrap_err()
        .to_string();
    assert!(e.contains("future.dynamac.json") && e.contains("99"), "{e}");
    // A bimanual model on a one-arm preset.
    let e = node::plan(&model, "franka-single").unwrap_err().to_string();
    assert!(
        e.contains("model arm left is not an arm of preset franka-single"),
        "{e}"
    );
    // A preset that can record but not command.
    let p = dir.path().join("record-only.toml");
    let preset = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/presets/franka-bimanual.toml"),
    )
    .unwrap();
    let cut = preset.find("[command]").unwrap();
    std::fs::write(&p, &preset[..cut]).unwrap();
    let e = node::plan(&model, p.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no [command] topics"), "{e}");
}
