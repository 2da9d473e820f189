//! `place_cup` (unimanual): pick a cup and slide its bore down over a peg.
//!
//! High precision: once the cup's base is below the peg's top, more than 12 mm of lateral
//! error means it hits the peg (failure), and success needs the released cup within 1 cm
//! and 0.2 rad of the seated pose. The cup is round, so its yaw is free (tilt is compared).

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    UNIMANUAL, add_arms, grasp_noise, held_at, jittered, lift, placed, raised, take_hold,
    uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::agent::GRIPPER_OPEN;
use crate::dynamics::{Condition, DynamicsSpec};
use crate::error::SimError;
use crate::geometry::{Aabb, translation, yaw_pose, z_axis_angle};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing, hold};
use crate::world::{Object, Seat, Site, Symmetry, World};

const REGION: Aabb = Aabb::new([0.3, -0.35, 0.0], [0.7, 0.35, 0.2]);
/// Height of the peg's top above its base.
const PEG_TOP: f64 = 0.10;
/// Height of the cup's base above the peg frame when seated (on the peg's base plate).
const SEAT_Z: f64 = 0.01;
/// Lateral clearance between bore and peg, metres.
const CLEARANCE: f64 = 0.012;
/// Radius of the cup's base: a peg under it but outside the bore jams the insertion.
const CUP_RADIUS: f64 = 0.03;
/// Grasp height on the cup (its rim).
const GRASP_Z: f64 = 0.07;

/// The place-cup task.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlaceCup;

fn seat() -> Pose {
    translation(0.0, 0.0, SEAT_Z)
}

/// The cup's base in the peg frame.
fn cup_in_peg(world: &World) -> Option<Vector3<f64>> {
    let cup = world.object_pose("cup")?;
    let peg = world.object_pose("peg")?;
    Some(
        peg.inverse_transform_point(&Point3::from(cup.translation.vector))
            .coords,
    )
}

impl Task for PlaceCup {
    fn name(&self) -> &str {
        "place_cup"
    }

    fn arms(&self) -> &[&'static str] {
        UNIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        vec!["cup".into(), "peg".into()]
    }

    fn object_workspace(&self) -> Aabb {
        REGION
    }

    fn sample_config(&self, rng: &mut ChaCha8Rng) -> Result<Config, SimError> {
        sample_feasible(
            self.name(),
            rng,
            |rng| {
                let mut place = |name: &str| {
                    let (x, y) = uniform_xy(rng, &REGION);
                    let yaw = rng.random_range(-std::f64::consts::PI..=std::f64::consts::PI);
                    (name.to_string(), yaw_pose(x, y, 0.0, yaw))
                };
                [place("cup"), place("peg")].into()
            },
            // Cup and peg must not overlap, with room for the gripper between them.
            |c| match (c.get("cup"), c.get("peg")) {
                (Some(a), Some(b)) => {
                    (a.translation.vector - b.translation.vector).xy().norm() > 0.15
                }
                _ => false,
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let get = |n: &str| placed(config, self.name(), n);
        let mut w = World::new();
        add_arms(&mut w, UNIMANUAL);
        let site = Site::new(
            pose(Vector3::new(0.0, 0.0, GRASP_Z), crate::geometry::down(0.0)),
            Symmetry::Axial,
        );
        w.add_object(Object::rigid("cup", get("cup")?, vec![site], 0.06));
        w.add_object(Object::rigid("peg", get("peg")?, Vec::new(), 0.0));
        w.seats.push(Seat {
            object: "cup".into(),
            support: "peg".into(),
            local: seat(),
            pos_tol: 0.03,
            rot_tol: 0.5,
        });
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        let noise = grasp_noise(rng, opts);
        let grasp = move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
            let cup = o.frames.get("cup")?;
            let ee0 = s.ee.get("arm")?;
            Some(pose((cup * Point3::new(0.0, 0.0, GRASP_Z)).coords, ee0.rotation) * noise)
        };
        // End-effector goal that puts the held cup's base at height `h` above the peg, with
        // the grasp offset observed when the segment starts.
        let over_peg = |h: f64| {
            held_at("arm", "cup", move |o, s| {
                let peg = o.frames.get("peg")?;
                let cup0 = s.frames.get("cup")?;
                Some(pose(
                    (peg * translation(0.0, 0.0, h)).translation.vector,
                    cup0.rotation,
                ))
            })
        };
        let [reach, descend, close] = take_hold(["reach", "descend"], grasp, 1.0);
        let arm = vec![
            reach,
            descend,
            close,
            lift("arm", 0.8, 0.16),
            Segment::new(
                "carry",
                Timing::Speed {
                    speed: 0.25,
                    min: 1.0,
                },
                0.0,
                Box::new(over_peg(PEG_TOP + 0.05)),
            ),
            Segment::new(
                "insert",
                Timing::Fixed(1.2),
                0.0,
                Box::new(over_peg(SEAT_Z)),
            ),
            Segment::new("release", Timing::Fixed(0.4), GRIPPER_OPEN, hold()),
            Segment::new(
                "retreat",
                Timing::Fixed(0.8),
                GRIPPER_OPEN,
                Box::new(|_, s| Some(raised(s.ee.get("arm")?, 0.12))),
            ),
        ];
        let arm = jittered(arm, rng);
        ScriptedAgent::new(vec![("arm".into(), arm)])
    }

    fn success(&self, world: &World) -> bool {
        let seated = world
            .objects
            .get("cup")
            .is_some_and(|c| c.support.as_ref().is_some_and(|(s, _)| s == "peg"));
        let (Some(cup), Some(peg)) = (world.object_pose("cup"), world.object_pose("peg")) else {
            return false;
        };
        let goal = peg * seat();
        seated
            && (goal.translation.vector - cup.translation.vector).norm() <= 0.01
            && z_axis_angle(&goal.rotation, &cup.rotation) <= 0.2
    }

    fn failure(&self, world: &World) -> Option<String> {
        // Only an insertion by the gripper can jam the cup; free objects gliding past each
        // other during scene moves are not the agent's fault.
        if !world.is_held("cup") {
            return None;
        }
        let c = cup_in_peg(world)?;
        let lateral = c.xy().norm();
        (c.z < PEG_TOP - 0.005 && c.z > -0.02 && lateral > CLEARANCE && lateral < CUP_RADIUS)
            .then(|| format!("cup hit the peg ({:.1} mm off its axis)", lateral * 1000.0))
    }

    fn diagnose(&self, world: &World) -> String {
        match cup_in_peg(world) {
            Some(c) => format!(
                "cup held by {:?}, base {:.1} mm off the peg axis at {:.1} mm above the seat",
                world.holders("cup"),
                c.xy().norm() * 1000.0,
                (c.z - SEAT_Z) * 1000.0
            ),
            None => "cup or peg missing".into(),
        }
    }

    fn goal_error(&self, world: &World) -> f64 {
        match (world.object_pose("cup"), world.object_pose("peg")) {
            (Some(c), Some(p)) => ((p * seat()).translation.vector - c.translation.vector).norm(),
            _ => f64::NAN,
        }
    }

    fn time_limit(&self) -> f64 {
        15.0
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        DynamicsSpec::reach_then_carry(condition)
    }
}
