//! What training found, for the CLI, the annotator and the studio: boundaries, `M` curves,
//! link evidence, ω and the selected frames, per arm and skill.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::config::Method;
use crate::decision::{Decision, Ruling};
use crate::error::ReportError;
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
    /// Relative precision ω (0 for linked frames, which are not candidates).
    pub omega: f64,
    /// Why the frame is selected, linked or dropped: the verdict that set its state (see
    /// `decision`).
    pub decision: Decision,
    /// The other stages' verdicts on this frame, in pipeline order: overruled, or agreeing
    /// with the decision already in force.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub history: Vec<Decision>,
    /// The other candidates that are the same frame to the data in this skill (one fixed
    /// transform apart in every demo and step).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub same_as: Vec<String>,
    /// How many selected frames carry this frame's information, itself included (see
    /// `FrameModel::shared_by`).
    #[serde(default = "one")]
    pub shared_by: u32,
}

impl FrameReport {
    /// Used by the policy.
    pub fn selected(&self) -> bool {
        matches!(self.decision, Decision::Selected(_))
    }

    /// Linked: moves with the end-effector, not a candidate.
    pub fn linked(&self) -> bool {
        matches!(self.decision, Decision::Linked(_))
    }

    /// Whether a human's override took part, as the decision or in its history.
    pub fn by_human(&self) -> bool {
        self.decision.by_human() || self.history.iter().any(Decision::by_human)
    }

    /// Every verdict on this frame in pipeline order, the decision among them.
    pub fn verdicts(&self) -> Vec<&Decision> {
        let mut all: Vec<&Decision> = self.history.iter().collect();
        let at = all.partition_point(|h| h.stage() <= self.decision.stage());
        all.insert(at, &self.decision);
        all
    }

    /// A later stage's verdict on this frame (see [`Ruling::decide`]).
    pub fn decide(&mut self, verdict: Decision) {
        let mut r = Ruling {
            decision: self.decision.clone(),
            history: std::mem::take(&mut self.history),
        };
        r.decide(verdict);
        self.decision = r.decision;
        self.history = r.history;
    }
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
            .filter(|f| f.selected())
            .map(|f| f.name.as_str())
            .collect()
    }

    /// Names of the linked frames.
    pub fn linked(&self) -> Vec<&str> {
        self.frames
            .iter()
            .filter(|f| f.linked())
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

/// Value of the report's `format` field.
pub const REPORT_FORMAT: &str = "dynamac-report";

/// Report version this build writes and reads.
///
/// Version 1 (no `format` or `version` field) said why a frame was in or out through the
/// booleans `linked`, `selected`, `overridden`, `stale` and the options `relays`, `follows`;
/// version 2 says it once, as each frame's `decision` with its `history`. A version-1 report
/// cannot be turned into decisions faithfully (`overridden` does not say what a human
/// decided), so it is refused with a request to train again.
pub const REPORT_VERSION: u32 = 2;

/// The whole training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Always [`REPORT_FORMAT`] (version-1 reports have no such field).
    pub format: String,
    /// [`REPORT_VERSION`] when written by this build; a report without the field is version 1.
    pub version: u32,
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

    /// The report as pretty JSON (`docs/report-format.md`).
    pub fn to_json(&self) -> Result<String, ReportError> {
        serde_json::to_string_pretty(self).map_err(|e| ReportError::Parse {
            origin: "(serialising)".into(),
            problem: e.to_string(),
        })
    }

    /// Reads a report written by this build; `origin` names it in errors. A report without a
    /// `version` is version 1 (see [`REPORT_VERSION`]) and is refused by version, before
    /// serde would complain about a missing `decision`.
    pub fn from_json(origin: &str, text: &str) -> Result<TrainReport, ReportError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ReportError::Parse {
                origin: origin.into(),
                problem: e.to_string(),
            })?;
        let format = value.get("format").and_then(|v| v.as_str());
        if format.is_some_and(|f| f != REPORT_FORMAT) {
            return Err(ReportError::Format {
                origin: origin.into(),
                found: format.unwrap_or_default().into(),
            });
        }
        let version = match value.get("version") {
            None => 1,
            Some(v) => v
                .as_u64()
                .and_then(|v| u32::try_from(v).ok())
                .ok_or_else(|| ReportError::Parse {
                    origin: origin.into(),
                    problem: format!("`version` is {v}, not a version number"),
                })?,
        };
        if version != REPORT_VERSION {
            return Err(ReportError::Version {
                origin: origin.into(),
                found: version,
                reads: REPORT_VERSION,
            });
        }
        serde_json::from_value(value).map_err(|e| ReportError::Parse {
            origin: origin.into(),
            problem: e.to_string(),
        })
    }

    /// A readable multi-line summary: per arm and skill, the span, then every frame with ω
    /// and its decision (links with their evidence), and the selected frames.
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
                    let _ = writeln!(s, "    {:<18} {}", f.name, f.decision);
                    if let (true, Some(e)) = (f.linked(), f.evidence.as_ref()) {
                        let _ = writeln!(
                            s,
                            "    {:<18}   min M {:.4}, sustained {:.0}%, co-motion in {:.0}% of demos",
                            "",
                            e.min_m,
                            100.0 * e.sustained_fraction,
                            100.0 * e.co_motion_fraction,
                        );
                    }
                    for h in &f.history {
                        let _ = writeln!(s, "    {:<18}   (also {h})", "");
                    }
                }
                let sel: Vec<String> = sk
                    .frames
                    .iter()
                    .filter(|f| f.selected())
                    .map(|f| format!("{} (ω {:.2})", f.name, f.omega))
                    .collect();
                let _ = writeln!(s, "    selected {}", sel.join(", "));
            }
        }
        s
    }
}
