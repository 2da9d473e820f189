//! Where each arm's base stands in the world: the calibration that turns franka_ros2's
//! `current_pose` (the end-effector in the arm's **base** frame) into a world pose, and a
//! world target back into the base frame the Cartesian impedance controller takes.
//!
//! Three sources, in this order of precedence:
//! 1. an explicit base per arm: `[bases.<arm>]` in a calibration file (`--calibration FILE`)
//!    or in the preset. It applies to that arm's poses whatever their `frame_id`: a lab
//!    without tf, or one overriding it;
//! 2. a pose whose `frame_id` is the world frame (or empty) is already a world pose (the
//!    sim robot, a driver publishing in the world);
//! 3. the static transforms on `/tf_static` (`tf2_msgs/msg/TFMessage`, reliable and
//!    transient-local, what a lab's `static_transform_publisher` gives): the chain from the
//!    world frame to the pose's `frame_id` (`left_fr3_link0`).
//!
//! A pose in a frame none of them places is refused, never taken as a world pose: that
//! silent mistake is the one this module exists to remove. tf is the lab's source of truth
//! because the same transforms already drive RViz and MoveIt there; a recorded episode
//! stores the bases it used in its topic map ([`crate::TopicMap::bases`]), so a dataset
//! never needs the lab's tf again.

use std::collections::BTreeMap;
use std::path::Path;

use dynamac_core::Pose;
use serde::{Deserialize, Serialize};

use crate::error::{RecorderError, Result};
use crate::msg::TfMessage;

/// The pose of an arm's base in the world: position in metres, unit quaternion
/// `[w, x, y, z]` (the house order of every file we write).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BasePose {
    /// Position of the base in the world, metres.
    pub p: [f64; 3],
    /// Orientation of the base in the world, `[w, x, y, z]`.
    pub q: [f64; 4],
}

// Validation keeps every component finite, so equality is reflexive.
impl Eq for BasePose {}

impl BasePose {
    /// The identity (base at the world origin, not turned).
    pub const IDENTITY: BasePose = BasePose {
        p: [0.0; 3],
        q: [1.0, 0.0, 0.0, 0.0],
    };

    /// Checks finiteness and a unit quaternion (1e-6), naming `what` in the error.
    pub fn to_pose(&self, what: &str) -> std::result::Result<Pose, String> {
        dynamac_core::pose::from_parts_checked(|| what.to_string(), self.p, self.q)
            .map_err(|e| e.to_string())
    }

    /// From a core pose.
    pub fn from_pose(p: &Pose) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.quaternion();
        Self {
            p: [t.x, t.y, t.z],
            q: [q.w, q.i, q.j, q.k],
        }
    }
}

/// A calibration file: `[bases.<arm>] p = [x, y, z]`, `q = [w, x, y, z]`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Per arm the pose of its base in the world.
    #[serde(default)]
    pub bases: BTreeMap<String, BasePose>,
}

impl CalibrationFile {
    /// Parses and checks every base; errors name the file and the arm.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        let f: CalibrationFile = toml::from_str(text).map_err(|e| RecorderError::Config {
            path: path.to_path_buf(),
            problem: format!("calibration: {e}"),
        })?;
        for (arm, b) in &f.bases {
            b.to_pose(&format!("bases.{arm}"))
                .map_err(|problem| RecorderError::Config {
                    path: path.to_path_buf(),
                    problem: format!("calibration: {problem}"),
                })?;
        }
        Ok(f)
    }

    /// Reads a calibration file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| RecorderError::io(path, "reading the calibration", e))?;
        Self::from_toml_str(&text, path)
    }

    /// Checks that every arm named is one of `arms`, so a misspelt arm is not silently
    /// ignored (its real arm would then be taken as standing at the world origin).
    pub fn check_arms(&self, path: &Path, arms: &[String]) -> Result<()> {
        match self.bases.keys().find(|a| !arms.contains(a)) {
            Some(a) => Err(RecorderError::Config {
                path: path.to_path_buf(),
                problem: format!(
                    "calibration: bases.{a} is not an arm of the setup (arms: {})",
                    arms.join(", ")
                ),
            }),
            None => Ok(()),
        }
    }
}

/// The topic a lab's static transforms arrive on.
pub const TF_STATIC_TOPIC: &str = "/tf_static";

fn strip(frame: &str) -> &str {
    frame.trim_start_matches('/')
}

/// The static transforms heard so far: per child frame its parent and pose in it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StaticFrames {
    parent: BTreeMap<String, (String, Pose)>,
}

impl StaticFrames {
    /// Adds every valid transform of a `/tf_static` message (a later one for the same child
    /// replaces the earlier, as tf2 does); returns how many were taken. Invalid transforms
    /// (non-finite, non-unit) are skipped with a warning.
    pub fn insert(&mut self, msg: &TfMessage) -> usize {
        let mut n = 0;
        for t in &msg.transforms {
            let child = strip(&t.child_frame_id).to_string();
            let (p, q) = t.transform.parts();
            match dynamac_core::pose::from_parts_checked(|| format!("/tf_static {child}"), p, q) {
                Ok(pose) if !child.is_empty() => {
                    self.parent
                        .insert(child, (strip(&t.header.frame_id).to_string(), pose));
                    n += 1;
                }
                Ok(_) => tracing::warn!("/tf_static: transform without a child frame skipped"),
                Err(e) => tracing::warn!("/tf_static: {e}"),
            }
        }
        n
    }

    /// The pose of `frame` in `world`, composed along the chain of parents; `None` when the
    /// chain does not reach `world` (or loops).
    pub fn lookup(&self, world: &str, frame: &str) -> Option<Pose> {
        let (world, mut at) = (strip(world), strip(frame));
        let mut pose = Pose::identity();
        for _ in 0..64 {
            if at == world {
                return Some(pose);
            }
            let (parent, in_parent) = self.parent.get(at)?;
            pose = in_parent * pose;
            at = parent;
        }
        None
    }

    /// Whether nothing was heard.
    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }
}

/// How an arm's poses reach the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The frame the arm's poses arrive in (the frame commands go out in).
    pub frame: String,
    /// The pose of that frame in the world.
    pub base: Pose,
    /// Where it came from: `calibration`, `world`, `/tf_static`.
    pub source: &'static str,
}

/// The bases of a setup's arms, resolved per message from its `frame_id` (see the module
/// documentation for the order). Used by the recorder at the start of each episode, and by
/// `deploy` and `teleop` on every received pose and every command sent.
#[derive(Debug, Clone, Default)]
pub struct Bases {
    world: String,
    explicit: BTreeMap<String, Pose>,
    tf: StaticFrames,
    /// Per arm how its last pose was resolved.
    last: BTreeMap<String, Resolved>,
}

impl Bases {
    /// Bases in `world_frame`, with the explicit ones (from a calibration file or preset;
    /// already validated there, an invalid one is refused here too).
    pub fn new(world_frame: &str, explicit: &BTreeMap<String, BasePose>) -> Result<Self> {
        let mut e = BTreeMap::new();
        for (arm, b) in explicit {
            let pose = b
                .to_pose(&format!("bases.{arm}"))
                .map_err(RecorderError::TopicMap)?;
            e.insert(arm.clone(), pose);
        }
        Ok(Self {
            world: world_frame.to_string(),
            explicit: e,
            tf: StaticFrames::default(),
            last: BTreeMap::new(),
        })
    }

    /// Adds a `/tf_static` message.
    pub fn add_tf(&mut self, msg: &TfMessage) -> usize {
        self.tf.insert(msg)
    }

    /// The static transforms heard so far.
    pub fn static_frames(&self) -> &StaticFrames {
        &self.tf
    }

    /// How a pose of `arm` stamped in `frame_id` reaches the world, or why it cannot.
    pub fn resolve(&self, arm: &str, frame_id: &str) -> std::result::Result<Resolved, String> {
        let frame = strip(frame_id).to_string();
        if let Some(b) = self.explicit.get(arm) {
            return Ok(Resolved {
                frame: if frame.is_empty() {
                    self.world.clone()
                } else {
                    frame
                },
                base: *b,
                source: "calibration",
            });
        }
        if frame.is_empty() || frame == strip(&self.world) {
            return Ok(Resolved {
                frame: self.world.clone(),
                base: Pose::identity(),
                source: "world",
            });
        }
        match self.tf.lookup(&self.world, &frame) {
            Some(base) => Ok(Resolved {
                frame,
                base,
                source: TF_STATIC_TOPIC,
            }),
            None => Err(format!(
                "arm {arm}: poses arrive in frame {frame:?} and nothing places it in the world \
                 frame {:?}: publish {TF_STATIC_TOPIC} {} → {frame} (a static_transform_publisher), \
                 or give [bases.{arm}] p = [x, y, z], q = [w, x, y, z] in the preset or a \
                 --calibration file",
                self.world, self.world
            )),
        }
    }

    /// A received pose of `arm` in `frame_id` as a world pose; remembers the frame, so
    /// [`Bases::to_command`] answers in it.
    pub fn to_world(
        &mut self,
        arm: &str,
        frame_id: &str,
        pose: &Pose,
    ) -> std::result::Result<Pose, String> {
        let r = self.resolve(arm, frame_id)?;
        let world = r.base * pose;
        self.remember(arm, r);
        Ok(world)
    }

    /// Takes `r` as how `arm`'s poses reach the world from now on (commands answer in its
    /// frame).
    pub fn remember(&mut self, arm: &str, r: Resolved) {
        if self.last.get(arm) != Some(&r) {
            tracing::info!(arm, frame = %r.frame, source = r.source, "arm base resolved");
            self.last.insert(arm.to_string(), r);
        }
    }

    /// How `arm`'s last pose was resolved (`None` before its first).
    pub fn resolved(&self, arm: &str) -> Option<&Resolved> {
        self.last.get(arm)
    }

    /// A world target of `arm` in the frame its poses arrive in, with that frame's name:
    /// what a Cartesian impedance controller takes as its equilibrium pose. Before the
    /// arm's first pose: the world frame and the target as it is (nothing is commanded
    /// before a measured pose anyway).
    pub fn to_command(&self, arm: &str, target: &Pose) -> (String, Pose) {
        match self.last.get(arm) {
            Some(r) => (r.frame.clone(), r.base.inverse() * target),
            None => (self.world.clone(), *target),
        }
    }

    /// A world-frame velocity (linear, angular) of `arm` in its command frame: both turned
    /// by the base's rotation (a static base adds no velocity of its own).
    pub fn velocity_to_command(
        &self,
        arm: &str,
        linear: &nalgebra::Vector3<f64>,
        angular: &nalgebra::Vector3<f64>,
    ) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        match self.last.get(arm) {
            Some(r) => {
                let inv = r.base.rotation.inverse();
                (inv * linear, inv * angular)
            }
            None => (*linear, *angular),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, RosPose, TransformStamped};
    use nalgebra::{UnitQuaternion, Vector3};

    fn base(x: f64, y: f64, yaw_deg: f64) -> Pose {
        Pose::from_parts(
            Vector3::new(x, y, 0.0).into(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians()),
        )
    }

    fn tf(parent: &str, child: &str, p: &Pose) -> TransformStamped {
        TransformStamped {
            header: Header::new(0, parent),
            child_frame_id: child.into(),
            transform: RosPose::from_pose(p),
        }
    }

    #[test]
    fn tf_chains_compose_and_unreached_frames_are_refused() {
        let table = base(0.1, 0.0, 0.0);
        let link0 = base(0.0, 0.4, 20.0);
        let mut b = Bases::new("world", &BTreeMap::new()).expect("bases");
        let msg = TfMessage {
            transforms: vec![
                tf("world", "table", &table),
                tf("table", "left_fr3_link0", &link0),
            ],
        };
        assert_eq!(b.add_tf(&msg), 2);
        let ee = base(0.5, 0.0, 0.0);
        let w = b.to_world("left", "left_fr3_link0", &ee).expect("resolved");
        let want = table * link0 * ee;
        assert!((w.translation.vector - want.translation.vector).norm() < 1e-12);
        // The command goes back out in the base frame, where it started.
        let (frame, cmd) = b.to_command("left", &w);
        assert_eq!(frame, "left_fr3_link0");
        assert!((cmd.translation.vector - ee.translation.vector).norm() < 1e-12);
        assert!(cmd.rotation.angle_to(&ee.rotation) < 1e-12);
        let e = b.resolve("right", "right_fr3_link0").expect_err("no tf");
        assert!(
            e.contains("right_fr3_link0") && e.contains("--calibration"),
            "{e}"
        );
        // World-frame poses pass unchanged; so does an empty frame_id.
        assert_eq!(
            b.resolve("right", "world").expect("world").base,
            Pose::identity()
        );
        assert_eq!(b.resolve("right", "").expect("empty").source, "world");
    }

    #[test]
    fn an_explicit_base_overrides_tf_and_the_frame_id() {
        let mut explicit = BTreeMap::new();
        explicit.insert(
            "left".to_string(),
            BasePose::from_pose(&base(0.0, 0.4, -20.0)),
        );
        let mut b = Bases::new("world", &explicit).expect("bases");
        b.add_tf(&TfMessage {
            transforms: vec![tf("world", "left_fr3_link0", &base(9.0, 9.0, 0.0))],
        });
        let r = b.resolve("left", "left_fr3_link0").expect("explicit");
        assert_eq!(r.source, "calibration");
        assert!((r.base.translation.vector - Vector3::new(0.0, 0.4, 0.0)).norm() < 1e-12);
        // The twist turns with the base.
        b.to_world("left", "left_fr3_link0", &Pose::identity())
            .expect("resolved");
        let (v, _) = b.velocity_to_command("left", &Vector3::x(), &Vector3::zeros());
        let yaw = (-20f64).to_radians();
        assert!(
            (v - Vector3::new(yaw.cos(), -yaw.sin(), 0.0)).norm() < 1e-12,
            "{v}"
        );
    }

    #[test]
    fn calibration_files_name_the_file_and_the_arm() {
        let p = Path::new("lab.toml");
        let ok =
            CalibrationFile::from_toml_str("[bases.left]\np = [0, 0.4, 0]\nq = [1, 0, 0, 0]\n", p)
                .expect("valid");
        assert_eq!(ok.bases["left"], BasePose::IDENTITY.with_p([0.0, 0.4, 0.0]));
        let e =
            CalibrationFile::from_toml_str("[bases.left]\np = [0, 0, 0]\nq = [2, 0, 0, 0]\n", p)
                .expect_err("not unit");
        assert!(
            e.to_string().contains("lab.toml") && e.to_string().contains("bases.left"),
            "{e}"
        );
        let e =
            CalibrationFile::from_toml_str("[bases.left]\np = [0, 0, 0]\n", p).expect_err("no q");
        assert!(e.to_string().contains("lab.toml"), "{e}");
        let e = ok
            .check_arms(p, &["right".to_string()])
            .expect_err("unknown arm");
        assert!(e.to_string().contains("bases.left is not an arm"), "{e}");
    }

    impl BasePose {
        fn with_p(mut self, p: [f64; 3]) -> Self {
            self.p = p;
            self
        }
    }
}
