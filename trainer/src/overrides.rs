//! Human overrides from `annotations.toml`: skill boundaries, forced or suppressed links,
//! pinned or excluded frames, and declarations the demos cannot show (symmetric objects,
//! symmetric jaws). The annotator writes them; training applies them after its own analysis,
//! and the report marks what a human decided.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A forced (`linked = true`) or suppressed (`false`) link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkOverride {
    /// Arm name.
    pub arm: String,
    /// Skill index (0-based).
    pub skill: usize,
    /// Frame name.
    pub frame: String,
    /// Whether the frame is linked.
    pub linked: bool,
}

/// A pinned (`selected = true`) or excluded (`false`) frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameOverride {
    /// Arm name.
    pub arm: String,
    /// Skill index (0-based).
    pub skill: usize,
    /// Frame name.
    pub frame: String,
    /// Whether the frame is used.
    pub selected: bool,
}

/// A human's change to one demo's detected skill boundaries (times in seconds from the demo's
/// start, on the trainer's resampled grid).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryEdit {
    /// Move the detected boundary nearest `from` to `to`.
    Move {
        /// Near the boundary to move.
        from: f64,
        /// Where it goes.
        to: f64,
    },
    /// Add a boundary.
    Add(f64),
    /// Remove the detected boundary nearest this time.
    Remove(f64),
    /// Replace every boundary of the demo with these.
    Set(Vec<f64>),
}

/// Everything a human can override.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Overrides {
    /// Per arm, per demo: interior skill boundaries in seconds (from the demo's start).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub boundaries: BTreeMap<String, Vec<Vec<f64>>>,
    /// Per arm, per demo: edits of the detected boundaries, applied in order (the annotator
    /// resolves them from `annotations.toml`, where they name episodes).
    #[serde(skip)]
    pub boundary_edits: BTreeMap<String, Vec<Vec<BoundaryEdit>>>,
    /// Per demo, its name (the episode file), so errors can say which one.
    #[serde(skip)]
    pub demo_names: Vec<String>,
    /// Link decisions.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub links: Vec<LinkOverride>,
    /// Frame selections.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub frames: Vec<FrameOverride>,
    /// Declared n-fold symmetries of object frames (`bottle = 8`), added to the training
    /// config's (see `TrainConfig::symmetries`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub symmetries: BTreeMap<String, u32>,
    /// Declared jaw symmetry, replacing the training config's (see
    /// `TrainConfig::jaw_symmetry`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jaw_symmetry: Option<u32>,
}

impl Overrides {
    /// The training config with this file's declarations applied.
    pub fn declared(&self, config: &crate::TrainConfig) -> crate::TrainConfig {
        let mut c = config.clone();
        c.symmetries
            .extend(self.symmetries.iter().map(|(k, v)| (k.clone(), *v)));
        if let Some(n) = self.jaw_symmetry {
            c.jaw_symmetry = n;
        }
        c
    }

    /// Demo `n`'s name for messages (its episode file, else `demo n`).
    pub fn demo_name(&self, n: usize) -> String {
        self.demo_names
            .get(n)
            .cloned()
            .unwrap_or_else(|| format!("demo {n}"))
    }

    /// The link override for a frame, if any.
    pub fn link(&self, arm: &str, skill: usize, frame: &str) -> Option<bool> {
        self.links
            .iter()
            .find(|o| o.arm == arm && o.skill == skill && o.frame == frame)
            .map(|o| o.linked)
    }

    /// The selection override for a frame, if any.
    pub fn frame(&self, arm: &str, skill: usize, frame: &str) -> Option<bool> {
        self.frames
            .iter()
            .find(|o| o.arm == arm && o.skill == skill && o.frame == frame)
            .map(|o| o.selected)
    }
}
