//! What a skill models (the trainer's `hand` module) and stale other-arm frames (`stale`),
//! checked on the sim's tasks by rolling out trained policies.
//!
//! Each test compares the feature with the configuration that lacks it, so both directions
//! can fail: the feature must make the difference the benchmark reports.

use dynamac_core::Control;
use dynamac_sim::{Condition, Task};
use dynamac_trainer::hand::Hand;
use dynamac_trainer::{Method, Model, PolicyOptions, TrainReport};
use dynamac_workflows::evaluate::{self, Study};

fn fit(task: &dyn Task, jaw_symmetry: u32, method: Method) -> (Model, TrainReport) {
    fit_with(
        task,
        method,
        Study {
            jaw_symmetry: Some(jaw_symmetry),
            ..Study::default()
        },
    )
}

fn fit_with(task: &dyn Task, method: Method, study: Study) -> (Model, TrainReport) {
    let demos = dynamac_sim::demonstrations(task, 5, 0).expect("demos");
    evaluate::fit(task, &demos, method, 20.0, study).expect("train")
}

fn successes(task: &dyn Task, model: &Model, condition: Condition, episodes: usize) -> usize {
    evaluate::evaluate(
        task,
        model,
        condition,
        episodes,
        1,
        PolicyOptions::default(),
        Control::none(),
    )
    .expect("evaluate")
    .successes
}

#[test]
fn stack_wine_grasps_only_modulo_the_jaws() {
    // The expert rolls its wrist whichever way is shorter, so the demos' grasps are a half
    // turn apart in the bottle frame; averaged, they grasp nothing.
    let task = dynamac_sim::task("stack_wine").expect("task");
    let (with, report) = fit(task.as_ref(), 2, Method::Dynamac);
    let hands: Vec<&Hand> = report.arms[0].skills.iter().map(|s| &s.hand).collect();
    assert_eq!(hands[0], &Hand::Jaws { fold: 2 }, "the reach starts open");
    assert_eq!(
        hands[1],
        &Hand::Carried {
            frame: "bottle".into(),
            symmetry: 8
        },
        "the carry models the round bottle"
    );
    // With the paper's end-effector streams, closed jaws keep the turn the grasp chose.
    let (ee_streams, ee_report) = fit_with(
        task.as_ref(),
        Method::Dynamac,
        Study {
            jaw_symmetry: Some(2),
            end_effector_streams: true,
            ..Study::default()
        },
    );
    assert_eq!(ee_report.arms[0].skills[1].hand, Hand::Kept);
    let (without, _) = fit(task.as_ref(), 1, Method::Dynamac);
    let n = 20;
    let (a, b) = (
        successes(task.as_ref(), &with, Condition::Static, n),
        successes(task.as_ref(), &without, Condition::Static, n),
    );
    let kept = successes(task.as_ref(), &ee_streams, Condition::Static, n);
    assert!(a >= 18, "with jaw symmetry {a}/{n}");
    assert!(
        kept >= 18,
        "with jaw symmetry and end-effector streams {kept}/{n}"
    );
    assert!(b <= 4, "without jaw symmetry {b}/{n}");
    // The hand survives the model file.
    let back =
        Model::from_json("test", &serde_json::to_string(&with).expect("json")).expect("reload");
    assert_eq!(back, with);
}

#[test]
fn handover_sees_the_other_arm_through_its_jaw_turn() {
    // The receiving arm turns its open jaws either way (a tie); the giving arm's stream in the
    // receiver's frame must turn with it, or it hands over to a mirrored point.
    let task = dynamac_sim::task("handover").expect("task");
    let (model, _) = fit(task.as_ref(), 2, Method::Dynamac);
    let n = 20;
    let ok = successes(task.as_ref(), &model, Condition::Static, n);
    assert!(ok >= 19, "handover with jaw turns {ok}/{n}");
}

#[test]
fn store_bottle_drops_the_retreating_arm_as_a_frame() {
    let task = dynamac_sim::task("store_bottle").expect("task");
    let (model, report) = fit(task.as_ref(), 2, Method::Dynamac);
    let right = report.arm("right").expect("right arm");
    let stale: Vec<(usize, &str)> = right
        .skills
        .iter()
        .flat_map(|s| {
            s.frames
                .iter()
                .filter(|f| f.decision.stale().is_some())
                .map(move |f| (s.index, f.name.as_str()))
        })
        .collect();
    assert!(
        stale.iter().any(|(_, f)| *f == "left_ee"),
        "left_ee is stale somewhere: {stale:?}"
    );
    // No selection keeps every frame, the stale one included: the cabinet moving after the
    // drawer is let go separates the two.
    let (keep_all, _) = fit(task.as_ref(), 2, Method::NoSelection);
    let n = 20;
    let (a, b) = (
        successes(task.as_ref(), &model, Condition::Smooth, n),
        successes(task.as_ref(), &keep_all, Condition::Smooth, n),
    );
    assert!(a >= 18, "stale frame dropped: {a}/{n}");
    assert!(b <= 10, "stale frame kept: {b}/{n}");
}
