#![allow(clippy::unwrap_used)]
//! Synthetic demonstrations for trainer tests: keyframed end-effector motions (min-jerk),
//! grippers, and objects that become rigidly attached while grasped. Independent of
//! `dynamac-sim` so the trainer's tests pin the algorithm, not the simulator.
#![allow(dead_code)]

use std::collections::BTreeMap;

use dynamac_core::pose::{self, Pose};
use dynamac_core::{ArmTrack, Dataset, Demonstration, PoseTrack, ScalarTrack};
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const OPEN: f64 = 0.08;
pub const RATE: f64 = 100.0;

/// Top-down gripper orientation with a yaw.
pub fn down(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

pub fn p(x: f64, y: f64, z: f64, q: UnitQuaternion<f64>) -> Pose {
    pose::pose(Vector3::new(x, y, z), q)
}

fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

fn interp(a: &Pose, b: &Pose, s: f64) -> Pose {
    let s = min_jerk(s);
    let t = a.translation.vector.lerp(&b.translation.vector, s);
    pose::pose(t, a.rotation.slerp(&b.rotation, s))
}

/// A keyframed arm: (time, pose, gripper opening).
pub struct Keys(pub Vec<(f64, Pose, f64)>);

impl Keys {
    pub fn at(&self, t: f64) -> (Pose, f64) {
        let k = &self.0;
        if t <= k[0].0 {
            return (k[0].1, k[0].2);
        }
        for w in k.windows(2) {
            if t <= w[1].0 {
                let s = (t - w[0].0) / (w[1].0 - w[0].0);
                let g = w[0].2 + (w[1].2 - w[0].2) * s.clamp(0.0, 1.0);
                return (interp(&w[0].1, &w[1].1, s), g);
            }
        }
        let l = k.last().expect("keys");
        (l.1, l.2)
    }
    pub fn end(&self) -> f64 {
        self.0.last().expect("keys").0
    }
}

fn gauss(rng: &mut ChaCha8Rng, s: f64) -> f64 {
    Normal::new(0.0, s).expect("std").sample(rng)
}

/// Noise on a grasp: position (m) and rotation (rad) std.
pub fn jitter(rng: &mut ChaCha8Rng, sp: f64, sr: f64) -> Pose {
    let q = UnitQuaternion::from_scaled_axis(Vector3::new(
        gauss(rng, sr),
        gauss(rng, sr),
        gauss(rng, sr),
    ));
    pose::pose(
        Vector3::new(gauss(rng, sp), gauss(rng, sp), gauss(rng, sp)),
        q,
    )
}

/// Unimanual pick-and-place: `cube` at a random pose is grasped (with `grasp_noise` m of
/// offset), carried to a random `goal` frame and released; the arm retreats. Returns the demo.
pub fn pick_place(rng: &mut ChaCha8Rng, grasp_noise: f64) -> Demonstration {
    let cube = p(
        rng.random_range(0.3..0.6),
        rng.random_range(-0.2..0.2),
        0.02,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.6..0.6)),
    );
    let goal = p(
        rng.random_range(0.3..0.6),
        rng.random_range(-0.35..0.35),
        0.02,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.6..0.6)),
    );
    pick_place_in(rng, cube, goal, grasp_noise)
}

pub fn pick_place_in(
    rng: &mut ChaCha8Rng,
    cube: Pose,
    goal: Pose,
    grasp_noise: f64,
) -> Demonstration {
    pick_place_yaw(rng, cube, goal, grasp_noise, 0.0)
}

/// As [`pick_place_in`], grasping the cube turned by `grasp_yaw` about its vertical axis (a
/// person grasping a symmetric object at whichever side is convenient).
pub fn pick_place_yaw(
    rng: &mut ChaCha8Rng,
    cube: Pose,
    goal: Pose,
    grasp_noise: f64,
    grasp_yaw: f64,
) -> Demonstration {
    let start = p(0.35 + gauss(rng, 0.01), gauss(rng, 0.01), 0.45, down(0.0));
    pick_place_from(rng, start, cube, goal, grasp_noise, grasp_yaw)
}

/// As [`pick_place_yaw`], starting exactly at `start` (a robot that starts every demo at its
/// home pose).
pub fn pick_place_from(
    rng: &mut ChaCha8Rng,
    start: Pose,
    cube: Pose,
    goal: Pose,
    grasp_noise: f64,
    grasp_yaw: f64,
) -> Demonstration {
    // Grasp: top-down in the cube's frame, with a small human-like offset.
    let rel = p(0.0, 0.0, 0.0, down(grasp_yaw)) * jitter(rng, grasp_noise, grasp_noise * 5.0);
    let grasp = cube * rel;
    let above =
        |x: &Pose, h: f64| pose::pose(x.translation.vector + Vector3::new(0.0, 0.0, h), x.rotation);
    let place = goal * rel;
    let j = |rng: &mut ChaCha8Rng, d: f64| d * (1.0 + rng.random_range(-0.15..0.15));
    let mut t = 0.0;
    let mut keys = vec![(t, start, OPEN)];
    t += j(rng, 1.5);
    keys.push((t, above(&grasp, 0.1), OPEN));
    t += j(rng, 1.0);
    keys.push((t, grasp, OPEN));
    t += 0.3;
    keys.push((t, grasp, OPEN));
    let t_close = t;
    t += 0.4;
    keys.push((t, grasp, 0.0));
    t += 0.3;
    keys.push((t, grasp, 0.0));
    t += j(rng, 1.0);
    keys.push((t, above(&grasp, 0.12), 0.0));
    t += j(rng, 1.5);
    keys.push((t, above(&place, 0.12), 0.0));
    t += j(rng, 1.0);
    keys.push((t, place, 0.0));
    t += 0.3;
    keys.push((t, place, 0.0));
    let t_open = t;
    t += 0.4;
    keys.push((t, place, OPEN));
    t += 0.3;
    keys.push((t, place, OPEN));
    t += j(rng, 1.0);
    keys.push((t, above(&place, 0.15), OPEN));
    t += 0.5;
    keys.push((t, above(&place, 0.15), OPEN));
    let keys = Keys(keys);
    let attach = t_close + 0.2;
    let detach = t_open + 0.2;
    let n = (keys.end() * RATE) as usize + 1;
    let ts: Vec<f64> = (0..n).map(|i| i as f64 / RATE).collect();
    let mut ee = Vec::new();
    let mut g = Vec::new();
    let mut cube_track = Vec::new();
    let mut held_rel = None;
    let mut cube_now = cube;
    for &x in &ts {
        let (e, o) = keys.at(x);
        if x >= attach && x < detach {
            let r = *held_rel.get_or_insert_with(|| e.inv_mul(&cube_now));
            cube_now = e * r;
        } else if x >= detach {
            held_rel = None;
        }
        ee.push(e);
        g.push(o);
        cube_track.push(cube_now);
    }
    let mut arms = BTreeMap::new();
    arms.insert(
        "arm".into(),
        ArmTrack {
            ee: PoseTrack::new("ee", ts.clone(), ee).expect("ee"),
            gripper: ScalarTrack {
                t: ts.clone(),
                v: g,
            },
        },
    );
    let mut frames = BTreeMap::new();
    frames.insert(
        "cube".into(),
        PoseTrack::new("cube", ts.clone(), cube_track).expect("cube"),
    );
    frames.insert(
        "goal".into(),
        PoseTrack::new("goal", ts.clone(), vec![goal; n]).expect("goal"),
    );
    // A distractor the task does not depend on.
    let distractor = p(
        rng.random_range(0.2..0.7),
        rng.random_range(-0.4..0.4),
        0.0,
        UnitQuaternion::identity(),
    );
    frames.insert(
        "distractor".into(),
        PoseTrack::new("d", ts.clone(), vec![distractor; n]).expect("d"),
    );
    Demonstration {
        arms,
        frames,
        ground_truth: None,
    }
}

/// Bimanual handover at a random point: left picks `cube`, carries it to a random handover
/// point, right approaches relative to the left gripper, grasps, left releases and retreats,
/// right carries the cube away.
pub fn handover(rng: &mut ChaCha8Rng, grasp_noise: f64) -> Demonstration {
    let cube = p(
        rng.random_range(0.3..0.5),
        rng.random_range(0.15..0.35),
        0.02,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.5..0.5)),
    );
    let hand = Vector3::new(
        0.45 + rng.random_range(-0.1..0.1),
        rng.random_range(-0.1..0.1),
        0.3 + rng.random_range(-0.08..0.08),
    );
    let side = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let l_start = p(0.3 + gauss(rng, 0.01), 0.3, 0.4, down(0.0));
    let r_start = p(0.3 + gauss(rng, 0.01), -0.3, 0.4, down(0.0));
    let rel = p(0.0, 0.0, 0.0, down(0.0)) * jitter(rng, grasp_noise, grasp_noise * 5.0);
    let grasp = cube * rel;
    let above =
        |x: &Pose, h: f64| pose::pose(x.translation.vector + Vector3::new(0.0, 0.0, h), x.rotation);
    let l_hand = pose::pose(hand, side);
    // Right grasps the cube from below the left gripper: a fixed offset in the left EE frame.
    let r_rel = p(
        0.0,
        0.0,
        0.06,
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    ) * jitter(rng, grasp_noise, grasp_noise * 5.0);
    let r_hand = l_hand * r_rel;
    let r_pre = l_hand * p(0.0, 0.0, 0.15, r_rel.rotation);
    let j = |rng: &mut ChaCha8Rng, d: f64| d * (1.0 + rng.random_range(-0.15..0.15));
    let mut t = 0.0;
    let mut lk = vec![(t, l_start, OPEN)];
    t += j(rng, 1.5);
    lk.push((t, above(&grasp, 0.1), OPEN));
    t += j(rng, 1.0);
    lk.push((t, grasp, OPEN));
    t += 0.3;
    lk.push((t, grasp, OPEN));
    let l_close = t;
    t += 0.4;
    lk.push((t, grasp, 0.0));
    t += j(rng, 2.0);
    lk.push((t, l_hand, 0.0));
    let t_arrive = t;
    // Right: waits, then approaches the left gripper, grasps.
    let mut rk = vec![(0.0, r_start, OPEN), (t_arrive - 1.0, r_start, OPEN)];
    let mut tr = t_arrive + j(rng, 1.0);
    rk.push((tr, r_pre, OPEN));
    tr += j(rng, 1.0);
    rk.push((tr, r_hand, OPEN));
    tr += 0.3;
    rk.push((tr, r_hand, OPEN));
    let r_close = tr;
    tr += 0.4;
    rk.push((tr, r_hand, 0.0));
    tr += 0.3;
    rk.push((tr, r_hand, 0.0));
    // Left releases after the right closed, retreats.
    let mut tl = tr;
    lk.push((tl, l_hand, 0.0));
    let l_open = tl;
    tl += 0.4;
    lk.push((tl, l_hand, OPEN));
    tl += j(rng, 1.0);
    lk.push((
        tl,
        pose::pose(hand + Vector3::new(-0.1, 0.15, 0.05), side),
        OPEN,
    ));
    tl += 1.5;
    lk.push((
        tl,
        pose::pose(hand + Vector3::new(-0.1, 0.15, 0.05), side),
        OPEN,
    ));
    // Right carries the cube away after the left let go.
    tr = l_open + 0.5;
    rk.push((tr, r_hand, 0.0));
    tr += j(rng, 1.5);
    let away = pose::pose(
        r_hand.translation.vector + Vector3::new(0.0, -0.25, 0.05),
        r_hand.rotation,
    );
    rk.push((tr, away, 0.0));
    rk.push((tl.max(tr) + 0.3, away, 0.0));
    lk.push((
        tl.max(tr) + 0.3,
        pose::pose(hand + Vector3::new(-0.1, 0.15, 0.05), side),
        OPEN,
    ));
    let (lk, rk) = (Keys(lk), Keys(rk));
    let end = lk.end().max(rk.end());
    let n = (end * RATE) as usize + 1;
    let ts: Vec<f64> = (0..n).map(|i| i as f64 / RATE).collect();
    let (mut le, mut lg, mut re, mut rg, mut ct) = (vec![], vec![], vec![], vec![], vec![]);
    let mut cube_now = cube;
    let mut held: Option<(bool, Pose)> = None;
    for &x in &ts {
        let (l, lo) = lk.at(x);
        let (r, ro) = rk.at(x);
        // Left holds from l_close+0.2 until the right has it (r_close+0.2); then the right.
        let holder_left = x >= l_close + 0.2 && x < r_close + 0.2;
        let holder_right = x >= r_close + 0.2;
        if holder_left {
            let rel = match held {
                Some((true, r)) => r,
                _ => l.inv_mul(&cube_now),
            };
            held = Some((true, rel));
            cube_now = l * rel;
        } else if holder_right {
            let rel = match held {
                Some((false, r)) => r,
                _ => r.inv_mul(&cube_now),
            };
            held = Some((false, rel));
            cube_now = r * rel;
        }
        le.push(l);
        lg.push(lo);
        re.push(r);
        rg.push(ro);
        ct.push(cube_now);
    }
    let mut arms = BTreeMap::new();
    arms.insert(
        "left".into(),
        ArmTrack {
            ee: PoseTrack::new("l", ts.clone(), le).expect("l"),
            gripper: ScalarTrack {
                t: ts.clone(),
                v: lg,
            },
        },
    );
    arms.insert(
        "right".into(),
        ArmTrack {
            ee: PoseTrack::new("r", ts.clone(), re).expect("r"),
            gripper: ScalarTrack {
                t: ts.clone(),
                v: rg,
            },
        },
    );
    let mut frames = BTreeMap::new();
    frames.insert(
        "cube".into(),
        PoseTrack::new("cube", ts.clone(), ct).expect("cube"),
    );
    Demonstration {
        arms,
        frames,
        ground_truth: None,
    }
}

pub fn dataset(
    task: &str,
    n: usize,
    seed: u64,
    f: impl Fn(&mut ChaCha8Rng) -> Demonstration,
) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Dataset {
        task: task.into(),
        rate_hz: 20.0,
        demos: (0..n).map(|_| f(&mut rng)).collect(),
    }
}

/// A minimal kinematic world for closed-loop checks: the end-effector moves towards the
/// command at up to `speed` m/s; a cube is attached when the gripper closes within 2 cm of it
/// and released when it opens.
pub struct MiniWorld {
    pub ee: Pose,
    pub cube: Pose,
    pub held: Option<Pose>,
    pub speed: f64,
}

impl MiniWorld {
    pub fn step(&mut self, target: &Pose, gripper: f64, dt: f64) {
        let d = target.translation.vector - self.ee.translation.vector;
        let max = self.speed * dt;
        let step = if d.norm() > max {
            d * (max / d.norm())
        } else {
            d
        };
        let q = self.ee.rotation.slerp(&target.rotation, 0.5);
        self.ee = pose::pose(self.ee.translation.vector + step, q);
        match self.held {
            Some(rel) if gripper > 0.04 => {
                self.cube = self.ee * rel;
                self.held = None;
            }
            Some(rel) => self.cube = self.ee * rel,
            None if gripper < 0.04
                && (self.ee.translation.vector - self.cube.translation.vector).norm() < 0.02 =>
            {
                self.held = Some(self.ee.inv_mul(&self.cube));
            }
            None => {}
        }
    }
}
