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

/// What differs between two models of a task, one sentence per difference: skills gained or
/// lost, frames selected or dropped, links found or lost. Empty when they decide the same.
pub fn changes(old: &ModelDescription, new: &ModelDescription) -> Vec<String> {
    let mut out = Vec::new();
    if old.method != new.method {
        out.push(format!("method {} → {}", old.method, new.method));
    }
    for arm in &new.arms {
        let Some(before) = old.arms.iter().find(|a| a.name == arm.name) else {
            out.push(format!("arm {} is new", arm.name));
            continue;
        };
        if before.skills.len() != arm.skills.len() {
            out.push(format!(
                "{}: {} skills → {}",
                arm.name,
                before.skills.len(),
                arm.skills.len()
            ));
        }
        for (k, (a, b)) in before.skills.iter().zip(&arm.skills).enumerate() {
            let names = |v: &[(String, f64)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
            let (sa, sb) = (names(&a.selected), names(&b.selected));
            for f in sb.iter().filter(|f| !sa.contains(f)) {
                out.push(format!("{} skill {k}: now follows {f}", arm.name));
            }
            for f in sa.iter().filter(|f| !sb.contains(f)) {
                out.push(format!("{} skill {k}: no longer follows {f}", arm.name));
            }
            for f in b.linked.iter().filter(|f| !a.linked.contains(f)) {
                out.push(format!("{} skill {k}: {f} now linked", arm.name));
            }
            for f in a.linked.iter().filter(|f| !b.linked.contains(f)) {
                out.push(format!("{} skill {k}: {f} no longer linked", arm.name));
            }
        }
    }
    for arm in &old.arms {
        if !new.arms.iter().any(|a| a.name == arm.name) {
            out.push(format!("arm {} is gone", arm.name));
        }
    }
    out
}
