//! `stack_wine` (unimanual): pick an upright bottle from the side, turn it horizontal and
//! slide it base-first into a rack slot.
//!
//! The placement involves a large reorientation and an insertion along the slot axis, so
//! the rack frame governs both position and orientation of the second half of the motion.
//! The bottle is round: its roll about its own axis is free, success compares the axis.

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Point3, Rotation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    ARM_BOUNDS, UNIMANUAL, add_arms, backoff, grasp_noise, jittered, lift, nearest_fold, placed,
    take_hold, uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::agent::GRIPPER_OPEN;
use crate::dynamics::{Condition, DynamicsSpec};
use crate::error::SimError;
use crate::geometry::{Aabb, yaw_pose, z_axis_angle};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing, hold};
use crate::world::{Object, Seat, Site, Symmetry, World};

const REGION: Aabb = Aabb::new([0.4, -0.35, 0.0], [0.7, 0.35, 0.1]);
/// Grasp height on the bottle, above its base.
const GRASP_Z: f64 = 0.12;
/// Height of the slot axis above the rack frame.
const SLOT_Z: f64 = 0.1;
/// Distance in front of the slot where the insertion starts.
const PRE_INSERT: f64 = 0.12;
/// Approach directions around the bottle with a grasp site each.
const SITES: u32 = 8;

/// The stack-wine task.
#[derive(Debug, Clone, Copy, Default)]
pub struct StackWine;

/// The seated bottle in the rack frame: base at the slot's back, axis along rack +x.
fn seat() -> Pose {
    pose(
        Vector3::new(0.0, 0.0, SLOT_Z),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
    )
}

/// Side grasp `k`: approach horizontally towards the axis, jaw axis horizontal, EE y along
/// the bottle's axis.
fn site(k: u32) -> Pose {
    let phi = std::f64::consts::TAU * f64::from(k) / f64::from(SITES);
    let z = -Vector3::new(phi.cos(), phi.sin(), 0.0);
    let y = Vector3::z();
    let x = y.cross(&z);
    pose(
        Vector3::new(0.0, 0.0, GRASP_Z),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z])),
    )
}

/// End-effector goal that puts the held bottle's base `off` metres in front of the slot:
/// the bottle axis along the slot, rolled so the approach axis stays horizontal.
fn place(
    off: f64,
) -> impl Fn(&crate::Observation, &crate::Observation) -> Option<Pose> + Send + Copy {
    move |o, s| {
        let rack = o.frames.get("rack")?;
        let (bottle0, ee0) = (s.frames.get("bottle")?, s.ee.get("arm")?);
        let rel = bottle0.inv_mul(ee0);
        let axis = bottle0.rotation * Vector3::z();
        let y0 = ee0.rotation * Vector3::y();
        let z0 = ee0.rotation * Vector3::z();
        let slot = rack.rotation * Vector3::x();
        let side = rack.rotation * Vector3::y();
        let y = slot * y0.dot(&axis).signum();
        let z = side * z0.dot(&side).signum();
        let r_ee = UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[
            y.cross(&z),
            y,
            z,
        ]));
        let base = (rack * Point3::new(off, 0.0, SLOT_Z)).coords;
        Some(pose(base, r_ee * rel.rotation.inverse()) * rel)
    }
}

impl Task for StackWine {
    fn name(&self) -> &str {
        "stack_wine"
    }

    fn arms(&self) -> &[&'static str] {
        UNIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        vec!["bottle".into(), "rack".into()]
    }

    fn object_workspace(&self) -> Aabb {
        REGION
    }

    fn sample_config(&self, rng: &mut ChaCha8Rng) -> Result<Config, SimError> {
        sample_feasible(
            self.name(),
            rng,
            |rng| {
                let mut place = |name: &str, yaw: (f64, f64)| {
                    let (x, y) = uniform_xy(rng, &REGION);
                    (
                        name.to_string(),
                        yaw_pose(x, y, 0.0, rng.random_range(yaw.0..=yaw.1)),
                    )
                };
                let pi = std::f64::consts::PI;
                // The slot opens towards the robot (rack +x pointing roughly at −x world).
                [
                    place("bottle", (-pi, pi)),
                    place("rack", (pi - 0.6, pi + 0.6)),
                ]
                .into()
            },
            |c| match (c.get("bottle"), c.get("rack")) {
                (Some(b), Some(r)) => {
                    let pre = (r * Point3::new(PRE_INSERT + 0.05, 0.0, SLOT_Z)).coords;
                    (b.translation.vector - r.translation.vector).xy().norm() > 0.2
                        && ARM_BOUNDS.contains(&pre, -0.05)
                }
                _ => false,
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let get = |n: &str| placed(config, self.name(), n);
        let mut w = World::new();
        add_arms(&mut w, UNIMANUAL);
        let sites = (0..SITES)
            .map(|k| Site::new(site(k), Symmetry::Fold(2)))
            .collect();
        w.add_object(Object::rigid("bottle", get("bottle")?, sites, 0.07));
        w.add_object(Object::rigid("rack", get("rack")?, Vec::new(), 0.0));
        w.seats.push(Seat {
            object: "bottle".into(),
            support: "rack".into(),
            local: seat(),
            pos_tol: 0.03,
            rot_tol: 0.5,
        });
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        let noise = grasp_noise(rng, opts);
        // Grasp from the robot's side: the site whose approach is closest to world +x.
        let grasp = move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
            let bottle = o.frames.get("bottle")?;
            let best = (0..SITES).map(|k| bottle * site(k)).max_by(|a, b| {
                (a.rotation * Vector3::z())
                    .x
                    .total_cmp(&(b.rotation * Vector3::z()).x)
            })?;
            Some(nearest_fold(&best, 2, s.ee.get("arm")?) * noise)
        };
        let [reach, descend, close] = take_hold(["reach", "approach"], grasp, 1.2);
        let arm = vec![
            reach,
            descend,
            close,
            lift("arm", 1.0, 0.15),
            Segment::new(
                "turn",
                Timing::Speed {
                    speed: 0.2,
                    min: 1.5,
                },
                0.0,
                Box::new(place(PRE_INSERT)),
            ),
            Segment::new("insert", Timing::Fixed(1.0), 0.0, Box::new(place(0.0))),
            Segment::new("release", Timing::Fixed(0.4), GRIPPER_OPEN, hold()),
            Segment::new(
                "retreat",
                Timing::Fixed(0.8),
                GRIPPER_OPEN,
                Box::new(|_, s| Some(s.ee.get("arm")? * backoff(0.1))),
            ),
        ];
        let arm = jittered(arm, rng);
        ScriptedAgent::new(vec![("arm".into(), arm)])
    }

    fn success(&self, world: &World) -> bool {
        let seated = world
            .objects
            .get("bottle")
            .is_some_and(|b| b.support.as_ref().is_some_and(|(s, _)| s == "rack"));
        let (Some(b), Some(r)) = (world.object_pose("bottle"), world.object_pose("rack")) else {
            return false;
        };
        let goal = r * seat();
        seated
            && (goal.translation.vector - b.translation.vector).norm() <= 0.015
            && z_axis_angle(&goal.rotation, &b.rotation) <= 0.2
    }

    fn diagnose(&self, world: &World) -> String {
        format!(
            "bottle held by {:?}, {:.1} mm from its slot",
            world.holders("bottle"),
            self.goal_error(world) * 1000.0
        )
    }

    fn goal_error(&self, world: &World) -> f64 {
        match (world.object_pose("bottle"), world.object_pose("rack")) {
            (Some(b), Some(r)) => ((r * seat()).translation.vector - b.translation.vector).norm(),
            _ => f64::NAN,
        }
    }

    fn time_limit(&self) -> f64 {
        15.0
    }

    fn symmetries(&self) -> std::collections::BTreeMap<String, u32> {
        // A bottle is round: the expert grasps at whichever of its 8 side sites faces the robot.
        [("bottle".to_string(), 8)].into()
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        DynamicsSpec::reach_then_carry(condition)
    }
}
