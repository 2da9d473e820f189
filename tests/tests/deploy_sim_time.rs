//! `dynamac deploy` against a robot that speaks franka_ros2's frames and a simulator's clock,
//! in one process over loopback: each arm's pose in its own base frame (bases apart and
//! turned ±20°, placed by `/tf_static`), `/clock` stepped in lockstep with deploy's answers.
//!
//! * The same scene run in world frames and in base frames gives the same world targets,
//!   period by period: the calibration is applied on the way in and undone on the way out,
//!   and the targets on the wire are in the base frames.
//! * Without `/clock` the node holds and says why; when the clock stops it holds within
//!   100 ms of wall time.
//! * An object's sample that arrives behind its instant's `/clock` still counts for that
//!   instant: the answers are the same as when it arrives first.
#![cfg(feature = "ros2")]
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use dynamac_core::{Cancel, Control, Pose};
use dynamac_recorder::live::{DdsOptions, Payload, TopicPublisher, TopicSubscriber, dds};
use dynamac_recorder::msg::{
    Clock, Header, MsgType, PoseStamped, RosPose, TfMessage, Time, TransformStamped,
};
use dynamac_sim::{Condition, SteppedEpisode};
use dynamac_workflows::deploy::{DeploySpec, DeployStatus, node};
use dynamac_workflows::{dataset, sim_data, training};
use nalgebra::{Translation3, UnitQuaternion};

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

fn base(y: f64, yaw_deg: f64) -> Pose {
    Pose::from_parts(
        Translation3::new(-0.05, y, 0.01),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians()),
    )
}

/// What one lockstep run saw: per period the world targets of each arm, and the frame ids
/// the targets came in.
struct Run {
    targets: Vec<BTreeMap<String, Pose>>,
    frames: BTreeMap<String, String>,
    statuses: Vec<DeployStatus>,
    /// Targets received while the clock stood still (answers to a re-sent instant).
    answered_again: usize,
}

/// The node in sim time against a lockstep robot: each period the robot publishes the
/// arms (in `bases`' frames when given, else the world) and the cube (sliding 0.2 mm a
/// period, so the answers depend on each instant's sample), then `/clock`, then waits for
/// one target per arm, and puts each arm where its target says. `stop_clock_at`: after that
/// many periods the clock stops while poses go on at 100 Hz of wall time. `cube_late`: the
/// cube's sample goes out that long *after* the clock instead of before it.
fn lockstep(
    domain: u16,
    model: &Path,
    bases: Option<&BTreeMap<String, Pose>>,
    periods: usize,
    clock_delay: Duration,
    stop_clock_at: Option<usize>,
    cube_late: Option<Duration>,
) -> Run {
    let dds_opts = DdsOptions {
        domain_id: domain,
        loopback_only: true,
    };
    let scene = SteppedEpisode::new(dynamac_sim::task("handover").unwrap(), Condition::Static, 3)
        .unwrap()
        .observe();
    let plan = node::plan(model, "franka-bimanual").unwrap();
    let stop = Cancel::new();
    let (tx, statuses) = mpsc::channel();
    let node_thread = {
        let stop = stop.clone();
        let plan = plan.clone();
        let mut spec = DeploySpec::new(model.to_path_buf(), "franka-bimanual");
        spec.autostart = true;
        spec.use_sim_time = true;
        spec.status_every_s = 0.01;
        let dds_opts = dds_opts.clone();
        std::thread::spawn(move || {
            node::run(
                &spec,
                &plan,
                &dds_opts,
                Control::none().with_cancel(&stop),
                None,
                &mut |s| {
                    let _ = tx.send(s.clone());
                },
            )
            .unwrap();
        })
    };
    let mut topics: Vec<(String, MsgType, _)> = plan
        .topics
        .arms
        .values()
        .map(|t| {
            (
                t.ee_pose.clone(),
                MsgType::PoseStamped,
                dds::fast_publisher_qos(),
            )
        })
        .collect();
    topics.push((
        "/objects/cube/pose".into(),
        MsgType::PoseStamped,
        dds::reliable_publisher_qos(),
    ));
    topics.push(("/clock".into(), MsgType::Clock, dds::fast_publisher_qos()));
    topics.push((
        "/tf_static".into(),
        MsgType::TfMessage,
        dds::latched_publisher_qos(),
    ));
    let publisher = TopicPublisher::with_qos(&dds_opts, "test_twin", &topics).unwrap();
    let subs: Vec<(String, MsgType)> = plan
        .commands
        .values()
        .map(|c| (c.target_pose.clone(), MsgType::PoseStamped))
        .collect();
    let sub = TopicSubscriber::new(&dds_opts, "test_twin_in", &subs).unwrap();
    if let Some(b) = bases {
        let transforms = b
            .iter()
            .map(|(arm, pose)| TransformStamped {
                header: Header::new(0, "world"),
                child_frame_id: format!("{arm}_fr3_link0"),
                transform: RosPose::from_pose(pose),
            })
            .collect();
        publisher
            .publish("/tf_static", Payload::Tf(TfMessage { transforms }))
            .unwrap();
    }
    let frame_of = |arm: &str| match bases {
        Some(_) => format!("{arm}_fr3_link0"),
        None => "world".to_string(),
    };
    let base_of = |arm: &str| bases.map_or(Pose::identity(), |b| b[arm]);
    let mut ee = scene.ee.clone();
    let cube = scene.frames["cube"];
    let t0_ns: i64 = 5_000_000_000;
    let publish_cube = |t_ns: i64| {
        let slid = (t_ns - t0_ns).max(0) as f64 / 10_000_000.0 * 0.0002;
        let m = PoseStamped {
            header: Header::new(t_ns, "world"),
            pose: RosPose::from_pose(&(Translation3::new(0.0, -slid, 0.0) * cube)),
        };
        publisher
            .publish("/objects/cube/pose", Payload::Pose(m))
            .unwrap();
    };
    let publish_arms = |ee: &BTreeMap<String, Pose>, t_ns: i64| {
        for (arm, t) in &plan.topics.arms {
            let m = PoseStamped {
                header: Header::new(t_ns, &frame_of(arm)),
                pose: RosPose::from_pose(&(base_of(arm).inverse() * ee[arm])),
            };
            publisher.publish(&t.ee_pose, Payload::Pose(m)).unwrap();
        }
    };
    let publish_state = |ee: &BTreeMap<String, Pose>, t_ns: i64| {
        publish_arms(ee, t_ns);
        publish_cube(t_ns);
    };
    let route: BTreeMap<String, String> = plan
        .commands
        .iter()
        .map(|(arm, c)| (c.target_pose.clone(), arm.clone()))
        .collect();
    let mut run = Run {
        targets: Vec::new(),
        frames: BTreeMap::new(),
        statuses: Vec::new(),
        answered_again: 0,
    };
    // Before any clock: poses only, for a while (deploy must hold and say why).
    let wall0 = Instant::now();
    while wall0.elapsed() < Duration::from_millis(600) {
        publish_state(&ee, t0_ns);
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut k = 0usize;
    let mut waited_out = 0usize;
    while k < periods {
        let t_ns = t0_ns + k as i64 * 10_000_000;
        if let Some(s) = stop_clock_at.filter(|s| k >= *s) {
            let last_ns = t0_ns + (s as i64 - 1) * 10_000_000;
            publish_state(&ee, last_ns);
            // As the twin does while it waits: the instant it waits on, every 250 ms; the
            // node answers it again (the same setpoints) and still holds on wall time.
            if (k - s).is_multiple_of(25) {
                publisher
                    .publish(
                        "/clock",
                        Payload::Clock(Clock {
                            clock: Time::from_nanos(last_ns),
                        }),
                    )
                    .unwrap();
            }
            std::thread::sleep(Duration::from_millis(10));
            sub.drain(&mut |topic, m| {
                if route.contains_key(topic) && matches!(m, Payload::Pose(_)) {
                    run.answered_again += 1;
                }
            });
            k += 1;
            continue;
        }
        match cube_late {
            None => publish_state(&ee, t_ns),
            Some(_) => publish_arms(&ee, t_ns),
        }
        std::thread::sleep(clock_delay);
        publisher
            .publish(
                "/clock",
                Payload::Clock(Clock {
                    clock: Time::from_nanos(t_ns),
                }),
            )
            .unwrap();
        if let Some(late) = cube_late {
            std::thread::sleep(late);
            publish_cube(t_ns);
        }
        // Lockstep: one target per arm before the next step (2 s of wall time at most).
        let mut got: BTreeMap<String, Pose> = BTreeMap::new();
        let t_wait = Instant::now();
        while got.len() < route.len() && t_wait.elapsed() < Duration::from_secs(2) {
            sub.drain(&mut |topic, m| {
                let (Some(arm), Payload::Pose(m)) = (route.get(topic), m) else {
                    return;
                };
                let (p, q) = m.pose.parts();
                let pose = dynamac_core::pose::from_parts_checked(String::new, p, q).unwrap();
                run.frames.insert(arm.clone(), m.header.frame_id.clone());
                got.insert(arm.clone(), base_of(arm) * pose);
            });
            std::thread::sleep(Duration::from_micros(100));
        }
        if got.len() < route.len() {
            waited_out += 1;
        }
        for (arm, p) in &got {
            ee.insert(arm.clone(), *p);
        }
        run.targets.push(got);
        k += 1;
    }
    std::thread::sleep(Duration::from_millis(200));
    stop.cancel();
    node_thread.join().unwrap();
    run.statuses = statuses.try_iter().collect();
    eprintln!("lockstep on domain {domain}: {periods} periods, {waited_out} without an answer");
    run
}

#[test]
fn base_frames_and_world_frames_give_the_same_world_targets_in_lockstep_sim_time() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(dir.path());
    let bases: BTreeMap<String, Pose> = [
        ("left".to_string(), base(0.45, -20.0)),
        ("right".to_string(), base(-0.45, 20.0)),
    ]
    .into();
    let n = 300;
    let world = lockstep(141, &model, None, n, Duration::from_millis(1), None, None);
    let based = lockstep(
        142,
        &model,
        Some(&bases),
        n,
        Duration::from_millis(1),
        None,
        None,
    );
    // The node said it held for want of /clock before the first one.
    for r in [&world, &based] {
        assert!(
            r.statuses
                .iter()
                .any(|s| s.state.contains("no /clock") && !s.moving),
            "no hold before /clock: {:?}",
            r.statuses.first().map(|s| s.line())
        );
    }
    assert_eq!(based.frames["left"], "left_fr3_link0");
    assert_eq!(based.frames["right"], "right_fr3_link0");
    assert_eq!(world.frames["left"], "world");
    let last = based.statuses.last().unwrap();
    assert!(
        last.bases.iter().any(|b| b.contains("/tf_static")),
        "{:?}",
        last.bases
    );
    // Every period answered in both runs, with the same world targets.
    let answered = |r: &Run| r.targets.iter().filter(|t| t.len() == 2).count();
    assert!(
        answered(&world) >= n - 2,
        "world run answered {}",
        answered(&world)
    );
    assert!(
        answered(&based) >= n - 2,
        "based run answered {}",
        answered(&based)
    );
    let mut worst: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for (a, b) in world.targets.iter().zip(&based.targets) {
        for (arm, pa) in a {
            if let Some(pb) = b.get(arm) {
                worst = worst.max((pa.translation.vector - pb.translation.vector).norm());
                worst = worst.max(pa.rotation.angle_to(&pb.rotation));
            }
        }
    }
    if let (Some(first), Some(last)) = (world.targets.first(), world.targets.last()) {
        for (arm, p) in first {
            if let Some(q) = last.get(arm) {
                moved = moved.max((p.translation.vector - q.translation.vector).norm());
            }
        }
    }
    eprintln!(
        "world vs base frames: worst difference {worst:.2e} (m or rad); arms moved up to {moved:.3} m"
    );
    assert!(moved > 0.05, "the arms did not move ({moved:.3} m)");
    assert!(
        worst < 1e-6,
        "base-frame run differs from the world run by {worst:.2e}"
    );
}

#[test]
fn a_stopped_clock_holds_within_100_ms_of_wall_time() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(dir.path());
    let run = lockstep(
        143,
        &model,
        None,
        200,
        Duration::from_millis(1),
        Some(100),
        None,
    );
    // The status reports at 100 Hz of wall time; find the first that holds on the clock
    // after the last answered period.
    let holds: Vec<&DeployStatus> = run
        .statuses
        .iter()
        .filter(|s| s.state.contains("/clock stopped"))
        .collect();
    assert!(!holds.is_empty(), "never held on the stopped clock");
    let first = holds[0];
    let stalled_s: f64 = first
        .state
        .split("stopped ")
        .nth(1)
        .and_then(|x| x.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap();
    eprintln!(
        "first hold: {}; {} targets answered the re-sent instant",
        first.line(),
        run.answered_again
    );
    // 100 stalled periods of 10 ms: the instant re-sent 4 times, answered for both arms.
    assert!(run.answered_again >= 2 * 3, "{}", run.answered_again);
    assert!(!first.moving);
    assert!(
        stalled_s <= 0.115,
        "held {stalled_s} s after the clock stopped"
    );
}

/// Cyclone delivers the twin's reliable object stream after the best-effort `/clock` written
/// behind it now and then; a period that went on without it computed on the last instant's
/// sample, and two lockstep runs of one scene parted from 0.3 s on. The node waits for the
/// objects of its instant as it does for the arms.
#[test]
fn an_object_sample_behind_its_clock_still_counts_for_its_instant() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(dir.path());
    let n = 200;
    let first = lockstep(144, &model, None, n, Duration::from_millis(1), None, None);
    let late = lockstep(
        145,
        &model,
        None,
        n,
        Duration::from_millis(1),
        None,
        Some(Duration::from_millis(4)),
    );
    let answered = |r: &Run| r.targets.iter().filter(|t| t.len() == 2).count();
    assert!(answered(&first) >= n - 2 && answered(&late) >= n - 2);
    let (mut worst, mut differing) = (0.0f64, 0usize);
    for (a, b) in first.targets.iter().zip(&late.targets) {
        let mut d = 0.0f64;
        for (arm, pa) in a {
            if let Some(pb) = b.get(arm) {
                d = d.max((pa.translation.vector - pb.translation.vector).norm());
            }
        }
        worst = worst.max(d);
        differing += usize::from(d > 1e-9);
    }
    let moved = first
        .targets
        .first()
        .zip(first.targets.last())
        .map_or(0.0, |(a, b)| {
            (a["left"].translation.vector - b["left"].translation.vector).norm()
        });
    eprintln!(
        "cube behind the clock: {differing} of {n} periods differ, worst {worst:.2e} m; left moved {moved:.3} m"
    );
    assert!(moved > 0.05, "the left arm did not move ({moved:.3} m)");
    assert_eq!(differing, 0, "worst difference {worst:.2e} m");
}
