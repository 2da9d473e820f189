//! Long calls report progress and stop when cancelled, so a front end can draw a bar and a
//! Stop button on them.

use std::sync::Mutex;

use dynamac_core::{Cancel, Control};
use dynamac_sim::{Condition, DemoOptions};
use dynamac_trainer::{Method, PolicyOptions};
use dynamac_workflows::evaluate::{self, Study};
use dynamac_workflows::{Error, bench, dataset, sim_data, training};

#[test]
fn evaluation_reports_every_episode_and_stops_when_cancelled() {
    let task = dynamac_sim::task("handover").expect("task");
    let demos = dynamac_sim::demonstrations(task.as_ref(), 3, 0).expect("demos");
    let (model, _) = evaluate::fit(
        task.as_ref(),
        &demos,
        Method::Dynamac,
        20.0,
        Study::default(),
    )
    .expect("fit");
    let seen = Mutex::new(Vec::new());
    let record = |d: usize, t: usize| seen.lock().expect("lock").push((d, t));
    let s = evaluate::evaluate(
        task.as_ref(),
        &model,
        Condition::Static,
        6,
        1,
        PolicyOptions::default(),
        Control::none().with_progress(&record),
    )
    .expect("evaluate");
    assert_eq!(s.episodes, 6);
    let mut seen = seen.into_inner().expect("lock");
    seen.sort();
    assert_eq!(seen, (1..=6).map(|d| (d, 6)).collect::<Vec<_>>());

    let cancel = Cancel::new();
    cancel.cancel();
    let r = evaluate::evaluate(
        task.as_ref(),
        &model,
        Condition::Static,
        6,
        1,
        PolicyOptions::default(),
        Control::none().with_cancel(&cancel),
    );
    assert!(matches!(r, Err(Error::Cancelled)), "{r:?}");
}

#[test]
fn training_reports_skills_and_stops_when_cancelled() {
    let task = dynamac_sim::task("handover").expect("task");
    let dir = tempfile::tempdir().expect("tmp");
    sim_data::simulate_dataset(dir.path(), task.as_ref(), 3, 0, &DemoOptions::default())
        .expect("dataset");
    let loaded = dataset::open(dir.path()).expect("open");
    let seen = Mutex::new(Vec::new());
    let record = |d: usize, t: usize| seen.lock().expect("lock").push((d, t));
    let (model, _) = training::train(
        &loaded,
        &training::TrainOptions::default(),
        Control::none().with_progress(&record),
    )
    .expect("train");
    let skills: usize = model.arms.iter().map(|a| a.skills.len()).sum();
    let seen = seen.into_inner().expect("lock");
    assert_eq!(seen.last(), Some(&(skills, skills)), "{seen:?}");

    let cancel = Cancel::new();
    cancel.cancel();
    let r = training::train(
        &loaded,
        &training::TrainOptions::default(),
        Control::none().with_cancel(&cancel),
    );
    assert!(matches!(r, Err(Error::Cancelled)), "{r:?}");
}

#[test]
fn a_benchmark_of_one_demo_is_refused_before_anything_runs() {
    let spec = bench::BenchSpec {
        demos: 1,
        ..bench::BenchSpec::default()
    };
    let e = bench::run(&spec, Control::none()).expect_err("one demo");
    assert!(e.to_string().contains("at least 2"), "{e}");
}
