//! The model file: a self-describing, versioned JSON document that a robot loads.
//!
//! Layout (documented in `docs/model-format.md`): `format`, `version`, `created_by`, `task`,
//! the training `config`, and per arm: skills → frames (name, kind, ω, linked, selected) →
//! per-step local Gaussians (selected frames only) + the gripper command per step.
//! [`Model::load`] validates every field and names the one that is wrong.

use std::path::Path;

use dynamac_core::gaussian::Gaussian;
use dynamac_core::pose::Pose;
use dynamac_core::pose::serde_pose::PoseRepr;
use nalgebra::Matrix6;
use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::error::ModelError;
use crate::gmm::{Component, Mixture, TP, TimedPose};
use nalgebra::SMatrix;

/// Value of the `format` field.
pub const FORMAT: &str = "dynamac-model";
/// Version this build writes.
///
/// 2 added TAPAS-GMM: `config.base`, and per selected frame of a TAPAS-GMM model the mixture
/// its steps are regressed from (`gmm`). 3 added `shared_by` (frames that carry the same
/// information share its precision), which a version-2 reader would ignore and step
/// differently. Versions 1 and 2 still load, unchanged.
pub const VERSION: u32 = 3;

/// Versions this build reads.
pub const READS: [u32; 3] = [1, 2, 3];

/// What a frame is, which decides where its pose comes from at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FrameKind {
    /// The world origin (static).
    World,
    /// A tracked object, by its frame name.
    Object,
    /// The other arm's end-effector (dynamic).
    OtherArm,
    /// This arm's end-effector pose at the start of skill `source_skill` (static once taken).
    Virtual,
}

/// One Gaussian of a stream step as written in the file (covariance as 6 rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepGaussian {
    /// Mean local pose.
    pub mean: PoseRepr,
    /// Covariance rows, `[px,py,pz,rx,ry,rz]`.
    pub cov: [[f64; 6]; 6],
}

impl StepGaussian {
    /// From a core Gaussian.
    pub fn from_gaussian(g: &Gaussian) -> Self {
        let mut cov = [[0.0; 6]; 6];
        for (i, row) in cov.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = g.cov[(i, j)];
            }
        }
        StepGaussian {
            mean: PoseRepr::from(&g.mean),
            cov,
        }
    }

    /// To a core Gaussian, checked.
    pub fn to_gaussian(&self) -> Result<Gaussian, dynamac_core::GeometryError> {
        let mean = Pose::try_from(self.mean)?;
        let cov = Matrix6::from_fn(|i, j| self.cov[i][j]);
        Gaussian::new(mean, cov)
    }
}

/// One candidate frame of one skill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameModel {
    /// Frame name (`cup`, `left_ee`, `right_ee@skill1`, `world`).
    pub name: String,
    /// Where its pose comes from.
    pub kind: FrameKind,
    /// For the arm's own end-effector at the start of that skill: which skill (virtual frames).
    /// For other-arm frames: the other arm's name is `name` without `_ee`; see `arm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_skill: Option<usize>,
    /// For other-arm frames, the arm whose end-effector it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<String>,
    /// Relative precision ω (paper eq. 6).
    pub omega: f64,
    /// Kinematically linked to the end-effector in this skill (after overrides).
    pub linked: bool,
    /// Used by the policy in this skill.
    pub selected: bool,
    /// n-fold symmetry about the frame's z axis (an object's as declared, another arm's its
    /// open jaws' fold): the policy picks, at each skill start, the turn under which the
    /// streams agree best (see `symmetry`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub symmetry: Option<u32>,
    /// Per-step local Gaussians (selected frames only; empty otherwise).
    #[serde(default)]
    pub steps: Vec<StepGaussian>,
    /// How many selected frames of the skill carry this frame's information, this one
    /// included: their poses differ by one fixed transform in every demo and step (the
    /// world, the start pose and the other arm at rest, in a skill that starts where every
    /// demo started). The policy gives each `1/shared_by` of its precision, so the same
    /// evidence counts once in the product and does not outvote the frame that varied.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub shared_by: u32,
    /// TAPAS-GMM: the mixture `steps` are its regression of (selected frames only). Loading
    /// checks that they are.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gmm: Option<GmmModel>,
}

fn one() -> u32 {
    1
}

fn is_one(n: &u32) -> bool {
    *n == 1
}

/// One component of a TAPAS-GMM mixture as written in the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GmmComponent {
    /// Mixing weight.
    pub weight: f64,
    /// Mean normalised time (0 at the skill's start, 1 at its end).
    pub t: f64,
    /// Mean local pose.
    pub mean: PoseRepr,
    /// Covariance rows, `[t,px,py,pz,rx,ry,rz]`.
    pub cov: [[f64; 7]; 7],
}

/// A TAPAS-GMM mixture over (normalised time, local pose).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GmmModel {
    /// Components.
    pub components: Vec<GmmComponent>,
}

impl GmmModel {
    /// From a fitted mixture.
    pub fn from_mixture(m: &Mixture<TimedPose, TP>) -> Self {
        GmmModel {
            components: m
                .components
                .iter()
                .map(|c| GmmComponent {
                    weight: c.weight,
                    t: c.mean.t,
                    mean: PoseRepr::from(&c.mean.pose),
                    cov: std::array::from_fn(|i| std::array::from_fn(|j| c.cov[(i, j)])),
                })
                .collect(),
        }
    }

    /// To a mixture, checked; `field` names it in errors.
    pub fn to_mixture(&self) -> Result<Mixture<TimedPose, TP>, String> {
        if self.components.is_empty() {
            return Err("no components".into());
        }
        let mut components = Vec::with_capacity(self.components.len());
        for (k, c) in self.components.iter().enumerate() {
            if !(c.weight.is_finite() && c.weight > 0.0) {
                return Err(format!(
                    "components[{k}].weight must be positive, is {}",
                    c.weight
                ));
            }
            if !c.t.is_finite() {
                return Err(format!("components[{k}].t is not finite"));
            }
            let pose = Pose::try_from(c.mean).map_err(|e| format!("components[{k}].mean: {e}"))?;
            let cov = SMatrix::<f64, TP, TP>::from_fn(|i, j| c.cov[i][j]);
            if cov.iter().any(|v| !v.is_finite())
                || (cov - cov.transpose()).amax() > 1e-9 * cov.amax().max(1.0)
                || cov.cholesky().is_none()
            {
                return Err(format!(
                    "components[{k}].cov is not a symmetric positive-definite 7×7 matrix"
                ));
            }
            components.push(Component {
                weight: c.weight,
                mean: TimedPose { t: c.t, pose },
                cov,
            });
        }
        let total: f64 = components.iter().map(|c| c.weight).sum();
        if (total - 1.0).abs() > 1e-6 {
            return Err(format!("weights sum to {total}, not 1"));
        }
        Ok(Mixture { components })
    }
}

/// One skill of one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkillModel {
    /// Number of control steps.
    pub n_steps: usize,
    /// Gripper opening command per step (metres), the mean over demos.
    pub gripper: Vec<f64>,
    /// Candidate frames.
    pub frames: Vec<FrameModel>,
    /// What the streams model; absent: the end-effector (see `hand`).
    #[serde(default, skip_serializing_if = "crate::hand::Hand::is_end_effector")]
    pub hand: crate::hand::Hand,
}

/// The policy of one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmModel {
    /// Arm name.
    pub name: String,
    /// Skills in order.
    pub skills: Vec<SkillModel>,
}

/// A trained DynaMAC model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Always [`FORMAT`].
    pub format: String,
    /// File version, [`VERSION`].
    pub version: u32,
    /// Producer and its version.
    pub created_by: String,
    /// Task name.
    pub task: String,
    /// How it was trained.
    pub config: TrainConfig,
    /// One policy per arm.
    pub arms: Vec<ArmModel>,
}

impl Model {
    /// Writes the model as pretty JSON, after reading that very text back as [`Model::load`]
    /// does (so a file that would be refused is never written), through
    /// [`dynamac_core::write_atomic`] (a robot never reads half a model, and a power cut
    /// leaves the old model or the new one).
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let p = path.display().to_string();
        let text = serde_json::to_string_pretty(self).map_err(|e| ModelError::Parse {
            path: p.clone(),
            source: e,
        })?;
        Model::from_json(&p, &text)?;
        dynamac_core::write_atomic(path, text.as_bytes()).map_err(|e| ModelError::Io {
            path: p,
            source: e.into(),
        })
    }

    /// Reads and validates a model file.
    pub fn load(path: &Path) -> Result<Model, ModelError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: p.clone(),
            source: e,
        })?;
        Model::from_json(&p, &text)
    }

    /// Parses and validates a model from JSON text; `origin` names it in errors.
    pub fn from_json(origin: &str, text: &str) -> Result<Model, ModelError> {
        // Check the tag and version before the full shape, so an old or foreign file gets the
        // precise error rather than a missing-field one.
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ModelError::Parse {
                path: origin.into(),
                source: e,
            })?;
        let format = value
            .get("format")
            .and_then(|v| v.as_str())
            .unwrap_or("<missing>")
            .to_string();
        if format != FORMAT {
            return Err(ModelError::Format {
                path: origin.into(),
                found: format,
            });
        }
        let version = value.get("version").and_then(|v| v.as_u64()).unwrap_or(0) as u32;
        if !READS.contains(&version) {
            return Err(ModelError::Version {
                path: origin.into(),
                found: version,
                supported: VERSION,
            });
        }
        let model: Model = serde_json::from_value(value).map_err(|e| ModelError::Parse {
            path: origin.into(),
            source: e,
        })?;
        model.validate(origin)?;
        Ok(model)
    }

    /// Checks every field; the error names the field path.
    pub fn validate(&self, origin: &str) -> Result<(), ModelError> {
        let bad = |field: String, problem: String| ModelError::Invalid {
            path: origin.into(),
            field,
            problem,
        };
        if self.arms.is_empty() {
            return Err(bad("arms".into(), "no arms".into()));
        }
        if !(self.config.rate_hz.is_finite() && self.config.rate_hz > 0.0) {
            return Err(bad(
                "config.rate_hz".into(),
                format!("must be positive, is {}", self.config.rate_hz),
            ));
        }
        let arm_names: Vec<&str> = self.arms.iter().map(|a| a.name.as_str()).collect();
        for (a, arm) in self.arms.iter().enumerate() {
            if arm.skills.is_empty() {
                return Err(bad(format!("arms[{a}].skills"), "no skills".into()));
            }
            for (s, skill) in arm.skills.iter().enumerate() {
                let sp = format!("arms[{a}].skills[{s}]");
                if skill.n_steps == 0 {
                    return Err(bad(format!("{sp}.n_steps"), "must be at least 1".into()));
                }
                if skill.gripper.len() != skill.n_steps {
                    return Err(bad(
                        format!("{sp}.gripper"),
                        format!("{} values for {} steps", skill.gripper.len(), skill.n_steps),
                    ));
                }
                if let Some(i) = skill.gripper.iter().position(|g| !g.is_finite()) {
                    return Err(bad(format!("{sp}.gripper[{i}]"), "not finite".into()));
                }
                if !skill.frames.iter().any(|f| f.selected) {
                    return Err(bad(format!("{sp}.frames"), "no frame is selected".into()));
                }
                let n_selected = skill.frames.iter().filter(|f| f.selected).count();
                for (f, frame) in skill.frames.iter().enumerate() {
                    let n = usize::try_from(frame.shared_by).unwrap_or(usize::MAX);
                    if n == 0 || n > n_selected || (n > 1 && !frame.selected) {
                        return Err(bad(
                            format!("{sp}.frames[{f}].shared_by"),
                            format!(
                                "must be 1, or at most the {n_selected} selected frames on a selected frame, is {}",
                                frame.shared_by
                            ),
                        ));
                    }
                }
                match &skill.hand {
                    crate::hand::Hand::Jaws { fold } if *fold < 2 => {
                        return Err(bad(
                            format!("{sp}.hand.fold"),
                            format!("must be at least 2, is {fold}"),
                        ));
                    }
                    crate::hand::Hand::Carried { frame, symmetry } => {
                        if !skill
                            .frames
                            .iter()
                            .any(|f| f.kind == FrameKind::Object && &f.name == frame)
                        {
                            return Err(bad(
                                format!("{sp}.hand.frame"),
                                format!("`{frame}` is not an object frame of this skill"),
                            ));
                        }
                        if *symmetry < 1 {
                            return Err(bad(
                                format!("{sp}.hand.symmetry"),
                                "must be at least 1".into(),
                            ));
                        }
                    }
                    crate::hand::Hand::Kept if s == 0 => {
                        return Err(bad(
                            format!("{sp}.hand"),
                            "the first skill has no previous skill to keep a hand from".into(),
                        ));
                    }
                    _ => {}
                }
                for (f, frame) in skill.frames.iter().enumerate() {
                    let fp = format!("{sp}.frames[{f}]");
                    if !(frame.omega.is_finite() && (0.0..=1.0 + 1e-9).contains(&frame.omega)) {
                        return Err(bad(
                            format!("{fp}.omega"),
                            format!("must be in [0, 1], is {}", frame.omega),
                        ));
                    }
                    if let Some(n) = frame.symmetry
                        && (n < 2 || !matches!(frame.kind, FrameKind::Object | FrameKind::OtherArm))
                    {
                        return Err(bad(
                            format!("{fp}.symmetry"),
                            format!(
                                "must be at least 2 and on an object or other-arm frame, is {n} on a {:?} frame",
                                frame.kind
                            ),
                        ));
                    }
                    match frame.kind {
                        FrameKind::Virtual => match frame.source_skill {
                            Some(k) if k <= s => {}
                            other => {
                                return Err(bad(
                                    format!("{fp}.source_skill"),
                                    format!(
                                        "virtual frame needs a source skill ≤ {s}, has {other:?}"
                                    ),
                                ));
                            }
                        },
                        FrameKind::OtherArm => match &frame.arm {
                            Some(o) if o != &arm.name && arm_names.contains(&o.as_str()) => {}
                            other => {
                                return Err(bad(
                                    format!("{fp}.arm"),
                                    format!(
                                        "other-arm frame must name another arm of the model, has {other:?}"
                                    ),
                                ));
                            }
                        },
                        _ => {}
                    }
                    if frame.selected {
                        if frame.linked {
                            return Err(bad(
                                fp.clone(),
                                "a linked frame cannot be selected".into(),
                            ));
                        }
                        if frame.steps.len() != skill.n_steps {
                            return Err(bad(
                                format!("{fp}.steps"),
                                format!(
                                    "{} Gaussians for {} steps",
                                    frame.steps.len(),
                                    skill.n_steps
                                ),
                            ));
                        }
                    }
                    for (t, g) in frame.steps.iter().enumerate() {
                        g.to_gaussian()
                            .map_err(|e| bad(format!("{fp}.steps[{t}]"), e.to_string()))?;
                    }
                    if let Some(gmm) = &frame.gmm {
                        check_regression(gmm, &frame.steps)
                            .map_err(|problem| bad(format!("{fp}.gmm"), problem))?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Names of the arms.
    pub fn arm_names(&self) -> Vec<String> {
        self.arms.iter().map(|a| a.name.clone()).collect()
    }
}

/// The steps of a TAPAS-GMM frame are its mixture's regression (to 1e-9): a file edited or
/// truncated by hand does not run a policy other than the one it describes.
fn check_regression(gmm: &GmmModel, steps: &[StepGaussian]) -> Result<(), String> {
    let mixture = gmm.to_mixture()?;
    let regressed =
        crate::stream::regress_steps(&mixture, steps.len()).map_err(|e| e.to_string())?;
    for (t, (r, s)) in regressed.iter().zip(steps).enumerate() {
        let s = s.to_gaussian().map_err(|e| e.to_string())?;
        let (dp, dr) = dynamac_core::pose::distance(&r.mean, &s.mean);
        let dc = (r.cov - s.cov).amax();
        if dp > 1e-9 || dr > 1e-9 || dc > 1e-9 * r.cov.amax().max(1e-12) {
            return Err(format!(
                "steps[{t}] is not the mixture's regression at that step (mean off by {dp:.1e} m, {dr:.1e} rad; covariance by {dc:.1e})"
            ));
        }
    }
    Ok(())
}
