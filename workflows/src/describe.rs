//! What a model file holds, in terms a person reviewing it uses: arms, skills, what each skill
//! models, the selected frames with their ω, and the linked ones.

use std::fmt;

use dynamac_trainer::Model;

/// A model, summarised.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// `format` and `version` of the file.
    pub format: String,
    /// Model-file version.
    pub version: u32,
    /// Task.
    pub task: String,
    /// Method it was trained with.
    pub method: String,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// The trainer that wrote it.
    pub created_by: String,
    /// Per arm.
    pub arms: Vec<ArmDescription>,
}

/// One arm of a [`ModelDescription`].
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDescription {
    /// Arm name.
    pub name: String,
    /// Its skills in order.
    pub skills: Vec<SkillDescription>,
}

/// One skill of an [`ArmDescription`].
#[derive(Debug, Clone, PartialEq)]
pub struct SkillDescription {
    /// Steps at the control rate.
    pub n_steps: usize,
    /// Duration, seconds.
    pub duration_s: f64,
    /// What the skill models (`hand`).
    pub models: String,
    /// Selected frames with their ω.
    pub selected: Vec<(String, f64)>,
    /// Linked frames.
    pub linked: Vec<String>,
}

/// Summarises a model.
pub fn describe(m: &Model) -> ModelDescription {
    ModelDescription {
        format: m.format.clone(),
        version: m.version,
        task: m.task.clone(),
        method: m.config.method.as_str().into(),
        rate_hz: m.config.rate_hz,
        created_by: m.created_by.clone(),
        arms: m
            .arms
            .iter()
            .map(|arm| ArmDescription {
                name: arm.name.clone(),
                skills: arm
                    .skills
                    .iter()
                    .map(|sk| SkillDescription {
                        n_steps: sk.n_steps,
                        duration_s: sk.n_steps as f64 / m.config.rate_hz,
                        models: sk.hand.describe(),
                        selected: sk
                            .frames
                            .iter()
                            .filter(|f| f.selected)
                            .map(|f| (f.name.clone(), f.omega))
                            .collect(),
                        linked: sk
                            .frames
                            .iter()
                            .filter(|f| f.linked)
                            .map(|f| f.name.clone())
                            .collect(),
                    })
                    .collect(),
            })
            .collect(),
    }
}

impl fmt::Display for ModelDescription {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} v{} · task {} · method {} · {} Hz · {}",
            self.format, self.version, self.task, self.method, self.rate_hz, self.created_by
        )?;
        for arm in &self.arms {
            writeln!(f, "arm {}: {} skills", arm.name, arm.skills.len())?;
            for (k, sk) in arm.skills.iter().enumerate() {
                let sel: Vec<String> = sk
                    .selected
                    .iter()
                    .map(|(name, omega)| format!("{name} (ω {omega:.2})"))
                    .collect();
                writeln!(
                    f,
                    "  skill {k}: {} steps ({:.2} s) · models {} · selected {} · linked [{}]",
                    sk.n_steps,
                    sk.duration_s,
                    sk.models,
                    sel.join(", "),
                    sk.linked.join(", ")
                )?;
            }
        }
        Ok(())
    }
}
