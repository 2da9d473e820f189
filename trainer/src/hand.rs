//! The hand of a skill: which point rigidly attached to the end-effector a skill's streams
//! model, and which of its equivalent variants a demo or a run used.
//!
//! Two kinds of ambiguity make demos disagree although the person did the same thing:
//!
//! * **Open parallel jaws** look the same after half a turn about the approach axis. Reaching
//!   for a bottle from the side, a person rolls the wrist whichever way is shorter, so across
//!   demos the end-effector's orientation in the bottle frame falls into two clusters a half
//!   turn apart, and one Gaussian per step averages them into a grasp a quarter turn off.
//! * **While carrying**, how the object was grasped (which jaw variant, which of a round
//!   bottle's sides, a few millimetres of offset) changes the end-effector's pose in every
//!   frame, but not the object's. The skill is about the object — the bottle goes into the
//!   rack — so a carrying skill models the *carried object's* pose (the frame link analysis
//!   found rigidly attached), turned by the variant of its own symmetry that agrees best with
//!   the other demos; at run time the arm commands the end-effector pose that puts the object
//!   where the fused streams want it, through the grasp it actually has.
//!
//! Both are a constant offset `c` per skill and demo: the modelled pose is `ee · c`, every
//! frame sees that pose, the skill's virtual frame is it at the skill's start, and the policy
//! commands `target · c⁻¹`. Training picks each demo's variant to agree with demo 0 where the
//! skill ends (the goal; a wrist that turned the other way differs most on the way there); the
//! policy picks, when a skill starts, the variant that ends the skill with the least wrist
//! rotation, as the person did.

use dynamac_core::pose::{self, Pose};
use serde::{Deserialize, Serialize};

use crate::symmetry::{goal_start, variant};

/// What a skill's streams model.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Hand {
    /// The end-effector itself.
    #[default]
    EndEffector,
    /// Open jaws, the same after an n-fold turn about the end-effector's z (approach) axis.
    Jaws {
        /// n of the n-fold symmetry.
        fold: u32,
    },
    /// Closed jaws that carry nothing found linked: the offset of the previous skill, kept,
    /// because jaws cannot turn while closed (the variant chosen to grasp persists).
    Kept,
    /// The object held during the skill: its frame (linked in this skill) and its n-fold
    /// symmetry about its z axis (1: none).
    Carried {
        /// Object frame name.
        frame: String,
        /// n of the n-fold symmetry.
        symmetry: u32,
    },
}

impl Hand {
    /// What a skill models: the carried object (its frame and symmetry) when one is linked and
    /// carried-object streams are on; else, with symmetric jaws declared, open jaws if the
    /// skill starts open and the previous skill's turn kept if it starts closed; else the bare
    /// end-effector.
    pub fn for_skill(
        carried: Option<(&str, u32)>,
        jaw_symmetry: u32,
        starts_open: bool,
        first_skill: bool,
    ) -> Hand {
        match carried {
            Some((frame, symmetry)) => Hand::Carried {
                frame: frame.to_string(),
                symmetry,
            },
            None if jaw_symmetry > 1 && starts_open => Hand::Jaws { fold: jaw_symmetry },
            None if jaw_symmetry > 1 && !first_skill => Hand::Kept,
            None => Hand::EndEffector,
        }
    }

    /// Whether the skill models the end-effector unchanged.
    pub fn is_end_effector(&self) -> bool {
        matches!(self, Hand::EndEffector)
    }

    /// The equivalent offsets `c` (modelled pose = `ee · c`), given the carried object's pose
    /// (for [`Hand::Carried`]) and the end-effector's at the same instant. [`Hand::Kept`] has
    /// no choice of its own (the caller keeps the previous offset).
    pub fn offsets(&self, object: Option<&Pose>, ee: &Pose) -> Vec<Pose> {
        match self {
            Hand::EndEffector | Hand::Kept => vec![Pose::identity()],
            Hand::Jaws { fold } => (0..(*fold).max(1)).map(|v| variant(*fold, v)).collect(),
            Hand::Carried { symmetry, .. } => {
                // ee · c = object · turn  ⇒  c = ee⁻¹ · object · turn.
                let held = object.map_or_else(Pose::identity, |o| ee.inv_mul(o));
                (0..(*symmetry).max(1))
                    .map(|k| held * variant(*symmetry, k))
                    .collect()
            }
        }
    }

    /// A short description for reports (`end-effector`, `open jaws (2-fold)`,
    /// `carried bottle`).
    pub fn describe(&self) -> String {
        match self {
            Hand::EndEffector => "end-effector".into(),
            Hand::Jaws { fold } => format!("open jaws ({fold}-fold)"),
            Hand::Kept => "closed jaws (turn kept)".into(),
            Hand::Carried { frame, symmetry } if *symmetry > 1 => {
                format!("carried {frame} ({symmetry}-fold)")
            }
            Hand::Carried { frame, .. } => format!("carried {frame}"),
        }
    }
}

/// A frame that decides which variant a demo used: its world poses per demo and step over the
/// skill, and its own n-fold symmetry (1: none).
#[derive(Debug, Clone, Copy)]
pub struct Reference<'a> {
    /// `poses[demo][step]`.
    pub poses: &'a [Vec<Pose>],
    /// n-fold symmetry about the frame's z axis.
    pub symmetry: u32,
}

/// Mismatch of two local poses: position in units of 5 cm plus rotation angle.
fn mismatch(a: &Pose, b: &Pose) -> f64 {
    let (dp, dr) = pose::distance(a, b);
    dp / 0.05 + dr
}

/// Per demo, the offset among `candidates[demo]` whose modelled poses, seen from the
/// reference frames over the skill's last steps, agree best with demo 0's first candidate.
/// Symmetric reference frames count at their best-matching turn.
pub fn align(
    ee_world: &[Vec<Pose>],
    candidates: &[Vec<Pose>],
    references: &[Reference<'_>],
) -> Vec<Pose> {
    let Some(n_steps) = ee_world.first().map(Vec::len) else {
        return Vec::new();
    };
    let first = goal_start(n_steps);
    let local = |r: &Reference<'_>, demo: usize, step: usize, c: &Pose, turn: u32| {
        pose::to_local(
            &(r.poses[demo][step] * variant(r.symmetry, turn)),
            &(ee_world[demo][step] * c),
        )
    };
    let Some(c0) = candidates.first().and_then(|c| c.first()).copied() else {
        return Vec::new();
    };
    let reference: Vec<Vec<Pose>> = references
        .iter()
        .map(|r| (first..n_steps).map(|s| local(r, 0, s, &c0, 0)).collect())
        .collect();
    let cost = |demo: usize, c: &Pose| -> f64 {
        references
            .iter()
            .zip(&reference)
            .map(|(r, want)| {
                (0..r.symmetry.max(1))
                    .map(|turn| {
                        (first..n_steps)
                            .zip(want)
                            .map(|(s, w)| mismatch(&local(r, demo, s, c, turn), w))
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .sum()
    };
    candidates
        .iter()
        .enumerate()
        .map(|(demo, cs)| {
            if demo == 0 {
                return c0;
            }
            cs.iter()
                .copied()
                .min_by(|a, b| cost(demo, a).total_cmp(&cost(demo, b)))
                .unwrap_or_else(Pose::identity)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    fn rz(a: f64) -> Pose {
        Pose::from_parts(
            Vector3::zeros().into(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
        )
    }

    #[test]
    fn jaw_variants_are_found_from_the_goal() {
        // Demo 1 ends rolled by half a turn relative to demo 0 in the (world) reference.
        let goal = Pose::translation(0.5, 0.0, 0.1);
        let ee = vec![
            vec![Pose::identity(), goal],
            vec![Pose::identity(), goal * rz(3.0)],
        ];
        let world = vec![vec![Pose::identity(); 2]; 2];
        let hand = Hand::Jaws { fold: 2 };
        let cands: Vec<Vec<Pose>> = ee.iter().map(|e| hand.offsets(None, &e[0])).collect();
        let chosen = align(
            &ee,
            &cands,
            &[Reference {
                poses: &world,
                symmetry: 1,
            }],
        );
        let (_, dr) = pose::distance(&(ee[1][1] * chosen[1]), &goal);
        assert!(dr < 0.15, "aligned roll error {dr}");
        let (_, dr0) = pose::distance(&(ee[1][1] * Pose::identity()), &goal);
        assert!(dr0 > 2.9);
    }

    #[test]
    fn carried_offset_models_the_object() {
        let ee = Pose::translation(0.3, 0.1, 0.2) * rz(0.4);
        let object = Pose::translation(0.3, 0.1, 0.1) * rz(-1.0);
        let hand = Hand::Carried {
            frame: "bottle".into(),
            symmetry: 4,
        };
        let c = hand.offsets(Some(&object), &ee);
        assert_eq!(c.len(), 4);
        let (dp, dr) = pose::distance(&(ee * c[0]), &object);
        assert!(dp < 1e-12 && dr < 1e-12);
        let (dp, dr) = pose::distance(&(ee * c[1]), &(object * rz(std::f64::consts::FRAC_PI_2)));
        assert!(dp < 1e-12 && dr < 1e-12);
    }
}
