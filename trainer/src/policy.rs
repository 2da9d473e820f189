//! The policy runtime: what a robot links (this crate and `dynamac-core` only).
//!
//! Each control step, for the current skill and step, every selected frame's local Gaussian is
//! moved into the world by the frame's *current* pose (objects and the other arm as observed
//! now; virtual frames as the arm's own end-effector when the skill started) and the streams
//! are fused by the Gauss–Newton product. The fused mean is the command; its covariance is
//! returned for compliant controllers. Skills are sequenced by time, optionally waiting while
//! the end-effector lags the command (as TAPAS does).

use std::collections::BTreeMap;

use dynamac_core::gaussian::{
    Expert, Gaussian, ProductOptions, disagreement, expert_to_world, fuse,
};
use dynamac_core::pose::{self, Pose};
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, PolicyError};
use crate::hand::Hand;
use crate::model::{FrameKind, Model};

/// What the policy sees each step: the current pose of every tracked frame and of every arm's
/// end-effector.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Observation {
    /// End-effector poses by arm name.
    pub ee: BTreeMap<String, Pose>,
    /// Object frame poses by frame name.
    pub frames: BTreeMap<String, Pose>,
}

/// One arm's command for this step.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// Target end-effector pose (the fused mean).
    pub target: Pose,
    /// Gripper opening command, metres.
    pub gripper: f64,
    /// The fused Gaussian (its covariance suits a compliant controller).
    pub fused: Gaussian,
    /// Skill and step that produced it.
    pub skill: usize,
    /// Step within the skill.
    pub step: usize,
    /// The last step of the last skill has been commanded.
    pub finished: bool,
}

/// Run-time options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PolicyOptions {
    /// Hold the step while the end-effector is further than this (metres) from the previous
    /// command; `None` steps purely by time.
    pub wait_when_lagging: Option<f64>,
    /// Hold the step before the gripper command changes while the end-effector is further
    /// than this (metres) from the command: grasp and release where the demos did, not where
    /// a lagging arm happens to be. `None`: the gripper follows the clock.
    pub settle_before_gripper: Option<f64>,
    /// Never hold longer than this many consecutive steps.
    pub max_wait_steps: usize,
    /// In a multi-arm [`Policy`], hold every arm while any arm lags (one shared phase clock)
    /// rather than each arm on its own.
    pub wait_together: bool,
    /// Stopping rule of the fusion.
    pub product: ProductOptions,
}

impl Default for PolicyOptions {
    fn default() -> Self {
        Self {
            // Stepping purely by time, an arm that falls behind a moving target releases,
            // grasps or places where the target was; holding the step while it is more than
            // 2 cm behind lets it catch up (4 cm is no better), and all arms hold together so
            // arms that coordinate by timing stay in step (docs/benchmark.md, section "Why
            // the defaults are what they are": waiting).
            wait_when_lagging: Some(0.02),
            settle_before_gripper: Some(SETTLE),
            max_wait_steps: 40,
            wait_together: true,
            product: ProductOptions::default(),
        }
    }
}

/// Default of [`PolicyOptions::settle_before_gripper`], metres. An arm trails a moving target
/// by about a centimetre, so jaws acting on the clock close or open off target; 5 mm is the
/// best tolerance of a sweep (docs/benchmark.md, section "Why the defaults are what they
/// are": settling).
const SETTLE: f64 = 0.005;

#[derive(Debug, Clone)]
enum Source {
    World,
    Object(String),
    OtherArm(String),
    Virtual(usize),
}

#[derive(Debug, Clone)]
struct RtFrame {
    source: Source,
    experts: Vec<Expert>,
    /// n-fold symmetry about the frame's z axis (1: none).
    symmetry: u32,
}

#[derive(Debug, Clone)]
struct RtSkill {
    gripper: Vec<f64>,
    frames: Vec<RtFrame>,
    hand: Hand,
}

#[derive(Debug, Clone)]
struct State {
    skill: usize,
    step: usize,
    virtuals: Vec<Option<Pose>>,
    /// Offset from the end-effector to the pose the current skill models (chosen at skill
    /// start), and its inverse unless it is the identity.
    hand: Pose,
    hand_inv: Option<Pose>,
    /// The turn of the jaws in effect (chosen by the last open-jaw skill): what other arms
    /// turn this arm's end-effector frame by.
    jaw: Pose,
    /// The gripper command last sent.
    gripper_sent: Option<f64>,
    snapshot: Option<Observation>,
    waited: usize,
    /// The arm trailed its command for `max_wait_steps` in a row: something holds it off its
    /// path (a person's hand, an obstacle), so its steps go on by time, without waiting, until
    /// it is back within `wait_when_lagging` of its command. Waiting again at every step
    /// would crawl one step per `max_wait_steps` and never reach the grasp or release.
    held_off: bool,
    last_target: Option<Pose>,
    finished: bool,
    /// Per frame of the current skill, the turn of a symmetric frame (chosen at skill start).
    variants: Vec<u32>,
    /// The current skill has just started: take its virtual frame, choose the hand's variant
    /// and the turns of symmetric frames.
    choose_variants: bool,
}

/// The policy of one arm.
#[derive(Debug, Clone)]
pub struct ArmPolicy {
    name: String,
    skills: Vec<RtSkill>,
    dynamic: bool,
    opts: PolicyOptions,
    state: Option<State>,
    buf: Vec<Expert>,
    /// The current skill's frame poses (reused buffer).
    poses: Vec<Option<Pose>>,
}

fn check(name: &str, p: &Pose) -> Result<(), PolicyError> {
    let ok = p
        .translation
        .vector
        .iter()
        .chain(p.rotation.coords.iter())
        .all(|v| v.is_finite())
        && (p.rotation.coords.norm() - 1.0).abs() <= dynamac_core::quat::UNIT_TOLERANCE;
    if ok {
        Ok(())
    } else {
        Err(PolicyError::BadPose(name.to_string()))
    }
}

/// The current jaw turns of the other arms of a [`Policy`] (empty for an arm alone).
#[derive(Debug, Clone, Copy, Default)]
struct OtherHands<'a> {
    names: &'a [String],
    hands: &'a [Pose],
}

impl OtherHands<'_> {
    fn hand(&self, arm: &str) -> Pose {
        self.names
            .iter()
            .position(|n| n == arm)
            .and_then(|i| self.hands.get(i))
            .copied()
            .unwrap_or_else(Pose::identity)
    }
}

/// Wrist turns that differ by less than this (radians) are a tie at a skill start.
const TURN_TIE: f64 = 1e-9;

/// Disagreements (summed squared Mahalanobis distances) within this of the least are a tie at
/// a skill start: the 95 % quantile of χ² with 6 degrees of freedom, one expert's pose
/// ([`chi2_95`]`(6)`).
const DISAGREEMENT_TIE: f64 = 12.59;

/// At a skill's start: the turns of its symmetric frames — the ones under which the skill's
/// streams agree best where it ends (see `symmetry`) — and, among the hand's `offsets`, the one
/// under which they agree as well as under any and that ends the skill with the least wrist
/// rotation (see `hand`), the first on a tie.
///
/// Why agreement first: the hand's offset turns this skill's own virtual frame, and nothing
/// else. Where another stream pins the end orientation as tightly (two demos of a microwave at
/// the same yaw: the world frame), the offset that turns least can set the virtual frame
/// against it, and the product then lands between the two, 55° off the handle.
fn choose_at_skill_start(
    skill: &RtSkill,
    poses: &[Option<Pose>],
    offsets: &[Pose],
    ee: &Pose,
    product: &ProductOptions,
    variants: &mut Vec<u32>,
    buf: &mut Vec<Expert>,
) -> Pose {
    let first = offsets.first().copied().unwrap_or_else(Pose::identity);
    variants.clear();
    variants.resize(skill.frames.len(), 0);
    for i in 0..skill.frames.len() {
        let n = skill.frames[i].symmetry;
        // Another arm's frame keeps the turn of that arm's jaws (variant 0): at this arm's
        // skill start the other arm is mostly still on its way, and judged from there its
        // half turn is a guess (DynaBench's HandOver: the giving arm, starting its carry,
        // took the receiving hand's frame the wrong way round in half the episodes).
        // `rechoose_variants` turns it once the scene tells.
        if n <= 1 || poses[i].is_none() || matches!(skill.frames[i].source, Source::OtherArm(_)) {
            continue;
        }
        let mut best = (f64::INFINITY, 0);
        for v in 0..n {
            variants[i] = v;
            end_experts(skill, poses, variants, &(ee * first), buf);
            if let Ok(end) = fuse(buf, product) {
                let d = disagreement(buf, &end.mean);
                tracing::trace!(frame = ?skill.frames[i].source, turn = v, d, "at skill start");
                if d < best.0 {
                    best = (d, v);
                }
            }
        }
        variants[i] = best.1;
    }
    if offsets.len() <= 1 {
        return first;
    }
    // Per offset: how much the streams disagree where the skill ends, and the wrist turn.
    let scored: Vec<(f64, f64, Pose)> = offsets
        .iter()
        .filter_map(|c| {
            end_experts(skill, poses, variants, &(ee * c), buf);
            let end = fuse(buf, product).ok()?;
            let turn = (end.mean * c.inverse()).rotation.angle_to(&ee.rotation);
            Some((disagreement(buf, &end.mean), turn, *c))
        })
        .collect();
    let least = scored.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let mut best = (f64::INFINITY, first);
    for (d, turn, c) in scored {
        // Only a real difference decides: where nothing but the skill's own virtual frame
        // is followed, every offset gives the same disagreement and the same turn
        // (conjugating a rotation keeps its angle), and rounding would pick one at random;
        // the jaws then stay as they are.
        if d <= least + DISAGREEMENT_TIE && turn < best.0 - TURN_TIE {
            best = (turn, c);
        }
    }
    best.1
}

/// Tolerances of [`still_at_skill_start`]: metres and radians.
const AT_START_M: f64 = 0.01;
const AT_START_RAD: f64 = 0.05;

/// Whether the end-effector is still where the current skill started (within [`AT_START_M`]
/// and [`AT_START_RAD`]): the arm has not yet moved by this skill's choices.
fn still_at_skill_start(st: &State, ee: &Pose) -> bool {
    // The skill's virtual frame is the end-effector at its start, turned by the hand.
    let Some(virtual_frame) = st.virtuals[st.skill] else {
        return false;
    };
    let s = st.hand_inv.map_or(virtual_frame, |inv| virtual_frame * inv);
    (ee.translation.vector - s.translation.vector).norm() <= AT_START_M
        && ee.rotation.angle_to(&s.rotation) <= AT_START_RAD
}

/// Later in a skill: the symmetric frames that move with the scene (objects, other arms) turn
/// to other variants when, with those frames where they are now, they agree clearly better
/// under them where the skill ends (by more than [`DISAGREEMENT_TIE`]); among turns under
/// which they agree as well, every frame of the skill decides.
///
/// Why not only at the start: the frames that tell the variants apart may not stand where
/// they will until later. Receiving a cube, the arm's skill starts while the other hand is
/// still at rest; judged then, the cube's four-fold turn that agrees best can be one whose
/// faces that hand will hold, and the arm reached for the occupied faces (HandOver on the
/// twin: the receiving wrist ran into joint 7's limit in 12 of 25 episodes of seed 21). Once
/// the other hand holds the cube, its stream tells.
///
/// Why the moving frames first: the world and the arm's own start say where the demos ended,
/// not which faces the other hand holds now. Why every frame after them: the moving frames
/// agree with each other under more than one joint turn. The giving hand's frame is two-fold
/// like its open jaws, and the cube turned by a half turn with it agrees as well, which puts
/// the receiving hand on the far side of the cube (seed 7: 8 of 25 dynamic episodes failed with
/// turns tried one frame at a time; episode 10 traced). Which side the
/// demos took it from is what the world and the start tell. Why turns are tried jointly: one
/// frame at a time cannot leave such a pair, as each half alone agrees worse.
///
/// Why only to turns under which the moving frames agree (within the χ² 95 % quantile): while
/// the other arm is still far from where the skill will meet it, one turn merely disagrees
/// less than another, and that is no evidence against the turn its jaws have (DynaBench's
/// StoreBottle: the drawer-holding arm's frame, judged at the start against a resting arm,
/// flipped and lost the bottle in a sixth of the episodes of seeds 7 and 21).
///
/// Why only while the arm still stands where the skill started ([`still_at_skill_start`]): once
/// it moves, it moves by the variants it has, and a turn then costs a wrist turn mid-reach
/// (DynaBench's WipeDesk with its sponge and spots moving during the reach fell from 0.98 to
/// 0.77 when a turn could change at any step). The margin keeps a turn from flickering between
/// near ties.
fn rechoose_variants(
    skill: &RtSkill,
    poses: &[Option<Pose>],
    variants: &mut [u32],
    product: &ProductOptions,
    buf: &mut Vec<Expert>,
) {
    let moving = |f: &RtFrame| matches!(f.source, Source::Object(_) | Source::OtherArm(_));
    if skill.frames.iter().filter(|f| moving(f)).count() < 2 {
        return;
    }
    let turned: Vec<usize> = (0..skill.frames.len())
        .filter(|&i| skill.frames[i].symmetry > 1 && moving(&skill.frames[i]))
        .collect();
    if turned.is_empty() {
        return;
    }
    let current: Vec<u32> = turned.iter().map(|&i| variants[i]).collect();
    // How much the moving frames (or all frames) disagree where the skill ends under `turns`,
    // and how much frames that agree may disagree by chance, for as many experts.
    let mut score = |turns: &[u32], all: bool, buf: &mut Vec<Expert>| -> Option<(f64, f64)> {
        for (&i, &v) in turned.iter().zip(turns) {
            variants[i] = v;
        }
        // Later in a skill every frame has its pose, the skill's own virtual frame too.
        end_experts_of(
            skill,
            poses,
            variants,
            &Pose::identity(),
            |f| all || moving(f),
            buf,
        );
        if buf.len() < 2 {
            return None;
        }
        let d = fuse(buf, product)
            .ok()
            .map(|end| disagreement(buf, &end.mean))?;
        Some((d, chi2_95(6 * (buf.len() - 1))))
    };
    let mut scored: Vec<Scored> = candidate_turns(skill, &turned, &current)
        .into_iter()
        .filter_map(|turns| {
            let (moving, plausible) = score(&turns, false, buf)?;
            Some(Scored {
                turns,
                moving,
                plausible,
                all: None,
            })
        })
        .collect();
    let least = scored
        .iter()
        .map(|s| s.moving)
        .fold(f64::INFINITY, f64::min);
    let tied = |s: &Scored| s.moving <= least + DISAGREEMENT_TIE;
    // All frames are weighed only where the moving ones cannot tell turns apart (most steps
    // they can, and the step stays at one product per turn).
    let n_tied = scored.iter().filter(|s| tied(s)).count();
    if n_tied > 1 {
        for s in scored.iter_mut().filter(|s| tied(s)) {
            s.all = score(&s.turns, true, buf).map(|d| d.0);
        }
    }
    for (&i, &v) in turned.iter().zip(&current) {
        variants[i] = v;
    }
    tracing::trace!(?current, ?scored, "symmetric frames' disagreement per turn");
    let Some(now) = scored.iter().find(|s| s.turns == current) else {
        return;
    };
    let best = if n_tied > 1 {
        scored
            .iter()
            .filter(|s| tied(s))
            .filter_map(|s| s.all.map(|a| (s, a)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(s, _)| s)
    } else {
        scored.iter().find(|s| tied(s))
    };
    if let Some(best) = best
        && best.turns != current
        && best.moving <= best.plausible
        && (now.moving > least + DISAGREEMENT_TIE
            || matches!((now.all, best.all), (Some(n), Some(a)) if n > a + DISAGREEMENT_TIE))
    {
        for (&i, &v) in turned.iter().zip(&best.turns) {
            variants[i] = v;
        }
    }
}

/// One joint turn of the moving symmetric frames, as [`rechoose_variants`] weighs it.
#[derive(Debug)]
struct Scored {
    turns: Vec<u32>,
    /// How much the moving frames disagree where the skill ends.
    moving: f64,
    /// How much they may disagree by chance (the χ² 95 % quantile for as many experts).
    plausible: f64,
    /// How much every frame disagrees; weighed only among turns the moving frames tie on.
    all: Option<f64>,
}

/// The 95 % quantile of χ² with `dof` degrees of freedom (Wilson and Hilferty's cube-root
/// approximation, within 0.3 % from 6 degrees on): how far streams that agree may still
/// disagree by chance.
fn chi2_95(dof: usize) -> f64 {
    let v = dof as f64;
    let h = 2.0 / (9.0 * v);
    v * (1.0 - h + 1.644_853_6 * h.sqrt()).powi(3)
}

/// At most this many joint turns of a skill's moving symmetric frames are tried at a step;
/// beyond it, one frame's turns at a time (a cube and the other hand: 8).
const MAX_JOINT_TURNS: usize = 64;

/// The turns of the frames `turned` that [`rechoose_variants`] weighs: every combination, or
/// where there are more than [`MAX_JOINT_TURNS`], `current` with one frame turned.
fn candidate_turns(skill: &RtSkill, turned: &[usize], current: &[u32]) -> Vec<Vec<u32>> {
    let folds: Vec<u32> = turned.iter().map(|&i| skill.frames[i].symmetry).collect();
    let joint = folds
        .iter()
        .try_fold(1usize, |n, f| n.checked_mul(*f as usize))
        .filter(|n| *n <= MAX_JOINT_TURNS);
    match joint {
        Some(n) => (0..n)
            .map(|mut k| {
                folds
                    .iter()
                    .map(|f| {
                        let v = (k % *f as usize) as u32;
                        k /= *f as usize;
                        v
                    })
                    .collect()
            })
            .collect(),
        None => {
            let mut out = vec![current.to_vec()];
            for (j, f) in folds.iter().enumerate() {
                for v in (0..*f).filter(|v| *v != current[j]) {
                    let mut t = current.to_vec();
                    t[j] = v;
                    out.push(t);
                }
            }
            out
        }
    }
}

/// The experts of a skill's last step, with the frames' current poses (`None`: this skill's
/// own virtual frame, taken as `own_virtual`) and symmetric frames turned by `variants`.
fn end_experts(
    skill: &RtSkill,
    poses: &[Option<Pose>],
    variants: &[u32],
    own_virtual: &Pose,
    buf: &mut Vec<Expert>,
) {
    end_experts_of(skill, poses, variants, own_virtual, |_| true, buf);
}

/// [`end_experts`] of the frames `keep` accepts.
fn end_experts_of(
    skill: &RtSkill,
    poses: &[Option<Pose>],
    variants: &[u32],
    own_virtual: &Pose,
    keep: impl Fn(&RtFrame) -> bool,
    buf: &mut Vec<Expert>,
) {
    buf.clear();
    for ((f, p), v) in skill.frames.iter().zip(poses).zip(variants) {
        if !keep(f) {
            continue;
        }
        if let Some(last) = f.experts.last() {
            let frame = p.unwrap_or(*own_virtual) * crate::symmetry::variant(f.symmetry, *v);
            buf.push(expert_to_world(last, &frame));
        }
    }
}

impl ArmPolicy {
    fn from_model(model: &Model, arm: usize, opts: PolicyOptions) -> Result<Self, ModelError> {
        let a = &model.arms[arm];
        let bad = |field: String, problem: String| ModelError::Invalid {
            path: "model".into(),
            field,
            problem,
        };
        let mut skills = Vec::new();
        for (s, sk) in a.skills.iter().enumerate() {
            let mut frames = Vec::new();
            for (f, fr) in sk.frames.iter().enumerate().filter(|(_, f)| f.selected) {
                let source = match fr.kind {
                    FrameKind::World => Source::World,
                    FrameKind::Object => Source::Object(fr.name.clone()),
                    FrameKind::OtherArm => Source::OtherArm(fr.arm.clone().unwrap_or_default()),
                    FrameKind::Virtual => Source::Virtual(fr.source_skill.unwrap_or(0)),
                };
                let experts = fr
                    .steps
                    .iter()
                    .enumerate()
                    .map(|(t, g)| {
                        let mut g = g.to_gaussian().map_err(|e| {
                            bad(
                                format!("arms[{arm}].skills[{s}].frames[{f}].steps[{t}]"),
                                e.to_string(),
                            )
                        })?;
                        // Frames that carry the same information share its precision.
                        g.cov *= f64::from(fr.shared_by.max(1));
                        g.expert().map_err(|e| {
                            bad(
                                format!("arms[{arm}].skills[{s}].frames[{f}].steps[{t}]"),
                                e.to_string(),
                            )
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                frames.push(RtFrame {
                    source,
                    experts,
                    symmetry: fr.symmetry.unwrap_or(1),
                });
            }
            skills.push(RtSkill {
                gripper: sk.gripper.clone(),
                frames,
                hand: sk.hand.clone(),
            });
        }
        Ok(ArmPolicy {
            name: a.name.clone(),
            skills,
            dynamic: model.config.method.dynamic_frames(),
            opts,
            state: None,
            buf: Vec::new(),
            poses: Vec::new(),
        })
    }

    /// Arm name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Starts an episode: skill 0, step 0; the first virtual frame is the current
    /// end-effector pose; a static-frame policy also freezes every frame here.
    pub fn reset(&mut self, obs: &Observation) -> Result<(), PolicyError> {
        let ee = *obs
            .ee
            .get(&self.name)
            .ok_or_else(|| PolicyError::MissingArm(self.name.clone()))?;
        check(&self.name, &ee)?;
        self.state = Some(State {
            skill: 0,
            step: 0,
            virtuals: vec![None; self.skills.len()],
            hand: Pose::identity(),
            hand_inv: None,
            jaw: Pose::identity(),
            gripper_sent: None,
            snapshot: (!self.dynamic).then(|| obs.clone()),
            waited: 0,
            held_off: false,
            last_target: None,
            finished: false,
            variants: Vec::new(),
            choose_variants: true,
        });
        Ok(())
    }

    /// Skill and step the next [`ArmPolicy::step`] will command.
    pub fn progress(&self) -> Option<(usize, usize)> {
        self.state.as_ref().map(|s| (s.skill, s.step))
    }

    /// Number of skills.
    pub fn n_skills(&self) -> usize {
        self.skills.len()
    }

    /// Steps of skill `skill` (0 for a skill that does not exist or has no frame).
    pub fn skill_steps(&self, skill: usize) -> usize {
        self.skills
            .get(skill)
            .and_then(|s| s.frames.first())
            .map_or(0, |f| f.experts.len())
    }

    /// Whether the arm held its step last period because it lagged the command.
    pub fn is_waiting(&self) -> bool {
        self.state.as_ref().is_some_and(|s| s.waited > 0)
    }

    /// The frames the current skill fuses, as a person reads them: an object's name,
    /// `world`, `arm <name>` for the other arm, `virtual <k>` for the end-effector's pose
    /// when skill k started. Empty before [`ArmPolicy::reset`].
    pub fn active_frames(&self) -> Vec<String> {
        let Some(st) = &self.state else {
            return Vec::new();
        };
        self.skills.get(st.skill).map_or_else(Vec::new, |sk| {
            sk.frames
                .iter()
                .map(|f| match &f.source {
                    Source::World => "world".to_string(),
                    Source::Object(n) => n.clone(),
                    Source::OtherArm(a) => format!("arm {a}"),
                    Source::Virtual(k) => format!("virtual {k}"),
                })
                .collect()
        })
    }

    /// One control step: the command for the current step, then advance (holding while the
    /// end-effector lags, if configured).
    ///
    /// Alone, an arm sees other arms' end-effectors as they are; in a [`Policy`] it sees them
    /// turned by their jaw variants, as in training.
    pub fn step(&mut self, obs: &Observation) -> Result<Command, PolicyError> {
        let (mut cmd, lagging) = self.command(obs, OtherHands::default())?;
        cmd.finished = self.advance(lagging);
        Ok(cmd)
    }

    /// The command for the current step and whether the end-effector lags the previous
    /// command (by more than `wait_when_lagging`, and not yet held for `max_wait_steps`).
    ///
    /// In four parts, in the order of a step: the frames' current poses, the hand variant at
    /// a skill's start, the fused command, and whether to hold the step.
    fn command(
        &mut self,
        obs: &Observation,
        others: OtherHands<'_>,
    ) -> Result<(Command, bool), PolicyError> {
        let mut poses = std::mem::take(&mut self.poses);
        poses.clear();
        let st = self.state.as_mut().ok_or(PolicyError::NotReset)?;
        let ee = *obs
            .ee
            .get(&self.name)
            .ok_or_else(|| PolicyError::MissingArm(self.name.clone()))?;
        check(&self.name, &ee)?;
        let skill = &self.skills[st.skill];
        let _arm = tracing::trace_span!("arm", name = %self.name, skill = st.skill, step = st.step)
            .entered();
        frame_poses(&self.name, skill, st, obs, &others, &mut poses)?;
        if st.choose_variants {
            choose_hand(
                &self.name,
                skill,
                st,
                obs,
                &ee,
                &self.opts.product,
                &mut poses,
                &mut self.buf,
            )?;
        } else if still_at_skill_start(st, &ee) {
            rechoose_variants(
                skill,
                &poses,
                &mut st.variants,
                &self.opts.product,
                &mut self.buf,
            );
        }
        let cmd = fused_command(
            &self.name,
            skill,
            st,
            &poses,
            &ee,
            &self.opts.product,
            &mut self.buf,
        )?;
        let (cmd, lagging) = hold(&self.opts, &self.skills, st, &ee, cmd);
        self.poses = poses;
        Ok((cmd, lagging))
    }

    /// Holds the current step (`hold`) or moves to the next step, the next skill, or the end;
    /// returns whether the last skill is finished.
    fn advance(&mut self, hold: bool) -> bool {
        let Some(st) = self.state.as_mut() else {
            return false;
        };
        if hold {
            st.waited += 1;
        } else {
            st.waited = 0;
            if st.step + 1 < self.skills[st.skill].gripper.len() {
                st.step += 1;
            } else if st.skill + 1 < self.skills.len() {
                st.skill += 1;
                st.step = 0;
                st.choose_variants = true;
            } else {
                st.finished = true;
            }
        }
        st.finished
    }
}

/// The current pose of each frame of `skill` (symmetric frames unturned), into `poses`;
/// this skill's own virtual frame stays `None` until its hand variant is known.
fn frame_poses(
    name: &str,
    skill: &RtSkill,
    st: &State,
    obs: &Observation,
    others: &OtherHands<'_>,
    poses: &mut Vec<Option<Pose>>,
) -> Result<(), PolicyError> {
    let frames_obs = st.snapshot.as_ref().unwrap_or(obs);
    for f in &skill.frames {
        let frame = match &f.source {
            Source::World => Some(Pose::identity()),
            Source::Object(n) => {
                Some(
                    *frames_obs
                        .frames
                        .get(n)
                        .ok_or_else(|| PolicyError::MissingFrame {
                            arm: name.to_string(),
                            frame: n.clone(),
                            skill: st.skill,
                        })?,
                )
            }
            Source::OtherArm(a) => Some(
                *frames_obs
                    .ee
                    .get(a)
                    .ok_or_else(|| PolicyError::MissingFrame {
                        arm: name.to_string(),
                        frame: format!("{a}_ee"),
                        skill: st.skill,
                    })?
                    * if st.snapshot.is_some() {
                        Pose::identity()
                    } else {
                        others.hand(a)
                    },
            ),
            Source::Virtual(j) if *j == st.skill && st.choose_variants => None,
            Source::Virtual(j) => {
                Some(st.virtuals[*j].ok_or_else(|| PolicyError::MissingFrame {
                    arm: name.to_string(),
                    frame: format!("{name}_ee@skill{j}"),
                    skill: st.skill,
                })?)
            }
        };
        if let Some(p) = &frame {
            check(name, p)?;
        }
        poses.push(frame);
    }
    Ok(())
}

/// At a skill's start: the hand variant (jaw turn, carried object's grasp) under which the
/// streams agree, this skill's virtual frame where the arm is, and the frames' symmetry
/// turns (into `st`), filling the virtual frame into `poses`.
#[allow(clippy::too_many_arguments)]
fn choose_hand(
    name: &str,
    skill: &RtSkill,
    st: &mut State,
    obs: &Observation,
    ee: &Pose,
    product: &ProductOptions,
    poses: &mut [Option<Pose>],
    buf: &mut Vec<Expert>,
) -> Result<(), PolicyError> {
    let ee = *ee;
    let offsets = match &skill.hand {
        // Closed jaws keep the previous skill's offset.
        Hand::Kept => vec![st.hand],
        Hand::Carried { frame, .. } => {
            // The grasp the arm actually has: the object as observed now, not frozen.
            let object = obs
                .frames
                .get(frame)
                .ok_or_else(|| PolicyError::MissingFrame {
                    arm: name.to_string(),
                    frame: frame.clone(),
                    skill: st.skill,
                })?;
            check(name, object)?;
            skill.hand.offsets(Some(object), &ee)
        }
        hand => hand.offsets(None, &ee),
    };
    let c = choose_at_skill_start(skill, poses, &offsets, &ee, product, &mut st.variants, buf);
    st.virtuals[st.skill] = Some(ee * c);
    st.hand = c;
    if matches!(skill.hand, Hand::Jaws { .. }) {
        st.jaw = c;
    }
    st.hand_inv = (c != Pose::identity()).then(|| c.inverse());
    for p in poses.iter_mut().filter(|p| p.is_none()) {
        *p = Some(ee * c);
    }
    st.choose_variants = false;
    Ok(())
}

/// Every selected frame's step Gaussian moved into the world by the frame's pose (turned by
/// its symmetry variant), fused, and taken back through the hand: the step's command.
fn fused_command(
    name: &str,
    skill: &RtSkill,
    st: &State,
    poses: &[Option<Pose>],
    ee: &Pose,
    product: &ProductOptions,
    buf: &mut Vec<Expert>,
) -> Result<Command, PolicyError> {
    let ee = *ee;
    let t = st.step;
    buf.clear();
    for ((f, p), v) in skill.frames.iter().zip(poses).zip(&st.variants) {
        let frame = p.unwrap_or(ee);
        let frame = if f.symmetry > 1 {
            frame * crate::symmetry::variant(f.symmetry, *v)
        } else {
            frame
        };
        buf.push(expert_to_world(&f.experts[t], &frame));
    }
    let mut fused = fuse(buf, product).map_err(|e| PolicyError::Fusion {
        arm: name.to_string(),
        problem: e.to_string(),
    })?;
    if let Some(inv) = &st.hand_inv {
        // The streams fused the modelled pose; the arm is commanded where its
        // end-effector must be for that pose.
        fused = fused.right_mul(inv);
    }
    Ok(Command {
        target: fused.mean,
        gripper: skill.gripper[t],
        fused,
        skill: st.skill,
        step: t,
        finished: st.finished,
    })
}

/// Whether the step holds (the end-effector lags the previous target, or must settle
/// before a gripper change, or has not yet arrived for one), and the command with the
/// gripper kept as sent while arriving.
fn hold(
    opts: &PolicyOptions,
    skills: &[RtSkill],
    st: &mut State,
    ee: &Pose,
    cmd: Command,
) -> (Command, bool) {
    let ee = *ee;
    let t = st.step;
    let skill = &skills[st.skill];
    if st.waited >= opts.max_wait_steps {
        st.held_off = true;
    }
    let lag = st.last_target.map(|prev| pose::distance(&ee, &prev).0);
    if let (Some(thr), Some(d)) = (opts.wait_when_lagging, lag)
        && d <= thr
    {
        st.held_off = false;
    }
    // May this step still be held? Not past the budget, nor while the arm is held off.
    let may_wait = st.waited < opts.max_wait_steps && !st.held_off;
    let lagging = match (opts.wait_when_lagging, lag) {
        (Some(thr), Some(d)) => d > thr && may_wait,
        _ => false,
    };
    // The gripper acts only once the end-effector has arrived: hold the step before a
    // change of the gripper command while the arm is further than `settle` from it.
    let next_gripper = skill
        .gripper
        .get(t + 1)
        .or_else(|| skills.get(st.skill + 1).and_then(|s| s.gripper.first()));
    let settling = match (opts.settle_before_gripper, next_gripper) {
        (Some(tol), Some(g)) if *g != skill.gripper[t] => {
            pose::distance(&ee, &cmd.target).0 > tol && may_wait
        }
        _ => false,
    };
    // ...and the change itself is sent only while the arm is there: should the target move
    // away at the last moment (the cup jumps as the jaws are about to close), the gripper
    // keeps its state and the step holds until the arm has caught up.
    let mut cmd = cmd;
    let arriving = match (opts.settle_before_gripper, st.gripper_sent) {
        (Some(tol), Some(sent)) if cmd.gripper != sent => {
            pose::distance(&ee, &cmd.target).0 > tol && may_wait
        }
        _ => false,
    };
    if arriving {
        cmd.gripper = st.gripper_sent.unwrap_or(cmd.gripper);
    }
    st.gripper_sent = Some(cmd.gripper);
    let lagging = lagging || settling || arriving;
    st.last_target = Some(cmd.target);
    (cmd, lagging)
}

/// The policies of all arms of a model, stepped together.
#[derive(Debug, Clone)]
pub struct Policy {
    arms: Vec<ArmPolicy>,
    /// Arm names and their current jaw turns, index-aligned with `arms`.
    names: Vec<String>,
    hands: Vec<Pose>,
    /// Per arm, whether it lagged this step (reused buffer).
    lagging: Vec<bool>,
    /// Hold every arm while any lags.
    wait_together: bool,
}

impl Policy {
    /// Builds the runtime from a (validated) model; precisions are computed once here.
    pub fn new(model: &Model, opts: PolicyOptions) -> Result<Self, ModelError> {
        model.validate("model")?;
        let arms: Vec<ArmPolicy> = (0..model.arms.len())
            .map(|i| ArmPolicy::from_model(model, i, opts))
            .collect::<Result<_, _>>()?;
        Ok(Policy {
            lagging: vec![false; arms.len()],
            names: arms.iter().map(|a| a.name.clone()).collect(),
            hands: vec![Pose::identity(); arms.len()],
            arms,
            wait_together: opts.wait_together,
        })
    }

    /// Arm policies.
    pub fn arms(&self) -> &[ArmPolicy] {
        &self.arms
    }

    /// Resets every arm.
    pub fn reset(&mut self, obs: &Observation) -> Result<(), PolicyError> {
        self.arms.iter_mut().try_for_each(|a| a.reset(obs))
    }

    /// Steps every arm with the same observation.
    pub fn step(&mut self, obs: &Observation) -> Result<BTreeMap<String, Command>, PolicyError> {
        let mut out = Vec::with_capacity(self.arms.len());
        self.step_into(obs, &mut out)?;
        Ok(self.arms.iter().map(|a| a.name.clone()).zip(out).collect())
    }

    /// Steps every arm into a reused buffer (no map allocation; for tight loops).
    ///
    /// With `wait_together` (the default), the arms share one phase clock: when any arm lags,
    /// every arm holds its step, so arms that coordinate by timing (both lifting a tray) stay
    /// in step. No arm leads; the slowest sets the pace.
    pub fn step_into(
        &mut self,
        obs: &Observation,
        out: &mut Vec<Command>,
    ) -> Result<(), PolicyError> {
        out.clear();
        for (h, a) in self.hands.iter_mut().zip(&self.arms) {
            *h = a.state.as_ref().map_or_else(Pose::identity, |s| s.jaw);
        }
        let others = OtherHands {
            names: &self.names,
            hands: &self.hands,
        };
        for (a, lag) in self.arms.iter_mut().zip(self.lagging.iter_mut()) {
            let (cmd, lagging) = a.command(obs, others)?;
            out.push(cmd);
            *lag = lagging;
        }
        let any = self.lagging.iter().any(|l| *l);
        for ((a, cmd), lag) in self.arms.iter_mut().zip(out.iter_mut()).zip(&self.lagging) {
            cmd.finished = a.advance(if self.wait_together { any } else { *lag });
        }
        Ok(())
    }

    /// Whether every arm has finished its last skill.
    pub fn finished(&self) -> bool {
        self.arms
            .iter()
            .all(|a| a.state.as_ref().is_some_and(|s| s.finished))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};

    /// A Gaussian at `mean` with standard deviations `sp` (m) and `sr` (rad), as a local expert.
    fn expert(mean: Pose, sp: f64, sr: f64) -> Expert {
        let var = Vector6::new(sp, sp, sp, sr, sr, sr).map(|s| 1.0 / (s * s));
        Expert {
            mean,
            precision: Matrix6::from_diagonal(&var),
        }
    }

    fn frame(source: Source, local: Expert, symmetry: u32) -> RtFrame {
        RtFrame {
            source,
            experts: vec![local],
            symmetry,
        }
    }

    fn at(x: f64, y: f64, z: f64, r: UnitQuaternion<f64>) -> Pose {
        pose::pose(Vector3::new(x, y, z), r)
    }

    /// The twin's HandOver in one step: a cube (four-fold) held from above by the other hand
    /// (two-fold), and the receiving hand, taught from the world's -y side, approaching
    /// along +y 12 mm short of the cube's centre. World poses of the cube and the giving hand.
    fn handover() -> (RtSkill, Pose, Pose) {
        let cube = at(0.5, 0.0, 0.35, UnitQuaternion::identity());
        // The giving hand points down, its fingers along the world's x.
        let giver = at(
            0.5,
            0.0,
            0.362,
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                nalgebra::Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0),
            )),
        );
        // Approach (the hand's z) along +y, its x up.
        let hand = at(
            0.5,
            -0.012,
            0.337,
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                nalgebra::Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0),
            )),
        );
        let skill = RtSkill {
            gripper: vec![0.08],
            frames: vec![
                frame(Source::World, expert(hand, 0.04, 0.3), 1),
                frame(
                    Source::Object("cube".into()),
                    expert(cube.inverse() * hand, 0.002, 0.03),
                    4,
                ),
                frame(
                    Source::OtherArm("left".into()),
                    expert(giver.inverse() * hand, 0.003, 0.03),
                    2,
                ),
            ],
            hand: Hand::Jaws { fold: 2 },
        };
        (skill, cube, giver)
    }

    /// The turns `rechoose_variants` leaves, from `variants`.
    fn rechoose(skill: &RtSkill, poses: &[Option<Pose>], mut variants: Vec<u32>) -> Vec<u32> {
        rechoose_variants(
            skill,
            poses,
            &mut variants,
            &ProductOptions::default(),
            &mut Vec::new(),
        );
        variants
    }

    #[test]
    fn a_pair_of_turns_that_agree_as_well_is_told_apart_by_the_world() {
        let (skill, cube, giver) = handover();
        let poses = [Some(Pose::identity()), Some(cube), Some(giver)];
        // The cube and the giving hand both turned by a half turn agree with each other as
        // well as unturned: the receiving hand would take the cube from the far side.
        let turned = rechoose(&skill, &poses, vec![0, 2, 1]);
        assert_eq!(turned, [0, 0, 0], "the side the demos took it from");
        // And there it stays.
        assert_eq!(rechoose(&skill, &poses, turned), [0, 0, 0]);
    }

    #[test]
    fn turns_under_which_the_moving_frames_still_disagree_are_no_evidence() {
        let (skill, cube, giver) = handover();
        // The giving hand 30 cm away and a half turn round: turning its frame disagrees less,
        // yet still far beyond chance, so its jaws' turn stands.
        let away = at(
            0.0,
            0.3,
            0.0,
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 3.0),
        ) * giver;
        let poses = [Some(Pose::identity()), Some(cube), Some(away)];
        assert_eq!(rechoose(&skill, &poses, vec![0, 0, 0]), [0, 0, 0]);
    }

    #[test]
    fn chi2_quantiles_match_the_tables() {
        // Tables: 12.59 (6), 21.03 (12), 28.87 (18).
        for (dof, q) in [(6, 12.592), (12, 21.026), (18, 28.869)] {
            assert!(
                (chi2_95(dof) - q).abs() < 0.03 * q / 10.0,
                "{dof}: {}",
                chi2_95(dof)
            );
        }
    }
}
