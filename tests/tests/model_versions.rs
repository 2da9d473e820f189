//! Model files of version 1 (before TAPAS-GMM) still load, and give bit-identical steps.
//!
//! `tests/data/sample-v1.dynamac.json` was written by the trainer of version 1 (the commit
//! before `config.base`), from `assets/sample/`: `dynamac train assets/sample -o …`, then
//! re-serialised without whitespace. Training the same dataset today (MiDiGaP, the default
//! base) must give the same model but for the documented changes since, and the file must
//! drive a policy to the same bits after today's writer has rewritten it.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::Path;

use dynamac_core::Control;
use dynamac_trainer::decision::Stale;
use dynamac_trainer::stream::BaseConfig;
use dynamac_trainer::{Model, Observation, Policy, PolicyOptions};
use dynamac_workflows::{dataset, training};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

fn obs(i: usize) -> Observation {
    let t = i as f64 * 0.05;
    let at = |x: f64, y: f64, z: f64, yaw: f64| {
        dynamac_core::Pose::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_scaled_axis(Vector3::new(std::f64::consts::PI, 0.0, 0.0))
                * UnitQuaternion::from_scaled_axis(Vector3::z() * yaw),
        )
    };
    Observation {
        ee: BTreeMap::from([
            ("left".into(), at(0.35 + 0.002 * t, 0.25, 0.35, 0.1 * t)),
            ("right".into(), at(0.35, -0.25 + 0.003 * t, 0.35, 0.0)),
        ]),
        frames: BTreeMap::from([("cube".into(), at(0.45 + 0.01 * t.sin(), 0.15, 0.025, 0.0))]),
    }
}

#[test]
fn version_1_files_load_and_step_as_before() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let v1 = Model::load(&here.join("data/sample-v1.dynamac.json")).expect("a version-1 file");
    assert_eq!(v1.version, 1);
    assert_eq!(v1.config.base, BaseConfig::Midigap);
    assert!(
        v1.arms
            .iter()
            .flat_map(|a| &a.skills)
            .flat_map(|s| &s.frames)
            .all(|f| f.gmm.is_none())
    );

    // Today's training of the same demos (in a copy: opening writes the dataset's cache).
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&here.join("../assets/sample"), &dir.path().join("sample"));
    let loaded = dataset::open(&dir.path().join("sample")).unwrap();
    let (now, report) =
        training::train(&loaded, &training::TrainOptions::default(), Control::none()).unwrap();
    assert_eq!(now.version, dynamac_trainer::model::VERSION);
    // What changed since version 1, and only that:
    // - version 3's `shared_by`: these demos all start at the home pose, so in the first
    //   skills the world and the start pose are one frame to them;
    // - another arm reaching for an object a skill follows itself is no longer followed
    //   there (`stale::deselect_derived`);
    // - an arm on its way to a later goal that follows this one is no longer followed back
    //   (`stale::deselect_followers`).
    // - co-motion's tolerances, 2 cm and 0.1 rad since the twin's held objects slid and
    //   turned in the hand (the sample's links are the same under both).
    let mut expected = v1.clone();
    expected.version = now.version;
    assert_eq!(expected.config.links.co_motion_rotation, 0.05);
    assert_eq!(expected.config.links.co_motion_position, 0.01);
    expected.config.links.co_motion_rotation = 0.1;
    expected.config.links.co_motion_position = 0.02;
    let mut changes = (0, 0);
    for ((e, n), r) in expected.arms.iter_mut().zip(&now.arms).zip(&report.arms) {
        for ((es, ns), rs) in e.skills.iter_mut().zip(&n.skills).zip(&r.skills) {
            for ((ef, nf), rf) in es.frames.iter_mut().zip(&ns.frames).zip(&rs.frames) {
                if nf.shared_by > 1 {
                    ef.shared_by = nf.shared_by;
                    changes.0 += 1;
                }
                if matches!(
                    rf.decision.stale(),
                    Some(Stale::Relays { .. } | Stale::Follows { .. })
                ) && ef.selected
                {
                    ef.selected = false;
                    ef.steps.clear();
                    changes.1 += 1;
                }
            }
        }
    }
    assert!(changes.0 > 0, "the sample's first skills share");
    assert_eq!(
        now, expected,
        "today's MiDiGaP model differs from the version-1 file beyond {changes:?} documented changes"
    );

    // The version-1 file, written by today's writer and read back, steps exactly as loaded.
    let path = dir.path().join("now.dynamac.json");
    let mut rewritten = v1.clone();
    rewritten.version = now.version;
    rewritten.save(&path).unwrap();
    let reloaded = Model::load(&path).unwrap();
    let mut a = Policy::new(&v1, PolicyOptions::default()).unwrap();
    let mut b = Policy::new(&reloaded, PolicyOptions::default()).unwrap();
    a.reset(&obs(0)).unwrap();
    b.reset(&obs(0)).unwrap();
    for i in 0..400 {
        let (ca, cb) = (a.step(&obs(i)).unwrap(), b.step(&obs(i)).unwrap());
        for (arm, x) in &ca {
            let y = &cb[arm];
            assert_eq!(
                x.target.translation.vector.map(f64::to_bits),
                y.target.translation.vector.map(f64::to_bits),
                "step {i}, arm {arm}"
            );
            assert_eq!(
                x.target.rotation.coords.map(f64::to_bits),
                y.target.rotation.coords.map(f64::to_bits),
                "step {i}, arm {arm}"
            );
            assert_eq!(x.gripper.to_bits(), y.gripper.to_bits());
        }
    }
}
