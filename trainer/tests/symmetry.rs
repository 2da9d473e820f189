//! Symmetric objects: demos that grasp a 2-fold symmetric cube from either side are aligned
//! in training, and the policy picks the side at run time.
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;

use common::*;
use dynamac_core::pose::Pose;
use dynamac_trainer::{Model, Observation, Overrides, Policy, PolicyOptions, TrainConfig, train};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn demos() -> dynamac_core::Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let demos = (0..6)
        .map(|i| {
            let cube = p(
                rng.random_range(0.3..0.6),
                rng.random_range(-0.2..0.2),
                0.02,
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.5..0.5)),
            );
            let goal = p(
                rng.random_range(0.3..0.6),
                rng.random_range(-0.3..0.3),
                0.02,
                UnitQuaternion::identity(),
            );
            // Every other demo grasps the cube from its other side.
            pick_place_yaw(
                &mut rng,
                cube,
                goal,
                0.002,
                if i % 2 == 1 {
                    std::f64::consts::PI
                } else {
                    0.0
                },
            )
        })
        .collect();
    dynamac_core::Dataset {
        task: "sym".into(),
        rate_hz: 20.0,
        demos,
    }
}

/// The commanded grasp: the end-effector pose at the last step of the approach skill, for a
/// cube at `cube`, and its yaw error to the nearer of the cube's two grasp sides.
fn grasp_yaw_error(model: &Model, cube: Pose) -> f64 {
    let mut policy = Policy::new(
        model,
        PolicyOptions {
            wait_when_lagging: None,
            ..PolicyOptions::default()
        },
    )
    .unwrap();
    let obs = Observation {
        ee: BTreeMap::from([("arm".to_string(), p(0.35, 0.0, 0.45, down(0.0)))]),
        frames: BTreeMap::from([
            ("cube".to_string(), cube),
            (
                "goal".to_string(),
                p(0.5, 0.0, 0.02, UnitQuaternion::identity()),
            ),
            (
                "distractor".to_string(),
                p(0.5, 0.3, 0.0, UnitQuaternion::identity()),
            ),
        ]),
    };
    policy.reset(&obs).unwrap();
    let mut last = None;
    for _ in 0..400 {
        let c = policy.step(&obs).unwrap();
        let c = &c["arm"];
        if c.skill > 0 {
            break;
        }
        last = Some(c.target);
    }
    let t = last.unwrap();
    [0.0, std::f64::consts::PI]
        .iter()
        .map(|y| {
            (cube * p(0.0, 0.0, 0.0, down(*y)))
                .rotation
                .angle_to(&t.rotation)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn symmetric_grasps_are_aligned_and_chosen() {
    let ds = demos();
    let (plain, plain_report) = train(&ds, &TrainConfig::default(), &Overrides::default()).unwrap();
    let cfg = TrainConfig {
        symmetries: BTreeMap::from([("cube".to_string(), 2)]),
        ..TrainConfig::default()
    };
    let (sym, report) = train(&ds, &cfg, &Overrides::default()).unwrap();
    let m_plain = &plain_report.arm("arm").unwrap().skills[0]
        .frame("cube")
        .unwrap()
        .m_curve;
    let m_sym = &report.arm("arm").unwrap().skills[0]
        .frame("cube")
        .unwrap()
        .m_curve;
    let last = m_sym.len() - 1;
    assert!(
        m_sym[last] < 0.5 * m_plain[last],
        "aligned demos agree at the grasp: M {} vs {}",
        m_sym[last],
        m_plain[last]
    );
    let cube = p(
        0.45,
        0.05,
        0.02,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
    );
    let e_plain = grasp_yaw_error(&plain, cube);
    let e_sym = grasp_yaw_error(&sym, cube);
    eprintln!(
        "M at the grasp {:.4} (symmetric) vs {:.4}; grasp yaw error {e_sym:.3} vs {e_plain:.3} rad",
        m_sym[last], m_plain[last]
    );
    assert!(
        e_sym < 0.1,
        "the policy grasps one of the cube's sides: {e_sym} rad off"
    );
    assert!(
        e_plain > 0.3,
        "without symmetry the two sides average into neither: {e_plain} rad off"
    );
    // The model file carries the symmetry and reloads.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.json");
    sym.save(&path).unwrap();
    assert_eq!(Model::load(&path).unwrap(), sym);
}

/// Where the marker stands for a cube at `cube`: 12 cm out along the cube's grasped side,
/// turned by `turn` about the cube's vertical axis.
fn marker(cube: &Pose, turn: f64) -> Pose {
    cube * p(
        0.12,
        0.0,
        0.0,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn),
    )
}

#[test]
fn a_symmetric_frame_turns_when_the_frame_that_tells_its_sides_apart_moves() {
    // A four-fold cube, always grasped at the side a marker stands by: at the skill's start
    // the marker stands by another side and the cube's turn is chosen to agree with it;
    // then the marker is moved to the side the demos grasped, and the grasp must follow.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let demos = (0..6)
        .map(|_| {
            let cube = p(
                rng.random_range(0.35..0.55),
                rng.random_range(-0.15..0.15),
                0.02,
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.6..0.6)),
            );
            let goal = p(0.45, -0.3, 0.02, UnitQuaternion::identity());
            let mut d = pick_place_yaw(&mut rng, cube, goal, 0.001, 0.0);
            let track = d.frames.remove("distractor").unwrap();
            let m = marker(&cube, 0.0);
            d.frames.insert(
                "marker".into(),
                dynamac_core::PoseTrack::new("marker", track.t.clone(), vec![m; track.t.len()])
                    .unwrap(),
            );
            d
        })
        .collect();
    let ds = dynamac_core::Dataset {
        task: "sym4".into(),
        rate_hz: 20.0,
        demos,
    };
    let cfg = TrainConfig {
        symmetries: BTreeMap::from([("cube".to_string(), 4)]),
        ..TrainConfig::default()
    };
    let (model, _) = train(&ds, &cfg, &Overrides::default()).unwrap();
    let s0 = &model.arms[0].skills[0];
    for name in ["cube", "marker"] {
        assert!(
            s0.frames.iter().any(|f| f.name == name && f.selected),
            "the approach follows {name}"
        );
    }
    let cube = p(
        0.45,
        0.05,
        0.02,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2),
    );
    let obs = |m: Pose| Observation {
        ee: BTreeMap::from([("arm".to_string(), p(0.35, 0.0, 0.45, down(0.0)))]),
        frames: BTreeMap::from([
            ("cube".to_string(), cube),
            ("marker".to_string(), m),
            (
                "goal".to_string(),
                p(0.45, -0.3, 0.02, UnitQuaternion::identity()),
            ),
        ]),
    };
    let mut policy = Policy::new(
        &model,
        PolicyOptions {
            wait_when_lagging: None,
            ..PolicyOptions::default()
        },
    )
    .unwrap();
    let early = obs(marker(&cube, std::f64::consts::FRAC_PI_2));
    policy.reset(&early).unwrap();
    policy.step(&early).unwrap();
    let late = obs(marker(&cube, 0.0));
    let mut last = None;
    for _ in 0..400 {
        let c = &policy.step(&late).unwrap()["arm"];
        if c.skill > 0 {
            break;
        }
        last = Some(c.target);
    }
    let t = last.unwrap();
    let err = (cube * p(0.0, 0.0, 0.0, down(0.0)))
        .rotation
        .angle_to(&t.rotation);
    assert!(
        err < 0.1,
        "the grasp follows the side the marker now stands by: {err:.3} rad off"
    );
}
