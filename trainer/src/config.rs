//! Training configuration: thresholds, segmentation and the ablations of the benchmark.
//!
//! Serialised into every model file so a model says how it was made.

use dynamac_core::gaussian::Estimation;
use serde::{Deserialize, Serialize};

/// Declares [`Method`] from one list, so [`Method::ALL`], the names and the CLI help cannot
/// drift apart. The first method is the default.
macro_rules! methods {
    (
        $(#[doc = $first_doc:literal])+ $first:ident => $first_name:literal,
        $( $(#[doc = $doc:literal])+ $variant:ident => $name:literal, )+
    ) => {
        methods!(@emit [$(#[doc = $first_doc])+ #[default] $first => $first_name,]
            $( $(#[doc = $doc])+ $variant => $name, )+);
    };
    (@emit [$(#[doc = $first_doc:literal])+ #[default] $first:ident => $first_name:literal,]
        $( $(#[doc = $doc:literal])+ $variant:ident => $name:literal, )+
    ) => {
        /// Which variant of the method to train: DynaMAC or one of the ablations of the
        /// paper's tables.
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash, PartialOrd, Ord,
            Default,
        )]
        #[serde(rename_all = "snake_case")]
        pub enum Method {
            $(#[doc = $first_doc])+
            #[default]
            $first,
            $( $(#[doc = $doc])+ $variant, )+
        }

        impl Method {
            /// Every method, DynaMAC first.
            pub const ALL: &'static [Method] = &[Method::$first, $(Method::$variant),+];

            /// The name used in CLI flags and result files.
            pub fn as_str(&self) -> &'static str {
                match self {
                    Method::$first => $first_name,
                    $(Method::$variant => $name,)+
                }
            }

            /// What the method is, in a sentence (its documentation).
            pub fn summary(&self) -> &'static str {
                match self {
                    Method::$first => concat!($($first_doc),+).trim_ascii(),
                    $(Method::$variant => concat!($($doc),+).trim_ascii(),)+
                }
            }
        }
    };
}

methods! {
    /// Full DynaMAC: dynamic frames, link analysis, virtual frames, selection.
    Dynamac => "dynamac",
    /// Vanilla MiDiGaP/TAPAS: every frame taken at t = 0 (of the demo, and of the episode at
    /// run time); no link analysis, no virtual frames.
    StaticFrames => "static_frames",
    /// Dynamic frames without link analysis (held objects' streams stay in).
    NoLinkAnalysis => "no_link_analysis",
    /// Plain multi-stream learning with moving frames: no link analysis, no virtual frames
    /// (the collapse of the paper's section "Manipulation in Dynamic Environments").
    VanillaDynamic => "vanilla_dynamic",
    /// Dynamic frames with link analysis but no virtual frames.
    NoVirtualFrames => "no_virtual_frames",
    /// Dynamic frames, links and virtual frames, but every unlinked candidate kept.
    NoSelection => "no_selection",
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(feature = "clap")]
impl clap::ValueEnum for Method {
    fn value_variants<'a>() -> &'a [Self] {
        Method::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.as_str()).help(self.summary()))
    }
}

impl Method {
    /// The columns of the paper's tables: DynaMAC, the static-frame baseline and the three
    /// ablations (what `dynamac bench` runs unless told otherwise).
    pub const BENCHMARK: [Method; 5] = [
        Method::Dynamac,
        Method::StaticFrames,
        Method::NoLinkAnalysis,
        Method::NoVirtualFrames,
        Method::NoSelection,
    ];

    /// Parses [`Method::as_str`] names.
    pub fn parse(s: &str) -> Option<Method> {
        Method::ALL.iter().copied().find(|m| m.as_str() == s)
    }

    /// Frames move at run time (everything but the static-frame ablation).
    pub fn dynamic_frames(&self) -> bool {
        !matches!(self, Method::StaticFrames)
    }

    /// Linked frames are dropped.
    pub fn link_analysis(&self) -> bool {
        matches!(
            self,
            Method::Dynamac | Method::NoVirtualFrames | Method::NoSelection
        )
    }

    /// Virtual end-effector frames are added at skill starts.
    pub fn virtual_frames(&self) -> bool {
        matches!(
            self,
            Method::Dynamac | Method::NoLinkAnalysis | Method::NoSelection
        )
    }

    /// Frames are selected by relative precision ω.
    pub fn selection(&self) -> bool {
        !matches!(self, Method::NoSelection)
    }
}

/// Skill segmentation (TAPAS-style).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SegmentationConfig {
    /// Gripper openings below this (metres) count as closed.
    pub gripper_closed_below: f64,
    /// Also split at end-effector speed minima (when every demo has the same number of them
    /// between gripper events).
    pub speed_minima: bool,
    /// A speed minimum is a run of steps with speed below this fraction of the demo's peak.
    pub speed_threshold: f64,
    /// A minimum must last at least this many seconds.
    pub min_pause: f64,
    /// Boundaries closer than this (seconds) to the ends of the demo or to another boundary are
    /// dropped.
    pub min_skill_duration: f64,
    /// A final rest of the end-effector lasting at least this many seconds in every demo (speed
    /// below `speed_threshold × peak` to the end) becomes a skill of its own: holding. Its
    /// virtual frame is where the arm came to rest, so the arm holds there instead of following
    /// frames that others move meanwhile (the pan arm while the other sweeps). `None`: never.
    pub terminal_hold: Option<f64>,
}

impl Default for SegmentationConfig {
    fn default() -> Self {
        Self {
            gripper_closed_below: 0.04,
            speed_minima: false,
            speed_threshold: 0.05,
            min_pause: 0.25,
            min_skill_duration: 0.5,
            terminal_hold: Some(1.0),
        }
    }
}

/// Kinematic-link analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LinkConfig {
    /// τ_M: geometric-mean std (m / rad) under which a step counts as linked.
    pub tau_m: f64,
    /// A frame is linked in a skill when the longest run of steps with `M < τ_M` covers at least
    /// this fraction of the skill: brief pre-grasp dips do not count.
    pub min_fraction: f64,
    /// Co-motion: within a demo the end-effector→frame pose counts as constant when its
    /// position stays within this many metres of its median over the skill...
    pub co_motion_position: f64,
    /// ...and its rotation within this many radians (full angle)...
    pub co_motion_rotation: f64,
    /// ...while the end-effector itself travels at least this far (metres).
    pub co_motion_min_travel: f64,
    /// Fraction of demos that must show co-motion for the co-motion signal to report a link.
    pub co_motion_demos: f64,
    /// Fraction of a skill's steps at which the end-effector→frame pose must be within the
    /// co-motion tolerances for a demo to count as co-moving.
    pub co_motion_steps: f64,
    /// Which signals decide a link.
    pub rule: LinkRule,
}

/// How the two link signals combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkRule {
    /// Only the paper's precision signal (sustained `M < τ_M`).
    Precision,
    /// Only within-demo co-motion.
    CoMotion,
    /// Either signal.
    Either,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            tau_m: 0.01,
            min_fraction: 0.5,
            // A held object also slides a few millimetres in the hand: the twin's StoreItem
            // item 5-8 mm in 2 of 5 lessons, with 1 mm of motion-capture error per axis on
            // top. At 1 cm co-motion held in 3 or 4 of 5 demos depending on the recording,
            // and the arm then followed its own item's frame and never carried it.
            co_motion_position: 0.02,
            // A held object turns in the hand as it is dragged or pushed: 1.5-2.7 degrees
            // for the twin's dustpan slid on the table, with a motion-capture error of 0.5
            // degrees per axis on top (docs/twin.md). At 0.05 rad (2.9 degrees) the pan showed
            // co-motion in 3 of 5 taught demos, stayed a candidate, and the arm followed its
            // own pan's frame and never slid it; 0.1 rad holds it in 5 of 5.
            co_motion_rotation: 0.1,
            co_motion_min_travel: 0.05,
            co_motion_demos: 0.8,
            co_motion_steps: 0.9,
            // Evidence (tests/tests/links_vs_ground_truth.rs, all 8 DynaBench tasks): co-motion
            // finds all 12 true links with no false one; the precision signal also fires where
            // another agent moves the frame and this arm moves precisely relative to it
            // (approaching the cube the other arm carries, retreating from it).
            rule: LinkRule::CoMotion,
        }
    }
}

/// Everything that shapes a trained model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// The method or ablation.
    pub method: Method,
    /// Control rate, Hz: demos are resampled to it and the policy steps at it.
    pub rate_hz: f64,
    /// Skill segmentation.
    pub segmentation: SegmentationConfig,
    /// Link analysis.
    pub links: LinkConfig,
    /// τ_ω: keep frames whose relative precision exceeds it.
    pub tau_omega: f64,
    /// Per-step covariance estimation (diagonal with a floor by default; MiDiGaP).
    pub estimation: Estimation,
    /// The base policy the streams are fitted with (MiDiGaP unless told otherwise; absent
    /// in version-1 model files, which are all MiDiGaP).
    #[serde(default)]
    pub base: crate::stream::BaseConfig,
    /// Offer the `world` frame as a static candidate.
    pub world_frame: bool,
    /// Minimum number of demonstrations.
    pub min_demos: usize,
    /// Object frames that look the same after an n-fold turn about their z axis
    /// (`bottle = 8`): see [`crate::symmetry`]. Absent frames are not symmetric.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub symmetries: std::collections::BTreeMap<String, u32>,
    /// The gripper's open jaws look the same after an n-fold turn about the approach axis
    /// (2 for parallel jaws; 1: not symmetric, e.g. when joint limits forbid the other roll).
    /// Skills that start with the gripper open are aligned and executed modulo that turn
    /// (see [`crate::hand`]).
    pub jaw_symmetry: u32,
    /// A skill in which an object frame is linked models the *carried object's* pose rather
    /// than the end-effector's, so how it was grasped does not spread the streams
    /// (see [`crate::hand`]). `false` models the end-effector, as the paper does.
    pub carried_object: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            method: Method::Dynamac,
            rate_hz: 20.0,
            segmentation: SegmentationConfig::default(),
            links: LinkConfig::default(),
            // Precision weighting already mutes weak streams (as the paper finds), so success
            // hardly moves between 0.1 and 0.3; τ_ω = 0 keeps every frame and fails
            // store_bottle under motion. Higher values drop *all* of four equally precise
            // frames (ω = 0.25 each), so 0.1 (docs/benchmark.md, section "Why the defaults
            // are what they are": τ_ω).
            tau_omega: 0.1,
            estimation: Estimation::default(),
            base: crate::stream::BaseConfig::Midigap,
            world_frame: true,
            min_demos: 2,
            symmetries: Default::default(),
            // A robot's gripper need not be symmetric (cables, joint limits); the user says so.
            jaw_symmetry: 1,
            // A carrying skill is about the object, and how it was grasped (which side, a few
            // millimetres off) spreads the end-effector's streams but not the object's; on
            // DynaBench this beats the paper's end-effector streams on every demo set tried,
            // at a small cost on store_bottle under motion (docs/benchmark.md, section "Why
            // the defaults are what they are": carried-object streams).
            carried_object: true,
        }
    }
}

impl TrainConfig {
    /// The default configuration for a method.
    pub fn for_method(method: Method) -> Self {
        Self {
            method,
            ..Self::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_has_one_name_that_parses_back() {
        assert_eq!(Method::ALL.len(), 6);
        assert!(Method::ALL.contains(&Method::VanillaDynamic));
        for m in Method::ALL {
            assert_eq!(Method::parse(m.as_str()), Some(*m));
            assert!(!m.summary().is_empty());
        }
        assert_eq!(Method::default(), Method::Dynamac);
        assert!(Method::BENCHMARK.iter().all(|m| Method::ALL.contains(m)));
    }
}
