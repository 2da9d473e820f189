//! Expert demonstrations: the scripted expert run through the world in a static scene,
//! recorded at the physics rate (100 Hz) with the simulator's ground-truth grasps.

use dynamac_core::Demonstration;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::dynamics::Dynamics;
use crate::episode::{Recorder, StopRule, run};
use crate::error::SimError;
use crate::geometry::{episode_seed, mix64};
use crate::script::ScriptedAgent;
use crate::tasks::Task;

/// Seconds recorded after the expert's last segment, so the final pose is at rest.
const TAIL: f64 = 0.3;

/// One expert demonstration of `task` in a static scene drawn from `seed`.
///
/// Fails with [`SimError::ExpertFailed`] if the expert does not solve the task, which is a
/// bug in the task, never a property of the data.
pub fn demonstrate(task: &dyn Task, seed: u64) -> Result<Demonstration, SimError> {
    let mut rng = ChaCha8Rng::seed_from_u64(mix64(seed));
    let config = task.sample_config(&mut rng)?;
    let mut world = task.build_world(&config)?;
    let mut expert = task.expert(&mut rng);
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
    recorder.finish(&world)
}

/// `n` demonstrations; demo `i` uses the seed derived from `seed` and `i`, so the set is
/// reproducible and computed in parallel.
pub fn demonstrations(
    task: &dyn Task,
    n: usize,
    seed: u64,
) -> Result<Vec<Demonstration>, SimError> {
    (0..n)
        .into_par_iter()
        .map(|i| demonstrate(task, episode_seed(seed, i as u64)))
        .collect()
}
