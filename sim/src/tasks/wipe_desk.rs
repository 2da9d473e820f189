//! `wipe_desk` (unimanual): grasp a sponge and wipe it along the desk over three dirt
//! spots; a spot is wiped when the held sponge passes within 2 cm of it at table height.
//!
//! The path is constrained twice: the sponge must stay in contact with the desk (within
//! 1 cm of its resting height) to wipe at all, and the spots lie on a bent row, so a
//! straight stroke misses some of them.
//!
//! Frames: the sponge, and one frame per spot (`dirt0`, `dirt1`, `dirt2`), position only
//! (orientation fixed to the world axes). Why per-spot frames and not a desk marker: dirt
//! is found by looking at the dirt (a blob detector reports centroids, not orientations),
//! and nothing fixes stains to a marker, so a marker frame would encode a regularity real
//! desks lack. Three spots always (the top of RLBench's 2–3): the observed frame set must be
//! the same in every demonstration.

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    ARM_BOUNDS, UNIMANUAL, add_arms, grasp_noise, held_at, jittered, lift, nearest_fold, placed,
    raised, reachable, take_hold, uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::agent::GRIPPER_OPEN;
use crate::contact::{Wipe, all_wiped};
use crate::dynamics::{Condition, DynamicsSpec};
use crate::error::SimError;
use crate::geometry::{Aabb, down, yaw_pose};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing, hold};
use crate::world::{Object, Site, Symmetry, World};

const REGION: Aabb = Aabb::new([0.3, -0.35, 0.0], [0.7, 0.35, 0.1]);
/// Spot names, in wiping order.
const SPOTS: [&str; 3] = ["dirt0", "dirt1", "dirt2"];
/// Sponge frame height when resting (half its 4 cm height).
const SPONGE_Z: f64 = 0.02;
/// Grasp height above the sponge frame (just below its top).
const GRASP_Z: f64 = 0.015;
/// Horizontal distance at which the sponge wipes a spot.
const WIPE_RADIUS: f64 = 0.02;
/// Height band above its resting height in which the sponge touches the desk.
const CONTACT: f64 = 0.01;
/// A held sponge pressed deeper than this into the desk means the arm hit the table.
const MAX_PRESS: f64 = 0.02;
/// How far the demonstrator aims off each spot's centre (a human does not hit it exactly).
const AIM: f64 = 0.006;

/// The wipe-desk task.
#[derive(Debug, Clone, Copy, Default)]
pub struct WipeDesk;

/// Top-down grasp across the sponge's 6 cm width.
fn site() -> Pose {
    pose(
        Vector3::new(0.0, 0.0, GRASP_Z),
        down(std::f64::consts::FRAC_PI_2),
    )
}

/// The world pose the held sponge should have over `spot` (`lift` above the desk), keeping
/// the orientation it had when the segment started.
fn sponge_over(
    spot: &'static str,
    aim: (f64, f64),
    lift: f64,
) -> impl Fn(&crate::Observation, &crate::Observation) -> Option<Pose> + Send + Clone + 'static {
    move |o, s| {
        let p = o.frames.get(spot)?.translation.vector;
        let r = s.frames.get("sponge")?.rotation;
        Some(pose(
            Vector3::new(p.x + aim.0, p.y + aim.1, SPONGE_Z + lift),
            r,
        ))
    }
}

/// Spots not wiped yet, with their poses.
fn pending(world: &World) -> Vec<(String, Pose)> {
    world
        .wipes
        .iter()
        .filter(|w| !w.wiped)
        .filter_map(|w| Some((w.mark.clone(), world.object_pose(&w.mark)?)))
        .collect()
}

impl Task for WipeDesk {
    fn name(&self) -> &str {
        "wipe_desk"
    }

    fn arms(&self) -> &[&'static str] {
        UNIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        let mut v = vec!["sponge".to_string()];
        v.extend(SPOTS.iter().map(|s| s.to_string()));
        v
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
                let yaw = rng.random_range(-std::f64::consts::PI..=std::f64::consts::PI);
                let mut c: Config = [("sponge".to_string(), yaw_pose(x, y, SPONGE_Z, yaw))].into();
                // A bent row: 7–10 cm steps along a random heading, ±1.5 cm sideways.
                let (mut x, mut y) = uniform_xy(rng, &REGION);
                let heading = rng.random_range(-std::f64::consts::PI..=std::f64::consts::PI);
                let (dir, side) = (
                    Vector3::new(heading.cos(), heading.sin(), 0.0),
                    Vector3::new(-heading.sin(), heading.cos(), 0.0),
                );
                for (k, name) in SPOTS.iter().enumerate() {
                    if k > 0 {
                        let step = rng.random_range(0.07..=0.10);
                        let off = rng.random_range(-0.015..=0.015);
                        x += dir.x * step + side.x * off;
                        y += dir.y * step + side.y * off;
                    }
                    c.insert(
                        name.to_string(),
                        pose(Vector3::new(x, y, 0.0), UnitQuaternion::identity()),
                    );
                }
                c
            },
            |c| {
                let Some(sponge) = c.get("sponge") else {
                    return false;
                };
                let spots: Vec<Vector3<f64>> = SPOTS
                    .iter()
                    .filter_map(|n| c.get(*n).map(|p| p.translation.vector))
                    .collect();
                // Spots on the desk within reach; the sponge clear of all of them, so
                // picking it up wipes nothing by accident.
                spots.len() == SPOTS.len()
                    && spots.iter().all(|p| {
                        REGION.contains(p, 0.0)
                            && reachable(&ARM_BOUNDS, p, 0.05)
                            && (p - sponge.translation.vector).xy().norm() > 0.12
                    })
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let get = |n: &str| placed(config, self.name(), n);
        let mut w = World::new();
        add_arms(&mut w, UNIMANUAL);
        w.add_object(Object::rigid(
            "sponge",
            get("sponge")?,
            vec![Site::new(site(), Symmetry::Fold(2))],
            0.06,
        ));
        for name in SPOTS {
            w.add_object(Object::rigid(name, get(name)?, Vec::new(), 0.0));
            w.wipes.push(Wipe {
                mark: name.into(),
                tool: "sponge".into(),
                radius: WIPE_RADIUS,
                max_height: CONTACT,
                wiped: false,
            });
        }
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        let noise = grasp_noise(rng, opts);
        let grasp = move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
            let sponge = o.frames.get("sponge")?;
            Some(nearest_fold(&(sponge * site()), 2, s.ee.get("arm")?) * noise)
        };
        let mut aim = || (rng.random_range(-AIM..=AIM), rng.random_range(-AIM..=AIM));
        let aims = [aim(), aim(), aim()];
        let [reach, descend, close] = take_hold(["reach", "descend"], grasp, 1.0);
        let mut arm = vec![
            reach,
            descend,
            close,
            lift("arm", 0.6, 0.06),
            Segment::new(
                "to_spot",
                Timing::Speed {
                    speed: 0.25,
                    min: 1.0,
                },
                0.0,
                Box::new(held_at(
                    "arm",
                    "sponge",
                    sponge_over(SPOTS[0], aims[0], 0.03),
                )),
            ),
            Segment::new(
                "press",
                Timing::Fixed(0.6),
                0.0,
                Box::new(held_at(
                    "arm",
                    "sponge",
                    sponge_over(SPOTS[0], aims[0], 0.0),
                )),
            ),
        ];
        for k in 1..SPOTS.len() {
            arm.push(Segment::new(
                "wipe",
                Timing::Speed {
                    speed: 0.12,
                    min: 0.8,
                },
                0.0,
                Box::new(held_at(
                    "arm",
                    "sponge",
                    sponge_over(SPOTS[k], aims[k], 0.0),
                )),
            ));
        }
        arm.extend([
            Segment::new(
                "lift_off",
                Timing::Fixed(0.6),
                0.0,
                Box::new(|_, s| Some(raised(s.ee.get("arm")?, 0.06))),
            ),
            Segment::new("release", Timing::Fixed(0.4), GRIPPER_OPEN, hold()),
            Segment::new(
                "retreat",
                Timing::Fixed(0.6),
                GRIPPER_OPEN,
                Box::new(|_, s| Some(raised(s.ee.get("arm")?, 0.08))),
            ),
        ]);
        ScriptedAgent::new(vec![("arm".into(), jittered(arm, rng))])
    }

    fn success(&self, world: &World) -> bool {
        all_wiped(world)
    }

    fn failure(&self, world: &World) -> Option<String> {
        if !world.is_held("sponge") {
            return None;
        }
        let z = world.object_pose("sponge")?.translation.vector.z;
        (z < SPONGE_Z - MAX_PRESS).then(|| {
            format!(
                "sponge driven {:.1} cm into the desk",
                (SPONGE_Z - z) * 100.0
            )
        })
    }

    fn diagnose(&self, world: &World) -> String {
        let left = pending(world);
        let Some(sponge) = world.object_pose("sponge") else {
            return "sponge missing".into();
        };
        let names: Vec<&str> = left.iter().map(|(n, _)| n.as_str()).collect();
        format!(
            "wiped {}/{} spots (left: {names:?}); sponge held by {:?}, {:.1} cm above the \
             desk, {:.1} cm from the nearest dirty spot",
            SPOTS.len() - left.len(),
            SPOTS.len(),
            world.holders("sponge"),
            (sponge.translation.vector.z - SPONGE_Z) * 100.0,
            self.goal_error(world) * 100.0
        )
    }

    fn goal_error(&self, world: &World) -> f64 {
        let Some(sponge) = world.object_pose("sponge") else {
            return f64::NAN;
        };
        pending(world)
            .iter()
            .map(|(_, p)| {
                (p.translation.vector - sponge.translation.vector)
                    .xy()
                    .norm()
            })
            .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.min(d))))
            .unwrap_or(0.0)
    }

    fn time_limit(&self) -> f64 {
        15.0
    }

    fn symmetries(&self) -> std::collections::BTreeMap<String, u32> {
        // The sponge's grasp site is 2-fold: the expert takes whichever side is nearer.
        [("sponge".to_string(), 2)].into()
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        // The sponge and spots move during the reach, then the spots move again while the
        // sponge is carried to them and the wipe begins.
        DynamicsSpec::reach_then_carry(condition)
    }
}
