//! `lift_tray` (bimanual): both arms grasp the two handles of a tray and lift it together.
//!
//! The tray is rigid, so while both hold it the handle heights implied by each gripper must
//! agree: more than 3 cm apart and the tray tilts off (failure); lifting it by one handle
//! tips it (failure). Coordination, not leadership, is what the task tests.

use dynamac_core::Pose;
use dynamac_core::pose::pose;
use nalgebra::{Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{
    BIMANUAL, LEFT_BOUNDS, RIGHT_BOUNDS, add_arms, grasp_noise, lift, nearest_fold, placed,
    take_hold, uniform_xy,
};
use super::{Config, Task, sample_feasible};
use crate::dynamics::{Condition, DynamicsSpec, MoveKind, PerturbSpec, Trigger};
use crate::error::SimError;
use crate::geometry::{Aabb, down, yaw_pose, z_axis_angle};
use crate::record::DemoOptions;
use crate::script::{ScriptedAgent, Segment, Timing, hold, jitter};
use crate::world::{Object, Site, Symmetry, World};

const REGION: Aabb = Aabb::new([0.4, -0.1, 0.0], [0.6, 0.1, 0.1]);
/// Tray frame height when resting.
const REST_Z: f64 = 0.02;
/// Handle offset along the tray's y axis.
const HANDLE_Y: f64 = 0.17;
/// Handle height above the tray frame.
const HANDLE_Z: f64 = 0.04;
/// Largest handle height difference a held tray survives.
const MAX_TILT_DZ: f64 = 0.03;

/// The lift-tray task.
#[derive(Debug, Clone, Copy, Default)]
pub struct LiftTray;

fn handle(arm: &str) -> Vector3<f64> {
    let side = if arm == "right" { -1.0 } else { 1.0 };
    Vector3::new(0.0, side * HANDLE_Y, HANDLE_Z)
}

fn site(arm: &str) -> Pose {
    pose(handle(arm), down(0.0))
}

/// Handle heights as implied by each holding gripper.
fn handle_heights(world: &World) -> Vec<f64> {
    world
        .implied_poses("tray")
        .iter()
        .map(|(arm, t)| (t * Point3::from(handle(arm))).z)
        .collect()
}

impl Task for LiftTray {
    fn name(&self) -> &str {
        "lift_tray"
    }

    fn arms(&self) -> &[&'static str] {
        BIMANUAL
    }

    fn objects(&self) -> Vec<String> {
        vec!["tray".into()]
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
                let yaw = rng.random_range(-0.4..=0.4);
                [("tray".to_string(), yaw_pose(x, y, REST_Z, yaw))].into()
            },
            // Each handle within its arm's reach, with 5 cm to spare.
            |c| {
                c.get("tray").is_some_and(|t| {
                    let l =
                        (t * Point3::from(handle("left"))).coords + Vector3::new(0.0, 0.05, 0.0);
                    let r =
                        (t * Point3::from(handle("right"))).coords - Vector3::new(0.0, 0.05, 0.0);
                    LEFT_BOUNDS.contains(&l, 0.0) && RIGHT_BOUNDS.contains(&r, 0.0)
                })
            },
        )
    }

    fn build_world(&self, config: &Config) -> Result<World, SimError> {
        let tray = placed(config, self.name(), "tray")?;
        let mut w = World::new();
        add_arms(&mut w, BIMANUAL);
        let sites = vec![
            Site::new(site("left"), Symmetry::Fold(2)),
            Site::new(site("right"), Symmetry::Fold(2)),
        ];
        w.add_object(Object::rigid("tray", tray, sites, 0.02));
        Ok(w)
    }

    fn expert(&self, rng: &mut ChaCha8Rng, opts: &DemoOptions) -> ScriptedAgent {
        // The joint lift shares one duration: a human lifting a tray lifts both hands at once.
        let lift_jitter = jitter(rng);
        let script = |arm: &'static str, other: usize, rng: &mut ChaCha8Rng| {
            let noise = grasp_noise(rng, opts);
            let grasp = move |o: &crate::Observation, s: &crate::Observation| -> Option<Pose> {
                let tray = o.frames.get("tray")?;
                Some(nearest_fold(&(tray * site(arm)), 2, s.ee.get(arm)?) * noise)
            };
            let [reach, descend, close] = take_hold(["reach", "descend"], grasp, 1.2);
            vec![
                reach.jitter(jitter(rng)),
                descend.jitter(jitter(rng)),
                close.jitter(jitter(rng)),
                lift(arm, 1.5, 0.15).after(other, 2).jitter(lift_jitter),
                Segment::new("hold", Timing::Fixed(0.5), 0.0, hold()).jitter(jitter(rng)),
            ]
        };
        let left = script("left", 1, rng);
        let right = script("right", 0, rng);
        ScriptedAgent::new(vec![("left".into(), left), ("right".into(), right)])
    }

    fn success(&self, world: &World) -> bool {
        let Some(tray) = world.object_pose("tray") else {
            return false;
        };
        world.holders("tray").len() == 2
            && tray.translation.vector.z > REST_Z + 0.10
            && z_axis_angle(&tray.rotation, &nalgebra::UnitQuaternion::identity()) < 0.1
    }

    fn failure(&self, world: &World) -> Option<String> {
        let h = handle_heights(world);
        let z = world.object_pose("tray")?.translation.vector.z;
        match h.as_slice() {
            [a, b] if (a - b).abs() > MAX_TILT_DZ => Some(format!(
                "tray tilted off: handle heights differ by {:.1} cm",
                (a - b).abs() * 100.0
            )),
            [_] if z > REST_Z + 0.03 => Some("tray lifted by one handle tipped over".into()),
            _ => None,
        }
    }

    fn diagnose(&self, world: &World) -> String {
        let z = world
            .object_pose("tray")
            .map_or(f64::NAN, |p| p.translation.vector.z - REST_Z);
        format!(
            "tray held by {:?}, lifted {:.1} cm",
            world.holders("tray"),
            z * 100.0
        )
    }

    fn goal_error(&self, world: &World) -> f64 {
        world.object_pose("tray").map_or(f64::NAN, |p| {
            (REST_Z + 0.10 - p.translation.vector.z).max(0.0)
        })
    }

    fn time_limit(&self) -> f64 {
        12.0
    }

    fn dynamics(&self, condition: Condition) -> DynamicsSpec {
        match condition {
            Condition::Static => DynamicsSpec::none(),
            // The tray slides while the arms reach for it (grasp at about 2.5 s).
            Condition::Smooth => {
                DynamicsSpec::single((0.5, 1.2), MoveKind::Smooth { duration: 1.5 })
            }
            Condition::Teleport => DynamicsSpec::single((0.5, 1.5), MoveKind::Teleport),
            // The right arm is pushed off while both approach their handles.
            Condition::PerturbArm => DynamicsSpec {
                moves: Vec::new(),
                perturb: Some(PerturbSpec {
                    arm: "right".into(),
                    trigger: Trigger::Time((0.6, 1.0)),
                    duration: 1.0,
                    magnitude: (0.05, 0.08),
                }),
            },
        }
    }
}
