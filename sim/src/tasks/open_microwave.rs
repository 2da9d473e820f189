//! `open_microwave` (unimanual): grasp the door handle and swing the door open along its
//! arc past 60°.
//!
//! An articulated object: the door follows the gripper projected onto the hinge, so the
//! policy must move along the arc (a chord that strays more than 5 cm from it pulls the
//! handle out of the gripper). The base frame (`microwave`) and the moving handle frame
//! (`microwave_door`) are both observed.

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    ARM_BOUNDS, UNIMANUAL, add_arms, backoff, grasp_noise, placed, take_hold, uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::agent::GRIPPER_OPEN;
use crate::dynamics::{Condition, DynamicsSpec, MoveKind};
use crate::error::SimError;
use crate::geometry::{Aabb, translation, yaw_pose};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing, hold, jitter};
use crate::world::{Articulation, Joint, Object, Site, Symmetry, World};

const REGION: Aabb = Aabb::new([0.6, -0.25, 0.0], [0.75, 0.25, 0.1]);
/// Door angle that counts as open (60°).
const OPEN_ANGLE: f64 = std::f64::consts::FRAC_PI_3;
/// Door angle the expert opens to.
const EXPERT_ANGLE: f64 = 1.4;
/// Door joint limit.
const MAX_ANGLE: f64 = 1.9;
const LINK: &str = "microwave_door";

/// The open-microwave task.
#[derive(Debug, Clone, Copy, Default)]
pub struct OpenMicrowave;

/// The hinge in the base frame (base x points out of the front, towards the robot; the
/// hinge is the front edge on the base's +y side).
fn hinge() -> Pose {
    translation(0.0, 0.22, 0.0)
}

/// The handle in the hinge frame with the door closed.
fn handle_at_zero() -> Pose {
    translation(0.03, -0.40, 0.15)
}

fn articulation() -> Articulation {
    Articulation {
        joint: Joint::Revolute {
            hinge: hinge(),
            link_at_zero: handle_at_zero(),
            limits: (0.0, MAX_ANGLE),
        },
        q: 0.0,
        link: LINK.into(),
    }
}

/// Grasp of the vertical handle bar: approach along the link's −x (into the door), jaws
/// across the bar.
fn site() -> Pose {
    let z = -Vector3::x();
    let x = Vector3::y();
    let y = z.cross(&x);
    pose(
        Vector3::zeros(),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z])),
    )
}

/// The handle pose for base `base` and door angle `q`.
fn handle(base: &Pose, q: f64) -> Pose {
    articulation().link_pose(base, q)
}

fn door_angle(world: &World) -> f64 {
    world
        .objects
        .get("microwave")
        .and_then(|o| o.articulation.as_ref())
        .map_or(0.0, |a| a.q)
}

impl Task for OpenMicrowave {
    fn name(&self) -> &str {
        "open_microwave"
    }

    fn arms(&self) -> &[&'static str] {
        UNIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        vec!["microwave".into(), LINK.into()]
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
                let yaw = std::f64::consts::PI + rng.random_range(-0.5..=0.5);
                [("microwave".to_string(), yaw_pose(x, y, 0.0, yaw))].into()
            },
            // The handle must stay reachable, with the pre-grasp point, along the whole arc.
            |c| {
                c.get("microwave").is_some_and(|b| {
                    let inner = Aabb::new(
                        [ARM_BOUNDS.min[0] + 0.05, ARM_BOUNDS.min[1] + 0.05, 0.0],
                        [ARM_BOUNDS.max[0] - 0.05, ARM_BOUNDS.max[1] - 0.05, 0.5],
                    );
                    (0..=8).all(|k| {
                        let h = handle(b, EXPERT_ANGLE * f64::from(k) / 8.0) * site();
                        inner.contains(&h.translation.vector, 0.0)
                            && inner.contains(&(h * backoff(0.1)).translation.vector, 0.0)
                    })
                })
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let base = placed(config, self.name(), "microwave")?;
        let mut w = World::new();
        add_arms(&mut w, UNIMANUAL);
        let site = Site {
            local: site(),
            symmetry: Symmetry::Fold(2),
            on_link: true,
        };
        w.add_object(Object::articulated(
            "microwave",
            base,
            articulation(),
            vec![site],
            0.02,
        ));
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        let noise = grasp_noise(rng, opts);
        let grasp = move |o: &crate::Observation, _: &crate::Observation| -> Option<Pose> {
            Some(o.frames.get(LINK)? * site() * noise)
        };
        // Along the arc: the end-effector keeps the grasp offset it had on the handle when
        // the segment started, and goes where that offset puts it with the door at `q`.
        let arc = |q: f64| {
            move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
                let base = o.frames.get("microwave")?;
                let rel = s.frames.get(LINK)?.inv_mul(s.ee.get("arm")?);
                Some(handle(base, q) * rel)
            }
        };
        let [reach, descend, close] = take_hold(["reach", "approach"], grasp, 1.2);
        let mut arm = vec![reach, descend, close];
        const STEPS: usize = 5;
        for k in 1..=STEPS {
            let q = EXPERT_ANGLE * k as f64 / STEPS as f64;
            arm.push(Segment::new(
                "pull",
                Timing::Fixed(0.6),
                0.0,
                Box::new(arc(q)),
            ));
        }
        arm.push(Segment::new(
            "release",
            Timing::Fixed(0.4),
            GRIPPER_OPEN,
            hold(),
        ));
        arm.push(Segment::new(
            "retreat",
            Timing::Fixed(0.8),
            GRIPPER_OPEN,
            Box::new(|_, s| Some(s.ee.get("arm")? * backoff(0.1))),
        ));
        // One jitter for the whole pull, so the arc is one smooth movement.
        let pull = jitter(rng);
        let arm = arm
            .into_iter()
            .map(|s| {
                let j = if s.label == "pull" { pull } else { jitter(rng) };
                s.jitter(j)
            })
            .collect();
        ScriptedAgent::new(vec![("arm".into(), arm)])
    }

    fn success(&self, world: &World) -> bool {
        door_angle(world) >= OPEN_ANGLE
    }

    fn diagnose(&self, world: &World) -> String {
        format!(
            "door open {:.0}° (needs 60°), held by {:?}",
            door_angle(world).to_degrees(),
            world.holders("microwave")
        )
    }

    fn goal_error(&self, world: &World) -> f64 {
        // Arc length still to go at the handle's radius.
        let r = handle_at_zero().translation.vector.xy().norm();
        (OPEN_ANGLE - door_angle(world)).max(0.0) * r
    }

    fn time_limit(&self) -> f64 {
        15.0
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        match condition {
            Condition::Static | Condition::PerturbArm => DynamicsSpec::none(),
            // The microwave moves while the arm reaches for the handle (grasp at ~2.5 s).
            Condition::Smooth => {
                DynamicsSpec::single((0.5, 1.5), MoveKind::Smooth { duration: 2.0 })
            }
            Condition::Teleport => DynamicsSpec::single((0.5, 1.5), MoveKind::Teleport),
        }
    }
}
