//! World mechanics: the controller respects its limits and converges, grasps need
//! proximity, held objects follow the gripper, released ones settle.

// Tests may unwrap: a panic with the value is the clearest failure report.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;

use dynamac_core::pose::pose;
use dynamac_sim::geometry::{Aabb, down, yaw_pose};
use dynamac_sim::world::{Arm, Object, Site, Symmetry};
use dynamac_sim::{ArmCommand, DT, GRIPPER_OPEN, World};
use nalgebra::Vector3;

fn world_with_cube() -> World {
    let mut w = World::new();
    let home = pose(Vector3::new(0.4, 0.0, 0.3), down(0.0));
    w.add_arm(Arm::new(
        "arm",
        home,
        Aabb::new([0.0, -1.0, 0.0], [1.0, 1.0, 1.0]),
    ));
    let site = Site::new(pose(Vector3::zeros(), down(0.0)), Symmetry::Fold(4));
    w.add_object(Object::rigid(
        "cube",
        yaw_pose(0.5, 0.1, 0.025, 0.3),
        vec![site],
        0.05,
    ));
    w
}

fn command(w: &mut World, p: Vector3<f64>, yaw: f64, gripper: f64) {
    let c = ArmCommand {
        target: pose(p, down(yaw)),
        gripper,
    };
    w.command(&BTreeMap::from([("arm".to_string(), c)]));
}

#[test]
fn controller_respects_speed_limit_and_converges() {
    let mut w = world_with_cube();
    let goal = Vector3::new(0.7, -0.3, 0.1);
    command(&mut w, goal, 0.5, GRIPPER_OPEN);
    let mut prev = w.ee("arm").unwrap().translation.vector;
    for _ in 0..300 {
        w.step();
        let p = w.ee("arm").unwrap().translation.vector;
        assert!((p - prev).norm() / DT <= 0.5 + 1e-9);
        prev = p;
    }
    let ee = w.ee("arm").unwrap();
    assert!((ee.translation.vector - goal).norm() < 1e-3);
    assert!(ee.rotation.angle_to(&down(0.5)) < 1e-3);
}

#[test]
fn targets_are_clamped_to_the_workspace() {
    let mut w = world_with_cube();
    command(&mut w, Vector3::new(3.0, 0.0, -1.0), 0.0, GRIPPER_OPEN);
    for _ in 0..600 {
        w.step();
    }
    let p = w.ee("arm").unwrap().translation.vector;
    assert!((p - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-3, "{p:?}");
}

#[test]
fn closing_away_from_a_site_grasps_nothing() {
    let mut w = world_with_cube();
    command(&mut w, Vector3::new(0.5, 0.13, 0.025), 0.3, 0.0);
    for _ in 0..200 {
        w.step();
    }
    assert!(!w.is_held("cube"));
    // Reaching the site with closed jaws still grasps nothing until they reopen.
    command(&mut w, Vector3::new(0.5, 0.1, 0.025), 0.3, 0.0);
    for _ in 0..200 {
        w.step();
    }
    assert!(!w.is_held("cube"));
}

#[test]
fn grasp_carry_and_release_drops_to_the_table() {
    let mut w = world_with_cube();
    command(
        &mut w,
        Vector3::new(0.5, 0.1, 0.025),
        0.3 + std::f64::consts::FRAC_PI_2,
        GRIPPER_OPEN,
    );
    for _ in 0..200 {
        w.step();
    }
    command(
        &mut w,
        Vector3::new(0.5, 0.1, 0.025),
        0.3 + std::f64::consts::FRAC_PI_2,
        0.0,
    );
    for _ in 0..50 {
        w.step();
    }
    assert_eq!(w.holders("cube"), ["arm"]);
    assert!(
        (w.arms["arm"].opening - 0.05).abs() < 1e-9,
        "jaws stop at the cube"
    );
    command(&mut w, Vector3::new(0.3, -0.2, 0.3), 0.0, 0.0);
    for _ in 0..200 {
        w.step();
    }
    let cube = w.object_pose("cube").unwrap().translation.vector;
    assert!(
        (cube - Vector3::new(0.3, -0.2, 0.3)).norm() < 0.01,
        "{cube:?}"
    );
    command(&mut w, Vector3::new(0.3, -0.2, 0.3), 0.0, GRIPPER_OPEN);
    w.step();
    assert!(!w.is_held("cube"));
    let cube = w.object_pose("cube").unwrap().translation.vector;
    assert!((cube.z - 0.025).abs() < 1e-12 && (cube.x - 0.3).abs() < 0.01);
    assert_eq!(w.events.len(), 2);
}
