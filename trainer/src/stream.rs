//! The seam between DynaMAC and its base policy.
//!
//! Link analysis, virtual frames, selection and sequencing only need, per skill, per frame
//! and per step, a Gaussian marginal of the local end-effector pose. [`StreamModel`] is that
//! marginal; [`BasePolicy`] fits one from the demos' local poses. MiDiGaP-style per-step
//! Gaussians ([`StepGaussians`]) are the first implementation; a TP-HMM would be a second,
//! without touching `links`, `select` or `fit`.

use dynamac_core::gaussian::{Estimation, Gaussian};
use dynamac_core::pose::Pose;

use crate::error::TrainError;

/// Per-step Gaussian marginals of the end-effector pose in one frame, for one skill.
pub trait StreamModel {
    /// Number of (time-normalised) steps of the skill.
    fn n_steps(&self) -> usize;
    /// Marginal of the local end-effector pose at `step`.
    fn marginal(&self, step: usize) -> &Gaussian;
    /// Geometric-mean standard deviation `M_t` per step (paper eq. 5).
    fn gmsd_curve(&self) -> Vec<f64> {
        (0..self.n_steps())
            .map(|t| self.marginal(t).gmsd())
            .collect()
    }
    /// `ln det Σ_t` per step.
    fn log_det_curve(&self) -> Vec<f64> {
        (0..self.n_steps())
            .map(|t| self.marginal(t).log_det_cov())
            .collect()
    }
    /// `ln det` of the position and of the rotation block of `Σ_t` per step.
    fn log_det_block_curves(&self) -> (Vec<f64>, Vec<f64>) {
        let block = |t: usize, o: usize| {
            let c = self.marginal(t).cov.fixed_view::<3, 3>(o, o).into_owned();
            c.cholesky().map_or(f64::INFINITY, |ch| {
                2.0 * ch.l_dirty().diagonal().iter().map(|d| d.ln()).sum::<f64>()
            })
        };
        (
            (0..self.n_steps()).map(|t| block(t, 0)).collect(),
            (0..self.n_steps()).map(|t| block(t, 3)).collect(),
        )
    }
}

/// A base policy: fits one stream from local poses `samples[demo][step]`.
///
/// `Clone` so repeated trainings can reuse a stream ([`crate::fit::FitCache`]); `Send` and
/// `Sync` because the candidates' streams of a skill are fitted in parallel.
pub trait BasePolicy: Sync {
    /// The stream it produces.
    type Stream: StreamModel + Clone + Send + Sync;
    /// Fits a stream; every demo has the same number of steps.
    fn fit_stream(&self, samples: &[Vec<Pose>]) -> Result<Self::Stream, TrainError>;
}

/// MiDiGaP-style stream: one Riemannian Gaussian per step over the demos.
#[derive(Debug, Clone, PartialEq)]
pub struct StepGaussians {
    /// Gaussians, one per step.
    pub steps: Vec<Gaussian>,
}

impl StreamModel for StepGaussians {
    fn n_steps(&self) -> usize {
        self.steps.len()
    }
    fn marginal(&self, step: usize) -> &Gaussian {
        &self.steps[step]
    }
}

/// Fits [`StepGaussians`] with diagonal covariances plus a floor (see [`Estimation`]): with 5
/// demos a full 6×6 sample covariance has rank ≤ 4, so its determinant would be set by the
/// floor rather than the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MiDiGaP {
    /// How each step's covariance is estimated.
    pub estimation: Estimation,
}

impl From<&crate::config::TrainConfig> for MiDiGaP {
    /// The MiDiGaP base policy a training configuration asks for.
    fn from(config: &crate::config::TrainConfig) -> Self {
        Self {
            estimation: config.estimation,
        }
    }
}

impl BasePolicy for MiDiGaP {
    type Stream = StepGaussians;

    fn fit_stream(&self, samples: &[Vec<Pose>]) -> Result<StepGaussians, TrainError> {
        let n_steps = samples.first().map_or(0, Vec::len);
        let mut column = Vec::with_capacity(samples.len());
        let mut steps = Vec::with_capacity(n_steps);
        for t in 0..n_steps {
            column.clear();
            column.extend(samples.iter().map(|d| d[t]));
            steps.push(Gaussian::estimate(&column, None, &self.estimation)?);
        }
        Ok(StepGaussians { steps })
    }
}
