//! Human overrides from `annotations.toml`: skill boundaries, forced or suppressed links,
//! pinned or excluded frames. The annotator writes them; training applies them after its
//! own analysis, and the report marks what a human decided.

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
    pub boundaries: BTreeMap<String, Vec<Vec<f64>>>,
    /// Link decisions.
    pub links: Vec<LinkOverride>,
    /// Frame selections.
    pub frames: Vec<FrameOverride>,
}

impl Overrides {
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
