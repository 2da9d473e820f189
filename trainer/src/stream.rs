//! The seam between DynaMAC and its base policy.
//!
//! Link analysis, virtual frames, selection and sequencing only need, per skill, per frame
//! and per step, a Gaussian marginal of the local end-effector pose. [`StreamModel`] is that
//! marginal; [`BasePolicy`] fits one from the demos' local poses. Two bases sit behind it:
//! MiDiGaP-style per-step Gaussians ([`MiDiGaP`], [`StepGaussians`]) and TAPAS-GMM, a mixture
//! over (time, local pose) regressed on time ([`TapasGmm`], [`GmmStream`]); `links`, `select`
//! and `fit` see only the marginals. [`ConfiguredBase`] is the one a training configuration
//! names.

use dynamac_core::gaussian::{Estimation, Gaussian};
use dynamac_core::pose::Pose;
use serde::{Deserialize, Serialize};

use crate::error::TrainError;
use crate::gmm::{EmOptions, Mixture, Shape, TP, TimePose, TimedPose};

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
    /// The mixture the marginals are regressed from, for a TAPAS-GMM stream (the model file
    /// stores it).
    fn mixture(&self) -> Option<&Mixture<TimedPose, TP>> {
        None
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

/// TAPAS-GMM's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GmmConfig {
    /// One component per this many steps of a skill (at least one component, and at most
    /// `max_components`): the components tile the skill's time, so their number follows its
    /// length.
    pub steps_per_component: usize,
    /// The most components of one stream.
    pub max_components: usize,
    /// EM iterations at most, after the k-bins initialisation.
    pub max_iter: usize,
    /// EM stops when the mean log-likelihood per datum rises by less than this.
    pub tol: f64,
    /// Added to the diagonal of every covariance (time² and m², rad²): far below τ_M² so it
    /// cannot create or hide a link.
    pub floor: f64,
    /// Which covariances EM estimates (diagonal residuals given time unless told otherwise).
    pub shape: Shape,
}

impl Default for GmmConfig {
    fn default() -> Self {
        Self {
            steps_per_component: 4,
            max_components: 24,
            // TAPAS's time-based configurations run one EM step after k-bins (`em_steps=1`).
            // More let components drift across time towards clusters of similar poses (a
            // wipe that comes back to a spot): measured on DynaBench, seed 0, 50 episodes,
            // DynaMAC dynamic/static 0.987/1.000 with 1 step, 0.981/1.000 with 6, 0.84/0.86
            // with up to 20 (docs/benchmark.md, "TAPAS-GMM").
            max_iter: 1,
            tol: 1e-4,
            floor: 1e-8,
            shape: Shape::DiagonalGivenFirst,
        }
    }
}

impl GmmConfig {
    /// Components of a stream of `n_steps` steps.
    pub fn components(&self, n_steps: usize) -> usize {
        (n_steps / self.steps_per_component.max(1)).clamp(1, self.max_components.max(1))
    }
}

/// TAPAS-GMM as a base policy: per frame, a Gaussian mixture over (time, local pose) on
/// R × R3 × S3, initialised by k-bins on time and fitted by EM; the per-step marginal is its
/// regression on the step's time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TapasGmm {
    /// Settings.
    pub config: GmmConfig,
}

/// A TAPAS-GMM stream: the mixture, and its regression at every step.
#[derive(Debug, Clone, PartialEq)]
pub struct GmmStream {
    /// The mixture over (normalised time, local pose).
    pub mixture: Mixture<TimedPose, TP>,
    /// Its regression at each step's time.
    pub steps: Vec<Gaussian>,
}

impl StreamModel for GmmStream {
    fn n_steps(&self) -> usize {
        self.steps.len()
    }
    fn marginal(&self, step: usize) -> &Gaussian {
        &self.steps[step]
    }
    fn mixture(&self) -> Option<&Mixture<TimedPose, TP>> {
        Some(&self.mixture)
    }
}

/// The normalised time of step `s` of `n`: 0 at the skill's start, 1 at its end.
pub fn step_time(s: usize, n: usize) -> f64 {
    if n > 1 {
        s as f64 / (n - 1) as f64
    } else {
        0.0
    }
}

/// The per-step marginals of a mixture over `n_steps` steps.
pub fn regress_steps(
    mixture: &Mixture<TimedPose, TP>,
    n_steps: usize,
) -> Result<Vec<Gaussian>, TrainError> {
    (0..n_steps)
        .map(|s| mixture.regress(step_time(s, n_steps)))
        .collect()
}

impl BasePolicy for TapasGmm {
    type Stream = GmmStream;

    fn fit_stream(&self, samples: &[Vec<Pose>]) -> Result<GmmStream, TrainError> {
        let n_steps = samples.first().map_or(0, Vec::len);
        let data: Vec<TimedPose> = samples
            .iter()
            .flat_map(|d| {
                d.iter().enumerate().map(|(s, pose)| TimedPose {
                    t: step_time(s, n_steps),
                    pose: *pose,
                })
            })
            .collect();
        let c = &self.config;
        let init = Mixture::k_bins(&data, c.components(n_steps), c.floor, c.shape)?;
        let opts = EmOptions {
            max_iter: c.max_iter,
            tol: c.tol,
            floor: c.floor,
            shape: c.shape,
            ..EmOptions::default()
        };
        let (mixture, _) = init.em(&TimePose, &data, &opts)?;
        let steps = regress_steps(&mixture, n_steps)?;
        Ok(GmmStream { mixture, steps })
    }
}

/// Which base policy a training uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum BaseConfig {
    /// MiDiGaP-style per-step Gaussians (the paper's base policy).
    #[default]
    Midigap,
    /// TAPAS-GMM.
    TapasGmm(GmmConfig),
}

impl BaseConfig {
    /// The name used on the command line and in result files.
    pub fn name(&self) -> &'static str {
        match self {
            BaseConfig::Midigap => "midigap",
            BaseConfig::TapasGmm(_) => "tapas-gmm",
        }
    }

    /// Parses [`BaseConfig::name`]s (TAPAS-GMM with its default settings).
    pub fn parse(s: &str) -> Option<BaseConfig> {
        match s {
            "midigap" => Some(BaseConfig::Midigap),
            "tapas-gmm" => Some(BaseConfig::TapasGmm(GmmConfig::default())),
            _ => None,
        }
    }
}

/// The base policy a training configuration names (see [`BaseConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfiguredBase {
    /// MiDiGaP.
    Midigap(MiDiGaP),
    /// TAPAS-GMM.
    TapasGmm(TapasGmm),
}

impl From<&crate::config::TrainConfig> for ConfiguredBase {
    fn from(config: &crate::config::TrainConfig) -> Self {
        match config.base {
            BaseConfig::Midigap => ConfiguredBase::Midigap(MiDiGaP::from(config)),
            BaseConfig::TapasGmm(c) => ConfiguredBase::TapasGmm(TapasGmm { config: c }),
        }
    }
}

/// A stream of a [`ConfiguredBase`].
#[derive(Debug, Clone, PartialEq)]
pub enum ConfiguredStream {
    /// A MiDiGaP stream.
    Midigap(StepGaussians),
    /// A TAPAS-GMM stream.
    TapasGmm(GmmStream),
}

impl StreamModel for ConfiguredStream {
    fn n_steps(&self) -> usize {
        match self {
            ConfiguredStream::Midigap(s) => s.n_steps(),
            ConfiguredStream::TapasGmm(s) => s.n_steps(),
        }
    }
    fn marginal(&self, step: usize) -> &Gaussian {
        match self {
            ConfiguredStream::Midigap(s) => s.marginal(step),
            ConfiguredStream::TapasGmm(s) => s.marginal(step),
        }
    }
    fn mixture(&self) -> Option<&Mixture<TimedPose, TP>> {
        match self {
            ConfiguredStream::Midigap(_) => None,
            ConfiguredStream::TapasGmm(s) => s.mixture(),
        }
    }
}

impl BasePolicy for ConfiguredBase {
    type Stream = ConfiguredStream;

    fn fit_stream(&self, samples: &[Vec<Pose>]) -> Result<ConfiguredStream, TrainError> {
        match self {
            ConfiguredBase::Midigap(b) => b.fit_stream(samples).map(ConfiguredStream::Midigap),
            ConfiguredBase::TapasGmm(b) => b.fit_stream(samples).map(ConfiguredStream::TapasGmm),
        }
    }
}
