//! Which topic carries what: per arm its end-effector pose and gripper, per object its pose.
//!
//! The topic map is stored in `dataset.toml` and inside every episode, so an episode file can
//! be turned into a [`dynamac_core::Demonstration`] without outside knowledge, and a dataset
//! can refuse an episode recorded with different wiring.
//!
//! Presets (`assets/presets/*.toml`) are templates: `{arm}` and `{object}` in topic names are
//! replaced by the names the user chose, so one preset serves any number of objects.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::calibration::BasePose;
use crate::error::{RecorderError, Result};
use crate::msg::MsgType;

fn default_world() -> String {
    "world".to_string()
}

/// Topics of one arm.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmTopics {
    /// End-effector pose (`geometry_msgs/msg/PoseStamped`): in the world, or in the arm's
    /// base frame read through [`TopicMap::bases`].
    pub ee_pose: String,
    /// Gripper joint states (`sensor_msgs/msg/JointState`). Absent for an arm without a
    /// gripper (a tool on its flange): its demonstrations then have a constant gripper track
    /// of [`crate::reader::NO_GRIPPER_OPENING`] (closed) at its pose's stamps, which the
    /// trainer reads as a hand that never opens: no gripper events, closed jaws, and a policy
    /// that commands that constant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gripper: Option<String>,
    /// Finger joints whose positions add up to the opening (a Franka hand's two fingers each
    /// move half the width); empty exactly when there is no gripper topic.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gripper_joints: Vec<String>,
    /// Arm joint states (`sensor_msgs/msg/JointState`), recorded for review only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_states: Option<String>,
}

/// Where an object's pose comes from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectSource {
    /// A `geometry_msgs/msg/PoseStamped` topic of its own.
    Pose {
        /// The topic.
        topic: String,
    },
    /// A transform in a `tf2_msgs/msg/TFMessage` topic (a mocap bridge publishing `/tf`).
    Tf {
        /// The topic, usually `/tf`.
        topic: String,
        /// `child_frame_id` of the object's transform.
        child_frame: String,
        /// Required `header.frame_id`; any parent is accepted when absent (it is then taken
        /// to be the world).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        parent_frame: Option<String>,
    },
}

impl ObjectSource {
    /// The topic this source reads.
    pub fn topic(&self) -> &str {
        match self {
            ObjectSource::Pose { topic } | ObjectSource::Tf { topic, .. } => topic,
        }
    }

    /// The message type of that topic.
    pub fn msg_type(&self) -> MsgType {
        match self {
            ObjectSource::Pose { .. } => MsgType::PoseStamped,
            ObjectSource::Tf { .. } => MsgType::TfMessage,
        }
    }
}

/// Which image message a camera topic carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraKind {
    /// `sensor_msgs/msg/Image` (raw pixels).
    #[default]
    Raw,
    /// `sensor_msgs/msg/CompressedImage` (JPEG/PNG, e.g. `.../image_raw/compressed`).
    Compressed,
}

/// A camera topic: recorded into episodes for review (Foxglove shows it next to the poses),
/// optional while recording and not part of the [`dynamac_core::Demonstration`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraTopic {
    /// The topic, e.g. `/camera/color/image_raw`.
    pub topic: String,
    /// Raw or compressed (default raw).
    #[serde(default)]
    pub kind: CameraKind,
}

impl CameraTopic {
    /// The message type of the topic.
    pub fn msg_type(&self) -> MsgType {
        match self.kind {
            CameraKind::Raw => MsgType::Image,
            CameraKind::Compressed => MsgType::CompressedImage,
        }
    }
}

/// The wiring of one recording setup.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopicMap {
    /// `frame_id` written into the headers of the poses we publish (demonstrations are in
    /// the world frame).
    #[serde(default = "default_world")]
    pub world_frame: String,
    /// Per arm (`left`, `right`, or `arm`) its topics.
    pub arms: BTreeMap<String, ArmTopics>,
    /// Per object (frame) name its source.
    #[serde(default)]
    pub objects: BTreeMap<String, ObjectSource>,
    /// Per camera name its topic. Optional: absent from the TOML (and from files written
    /// before cameras existed) means none, and an empty map is not written, so setups
    /// without cameras serialise exactly as before.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub cameras: BTreeMap<String, CameraTopic>,
    /// A simulator's ground truth (`std_msgs/msg/String`, JSON; see [`GROUND_TRUTH_TOPIC`]):
    /// recorded when present, turned into the episode's ground truth by the reader. Off
    /// unless asked for (`dynamac record --ground-truth`): a real robot has none, and a map
    /// without it serialises exactly as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_truth: Option<String>,
    /// Per arm the pose of its base in the world, which the arm's `ee_pose` messages are
    /// read through (`world = base · ee`): franka_ros2 publishes `current_pose` in the
    /// arm's base frame. In a preset or `dataset.toml` these are explicit calibrations
    /// ([`crate::calibration`]); in an episode, the bases that episode was recorded with,
    /// whichever source they came from. An arm without one is read as a world pose, so maps
    /// written before bases existed read as before, and an empty map is not written.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub bases: BTreeMap<String, BasePose>,
}

/// The topic `dynamac sim-robot --ground-truth` publishes its ground truth on.
pub const GROUND_TRUTH_TOPIC: &str = "/dynamac/ground_truth";

/// The role a topic plays, for error messages and type checks.
/// What a topic carries, structured (the recorder's health block groups topics by it: one
/// line per arm, with names that tell an arm's gripper topic from its joint states, which
/// franka_ros2 both calls `joint_states`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Part {
    /// An arm's end-effector pose.
    Pose {
        /// The arm.
        arm: String,
    },
    /// An arm's gripper (its finger joints).
    Gripper {
        /// The arm.
        arm: String,
    },
    /// An arm's joint states.
    Joints {
        /// The arm.
        arm: String,
    },
    /// An object's pose.
    Object {
        /// The object.
        name: String,
    },
    /// A camera's frames.
    Camera {
        /// The camera.
        name: String,
    },
    /// The simulator's ground truth.
    GroundTruth,
}

impl Part {
    /// The arm it belongs to, if any.
    pub fn arm(&self) -> Option<&str> {
        match self {
            Part::Pose { arm } | Part::Gripper { arm } | Part::Joints { arm } => Some(arm),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Role {
    pub what: String,
    pub part: Part,
    pub msg_type: MsgType,
    /// Whether two roles may share the topic (TF topics carry many objects; a JointState
    /// topic may carry the fingers and the arm joints).
    pub shareable: bool,
    /// Whether an episode without this topic is unusable for training (poses, grippers,
    /// objects); arm joint states and cameras are recorded when present.
    pub required: bool,
}

impl TopicMap {
    /// Parses TOML and validates.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        let config = |problem: String| RecorderError::Config {
            path: path.to_path_buf(),
            problem: format!("topic map: {problem}"),
        };
        let map: TopicMap = toml::from_str(text).map_err(|e| config(e.to_string()))?;
        // Named with the file: a map that parses but does not hold together is bad input too.
        map.validate().map_err(|e| match e {
            RecorderError::TopicMap(problem) => config(problem),
            e => e,
        })?;
        Ok(map)
    }

    /// Reads and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| RecorderError::io(path, "reading topic map", e))?;
        Self::from_toml_str(&text, path)
    }

    /// As TOML.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| RecorderError::TopicMap(format!("cannot serialise: {e}")))
    }

    /// Arm names, sorted.
    pub fn arm_names(&self) -> Vec<String> {
        self.arms.keys().cloned().collect()
    }

    /// The pose of `arm`'s base in the world (identity when the map has none).
    pub fn base(&self, arm: &str) -> dynamac_core::Pose {
        self.bases
            .get(arm)
            .and_then(|b| b.to_pose(arm).ok())
            .unwrap_or_else(dynamac_core::Pose::identity)
    }

    /// Camera names, sorted.
    pub fn camera_names(&self) -> Vec<String> {
        self.cameras.keys().cloned().collect()
    }

    /// Object (frame) names, sorted.
    pub fn frame_names(&self) -> Vec<String> {
        self.objects.keys().cloned().collect()
    }

    pub(crate) fn roles(&self) -> Vec<(String, Role)> {
        let mut out = Vec::new();
        for (arm, t) in &self.arms {
            out.push((
                t.ee_pose.clone(),
                Role {
                    what: format!("arm {arm} end-effector pose"),
                    part: Part::Pose { arm: arm.clone() },
                    msg_type: MsgType::PoseStamped,
                    shareable: false,
                    required: true,
                },
            ));
            if let Some(g) = &t.gripper {
                out.push((
                    g.clone(),
                    Role {
                        what: format!("arm {arm} gripper"),
                        part: Part::Gripper { arm: arm.clone() },
                        msg_type: MsgType::JointState,
                        shareable: true,
                        required: true,
                    },
                ));
            }
            if let Some(j) = &t.joint_states {
                out.push((
                    j.clone(),
                    Role {
                        what: format!("arm {arm} joint states"),
                        part: Part::Joints { arm: arm.clone() },
                        msg_type: MsgType::JointState,
                        shareable: true,
                        required: false,
                    },
                ));
            }
        }
        for (name, src) in &self.objects {
            out.push((
                src.topic().to_string(),
                Role {
                    what: format!("object {name}"),
                    part: Part::Object { name: name.clone() },
                    msg_type: src.msg_type(),
                    shareable: matches!(src, ObjectSource::Tf { .. }),
                    required: true,
                },
            ));
        }
        for (name, cam) in &self.cameras {
            out.push((
                cam.topic.clone(),
                Role {
                    what: format!("camera {name}"),
                    part: Part::Camera { name: name.clone() },
                    msg_type: cam.msg_type(),
                    shareable: false,
                    required: false,
                },
            ));
        }
        if let Some(t) = &self.ground_truth {
            out.push((
                t.clone(),
                Role {
                    what: "ground truth".into(),
                    part: Part::GroundTruth,
                    msg_type: MsgType::String,
                    shareable: false,
                    required: false,
                },
            ));
        }
        out
    }

    /// Every topic once, with its type, sorted by topic name.
    pub fn channels(&self) -> Vec<(String, MsgType)> {
        let mut m = BTreeMap::new();
        for (topic, role) in self.roles() {
            m.entry(topic).or_insert(role.msg_type);
        }
        m.into_iter().collect()
    }

    /// The type of `topic`, if the map uses it.
    pub fn topic_type(&self, topic: &str) -> Option<MsgType> {
        self.roles()
            .into_iter()
            .find(|(t, _)| t == topic)
            .map(|(_, r)| r.msg_type)
    }

    /// Checks names, topics and that no topic plays two incompatible roles.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(RecorderError::TopicMap(m));
        if self.arms.is_empty() {
            return bad("no arms".into());
        }
        for (arm, t) in &self.arms {
            if arm.trim().is_empty() {
                return bad("an arm has an empty name".into());
            }
            match (&t.gripper, t.gripper_joints.is_empty()) {
                (Some(_), true) => {
                    return bad(format!(
                        "arm {arm}: gripper_joints is empty (list the finger joints)"
                    ));
                }
                (None, false) => {
                    return bad(format!(
                        "arm {arm}: gripper_joints {:?} without a gripper topic (name the \
                         gripper's joint states topic, or drop gripper_joints for an arm \
                         without a gripper)",
                        t.gripper_joints
                    ));
                }
                _ => {}
            }
        }
        for (name, src) in &self.objects {
            if name.trim().is_empty() {
                return bad("an object has an empty name".into());
            }
            if self.arms.contains_key(name) {
                return bad(format!("object {name} has the name of an arm"));
            }
            if let ObjectSource::Tf { child_frame, .. } = src
                && child_frame.is_empty()
            {
                return bad(format!("object {name}: empty child_frame"));
            }
        }
        for name in self.cameras.keys() {
            if name.trim().is_empty() {
                return bad("a camera has an empty name".into());
            }
        }
        for (arm, b) in &self.bases {
            if !self.arms.contains_key(arm) {
                return bad(format!("bases.{arm} is not an arm of the map"));
            }
            b.to_pose(&format!("bases.{arm}"))
                .map_err(RecorderError::TopicMap)?;
        }
        let mut seen: BTreeMap<String, Role> = BTreeMap::new();
        for (topic, role) in self.roles() {
            if !topic.starts_with('/') || topic.len() < 2 || topic.contains(char::is_whitespace) {
                return bad(format!(
                    "{}: topic {topic:?} is not an absolute ROS topic name",
                    role.what
                ));
            }
            if let Some(prev) = seen.get(&topic) {
                if prev.msg_type != role.msg_type {
                    return bad(format!(
                        "topic {topic} is used as {} ({}) and as {} ({})",
                        prev.what,
                        prev.msg_type.name(),
                        role.what,
                        role.msg_type.name()
                    ));
                }
                if !(prev.shareable && role.shareable) {
                    return bad(format!(
                        "topic {topic} is used both as {} and as {}",
                        prev.what, role.what
                    ));
                }
            } else {
                seen.insert(topic, role);
            }
        }
        Ok(())
    }

    /// Human-readable differences from `other` (empty when equal), for setup checks.
    pub fn differences(&self, other: &TopicMap) -> Vec<String> {
        let mut out = Vec::new();
        if self.world_frame != other.world_frame {
            out.push(format!(
                "world frame {:?} vs {:?}",
                self.world_frame, other.world_frame
            ));
        }
        diff_entries("arm", "topics", &self.arms, &other.arms, &mut out);
        diff_entries("object", "source", &self.objects, &other.objects, &mut out);
        diff_entries("camera", "topic", &self.cameras, &other.cameras, &mut out);
        if self.ground_truth != other.ground_truth {
            out.push(format!(
                "ground truth topic {:?} vs {:?}",
                self.ground_truth, other.ground_truth
            ));
        }
        // Bases are not compared: a lab recalibrates between sessions, and every episode
        // carries the bases it was recorded with, which the reader applies.
        out
    }

    /// A map from the named built-in preset.
    pub fn from_preset(preset: &str, arms: &[&str], objects: &[&str]) -> Result<Self> {
        Preset::builtin(preset)?.topic_map(arms, objects)
    }
}

/// Arm topics with `{arm}` placeholders.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmTemplate {
    /// See [`ArmTopics::ee_pose`].
    pub ee_pose: String,
    /// See [`ArmTopics::gripper`].
    pub gripper: String,
    /// See [`ArmTopics::gripper_joints`].
    pub gripper_joints: Vec<String>,
    /// See [`ArmTopics::joint_states`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_states: Option<String>,
}

/// The topics one arm is commanded on, by `dynamac deploy` and `dynamac teleop`. Not part of
/// the [`TopicMap`]: a recording never holds them, and a dataset recorded before they
/// existed stays valid.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandTopics {
    /// Target end-effector pose in the world (`geometry_msgs/msg/PoseStamped`), the
    /// equilibrium pose of a Cartesian impedance controller.
    pub target_pose: String,
    /// Optional Cartesian velocity command (`geometry_msgs/msg/TwistStamped`, m/s and rad/s
    /// in the world frame), for MoveIt Servo's `delta_twist_cmds`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twist: Option<String>,
    /// Gripper opening command, metres (`std_msgs/msg/Float64`).
    pub gripper: String,
    /// Optional fused 6×6 covariance of the target (`std_msgs/msg/Float64MultiArray`,
    /// row-major, tangent order `[px, py, pz, rx, ry, rz]`), for a controller that sets its
    /// stiffness from it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance: Option<String>,
}

impl CommandTopics {
    /// Every topic with its type.
    pub fn channels(&self) -> Vec<(String, MsgType)> {
        let mut out = vec![
            (self.target_pose.clone(), MsgType::PoseStamped),
            (self.gripper.clone(), MsgType::Float64),
        ];
        if let Some(t) = &self.twist {
            out.push((t.clone(), MsgType::TwistStamped));
        }
        if let Some(t) = &self.covariance {
            out.push((t.clone(), MsgType::Float64MultiArray));
        }
        out
    }

    fn substitute(&self, arm: &str) -> Self {
        let sub = |s: &str| s.replace("{arm}", arm);
        Self {
            target_pose: sub(&self.target_pose),
            twist: self.twist.as_deref().map(sub),
            gripper: sub(&self.gripper),
            covariance: self.covariance.as_deref().map(sub),
        }
    }
}

/// A topic-map template for a robot setup.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Preset name (file stem).
    pub name: String,
    /// One line for humans.
    #[serde(default)]
    pub description: String,
    /// Arm names used when the caller names none.
    pub arms: Vec<String>,
    /// See [`TopicMap::world_frame`].
    #[serde(default = "default_world")]
    pub world_frame: String,
    /// Per-arm topics; `{arm}` is replaced by the arm name.
    pub arm: ArmTemplate,
    /// Per-object source; `{object}` is replaced by the object name.
    pub object: ObjectSource,
    /// Per-arm command topics; `{arm}` is replaced by the arm name. A preset without them
    /// can record but not command.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<CommandTopics>,
    /// Explicit base calibrations per arm (`[bases.left] p = [x, y, z]`,
    /// `q = [w, x, y, z]`), for a lab without `/tf_static`; see [`crate::calibration`].
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub bases: BTreeMap<String, BasePose>,
}

const BUILTIN: &[(&str, &str)] = &[
    (
        "franka-bimanual",
        include_str!("../../assets/presets/franka-bimanual.toml"),
    ),
    (
        "franka-single",
        include_str!("../../assets/presets/franka-single.toml"),
    ),
];

impl Preset {
    /// Names of the presets compiled into the crate.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A preset compiled into the crate (`franka-bimanual`, `franka-single`).
    pub fn builtin(name: &str) -> Result<Self> {
        let (_, text) = BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            RecorderError::TopicMap(format!(
                "no preset {name:?}; built-in presets: {:?}",
                Self::builtin_names()
            ))
        })?;
        Self::from_toml_str(text, Path::new(&format!("assets/presets/{name}.toml")))
    }

    /// Parses a preset.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        toml::from_str(text).map_err(|e| RecorderError::Config {
            path: path.to_path_buf(),
            problem: format!("preset: {e}"),
        })
    }

    /// Reads a preset file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| RecorderError::io(path, "reading preset", e))?;
        Self::from_toml_str(&text, path)
    }

    /// The command topics of these arms (the preset's own when empty), checked against the
    /// topic map of the same arms so a command never goes out on a state topic.
    pub fn command_topics(&self, arms: &[&str]) -> Result<BTreeMap<String, CommandTopics>> {
        let template = self.command.as_ref().ok_or_else(|| {
            RecorderError::TopicMap(format!(
                "preset {} has no [command] topics: it can record but not command a robot",
                self.name
            ))
        })?;
        let names: Vec<String> = if arms.is_empty() {
            self.arms.clone()
        } else {
            arms.iter().map(|s| s.to_string()).collect()
        };
        let state = self.topic_map(arms, &[])?;
        let state_topics: BTreeSet<String> = state.channels().into_iter().map(|(t, _)| t).collect();
        let mut out = BTreeMap::new();
        let mut seen = BTreeSet::new();
        for arm in names {
            let topics = template.substitute(&arm);
            for (t, _) in topics.channels() {
                if state_topics.contains(&t) {
                    return Err(RecorderError::TopicMap(format!(
                        "preset {}: command topic {t} of arm {arm} is also a state topic",
                        self.name
                    )));
                }
                if !seen.insert(t.clone()) {
                    return Err(RecorderError::TopicMap(format!(
                        "preset {}: command topic {t} is used twice (does the template lack {{arm}}?)",
                        self.name
                    )));
                }
            }
            out.insert(arm, topics);
        }
        Ok(out)
    }

    /// The topic map for these arms (the preset's own when empty) and objects; fails if the
    /// result is inconsistent, e.g. two arms with a template that has no `{arm}`.
    pub fn topic_map(&self, arms: &[&str], objects: &[&str]) -> Result<TopicMap> {
        let arm_names: Vec<String> = if arms.is_empty() {
            self.arms.clone()
        } else {
            arms.iter().map(|s| s.to_string()).collect()
        };
        let sub_arm = |s: &str, arm: &str| s.replace("{arm}", arm);
        let mut map = TopicMap {
            world_frame: self.world_frame.clone(),
            arms: BTreeMap::new(),
            objects: BTreeMap::new(),
            cameras: BTreeMap::new(),
            ground_truth: None,
            bases: self
                .bases
                .iter()
                .filter(|(a, _)| arm_names.contains(a))
                .map(|(a, b)| (a.clone(), *b))
                .collect(),
        };
        for arm in &arm_names {
            let t = &self.arm;
            let topics = ArmTopics {
                ee_pose: sub_arm(&t.ee_pose, arm),
                gripper: Some(sub_arm(&t.gripper, arm)),
                gripper_joints: t.gripper_joints.iter().map(|j| sub_arm(j, arm)).collect(),
                joint_states: t.joint_states.as_deref().map(|j| sub_arm(j, arm)),
            };
            if map.arms.insert(arm.clone(), topics).is_some() {
                return Err(RecorderError::TopicMap(format!("arm {arm} named twice")));
            }
        }
        for obj in objects {
            let sub = |s: &str| s.replace("{object}", obj);
            let src = match &self.object {
                ObjectSource::Pose { topic } => ObjectSource::Pose { topic: sub(topic) },
                ObjectSource::Tf {
                    topic,
                    child_frame,
                    parent_frame,
                } => ObjectSource::Tf {
                    topic: sub(topic),
                    child_frame: sub(child_frame),
                    parent_frame: parent_frame.clone(),
                },
            };
            if map.objects.insert(obj.to_string(), src).is_some() {
                return Err(RecorderError::TopicMap(format!("object {obj} named twice")));
            }
        }
        map.validate()
            .map_err(|e| RecorderError::TopicMap(format!("preset {}: {e}", self.name)))?;
        Ok(map)
    }
}

/// Appends to `out` how two maps of named entries differ (`arm left topics … vs …`, `object cup
/// missing in the new setup`): one wording for arms, objects and cameras alike.
fn diff_entries<V: PartialEq + std::fmt::Debug>(
    kind: &str,
    field: &str,
    dataset: &BTreeMap<String, V>,
    new: &BTreeMap<String, V>,
    out: &mut Vec<String>,
) {
    let names: BTreeSet<&String> = dataset.keys().chain(new.keys()).collect();
    for name in names {
        match (dataset.get(name), new.get(name)) {
            (Some(a), Some(b)) if a != b => {
                out.push(format!("{kind} {name} {field} {a:?} vs {b:?}"))
            }
            (Some(_), None) => out.push(format!("{kind} {name} missing in the new setup")),
            (None, Some(_)) => out.push(format!("{kind} {name} not in the dataset")),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_name_every_changed_missing_and_new_entry() {
        let a = TopicMap::from_preset("franka-bimanual", &[], &["cup", "bowl"]).expect("preset");
        assert!(a.differences(&a).is_empty());
        let mut b =
            TopicMap::from_preset("franka-bimanual", &[], &["cup", "tray"]).expect("preset");
        if let Some(l) = b.arms.get_mut("left") {
            l.gripper = Some("/elsewhere".into());
        }
        let d = a.differences(&b);
        assert!(
            d.iter()
                .any(|x| x.starts_with("arm left topics ") && x.contains("/elsewhere")),
            "{d:?}"
        );
        assert!(
            d.contains(&"object bowl missing in the new setup".to_string()),
            "{d:?}"
        );
        assert!(
            d.contains(&"object tray not in the dataset".to_string()),
            "{d:?}"
        );
        assert_eq!(d.len(), 3, "{d:?}");
    }

    #[test]
    fn bimanual_preset_namespaces_each_arm() {
        let m = TopicMap::from_preset("franka-bimanual", &[], &["cup", "bowl"]).expect("preset");
        assert_eq!(m.arm_names(), vec!["left", "right"]);
        assert_eq!(
            m.arms["left"].ee_pose,
            "/left/franka_robot_state_broadcaster/current_pose"
        );
        assert_eq!(
            m.arms["right"].gripper.as_deref(),
            Some("/right/franka_gripper/joint_states")
        );
        assert_eq!(
            m.arms["left"].gripper_joints,
            vec!["fr3_finger_joint1", "fr3_finger_joint2"]
        );
        assert_eq!(
            m.objects["cup"],
            ObjectSource::Pose {
                topic: "/objects/cup/pose".into()
            }
        );
        let text = m.to_toml_string().expect("toml");
        assert_eq!(
            TopicMap::from_toml_str(&text, Path::new("x.toml")).expect("parse"),
            m
        );
    }

    #[test]
    fn single_preset_refuses_two_arms() {
        let m = TopicMap::from_preset("franka-single", &[], &["cup"]).expect("preset");
        assert_eq!(m.arm_names(), vec!["arm"]);
        let e = TopicMap::from_preset("franka-single", &["a", "b"], &[]).expect_err("collision");
        assert!(
            e.to_string()
                .contains("used both as arm a end-effector pose and as arm b"),
            "{e}"
        );
    }

    #[test]
    fn tf_objects_may_share_a_topic_but_types_may_not_clash() {
        let text = r#"
            [arms.arm]
            ee_pose = "/ee"
            gripper = "/g"
            gripper_joints = ["f1", "f2"]
            [objects.cup]
            kind = "tf"
            topic = "/tf"
            child_frame = "cup"
            [objects.bowl]
            kind = "tf"
            topic = "/tf"
            child_frame = "bowl"
        "#;
        let m = TopicMap::from_toml_str(text, Path::new("m.toml")).expect("valid");
        assert_eq!(m.channels().len(), 3);
        let clash = text.replace(
            "topic = \"/tf\"\n            child_frame = \"bowl\"",
            "topic = \"/g\"\n            child_frame = \"bowl\"",
        );
        let e = TopicMap::from_toml_str(&clash, Path::new("m.toml")).expect_err("clash");
        assert!(e.to_string().contains("sensor_msgs/msg/JointState"), "{e}");
    }

    #[test]
    fn cameras_are_optional_topics_of_image_types() {
        let mut m = TopicMap::from_preset("franka-single", &[], &["cup"]).expect("preset");
        let plain = m.to_toml_string().expect("toml");
        assert!(!plain.contains("cameras"), "{plain}");
        let text = format!(
            "{plain}\n[cameras.wrist]\ntopic = \"/wrist/image_raw\"\n\n[cameras.scene]\ntopic = \"/scene/image_raw/compressed\"\nkind = \"compressed\"\n"
        );
        let with = TopicMap::from_toml_str(&text, Path::new("m.toml")).expect("cameras parse");
        assert_eq!(with.camera_names(), vec!["scene", "wrist"]);
        assert_eq!(with.topic_type("/wrist/image_raw"), Some(MsgType::Image));
        assert_eq!(
            with.topic_type("/scene/image_raw/compressed"),
            Some(MsgType::CompressedImage)
        );
        assert_eq!(with.channels().len(), m.channels().len() + 2);
        assert!(!with.differences(&m).is_empty());
        // A camera cannot reuse a pose topic.
        m.cameras.insert(
            "bad".into(),
            CameraTopic {
                topic: m.arms["arm"].ee_pose.clone(),
                kind: CameraKind::Raw,
            },
        );
        let e = m.validate().expect_err("clash");
        assert!(e.to_string().contains("camera bad"), "{e}");
    }

    #[test]
    fn unknown_preset_lists_the_known_ones() {
        let e = Preset::builtin("ur5").expect_err("unknown");
        assert!(e.to_string().contains("franka-bimanual"));
    }
}
