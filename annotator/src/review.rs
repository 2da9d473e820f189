//! The `Review`: what training decided about a dataset, arranged for a person to check: per
//! arm the skill boundaries of every demo and where they came from, per skill and candidate
//! frame the precision curve `M_t`, the local pose with its spread, the link decision with its
//! evidence, ω and selection; and, where the episodes carry a simulator's ground truth, how
//! well links and boundaries match it.

use dynamac_core::{Control, Dataset, Demonstration};
use dynamac_trainer::FitCache;
use dynamac_trainer::segment::BoundaryCause;
use dynamac_trainer::stream::{ConfiguredBase, ConfiguredStream};
use dynamac_trainer::{Overrides, TrainConfig, TrainError, TrainReport};
use serde::{Deserialize, Serialize};

use crate::truth::{self, Scores};

/// One skill boundary of one demo.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// Time from the demo's start, seconds.
    pub t: f64,
    /// Where it came from.
    pub cause: BoundaryCause,
}

/// One demo's boundaries for one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoBoundaries {
    /// The episode file (`0003.mcap`).
    pub episode: String,
    /// Duration of the demo, seconds.
    pub duration_s: f64,
    /// Interior boundaries in time order.
    pub boundaries: Vec<Boundary>,
    /// The simulator's true skill changes of this arm, seconds (empty without ground truth).
    pub truth: Vec<f64>,
}

/// One candidate frame in one skill: the training report's entry (`M_t` per step, local
/// pose ± std, evidence, ω, and its `decision` with the history of verdicts, which say
/// whether it is selected, linked or dropped and why, a human's included).
pub type FrameReview = dynamac_trainer::report::FrameReport;

/// One skill of one arm: the training report's entry (per demo its span, what it models,
/// every candidate frame); `time_of` maps its normalised steps onto each demo's time.
pub type SkillReview = dynamac_trainer::report::SkillReport;

/// One arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmReview {
    /// Arm name.
    pub arm: String,
    /// Per demo, its boundaries.
    pub demos: Vec<DemoBoundaries>,
    /// Skills in order.
    pub skills: Vec<SkillReview>,
}

/// What training decided about a dataset, for review.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Review {
    /// Task.
    pub task: String,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// The link threshold τ_M the precision signal used.
    pub tau_m: f64,
    /// The selection threshold τ_ω.
    pub tau_omega: f64,
    /// Episode file names, in demo order.
    pub episodes: Vec<String>,
    /// Episodes a human left out (`annotations.toml`), with the reason.
    pub excluded: Vec<(String, String)>,
    /// Per arm.
    pub arms: Vec<ArmReview>,
    /// Against the ground truth, where every episode carries one.
    pub scores: Option<Scores>,
    /// Training time, ms.
    pub fit_ms: f64,
}

impl Review {
    /// The arm called `name`.
    pub fn arm(&self, name: &str) -> Option<&ArmReview> {
        self.arms.iter().find(|a| a.arm == name)
    }
}

/// Trains `dataset` with `config` and `overrides` and arranges the result for review.
/// `episodes` names the demos (their episode files), in order.
pub fn review(
    dataset: &Dataset,
    episodes: &[String],
    overrides: &Overrides,
    config: &TrainConfig,
    control: Control<'_>,
) -> Result<(Review, TrainReport), TrainError> {
    Reviewer::new().review(dataset, episodes, overrides, config, control)
}

/// Reviews the same demonstrations again and again (a slider moved, a boundary dragged),
/// reusing the resampled demos and every stream whose local poses did not change.
#[derive(Debug, Default)]
pub struct Reviewer {
    cache: FitCache<ConfiguredStream>,
}

impl Reviewer {
    /// A reviewer with nothing cached yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`review`], reusing what earlier reviews of the same demos computed.
    pub fn review(
        &self,
        dataset: &Dataset,
        episodes: &[String],
        overrides: &Overrides,
        config: &TrainConfig,
        control: Control<'_>,
    ) -> Result<(Review, TrainReport), TrainError> {
        let declared = overrides.declared(config);
        let (_, report) = dynamac_trainer::train_cached(
            &ConfiguredBase::from(&declared),
            dataset,
            config,
            overrides,
            control,
            &self.cache,
        )?;
        let resampled = match self.cache.last_resampled() {
            Some(d) => d,
            None => std::sync::Arc::new(
                Dataset {
                    rate_hz: declared.rate_hz,
                    ..dataset.clone()
                }
                .resampled()
                .map_err(|source| TrainError::Resample {
                    rate_hz: declared.rate_hz,
                    source,
                })?,
            ),
        };
        Ok((
            arrange(&report, &resampled.demos, episodes, &declared),
            report,
        ))
    }
}

/// Arranges a training report (of `demos`, resampled as the trainer did) for review.
pub fn arrange(
    report: &TrainReport,
    demos: &[Demonstration],
    episodes: &[String],
    config: &TrainConfig,
) -> Review {
    let episode = |n: usize| {
        episodes
            .get(n)
            .cloned()
            .unwrap_or_else(|| format!("demo {n}"))
    };
    let arms = report
        .arms
        .iter()
        .map(|a| ArmReview {
            arm: a.arm.clone(),
            demos: (0..demos.len())
                .map(|n| DemoBoundaries {
                    episode: episode(n),
                    duration_s: a
                        .skills
                        .last()
                        .and_then(|s| s.spans.get(n))
                        .map_or(0.0, |sp| sp.1),
                    boundaries: a
                        .skills
                        .iter()
                        .take(a.skills.len().saturating_sub(1))
                        .enumerate()
                        .filter_map(|(k, s)| {
                            let t = s.spans.get(n)?.1;
                            let cause = a
                                .causes
                                .get(n)
                                .and_then(|c| c.get(k))
                                .copied()
                                .unwrap_or(BoundaryCause::Gripper);
                            Some(Boundary { t, cause })
                        })
                        .collect(),
                    truth: demos
                        .get(n)
                        .and_then(|d| d.ground_truth.as_ref())
                        .map(|gt| {
                            gt.skill_changes
                                .iter()
                                .filter(|c| c.arm == a.arm)
                                .map(|c| c.t)
                                .collect()
                        })
                        .unwrap_or_default(),
                })
                .collect(),
            skills: a.skills.clone(),
        })
        .collect();
    Review {
        task: report.task.clone(),
        rate_hz: report.rate_hz,
        tau_m: config.links.tau_m,
        tau_omega: config.tau_omega,
        episodes: (0..demos.len()).map(episode).collect(),
        excluded: Vec::new(),
        arms,
        scores: truth::score(report, demos),
        fit_ms: report.fit_ms,
    }
}
