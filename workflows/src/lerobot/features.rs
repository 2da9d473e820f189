//! What an exported frame holds: the demonstration's samples as LeRobot's features, named
//! per dimension (`left.x`, …, `cube.qz`), so a reader never has to guess an order.
//!
//! A recording holds the robot's state and no commands (kinesthetic teaching moves the arm
//! by hand; a teleoperated episode records what the arm did, not what was asked), so the
//! action of a frame is the state the arm reached next: the next sample's end-effector pose
//! and gripper opening, and the last frame's own. Kinesthetic and teleoperated episodes are
//! therefore exported alike.

use std::collections::BTreeMap;

use dynamac_core::{Demonstration, Pose, quat};
use dynamac_recorder::JointTrack;

/// A feature's key in the export.
pub const STATE: &str = "observation.state";
/// The arm joints, when recorded.
pub const JOINTS: &str = "observation.joints";
/// The object poses.
pub const ENVIRONMENT: &str = "observation.environment_state";
/// The action.
pub const ACTION: &str = "action";

/// Per dimension of a pose: position (m), then the unit quaternion (w first, as DynaMAC's
/// model files write it).
const POSE_DIMS: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];

/// One float feature of the export: its key, per-dimension names and, per episode, its
/// values row-major (`frames × names.len()`).
#[derive(Debug, Clone, PartialEq)]
pub struct FloatFeature {
    /// Key (`observation.state`, …).
    pub key: &'static str,
    /// Per dimension its name.
    pub names: Vec<String>,
    /// Per exported episode, its values row-major.
    pub episodes: Vec<Vec<f32>>,
}

/// The float features of the exported episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// `observation.state`, `observation.joints` (when every episode recorded the arms'
    /// joints), `observation.environment_state` (when the task has objects), `action`.
    pub features: Vec<FloatFeature>,
    /// Frames per episode.
    pub lengths: Vec<usize>,
}

/// Names of the state and action dimensions: per arm its pose and `gripper` (m between the
/// jaws).
pub fn state_names(arms: &[String]) -> Vec<String> {
    arms.iter()
        .flat_map(|a| {
            POSE_DIMS
                .iter()
                .map(move |d| format!("{a}.{d}"))
                .chain([format!("{a}.gripper")])
        })
        .collect()
}

/// Names of the environment dimensions: per frame its pose.
pub fn environment_names(frames: &[String]) -> Vec<String> {
    frames
        .iter()
        .flat_map(|f| POSE_DIMS.iter().map(move |d| format!("{f}.{d}")))
        .collect()
}

fn push_pose(out: &mut Vec<f32>, p: &Pose) {
    let t = p.translation.vector;
    let q = quat::to_wxyz(&p.rotation);
    out.extend([t.x, t.y, t.z, q[0], q[1], q[2], q[3]].map(|v| v as f32));
}

/// The state of every arm at sample `i`.
fn push_state(out: &mut Vec<f32>, demo: &Demonstration, i: usize) {
    for arm in demo.arms.values() {
        push_pose(out, &arm.ee.poses[i]);
        out.push(arm.gripper.v[i] as f32);
    }
}

/// The columns of `demos` (resampled, on one grid per demo starting at 0 s); `joints` per
/// demo the arms' joint tracks with the time of the demo's first sample in their own time
/// (`raw_start`), or `None` to leave joints out.
pub fn columns(
    demos: &[&Demonstration],
    joints: Option<&[(f64, BTreeMap<String, JointTrack>)]>,
    rate_hz: f64,
) -> Columns {
    let arms: Vec<String> = demos
        .first()
        .map(|d| d.arms.keys().cloned().collect())
        .unwrap_or_default();
    let frames: Vec<String> = demos
        .first()
        .map(|d| d.frames.keys().cloned().collect())
        .unwrap_or_default();
    let lengths: Vec<usize> = demos.iter().map(|d| d.len()).collect();
    let mut state = FloatFeature {
        key: STATE,
        names: state_names(&arms),
        episodes: Vec::new(),
    };
    let mut action = FloatFeature {
        key: ACTION,
        names: state_names(&arms),
        episodes: Vec::new(),
    };
    let mut env = FloatFeature {
        key: ENVIRONMENT,
        names: environment_names(&frames),
        episodes: Vec::new(),
    };
    for (d, &n) in demos.iter().zip(&lengths) {
        let mut s = Vec::with_capacity(n * state.names.len());
        let mut a = Vec::with_capacity(n * action.names.len());
        let mut e = Vec::with_capacity(n * env.names.len());
        for i in 0..n {
            push_state(&mut s, d, i);
            push_state(&mut a, d, (i + 1).min(n - 1));
            for f in d.frames.values() {
                push_pose(&mut e, &f.poses[i]);
            }
        }
        state.episodes.push(s);
        action.episodes.push(a);
        env.episodes.push(e);
    }
    let mut features = vec![state];
    if let Some(j) = joints.and_then(|j| joint_feature(&arms, j, &lengths, rate_hz)) {
        features.push(j);
    }
    if !frames.is_empty() {
        features.push(env);
    }
    features.push(action);
    Columns { features, lengths }
}

/// `observation.joints`: per arm its joints as the first episode names them, sampled on the
/// demo's grid linearly (as the resampler samples scalars); `None` unless every episode has
/// every arm's joints with those names.
fn joint_feature(
    arms: &[String],
    joints: &[(f64, BTreeMap<String, JointTrack>)],
    lengths: &[usize],
    rate_hz: f64,
) -> Option<FloatFeature> {
    let (_, first) = joints.first()?;
    let layout: Vec<(&String, &Vec<String>)> = arms
        .iter()
        .map(|a| first.get(a).map(|t| (a, &t.names)))
        .collect::<Option<_>>()?;
    let same = joints.iter().all(|(_, js)| {
        layout
            .iter()
            .all(|(a, names)| js.get(*a).is_some_and(|t| &&t.names == names))
    });
    if !same {
        return None;
    }
    let names = layout
        .iter()
        .flat_map(|(a, names)| names.iter().map(move |j| format!("{a}.{j}")))
        .collect();
    let episodes = joints
        .iter()
        .zip(lengths)
        .map(|((start, js), &n)| {
            let mut out = Vec::new();
            for i in 0..n {
                let t = start + i as f64 / rate_hz;
                for (a, _) in &layout {
                    if let Some(track) = js.get(*a) {
                        out.extend(track.sample(t).into_iter().map(|v| v as f32));
                    }
                }
            }
            out
        })
        .collect();
    Some(FloatFeature {
        key: JOINTS,
        names,
        episodes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use dynamac_core::{ArmTrack, PoseTrack, ScalarTrack};
    use nalgebra::{Translation3, UnitQuaternion};

    fn demo(n: usize) -> Demonstration {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let poses: Vec<Pose> = (0..n)
            .map(|i| {
                Pose::from_parts(
                    Translation3::new(i as f64, 0.0, 1.0),
                    UnitQuaternion::identity(),
                )
            })
            .collect();
        let arm = ArmTrack {
            ee: PoseTrack {
                t: t.clone(),
                poses: poses.clone(),
            },
            gripper: ScalarTrack {
                t: t.clone(),
                v: (0..n).map(|i| 0.01 * i as f64).collect(),
            },
        };
        Demonstration {
            arms: [("left".to_string(), arm)].into(),
            frames: [("cube".to_string(), PoseTrack { t, poses })].into(),
            ground_truth: None,
        }
    }

    #[test]
    fn the_action_is_the_next_state_and_the_last_frame_holds() {
        let d = demo(3);
        let c = columns(&[&d], None, 10.0);
        let keys: Vec<_> = c.features.iter().map(|f| f.key).collect();
        assert_eq!(keys, [STATE, ENVIRONMENT, ACTION]);
        let (s, a) = (&c.features[0].episodes[0], &c.features[2].episodes[0]);
        assert_eq!(
            c.features[0].names[..4],
            ["left.x", "left.y", "left.z", "left.qw"]
        );
        assert_eq!(c.features[0].names[7], "left.gripper");
        assert_eq!(&a[..8], &s[8..16], "frame 0's action is frame 1's state");
        assert_eq!(&a[16..], &s[16..], "the last frame holds");
    }

    #[test]
    fn joints_are_sampled_on_the_demo_grid_and_left_out_when_an_episode_lacks_them() {
        let d = demo(3);
        let track = JointTrack {
            names: vec!["j1".into()],
            t: vec![5.0, 5.2],
            positions: vec![vec![0.0], vec![2.0]],
        };
        let js = vec![(5.0, BTreeMap::from([("left".to_string(), track)]))];
        let c = columns(&[&d], Some(&js), 10.0);
        let j = c.features.iter().find(|f| f.key == JOINTS).expect("joints");
        assert_eq!(j.names, ["left.j1"]);
        assert_eq!(j.episodes[0], [0.0, 1.0, 2.0]);
        let none = vec![(5.0, BTreeMap::new())];
        let c = columns(&[&d], Some(&none), 10.0);
        assert!(c.features.iter().all(|f| f.key != JOINTS));
    }
}
