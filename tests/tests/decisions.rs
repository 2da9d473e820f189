//! Why a frame is in or out of a skill, as the report's one `decision` (`trainer::decision`),
//! on DynaBench's store_bottle, where the left arm retreating from the cabinet is a stale
//! frame of the right arm; and a human's link suppression, which is not a pin.

use dynamac_core::Dataset;
use dynamac_trainer::decision::{Decision, Selected};
use dynamac_trainer::overrides::{FrameOverride, LinkOverride};
use dynamac_trainer::report::FrameReport;
use dynamac_trainer::{Method, Overrides, TrainReport};
use dynamac_workflows::evaluate::{self, Study};

fn train(overrides: &Overrides) -> TrainReport {
    let task = dynamac_sim::task("store_bottle").expect("task");
    let demos = dynamac_sim::demonstrations(task.as_ref(), 5, 0).expect("demos");
    let study = Study {
        jaw_symmetry: Some(2),
        ..Study::default()
    };
    let cfg = evaluate::sim_config(task.as_ref(), Method::Dynamac, 20.0, study);
    let ds = Dataset {
        task: task.name().into(),
        rate_hz: 20.0,
        demos,
    };
    dynamac_trainer::train(&ds, &cfg, overrides)
        .expect("train")
        .1
}

/// The right arm's first skill in which `left_ee` is stale, and that frame.
fn stale_left_ee(report: &TrainReport) -> (usize, FrameReport) {
    let right = report.arm("right").expect("right arm");
    right
        .skills
        .iter()
        .find_map(|s| {
            let f = s.frame("left_ee")?;
            f.decision.stale().is_some().then(|| (s.index, f.clone()))
        })
        .unwrap_or_else(|| panic!("left_ee is stale somewhere:\n{}", report.summary()))
}

fn frame(report: &TrainReport, skill: usize) -> FrameReport {
    report.arm("right").expect("right arm").skills[skill]
        .frame("left_ee")
        .expect("left_ee")
        .clone()
}

#[test]
fn a_stale_frame_says_so_in_one_field_and_a_suppressed_link_does_not_pin_it() {
    let plain = train(&Overrides::default());
    let (k, stale) = stale_left_ee(&plain);
    // ω selected it first; the stale pass decided; the selection stays as history.
    assert!(
        matches!(
            stale.history[..],
            [Decision::Selected(Selected::ByOmega { .. })]
        ),
        "{stale:?}"
    );
    // The report reads back with the same decisions, serialised with a `kind`.
    let text = plain.to_json().expect("json");
    assert_eq!(
        TrainReport::from_json("report", &text).expect("reads back"),
        plain
    );
    let value = serde_json::to_value(&stale.decision).expect("value");
    assert_eq!(value["kind"], "dropped");
    assert_eq!(value["by"], "stale");
    // The summary prints the decision through its one Display.
    assert!(plain.summary().contains(&stale.decision.to_string()));

    // Suppressing a link that analysis did not make changes nothing but the history: the
    // frame is still a candidate, still selected by ω, still stale. (fit/skill.rs once ORed
    // link and frame overrides into one flag, and the stale passes read it as a pin.)
    let suppressed = train(&Overrides {
        links: vec![LinkOverride {
            arm: "right".into(),
            skill: k,
            frame: "left_ee".into(),
            linked: false,
        }],
        ..Overrides::default()
    });
    let f = frame(&suppressed, k);
    assert_eq!(f.decision, stale.decision, "{f:?}");
    assert_eq!(f.verdicts()[0], &Decision::Unlinked, "{f:?}");

    // A pin is what keeps it.
    let pinned = train(&Overrides {
        frames: vec![FrameOverride {
            arm: "right".into(),
            skill: k,
            frame: "left_ee".into(),
            selected: true,
        }],
        ..Overrides::default()
    });
    let f = frame(&pinned, k);
    assert!(f.selected(), "{f:?}");
    assert!(
        f.verdicts()
            .contains(&&Decision::Selected(Selected::Pinned)),
        "{f:?}"
    );
}
