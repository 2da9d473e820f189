//! Parameter sweeps behind the trainer's defaults; slow, so `#[ignore]`d. Run with
//! `cargo test --release -p dynamac-e2e --test experiments -- --ignored --nocapture`.
#![allow(clippy::unwrap_used)]
use dynamac_core::Control;
use dynamac_sim::Condition;
use dynamac_trainer::{Method, Overrides, PolicyOptions, TrainConfig, train};
use dynamac_workflows::evaluate::{self, Study};

/// τ_ω against success on every cell of every task (the tasks' declared symmetries; demos
/// from seed `SEED` (default 0), 200 episodes from `SEED + 1`) and the mean number of
/// selected frames per skill. `TAUS=0.1,0.3` picks the values.
#[test]
#[ignore]
fn sweep_tau_omega() {
    let taus: Vec<f64> = std::env::var("TAUS")
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|_| vec![0.0, 0.01, 0.05, 0.1, 0.2, 0.3]);
    let seed: u64 = std::env::var("SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    for tau in taus {
        let mut line = format!("tau_omega {tau:<5}");
        let mut sum = 0.0;
        let mut n = 0.0;
        let mut frames = 0usize;
        let mut skills = 0usize;
        for name in dynamac_sim::task_names().iter().copied() {
            let task = dynamac_sim::task(name).unwrap();
            let demos = dynamac_sim::demonstrations(task.as_ref(), 5, seed).unwrap();
            let ds = dynamac_core::Dataset {
                task: name.into(),
                rate_hz: 20.0,
                demos,
            };
            let cfg = TrainConfig {
                tau_omega: tau,
                ..evaluate::sim_config(task.as_ref(), Method::Dynamac, 20.0, Study::default())
            };
            let (m, _) = train(&ds, &cfg, &Overrides::default()).unwrap();
            for a in &m.arms {
                for s in &a.skills {
                    skills += 1;
                    frames += s.frames.iter().filter(|f| f.selected).count();
                }
            }
            for c in Condition::for_task(task.as_ref()) {
                let s = evaluate::evaluate(
                    task.as_ref(),
                    &m,
                    c,
                    200,
                    seed + 1,
                    PolicyOptions::default(),
                    Control::none(),
                )
                .unwrap();
                line.push_str(&format!(" {:.2}", s.rate));
                sum += s.rate;
                n += 1.0;
            }
        }
        println!(
            "{line}  avg {:.3}  frames/skill {:.2}",
            sum / n,
            frames as f64 / skills as f64
        );
    }
}
