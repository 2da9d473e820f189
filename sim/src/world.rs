//! The kinematic world: floating parallel-jaw grippers tracking commanded end-effector poses
//! through a rate-limited Cartesian controller, rigid and articulated objects with grasp
//! sites, and grasping by proximity.
//!
//! Why kinematic: DynaBench measures how a policy copes with moving frames and a moving
//! partner arm, not contact dynamics. A controller with velocity and acceleration limits is
//! enough to make commands physically plausible (no teleporting arms), and proximity grasps
//! make success depend on the same precision a real gripper needs.

use std::collections::BTreeMap;

use dynamac_core::Pose;
use dynamac_core::pose::distance;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::agent::{ArmCommand, Command, GRIPPER_CLOSE_THRESHOLD, GRIPPER_OPEN, Observation};
use crate::geometry::{Aabb, interpolate, rz, z_axis_angle};

/// Physics step, seconds (demos are recorded at this rate, 100 Hz).
pub const DT: f64 = 0.01;
/// Physics steps per control step: agents act at 20 Hz and commands are held in between.
pub const CONTROL_EVERY: usize = 5;
/// Control period, seconds.
pub const CONTROL_DT: f64 = DT * CONTROL_EVERY as f64;

/// Limits and gains of the Cartesian controller and the gripper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// Maximum linear speed, m/s.
    pub max_speed: f64,
    /// Maximum linear acceleration, m/s².
    pub max_accel: f64,
    /// Maximum angular speed, rad/s.
    pub max_ang_speed: f64,
    /// Maximum angular acceleration, rad/s².
    pub max_ang_accel: f64,
    /// Proportional gain on position error, 1/s. At 4/s the deceleration it asks for at
    /// full speed equals `max_accel`, so the arm does not overshoot.
    pub gain: f64,
    /// Proportional gain on orientation error, 1/s.
    pub ang_gain: f64,
    /// Gripper finger speed, m/s (closing from open takes 0.4 s).
    pub gripper_speed: f64,
    /// Grasp tolerance on position, metres.
    pub grasp_pos_tol: f64,
    /// Grasp tolerance on orientation, radians.
    pub grasp_rot_tol: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_speed: 0.5,
            max_accel: 2.0,
            max_ang_speed: 2.0,
            max_ang_accel: 8.0,
            gain: 4.0,
            ang_gain: 6.0,
            gripper_speed: 0.2,
            grasp_pos_tol: 0.015,
            grasp_rot_tol: 0.35,
        }
    }
}

/// One floating gripper.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    /// Arm name (`left`, `right` or `arm`).
    pub name: String,
    /// Actual end-effector pose.
    pub pose: Pose,
    /// Actual gripper opening, metres.
    pub opening: f64,
    /// Commanded gripper opening, metres.
    pub gripper_cmd: f64,
    /// Workspace the commanded target is clamped to.
    pub bounds: Aabb,
    /// External perturbation added to the commanded position (DynaBench PerturbArm).
    pub offset: Vector3<f64>,
    /// The object this gripper holds.
    pub holding: Option<String>,
    lin_vel: Vector3<f64>,
    ang_vel: Vector3<f64>,
    ref_from: Pose,
    ref_to: Pose,
    ref_elapsed: f64,
    /// Seconds over which the current command is interpolated.
    ref_period: f64,
    ff_lin: Vector3<f64>,
    ff_ang: Vector3<f64>,
}

impl Arm {
    /// An arm at rest at `home` with the gripper open.
    pub fn new(name: &str, home: Pose, bounds: Aabb) -> Self {
        Self {
            name: name.to_string(),
            pose: home,
            opening: GRIPPER_OPEN,
            gripper_cmd: GRIPPER_OPEN,
            bounds,
            offset: Vector3::zeros(),
            holding: None,
            lin_vel: Vector3::zeros(),
            ang_vel: Vector3::zeros(),
            ref_from: home,
            ref_to: home,
            ref_elapsed: CONTROL_DT,
            ref_period: CONTROL_DT,
            ff_lin: Vector3::zeros(),
            ff_ang: Vector3::zeros(),
        }
    }

    /// The reference the controller tracks now: commands are interpolated over one control
    /// period (first-order hold), so the arm moves smoothly between 20 Hz commands.
    fn reference(&self) -> Pose {
        let s = (self.ref_elapsed / self.ref_period).min(1.0);
        interpolate(&self.ref_from, &self.ref_to, s)
    }

    fn set_command(&mut self, cmd: &ArmCommand, limits: &Limits, period: f64) {
        let mut target = cmd.target;
        target.translation.vector = self.bounds.clamp(&target.translation.vector);
        let from = self.reference();
        let ff_lin = (target.translation.vector - from.translation.vector) / period;
        let ff_ang = (target.rotation * from.rotation.inverse()).scaled_axis() / period;
        self.ff_lin = ff_lin.cap_magnitude(limits.max_speed);
        self.ff_ang = ff_ang.cap_magnitude(limits.max_ang_speed);
        self.ref_from = from;
        self.ref_to = target;
        self.ref_elapsed = 0.0;
        self.ref_period = period;
        self.gripper_cmd = cmd.gripper.clamp(0.0, GRIPPER_OPEN);
    }

    fn control(&mut self, limits: &Limits) {
        let reference = self.reference();
        let moving = self.ref_elapsed < self.ref_period;
        self.ref_elapsed += DT;
        let (ff_lin, ff_ang) = if moving {
            (self.ff_lin, self.ff_ang)
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let e = reference.translation.vector + self.offset - self.pose.translation.vector;
        let v_des = (ff_lin + e * limits.gain).cap_magnitude(limits.max_speed);
        self.lin_vel += (v_des - self.lin_vel).cap_magnitude(limits.max_accel * DT);
        self.pose.translation.vector += self.lin_vel * DT;

        let er = (reference.rotation * self.pose.rotation.inverse()).scaled_axis();
        let w_des = (ff_ang + er * limits.ang_gain).cap_magnitude(limits.max_ang_speed);
        self.ang_vel += (w_des - self.ang_vel).cap_magnitude(limits.max_ang_accel * DT);
        let dq = UnitQuaternion::from_scaled_axis(self.ang_vel * DT);
        self.pose.rotation = UnitQuaternion::new_normalize((dq * self.pose.rotation).into_inner());
    }
}

/// Rotational symmetry of a grasp site about its z axis: a parallel-jaw grasp of a cube face
/// works at four angles, of a round cup at any.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Symmetry {
    /// Only the site's own orientation.
    None,
    /// `n`-fold about the site z axis.
    Fold(u32),
    /// Any rotation about the site z axis (only the z axis must align).
    Axial,
}

/// Where the end-effector must be to grasp an object, relative to the object (or to its
/// articulated link).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Site {
    /// Site pose in the object (or link) frame.
    pub local: Pose,
    /// Rotational symmetry.
    pub symmetry: Symmetry,
    /// Whether `local` is relative to the articulated link rather than the base.
    pub on_link: bool,
}

impl Site {
    /// A site on the object itself.
    pub fn new(local: Pose, symmetry: Symmetry) -> Self {
        Self {
            local,
            symmetry,
            on_link: false,
        }
    }

    /// Position and orientation error of `ee` from this site placed at `frame`, taking the
    /// symmetry into account.
    pub fn error(&self, frame: &Pose, ee: &Pose) -> (f64, f64) {
        let site = frame * self.local;
        let (dp, dr) = distance(&site, ee);
        let dr = match self.symmetry {
            Symmetry::None => dr,
            Symmetry::Axial => z_axis_angle(&site.rotation, &ee.rotation),
            Symmetry::Fold(n) => (0..n.max(1))
                .map(|k| {
                    let alt = site
                        * Pose::from_parts(
                            nalgebra::Translation3::identity(),
                            rz(std::f64::consts::TAU * f64::from(k) / f64::from(n.max(1))),
                        );
                    distance(&alt, ee).1
                })
                .fold(f64::INFINITY, f64::min),
        };
        (dp, dr)
    }
}

/// The one joint of an articulated object; the link's pose is a function of `q`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Joint {
    /// A hinge about the z axis of `hinge` (relative to the base); the link sits at
    /// `link_at_zero` in the hinge frame when `q = 0`.
    Revolute {
        /// Hinge frame in the base frame.
        hinge: Pose,
        /// Link frame in the hinge frame at `q = 0`.
        link_at_zero: Pose,
        /// Joint limits, radians.
        limits: (f64, f64),
    },
    /// A slide along `axis` (base frame, unit); the link sits at `link_at_zero` in the base
    /// frame when `q = 0`.
    Prismatic {
        /// Slide direction in the base frame.
        axis: Vector3<f64>,
        /// Link frame in the base frame at `q = 0`.
        link_at_zero: Pose,
        /// Joint limits, metres.
        limits: (f64, f64),
    },
}

/// An articulated part: joint, joint value and the frame name of the moving link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Articulation {
    /// The joint.
    pub joint: Joint,
    /// Joint value.
    pub q: f64,
    /// Frame name of the link (reported in observations).
    pub link: String,
}

impl Articulation {
    /// The link pose for the base at `base` and joint value `q`.
    pub fn link_pose(&self, base: &Pose, q: f64) -> Pose {
        match &self.joint {
            Joint::Revolute {
                hinge,
                link_at_zero,
                ..
            } => {
                base * hinge
                    * Pose::from_parts(nalgebra::Translation3::identity(), rz(q))
                    * link_at_zero
            }
            Joint::Prismatic {
                axis, link_at_zero, ..
            } => {
                let shift = nalgebra::Translation3::from(axis * q);
                base * Pose::from_parts(shift, UnitQuaternion::identity()) * link_at_zero
            }
        }
    }

    /// The joint value whose link position is closest to `p` (world): the end-effector
    /// "projected onto the joint".
    pub fn project(&self, base: &Pose, p: &Vector3<f64>) -> f64 {
        match &self.joint {
            Joint::Revolute {
                hinge,
                link_at_zero,
                limits,
            } => {
                let h = base * hinge;
                let local = h.inverse_transform_point(&nalgebra::Point3::from(*p));
                let l0 = link_at_zero.translation.vector;
                let phi = local.y.atan2(local.x) - l0.y.atan2(l0.x);
                let phi = (phi + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                phi.clamp(limits.0, limits.1)
            }
            Joint::Prismatic {
                axis,
                link_at_zero,
                limits,
            } => {
                let local = base
                    .inverse_transform_point(&nalgebra::Point3::from(*p))
                    .coords;
                axis.dot(&(local - link_at_zero.translation.vector))
                    .clamp(limits.0, limits.1)
            }
        }
    }
}

/// A grasp in progress: which arm, and the held frame's pose in the end-effector frame
/// (kept from the moment of grasp, so grasp imprecision carries into the task).
#[derive(Debug, Clone, PartialEq)]
pub struct Hold {
    /// Arm name.
    pub arm: String,
    /// Held frame (object, or its link) in the end-effector frame.
    pub rel: Pose,
}

/// A rigid or articulated object.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Frame name.
    pub name: String,
    /// Pose (of the base, for articulated objects).
    pub pose: Pose,
    /// Grasp sites.
    pub sites: Vec<Site>,
    /// Width between the jaws when grasped; the gripper cannot close further.
    pub grip_width: f64,
    /// Height of the object frame when resting on the table; released objects drop to it.
    pub rest_z: f64,
    /// The joint, for articulated objects (which are never carried, only moved along it).
    pub articulation: Option<Articulation>,
    /// Support: resting on another object (name, own pose in the support's frame).
    pub support: Option<(String, Pose)>,
    /// Grippers holding it.
    pub holders: Vec<Hold>,
}

impl Object {
    /// A rigid object resting at `pose`.
    pub fn rigid(name: &str, pose: Pose, sites: Vec<Site>, grip_width: f64) -> Self {
        Self {
            name: name.to_string(),
            rest_z: pose.translation.vector.z,
            pose,
            sites,
            grip_width,
            articulation: None,
            support: None,
            holders: Vec::new(),
        }
    }

    /// An articulated object with its base at `pose`, grasped by sites on its link.
    pub fn articulated(
        name: &str,
        pose: Pose,
        articulation: Articulation,
        sites: Vec<Site>,
        grip_width: f64,
    ) -> Self {
        Self {
            name: name.to_string(),
            rest_z: pose.translation.vector.z,
            pose,
            sites,
            grip_width,
            articulation: Some(articulation),
            support: None,
            holders: Vec::new(),
        }
    }

    /// The frame a site or hold refers to: the link for articulated objects, else the object.
    pub fn grasp_frame(&self) -> Pose {
        match &self.articulation {
            Some(a) => a.link_pose(&self.pose, a.q),
            None => self.pose,
        }
    }

    fn site_frame(&self, site: &Site) -> Pose {
        if site.on_link {
            self.grasp_frame()
        } else {
            self.pose
        }
    }
}

/// A place a released object settles into: `object` released within tolerance of
/// `support * local` rests on `support` (and moves with it) at its actual released pose.
/// The support is any frame: an object, or an articulated link such as a drawer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Seat {
    /// The object that can be seated.
    pub object: String,
    /// The supporting frame (object or articulated link).
    pub support: String,
    /// The seated pose in the support frame.
    pub local: Pose,
    /// Capture tolerance on position, metres.
    pub pos_tol: f64,
    /// Capture tolerance on tilt (z-axis angle), radians.
    pub rot_tol: f64,
}

/// An attach or detach, for ground-truth grasp intervals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspEvent {
    /// Time, seconds.
    pub t: f64,
    /// Arm.
    pub arm: String,
    /// Object.
    pub object: String,
    /// `true` for grasp, `false` for release.
    pub attached: bool,
}

/// The whole scene.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Time since the episode started, seconds (`steps · DT`, free of summation drift).
    pub t: f64,
    /// Physics steps taken.
    pub steps: u64,
    /// Arms by name.
    pub arms: BTreeMap<String, Arm>,
    /// Objects by name.
    pub objects: BTreeMap<String, Object>,
    /// Where released objects can settle.
    pub seats: Vec<Seat>,
    /// Grasp history.
    pub events: Vec<GraspEvent>,
    /// Marks on the table a held tool clears by passing over them.
    pub wipes: Vec<crate::contact::Wipe>,
    /// Objects a held tool pushes across the table.
    pub pushes: Vec<crate::contact::Push>,
    /// Controller and grasp parameters.
    pub limits: Limits,
}

impl Default for World {
    fn default() -> Self {
        Self::new()
    }
}

impl World {
    /// An empty world.
    pub fn new() -> Self {
        Self {
            t: 0.0,
            steps: 0,
            arms: BTreeMap::new(),
            objects: BTreeMap::new(),
            seats: Vec::new(),
            events: Vec::new(),
            wipes: Vec::new(),
            pushes: Vec::new(),
            limits: Limits::default(),
        }
    }

    /// Adds an arm.
    pub fn add_arm(&mut self, arm: Arm) {
        self.arms.insert(arm.name.clone(), arm);
    }

    /// Adds an object.
    pub fn add_object(&mut self, object: Object) {
        self.objects.insert(object.name.clone(), object);
    }

    /// Applies an agent's command; non-finite or unknown-arm commands are ignored (logged),
    /// so a misbehaving policy cannot poison the state.
    pub fn command(&mut self, cmd: &Command) {
        self.command_over(cmd, CONTROL_DT);
    }

    /// Applies a command that is reached over `period` seconds instead of one control
    /// period: a robot's controller fed a setpoint stream (every physics step, `DT`) tracks
    /// each setpoint at once rather than over 50 ms. A period that is not positive and
    /// finite is one control period.
    pub fn command_over(&mut self, cmd: &Command, period: f64) {
        let period = if period > 0.0 && period.is_finite() {
            period
        } else {
            CONTROL_DT
        };
        for (name, c) in cmd {
            let finite = c.gripper.is_finite()
                && c.target.translation.vector.iter().all(|v| v.is_finite())
                && c.target.rotation.coords.iter().all(|v| v.is_finite());
            match self.arms.get_mut(name) {
                Some(arm) if finite => arm.set_command(c, &self.limits, period),
                Some(_) => tracing::warn!(arm = %name, "ignoring non-finite command"),
                None => tracing::warn!(arm = %name, "ignoring command for unknown arm"),
            }
        }
    }

    /// Advances one physics step.
    pub fn step(&mut self) {
        let limits = self.limits;
        for arm in self.arms.values_mut() {
            arm.control(&limits);
        }
        self.update_grippers();
        self.update_held();
        crate::contact::update(self);
        self.update_supported();
        self.steps += 1;
        self.t = self.steps as f64 * DT;
    }

    fn update_grippers(&mut self) {
        let names: Vec<String> = self.arms.keys().cloned().collect();
        for name in names {
            let Some(arm) = self.arms.get(&name) else {
                continue;
            };
            let closing = arm.gripper_cmd < GRIPPER_CLOSE_THRESHOLD;
            match (&arm.holding, closing) {
                (Some(obj), false) => {
                    let obj = obj.clone();
                    self.release(&name, &obj);
                }
                (None, true) => {
                    if let Some(obj) = self.grasp_candidate(arm) {
                        self.attach(&name, &obj);
                    }
                }
                _ => {}
            }
            let floor = self
                .arms
                .get(&name)
                .and_then(|a| a.holding.as_ref())
                .and_then(|o| self.objects.get(o))
                .map_or(0.0, |o| o.grip_width);
            let speed = self.limits.gripper_speed * DT;
            if let Some(arm) = self.arms.get_mut(&name) {
                let goal = arm.gripper_cmd.max(floor);
                arm.opening += (goal - arm.opening).clamp(-speed, speed);
            }
        }
    }

    /// The object whose site the closing gripper encloses, if any: the end-effector within
    /// tolerance of a site at the moment the jaws reach the object's width (a gripper that
    /// closed past it, on nothing, grasps nothing until it reopens).
    fn grasp_candidate(&self, arm: &Arm) -> Option<String> {
        let mut best: Option<(f64, String)> = None;
        for obj in self.objects.values() {
            // Contact happens when the closing jaws reach the object's width.
            if arm.opening > obj.grip_width + 0.002 || arm.opening < obj.grip_width - 0.005 {
                continue;
            }
            for site in &obj.sites {
                let (dp, dr) = site.error(&obj.site_frame(site), &arm.pose);
                if dp <= self.limits.grasp_pos_tol
                    && dr <= self.limits.grasp_rot_tol
                    && best.as_ref().is_none_or(|(d, _)| dp < *d)
                {
                    best = Some((dp, obj.name.clone()));
                }
            }
        }
        best.map(|(_, n)| n)
    }

    fn attach(&mut self, arm_name: &str, obj_name: &str) {
        let (Some(arm), Some(obj)) = (self.arms.get_mut(arm_name), self.objects.get_mut(obj_name))
        else {
            return;
        };
        let rel = arm.pose.inv_mul(&obj.grasp_frame());
        arm.holding = Some(obj_name.to_string());
        obj.holders.push(Hold {
            arm: arm_name.to_string(),
            rel,
        });
        obj.support = None;
        self.events.push(GraspEvent {
            t: self.t,
            arm: arm_name.to_string(),
            object: obj_name.to_string(),
            attached: true,
        });
        tracing::debug!(arm = arm_name, object = obj_name, t = self.t, "grasp");
    }

    fn release(&mut self, arm_name: &str, obj_name: &str) {
        if let Some(arm) = self.arms.get_mut(arm_name) {
            arm.holding = None;
        }
        let Some(obj) = self.objects.get_mut(obj_name) else {
            return;
        };
        obj.holders.retain(|h| h.arm != arm_name);
        self.events.push(GraspEvent {
            t: self.t,
            arm: arm_name.to_string(),
            object: obj_name.to_string(),
            attached: false,
        });
        tracing::debug!(arm = arm_name, object = obj_name, t = self.t, "release");
        if obj.holders.is_empty() && obj.articulation.is_none() {
            self.settle(obj_name);
        }
    }

    /// A released rigid object either seats on its support or drops to the table.
    fn settle(&mut self, obj_name: &str) {
        let Some(obj) = self.objects.get(obj_name) else {
            return;
        };
        let pose_now = obj.pose;
        let seated = self
            .seats
            .iter()
            .filter(|s| s.object == obj_name)
            .find_map(|s| {
                let support = self.frame(&s.support)?;
                let goal = support * s.local;
                let dp = (goal.translation.vector - pose_now.translation.vector).norm();
                let dr = z_axis_angle(&goal.rotation, &pose_now.rotation);
                (dp <= s.pos_tol && dr <= s.rot_tol)
                    .then(|| (s.support.clone(), support.inv_mul(&pose_now)))
            });
        let Some(obj) = self.objects.get_mut(obj_name) else {
            return;
        };
        match seated {
            Some(support) => obj.support = Some(support),
            None => {
                // No support below: it falls to the table (orientation kept).
                obj.pose.translation.vector.z = obj.rest_z;
            }
        }
    }

    /// Poses of `name` implied by each gripper holding it (they disagree when two arms pull
    /// a jointly held object apart, which tasks detect as tilting).
    pub fn implied_poses(&self, name: &str) -> Vec<(String, Pose)> {
        let Some(obj) = self.objects.get(name) else {
            return Vec::new();
        };
        obj.holders
            .iter()
            .filter_map(|h| {
                self.arms
                    .get(&h.arm)
                    .map(|a| (h.arm.clone(), a.pose * h.rel))
            })
            .collect()
    }

    fn update_held(&mut self) {
        let names: Vec<String> = self.objects.keys().cloned().collect();
        let mut slipped = Vec::new();
        for name in names {
            let implied = self.implied_poses(&name);
            if implied.is_empty() {
                continue;
            }
            let Some(obj) = self.objects.get_mut(&name) else {
                continue;
            };
            let mut mean = implied[0].1;
            for (k, (_, p)) in implied.iter().enumerate().skip(1) {
                mean = interpolate(&mean, p, 1.0 / (k as f64 + 1.0));
            }
            match obj.articulation.as_mut() {
                None => obj.pose = mean,
                Some(art) => {
                    let q = art.project(&obj.pose, &mean.translation.vector);
                    art.q = q;
                    let link = art.link_pose(&obj.pose, q);
                    for (arm, p) in &implied {
                        if (p.translation.vector - link.translation.vector).norm() > 0.05 {
                            slipped.push((arm.clone(), name.clone()));
                        }
                    }
                }
            }
        }
        for (arm, obj) in slipped {
            tracing::debug!(arm = %arm, object = %obj, "handle slipped out of the gripper");
            self.release(&arm, &obj);
        }
    }

    fn update_supported(&mut self) {
        // Two passes cover a support chain of depth two (a cup on a peg on a tray).
        for _ in 0..2 {
            let updates: Vec<(String, Pose)> = self
                .objects
                .values()
                .filter_map(|o| {
                    let (s, rel) = o.support.as_ref()?;
                    let sp = self.frame(s)?;
                    Some((o.name.clone(), sp * rel))
                })
                .collect();
            for (n, p) in updates {
                if let Some(o) = self.objects.get_mut(&n) {
                    o.pose = p;
                }
            }
        }
    }

    /// Whether any gripper holds `name`.
    pub fn is_held(&self, name: &str) -> bool {
        self.objects
            .get(name)
            .is_some_and(|o| !o.holders.is_empty())
    }

    /// Names of the arms holding `name`.
    pub fn holders(&self, name: &str) -> Vec<String> {
        self.objects.get(name).map_or_else(Vec::new, |o| {
            o.holders.iter().map(|h| h.arm.clone()).collect()
        })
    }

    /// Objects the environment may move: neither held nor resting on another object.
    pub fn free_objects(&self) -> Vec<String> {
        self.objects
            .values()
            .filter(|o| o.holders.is_empty() && o.support.is_none())
            .map(|o| o.name.clone())
            .collect()
    }

    /// Every named frame: objects, and articulated links.
    pub fn frames(&self) -> BTreeMap<String, Pose> {
        let mut f = BTreeMap::new();
        for o in self.objects.values() {
            f.insert(o.name.clone(), o.pose);
            if let Some(a) = &o.articulation {
                f.insert(a.link.clone(), a.link_pose(&o.pose, a.q));
            }
        }
        f
    }

    /// The pose of a named frame: an object, or an articulated link (a drawer carries
    /// what rests in it, so supports may be links).
    pub fn frame(&self, name: &str) -> Option<Pose> {
        if let Some(o) = self.objects.get(name) {
            return Some(o.pose);
        }
        self.objects.values().find_map(|o| {
            let a = o.articulation.as_ref()?;
            (a.link == name).then(|| a.link_pose(&o.pose, a.q))
        })
    }

    /// What an agent sees.
    pub fn observe(&self) -> Observation {
        Observation {
            t: self.t,
            ee: self.arms.iter().map(|(k, a)| (k.clone(), a.pose)).collect(),
            gripper: self
                .arms
                .iter()
                .map(|(k, a)| (k.clone(), a.opening))
                .collect(),
            frames: self.frames(),
        }
    }

    /// Pose of an object (base), if it exists.
    pub fn object_pose(&self, name: &str) -> Option<Pose> {
        self.objects.get(name).map(|o| o.pose)
    }

    /// End-effector pose of an arm, if it exists.
    pub fn ee(&self, arm: &str) -> Option<Pose> {
        self.arms.get(arm).map(|a| a.pose)
    }
}
