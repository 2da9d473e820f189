//! `dynamac bench`: DynaBench tables in the paper's layout.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use dynamac_sim::Condition;
use dynamac_trainer::{Method, PolicyOptions};

use crate::cmd::evaluate;
use crate::progress;

/// Arguments of `bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Comma-separated tasks (default: every task the sim offers).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Vec<String>,
    /// Static demonstrations per task to train on.
    #[arg(long, default_value_t = 5)]
    pub demos: usize,
    /// Evaluation episodes per cell.
    #[arg(long, default_value_t = 200)]
    pub episodes: usize,
    /// Seed of demos and episodes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Comma-separated methods: dynamac, static_frames, no_link_analysis, no_virtual_frames,
    /// no_selection (default: all five).
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<String>,
    /// Hold the policy's step while an end-effector lags the command by more than this many
    /// metres (TAPAS-style waiting; all arms hold together).
    #[arg(long, default_value_t = 0.02)]
    pub wait_when_lagging: f64,
    /// Step purely by time instead (no waiting, the gripper acts on the clock).
    #[arg(long)]
    pub no_wait: bool,
    /// Hold before a gripper event while the end-effector is further than this many metres
    /// from the command.
    #[arg(long, default_value_t = 0.005)]
    pub settle: f64,
    /// Let the gripper act on the clock even while waiting is on.
    #[arg(long)]
    pub no_settle: bool,
    /// Scale of the demonstrator's grasp offsets: 1 is human-like (2–4 mm, 0.02 rad),
    /// 0.1 nearly repeatable (0.2–0.4 mm), for the no-link-analysis study.
    #[arg(long, default_value_t = 1.0)]
    pub grasp_noise_scale: f64,
    /// Declare this n-fold jaw symmetry instead of the task's (1: the gripper may not be
    /// turned; see the trainer's `hand` module).
    #[arg(long)]
    pub jaw_symmetry: Option<u32>,
    /// Model the end-effector in carrying skills, as the paper does, instead of the carried
    /// object (the default).
    #[arg(long)]
    pub end_effector_streams: bool,
    /// Also split skills where the end-effector pauses (when every demo pauses alike).
    #[arg(long)]
    pub split_at_pauses: bool,
    /// Output folder for results.csv and results.md.
    #[arg(long)]
    pub out: PathBuf,
}

/// One cell of the table.
#[derive(Debug, Clone)]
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

/// Runs `bench`.
pub fn run(a: Args) -> Result<()> {
    let tasks: Vec<String> = if a.tasks.is_empty() {
        dynamac_sim::task_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        a.tasks.clone()
    };
    let methods: Vec<Method> = if a.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        a.methods.iter().map(|m| Method::parse(m).with_context(|| format!("unknown method `{m}` (known: dynamac, static_frames, no_link_analysis, no_virtual_frames, no_selection)"))).collect::<Result<_>>()?
    };
    if a.demos < 2 {
        bail!(
            "--demos must be at least 2 (a covariance needs two samples), got {}",
            a.demos
        );
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let opts = PolicyOptions {
        wait_when_lagging: (!a.no_wait).then_some(a.wait_when_lagging),
        settle_before_gripper: (!a.no_wait && !a.no_settle).then_some(a.settle),
        ..PolicyOptions::default()
    };
    let mut plan = Vec::new();
    for t in &tasks {
        let task = dynamac_sim::task(t)?;
        for c in Condition::for_task(task.as_ref()) {
            for m in &methods {
                plan.push((t.clone(), c, *m));
            }
        }
    }
    let pb = progress::bar(plan.len() as u64, "bench");
    let mut rows = Vec::new();
    for t in &tasks {
        let task = dynamac_sim::task(t)?;
        let demo_opts = dynamac_sim::DemoOptions {
            grasp_noise_scale: a.grasp_noise_scale,
        };
        let demos = dynamac_sim::demonstrations_with(task.as_ref(), a.demos, a.seed, &demo_opts)
            .with_context(|| format!("simulating {t} demos"))?;
        for m in &methods {
            let (model, _) = evaluate::fit(
                task.as_ref(),
                &demos,
                *m,
                20.0,
                evaluate::Study {
                    jaw_symmetry: a.jaw_symmetry,
                    end_effector_streams: a.end_effector_streams,
                    split_at_pauses: a.split_at_pauses,
                },
            )?;
            for c in Condition::for_task(task.as_ref()) {
                pb.set_message(format!("{t}/{}", c.as_str()));
                let s = evaluate::eval(
                    task.as_ref(),
                    &model,
                    c,
                    a.episodes,
                    a.seed.wrapping_add(1),
                    opts,
                )?;
                rows.push(Row {
                    method: *m,
                    task: t.clone(),
                    condition: c,
                    episodes: s.episodes,
                    successes: s.successes,
                    failures: evaluate::failure_summary(&s),
                });
                pb.inc(1);
            }
        }
    }
    pb.finish_and_clear();
    let csv = to_csv(&rows);
    let md = to_markdown(&rows, &methods, &a);
    std::fs::write(a.out.join("results.csv"), csv).context("writing results.csv")?;
    std::fs::write(a.out.join("results.md"), &md).context("writing results.md")?;
    print!("{md}");
    println!(
        "\nwrote {} and {}",
        a.out.join("results.csv").display(),
        a.out.join("results.md").display()
    );
    Ok(())
}

/// `method,task,condition,episodes,successes,rate`.
pub fn to_csv(rows: &[Row]) -> String {
    let mut s = String::from("method,task,condition,episodes,successes,rate\n");
    for r in rows {
        let rate = if r.episodes == 0 {
            0.0
        } else {
            r.successes as f64 / r.episodes as f64
        };
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.4}",
            r.method.as_str(),
            r.task,
            r.condition.as_str(),
            r.episodes,
            r.successes,
            rate
        );
    }
    s
}

/// The paper's layout: rows are methods, columns task × condition, then the average.
pub fn to_markdown(rows: &[Row], methods: &[Method], a: &Args) -> String {
    let mut cols: Vec<(String, Condition)> = Vec::new();
    for r in rows {
        if !cols.iter().any(|(t, c)| *t == r.task && *c == r.condition) {
            cols.push((r.task.clone(), r.condition));
        }
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "DynaBench: {} demos per task, {} episodes per cell, seed {}{}{}{}{}\n",
        a.demos,
        a.episodes,
        a.seed,
        if a.grasp_noise_scale == 1.0 {
            String::new()
        } else {
            format!(", grasp noise × {}", a.grasp_noise_scale)
        },
        if a.no_wait {
            ", time-driven stepping (no waiting)".to_string()
        } else if a.no_settle {
            format!(", waiting while lagging > {} m", a.wait_when_lagging)
        } else {
            format!(
                ", waiting while lagging > {} m and before gripper events until within {} m",
                a.wait_when_lagging, a.settle
            )
        },
        match a.jaw_symmetry {
            Some(n) => format!(", jaw symmetry {n}"),
            None => String::new(),
        },
        match (a.end_effector_streams, a.split_at_pauses) {
            (true, true) => ", end-effector streams, skills split at pauses",
            (true, false) => ", end-effector streams",
            (false, true) => ", skills split at pauses",
            (false, false) => "",
        }
    );
    let _ = write!(s, "| method |");
    for (t, c) in &cols {
        let _ = write!(s, " {t} {} |", c.as_str());
    }
    let _ = writeln!(s, " avg |");
    let _ = writeln!(s, "|---|{}---|", "---|".repeat(cols.len()));
    for m in methods {
        let _ = write!(s, "| {} |", m.as_str());
        let mut sum = 0.0;
        let mut n = 0.0;
        for (t, c) in &cols {
            match rows
                .iter()
                .find(|r| r.method == *m && r.task == *t && r.condition == *c)
            {
                Some(r) if r.episodes > 0 => {
                    let rate = r.successes as f64 / r.episodes as f64;
                    sum += rate;
                    n += 1.0;
                    let _ = write!(s, " {rate:.2} |");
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
    for m in methods {
        let mean = |dynamic: bool| {
            let v: Vec<f64> = rows
                .iter()
                .filter(|r| r.method == *m && r.episodes > 0)
                .filter(|r| (r.condition != Condition::Static) == dynamic)
                .map(|r| r.successes as f64 / r.episodes as f64)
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
