//! Expert demonstrations: the scripted expert run through the world in a static scene,
//! recorded at the physics rate (100 Hz) with the simulator's ground-truth grasps.

use dynamac_core::{Demonstration, SkillChange, SkillChangeKind};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::dynamics::Dynamics;
use crate::episode::{Recorder, StopRule, run};
use crate::error::SimError;
use crate::geometry::{episode_seed, mix64};
use crate::script::ScriptedAgent;
use crate::tasks::Task;
use crate::world::CONTROL_DT;

/// Seconds recorded after the expert's last segment, so the final pose is at rest.
const TAIL: f64 = 0.3;

/// How the demonstrator varies between demonstrations.
///
/// Why an option: the benchmark's no-link-analysis study asks how much of DynaMAC's link
/// detection survives when grasps are nearly repeatable (a robot teleoperated through a
/// fixture rather than a human hand), so the grasp imprecision must be a knob rather than a
/// constant. The default is the human-like setting every published result uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DemoOptions {
    /// Scale of the grasp offsets: 1.0 draws today's 2–4 mm and ~0.02 rad, 0.1 draws
    /// 0.2–0.4 mm and ~0.002 rad, 0.0 grasps exactly on the site. Must be finite and ≥ 0.
    pub grasp_noise_scale: f64,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            grasp_noise_scale: 1.0,
        }
    }
}

impl DemoOptions {
    /// Rejects scales that would make the draws meaningless (negative, NaN, infinite).
    pub fn validate(&self) -> Result<(), SimError> {
        let s = self.grasp_noise_scale;
        if s.is_finite() && s >= 0.0 {
            Ok(())
        } else {
            Err(SimError::InvalidOptions {
                what: format!("grasp_noise_scale must be finite and >= 0, got {s}"),
            })
        }
    }
}

/// One expert demonstration of `task` in a static scene drawn from `seed`.
///
/// Fails with [`SimError::ExpertFailed`] if the expert does not solve the task, which is a
/// bug in the task, never a property of the data.
pub fn demonstrate(task: &dyn Task, seed: u64) -> Result<Demonstration, SimError> {
    demonstrate_with(task, seed, &DemoOptions::default())
}

/// [`demonstrate`] with explicit [`DemoOptions`]; the scene drawn from `seed` is the same
/// whatever the options, only the demonstrator's variation changes.
pub fn demonstrate_with(
    task: &dyn Task,
    seed: u64,
    opts: &DemoOptions,
) -> Result<Demonstration, SimError> {
    opts.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(mix64(seed));
    let config = task.sample_config(&mut rng)?;
    let mut world = task.build_world(&config)?;
    let mut expert = task.expert(&mut rng, opts);
    let mut recorder = Recorder::default();
    let finished = |a: &ScriptedAgent| a.is_done();
    let stop = StopRule {
        on_success: false,
        finished: Some(&finished),
        tail: TAIL,
    };
    let result = run(
        task,
        &mut world,
        &mut expert,
        &mut Dynamics::default(),
        &stop,
        Some(&mut recorder),
    );
    if !result.success {
        return Err(SimError::ExpertFailed {
            task: task.name().to_string(),
            seed,
            reason: result.failure.unwrap_or_else(|| "unknown".into()),
        });
    }
    let mut demo = recorder.finish(&world)?;
    add_final_rests(&mut demo, &expert.rests_from(), world.t);
    Ok(demo)
}

/// How long an arm must rest after its script ends for the rest to count as a skill of its
/// own, seconds.
const FINAL_REST: f64 = 1.0;

/// The final rest of every arm whose script stopped moving it at least [`FINAL_REST`] (to
/// half a control step) before the episode ended, as a true skill change, unless a gripper
/// change of that arm already ends its last skill there.
pub(crate) fn add_final_rests(demo: &mut Demonstration, rests: &[(String, f64)], end: f64) {
    let Some(truth) = demo.ground_truth.as_mut() else {
        return;
    };
    for (arm, t) in rests {
        let at_gripper_change = truth
            .skill_changes
            .iter()
            .any(|c| c.arm == *arm && (c.t - t).abs() < 0.5);
        if end - t + 0.5 * CONTROL_DT >= FINAL_REST && !at_gripper_change {
            truth.skill_changes.push(SkillChange {
                arm: arm.clone(),
                t: *t,
                kind: SkillChangeKind::Rest,
            });
        }
    }
    truth.skill_changes.sort_by(|a, b| a.t.total_cmp(&b.t));
}

/// `n` demonstrations; demo `i` uses the seed derived from `seed` and `i`, so the set is
/// reproducible and computed in parallel.
pub fn demonstrations(
    task: &dyn Task,
    n: usize,
    seed: u64,
) -> Result<Vec<Demonstration>, SimError> {
    demonstrations_with(task, n, seed, &DemoOptions::default())
}

/// [`demonstrations`] with explicit [`DemoOptions`] (the default options give exactly the
/// same demonstrations).
pub fn demonstrations_with(
    task: &dyn Task,
    n: usize,
    seed: u64,
    opts: &DemoOptions,
) -> Result<Vec<Demonstration>, SimError> {
    opts.validate()?;
    (0..n)
        .into_par_iter()
        .map(|i| demonstrate_with(task, episode_seed(seed, i as u64), opts))
        .collect()
}
