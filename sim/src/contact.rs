//! Tool contact with the table: wiping marks off it and pushing small objects across it.
//!
//! Why declarative rules rather than contact dynamics: the world is kinematic (see
//! [`crate::world`]), and what DynaBench's wiping and sweeping tasks test is whether the
//! policy moves a held tool along the right path at table height. A tool "touches" the
//! table when its frame is within a height band of where it rests; only a held tool acts,
//! so a tool lying on the table (or moved there by the scene dynamics) changes nothing.

use dynamac_core::Pose;
use nalgebra::{Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::world::World;

/// A mark on the table (a dirt spot) that `tool` wipes off by passing over it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wipe {
    /// The mark's frame (an object without grasp sites).
    pub mark: String,
    /// The tool that wipes it (a graspable object).
    pub tool: String,
    /// Largest horizontal distance between tool and mark frames that wipes, metres.
    pub radius: f64,
    /// Largest height of the tool above its resting height that still touches, metres.
    pub max_height: f64,
    /// Whether the mark has been wiped (it stays wiped: a clean spot does not come back).
    pub wiped: bool,
}

/// Where a pushed object counts as collected: the footprint of `support` (an open box in
/// its frame's x–y), entered through its open side (`+x`, the lip of a dust pan). Entering
/// captures the object: it then rests on (and moves with) the support.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Receptacle {
    /// The receiving object.
    pub support: String,
    /// Footprint lower corner (x, y) in the support frame.
    pub min: [f64; 2],
    /// Footprint upper corner (x, y); `max[0]` is the open side.
    pub max: [f64; 2],
    /// Largest height of the support above its resting height at which it collects
    /// (a pan held in the air catches nothing).
    pub max_height: f64,
}

impl Receptacle {
    fn contains(&self, p: &Vector3<f64>) -> bool {
        (self.min[0]..=self.max[0]).contains(&p.x) && (self.min[1]..=self.max[1]).contains(&p.y)
    }
}

/// A small object on the table that the head of `tool` pushes: the head is the segment
/// `head` (tool frame) swept by `radius`, and the object is kept outside that capsule in the
/// table plane, so a head moving broadside drives it forward and a glancing one lets it slip
/// past sideways.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Push {
    /// The pushed object.
    pub object: String,
    /// The pushing tool (a graspable object).
    pub tool: String,
    /// Ends of the head segment in the tool frame.
    pub head: [[f64; 3]; 2],
    /// Capsule radius (head half-depth plus the object's radius), metres.
    pub radius: f64,
    /// Largest height of the tool above its resting height that still touches, metres.
    pub max_height: f64,
    /// Where the object counts as collected, if anywhere.
    pub into: Option<Receptacle>,
}

/// Pose of `tool` if a gripper holds it with its frame within `max_height` of its resting
/// height, i.e. it is in contact with the table.
fn touching(world: &World, tool: &str, max_height: f64) -> Option<Pose> {
    let o = world.objects.get(tool)?;
    let dz = o.pose.translation.vector.z - o.rest_z;
    (!o.holders.is_empty() && dz.abs() <= max_height).then_some(o.pose)
}

/// Applies every wipe and push rule for the current step (after held objects moved).
pub(crate) fn update(world: &mut World) {
    update_wipes(world);
    update_pushes(world);
}

fn update_wipes(world: &mut World) {
    let mut wiped = Vec::new();
    for (i, w) in world.wipes.iter().enumerate() {
        if w.wiped {
            continue;
        }
        let (Some(tool), Some(mark)) = (
            touching(world, &w.tool, w.max_height),
            world.object_pose(&w.mark),
        ) else {
            continue;
        };
        if (tool.translation.vector - mark.translation.vector)
            .xy()
            .norm()
            <= w.radius
        {
            wiped.push(i);
        }
    }
    for i in wiped {
        if let Some(w) = world.wipes.get_mut(i) {
            tracing::debug!(mark = %w.mark, t = world.t, "wiped");
            w.wiped = true;
        }
    }
}

/// The point of segment `a`–`b` closest to `p`, in the table plane.
fn closest_on_segment(a: Vector2<f64>, b: Vector2<f64>, p: Vector2<f64>) -> Vector2<f64> {
    let ab = b - a;
    let l2 = ab.norm_squared();
    if l2 <= f64::EPSILON {
        return a;
    }
    a + ab * ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
}

fn update_pushes(world: &mut World) {
    let mut moves = Vec::new();
    for p in &world.pushes {
        let Some(tool) = touching(world, &p.tool, p.max_height) else {
            continue;
        };
        let Some(obj) = world.objects.get(&p.object) else {
            continue;
        };
        // Held or collected objects are out of the broom's reach.
        if !obj.holders.is_empty() || obj.support.is_some() {
            continue;
        }
        let [a, b] = p
            .head
            .map(|h| (tool * Point3::from(Vector3::from(h))).coords.xy());
        let here = obj.pose.translation.vector;
        let c = closest_on_segment(a, b, here.xy());
        let d = here.xy() - c;
        if d.norm() >= p.radius {
            continue;
        }
        // Straight under the head: push along the tool's forward axis.
        let dir = if d.norm() > 1e-9 {
            d / d.norm()
        } else {
            (tool.rotation * Vector3::x()).xy().normalize()
        };
        let to = c + dir * p.radius;
        moves.push((p.object.clone(), to, p.into.clone()));
    }
    for (name, to, into) in moves {
        let before = world.object_pose(&name);
        let Some(obj) = world.objects.get_mut(&name) else {
            continue;
        };
        obj.pose.translation.vector.x = to.x;
        obj.pose.translation.vector.y = to.y;
        let after = obj.pose;
        let (Some(before), Some(r)) = (before, into) else {
            continue;
        };
        let Some(support) = world.objects.get(&r.support) else {
            continue;
        };
        let sp = support.pose;
        let level = (sp.translation.vector.z - support.rest_z).abs() <= r.max_height;
        let local = |q: &Pose| sp.inverse_transform_point(&Point3::from(q.translation.vector));
        let (b, a) = (local(&before).coords, local(&after).coords);
        // Only through the open side: the walls stop anything else.
        if level && !r.contains(&b) && b.x >= r.max[0] && r.contains(&a) {
            tracing::debug!(object = %name, into = %r.support, t = world.t, "collected");
            if let Some(obj) = world.objects.get_mut(&name) {
                obj.support = Some((r.support.clone(), sp.inv_mul(&after)));
            }
        }
    }
}

/// Whether every wipe mark of the world has been wiped (false if there are none).
pub fn all_wiped(world: &World) -> bool {
    !world.wipes.is_empty() && world.wipes.iter().all(|w| w.wiped)
}
