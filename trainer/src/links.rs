//! Kinematic-link analysis: is the end-effector rigidly tied to a frame during a skill?
//!
//! Two signals, both reported:
//! * **precision** (the paper's eq. 5): the stream's geometric-mean std `M_t` stays below
//!   τ_M for a sustained part of the skill. *Rule*: the longest run of consecutive steps with
//!   `M_t < τ_M` must cover at least `min_fraction` of the skill's steps; short pre-grasp
//!   dips (the approach converges onto the grasp pose for a few steps) do not.
//!   Depends on how repeatable grasps are across demos.
//! * **co-motion** (within each demo, independent of the number of demos): the
//!   end-effector→frame pose stays constant (within 2 cm / 0.1 rad, since a held object
//!   slides and turns a little in the hand, for 90 % of the skill's steps) while the
//!   end-effector travels. A link shows in a fraction of demos ≥ `co_motion_demos`.

use dynamac_core::pose::{self, Pose};
use serde::{Deserialize, Serialize};

use crate::config::{LinkConfig, LinkRule};

/// Evidence for or against a link of one frame in one skill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkEvidence {
    /// Smallest `M_t`.
    pub min_m: f64,
    /// Longest run of `M_t < τ_M` as a fraction of the skill.
    pub sustained_fraction: f64,
    /// The precision signal says linked (sustained low `M` while the frame moves).
    pub precision_link: bool,
    /// Fraction of demos in which the frame itself moved during the skill.
    pub frame_moving_fraction: f64,
    /// Fraction of demos in which the frame co-moved with the end-effector.
    pub co_motion_fraction: f64,
    /// The co-motion signal says linked.
    pub co_motion_link: bool,
    /// Decision under the configured rule (before human overrides).
    pub linked: bool,
    /// Linked because the previous skill's link persists: the jaws stayed closed and the local
    /// pose stays constant, though nothing travels (see [`persists`]).
    #[serde(default)]
    pub persisted: bool,
}

/// Whether, in one demo, the local pose stays put while the end-effector travels: for at least
/// `co_motion_steps` of the skill's steps it is within the tolerances of its median position
/// and middle orientation. Not *every* step: a skill boundary a step or two off the true grasp
/// or release (the jaws still opening while the arm lifts away) must not hide a link.
fn co_moves(local: &[Pose], ee_world: &[Pose], cfg: &LinkConfig) -> bool {
    let travel: f64 = ee_world
        .windows(2)
        .map(|w| pose::distance(&w[0], &w[1]).0)
        .sum();
    travel >= cfg.co_motion_min_travel && rigid(local, cfg)
}

/// Whether the local pose stays within the co-motion tolerances of its median for
/// `co_motion_steps` of the steps.
fn rigid(local: &[Pose], cfg: &LinkConfig) -> bool {
    if local.len() < 2 {
        return false;
    }
    let median = |k: usize| {
        let mut v: Vec<f64> = local.iter().map(|p| p.translation.vector[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let centre = nalgebra::Vector3::new(median(0), median(1), median(2));
    let mid = local[local.len() / 2].rotation;
    let within = local
        .iter()
        .filter(|p| {
            (p.translation.vector - centre).norm() <= cfg.co_motion_position
                && 2.0 * dynamac_core::quat::log_at(&mid, &p.rotation).norm()
                    <= cfg.co_motion_rotation
        })
        .count();
    within as f64 >= cfg.co_motion_steps * local.len() as f64
}

/// Whether a link of the previous skill persists into this one, in which nothing need travel
/// (an arm holding the pan still): the local pose stays constant in `co_motion_demos` of the
/// demos. The caller checks that the jaws stayed closed.
pub fn persists(local: &[Vec<Pose>], cfg: &LinkConfig) -> bool {
    let demos = local.len().max(1);
    let rigid = local.iter().filter(|l| rigid(l, cfg)).count();
    rigid as f64 / demos as f64 >= cfg.co_motion_demos
}

/// Whether the frame itself travels at least `min_travel` in the world during the skill.
fn moves(frame_world: &[Pose], min_travel: f64) -> bool {
    frame_world
        .windows(2)
        .map(|w| pose::distance(&w[0], &w[1]).0)
        .sum::<f64>()
        >= min_travel
}

/// Analyses one frame in one skill from its stream's `M_t` curve and the local, end-effector
/// and frame world poses of every demo (`[demo][step]`).
///
/// The precision signal only counts where the frame itself moves in (most) demos: a frame that
/// stays put while the end-effector moves cannot be rigidly tied to it, however precisely the
/// motion is placed relative to it (retreating straight up from a placed object gives a stream
/// as precise as carrying it, because both inherit the spread of the grasp).
pub fn analyse(
    m_curve: &[f64],
    local: &[Vec<Pose>],
    ee_world: &[Vec<Pose>],
    frame_world: &[Vec<Pose>],
    cfg: &LinkConfig,
) -> LinkEvidence {
    let n = m_curve.len().max(1);
    let mut best = 0usize;
    let mut run = 0usize;
    for m in m_curve {
        run = if *m < cfg.tau_m { run + 1 } else { 0 };
        best = best.max(run);
    }
    let sustained_fraction = best as f64 / n as f64;
    let demos = local.len().max(1);
    let moving = frame_world
        .iter()
        .filter(|f| moves(f, cfg.co_motion_min_travel))
        .count() as f64
        / demos as f64;
    let frame_moves = moving >= cfg.co_motion_demos;
    let precision_link = sustained_fraction >= cfg.min_fraction && frame_moves;
    let co = local
        .iter()
        .zip(ee_world)
        .filter(|(l, e)| co_moves(l, e, cfg))
        .count();
    let co_motion_fraction = co as f64 / demos as f64;
    let co_motion_link = co_motion_fraction >= cfg.co_motion_demos;
    let linked = match cfg.rule {
        LinkRule::Precision => precision_link,
        LinkRule::CoMotion => co_motion_link,
        LinkRule::Either => precision_link || co_motion_link,
    };
    let min_m = m_curve.iter().cloned().fold(f64::INFINITY, f64::min);
    LinkEvidence {
        min_m,
        sustained_fraction,
        precision_link,
        frame_moving_fraction: moving,
        co_motion_fraction,
        co_motion_link,
        linked,
        persisted: false,
    }
}
