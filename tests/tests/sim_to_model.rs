//! Sim demos → MCAP episodes (recorder) → demonstrations read back (resampled at the
//! dataset's rate, as `dataset::open` reads them) → training: the model trained from the files
//! equals, in structure, the one trained from memory, and the poses survive the files to
//! 1e-12.

use dynamac_trainer::{Overrides, TrainConfig, train};
use dynamac_workflows::{dataset, sim_data};

#[test]
fn training_from_mcap_matches_training_from_memory() {
    let task = dynamac_sim::task("handover").expect("task");
    let demos = dynamac_sim::demonstrations(task.as_ref(), 5, 11).expect("demos");
    let dir = tempfile::tempdir().expect("tmp");
    sim_data::write_dataset(dir.path(), "handover", &demos).expect("write dataset");
    let back = dataset::open(dir.path()).expect("read").dataset.demos;
    for (a, b) in demos.iter().zip(&back) {
        let a = a.resample(20.0).expect("resample");
        for (arm, t) in &a.arms {
            let u = &b.arms[arm];
            assert_eq!(t.ee.poses.len(), u.ee.poses.len());
            for (x, y) in t.ee.poses.iter().zip(&u.ee.poses) {
                assert!((x.translation.vector - y.translation.vector).norm() < 1e-12);
            }
        }
    }
    let cfg = TrainConfig::default();
    let mem = dynamac_core::Dataset {
        task: "handover".into(),
        rate_hz: 20.0,
        demos: demos.clone(),
    };
    let file = dynamac_core::Dataset {
        task: "handover".into(),
        rate_hz: 20.0,
        demos: back,
    };
    let (_, r1) = train(&mem, &cfg, &Overrides::default()).expect("train mem");
    let (_, r2) = train(&file, &cfg, &Overrides::default()).expect("train file");
    for (a, b) in r1.arms.iter().zip(&r2.arms) {
        assert_eq!(a.boundaries, b.boundaries);
        for (s, t) in a.skills.iter().zip(&b.skills) {
            assert_eq!(s.selected(), t.selected());
            assert_eq!(s.linked(), t.linked());
        }
    }
}
