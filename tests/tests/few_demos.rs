//! DynaMAC from two and three demonstrations on the DynaBench cells whose failures were
//! diagnosed (docs/benchmark.md, "Two demonstrations"): each case names the cause it guards
//! against.
#![allow(clippy::unwrap_used)]
use dynamac_core::Control;
use dynamac_sim::Condition;
use dynamac_trainer::{Method, PolicyOptions};
use dynamac_workflows::evaluate::{self, Study};

/// Success rate of DynaMAC trained on the first two demos of `seed`, over `episodes`
/// episodes of `condition` (episodes from `seed + 1`, as `dynamac bench`), and the training
/// report.
fn two_demo_rate(
    task: &str,
    seed: u64,
    condition: Condition,
    episodes: usize,
) -> (f64, dynamac_trainer::TrainReport) {
    few_demo_rate(task, seed, 2, condition, episodes)
}

/// [`two_demo_rate`] with `n` demos.
fn few_demo_rate(
    task: &str,
    seed: u64,
    n: usize,
    condition: Condition,
    episodes: usize,
) -> (f64, dynamac_trainer::TrainReport) {
    let task = dynamac_sim::task(task).unwrap();
    let demos = dynamac_sim::demonstrations(task.as_ref(), n, seed).unwrap();
    let (model, report) = evaluate::fit(
        task.as_ref(),
        &demos,
        Method::Dynamac,
        20.0,
        Study::default(),
    )
    .unwrap();
    let s = evaluate::evaluate(
        task.as_ref(),
        &model,
        condition,
        episodes,
        seed.wrapping_add(1),
        PolicyOptions::default(),
        Control::none(),
    )
    .unwrap();
    (s.rate, report)
}

/// Both demos' microwaves stood at the same yaw, so the world frame pins the grasp's
/// orientation as tightly as the handle does. Choosing the jaws' half turn by the least wrist
/// turn alone set the start pose against the world, and the product landed 55° off the
/// handle: 0.00 of episodes. The offset under which the streams agree: 0.88 (50 episodes).
#[test]
fn the_jaws_turn_under_which_the_streams_agree() {
    let (r, _) = two_demo_rate("open_microwave", 21, Condition::Static, 40);
    assert!(r >= 0.75, "open_microwave seed 21 from 2 demos: {r}");
}

/// The world, the start pose and the resting right arm are one frame to demos that start at
/// home; each claimed full precision and three outvoted the cube, so the left arm closed 20°
/// off the cube's yaw: 0.68. Sharing their precision: 0.96 (50 episodes).
#[test]
fn copies_of_one_frame_count_once() {
    let (r, report) = two_demo_rate("handover", 21, Condition::Static, 40);
    assert!(r >= 0.85, "handover seed 21 from 2 demos: {r}");
    // Both hands wait at the handover point for each other: each stays the other's frame
    // where they meet (the giver's carry, the receiver's reach).
    let selected = |arm: &str, skill: usize, frame: &str| {
        report
            .arms
            .iter()
            .find(|a| a.arm == arm)
            .and_then(|a| a.skills.get(skill))
            .and_then(|s| s.frames.iter().find(|f| f.name == frame))
            .is_some_and(|f| f.selected())
    };
    assert!(selected("left", 1, "right_ee"), "{}", report.summary());
    assert!(selected("right", 0, "left_ee"), "{}", report.summary());
}

/// The retreat after the handover follows only the arm's own start pose, and every half turn
/// of the jaws asked for the same wrist turn; rounding picked one, and the flipped retreat
/// ran into the other arm: 0.28. Keeping the jaws as they are on a tie: 0.66; with the
/// agreement rule, above 0.93 (50 episodes).
#[test]
fn a_tie_keeps_the_jaws_as_they_are() {
    let (r, _) = two_demo_rate("handover", 7, Condition::Static, 40);
    assert!(r >= 0.8, "handover seed 7 from 2 demos: {r}");
}

/// Each arm's approach to its handle followed the other hand, which was reaching for the
/// tray too: a relay of the tray through that hand's grasp, levered by the tray's width.
/// From two demos whose grasps erred alike it claimed the tray's precision and pulled the
/// right hand 17 mm off its handle: 0.27–0.44. The relay goes (the tray is followed
/// directly): 1.00 (50 episodes).
#[test]
fn an_arm_that_reaches_for_the_same_object_is_not_followed() {
    let (r, report) = two_demo_rate("lift_tray", 7, Condition::Static, 40);
    let summary = report.summary();
    assert!(
        summary.contains("that arm reaches for tray here"),
        "{summary}"
    );
    assert!(r >= 0.85, "lift_tray seed 7 from 2 demos: {r}");
}

/// The brush waits behind the dust, turned along the line to the pan's lip, until the pan is
/// down, so three demos found it as precise for placing the pan as the dust, and the pan
/// followed the brush while the brush followed the pan. A push on the left arm moved the
/// brush after it and the pan's target after the brush, until the pan stood 3.6 cm under the
/// table: 0.27 of perturbed episodes (seed 21). An arm on its way to a later goal that
/// follows this one is not followed back: 0.78 (200 episodes).
#[test]
fn an_arm_on_its_way_that_follows_this_one_is_not_followed_back() {
    let (r, report) = few_demo_rate("sweep_dust", 21, 3, Condition::PerturbArm, 40);
    let summary = report.summary();
    assert!(
        summary.contains("brush")
            && summary.contains("follows pan here, on its way to a later goal"),
        "{summary}"
    );
    assert!(r >= 0.6, "sweep_dust perturb_arm seed 21 from 3 demos: {r}");
}
