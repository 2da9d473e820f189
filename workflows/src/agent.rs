//! A trained [`Policy`] as a DynaBench [`Agent`], so DynaBench scores the runtime a robot runs.
//!
//! The policy sees exactly what the sim's observation carries (frame poses, both
//! end-effectors); nothing else crosses this seam.

use dynamac_sim::{Agent, ArmCommand, Command, Observation as SimObs};
use dynamac_trainer::{Observation, Policy};

/// A policy driving the simulated arms.
#[derive(Debug)]
pub struct PolicyAgent {
    policy: Policy,
    /// Steps where the policy refused the observation (it then holds the last command).
    pub errors: usize,
}

impl PolicyAgent {
    /// Wraps a runtime policy.
    pub fn new(policy: Policy) -> Self {
        Self { policy, errors: 0 }
    }
}

fn convert(o: &SimObs) -> Observation {
    Observation {
        ee: o.ee.clone(),
        frames: o.frames.clone(),
    }
}

impl Agent for PolicyAgent {
    fn reset(&mut self, obs: &SimObs) {
        if let Err(e) = self.policy.reset(&convert(obs)) {
            tracing::warn!("policy reset failed: {e}");
            self.errors += 1;
        }
    }

    fn act(&mut self, obs: &SimObs) -> Command {
        match self.policy.step(&convert(obs)) {
            Ok(cmds) => cmds
                .into_iter()
                .map(|(arm, c)| {
                    (
                        arm,
                        ArmCommand {
                            target: c.target,
                            gripper: c.gripper,
                        },
                    )
                })
                .collect(),
            Err(e) => {
                // Arms missing from the command keep their previous one: the safe reaction.
                tracing::warn!("policy step failed: {e}");
                self.errors += 1;
                Command::new()
            }
        }
    }
}
