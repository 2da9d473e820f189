//! Another arm's frame is as symmetric as its jaws: an arm taught relative to a hand that was
//! a half turn round in one demo keeps one tight stream in that hand's frame.
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;

use common::*;
use dynamac_core::pose::{self, Pose};
use dynamac_core::{ArmTrack, Dataset, Demonstration, PoseTrack, ScalarTrack};
use dynamac_trainer::{Model, Overrides, TrainConfig, train};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The left hand, jaws closed throughout (so its own training turns nothing), goes to a spot
/// and stays; in demo `turned` it points there a half turn round, which its jaws cannot tell.
/// The right hand comes to a fixed pose beside the left's jaws, taught from the right's side
/// whichever way round the left stands, and closes.
fn demo(rng: &mut ChaCha8Rng, turned: bool) -> Demonstration {
    let spot = Vector3::new(
        0.45 + rng.random_range(-0.1..0.1),
        rng.random_range(-0.1..0.1),
        0.3 + rng.random_range(-0.05..0.05),
    );
    let yaw = rng.random_range(-0.2..0.2);
    let left_at = pose::pose(spot, down(yaw));
    let left_seen = pose::pose(
        spot,
        down(yaw + if turned { std::f64::consts::PI } else { 0.0 }),
    );
    let side = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
    let right_at = left_at * p(0.0, 0.05, 0.0, side) * jitter(rng, 0.001, 0.005);
    let right_pre = left_at * p(0.0, 0.15, 0.0, side);
    let l_start = p(0.3, 0.3, 0.4, down(0.0));
    let r_start = p(0.3, -0.3, 0.4, down(0.0));
    let lk = Keys(vec![
        (0.0, l_start, 0.0),
        (2.0, left_seen, 0.0),
        (6.5, left_seen, 0.0),
    ]);
    let rk = Keys(vec![
        (0.0, r_start, OPEN),
        (2.0, r_start, OPEN),
        (3.5, right_pre, OPEN),
        (4.5, right_at, OPEN),
        (4.8, right_at, OPEN),
        (5.2, right_at, 0.0),
        (6.5, right_at, 0.0),
    ]);
    let n = (6.5 * RATE) as usize + 1;
    let ts: Vec<f64> = (0..n).map(|i| i as f64 / RATE).collect();
    let track = |k: &Keys, name: &str| {
        let (ee, g): (Vec<Pose>, Vec<f64>) = ts.iter().map(|t| k.at(*t)).unzip();
        ArmTrack {
            ee: PoseTrack::new(name, ts.clone(), ee).unwrap(),
            gripper: ScalarTrack {
                t: ts.clone(),
                v: g,
            },
        }
    };
    Demonstration {
        arms: BTreeMap::from([
            ("left".to_string(), track(&lk, "l")),
            ("right".to_string(), track(&rk, "r")),
        ]),
        frames: BTreeMap::new(),
        ground_truth: None,
    }
}

/// The right's approach: its stream in the left's frame, the largest rotation std where it ends
/// (rad), if selected.
fn spread_in_left_frame(model: &Model) -> Option<f64> {
    let right = model.arms.iter().find(|a| a.name == "right").unwrap();
    let f = right.skills[0]
        .frames
        .iter()
        .find(|f| f.name == "left_ee" && f.selected)?;
    let cov = f.steps.last().unwrap().cov;
    Some((3..6).map(|i| cov[i][i].sqrt()).fold(0.0, f64::max))
}

#[test]
fn a_half_turn_of_the_other_hand_does_not_spread_the_stream_in_its_frame() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let ds = Dataset {
        task: "beside".into(),
        rate_hz: 20.0,
        demos: (0..5).map(|i| demo(&mut rng, i == 2)).collect(),
    };
    let train_with = |jaws| {
        let cfg = TrainConfig {
            jaw_symmetry: jaws,
            ..TrainConfig::default()
        };
        train(&ds, &cfg, &Overrides::default()).unwrap().0
    };
    let symmetric = train_with(2);
    let spread = spread_in_left_frame(&symmetric).expect("the approach follows the left hand");
    assert!(
        spread < 0.05,
        "aligned by the left's half turn: {spread:.3} rad"
    );
    let right = symmetric.arms.iter().find(|a| a.name == "right").unwrap();
    assert_eq!(
        right.skills[0]
            .frames
            .iter()
            .find(|f| f.name == "left_ee")
            .and_then(|f| f.symmetry),
        Some(2),
        "and turned at run time as the left's jaws are"
    );
    // Declared rigid, the same demos spread by the half turn.
    let rigid = spread_in_left_frame(&train_with(1)).unwrap_or(f64::INFINITY);
    assert!(rigid > 0.3, "without the jaws' symmetry: {rigid:.3} rad");
}
