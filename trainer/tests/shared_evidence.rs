#![allow(clippy::unwrap_used)]
//! Frames that carry the same information share its precision (`FrameModel::shared_by`):
//! found where the data make them copies, absent where they do not, and at run time the
//! same as following one of them with the full precision.

mod common;

use std::collections::BTreeMap;

use common::*;
use dynamac_core::pose::Pose;
use dynamac_trainer::{
    FrameKind, Method, Model, Observation, Overrides, Policy, PolicyOptions, TrainConfig, train,
};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn place(rng: &mut ChaCha8Rng) -> Pose {
    p(
        rng.random_range(0.3..0.6),
        rng.random_range(-0.3..0.3),
        0.02,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.6..0.6)),
    )
}

const HOME: (f64, f64, f64) = (0.35, 0.0, 0.45);

/// Pick-and-place demos; `at_home`: every demo starts exactly at the home pose.
fn fit(at_home: bool, n: usize) -> Model {
    let home = p(HOME.0, HOME.1, HOME.2, down(0.0));
    let ds = dataset("pick_place", n, 11, |rng| {
        let (cube, goal) = (place(rng), place(rng));
        if at_home {
            pick_place_from(rng, home, cube, goal, 0.002, 0.0)
        } else {
            pick_place_in(rng, cube, goal, 0.002)
        }
    });
    train(
        &ds,
        &TrainConfig::for_method(Method::Dynamac),
        &Overrides::default(),
    )
    .unwrap()
    .0
}

fn shares(model: &Model, skill: usize) -> BTreeMap<String, (bool, u32)> {
    model.arms[0].skills[skill]
        .frames
        .iter()
        .map(|f| (f.name.clone(), (f.selected, f.shared_by)))
        .collect()
}

/// Whether the selected world and start-pose frames of `skill` share, and with how many.
fn world_and_start(model: &Model, skill: usize) -> Option<(u32, u32)> {
    let s = shares(model, skill);
    let (w, v) = (s.get("world")?, s.get("arm_ee@skill0")?);
    (w.0 && v.0).then_some((w.1, v.1))
}

#[test]
fn the_world_and_the_start_pose_share_where_every_demo_starts_at_home() {
    let m = fit(true, 3);
    let s0 = shares(&m, 0);
    assert_eq!(world_and_start(&m, 0), Some((2, 2)), "{s0:?}");
    assert_eq!(s0["cube"].1, 1, "{s0:?}");
    // The start pose is a fixed frame here, the world's copy in every skill.
    for k in 0..m.arms[0].skills.len() {
        if let Some(pair) = world_and_start(&m, k) {
            assert_eq!(pair, (2, 2), "skill {k}: {:?}", shares(&m, k));
        }
    }
    // After the release the cube lies exactly on the goal in every demo: one frame to the
    // data, shared (and only if both are followed).
    let last = m.arms[0].skills.len() - 1;
    let s = shares(&m, last);
    if s["cube"].0 && s["goal"].0 {
        assert_eq!((s["cube"].1, s["goal"].1), (2, 2), "{s:?}");
    }
    // The file keeps the field, and reads back the same model.
    let text = serde_json::to_string(&m).unwrap();
    assert!(text.contains("\"shared_by\":2"), "written");
    assert_eq!(Model::from_json("m", &text).unwrap(), m);
}

#[test]
fn the_world_and_the_start_pose_do_not_share_where_the_demos_start_apart() {
    let m = fit(false, 3);
    for k in 0..m.arms[0].skills.len() {
        let s = shares(&m, k);
        for (name, (_, n)) in &s {
            if !["cube", "goal"].contains(&name.as_str()) {
                assert_eq!(*n, 1, "skill {k}: {s:?}");
            }
        }
    }
}

#[test]
fn two_copies_at_half_precision_step_like_one_at_full_precision() {
    let shared = fit(true, 3);
    // The same model following the world alone where it shared with the start pose.
    let mut single = shared.clone();
    for f in &mut single.arms[0].skills[0].frames {
        if f.kind == FrameKind::Virtual {
            f.selected = false;
            f.steps.clear();
            f.shared_by = 1;
        } else if f.shared_by == 2 {
            f.shared_by = 1;
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (cube, goal) = (place(&mut rng), place(&mut rng));
    let obs = Observation {
        ee: BTreeMap::from([("arm".to_string(), p(HOME.0, HOME.1, HOME.2, down(0.0)))]),
        frames: BTreeMap::from([
            ("cube".to_string(), cube),
            ("goal".to_string(), goal),
            (
                "distractor".to_string(),
                p(0.5, 0.3, 0.0, UnitQuaternion::identity()),
            ),
        ]),
    };
    let opts = PolicyOptions {
        wait_when_lagging: None,
        settle_before_gripper: None,
        ..PolicyOptions::default()
    };
    let (mut a, mut b) = (
        Policy::new(&shared, opts).unwrap(),
        Policy::new(&single, opts).unwrap(),
    );
    a.reset(&obs).unwrap();
    b.reset(&obs).unwrap();
    let n = shared.arms[0].skills[0].n_steps;
    let mut moved = 0.0f64;
    for _ in 0..n {
        let (ca, cb) = (&a.step(&obs).unwrap()["arm"], &b.step(&obs).unwrap()["arm"]);
        let (dp, dr) = dynamac_core::pose::distance(&ca.target, &cb.target);
        assert!(dp < 1e-9 && dr < 1e-9, "step {}: {dp} m, {dr} rad", ca.step);
        moved = moved.max(dynamac_core::pose::distance(&ca.target, &obs.ee["arm"]).0);
    }
    assert!(moved > 0.05, "the skill moves ({moved} m)");
}

#[test]
fn a_share_that_no_selection_explains_is_refused_naming_the_field() {
    let m = fit(true, 3);
    for bad in [0, 99] {
        let mut b = m.clone();
        b.arms[0].skills[0].frames[0].shared_by = bad;
        let e = Model::from_json("m.json", &serde_json::to_string(&b).unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("arms[0].skills[0].frames[0].shared_by"), "{e}");
    }
}
