//! Human overrides: forced and suppressed links, pinned and excluded frames, boundaries; and
//! named errors for overrides that point at nothing.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use dynamac_trainer::decision::{Decision, Dropped, Linked, Selected};
use dynamac_trainer::overrides::{FrameOverride, LinkOverride};
use dynamac_trainer::{Overrides, TrainConfig, train};

fn link(skill: usize, frame: &str, linked: bool) -> LinkOverride {
    LinkOverride {
        arm: "arm".into(),
        skill,
        frame: frame.into(),
        linked,
    }
}

fn pin(skill: usize, frame: &str, selected: bool) -> FrameOverride {
    FrameOverride {
        arm: "arm".into(),
        skill,
        frame: frame.into(),
        selected,
    }
}

#[test]
fn links_and_frames_follow_the_overrides() {
    let ds = dataset("pick_place", 5, 21, |r| pick_place(r, 0.003));
    let cfg = TrainConfig::default();
    let ov = Overrides {
        links: vec![link(1, "cube", false), link(0, "goal", true)],
        frames: vec![
            pin(1, "cube", true),
            pin(1, "distractor", true),
            pin(2, "goal", false),
        ],
        ..Overrides::default()
    };
    let (model, report) = train(&ds, &cfg, &ov).unwrap();
    let arm = report.arm("arm").unwrap();
    let f = |k: usize, n: &str| arm.skills[k].frame(n).unwrap().clone();
    // The carried cube: link analysis linked it, the human suppressed that, ω gave its
    // verdict, then the pin; every verdict is kept, in pipeline order, and the decision is
    // the first that selected it.
    let cube = f(1, "cube");
    let v = cube.verdicts();
    assert_eq!(v.len(), 4, "{cube:?}");
    assert_eq!(v[0], &Decision::Linked(Linked::Analysis));
    assert_eq!(v[1], &Decision::Unlinked);
    assert_eq!(v[3], &Decision::Selected(Selected::Pinned));
    match v[2] {
        Decision::Selected(Selected::ByOmega { .. }) => assert_eq!(&cube.decision, v[2]),
        Decision::Dropped(Dropped::BelowTau { .. }) => assert_eq!(&cube.decision, v[3]),
        other => panic!("ω's verdict is {other:?}"),
    }
    assert_eq!(f(0, "goal").decision, Decision::Linked(Linked::Human));
    assert_eq!(
        f(1, "distractor").decision,
        Decision::Selected(Selected::Pinned)
    );
    // Excluded: the exclusion decides unless ω had already dropped the frame.
    let goal = f(2, "goal");
    let excluded = Decision::Dropped(Dropped::Excluded);
    assert!(
        goal.decision == excluded
            || (matches!(goal.decision, Decision::Dropped(Dropped::BelowTau { .. }))
                && goal.history == [excluded]),
        "{goal:?}"
    );
    model.validate("overridden").unwrap();
    // Without overrides the analysis decides.
    let (_, plain) = train(&ds, &cfg, &Overrides::default()).unwrap();
    assert_eq!(
        plain.arm("arm").unwrap().skills[1]
            .frame("cube")
            .unwrap()
            .decision,
        Decision::Linked(Linked::Analysis)
    );
}

#[test]
fn overrides_that_point_at_nothing_are_named() {
    let ds = dataset("pick_place", 3, 22, |r| pick_place(r, 0.003));
    let cfg = TrainConfig::default();
    let bad = |ov: Overrides| train(&ds, &cfg, &ov).unwrap_err().to_string();
    let e = bad(Overrides {
        links: vec![link(0, "teapot", true)],
        ..Overrides::default()
    });
    assert!(e.contains("teapot") && e.contains("cube"), "{e}");
    let e = bad(Overrides {
        frames: vec![pin(9, "cube", true)],
        ..Overrides::default()
    });
    assert!(e.contains("skill 9"), "{e}");
    let e = bad(Overrides {
        links: vec![LinkOverride {
            arm: "octopus".into(),
            skill: 0,
            frame: "cube".into(),
            linked: true,
        }],
        ..Overrides::default()
    });
    assert!(e.contains("octopus"), "{e}");
    let e = bad(Overrides {
        links: vec![link(1, "cube", true)],
        frames: vec![pin(1, "cube", true)],
        ..Overrides::default()
    });
    assert!(e.contains("pinned but linked"), "{e}");
}

#[test]
fn overrides_read_from_annotations_toml() {
    let text = r#"
        [[links]]
        arm = "arm"
        skill = 1
        frame = "cube"
        linked = false

        [[frames]]
        arm = "arm"
        skill = 0
        frame = "world"
        selected = false

        [boundaries]
        arm = [[2.0, 6.0], [2.1, 6.2]]
    "#;
    let ov: Overrides = toml::from_str(text).unwrap();
    assert_eq!(ov.link("arm", 1, "cube"), Some(false));
    assert_eq!(ov.frame("arm", 0, "world"), Some(false));
    assert_eq!(ov.boundaries["arm"][1], vec![2.1, 6.2]);
}

#[test]
fn declarations_in_annotations_reach_the_model_config() {
    let ov: Overrides = toml::from_str(
        r#"
        jaw_symmetry = 2
        [symmetries]
        cube = 4
        "#,
    )
    .unwrap();
    let base = TrainConfig {
        symmetries: [("cup".to_string(), 2)].into(),
        ..TrainConfig::default()
    };
    let cfg = ov.declared(&base);
    assert_eq!(cfg.jaw_symmetry, 2);
    assert_eq!(cfg.symmetries.get("cube"), Some(&4));
    assert_eq!(
        cfg.symmetries.get("cup"),
        Some(&2),
        "the config's own declarations stay"
    );
    // Training records what was declared.
    let ds = dataset("pick_place", 5, 3, |r| pick_place(r, 0.003));
    let (model, _) = train(&ds, &TrainConfig::default(), &ov).unwrap();
    assert_eq!(model.config.jaw_symmetry, 2);
    assert_eq!(model.config.symmetries.get("cube"), Some(&4));
}
