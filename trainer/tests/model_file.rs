#![allow(clippy::unwrap_used)]
//! Model save → load → step is bit-identical; broken files give errors that name the field.

mod common;

use std::collections::BTreeMap;

use common::*;
use dynamac_trainer::{
    Method, Model, ModelError, Observation, Overrides, Policy, PolicyOptions, TrainConfig, train,
};
use nalgebra::UnitQuaternion;

fn model() -> Model {
    let ds = dataset("handover", 5, 9, |r| handover(r, 0.003));
    train(
        &ds,
        &TrainConfig::for_method(Method::Dynamac),
        &Overrides::default(),
    )
    .expect("train")
    .0
}

fn obs(t: f64) -> Observation {
    Observation {
        ee: BTreeMap::from([
            ("left".into(), p(0.3 + 0.01 * t, 0.3, 0.4, down(0.1 * t))),
            ("right".into(), p(0.3, -0.3 + 0.01 * t, 0.4, down(0.0))),
        ]),
        frames: BTreeMap::from([("cube".into(), p(0.4, 0.2, 0.02, UnitQuaternion::identity()))]),
    }
}

#[test]
fn save_load_step_is_bit_identical() {
    let m = model();
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("m.dynamac.json");
    m.save(&path).expect("save");
    let loaded = Model::load(&path).expect("load");
    assert_eq!(m, loaded);
    let mut a = Policy::new(&m, PolicyOptions::default()).expect("a");
    let mut b = Policy::new(&loaded, PolicyOptions::default()).expect("b");
    a.reset(&obs(0.0)).expect("reset");
    b.reset(&obs(0.0)).expect("reset");
    for i in 0..300 {
        let o = obs(i as f64 * 0.05);
        let (ca, cb) = (a.step(&o).expect("a"), b.step(&o).expect("b"));
        for (k, x) in &ca {
            let y = &cb[k];
            assert_eq!(
                x.target.translation.vector.map(f64::to_bits),
                y.target.translation.vector.map(f64::to_bits)
            );
            assert_eq!(
                x.target.rotation.coords.map(f64::to_bits),
                y.target.rotation.coords.map(f64::to_bits)
            );
            assert_eq!(x.gripper.to_bits(), y.gripper.to_bits());
        }
    }
}

fn corrupt(edit: impl Fn(&mut serde_json::Value)) -> ModelError {
    let mut v = serde_json::to_value(model()).expect("json");
    edit(&mut v);
    Model::from_json("test.json", &v.to_string()).expect_err("must be refused")
}

fn first_selected(v: &serde_json::Value) -> usize {
    v["arms"][0]["skills"][0]["frames"]
        .as_array()
        .expect("frames")
        .iter()
        .position(|f| f["selected"] == true)
        .expect("selected")
}

#[test]
fn corrupted_files_give_named_errors() {
    let e = Model::from_json("x.json", "{ not json").unwrap_err();
    assert!(
        matches!(e, ModelError::Parse { .. }) && e.to_string().contains("x.json"),
        "{e}"
    );
    let e = corrupt(|v| v["format"] = "something-else".into());
    assert!(matches!(e, ModelError::Format { .. }), "{e}");
    let e = corrupt(|v| v["version"] = 99.into());
    assert!(matches!(e, ModelError::Version { found: 99, .. }), "{e}");
    let e = corrupt(|v| {
        let f = first_selected(v);
        v["arms"][0]["skills"][0]["frames"][f]["steps"][3]["mean"]["q"] =
            serde_json::json!([1.0, 0.5, 0.0, 0.0]);
    });
    assert!(
        e.to_string().contains("quaternion") || e.to_string().contains("norm"),
        "{e}"
    );
    let e = corrupt(|v| {
        let f = first_selected(v);
        v["arms"][0]["skills"][0]["frames"][f]["steps"][2]["cov"][0][0] = serde_json::json!(-1.0);
    });
    assert!(
        e.to_string().contains("steps[2]") && e.to_string().contains("positive definite"),
        "{e}"
    );
    let e = corrupt(|v| {
        v["arms"][0]["skills"][0]["gripper"]
            .as_array_mut()
            .expect("g")
            .pop();
    });
    assert!(e.to_string().contains("arms[0].skills[0].gripper"), "{e}");
    let e = corrupt(|v| {
        let f = first_selected(v);
        v["arms"][0]["skills"][0]["frames"][f]["steps"]
            .as_array_mut()
            .expect("s")
            .pop();
    });
    assert!(e.to_string().contains(".steps"), "{e}");
    let e = corrupt(|v| {
        for f in v["arms"][0]["skills"][0]["frames"]
            .as_array_mut()
            .expect("frames")
        {
            f["selected"] = false.into();
        }
    });
    assert!(e.to_string().contains("no frame is selected"), "{e}");
    let e = corrupt(|v| {
        v["arms"][0]["skills"][0]["frames"][0]["omega"] = serde_json::json!(3.0);
    });
    assert!(e.to_string().contains("omega"), "{e}");
    let e = corrupt(|v| {
        v["arms"][0]["skills"][0]["hand"] = serde_json::json!({"kind": "jaws", "fold": 1});
    });
    assert!(e.to_string().contains("skills[0].hand.fold"), "{e}");
    let e = corrupt(|v| {
        v["arms"][0]["skills"][0]["hand"] =
            serde_json::json!({"kind": "carried", "frame": "nothing", "symmetry": 1});
    });
    assert!(
        e.to_string().contains("hand.frame") && e.to_string().contains("nothing"),
        "{e}"
    );
    let e = corrupt(|v| {
        v["arms"][0]["skills"][0]["hand"] = serde_json::json!({"kind": "kept"});
    });
    assert!(e.to_string().contains("skills[0].hand"), "{e}");
    let e = corrupt(|v| {
        v["arms"][0]["skills"][0]["hand"] = serde_json::json!({"kind": "elbow"});
    });
    assert!(
        e.to_string().contains("elbow") || e.to_string().contains("hand"),
        "{e}"
    );
    let e = Model::load(std::path::Path::new("/nonexistent/m.json")).unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e}");
}

#[test]
fn missing_frames_in_observations_are_named() {
    let m = model();
    let mut p = Policy::new(&m, PolicyOptions::default()).expect("policy");
    p.reset(&obs(0.0)).expect("reset");
    let mut o = obs(0.0);
    o.ee.remove("left");
    let e = p.step(&o).unwrap_err();
    assert!(e.to_string().contains("left"), "{e}");
}

fn tapas_model() -> Model {
    let ds = dataset("handover", 5, 9, |r| handover(r, 0.003));
    let cfg = TrainConfig {
        base: dynamac_trainer::stream::BaseConfig::parse("tapas-gmm").expect("base"),
        ..TrainConfig::for_method(Method::Dynamac)
    };
    train(&ds, &cfg, &Overrides::default()).expect("train").0
}

/// A TAPAS-GMM model stores each selected frame's mixture; loading regresses it again and
/// refuses steps that are not its regression, naming the frame.
#[test]
fn tapas_gmm_files_round_trip_and_their_steps_are_checked() {
    let m = tapas_model();
    assert_eq!(m.version, dynamac_trainer::model::VERSION);
    let selected: Vec<_> = m
        .arms
        .iter()
        .flat_map(|a| &a.skills)
        .flat_map(|s| &s.frames)
        .filter(|f| f.selected)
        .collect();
    assert!(!selected.is_empty() && selected.iter().all(|f| f.gmm.is_some()));
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("t.dynamac.json");
    m.save(&path).expect("save");
    assert_eq!(Model::load(&path).expect("load"), m);

    let mut v = serde_json::to_value(&m).expect("json");
    let f = first_selected(&v);
    v["arms"][0]["skills"][0]["frames"][f]["steps"][3]["mean"]["p"][0] = serde_json::json!(
        v["arms"][0]["skills"][0]["frames"][f]["steps"][3]["mean"]["p"][0]
            .as_f64()
            .expect("p")
            + 1e-3
    );
    let e = Model::from_json("t.json", &v.to_string()).expect_err("edited step");
    let s = e.to_string();
    assert!(
        s.contains("frames[") && s.contains(".gmm") && s.contains("steps[3]"),
        "{s}"
    );

    let mut v = serde_json::to_value(&m).expect("json");
    v["arms"][0]["skills"][0]["frames"][f]["gmm"]["components"][0]["weight"] =
        serde_json::json!(-0.5);
    let s = Model::from_json("t.json", &v.to_string())
        .expect_err("negative weight")
        .to_string();
    assert!(s.contains(".gmm") && s.contains("weight"), "{s}");
}
