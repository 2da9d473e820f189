//! Shared by `demo` and `bench`: train a method on demos, evaluate it under DynaBench
//! conditions.

use anyhow::{Context, Result};
use dynamac_core::{Dataset, Demonstration};
use dynamac_sim::{Agent, Condition, EvalSummary, Task};
use dynamac_trainer::{
    Method, Model, Overrides, Policy, PolicyOptions, TrainConfig, TrainReport, train,
};

use crate::agent::PolicyAgent;

/// Trains `method` on `demos` of `task`.
pub fn fit(
    task: &str,
    demos: &[Demonstration],
    method: Method,
    rate_hz: f64,
) -> Result<(Model, TrainReport)> {
    let ds = Dataset {
        task: task.into(),
        rate_hz,
        demos: demos.to_vec(),
    };
    let cfg = TrainConfig {
        rate_hz,
        ..TrainConfig::for_method(method)
    };
    train(&ds, &cfg, &Overrides::default())
        .with_context(|| format!("training {} on {task}", method.as_str()))
}

/// Evaluates a model on `episodes` episodes of one condition.
pub fn eval(
    task: &dyn Task,
    model: &Model,
    condition: Condition,
    episodes: usize,
    seed: u64,
    opts: PolicyOptions,
) -> Result<EvalSummary> {
    let policy = Policy::new(model, opts).context("building the policy runtime")?;
    let make = move || -> Box<dyn Agent> { Box::new(PolicyAgent::new(policy.clone())) };
    Ok(dynamac_sim::evaluate(
        task, condition, episodes, seed, &make,
    ))
}

/// `successes/episodes (rate, Wilson 95 % low–high)`.
pub fn cell(s: &EvalSummary) -> String {
    format!("{:.2} [{:.2}–{:.2}]", s.rate, s.wilson95.0, s.wilson95.1)
}

/// The most common failure reasons of an evaluation, for explaining bad cells.
pub fn failure_summary(s: &EvalSummary) -> String {
    let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
    for r in &s.results {
        if let Some(f) = &r.failure {
            *counts.entry(f.as_str()).or_default() += 1;
        }
    }
    let mut v: Vec<(&str, usize)> = counts.into_iter().collect();
    v.sort_by_key(|x| std::cmp::Reverse(x.1));
    v.iter()
        .take(3)
        .map(|(f, n)| format!("{n}× {f}"))
        .collect::<Vec<_>>()
        .join("; ")
}
