//! DynaBench: every method trained on each task's static demos and evaluated in every
//! condition the task has, in the paper's table layout.

use std::fmt::Write as _;

use dynamac_core::Control;
use dynamac_sim::{Condition, DemoOptions};
use dynamac_trainer::{Method, PolicyOptions};

use crate::evaluate::{self, Study};
use crate::sim_data::SIM_RATE_HZ;
use crate::{Error, Result};

/// What to benchmark. [`Default`] is the paper's table: every task, the five methods, 5
/// demos, 200 episodes per cell, seed 0.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSpec {
    /// Tasks (empty: every task the sim offers).
    pub tasks: Vec<String>,
    /// Methods (empty: [`Method::BENCHMARK`]).
    pub methods: Vec<Method>,
    /// Static demonstrations per task to train on (at least 2).
    pub demos: usize,
    /// Evaluation episodes per cell.
    pub episodes: usize,
    /// Seed of the demos; episodes use `seed + 1`.
    pub seed: u64,
    /// Hold the policy's step while an end-effector lags the command by more than this many
    /// metres (TAPAS-style waiting; all arms hold together). `None`: step purely by time.
    pub wait: Option<f64>,
    /// While waiting, hold before a gripper event until the end-effector is within this many
    /// metres of the command. `None`: the gripper acts on the clock.
    pub settle: Option<f64>,
    /// Scale of the demonstrator's grasp offsets (1 is human-like).
    pub grasp_noise_scale: f64,
    /// Departures from the tasks' declared training setup.
    pub study: Study,
}

impl Default for BenchSpec {
    fn default() -> Self {
        let policy = PolicyOptions::default();
        Self {
            tasks: Vec::new(),
            methods: Vec::new(),
            demos: 5,
            episodes: 200,
            seed: 0,
            wait: policy.wait_when_lagging,
            settle: policy.settle_before_gripper,
            grasp_noise_scale: 1.0,
            study: Study::default(),
        }
    }
}

impl BenchSpec {
    /// The tasks to run, defaults resolved.
    pub fn task_names(&self) -> Vec<String> {
        if self.tasks.is_empty() {
            dynamac_sim::task_names()
                .iter()
                .map(|s| s.to_string())
                .collect()
        } else {
            self.tasks.clone()
        }
    }

    /// The methods to run, defaults resolved.
    pub fn method_list(&self) -> Vec<Method> {
        if self.methods.is_empty() {
            Method::BENCHMARK.to_vec()
        } else {
            self.methods.clone()
        }
    }

    /// The policy options of every evaluation.
    pub fn policy_options(&self) -> PolicyOptions {
        PolicyOptions {
            wait_when_lagging: self.wait,
            settle_before_gripper: self.wait.and(self.settle),
            ..PolicyOptions::default()
        }
    }
}

/// One cell of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Method.
    pub method: Method,
    /// Task.
    pub task: String,
    /// Condition.
    pub condition: Condition,
    /// Episodes.
    pub episodes: usize,
    /// Successes.
    pub successes: usize,
    /// Failure reasons, most common first.
    pub failures: String,
}

impl Row {
    /// Success rate (0 for no episodes).
    pub fn rate(&self) -> f64 {
        if self.episodes == 0 {
            0.0
        } else {
            self.successes as f64 / self.episodes as f64
        }
    }
}

/// Runs the benchmark. `control` receives `(cells done, cells)`; a cancel stops after the
/// current cell's episodes.
pub fn run(spec: &BenchSpec, control: Control<'_>) -> Result<Vec<Row>> {
    if spec.demos < 2 {
        return Err(Error::Invalid {
            field: "demos",
            problem: format!(
                "must be at least 2 (a covariance needs two samples), got {}",
                spec.demos
            ),
        });
    }
    let tasks = spec.task_names();
    let methods = spec.method_list();
    let mut plan = 0;
    for t in &tasks {
        plan += Condition::for_task(dynamac_sim::task(t)?.as_ref()).len() * methods.len();
    }
    let opts = spec.policy_options();
    let demo_opts = DemoOptions {
        grasp_noise_scale: spec.grasp_noise_scale,
    };
    let mut rows = Vec::with_capacity(plan);
    control.report(0, plan);
    for t in &tasks {
        let task = dynamac_sim::task(t)?;
        let demos =
            dynamac_sim::demonstrations_with(task.as_ref(), spec.demos, spec.seed, &demo_opts)?;
        for m in &methods {
            let (model, _) = evaluate::fit(task.as_ref(), &demos, *m, SIM_RATE_HZ, spec.study)?;
            for c in Condition::for_task(task.as_ref()) {
                if control.is_cancelled() {
                    return Err(Error::Cancelled);
                }
                let s = evaluate::evaluate(
                    task.as_ref(),
                    &model,
                    c,
                    spec.episodes,
                    spec.seed.wrapping_add(1),
                    opts,
                    Control::none(),
                )?;
                rows.push(Row {
                    method: *m,
                    task: t.clone(),
                    condition: c,
                    episodes: s.episodes,
                    successes: s.successes,
                    failures: evaluate::failure_summary(&s),
                });
                control.report(rows.len(), plan);
            }
        }
    }
    Ok(rows)
}

/// `method,task,condition,episodes,successes,rate`.
pub fn to_csv(rows: &[Row]) -> String {
    let mut s = String::from("method,task,condition,episodes,successes,rate\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.4}",
            r.method.as_str(),
            r.task,
            r.condition.as_str(),
            r.episodes,
            r.successes,
            r.rate()
        );
    }
    s
}

/// The header line of [`to_markdown`]: what was run, including every departure from the
/// defaults, so a table never travels without its setup.
fn title(spec: &BenchSpec) -> String {
    let mut s = format!(
        "DynaBench: {} demos per task, {} episodes per cell, seed {}",
        spec.demos, spec.episodes, spec.seed
    );
    if spec.study.base != dynamac_trainer::stream::BaseConfig::Midigap {
        let _ = write!(s, ", base policy {}", spec.study.base.name());
    }
    if spec.grasp_noise_scale != 1.0 {
        let _ = write!(s, ", grasp noise × {}", spec.grasp_noise_scale);
    }
    match (spec.wait, spec.settle) {
        (None, _) => s.push_str(", time-driven stepping (no waiting)"),
        (Some(w), None) => {
            let _ = write!(s, ", waiting while lagging > {w} m");
        }
        (Some(w), Some(m)) => {
            let _ = write!(
                s,
                ", waiting while lagging > {w} m and before gripper events until within {m} m"
            );
        }
    }
    if let Some(n) = spec.study.jaw_symmetry {
        let _ = write!(s, ", jaw symmetry {n}");
    }
    s.push_str(
        match (spec.study.end_effector_streams, spec.study.split_at_pauses) {
            (true, true) => ", end-effector streams, skills split at pauses",
            (true, false) => ", end-effector streams",
            (false, true) => ", skills split at pauses",
            (false, false) => "",
        },
    );
    s
}

/// The paper's layout: rows are methods, columns task × condition, then the average; then
/// dynamic against static averages, and the failure reasons of every imperfect cell.
pub fn to_markdown(rows: &[Row], spec: &BenchSpec) -> String {
    let methods = spec.method_list();
    let mut cols: Vec<(String, Condition)> = Vec::new();
    for r in rows {
        if !cols.iter().any(|(t, c)| *t == r.task && *c == r.condition) {
            cols.push((r.task.clone(), r.condition));
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "{}\n", title(spec));
    let _ = write!(s, "| method |");
    for (t, c) in &cols {
        let _ = write!(s, " {t} {} |", c.as_str());
    }
    let _ = writeln!(s, " avg |");
    let _ = writeln!(s, "|---|{}---|", "---|".repeat(cols.len()));
    for m in &methods {
        let _ = write!(s, "| {} |", m.as_str());
        let mut sum = 0.0;
        let mut n = 0.0;
        for (t, c) in &cols {
            match rows
                .iter()
                .find(|r| r.method == *m && r.task == *t && r.condition == *c)
            {
                Some(r) if r.episodes > 0 => {
                    sum += r.rate();
                    n += 1.0;
                    let _ = write!(s, " {:.2} |", r.rate());
                }
                _ => {
                    let _ = write!(s, " – |");
                }
            }
        }
        let _ = writeln!(s, " {:.2} |", if n > 0.0 { sum / n } else { 0.0 });
    }
    // The paper's question, static scenes against moving ones, as one number each.
    let _ = writeln!(
        s,
        "\n| method | dynamic (smooth, teleport, perturb_arm) | static |"
    );
    let _ = writeln!(s, "|---|---|---|");
    for m in &methods {
        let mean = |dynamic: bool| {
            let v: Vec<f64> = rows
                .iter()
                .filter(|r| r.method == *m && r.episodes > 0)
                .filter(|r| (r.condition != Condition::Static) == dynamic)
                .map(Row::rate)
                .collect();
            if v.is_empty() {
                "–".to_string()
            } else {
                format!(
                    "{:.3} ({} cells)",
                    v.iter().sum::<f64>() / v.len() as f64,
                    v.len()
                )
            }
        };
        let _ = writeln!(s, "| {} | {} | {} |", m.as_str(), mean(true), mean(false));
    }
    let _ = writeln!(s, "\nFailure reasons per cell (most common first):\n");
    for r in rows.iter().filter(|r| r.successes < r.episodes) {
        let _ = writeln!(
            s,
            "- {} · {} · {}: {}",
            r.method.as_str(),
            r.task,
            r.condition.as_str(),
            r.failures
        );
    }
    s
}
