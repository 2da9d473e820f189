//! `store_bottle` (bimanual): the left arm pulls a drawer open (a prismatic joint), the
//! right arm picks an upright bottle and stands it in the open drawer.
//!
//! The arms coordinate through the scene rather than through each other: the bottle can
//! only go in once the drawer is out far enough, since a held bottle entering the cabinet
//! body is a collision (failure). A released bottle seats on the drawer (the moving link),
//! so it rides along if the drawer is pushed shut later; closing is not required.
//!
//! Frames: `drawer` (the cabinet, the articulated object's base), `drawer_handle` (the
//! moving link, at the handle) and `bottle` (round: its yaw is free, success compares the
//! axis).

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Point3, Rotation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    BIMANUAL, LEFT_BOUNDS, RIGHT_BOUNDS, add_arms, backoff, grasp_noise, held_at, jittered, placed,
    raised, take_hold, uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::agent::GRIPPER_OPEN;
use crate::dynamics::{Condition, DynamicsSpec, MoveKind, MoveSpec, PerturbSpec, Trigger};
use crate::error::SimError;
use crate::geometry::{Aabb, down, translation, yaw_pose, z_axis_angle};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing, hold};
use crate::world::{Articulation, Joint, Object, Seat, Site, Symmetry, World};

/// Every object's region.
const REGION: Aabb = Aabb::new([0.35, -0.45, 0.0], [0.85, 0.2, 0.1]);
/// Where the cabinet stands.
const CABINET_REGION: Aabb = Aabb::new([0.68, -0.05, 0.0], [0.82, 0.15, 0.1]);
/// Where the bottle stands.
const BOTTLE_REGION: Aabb = Aabb::new([0.35, -0.45, 0.0], [0.65, -0.15, 0.1]);
const LINK: &str = "drawer_handle";
/// Cabinet body half extents (x towards its front, y across) and height, base frame.
const BODY: [f64; 3] = [0.15, 0.18, 0.20];
/// Handle position in the base frame with the drawer shut.
const HANDLE: [f64; 3] = [0.17, 0.0, 0.14];
/// Drawer travel, metres.
const MAX_Q: f64 = 0.25;
/// How far the demonstrator pulls the drawer out (a range: humans vary).
const PULL: (f64, f64) = (0.19, 0.22);
/// The bottle's seat in the link frame: on the drawer floor, 11 cm behind the handle.
const SEAT: [f64; 3] = [-0.11, 0.0, -0.09];
/// Bottle radius and height.
const BOTTLE_R: f64 = 0.035;
const BOTTLE_H: f64 = 0.2;
/// Grasp height on the bottle (its neck).
const GRASP_Z: f64 = 0.17;
/// Height of the bottle's base while lifted off the table.
const CARRY_Z: f64 = 0.28;
/// Height above the seat from which the bottle is lowered into the drawer: its base then
/// clears the cabinet top, whatever way it comes.
const CLEAR: f64 = 0.18;

/// The store-bottle task.
#[derive(Debug, Clone, Copy, Default)]
pub struct StoreBottle;

fn articulation() -> Articulation {
    Articulation {
        joint: Joint::Prismatic {
            axis: Vector3::x(),
            link_at_zero: translation(HANDLE[0], HANDLE[1], HANDLE[2]),
            limits: (0.0, MAX_Q),
        },
        q: 0.0,
        link: LINK.into(),
    }
}

/// Grasp of the horizontal handle bar: approach along the link's −x (into the drawer
/// front), jaws vertical across the bar.
fn handle_site() -> Pose {
    let z = -Vector3::x();
    let x = Vector3::z();
    let y = z.cross(&x);
    pose(
        Vector3::zeros(),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z])),
    )
}

/// Top-down grasp of the bottle's neck.
fn bottle_site() -> Pose {
    pose(Vector3::new(0.0, 0.0, GRASP_Z), down(0.0))
}

fn seat() -> Pose {
    translation(SEAT[0], SEAT[1], SEAT[2])
}

fn drawer_q(world: &World) -> f64 {
    world
        .objects
        .get("drawer")
        .and_then(|o| o.articulation.as_ref())
        .map_or(0.0, |a| a.q)
}

/// How deep (metres) the bottle, standing at `bottle`, reaches into the cabinet body at
/// `base`: the largest penetration of points along its axis, its radius included.
fn into_body(base: &Pose, bottle: &Pose) -> f64 {
    (0..=4)
        .map(|k| {
            let p = bottle * Point3::new(0.0, 0.0, BOTTLE_H * f64::from(k) / 4.0);
            let l = base.inverse_transform_point(&p).coords;
            let depth = [
                BODY[0] + BOTTLE_R - l.x.abs(),
                BODY[1] + BOTTLE_R - l.y.abs(),
                BODY[2] - l.z,
                l.z,
            ];
            depth.into_iter().fold(f64::INFINITY, f64::min)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

fn seated(world: &World) -> bool {
    world
        .objects
        .get("bottle")
        .is_some_and(|b| b.support.as_ref().is_some_and(|(s, _)| s == LINK))
}

impl Task for StoreBottle {
    fn name(&self) -> &str {
        "store_bottle"
    }

    fn arms(&self) -> &[&'static str] {
        BIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        vec!["drawer".into(), LINK.into(), "bottle".into()]
    }

    fn object_workspace(&self) -> Aabb {
        REGION
    }

    fn sample_config(&self, rng: &mut ChaCha8Rng) -> Result<Config, SimError> {
        sample_feasible(
            self.name(),
            rng,
            |rng| {
                let (cx, cy) = uniform_xy(rng, &CABINET_REGION);
                // The drawer opens towards the robot (base +x roughly world −x).
                let yaw = std::f64::consts::PI + rng.random_range(-0.4..=0.4);
                let (bx, by) = uniform_xy(rng, &BOTTLE_REGION);
                let byaw = rng.random_range(-std::f64::consts::PI..=std::f64::consts::PI);
                [
                    ("drawer".to_string(), yaw_pose(cx, cy, 0.0, yaw)),
                    ("bottle".to_string(), yaw_pose(bx, by, 0.0, byaw)),
                ]
                .into()
            },
            |c| {
                let (Some(base), Some(bottle)) = (c.get("drawer"), c.get("bottle")) else {
                    return false;
                };
                let art = articulation();
                // The handle (and its pre-grasp) within the left arm's reach along the whole
                // pull; the seat, with room above it, within the right arm's; the bottle
                // clear of the cabinet and of the drawer's path.
                let pull_ok = [0.0, PULL.1].iter().all(|q| {
                    let h = art.link_pose(base, *q) * handle_site();
                    LEFT_BOUNDS.contains(&h.translation.vector, -0.05)
                        && LEFT_BOUNDS.contains(&(h * backoff(0.1)).translation.vector, -0.05)
                });
                let seat_ok = [PULL.0, PULL.1].iter().all(|q| {
                    let s = (art.link_pose(base, *q) * seat()).translation.vector;
                    RIGHT_BOUNDS.contains(&(s + Vector3::new(0.0, 0.0, CLEAR + GRASP_Z)), -0.05)
                        && RIGHT_BOUNDS.contains(&s, -0.05)
                });
                let open = art.link_pose(base, MAX_Q) * seat();
                pull_ok
                    && seat_ok
                    && into_body(base, bottle) < -0.1
                    && (open.translation.vector - bottle.translation.vector)
                        .xy()
                        .norm()
                        > 0.25
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let get = |n: &str| placed(config, self.name(), n);
        let mut w = World::new();
        add_arms(&mut w, BIMANUAL);
        let site = Site {
            local: handle_site(),
            symmetry: Symmetry::Fold(2),
            on_link: true,
        };
        w.add_object(Object::articulated(
            "drawer",
            get("drawer")?,
            articulation(),
            vec![site],
            0.02,
        ));
        w.add_object(Object::rigid(
            "bottle",
            get("bottle")?,
            vec![Site::new(bottle_site(), Symmetry::Axial)],
            0.03,
        ));
        w.seats.push(Seat {
            object: "bottle".into(),
            support: LINK.into(),
            local: seat(),
            pos_tol: 0.03,
            rot_tol: 0.3,
        });
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        let handle_noise = grasp_noise(rng, opts);
        let bottle_noise = grasp_noise(rng, opts);
        let pull = rng.random_range(PULL.0..=PULL.1);
        // Where in the drawer the bottle goes: about the seat, ±1 cm.
        let aim = Vector3::new(
            rng.random_range(-0.01..=0.01),
            rng.random_range(-0.01..=0.01),
            0.0,
        );
        let grasp_handle = move |o: &crate::Observation, _: &crate::Observation| {
            Some(o.frames.get(LINK)? * handle_site() * handle_noise)
        };
        // Along the slide, keeping the grasp offset the gripper had on the handle.
        let slide = move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
            let base = o.frames.get("drawer")?;
            let rel = s.frames.get(LINK)?.inv_mul(s.ee.get("left")?);
            Some(articulation().link_pose(base, pull) * rel)
        };
        let [reach, approach, close] = take_hold(["reach", "approach"], grasp_handle, 1.2);
        let left = vec![
            reach,
            approach,
            close,
            Segment::new("pull", Timing::Fixed(1.2), 0.0, Box::new(slide)),
            Segment::new("release", Timing::Fixed(0.4), GRIPPER_OPEN, hold()),
            Segment::new(
                "retreat",
                Timing::Fixed(0.8),
                GRIPPER_OPEN,
                Box::new(|_, s| Some(s.ee.get("left")? * backoff(0.1))),
            ),
        ];
        let grasp_bottle = move |o: &crate::Observation, s: &crate::Observation| {
            // Round neck: any yaw grasps, so keep the wrist as it is.
            let b = o.frames.get("bottle")?;
            let p = (b * bottle_site()).translation.vector;
            Some(pose(p, s.ee.get("right")?.rotation) * bottle_noise)
        };
        // The bottle upright over its place in the drawer, its base `h` above the seat.
        let over_seat = move |h: f64| {
            held_at("right", "bottle", move |o, s| {
                let link = o.frames.get(LINK)?;
                let p = (link * seat()).translation.vector + aim + Vector3::new(0.0, 0.0, h);
                Some(pose(p, s.frames.get("bottle")?.rotation))
            })
        };
        let [reach, descend, close] = take_hold(["reach", "descend"], grasp_bottle, 1.2);
        let right = vec![
            reach,
            descend,
            close,
            Segment::new(
                "lift",
                Timing::Fixed(0.8),
                0.0,
                Box::new(|_, s| {
                    let b = s.frames.get("bottle")?.translation.vector.z;
                    Some(raised(s.ee.get("right")?, CARRY_Z - b))
                }),
            ),
            Segment::new(
                "carry",
                Timing::Speed {
                    speed: 0.25,
                    min: 1.2,
                },
                0.0,
                Box::new(over_seat(CLEAR)),
            )
            .after(0, 3),
            Segment::new("lower", Timing::Fixed(1.2), 0.0, Box::new(over_seat(0.0))),
            Segment::new("release", Timing::Fixed(0.4), GRIPPER_OPEN, hold()),
            Segment::new(
                "retreat",
                Timing::Fixed(0.8),
                GRIPPER_OPEN,
                Box::new(|_, s| Some(raised(s.ee.get("right")?, 0.1))),
            ),
        ];
        let left = jittered(left, rng);
        let right = jittered(right, rng);
        ScriptedAgent::new(vec![("left".into(), left), ("right".into(), right)])
    }

    fn success(&self, world: &World) -> bool {
        let (Some(b), Some(link)) = (world.object_pose("bottle"), world.frame(LINK)) else {
            return false;
        };
        let goal = link * seat();
        seated(world)
            && (goal.translation.vector - b.translation.vector).xy().norm() <= 0.02
            && z_axis_angle(&goal.rotation, &b.rotation) <= 0.2
    }

    fn failure(&self, world: &World) -> Option<String> {
        if !world.is_held("bottle") {
            return None;
        }
        let depth = into_body(&world.object_pose("drawer")?, &world.object_pose("bottle")?);
        (depth > 0.005).then(|| {
            format!(
                "bottle hit the cabinet ({:.1} cm in; drawer out {:.1} cm)",
                depth * 100.0,
                drawer_q(world) * 100.0
            )
        })
    }

    fn diagnose(&self, world: &World) -> String {
        format!(
            "drawer out {:.1} cm, held by {:?}; bottle held by {:?}, {}, {:.1} cm from its \
             place in the drawer",
            drawer_q(world) * 100.0,
            world.holders("drawer"),
            world.holders("bottle"),
            if seated(world) {
                "seated"
            } else {
                "not seated"
            },
            self.goal_error(world) * 100.0
        )
    }

    fn goal_error(&self, world: &World) -> f64 {
        match (world.object_pose("bottle"), world.frame(LINK)) {
            (Some(b), Some(l)) => ((l * seat()).translation.vector - b.translation.vector).norm(),
            _ => f64::NAN,
        }
    }

    fn time_limit(&self) -> f64 {
        20.0
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        // The scene moves during the reaches, then the cabinet (free again once the drawer
        // is out and let go) moves while the bottle is carried to it.
        let chain = |a, b| DynamicsSpec {
            moves: vec![
                MoveSpec {
                    start: (0.5, 1.5),
                    kind: a,
                },
                MoveSpec {
                    start: (4.5, 5.5),
                    kind: b,
                },
            ],
            perturb: None,
        };
        match condition {
            Condition::Static => DynamicsSpec::none(),
            Condition::Smooth => chain(
                MoveKind::Smooth { duration: 2.0 },
                MoveKind::Smooth { duration: 1.5 },
            ),
            Condition::Teleport => chain(MoveKind::Teleport, MoveKind::Teleport),
            // The drawer arm is pushed off on its way to the handle, so the drawer opens
            // late: the bottle arm has to wait for it rather than follow its own clock.
            Condition::PerturbArm => DynamicsSpec {
                moves: Vec::new(),
                perturb: Some(PerturbSpec {
                    arm: "left".into(),
                    trigger: Trigger::Time((0.6, 1.0)),
                    duration: 1.0,
                    magnitude: (0.05, 0.08),
                }),
            },
        }
    }
}
