//! The safety layer end to end: the gate, the watchdog, the workspace and the limits acting
//! on `command`, and the TOML configuration.

use std::collections::BTreeMap;

use dynamac_core::Pose;
use dynamac_safety::{
    GateCommand, GateState, Proposed, SafetyConfig, SafetyError, SafetyLayer, Status, Velocity,
    Workspace,
};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

const DT: f64 = 0.01;

fn at(x: f64, y: f64, z: f64) -> Pose {
    Pose::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

fn arms(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

fn one(arm: &str, pose: Pose) -> BTreeMap<String, Pose> {
    BTreeMap::from([(arm.to_string(), pose)])
}

fn propose(arm: &str, target: Pose, gripper: f64) -> BTreeMap<String, Proposed> {
    BTreeMap::from([(arm.to_string(), Proposed::at(target, gripper))])
}

/// A layer for one arm "left" that expects "frame cube", fed at t = 0.
fn layer() -> SafetyLayer {
    let mut l = SafetyLayer::new(SafetyConfig::default(), &arms(&["left"])).expect("layer");
    l.watchdog_mut().expect("frame cube");
    l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), 0.0);
    l
}

#[test]
fn idle_moves_nothing_even_with_a_far_proposal() {
    let mut l = layer();
    let measured = one("left", at(0.3, 0.0, 0.4));
    let far = propose("left", at(0.9, 0.5, 1.0), 0.0);
    for k in 0..50 {
        let now = k as f64 * DT;
        l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), now);
        let out = l.command(now, DT, &measured, &far);
        assert_eq!(out.status, Status::Idle);
        assert!(!out.status.moving_allowed());
        let arm = out.arms["left"];
        assert_eq!(arm.setpoint, measured["left"]);
        assert_eq!(arm.speed, 0.0);
        assert_eq!(
            arm.gripper, 0.08,
            "gripper starts open and stays while idle"
        );
    }
}

#[test]
fn start_moves_within_the_limits_to_the_target() {
    let mut l = layer();
    let measured = one("left", at(0.3, 0.0, 0.4));
    let target = at(0.5, 0.1, 0.5);
    let proposed = propose("left", target, 0.02);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let mut prev = measured["left"];
    let mut arrived = None;
    for k in 0..400 {
        let now = k as f64 * DT;
        l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), now);
        let out = l.command(now, DT, &measured, &proposed);
        assert_eq!(out.status, Status::Running, "step {k}");
        let arm = out.arms["left"];
        let moved = (arm.setpoint.translation.vector - prev.translation.vector).norm();
        assert!(moved <= 0.25 * DT * (1.0 + 1e-9), "step {k}: moved {moved}");
        assert!(!arm.clamped);
        assert_eq!(arm.gripper, 0.02);
        if k == 0 {
            assert!(moved > 0.0, "started: moves in the first period");
        }
        prev = arm.setpoint;
        if arm.setpoint == target && arrived.is_none() {
            arrived = Some(k);
        }
    }
    assert!(arrived.is_some(), "never arrived");
}

#[test]
fn stale_input_holds_in_the_same_period_and_resumes_when_fresh() {
    let mut l = layer();
    let measured = one("left", at(0.3, 0.0, 0.4));
    let proposed = propose("left", at(0.8, 0.0, 0.4), 0.05);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let mut last = None;
    for k in 0..10 {
        let now = k as f64 * DT;
        l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), now);
        last = Some(l.command(now, DT, &measured, &proposed).arms["left"]);
    }
    let last = last.expect("ran");
    assert!(last.speed > 0.0);
    // The tracker stalls: last sample at 0.09 s; at 0.24 s it is 0.15 s old.
    let out = l.command(0.24, DT, &measured, &proposed);
    assert_eq!(
        out.status,
        Status::Holding {
            reason: "frame cube is 0.15 s old (limit 0.10 s)".into()
        }
    );
    assert_eq!(
        out.status.to_string(),
        "holding: frame cube is 0.15 s old (limit 0.10 s)"
    );
    assert!(out.fault.is_some());
    let held = out.arms["left"];
    assert_eq!(held.setpoint, last.setpoint, "frozen in the same call");
    assert_eq!(held.speed, 0.0);
    assert_eq!(held.gripper, 0.05, "gripper keeps its last command");
    // Still holding while stale; the gate itself stays running.
    let out = l.command(0.25, DT, &measured, &proposed);
    assert_eq!(out.arms["left"].setpoint, last.setpoint);
    assert!(l.gate().is_running());
    // Fresh again: resumes by itself.
    l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), 0.26);
    let out = l.command(0.26, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Running);
    assert!(out.fault.is_none());
    assert!(out.arms["left"].setpoint.translation.x > last.setpoint.translation.x);
}

#[test]
fn never_heard_input_holds_after_start() {
    let mut l = SafetyLayer::new(SafetyConfig::default(), &arms(&["left"])).expect("layer");
    l.watchdog_mut().expect("teleop");
    let measured = one("left", at(0.3, 0.0, 0.4));
    let proposed = propose("left", at(0.8, 0.0, 0.4), 0.05);
    // While idle the fault is reported but the status is the gate's.
    let out = l.command(0.0, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Idle);
    assert_eq!(
        out.fault.map(|f| f.to_string()),
        Some("teleop never heard".into())
    );
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let out = l.command(0.01, DT, &measured, &proposed);
    assert_eq!(
        out.status,
        Status::Holding {
            reason: "teleop never heard".into()
        }
    );
    assert_eq!(out.arms["left"].setpoint, measured["left"]);
    l.feed("teleop", 0.02);
    let out = l.command(0.02, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Running);
    assert_ne!(out.arms["left"].setpoint, measured["left"]);
}

#[test]
fn a_jump_latches_a_stop_until_restart_and_start() {
    let mut l = layer();
    let measured = one("left", at(0.3, 0.0, 0.4));
    let proposed = propose("left", at(0.8, 0.0, 0.4), 0.05);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let before = l.command(0.0, DT, &measured, &proposed).arms["left"];
    // The tracker swaps markers: the cube teleports 0.31 m.
    l.feed_pose("frame cube", &at(0.81, 0.0, 0.0), 0.01);
    let out = l.command(0.01, DT, &measured, &proposed);
    let reason = "frame cube jumped 0.31 m / 0.00 rad between samples (limit 0.05 m / 0.50 rad)";
    assert_eq!(
        out.status,
        Status::Stopped {
            reason: reason.into()
        }
    );
    assert_eq!(out.arms["left"].setpoint, before.setpoint);
    assert_eq!(out.arms["left"].speed, 0.0);
    // Fresh, plausible inputs do not clear a latched stop.
    for k in 2..20 {
        let now = k as f64 * DT;
        l.feed_pose("frame cube", &at(0.81, 0.0, 0.0), now);
        let out = l.command(now, DT, &measured, &proposed);
        assert!(matches!(out.status, Status::Stopped { .. }));
        assert_eq!(out.arms["left"].setpoint, before.setpoint);
    }
    assert!(l.gate_mut().apply(GateCommand::Start, "test").is_err());
    assert_eq!(
        l.gate_mut().apply(GateCommand::Restart, "test").cloned(),
        Ok(GateState::Idle)
    );
    l.feed_pose("frame cube", &at(0.81, 0.0, 0.0), 0.2);
    let out = l.command(0.2, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Idle, "restart alone does not move");
    assert_eq!(out.arms["left"].setpoint, before.setpoint);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let out = l.command(0.21, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Running);
    assert!(out.arms["left"].setpoint.translation.x > before.setpoint.translation.x);
    assert_eq!(l.jumps_followed(), 0);
}

#[test]
fn follow_jumps_counts_instead_of_stopping() {
    let mut config = SafetyConfig::default();
    config.watchdog.follow_jumps = true;
    let mut l = SafetyLayer::new(config, &arms(&["left"])).expect("layer");
    l.watchdog_mut().expect("frame cube");
    let measured = one("left", at(0.3, 0.0, 0.4));
    let proposed = propose("left", at(0.8, 0.0, 0.4), 0.05);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), 0.0);
    l.feed_pose("frame cube", &at(0.9, 0.0, 0.0), 0.01);
    l.feed_pose("frame cube", &at(0.2, 0.0, 0.0), 0.02);
    let out = l.command(0.02, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Running);
    assert_eq!(l.jumps_followed(), 2);
}

#[test]
fn workspace_clamps_the_target_and_gripper_is_clamped() {
    let mut config = SafetyConfig::default();
    config.workspaces.insert(
        "left".into(),
        Workspace {
            min: [0.0, -0.5, 0.1],
            max: [0.6, 0.5, 0.8],
        },
    );
    let mut l = SafetyLayer::new(config, &arms(&["left", "right"])).expect("layer");
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let measured = BTreeMap::from([
        ("left".to_string(), at(0.3, 0.0, 0.4)),
        ("right".to_string(), at(0.3, 0.5, 0.4)),
    ]);
    let proposed = BTreeMap::from([
        // A reference moving out of the box: held on its wall, its motion is not followed.
        (
            "left".to_string(),
            Proposed {
                velocity: Velocity {
                    linear: Vector3::new(0.1, 0.0, -0.1),
                    angular: Vector3::zeros(),
                },
                ..Proposed::at(at(0.9, 0.0, 0.0), 0.2)
            },
        ),
        ("right".to_string(), Proposed::at(at(0.9, 0.5, 0.4), -1.0)),
    ]);
    let mut out = None;
    for k in 0..500 {
        out = Some(l.command(k as f64 * DT, DT, &measured, &proposed));
    }
    let out = out.expect("ran");
    let left = out.arms["left"];
    assert!(left.clamped);
    assert_eq!(left.setpoint, at(0.6, 0.0, 0.1), "the clamped target");
    assert_eq!(left.speed, 0.0, "at rest on the wall");
    assert_eq!(left.gripper, 0.08);
    // "right" has the default box, which contains its target.
    let right = out.arms["right"];
    assert!(!right.clamped);
    assert_eq!(right.setpoint, at(0.9, 0.5, 0.4));
    assert_eq!(right.gripper, 0.0);
}

#[test]
fn missing_measured_arm_is_not_commanded_until_measured() {
    let mut l =
        SafetyLayer::new(SafetyConfig::default(), &arms(&["left", "right"])).expect("layer");
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let proposed = propose("right", at(0.4, 0.0, 0.4), 0.0);
    let out = l.command(0.0, DT, &one("left", at(0.3, 0.0, 0.4)), &proposed);
    assert_eq!(out.arms.keys().collect::<Vec<_>>(), vec!["left"]);
    assert!(l.setpoint("right").is_none());
    let nan = at(f64::NAN, 0.0, 0.0);
    let out = l.command(0.01, DT, &one("right", nan), &proposed);
    assert!(!out.arms.contains_key("right"), "non-finite measured pose");
    let out = l.command(0.02, DT, &one("right", at(0.3, 0.0, 0.4)), &proposed);
    assert!(out.arms.contains_key("right"));
    // Once initialised, the measured pose is no longer needed.
    let out = l.command(0.03, DT, &BTreeMap::new(), &proposed);
    assert_eq!(out.arms.len(), 2);
}

#[test]
fn non_finite_proposals_are_rejected_and_that_arm_holds() {
    let mut l =
        SafetyLayer::new(SafetyConfig::default(), &arms(&["left", "right"])).expect("layer");
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let measured = BTreeMap::from([
        ("left".to_string(), at(0.3, 0.0, 0.4)),
        ("right".to_string(), at(0.3, 0.5, 0.4)),
    ]);
    let proposed = BTreeMap::from([
        (
            "left".to_string(),
            Proposed::at(at(f64::NAN, 0.0, 0.4), 0.0),
        ),
        (
            "right".to_string(),
            Proposed::at(at(0.5, 0.5, 0.4), f64::NAN),
        ),
    ]);
    let out = l.command(0.0, DT, &measured, &proposed);
    assert_eq!(out.rejected, 2);
    assert_eq!(out.status, Status::Running);
    assert_eq!(out.arms["left"].setpoint, measured["left"]);
    assert_eq!(out.arms["right"].setpoint, measured["right"]);
    assert_eq!(out.arms["right"].gripper, 0.08);
    // One good proposal: only that arm moves.
    let mut good = proposed.clone();
    good.insert("right".into(), Proposed::at(at(0.5, 0.5, 0.4), 0.01));
    let out = l.command(0.01, DT, &measured, &good);
    assert_eq!(out.rejected, 1);
    assert_eq!(out.arms["left"].setpoint, measured["left"]);
    assert!(out.arms["right"].setpoint.translation.x > 0.3);
    assert_eq!(out.arms["right"].gripper, 0.01);
}

#[test]
fn pause_holds_and_start_resumes() {
    let mut l = layer();
    let measured = one("left", at(0.3, 0.0, 0.4));
    let proposed = propose("left", at(0.8, 0.0, 0.4), 0.05);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let moving = l.command(0.0, DT, &measured, &proposed).arms["left"];
    l.gate_mut()
        .apply(GateCommand::Pause, "test")
        .expect("pause");
    let out = l.command(0.01, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Paused);
    assert_eq!(out.arms["left"].setpoint, moving.setpoint);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("resume");
    l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), 0.02);
    let out = l.command(0.02, DT, &measured, &proposed);
    assert_eq!(out.status, Status::Running);
    assert!(out.arms["left"].setpoint.translation.x > moving.setpoint.translation.x);
}

#[test]
fn reset_setpoints_reinitialises_and_rebaselines() {
    let mut l = layer();
    let measured = one("left", at(0.3, 0.0, 0.4));
    let proposed = propose("left", at(0.8, 0.0, 0.4), 0.05);
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    for k in 0..5 {
        let now = k as f64 * DT;
        l.feed_pose("frame cube", &at(0.5, 0.0, 0.0), now);
        l.command(now, DT, &measured, &proposed);
    }
    // Scene reset: the arm was moved home, the cube was put elsewhere.
    let home = one("left", at(0.1, 0.1, 0.6));
    l.reset_setpoints(&home);
    assert_eq!(l.setpoint("left"), Some(home["left"]));
    l.feed_pose("frame cube", &at(-0.3, 0.2, 0.0), 0.06);
    let out = l.command(0.06, DT, &home, &BTreeMap::new());
    assert_eq!(out.status, Status::Running, "the moved cube is not a jump");
    assert_eq!(out.arms["left"].setpoint, home["left"]);
    assert_eq!(out.arms["left"].speed, 0.0);
    // No measured pose at a reset: uninitialised until one arrives.
    l.reset_setpoints(&BTreeMap::new());
    assert!(l.setpoint("left").is_none());
}

#[test]
fn a_new_scene_forgets_the_closed_gripper() {
    let mut l = layer();
    let measured = one("left", at(0.3, 0.0, 0.4));
    l.gate_mut()
        .apply(GateCommand::Start, "test")
        .expect("start");
    let closing = propose("left", at(0.3, 0.0, 0.4), 0.0);
    l.command(0.0, DT, &measured, &closing);
    // Without proposals (the policy waits for the new scene) the last command holds...
    let out = l.command(DT, DT, &measured, &BTreeMap::new());
    assert_eq!(out.arms["left"].gripper, 0.0);
    // ...until the scene is new: then the hand is commanded open, as at start-up.
    l.forget_grippers();
    l.reset_setpoints(&measured);
    let out = l.command(2.0 * DT, DT, &measured, &BTreeMap::new());
    assert_eq!(
        out.arms["left"].gripper,
        SafetyConfig::default().gripper_max
    );
}

#[test]
fn new_refuses_bad_configs() {
    let mut config = SafetyConfig::default();
    config
        .workspaces
        .insert("lefft".into(), Workspace::default());
    let err = SafetyLayer::new(config, &arms(&["left", "right"])).expect_err("typo");
    assert_eq!(
        err,
        SafetyError::Invalid {
            field: "workspaces.lefft".into(),
            problem: "no such arm (arms: left, right)".into()
        }
    );
    let err =
        SafetyLayer::new(SafetyConfig::default(), &arms(&["left", "left"])).expect_err("duplicate");
    assert!(err.to_string().contains("twice"), "{err}");
    let mut config = SafetyConfig::default();
    config.limits.max_speed = 5.0;
    let err = SafetyLayer::new(config, &arms(&["left"])).expect_err("too fast");
    assert!(err.to_string().contains("limits.max_speed"), "{err}");
    let config = SafetyConfig {
        gripper_min: 0.05,
        gripper_max: 0.01,
        ..SafetyConfig::default()
    };
    assert!(SafetyLayer::new(config, &arms(&["left"])).is_err());
}

#[test]
fn status_display() {
    assert_eq!(Status::Idle.to_string(), "idle: not started");
    assert_eq!(Status::Running.to_string(), "running");
    assert!(Status::Running.moving_allowed());
    for s in [
        Status::Idle,
        Status::Paused,
        Status::Holding { reason: "x".into() },
        Status::Stopped { reason: "y".into() },
    ] {
        assert!(!s.moving_allowed(), "{s}");
    }
    assert_eq!(
        Status::Stopped {
            reason: "stopped by keyboard".into()
        }
        .to_string(),
        "stopped: stopped by keyboard (restart to clear)"
    );
}

#[test]
fn config_toml_round_trip() {
    let mut config = SafetyConfig::default();
    config.limits.max_speed = 0.1;
    config.limits.max_ang_accel = 2.5;
    config.watchdog.timeout_s = 0.05;
    config.watchdog.follow_jumps = true;
    config.gripper_max = 0.085;
    config.workspaces.insert(
        "left".into(),
        Workspace {
            min: [0.2, -0.6, 0.02],
            max: [0.8, 0.1, 0.7],
        },
    );
    config
        .workspaces
        .insert("right".into(), Workspace::default());
    let text = config.to_toml().expect("to toml");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("safety.toml");
    std::fs::write(&path, &text).expect("write");
    assert_eq!(SafetyConfig::load(&path).expect("load"), config, "{text}");

    // A hand-written partial file: everything else is default.
    std::fs::write(
        &path,
        "gripper_max = 0.05\n[limits]\nmax_speed = 0.1\n[workspaces.left]\nmin = [0.0, 0.0, 0.1]\n",
    )
    .expect("write");
    let loaded = SafetyConfig::load(&path).expect("partial");
    assert_eq!(loaded.gripper_max, 0.05);
    assert_eq!(loaded.limits.max_speed, 0.1);
    assert_eq!(loaded.limits.max_accel, 2.0);
    assert_eq!(loaded.watchdog, Default::default());
    assert_eq!(
        loaded.workspace("left"),
        Workspace {
            min: [0.0, 0.0, 0.1],
            max: [1.0, 1.0, 1.5]
        }
    );
    assert_eq!(loaded.workspace("right"), Workspace::default());
}

#[test]
fn bad_config_files_name_the_file_and_the_problem() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("lab-safety.toml");
    let cases = [
        ("[limits]\nmax_sped = 0.1\n", "max_sped"),
        ("[limits\nmax_speed = 0.1\n", "lab-safety.toml"),
        ("[limits]\nmax_speed = 10.0\n", "limits.max_speed"),
        ("[watchdog]\ntimeout_s = -1.0\n", "watchdog.timeout_s"),
        (
            "[workspaces.left]\nmin = [0.0, 0.0, 2.0]\n",
            "workspaces.left",
        ),
        ("gripper_max = \"wide\"\n", "gripper_max"),
    ];
    for (text, needle) in cases {
        std::fs::write(&path, text).expect("write");
        let err = SafetyConfig::load(&path).expect_err(text);
        match &err {
            SafetyError::Config { path: p, .. } => assert_eq!(p, &path),
            other => panic!("{text}: expected a Config error, got {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("lab-safety.toml"), "{msg}");
        assert!(msg.contains(needle), "{text}: {msg}");
    }
    let missing = dir.path().join("absent.toml");
    let err = SafetyConfig::load(&missing).expect_err("missing");
    assert!(err.to_string().contains("absent.toml"), "{err}");
}

/// The shipped files load, and the twin's boxes hold what its HandOver needs: the cube's
/// region on the table (grasped 4 cm up) for the left hand, the hand-over place ± 8 cm for
/// both, and each arm's ready pose.
#[test]
fn the_shipped_safety_files_load_and_the_twin_boxes_hold_the_handover() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/safety");
    for f in [
        "sim-robot.toml",
        "twin.toml",
        "twin-store_item.toml",
        "twin-sweep_blocks.toml",
        "twin-lift_jointly.toml",
    ] {
        SafetyConfig::load(&dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let twin = SafetyConfig::load(&dir.join("twin.toml")).expect("twin.toml");
    let inside = |arm: &str, p: [f64; 3]| {
        let (_, clamped) = twin.workspace(arm).clamp(&at(p[0], p[1], p[2]));
        !clamped
    };
    for x in [0.38, 0.55] {
        for y in [0.15, 0.32] {
            assert!(inside("left", [x, y, 0.042]), "cube at {x}, {y}");
        }
    }
    for arm in ["left", "right"] {
        for dx in [-0.08, 0.08] {
            for dy in [-0.08, 0.08] {
                for dz in [-0.08, 0.08] {
                    let p = [0.5 + dx, dy, 0.35 + dz];
                    assert!(inside(arm, p), "{arm}: hand-over place {p:?}");
                }
            }
        }
    }
    assert!(inside("left", [0.24, 0.32, 0.48]) && inside("right", [0.24, -0.32, 0.48]));
    assert!(twin.limits.max_speed <= 0.4 && twin.limits.max_speed > 0.25);
}

/// `[grasp]` has documented defaults and refuses what a Franka Hand cannot do.
#[test]
fn grasp_settings_default_and_are_checked() {
    let g = dynamac_safety::GraspConfig::default();
    assert_eq!(
        (g.width, g.epsilon_inner, g.epsilon_outer),
        (0.0, 0.005, 0.08)
    );
    assert_eq!((g.speed, g.force), (0.1, 50.0));
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("s.toml");
    std::fs::write(&path, "[grasp]\nforce = 500.0\n").expect("write");
    let e = SafetyConfig::load(&path).expect_err("too strong");
    assert!(e.to_string().contains("grasp.force"), "{e}");
    assert!(e.to_string().contains("s.toml"), "{e}");
}
