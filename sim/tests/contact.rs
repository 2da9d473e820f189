//! Tool contact: a held sponge wipes only at table height, a held brush pushes the dust and
//! the pan collects it only through its lip while on the table, and a drawer carries what
//! rests in it.

// Tests may unwrap: a panic with the value is the clearest failure report.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use dynamac_sim::geometry::yaw_pose;
use dynamac_sim::world::Hold;
use dynamac_sim::{ArmCommand, GRIPPER_OPEN, World, task};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn world(name: &str, seed: u64) -> World {
    let t = task(name).unwrap();
    let c = t
        .sample_config(&mut ChaCha8Rng::seed_from_u64(seed))
        .unwrap();
    t.build_world(&c).unwrap()
}

/// Makes `arm` hold `object` where both are now (as a grasp would), gripper closed.
fn attach(w: &mut World, arm: &str, object: &str) {
    let ee = w.ee(arm).unwrap();
    let o = w.objects.get_mut(object).unwrap();
    o.holders.push(Hold {
        arm: arm.into(),
        rel: ee.inv_mul(&o.grasp_frame()),
    });
    o.support = None;
    w.arms.get_mut(arm).unwrap().holding = Some(object.into());
    drive(w, arm, ee, 0.0, 1);
}

/// Commands `arm` to `target` with `gripper` and simulates `steps` physics steps.
fn drive(w: &mut World, arm: &str, target: Pose, gripper: f64, steps: usize) {
    w.command(&BTreeMap::from([(
        arm.to_string(),
        ArmCommand { target, gripper },
    )]));
    for _ in 0..steps {
        w.step();
    }
}

/// The end-effector pose that puts the object `arm` holds at `goal`.
fn ee_for(w: &World, arm: &str, goal: Pose) -> Pose {
    let name = w.arms[arm].holding.clone().unwrap();
    let rel = w.objects[&name]
        .holders
        .iter()
        .find(|h| h.arm == arm)
        .unwrap()
        .rel;
    goal * rel.inverse()
}

/// Moves the object `arm` holds to `goal` in small commanded steps, so pushes act along the
/// whole way.
fn carry(w: &mut World, arm: &str, goal: Pose) {
    let name = w.arms[arm].holding.clone().unwrap();
    let from = w.object_pose(&name).unwrap();
    for k in 1..=40 {
        let p = dynamac_sim::geometry::interpolate(&from, &goal, f64::from(k) / 40.0);
        drive(w, arm, ee_for(w, arm, p), 0.0, 10);
    }
    drive(w, arm, ee_for(w, arm, goal), 0.0, 100);
}

#[test]
fn sponge_wipes_only_when_held_at_table_height() {
    let mut w = world("wipe_desk", 1);
    let dirt0 = w.object_pose("dirt0").unwrap().translation.vector;
    let sponge = w.object_pose("sponge").unwrap();
    let on = |p: Vector3<f64>, z: f64| pose(Vector3::new(p.x, p.y, z), sponge.rotation);
    // Lying on a spot (the scene put it there) wipes nothing.
    w.objects.get_mut("sponge").unwrap().pose = on(dirt0, 0.02);
    w.step();
    assert!(w.wipes.iter().all(|m| !m.wiped));
    w.objects.get_mut("sponge").unwrap().pose = sponge;
    attach(&mut w, "arm", "sponge");
    carry(&mut w, "arm", on(sponge.translation.vector, 0.1));
    let dirt1 = w.object_pose("dirt1").unwrap().translation.vector;
    carry(&mut w, "arm", on(dirt1, 0.02 + 0.04));
    assert!(w.wipes.iter().all(|m| !m.wiped), "4 cm above the desk");
    carry(
        &mut w,
        "arm",
        on(dirt1 + Vector3::new(0.015, 0.0, 0.0), 0.02),
    );
    let wiped: Vec<_> = w
        .wipes
        .iter()
        .filter(|m| m.wiped)
        .map(|m| &m.mark)
        .collect();
    assert_eq!(wiped, ["dirt1"]);
    assert!(!task("wipe_desk").unwrap().success(&w));
}

/// The sweep-dust world with the pan resting `lift` above the table in front of the dust
/// (`over` puts it on top of the dust instead) and the held brush behind the dust.
fn sweep(lift: f64, over: bool) -> World {
    let mut w = world("sweep_dust", 2);
    let dust = w.object_pose("dust").unwrap().translation.vector;
    let c = if over {
        dust
    } else {
        dust + Vector3::new(0.0, 0.12, 0.0)
    };
    let half_pi = std::f64::consts::FRAC_PI_2;
    w.objects.get_mut("pan").unwrap().pose = yaw_pose(c.x, c.y, 0.005 + lift, -half_pi);
    let brush = w.object_pose("brush").unwrap();
    let lifted = |y: f64, z: f64| yaw_pose(dust.x, dust.y + y, z, half_pi);
    // Grasp the brush where it lies, then bring it behind the dust facing the pan.
    let site = brush * w.objects["brush"].sites[0].local;
    drive(&mut w, "right", site, GRIPPER_OPEN, 300);
    attach(&mut w, "right", "brush");
    carry(&mut w, "right", lifted(-0.07, 0.06));
    carry(&mut w, "right", lifted(-0.07, 0.01));
    carry(&mut w, "right", lifted(0.07, 0.01));
    w
}

#[test]
fn brush_pushes_dust_into_a_pan_on_the_table_through_its_lip() {
    let collected = |w: &World| {
        w.objects["dust"]
            .support
            .as_ref()
            .is_some_and(|(s, _)| s == "pan")
    };
    let w = sweep(0.0, false);
    assert!(
        collected(&w),
        "{}",
        task("sweep_dust").unwrap().diagnose(&w)
    );
    assert!(task("sweep_dust").unwrap().success(&w));
    let w = sweep(0.05, false);
    assert!(!collected(&w), "a pan in the air catches nothing");
    let w = sweep(0.0, true);
    assert!(
        !collected(&w),
        "a pan set down on the dust does not collect it"
    );
}

#[test]
fn a_bottle_seated_in_the_drawer_rides_with_it() {
    let mut w = world("store_bottle", 3);
    w.objects
        .get_mut("drawer")
        .unwrap()
        .articulation
        .as_mut()
        .unwrap()
        .q = 0.2;
    let bottle = w.object_pose("bottle").unwrap();
    let site = bottle * w.objects["bottle"].sites[0].local;
    drive(&mut w, "right", site, GRIPPER_OPEN, 300);
    attach(&mut w, "right", "bottle");
    let link = w.frame("drawer_handle").unwrap();
    let seat = link * dynamac_sim::geometry::translation(-0.11, 0.0, -0.09);
    let seat = pose(seat.translation.vector, bottle.rotation);
    carry(
        &mut w,
        "right",
        pose(
            seat.translation.vector + Vector3::new(0.0, 0.0, 0.18),
            seat.rotation,
        ),
    );
    carry(&mut w, "right", seat);
    let hold = w.ee("right").unwrap();
    drive(&mut w, "right", hold, GRIPPER_OPEN, 20);
    assert!(!w.is_held("bottle"));
    assert!(task("store_bottle").unwrap().success(&w));
    let before = w.object_pose("bottle").unwrap().translation.vector;
    w.objects
        .get_mut("drawer")
        .unwrap()
        .articulation
        .as_mut()
        .unwrap()
        .q = 0.05;
    w.step();
    let after = w.object_pose("bottle").unwrap().translation.vector;
    assert!(
        ((before - after).norm() - 0.15).abs() < 1e-9,
        "{before:?} {after:?}"
    );
}
