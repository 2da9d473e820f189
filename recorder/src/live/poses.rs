//! The newest sample of each topic read as the robot's state (end-effector poses, gripper
//! openings, object poses) with the topic map, for a live view while recording. Invalid poses
//! are left out rather than drawn.

use std::collections::BTreeMap;

use dynamac_core::Pose;

use super::dds::Payload;
use crate::topics::{ObjectSource, TopicMap};

/// The robot as its newest messages show it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LivePoses {
    /// End-effector pose per arm.
    pub ee: BTreeMap<String, Pose>,
    /// Gripper opening per arm, metres (the sum of the finger joints).
    pub gripper: BTreeMap<String, f64>,
    /// Pose per object.
    pub frames: BTreeMap<String, Pose>,
}

fn checked(what: &str, p: &crate::msg::RosPose) -> Option<Pose> {
    let (pos, q) = p.parts();
    dynamac_core::pose::from_parts_checked(|| what.to_string(), pos, q).ok()
}

/// Reads `latest` (newest payload per topic) with `topics`, each arm's pose through its
/// base in `topics.bases`.
pub fn live_poses(topics: &TopicMap, latest: &BTreeMap<&str, &Payload>) -> LivePoses {
    let mut out = LivePoses::default();
    for (arm, t) in &topics.arms {
        if let Some(Payload::Pose(m)) = latest.get(t.ee_pose.as_str())
            && let Some(p) = checked(&t.ee_pose, &m.pose)
        {
            // Through the arm's base: franka_ros2 publishes in the base frame.
            out.ee.insert(arm.clone(), topics.base(arm) * p);
        }
        if let Some(Payload::Joints(j)) = t.gripper.as_deref().and_then(|g| latest.get(g)) {
            let w: Option<f64> = t.gripper_joints.iter().map(|n| j.position_of(n)).sum();
            if let Some(w) = w.filter(|w| w.is_finite()) {
                out.gripper.insert(arm.clone(), w);
            }
        }
    }
    for (name, src) in &topics.objects {
        let pose = match (src, latest.get(src.topic())) {
            (ObjectSource::Pose { topic }, Some(Payload::Pose(m))) => checked(topic, &m.pose),
            (
                ObjectSource::Tf {
                    topic,
                    child_frame,
                    parent_frame,
                },
                Some(Payload::Tf(m)),
            ) => m
                .transforms
                .iter()
                .find(|t| {
                    &t.child_frame_id == child_frame
                        && parent_frame
                            .as_ref()
                            .is_none_or(|p| &t.header.frame_id == p)
                })
                .and_then(|t| checked(topic, &t.transform)),
            _ => None,
        };
        if let Some(p) = pose {
            out.frames.insert(name.clone(), p);
        }
    }
    out
}
