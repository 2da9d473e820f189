//! The DynaMAC layer (links, virtual frames, selection) runs on any base policy through the
//! `StreamModel`/`BasePolicy` seam: here a coarse stand-in for a TP-HMM whose states each cover
//! a window of steps.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use dynamac_core::gaussian::{Estimation, Gaussian};
use dynamac_core::pose::Pose;
use dynamac_trainer::stream::{BasePolicy, StreamModel};
use dynamac_trainer::{Overrides, TrainConfig, TrainError, train_with};

/// One Gaussian per window of `k` steps, estimated from every demo's samples in the window.
#[derive(Clone)]
struct Windowed {
    k: usize,
    n: usize,
    states: Vec<Gaussian>,
}

impl StreamModel for Windowed {
    fn n_steps(&self) -> usize {
        self.n
    }
    fn marginal(&self, step: usize) -> &Gaussian {
        &self.states[(step / self.k).min(self.states.len() - 1)]
    }
}

struct WindowedPolicy(usize);

impl BasePolicy for WindowedPolicy {
    type Stream = Windowed;
    fn fit_stream(&self, samples: &[Vec<Pose>]) -> Result<Windowed, TrainError> {
        let n = samples[0].len();
        let states = (0..n.div_ceil(self.0))
            .map(|w| {
                let pts: Vec<Pose> = samples
                    .iter()
                    .flat_map(|d| d[w * self.0..((w + 1) * self.0).min(n)].iter().copied())
                    .collect();
                Gaussian::estimate(&pts, None, &Estimation::default()).map_err(TrainError::from)
            })
            .collect::<Result<_, _>>()?;
        Ok(Windowed {
            k: self.0,
            n,
            states,
        })
    }
}

#[test]
fn links_and_selection_work_on_another_base_policy() {
    let ds = dataset("pick_place", 5, 31, |r| pick_place(r, 0.003));
    let cfg = TrainConfig::default();
    let (model, report) = train_with(
        &WindowedPolicy(5),
        &ds,
        &cfg,
        &Overrides::default(),
        dynamac_core::Control::none(),
    )
    .unwrap();
    let arm = report.arm("arm").unwrap();
    let linked: Vec<Vec<&str>> = arm.skills.iter().map(|s| s.linked()).collect();
    assert_eq!(
        linked,
        vec![vec![], vec!["cube"], vec![]],
        "{}",
        report.summary()
    );
    assert!(
        arm.skills[0].selected().contains(&"cube"),
        "the approach follows the cube"
    );
    // The M curves are piecewise constant over the windows: the stream really was this one.
    let m = &arm.skills[0].frame("cube").unwrap().m_curve;
    assert_eq!(m[0], m[4]);
    model.validate("windowed").unwrap();
}
