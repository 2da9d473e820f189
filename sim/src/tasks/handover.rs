//! `handover` (bimanual): the left arm picks a cube and carries it to a handover point in
//! free space; the right arm comes to the left gripper, takes the cube, the left lets go and
//! retreats, and the right carries the cube away.
//!
//! The handover point is random per demo (±10 cm around a nominal point) and tied to no
//! object, so the only frame that explains the right arm's approach is the left gripper:
//! the case DynaMAC's "other arm as a dynamic frame" exists for.

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    BIMANUAL, add_arms, grasp_noise, jittered, lift, nearest_fold, placed, take_hold, uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::agent::GRIPPER_OPEN;
use crate::dynamics::{Condition, DynamicsSpec, MoveKind, PerturbSpec, Trigger};
use crate::error::SimError;
use crate::geometry::{Aabb, down, translation, yaw_pose};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing, hold};
use crate::world::{Object, Site, Symmetry, World};

/// Half the cube's edge, metres.
const HALF: f64 = 0.025;
/// Nominal handover point.
const HANDOVER: [f64; 3] = [0.5, 0.0, 0.35];
/// Minimum cube height for success, metres.
const LIFT_Z: f64 = 0.30;
/// Region of cube positions.
const REGION: Aabb = Aabb::new([0.3, 0.0, 0.0], [0.7, 0.4, 0.1]);

/// The handover task.
#[derive(Debug, Clone, Copy, Default)]
pub struct Handover;

/// Top-down grasp of the cube's upper half.
fn top_site() -> Pose {
    pose(Vector3::new(0.0, 0.0, 0.01), down(0.0))
}

/// Side grasp of the lower half through the face with outward normal `n` (cube frame):
/// approach axis into the face, jaw axis vertical.
fn side_site(n: Vector3<f64>) -> Pose {
    let z = -n;
    let x = Vector3::z();
    let y = z.cross(&x);
    let r = Rotation3::from_basis_unchecked(&[x, y, z]);
    pose(
        Vector3::new(0.0, 0.0, -0.01),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

fn normals() -> [Vector3<f64>; 4] {
    [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y()]
}

/// The side site facing the right arm (outward normal most towards −y) in the world.
fn right_site(cube: &Pose) -> Pose {
    let n = normals()
        .into_iter()
        .min_by(|a, b| (cube.rotation * a).y.total_cmp(&(cube.rotation * b).y))
        .unwrap_or(-Vector3::y());
    cube * side_site(n)
}

impl Task for Handover {
    fn name(&self) -> &str {
        "handover"
    }

    fn arms(&self) -> &[&'static str] {
        BIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        vec!["cube".into()]
    }

    fn object_workspace(&self) -> Aabb {
        REGION
    }

    fn sample_config(&self, rng: &mut ChaCha8Rng) -> Result<Config, SimError> {
        sample_feasible(
            self.name(),
            rng,
            |rng| {
                let (x, y) = uniform_xy(rng, &REGION);
                let yaw =
                    rng.random_range(-std::f64::consts::FRAC_PI_4..=std::f64::consts::FRAC_PI_4);
                [("cube".to_string(), yaw_pose(x, y, HALF, yaw))].into()
            },
            // Keep the cube out from under the left arm's home, where the reach would be a
            // pure descent with nothing to learn.
            |c| {
                c.get("cube").is_some_and(|p| {
                    (p.translation.vector.xy() - Vector3::new(0.4, 0.3, 0.0).xy()).norm() > 0.05
                })
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let cube = placed(config, self.name(), "cube")?;
        let mut w = World::new();
        add_arms(&mut w, BIMANUAL);
        let mut sites = vec![Site::new(top_site(), Symmetry::Fold(4))];
        sites.extend(
            normals()
                .into_iter()
                .map(|n| Site::new(side_site(n), Symmetry::Fold(4))),
        );
        w.add_object(Object::rigid("cube", cube, sites, 2.0 * HALF));
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        let top_noise = grasp_noise(rng, opts);
        let side_noise = grasp_noise(rng, opts);
        let h = Vector3::new(
            HANDOVER[0] + rng.random_range(-0.1..=0.1),
            HANDOVER[1] + rng.random_range(-0.1..=0.1),
            HANDOVER[2] + rng.random_range(-0.1..=0.1),
        );
        let grasp = move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
            let cube = o.frames.get("cube")?;
            let ee0 = s.ee.get("left")?;
            Some(nearest_fold(&(cube * top_site()), 4, ee0) * top_noise)
        };
        // The right arm's goal relative to the left gripper, fixed when the segment starts.
        let handoff = move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
            let left0 = s.ee.get("left")?;
            let cube0 = s.frames.get("cube")?;
            let x = left0.inv_mul(&(right_site(cube0) * side_noise));
            Some(o.ee.get("left")? * x)
        };
        let [reach, descend, close] = take_hold(["reach", "descend"], grasp, 1.0);
        let left = vec![
            reach,
            descend,
            close,
            lift("left", 0.8, 0.1),
            Segment::new(
                "carry",
                Timing::Speed {
                    speed: 0.25,
                    min: 1.2,
                },
                0.0,
                Box::new(move |_, s| Some(pose(h, s.ee.get("left")?.rotation))),
            ),
            Segment::new("release", Timing::Fixed(0.5), GRIPPER_OPEN, hold()).after(1, 2),
            Segment::new(
                "retreat",
                Timing::Fixed(1.0),
                GRIPPER_OPEN,
                Box::new(|_, s| Some(translation(0.0, 0.1, 0.08) * s.ee.get("left")?)),
            ),
        ];
        let [reach, descend, close] = take_hold(["pre_handoff", "handoff"], handoff, 1.2);
        let right = vec![
            reach.after(0, 4),
            descend,
            close,
            Segment::new(
                "carry_away",
                Timing::Fixed(1.2),
                0.0,
                Box::new(|_, s| Some(translation(0.0, -0.12, 0.12) * s.ee.get("right")?)),
            )
            .after(0, 5),
        ];
        let left = jittered(left, rng);
        let right = jittered(right, rng);
        ScriptedAgent::new(vec![("left".into(), left), ("right".into(), right)])
    }

    fn success(&self, world: &World) -> bool {
        let (Some(cube), Some(left)) = (world.object_pose("cube"), world.ee("left")) else {
            return false;
        };
        world.holders("cube") == ["right"]
            && cube.translation.vector.z > LIFT_Z
            && (left.translation.vector - cube.translation.vector).norm() > 0.08
    }

    fn failure(&self, world: &World) -> Option<String> {
        let grasped = world
            .events
            .iter()
            .any(|e| e.object == "cube" && e.attached);
        (grasped && !world.is_held("cube")).then(|| "cube dropped".to_string())
    }

    fn diagnose(&self, world: &World) -> String {
        let z = world
            .object_pose("cube")
            .map_or(f64::NAN, |p| p.translation.vector.z);
        format!("cube held by {:?} at z = {z:.3} m", world.holders("cube"))
    }

    fn goal_error(&self, world: &World) -> f64 {
        match (world.object_pose("cube"), world.ee("right")) {
            (Some(c), Some(r)) => (c.translation.vector - r.translation.vector).norm(),
            _ => f64::NAN,
        }
    }

    fn time_limit(&self) -> f64 {
        20.0
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        match condition {
            Condition::Static => DynamicsSpec::none(),
            // The cube moves while the left arm reaches for it (grasp at about 2.5 s).
            Condition::Smooth => {
                DynamicsSpec::single((0.3, 1.0), MoveKind::Smooth { duration: 2.0 })
            }
            Condition::Teleport => DynamicsSpec::single((0.5, 1.5), MoveKind::Teleport),
            // The left arm (with the cube) is pushed away while the right arm approaches it.
            Condition::PerturbArm => DynamicsSpec {
                moves: Vec::new(),
                perturb: Some(PerturbSpec {
                    arm: "left".into(),
                    trigger: Trigger::AfterGrasp {
                        arm: "left".into(),
                        object: "cube".into(),
                        delay: 3.0,
                    },
                    duration: 1.5,
                    magnitude: (0.05, 0.08),
                }),
            },
        }
    }
}
