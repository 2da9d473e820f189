#![allow(clippy::unwrap_used)]
//! The behaviours DynaMAC exists for, on synthetic demos (see `common`).

mod common;

use std::collections::BTreeMap;

use common::*;
use dynamac_core::pose::{self, Pose};
use dynamac_trainer::{
    Method, Model, Observation, Overrides, Policy, PolicyOptions, TrainConfig, train,
};
use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn fit(ds: &dynamac_core::Dataset, m: Method) -> (Model, dynamac_trainer::TrainReport) {
    train(ds, &TrainConfig::for_method(m), &Overrides::default()).expect("training")
}

struct Run {
    world: MiniWorld,
    /// End-effector pose per step, with the skill that commanded it.
    trace: Vec<(usize, Pose)>,
}

fn run(model: &Model, cube: Pose, goal: Pose) -> Run {
    let mut policy = Policy::new(model, PolicyOptions::default()).expect("policy");
    let mut world = MiniWorld {
        ee: p(0.35, 0.0, 0.45, down(0.0)),
        cube,
        held: None,
        speed: 0.5,
    };
    let obs = |w: &MiniWorld| Observation {
        ee: BTreeMap::from([("arm".to_string(), w.ee)]),
        frames: BTreeMap::from([
            ("cube".to_string(), w.cube),
            ("goal".to_string(), goal),
            (
                "distractor".to_string(),
                p(0.5, 0.3, 0.0, UnitQuaternion::identity()),
            ),
        ]),
    };
    policy.reset(&obs(&world)).expect("reset");
    let mut trace = Vec::new();
    for _ in 0..600 {
        let cmds = policy.step(&obs(&world)).expect("step");
        let cmd = &cmds["arm"];
        world.step(&cmd.target, cmd.gripper, 0.05);
        trace.push((cmd.skill, world.ee));
        if cmd.finished {
            break;
        }
    }
    Run { world, trace }
}

fn scene(seed: u64) -> (Pose, Pose) {
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (
        p(
            rng.random_range(0.3..0.6),
            rng.random_range(-0.2..0.2),
            0.02,
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.5..0.5)),
        ),
        p(
            rng.random_range(0.3..0.6),
            rng.random_range(-0.3..0.3),
            0.02,
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.5..0.5)),
        ),
    )
}

#[test]
fn grasped_object_is_linked_exactly_in_the_post_grasp_skill() {
    let ds = dataset("pick_place", 5, 1, |r| pick_place(r, 0.003));
    let (_, report) = fit(&ds, Method::Dynamac);
    let arm = report.arm("arm").expect("arm");
    assert_eq!(
        arm.skills.len(),
        3,
        "approach, carry, retreat:\n{}",
        report.summary()
    );
    let linked: Vec<Vec<&str>> = arm.skills.iter().map(|s| s.linked()).collect();
    assert_eq!(
        linked,
        vec![vec![], vec!["cube"], vec![]],
        "{}",
        report.summary()
    );
    // Both signals see it while carrying.
    let ev = arm.skills[1]
        .frame("cube")
        .and_then(|f| f.evidence.clone())
        .expect("evidence");
    assert!(ev.co_motion_link, "co-motion: {ev:?}");
    // Before the grasp and after the release the approach and retreat are as precise
    // relative to the cube as carrying it (both inherit the grasp's spread), but the cube does
    // not move there, so neither signal calls it a link.
    for k in [0, 2] {
        let ev = arm.skills[k]
            .frame("cube")
            .and_then(|f| f.evidence.clone())
            .expect("evidence");
        assert!(
            !ev.precision_link && !ev.co_motion_link && ev.frame_moving_fraction == 0.0,
            "skill {k}: {ev:?}"
        );
    }
}

#[test]
fn vanilla_dynamic_fusion_collapses_after_the_grasp_and_dynamac_does_not() {
    // Grasps that repeat within 0.3 mm make the held object's stream dominate the product.
    let ds = dataset("pick_place", 5, 2, |r| pick_place(r, 0.0003));
    let (dyna, _) = fit(&ds, Method::Dynamac);
    let (vanilla, rep) = fit(&ds, Method::VanillaDynamic);
    assert!(
        rep.arm("arm").expect("arm").skills[1]
            .frame("cube")
            .expect("cube")
            .selected(),
        "vanilla keeps the cube stream"
    );
    let (cube, goal) = scene(77);
    // Horizontal travel in the first half of the post-grasp skill (the transport, before the
    // goal's stream becomes precise near the place pose). The lift still happens in vanilla:
    // the goal stream is precise in height (the demos lift to one height), and with a diagonal
    // covariance it wins that axis; the held cube's stream wins x and y and pins them.
    let travel_in_skill = |r: &Run, k: usize| {
        let pts: Vec<&Pose> = r
            .trace
            .iter()
            .filter(|(s, _)| *s == k)
            .map(|(_, p)| p)
            .collect();
        pts[..pts.len() / 2]
            .windows(2)
            .map(|w| {
                (w[1].translation.vector - w[0].translation.vector)
                    .xy()
                    .norm()
            })
            .sum::<f64>()
    };
    let v = run(&vanilla, cube, goal);
    let d = run(&dyna, cube, goal);
    let v_travel = travel_in_skill(&v, 1);
    let d_travel = travel_in_skill(&d, 1);
    let d_err = (d.world.cube.translation.vector - goal.translation.vector).norm();
    let v_err = (v.world.cube.translation.vector - goal.translation.vector).norm();
    eprintln!(
        "vanilla: travel {v_travel:.3} m, cube error {v_err:.3} m; dynamac: travel {d_travel:.3} m, error {d_err:.4} m"
    );
    assert!(
        v_travel < 0.01,
        "vanilla should stop moving after the grasp, travelled {v_travel} m"
    );
    assert!(
        d_travel > 0.1,
        "DynaMAC carries the cube, travelled {d_travel} m"
    );
    assert!(
        d_err < 0.015,
        "DynaMAC places within 1.5 cm, error {d_err} m"
    );
    // Recorded, not asserted: in this perfectly tracking world vanilla recovers once the goal's
    // stream dominates near the place pose (v_err), i.e. the collapse costs time, not always
    // the task; the benchmark measures what it costs under a time limit.
    let _ = v_err;
}

#[test]
fn static_pick_and_place_agrees_with_the_static_frame_ablation() {
    let ds = dataset("pick_place", 5, 3, |r| pick_place(r, 0.003));
    let (dyna, _) = fit(&ds, Method::Dynamac);
    let (stat, _) = fit(&ds, Method::StaticFrames);
    let mut worst_place: f64 = 0.0;
    let mut worst_traj: f64 = 0.0;
    for seed in 0..10 {
        let (cube, goal) = scene(100 + seed);
        let a = run(&dyna, cube, goal);
        let b = run(&stat, cube, goal);
        for r in [&a, &b] {
            let e = (r.world.cube.translation.vector - goal.translation.vector).norm();
            eprintln!(
                "seed {seed}: error {e:.4}, held {:?}, steps {}",
                r.world.held.is_some(),
                r.trace.len()
            );
            assert!(
                e < 0.015 && r.world.held.is_none(),
                "placed within 1.5 cm and released: error {e} m (seed {seed})"
            );
        }
        worst_place = worst_place
            .max((a.world.cube.translation.vector - b.world.cube.translation.vector).norm());
        for ((_, x), (_, y)) in a.trace.iter().zip(&b.trace) {
            worst_traj = worst_traj.max(pose::distance(x, y).0);
        }
    }
    eprintln!(
        "largest place-pose deviation {worst_place:.4} m, largest trajectory deviation {worst_traj:.4} m"
    );
    assert!(
        worst_place < 0.005,
        "place poses agree within 5 mm: {worst_place} m"
    );
}

#[test]
fn receiving_arm_follows_the_other_arm_in_a_randomised_handover() {
    let ds = dataset("handover", 5, 4, |r| handover(r, 0.003));
    let (_, report) = fit(&ds, Method::Dynamac);
    let right = report.arm("right").expect("right");
    let approach = &right.skills[0];
    assert!(
        approach.selected().contains(&"left_ee"),
        "right approach selects left_ee:\n{}",
        report.summary()
    );
    // And the cube, held by the right arm afterwards, is linked there.
    assert!(
        right.skills[1].linked().contains(&"cube"),
        "{}",
        report.summary()
    );
}
