//! A method trained on a task's demos, and a model evaluated on DynaBench, one condition at a
//! time.

use dynamac_core::{Control, Dataset, Demonstration};
use dynamac_sim::{Agent, Condition, EvalSummary, Task};
use dynamac_trainer::stream::BaseConfig;
use dynamac_trainer::{Method, Model, Overrides, Policy, PolicyOptions, TrainConfig, TrainReport};

use crate::Result;
use crate::agent::PolicyAgent;
use crate::training::train_error;

/// How a study departs from a task's declared training setup.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Study {
    /// Jaw symmetry to declare instead of the task's.
    pub jaw_symmetry: Option<u32>,
    /// Model the end-effector in carrying skills, as the paper does, instead of the carried
    /// object.
    pub end_effector_streams: bool,
    /// Also split skills at pauses of the end-effector.
    pub split_at_pauses: bool,
    /// The base policy (MiDiGaP unless told otherwise).
    pub base: BaseConfig,
}

/// The training configuration of `method` on a sim task: the task's declared symmetries,
/// changed as `study` says.
pub fn sim_config(task: &dyn Task, method: Method, rate_hz: f64, study: Study) -> TrainConfig {
    let mut cfg = TrainConfig {
        rate_hz,
        symmetries: task.symmetries(),
        jaw_symmetry: study.jaw_symmetry.unwrap_or_else(|| task.jaw_symmetry()),
        carried_object: !study.end_effector_streams,
        base: study.base,
        ..TrainConfig::for_method(method)
    };
    cfg.segmentation.speed_minima |= study.split_at_pauses;
    cfg
}

/// Trains `method` on a task's demos with the task's declared symmetries.
pub fn fit(
    task: &dyn Task,
    demos: &[Demonstration],
    method: Method,
    rate_hz: f64,
    study: Study,
) -> Result<(Model, TrainReport)> {
    let ds = Dataset {
        task: task.name().into(),
        rate_hz,
        demos: demos.to_vec(),
    };
    let cfg = sim_config(task, method, rate_hz, study);
    dynamac_trainer::train(&ds, &cfg, &Overrides::default())
        .map_err(|e| train_error(&format!("{} ({})", task.name(), method.as_str()), e))
}

/// Evaluates a model on `episodes` episodes of one condition; `control` receives
/// `(episodes done, episodes)`.
pub fn evaluate(
    task: &dyn Task,
    model: &Model,
    condition: Condition,
    episodes: usize,
    seed: u64,
    options: PolicyOptions,
    control: Control<'_>,
) -> Result<EvalSummary> {
    let policy = Policy::new(model, options)?;
    let make = move || -> Box<dyn Agent> { Box::new(PolicyAgent::new(policy.clone())) };
    dynamac_sim::evaluate_with(task, condition, episodes, seed, &make, control).map_err(|e| match e
    {
        dynamac_sim::SimError::Cancelled => crate::Error::Cancelled,
        e => e.into(),
    })
}

/// `rate [Wilson 95 % low–high]`.
pub fn cell(s: &EvalSummary) -> String {
    format!("{:.2} [{:.2}–{:.2}]", s.rate, s.wilson95.0, s.wilson95.1)
}

/// The most common kinds of failure of an evaluation, for explaining bad cells: reasons that
/// differ only in their numbers ("cup hit the peg (12.3 mm off its axis)") count as one kind,
/// shown with its first example.
pub fn failure_summary(s: &EvalSummary) -> String {
    let kind = |f: &str| -> String {
        let mut k = String::with_capacity(f.len());
        for c in f.chars() {
            let numeric = c.is_ascii_digit() || c == '.' || c == '-';
            if !numeric {
                k.push(c);
            } else if !k.ends_with('#') {
                k.push('#');
            }
        }
        k
    };
    let mut groups: Vec<(String, &str, usize)> = Vec::new();
    for f in s.results.iter().filter_map(|r| r.failure.as_deref()) {
        let k = kind(f);
        match groups.iter_mut().find(|g| g.0 == k) {
            Some(g) => g.2 += 1,
            None => groups.push((k, f, 1)),
        }
    }
    groups.sort_by_key(|g| std::cmp::Reverse(g.2));
    groups
        .iter()
        .take(3)
        .map(|(_, example, n)| format!("{n}× {example}"))
        .collect::<Vec<_>>()
        .join("; ")
}
