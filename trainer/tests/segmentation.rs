//! Skill segmentation: gripper events, speed minima, human boundaries, and the errors when
//! demos disagree.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use dynamac_core::{ArmTrack, PoseTrack, ScalarTrack};
use dynamac_trainer::SegmentationConfig;
use dynamac_trainer::segment::{
    boundaries_from_times, commanded_closed, gripper_events, segment_arm,
};

/// The arm of `keys` sampled at 20 Hz, gripper always open.
fn open_arm(keys: &Keys) -> ArmTrack {
    let rate = 20.0;
    let n = (keys.end() * rate) as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / rate).collect();
    let poses = t.iter().map(|x| keys.at(*x).0).collect();
    ArmTrack {
        ee: PoseTrack::new("ee", t.clone(), poses).unwrap(),
        gripper: ScalarTrack {
            t,
            v: vec![OPEN; n],
        },
    }
}

/// An arm that moves between three waypoints with a pause at each, gripper always open:
/// `pause` seconds of standstill at the middle waypoint.
fn pausing_arm(pause: f64, stretch: f64) -> ArmTrack {
    let a = p(0.3, 0.0, 0.3, down(0.0));
    let b = p(0.5, 0.1, 0.3, down(0.0));
    let c = p(0.5, -0.2, 0.2, down(0.0));
    let keys = Keys(vec![
        (0.0, a, OPEN),
        (1.5 * stretch, b, OPEN),
        (1.5 * stretch + pause, b, OPEN),
        (3.0 * stretch + pause, c, OPEN),
    ]);
    open_arm(&keys)
}

#[test]
fn speed_minima_split_at_pauses_when_enabled() {
    let shapes = [(0.6, 1.0), (0.8, 1.1), (0.5, 0.9)];
    let arms: Vec<ArmTrack> = shapes.iter().map(|(p, s)| pausing_arm(*p, *s)).collect();
    let tracks: Vec<&ArmTrack> = arms.iter().collect();
    let off = segment_arm("arm", &tracks, 20.0, &SegmentationConfig::default()).unwrap();
    assert!(
        off.iter().all(|b| b.len() == 2),
        "no gripper events, minima off: one skill"
    );
    let cfg = SegmentationConfig {
        speed_minima: true,
        ..SegmentationConfig::default()
    };
    let on = segment_arm("arm", &tracks, 20.0, &cfg).unwrap();
    for ((b, arm), (pause, stretch)) in on.iter().zip(&arms).zip(&shapes) {
        assert_eq!(b.len(), 3, "one interior boundary at the pause: {b:?}");
        let t = arm.ee.t[b[1]];
        // The pause is [1.5·stretch, 1.5·stretch + pause]; min-jerk slows down around it.
        let (lo, hi) = (1.5 * stretch - 0.3, 1.5 * stretch + pause + 0.3);
        assert!(t > lo && t < hi, "boundary at {t} s, pause at {lo}..{hi} s");
    }
}

#[test]
fn gripper_events_settle_and_disagreeing_demos_are_named() {
    // Closes from 0.08 to the object's width 0.05 (not to zero) and opens again.
    let mut v = vec![0.08; 20];
    v.extend((0..6).map(|i| 0.08 - 0.005 * i as f64));
    v.extend(vec![0.05; 20]);
    v.extend((0..6).map(|i| 0.05 + 0.005 * i as f64));
    v.extend(vec![0.08; 20]);
    let ev = gripper_events(&v, &SegmentationConfig::default());
    assert_eq!(ev.len(), 2, "close and open: {ev:?}");
    assert!(
        v[ev[0]] <= 0.0501 && v[ev[1]] >= 0.0799,
        "boundaries where the jaws settle: {ev:?}"
    );

    let a = pausing_arm(0.6, 1.0);
    let mut b = pausing_arm(0.6, 1.0);
    let n = b.gripper.v.len();
    for (i, x) in b.gripper.v.iter_mut().enumerate() {
        if i > n / 3 {
            *x = 0.0;
        }
    }
    let e = segment_arm("left", &[&a, &b], 20.0, &SegmentationConfig::default()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("left") && msg.contains("[0, 1]"), "{msg}");
    // With more demos, the odd one is the one that differs from most, named by its file.
    let e = segment_arm("left", &[&a, &a, &b], 20.0, &SegmentationConfig::default()).unwrap_err();
    let names: Vec<String> = ["0003.mcap", "0004.mcap", "0005.mcap"]
        .map(String::from)
        .into();
    let e = e.with_demo_names(&names);
    assert!(e.to_string().ends_with("; odd: 0005.mcap"), "{e}");
    assert!(
        matches!(&e, dynamac_trainer::TrainError::Segmentation { odd, .. } if odd == &[2]),
        "{e:?}"
    );
}

#[test]
fn human_boundaries_override_and_are_checked() {
    let arms = [pausing_arm(0.6, 1.0), pausing_arm(0.8, 1.1)];
    let tracks: Vec<&ArmTrack> = arms.iter().collect();
    let b = boundaries_from_times("arm", &tracks, &[vec![1.0, 2.0], vec![1.2, 2.5]], 20.0).unwrap();
    assert_eq!(b[0][1..3], [20, 40]);
    assert_eq!(b[1][1..3], [24, 50]);
    assert!(
        boundaries_from_times("arm", &tracks, &[vec![1.0]], 20.0).is_err(),
        "one list per demo"
    );
    assert!(
        boundaries_from_times("arm", &tracks, &[vec![2.0, 1.0], vec![1.0, 2.0]], 20.0).is_err(),
        "increasing"
    );
    assert!(
        boundaries_from_times("arm", &tracks, &[vec![1.0], vec![1.0, 2.0]], 20.0).is_err(),
        "same count"
    );
    assert!(
        boundaries_from_times("arm", &tracks, &[vec![99.0], vec![1.0]], 20.0).is_err(),
        "inside the demo"
    );
}

#[test]
fn a_held_object_that_widens_the_jaws_is_not_a_release() {
    // The twin's StoreItem: jaws close on a 4 cm item, right at `gripper_closed_below`; on the
    // way to the drawer the item turns in the jaws and widens them to 4.9 cm for a while, then
    // the hand lets go at the drawer. One release, at the drawer.
    let mut v = vec![0.08; 10];
    v.extend((1..=8).map(|i| 0.08 - 0.005 * i as f64)); // settles at 0.040
    v.extend(vec![0.0399; 20]);
    v.extend([0.043, 0.048, 0.049, 0.048, 0.046, 0.045, 0.043, 0.041]);
    v.extend(vec![0.041; 10]);
    let release = v.len();
    v.extend((1..=8).map(|i| 0.041 + 0.0049 * i as f64));
    v.extend(vec![0.08; 10]);
    let ev = gripper_events(&v, &SegmentationConfig::default());
    assert_eq!(ev.len(), 2, "close and one release: {ev:?}");
    assert!(
        ev[1] >= release,
        "the release is where the jaws open: {ev:?}"
    );
}

#[test]
fn the_gripper_command_leads_the_measured_opening() {
    // Open for 10 samples, closing over 6 (to an object 5 cm wide), closed for 10, opening.
    let mut v = vec![0.08; 10];
    v.extend((1..=6).map(|i| 0.08 - 0.005 * i as f64));
    v.extend(vec![0.05; 10]);
    v.extend((1..=6).map(|i| 0.05 + 0.005 * i as f64));
    v.extend(vec![0.08; 5]);
    let c = commanded_closed(&v);
    // The midpoint 0.065 is crossed at sample 13; the command flips at the last sample before
    // the jaws move (9: the close was commanded by then).
    assert_eq!(c.iter().position(|x| *x), Some(9), "{c:?}");
    // And opens at the last closed sample before the jaws open (25), not at the crossing.
    assert_eq!(c.iter().rposition(|x| *x), Some(24), "{c:?}");
    assert!(
        commanded_closed(&[0.08; 5]).iter().all(|x| !x),
        "a gripper that never moves stays open"
    );
}

/// An arm that moves for `move_s` seconds and then holds still for `hold` seconds.
fn holding_arm(move_s: f64, hold: f64) -> ArmTrack {
    let keys = Keys(vec![
        (0.0, p(0.3, 0.0, 0.3, down(0.0)), OPEN),
        (move_s, p(0.5, 0.1, 0.2, down(0.0)), OPEN),
        (move_s + hold, p(0.5, 0.1, 0.2, down(0.0)), OPEN),
    ]);
    open_arm(&keys)
}

#[test]
fn a_final_hold_becomes_its_own_skill_when_every_demo_holds() {
    let arms: Vec<ArmTrack> = [(2.0, 2.0), (2.3, 1.6), (1.8, 2.5)]
        .iter()
        .map(|(m, h)| holding_arm(*m, *h))
        .collect();
    let tracks: Vec<&ArmTrack> = arms.iter().collect();
    let b = segment_arm("arm", &tracks, 20.0, &SegmentationConfig::default()).unwrap();
    for ((b, arm), m) in b.iter().zip(&arms).zip([2.0, 2.3, 1.8]) {
        assert_eq!(b.len(), 3, "move, then hold: {b:?}");
        let t = arm.ee.t[b[1]];
        assert!(
            (t - m).abs() < 0.4,
            "hold starts at {t} s, the arm stops at {m} s"
        );
    }
    // One demo that does not hold long enough: no hold skill anywhere.
    let short: Vec<ArmTrack> = [(2.0, 2.0), (2.3, 0.5)]
        .iter()
        .map(|(m, h)| holding_arm(*m, *h))
        .collect();
    let tracks: Vec<&ArmTrack> = short.iter().collect();
    let b = segment_arm("arm", &tracks, 20.0, &SegmentationConfig::default()).unwrap();
    assert!(b.iter().all(|b| b.len() == 2), "{b:?}");
    // Switched off.
    let cfg = SegmentationConfig {
        terminal_hold: None,
        ..SegmentationConfig::default()
    };
    let tracks: Vec<&ArmTrack> = arms.iter().collect();
    let b = segment_arm("arm", &tracks, 20.0, &cfg).unwrap();
    assert!(b.iter().all(|b| b.len() == 2), "{b:?}");
}
