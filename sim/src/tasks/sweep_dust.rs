//! `sweep_dust` (bimanual, asymmetric): the left arm grasps a dust pan by its handle and
//! sets it down in front of a dust pile, lip towards the dust; the right arm grasps a brush
//! and sweeps the pile over the lip into the pan.
//!
//! The roles differ (one arm holds still, the other moves along a path fixed by *both* the
//! dust and the pan the other arm placed), which is the asymmetric coordination the
//! paper's `SweepDust` tests. The pile is pushed by the brush head (see
//! [`crate::contact::Push`]) and counts as collected only when it crosses the lip while the
//! pan rests on the table: setting the pan down on top of the pile collects nothing.
//!
//! Frames: `pan`, `brush` (tracked rigid objects) and `dust`, position only (a pile has no
//! orientation; a tracker reports its centroid).

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    BIMANUAL, LEFT_BOUNDS, RIGHT_BOUNDS, add_arms, grasp_noise, held_at, jittered, lift,
    nearest_fold, placed, raised, reachable, take_hold, uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::contact::{Push, Receptacle};
use crate::dynamics::{Condition, DynamicsSpec, PerturbSpec, Trigger};
use crate::error::SimError;
use crate::geometry::{Aabb, down, rz, yaw_pose};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing};
use crate::world::{Object, Site, Symmetry, World};

/// Every object's region (the dynamics keep them in it).
const REGION: Aabb = Aabb::new([0.3, -0.5, 0.0], [0.75, 0.5, 0.1]);
/// Where the pan starts (the left arm's side).
const PAN_REGION: Aabb = Aabb::new([0.35, 0.22, 0.0], [0.7, 0.45, 0.1]);
/// Where the brush starts (the right arm's side).
const BRUSH_REGION: Aabb = Aabb::new([0.35, -0.45, 0.0], [0.7, -0.22, 0.1]);
/// Where the pile starts (between the arms).
const DUST_REGION: Aabb = Aabb::new([0.45, -0.1, 0.0], [0.65, 0.05, 0.1]);
/// Pan frame height when resting.
const PAN_Z: f64 = 0.005;
/// Half extents of the pan's footprint (x towards the lip, y across).
const PAN_HALF: [f64; 2] = [0.07, 0.09];
/// Brush frame (the bristles' centre) height when resting.
const BRUSH_Z: f64 = 0.01;
/// Half the width of the brush head.
const HEAD_HALF: f64 = 0.05;
/// Brush head half-depth plus the pile's radius: how close the head's centre line gets.
const PUSH_RADIUS: f64 = 0.02;
/// Height band in which pan and brush count as on the table.
const CONTACT: f64 = 0.01;
/// How far inside the lip the sweep ends the pile.
const SWEEP_IN: f64 = 0.045;

/// The sweep-dust task.
#[derive(Debug, Clone, Copy, Default)]
pub struct SweepDust;

/// Top-down grasp of the pan's handle (which sticks out behind it, along −x).
fn pan_site() -> Pose {
    pose(
        Vector3::new(-0.15, 0.0, 0.03),
        down(std::f64::consts::FRAC_PI_2),
    )
}

/// Top-down grasp of the brush's handle (behind the head, along −x).
fn brush_site() -> Pose {
    pose(
        Vector3::new(-0.12, 0.0, 0.06),
        down(std::f64::consts::FRAC_PI_2),
    )
}

/// The middle of the pan's lip in the world.
fn lip(pan: &Pose) -> Vector3<f64> {
    (pan * Point3::new(PAN_HALF[0], 0.0, 0.0)).coords
}

/// The unit direction from the pile to the pan's lip, in the table plane.
fn sweep_dir(o: &crate::Observation) -> Option<Vector3<f64>> {
    let dust = o.frames.get("dust")?.translation.vector;
    let d = lip(o.frames.get("pan")?) - dust;
    let d = Vector3::new(d.x, d.y, 0.0);
    d.try_normalize(1e-6)
}

/// The brush pose with its head centre at `p` (on the table plus `lift`), facing `d`.
fn brush_at(p: Vector3<f64>, d: &Vector3<f64>, lift: f64) -> Pose {
    pose(Vector3::new(p.x, p.y, BRUSH_Z + lift), rz(d.y.atan2(d.x)))
}

/// Where the pan goes for a pile at `dust`: its centre `gap` beyond the lip along `u`
/// (world heading `alpha`), lip facing the pile.
fn pan_place(dust: &Vector3<f64>, alpha: f64, gap: f64, lift: f64) -> Pose {
    let u = Vector3::new(alpha.cos(), alpha.sin(), 0.0);
    let c = dust + u * (gap + PAN_HALF[0]);
    yaw_pose(c.x, c.y, PAN_Z + lift, alpha + std::f64::consts::PI)
}

fn collected(world: &World) -> bool {
    world
        .objects
        .get("dust")
        .is_some_and(|d| d.support.as_ref().is_some_and(|(s, _)| s == "pan"))
}

impl Task for SweepDust {
    fn name(&self) -> &str {
        "sweep_dust"
    }

    fn arms(&self) -> &[&'static str] {
        BIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        vec!["pan".into(), "brush".into(), "dust".into()]
    }

    fn object_workspace(&self) -> Aabb {
        REGION
    }

    fn sample_config(&self, rng: &mut ChaCha8Rng) -> Result<Config, SimError> {
        sample_feasible(
            self.name(),
            rng,
            |rng| {
                let half_pi = std::f64::consts::FRAC_PI_2;
                let (px, py) = uniform_xy(rng, &PAN_REGION);
                let pan = yaw_pose(px, py, PAN_Z, -half_pi + rng.random_range(-0.6..=0.6));
                let (bx, by) = uniform_xy(rng, &BRUSH_REGION);
                let brush = yaw_pose(bx, by, BRUSH_Z, half_pi + rng.random_range(-0.6..=0.6));
                let (dx, dy) = uniform_xy(rng, &DUST_REGION);
                let dust = pose(Vector3::new(dx, dy, 0.0), UnitQuaternion::identity());
                [
                    ("pan".to_string(), pan),
                    ("brush".to_string(), brush),
                    ("dust".to_string(), dust),
                ]
                .into()
            },
            |c| {
                let (Some(pan), Some(brush), Some(dust)) =
                    (c.get("pan"), c.get("brush"), c.get("dust"))
                else {
                    return false;
                };
                let d = dust.translation.vector;
                let handle = |p: &Pose, s: Pose| (p * s).translation.vector;
                // Both handles within reach with 5 cm to spare, where they lie and where the
                // expert puts them (the pan at any of its placements, the brush behind the
                // pile), and the pile clear of both tools.
                let placed_ok = [
                    std::f64::consts::FRAC_PI_2 - 0.3,
                    std::f64::consts::FRAC_PI_2 + 0.3,
                ]
                .iter()
                .all(|a| {
                    reachable(
                        &LEFT_BOUNDS,
                        &handle(&pan_place(&d, *a, 0.08, 0.0), pan_site()),
                        0.05,
                    )
                });
                let behind = brush_at(d - Vector3::y() * (PUSH_RADIUS + 0.05), &Vector3::y(), 0.0);
                reachable(&LEFT_BOUNDS, &handle(pan, pan_site()), 0.05)
                    && reachable(&RIGHT_BOUNDS, &handle(brush, brush_site()), 0.05)
                    && reachable(&RIGHT_BOUNDS, &handle(&behind, brush_site()), 0.05)
                    && placed_ok
                    && (pan.translation.vector - d).xy().norm() > 0.2
                    && (brush.translation.vector - d).xy().norm() > 0.15
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let get = |n: &str| placed(config, self.name(), n);
        let mut w = World::new();
        add_arms(&mut w, BIMANUAL);
        w.add_object(Object::rigid(
            "pan",
            get("pan")?,
            vec![Site::new(pan_site(), Symmetry::Fold(2))],
            0.02,
        ));
        w.add_object(Object::rigid(
            "brush",
            get("brush")?,
            vec![Site::new(brush_site(), Symmetry::Fold(2))],
            0.025,
        ));
        w.add_object(Object::rigid("dust", get("dust")?, Vec::new(), 0.0));
        w.pushes.push(Push {
            object: "dust".into(),
            tool: "brush".into(),
            head: [[0.0, -HEAD_HALF, 0.0], [0.0, HEAD_HALF, 0.0]],
            radius: PUSH_RADIUS,
            max_height: CONTACT,
            into: Some(Receptacle {
                support: "pan".into(),
                min: [-PAN_HALF[0], -PAN_HALF[1]],
                max: [PAN_HALF[0], PAN_HALF[1]],
                max_height: CONTACT,
            }),
        });
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        let pan_noise = grasp_noise(rng, opts);
        let brush_noise = grasp_noise(rng, opts);
        // Where the demonstrator puts the pan: roughly on the left arm's side of the pile,
        // 5–7 cm from it, never quite the same.
        let alpha = std::f64::consts::FRAC_PI_2 + rng.random_range(-0.25..=0.25);
        let gap = rng.random_range(0.05..=0.07);
        let grasp = |arm: &'static str, name: &'static str, site: fn() -> Pose, noise: Pose| {
            move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
                let obj = o.frames.get(name)?;
                Some(nearest_fold(&(obj * site()), 2, s.ee.get(arm)?) * noise)
            }
        };
        let place = move |lift: f64| {
            held_at("left", "pan", move |o, _| {
                Some(pan_place(
                    &o.frames.get("dust")?.translation.vector,
                    alpha,
                    gap,
                    lift,
                ))
            })
        };
        let [reach, descend, close] = take_hold(
            ["reach", "descend"],
            grasp("left", "pan", pan_site, pan_noise),
            1.2,
        );
        let left = vec![
            reach,
            descend,
            close,
            lift("left", 0.6, 0.08),
            Segment::new(
                "carry",
                Timing::Speed {
                    speed: 0.25,
                    min: 1.2,
                },
                0.0,
                Box::new(place(0.05)),
            ),
            Segment::new("place", Timing::Fixed(0.8), 0.0, Box::new(place(0.0))),
        ];
        // Behind the pile, facing the lip, `lift` above the table (tracking the pan while
        // the other arm still moves it).
        let behind = |lift: f64| {
            held_at("right", "brush", move |o, _| {
                let d = sweep_dir(o)?;
                let dust = o.frames.get("dust")?.translation.vector;
                Some(brush_at(dust - d * (PUSH_RADIUS + 0.04), &d, lift))
            })
        };
        // Through the pile to just inside the lip, along the direction seen at the start
        // (the pile moves with the brush, so the live direction would turn).
        let sweep = held_at("right", "brush", |o, s| {
            let d = sweep_dir(s)?;
            let end = lip(o.frames.get("pan")?) + d * (SWEEP_IN - PUSH_RADIUS);
            Some(brush_at(end, &d, 0.0))
        });
        let [reach, descend, close] = take_hold(
            ["reach", "descend"],
            grasp("right", "brush", brush_site, brush_noise),
            1.2,
        );
        let right = vec![
            reach,
            descend,
            close,
            lift("right", 0.6, 0.08),
            Segment::new(
                "behind",
                Timing::Speed {
                    speed: 0.25,
                    min: 1.2,
                },
                0.0,
                Box::new(behind(0.04)),
            ),
            Segment::new("lower", Timing::Fixed(0.6), 0.0, Box::new(behind(0.0))).after(0, 5),
            Segment::new(
                "sweep",
                Timing::Speed {
                    speed: 0.1,
                    min: 1.0,
                },
                0.0,
                Box::new(sweep),
            ),
            Segment::new(
                "lift_off",
                Timing::Fixed(0.6),
                0.0,
                Box::new(|_, s| Some(raised(s.ee.get("right")?, 0.06))),
            ),
        ];
        let left = jittered(left, rng);
        let right = jittered(right, rng);
        ScriptedAgent::new(vec![("left".into(), left), ("right".into(), right)])
    }

    fn success(&self, world: &World) -> bool {
        collected(world)
    }

    fn diagnose(&self, world: &World) -> String {
        if collected(world) {
            return "dust in the pan".into();
        }
        let (Some(pan), Some(dust)) = (world.object_pose("pan"), world.object_pose("dust")) else {
            return "pan or dust missing".into();
        };
        let local = pan.inverse_transform_point(&Point3::from(dust.translation.vector));
        format!(
            "dust not in the pan: {:.1} cm in front of the lip, {:.1} cm off its middle; pan \
             held by {:?}, {:.1} cm above the table; brush held by {:?}",
            (local.x - PAN_HALF[0]) * 100.0,
            local.y * 100.0,
            world.holders("pan"),
            (pan.translation.vector.z - PAN_Z) * 100.0,
            world.holders("brush"),
        )
    }

    fn goal_error(&self, world: &World) -> f64 {
        if collected(world) {
            return 0.0;
        }
        match (world.object_pose("pan"), world.object_pose("dust")) {
            (Some(p), Some(d)) => {
                let goal = p * Point3::new(PAN_HALF[0] - SWEEP_IN, 0.0, 0.0);
                (goal.coords - d.translation.vector).xy().norm()
            }
            _ => f64::NAN,
        }
    }

    fn time_limit(&self) -> f64 {
        20.0
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        match condition {
            // Everything moves during the reaches; then the pile moves while the pan is
            // carried to it (both tools held, so only the pile is free).
            Condition::Static | Condition::Smooth | Condition::Teleport => {
                DynamicsSpec::reach_then_carry(condition)
            }
            // The pan is pushed off while the brush comes down behind the pile: the sweep
            // has to follow the pan, wherever it is held.
            Condition::PerturbArm => DynamicsSpec {
                moves: Vec::new(),
                perturb: Some(PerturbSpec {
                    arm: "left".into(),
                    trigger: Trigger::AfterGrasp {
                        arm: "left".into(),
                        object: "pan".into(),
                        delay: 3.0,
                    },
                    duration: 1.5,
                    magnitude: (0.05, 0.08),
                }),
            },
        }
    }
}
