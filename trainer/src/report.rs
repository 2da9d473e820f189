//! What training found, for the CLI, the annotator and the studio: boundaries, `M` curves,
//! link evidence, ω and the selected frames, per arm and skill.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::config::Method;
use crate::links::LinkEvidence;
use crate::model::FrameKind;

fn one() -> u32 {
    1
}

/// One candidate frame in one skill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameReport {
    /// Frame name.
    pub name: String,
    /// Frame kind.
    pub kind: FrameKind,
    /// `M_t` per step (geometric-mean std, m / rad).
    pub m_curve: Vec<f64>,
    /// Per step, the stream's mean local position averaged over x, y, z, metres.
    #[serde(default)]
    pub local_mean: Vec<f64>,
    /// Per step, the stream's total position std `√tr Σ_pos`, metres.
    #[serde(default)]
    pub local_std: Vec<f64>,
    /// Link evidence (objects and the other arm only).
    pub evidence: Option<LinkEvidence>,
    /// Final link decision.
    pub linked: bool,
    /// Relative precision ω (0 for linked frames, which are not candidates).
    pub omega: f64,
    /// Used by the policy.
    pub selected: bool,
    /// A human override decided `linked` or `selected`.
    pub overridden: bool,
    /// Another arm's frame deselected because that arm follows only its own virtual frames
    /// where this skill ends (see `stale`).
    #[serde(default)]
    pub stale: bool,
    /// For a stale other-arm frame that relayed an object: that object, which this skill
    /// follows itself (see `stale::deselect_derived`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relays: Option<String>,
    /// For a stale frame that another arm moves while following this skill's own motion
    /// (see `stale::deselect_followers`): what of this arm it follows (its end-effector, or
    /// the object it carries).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub follows: Option<String>,
    /// The other candidates that are the same frame to the data in this skill (one fixed
    /// transform apart in every demo and step).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub same_as: Vec<String>,
    /// How many selected frames carry this frame's information, itself included (see
    /// `FrameModel::shared_by`).
    #[serde(default = "one")]
    pub shared_by: u32,
}

/// One skill of one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkillReport {
    /// Skill index.
    pub index: usize,
    /// Time-normalised length, steps.
    pub n_steps: usize,
    /// Per demo: start and end time of the skill, seconds.
    pub spans: Vec<(f64, f64)>,
    /// Candidates.
    pub frames: Vec<FrameReport>,
    /// What the streams model (the end-effector, jaw variants, the carried object).
    #[serde(default)]
    pub hand: crate::hand::Hand,
}

impl SkillReport {
    /// Demo `demo`'s time of normalised step `step`, seconds (skills are normalised linearly
    /// between their start and end in each demo).
    pub fn time_of(&self, demo: usize, step: usize) -> f64 {
        let (a, b) = self.spans.get(demo).copied().unwrap_or((0.0, 0.0));
        if self.n_steps < 2 {
            return a;
        }
        a + (b - a) * step as f64 / (self.n_steps - 1) as f64
    }

    /// Names of the selected frames.
    pub fn selected(&self) -> Vec<&str> {
        self.frames
            .iter()
            .filter(|f| f.selected)
            .map(|f| f.name.as_str())
            .collect()
    }

    /// Names of the linked frames.
    pub fn linked(&self) -> Vec<&str> {
        self.frames
            .iter()
            .filter(|f| f.linked)
            .map(|f| f.name.as_str())
            .collect()
    }

    /// A frame by name.
    pub fn frame(&self, name: &str) -> Option<&FrameReport> {
        self.frames.iter().find(|f| f.name == name)
    }
}

/// One arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmReport {
    /// Arm name.
    pub arm: String,
    /// Per demo the boundary sample indices `[0, …, last]` on the control-rate grid.
    pub boundaries: Vec<Vec<usize>>,
    /// Per demo, where each interior boundary came from.
    #[serde(default)]
    pub causes: Vec<Vec<crate::segment::BoundaryCause>>,
    /// Skills.
    pub skills: Vec<SkillReport>,
}

/// The whole training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Task name.
    pub task: String,
    /// Method or ablation.
    pub method: Method,
    /// Number of demonstrations.
    pub n_demos: usize,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Arms.
    pub arms: Vec<ArmReport>,
    /// Wall time of the fit, milliseconds.
    pub fit_ms: f64,
}

impl TrainReport {
    /// An arm's report.
    pub fn arm(&self, name: &str) -> Option<&ArmReport> {
        self.arms.iter().find(|a| a.arm == name)
    }

    /// A readable multi-line summary: per arm and skill, the span, links with their evidence
    /// and the selected frames with ω.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "task {} · method {} · {} demos at {} Hz · fit {:.1} ms",
            self.task,
            self.method.as_str(),
            self.n_demos,
            self.rate_hz,
            self.fit_ms
        );
        for arm in &self.arms {
            let _ = writeln!(s, "arm {}: {} skills", arm.arm, arm.skills.len());
            for sk in &arm.skills {
                let (a, b) = sk
                    .spans
                    .iter()
                    .fold((0.0, 0.0), |(x, y), (p, q)| (x + p, y + q));
                let n = sk.spans.len().max(1) as f64;
                let _ = writeln!(
                    s,
                    "  skill {} ({:.2}–{:.2} s on average, {} steps, models the {})",
                    sk.index,
                    a / n,
                    b / n,
                    sk.n_steps,
                    sk.hand.describe()
                );
                for f in &sk.frames {
                    if f.linked {
                        let ev = f.evidence.as_ref();
                        let _ = writeln!(
                            s,
                            "    linked   {:<18} min M {:.4}, sustained {:.0}%, co-motion in {:.0}% of demos{}{}",
                            f.name,
                            ev.map_or(f64::NAN, |e| e.min_m),
                            ev.map_or(0.0, |e| 100.0 * e.sustained_fraction),
                            ev.map_or(0.0, |e| 100.0 * e.co_motion_fraction),
                            if ev.is_some_and(|e| e.persisted) {
                                ", held still: kept from the previous skill"
                            } else {
                                ""
                            },
                            if f.overridden { " (override)" } else { "" }
                        );
                    }
                }
                let sel: Vec<String> = sk
                    .frames
                    .iter()
                    .filter(|f| f.selected)
                    .map(|f| format!("{} (ω {:.2})", f.name, f.omega))
                    .collect();
                let _ = writeln!(s, "    selected {}", sel.join(", "));
                for f in sk.frames.iter().filter(|f| f.stale) {
                    let _ = match (&f.relays, &f.follows) {
                        (_, Some(o)) => writeln!(
                            s,
                            "    stale    {:<18} (ω {:.2}): the arm moving it follows {o} here, on its way to a later goal",
                            f.name, f.omega
                        ),
                        (Some(o), None) => writeln!(
                            s,
                            "    stale    {:<18} (ω {:.2}): that arm reaches for {o} here, which this skill follows itself",
                            f.name, f.omega
                        ),
                        (None, None) => writeln!(
                            s,
                            "    stale    {:<18} (ω {:.2}): that arm follows only its own virtual frames here",
                            f.name, f.omega
                        ),
                    };
                }
            }
        }
        s
    }
}
