#![allow(clippy::unwrap_used)]
//! What the policy decides at a skill start when nothing but the arm itself decides it.

mod common;

use std::collections::BTreeMap;

use common::*;
use dynamac_core::pose::Pose;
use dynamac_trainer::hand::Hand;
use dynamac_trainer::{
    FrameKind, Method, Model, Observation, Overrides, Policy, PolicyOptions, TrainConfig, train,
};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A pick-and-place model whose first skill follows only its own virtual frame, with open
/// jaws that are the same after a half turn: every offset then asks for the same wrist turn.
fn virtual_only() -> Model {
    let ds = dataset("pick_place", 3, 3, |rng| pick_place(rng, 0.002));
    let mut m = train(
        &ds,
        &TrainConfig::for_method(Method::Dynamac),
        &Overrides::default(),
    )
    .unwrap()
    .0;
    let s0 = &mut m.arms[0].skills[0];
    s0.hand = Hand::Jaws { fold: 2 };
    for f in &mut s0.frames {
        if f.kind != FrameKind::Virtual {
            f.selected = false;
            f.steps.clear();
            f.shared_by = 1;
        } else {
            assert!(f.selected, "the start pose is followed");
            f.shared_by = 1;
        }
    }
    m
}

#[test]
fn jaws_that_nothing_turns_stay_as_they_are() {
    let m = virtual_only();
    let s0 = &m.arms[0].skills[0];
    let steps = &s0
        .frames
        .iter()
        .find(|f| f.kind == FrameKind::Virtual)
        .unwrap()
        .steps;
    let last: Pose = steps[steps.len() - 1].mean.try_into().unwrap();
    assert!(last.rotation.angle() > 0.1, "the skill turns the wrist");
    let opts = PolicyOptions {
        wait_when_lagging: None,
        settle_before_gripper: None,
        ..PolicyOptions::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..20 {
        let yaw = rng.random_range(-3.0..3.0);
        let ee = p(0.35, 0.0, 0.45, down(0.0))
            * Pose::from_parts(
                Vector3::zeros().into(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            );
        let obs = Observation {
            ee: BTreeMap::from([("arm".to_string(), ee)]),
            frames: BTreeMap::from([
                (
                    "cube".to_string(),
                    p(0.5, 0.0, 0.02, UnitQuaternion::identity()),
                ),
                (
                    "goal".to_string(),
                    p(0.4, 0.2, 0.02, UnitQuaternion::identity()),
                ),
                (
                    "distractor".to_string(),
                    p(0.5, 0.3, 0.0, UnitQuaternion::identity()),
                ),
            ]),
        };
        let mut policy = Policy::new(&m, opts).unwrap();
        policy.reset(&obs).unwrap();
        let mut c = policy.step(&obs).unwrap()["arm"].clone();
        while c.step + 1 < s0.n_steps {
            c = policy.step(&obs).unwrap()["arm"].clone();
            assert_eq!(c.skill, 0);
        }
        // The half-turned twin would end the skill turned by the same angle about another
        // axis; the jaws stay as they are and the skill ends where the demos' motion ends.
        let (dp, dr) = dynamac_core::pose::distance(&c.target, &(ee * last));
        assert!(dp < 1e-6 && dr < 1e-6, "yaw {yaw}: {dp} m, {dr} rad");
    }
}
