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

/// Everything a human can override.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Overrides {
    /// Per arm, per demo: interior skill boundaries in seconds (from the demo's start).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub boundaries: BTreeMap<String, Vec<Vec<f64>>>,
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
