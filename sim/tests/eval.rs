//! The evaluation harness: the expert solves every static episode, a null agent none,
//! results are reproducible, and the statistics are right.

// Tests may unwrap: a panic with the value is the clearest failure report.
#![allow(clippy::unwrap_used)]

use dynamac_sim::{
    Agent, Condition, ExpertAgent, NullAgent, evaluate, task, task_names, wilson_interval,
};

#[test]
fn expert_agent_scores_one_in_static_scenes_and_runs_are_reproducible() {
    for name in task_names() {
        let t = task(name).unwrap();
        let make = || -> Box<dyn Agent> { Box::new(ExpertAgent::new(name, 11).unwrap()) };
        let a = evaluate(t.as_ref(), Condition::Static, 40, 5, &make);
        let failures: Vec<_> = a.results.iter().filter_map(|r| r.failure.clone()).collect();
        assert_eq!(a.rate, 1.0, "{name}: {failures:?}");
        assert_eq!(a.successes, 40);
        assert!(
            a.wilson95.0 > 0.9 && a.wilson95.1 == 1.0,
            "{:?}",
            a.wilson95
        );
        let b = evaluate(t.as_ref(), Condition::Static, 40, 5, &make);
        assert_eq!(a, b, "{name}: same seed, same results");
        let c = evaluate(t.as_ref(), Condition::Static, 40, 6, &make);
        assert_ne!(a.results, c.results, "{name}: another seed, other episodes");
    }
}

#[test]
fn dynamic_evaluations_are_reproducible() {
    for name in task_names() {
        let t = task(name).unwrap();
        let make = || -> Box<dyn Agent> { Box::new(ExpertAgent::new(name, 2).unwrap()) };
        for condition in Condition::for_task(t.as_ref()) {
            let a = evaluate(t.as_ref(), condition, 12, 9, &make);
            let b = evaluate(t.as_ref(), condition, 12, 9, &make);
            assert_eq!(a, b, "{name} {condition}");
        }
    }
}

#[test]
fn null_agent_never_succeeds() {
    for name in task_names() {
        let t = task(name).unwrap();
        let make = || -> Box<dyn Agent> { Box::new(NullAgent::new()) };
        for condition in Condition::for_task(t.as_ref()) {
            let s = evaluate(t.as_ref(), condition, 16, 3, &make);
            assert_eq!(s.successes, 0, "{name} {condition}");
            for r in &s.results {
                assert!(
                    r.failure
                        .as_deref()
                        .is_some_and(|f| f.starts_with("timeout")),
                    "{name} {condition}: {r:?}"
                );
            }
            assert!(s.results.iter().all(|r| r.final_position_error > 0.0));
        }
    }
}

#[test]
fn wilson_interval_matches_reference_values() {
    let (lo, hi) = wilson_interval(5, 10);
    assert!(
        (lo - 0.2366).abs() < 1e-4 && (hi - 0.7634).abs() < 1e-4,
        "{lo} {hi}"
    );
    let (lo, hi) = wilson_interval(0, 20);
    assert!(lo == 0.0 && (hi - 0.1611).abs() < 1e-4, "{hi}");
    let (lo, hi) = wilson_interval(20, 20);
    assert!((lo - 0.8389).abs() < 1e-4 && hi == 1.0, "{lo}");
    assert_eq!(wilson_interval(0, 0), (0.0, 1.0));
}

#[test]
fn conditions_parse_and_apply_per_task() {
    for c in Condition::ALL {
        assert_eq!(c.as_str().parse::<Condition>().unwrap(), c);
    }
    assert!("wobbly".parse::<Condition>().is_err());
    let uni = task("place_cup").unwrap();
    assert!(!Condition::for_task(uni.as_ref()).contains(&Condition::PerturbArm));
    let bi = task("handover").unwrap();
    assert!(Condition::for_task(bi.as_ref()).contains(&Condition::PerturbArm));
}

#[test]
fn unknown_task_lists_known_names() {
    let e = task("juggle").err().unwrap().to_string();
    for n in task_names() {
        assert!(e.contains(n), "{e}");
    }
}

/// The closed-loop sim robot steps episodes from outside; driven by the same agent at the
/// control rate it must end exactly where DynaBench's own loop ends.
#[test]
fn a_stepped_episode_ends_where_run_episode_ends() {
    use dynamac_sim::{CONTROL_EVERY, SteppedEpisode, geometry::episode_seed};
    for (name, condition) in [
        ("handover", Condition::Teleport),
        ("place_cup", Condition::Smooth),
        ("place_cup", Condition::Static),
    ] {
        for i in 0..2 {
            let seed = episode_seed(5, i);
            let t = task(name).unwrap();
            let mut agent = ExpertAgent::new(name, 3).unwrap();
            let expected = dynamac_sim::run_episode(t.as_ref(), condition, seed, &mut agent);
            let mut agent = ExpertAgent::new(name, 3).unwrap();
            let mut ep = SteppedEpisode::new(task(name).unwrap(), condition, seed).unwrap();
            agent.reset(&ep.observe());
            let got = loop {
                if ep.steps().is_multiple_of(CONTROL_EVERY) && ep.result().is_none() {
                    let obs = ep.observe();
                    // The success check comes first in DynaBench's loop; a solved scene
                    // gets no further command there either.
                    if t.success(ep.world()) {
                        break ep.step().cloned().unwrap();
                    }
                    let cmd = agent.act(&obs);
                    ep.command(&cmd);
                }
                if let Some(r) = ep.step() {
                    break r.clone();
                }
            };
            assert_eq!(got, expected, "{name} {condition:?} episode {i}");
        }
    }
}
