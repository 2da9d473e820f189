//! Algorithm 1's input, `{f}`: the candidate frames of one arm, and where each frame's pose
//! comes from in a demonstration.

use std::collections::BTreeMap;

use dynamac_core::pose::Pose;
use dynamac_core::{Demonstration, PoseTrack};

use crate::config::TrainConfig;
use crate::model::FrameKind;

/// A candidate frame of an arm.
#[derive(Debug, Clone)]
pub(super) struct Candidate {
    /// The frame's name in models and reports (`world`, `cup`, `left_ee`, `right_ee@skill2`).
    pub name: String,
    pub kind: FrameKind,
    /// Object frame name or other arm name.
    pub source: String,
    /// Virtual frames: the skill whose start pose they are.
    pub skill: Option<usize>,
}

/// The initial frames `{f}` of `arm`: the world (when configured), every object, and every
/// other arm's end-effector, the dynamic frame that couples a bimanual task without a leader.
pub(super) fn candidate_frames(
    arm: &str,
    arms: &[&String],
    objects: &[&String],
    config: &TrainConfig,
) -> Vec<Candidate> {
    let mut v = Vec::new();
    if config.world_frame {
        v.push(Candidate {
            name: "world".into(),
            kind: FrameKind::World,
            source: String::new(),
            skill: None,
        });
    }
    v.extend(objects.iter().map(|name| Candidate {
        name: (*name).clone(),
        kind: FrameKind::Object,
        source: (*name).clone(),
        skill: None,
    }));
    v.extend(
        arms.iter()
            .filter(|o| o.as_str() != arm)
            .map(|other| Candidate {
                name: format!("{other}_ee"),
                kind: FrameKind::OtherArm,
                source: (*other).clone(),
                skill: None,
            }),
    );
    v
}

/// `EE_{t_k}`: the virtual frame of `arm` at the start of skill `k`.
pub(super) fn virtual_frame(arm: &str, k: usize) -> Candidate {
    Candidate {
        name: format!("{arm}_ee@skill{k}"),
        kind: FrameKind::Virtual,
        source: arm.into(),
        skill: Some(k),
    }
}

/// Frame names per arm a dataset offers as candidates (for reports before training).
pub fn candidate_names(
    demo: &Demonstration,
    config: &TrainConfig,
) -> BTreeMap<String, Vec<String>> {
    let arms: Vec<&String> = demo.arms.keys().collect();
    let objects: Vec<&String> = demo.frames.keys().collect();
    arms.iter()
        .map(|a| {
            let names = candidate_frames(a, &arms, &objects, config)
                .into_iter()
                .map(|c| c.name)
                .collect();
            ((*a).clone(), names)
        })
        .collect()
}

/// Pose of a candidate frame in demo `demo` of `arm` at fractional sample `x`.
///
/// Dynamic frames are sampled where they are at `x`; static ones (the `static_frames`
/// baseline) at the demo's first sample. A virtual frame is the pose skill `j` models (its
/// hand, `hand_offset(j)`) at that skill's start. Another arm's frame is that arm's
/// end-effector turned by its jaws, `other_hand(arm, x)`.
#[allow(clippy::too_many_arguments)]
pub(super) fn frame_pose(
    c: &Candidate,
    demo: &Demonstration,
    arm: &str,
    bounds: &[usize],
    x: f64,
    dynamic: bool,
    hand_offset: impl Fn(usize) -> Pose,
    other_hand: impl Fn(&str, f64) -> Pose,
) -> Pose {
    let x = if dynamic { x } else { 0.0 };
    let sample = |track: &PoseTrack| {
        if dynamic {
            track.at_index(x)
        } else {
            track.poses[0]
        }
    };
    match c.kind {
        FrameKind::World => Pose::identity(),
        FrameKind::Virtual => {
            let j = c.skill.unwrap_or(0);
            demo.arms[arm].ee.poses[bounds[j]] * hand_offset(j)
        }
        FrameKind::Object => sample(&demo.frames[&c.source]),
        // Frozen frames are frozen unturned: the jaws' turn is chosen after the snapshot.
        FrameKind::OtherArm if !dynamic => sample(&demo.arms[&c.source].ee),
        FrameKind::OtherArm => sample(&demo.arms[&c.source].ee) * other_hand(&c.source, x),
    }
}
