//! The invariant that a trained model loads: across DynaBench's tasks and seeds, from two
//! and from three demonstrations (few demos are where selection and the stale passes are
//! most fragile), every model that training saves is accepted by `Model::load`, which is
//! what `dynamac inspect` and a robot run.
//!
//! `DYNAMAC_LOAD_SEEDS=n` sweeps seeds `0..n` instead of the default eight.

use dynamac_trainer::{Method, Model, TrainError};
use dynamac_workflows::evaluate::{self, Study};

fn seeds() -> Vec<u64> {
    match std::env::var("DYNAMAC_LOAD_SEEDS")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
    {
        Some(n) => (0..n).collect(),
        None => vec![0, 1, 2, 3, 7, 21, 42, 99],
    }
}

/// Trains every task on every seed from `n_demos` demos, saves each model and loads it back;
/// returns how many were saved. Training may refuse a dataset (that is not a saved model),
/// but never with `InvalidModel`, and never so often that the sweep checks little.
fn every_saved_model_loads(n_demos: usize) -> usize {
    let dir = tempfile::tempdir().expect("tmp");
    let mut saved = 0;
    let mut refused = Vec::new();
    let mut unloadable = Vec::new();
    let seeds = seeds();
    for name in dynamac_sim::task_names() {
        let task = dynamac_sim::task(name).expect("task");
        for seed in &seeds {
            let demos = dynamac_sim::demonstrations(task.as_ref(), n_demos, *seed).expect("demos");
            let case = format!("{name} seed {seed}, {n_demos} demos");
            match evaluate::fit(
                task.as_ref(),
                &demos,
                Method::Dynamac,
                20.0,
                Study::default(),
            ) {
                Ok((model, _)) => {
                    let path = dir
                        .path()
                        .join(format!("{name}-{seed}-{n_demos}.dynamac.json"));
                    match dynamac_workflows::training::save_model(&model, &path)
                        .map_err(|e| e.to_string())
                        .and_then(|()| Model::load(&path).map_err(|e| e.to_string()))
                    {
                        Ok(loaded) => {
                            assert_eq!(loaded, model, "{case}: save → load is not exact");
                            saved += 1;
                        }
                        Err(e) => unloadable.push(format!("{case}: {e}")),
                    }
                }
                Err(dynamac_workflows::Error::Train {
                    source: e @ TrainError::InvalidModel { .. },
                    ..
                }) => unloadable.push(format!("{case}: {e}")),
                Err(e) => refused.push(format!("{case}: {e}")),
            }
        }
    }
    eprintln!(
        "{n_demos} demos: {saved} models saved and loaded, {} datasets refused: {refused:#?}",
        refused.len()
    );
    assert!(
        unloadable.is_empty(),
        "models that do not load: {unloadable:#?}"
    );
    let cases = dynamac_sim::task_names().len() * seeds.len();
    assert!(
        4 * refused.len() <= cases,
        "training refused {} of {cases} datasets: {refused:#?}",
        refused.len()
    );
    saved
}

#[test]
fn every_model_trained_from_two_demos_loads() {
    assert!(every_saved_model_loads(2) > 0);
}

#[test]
fn every_model_trained_from_three_demos_loads() {
    assert!(every_saved_model_loads(3) > 0);
}
