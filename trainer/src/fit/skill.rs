//! Algorithm 1's loop body, one function per line of the paper: for skill `k` of one arm,
//! the candidates' streams, link analysis, what the skill models, ω selection, and the skill
//! assembled for the model and the report.

use dynamac_core::Demonstration;
use dynamac_core::pose::{self, Pose};
use rayon::prelude::*;

use super::Hands;
use super::candidates::{self, Candidate};
use crate::config::TrainConfig;
use crate::decision::{Decision, Dropped, Linked, Ruling, Selected};
use crate::error::{OverrideError, TrainError};
use crate::hand::{self, Hand};
use crate::links::{self, LinkEvidence};
use crate::model::{ArmModel, FrameKind, FrameModel, SkillModel, StepGaussian};
use crate::overrides::Overrides;
use crate::report::{ArmReport, FrameReport, SkillReport};
use crate::segment::{self, Boundaries};
use crate::select;
use crate::stream::{BasePolicy, StreamModel};

/// Poses per demo and step.
type PerDemo = Vec<Vec<Pose>>;

/// What every step of one arm's fit reads.
pub(super) struct ArmContext<'a, B: BasePolicy> {
    pub base: &'a B,
    pub arm: &'a str,
    /// Resampled to the control rate.
    pub demos: &'a [Demonstration],
    pub bounds: &'a Boundaries,
    pub cfg: &'a TrainConfig,
    pub overrides: &'a Overrides,
    /// Other arms' jaw turns from the previous pass (empty in the first).
    pub jaws: &'a Hands,
    /// Streams of earlier trainings, when reused.
    pub cache: Option<&'a super::FitCache<B::Stream>>,
}

/// One arm, fitted.
pub(super) struct FittedArm {
    pub model: ArmModel,
    pub report: ArmReport,
    /// Per skill, per demo: the turn of the jaws in effect (chosen by the last open-jaw
    /// skill; what another arm's frame of this arm is turned by).
    pub jaw_offsets: Vec<Vec<Pose>>,
}

/// Skill `k` as sampled from the demos, normalised to the skill's mean length.
struct SkillSamples {
    k: usize,
    /// Per demo, the fractional sample of each step.
    idx: Vec<Vec<f64>>,
    n_steps: usize,
    /// The end-effector in the world, per demo and step.
    ee_world: PerDemo,
    /// The gripper command per step.
    gripper: Vec<f64>,
}

/// One candidate's stream in this skill.
struct FrameStream<S> {
    stream: S,
    /// The frame in the world, per demo and step (turned for symmetric frames).
    frame_world: PerDemo,
    /// The modelled pose in the frame, per demo and step.
    local: PerDemo,
}

/// One candidate's link decision in this skill.
struct LinkDecision {
    /// `M_t` per step (of the stream the report shows).
    m_curve: Vec<f64>,
    evidence: Option<LinkEvidence>,
    linked: bool,
    /// The verdicts of link analysis and of the human's link override, when they took a
    /// position (`Linked` exactly when `linked`).
    ruling: Option<Ruling>,
}

/// ω selection over a skill's candidates.
struct Selection {
    omega: Vec<f64>,
    /// Per candidate, its decision so far (the stale passes may still drop it).
    rulings: Vec<Ruling>,
}

impl Selection {
    fn selected(&self, i: usize) -> bool {
        matches!(self.rulings[i].decision, Decision::Selected(_))
    }
}

/// Algorithm 1's loop over the skills of one arm. `tick` runs after each skill and may stop
/// the fit.
pub(super) fn fit_arm<B: BasePolicy>(
    ctx: &ArmContext<'_, B>,
    mut candidates: Vec<Candidate>,
    tick: &mut dyn FnMut() -> Result<(), TrainError>,
) -> Result<FittedArm, TrainError> {
    let n_skills = ctx.bounds[0].len() - 1;
    let mut skills = Vec::with_capacity(n_skills);
    let mut skill_reports = Vec::with_capacity(n_skills);
    // Frames linked in the previous skill (a link may persist through a hold).
    let mut previously_linked: Vec<String> = Vec::new();
    // Per skill, per demo: the offset from the end-effector to the pose the skill models.
    let mut hand_offsets: Vec<Vec<Pose>> = Vec::with_capacity(n_skills);
    let mut jaw_offsets: Vec<Vec<Pose>> = Vec::with_capacity(n_skills);
    for k in 0..n_skills {
        if ctx.cfg.method.virtual_frames() {
            // V ← V ∪ {EE_{t_k}}, kept for later skills. Virtual frames are never link
            // candidates, so adding them before link analysis decides nothing there.
            candidates.push(candidates::virtual_frame(ctx.arm, k));
        }
        let skill = sample_skill(ctx, k);
        // Link analysis sees the end-effector itself (this skill's virtual frame unturned).
        hand_offsets.push(vec![Pose::identity(); ctx.demos.len()]);
        let mut streams = frame_streams(ctx, &skill, &candidates, &skill.ee_world, &hand_offsets)?;
        let mut links = analyse_links(ctx, &skill, &candidates, &streams, &previously_linked);
        let hand = fit_hand(
            ctx,
            &skill,
            &candidates,
            &streams,
            &links,
            &mut hand_offsets,
            &mut jaw_offsets,
        );
        if hand_offsets[k].iter().any(|c| *c != Pose::identity()) {
            refit_unlinked(
                ctx,
                &skill,
                &candidates,
                &mut streams,
                &mut links,
                &hand_offsets,
            )?;
        }
        let selection = select_frames(ctx, k, &candidates, &streams, &links)?;
        let (model, report) =
            assemble_skill(ctx, &skill, &candidates, streams, links, selection, hand);
        previously_linked = model
            .frames
            .iter()
            .filter(|f| f.linked)
            .map(|f| f.name.clone())
            .collect();
        skills.push(model);
        skill_reports.push(report);
        tick()?;
    }
    Ok(FittedArm {
        model: ArmModel {
            name: ctx.arm.into(),
            skills,
        },
        report: ArmReport {
            arm: ctx.arm.into(),
            boundaries: ctx.bounds.clone(),
            causes: Vec::new(),
            skills: skill_reports,
        },
        jaw_offsets,
    })
}

/// Skill `k` of every demo, time-normalised, with the end-effector and the gripper command.
fn sample_skill<B: BasePolicy>(ctx: &ArmContext<'_, B>, k: usize) -> SkillSamples {
    let idx = segment::normalised_indices(ctx.bounds, k);
    let n_steps = idx[0].len();
    let ee_world = ctx
        .demos
        .iter()
        .zip(&idx)
        .map(|(d, ix)| ix.iter().map(|x| d.arms[ctx.arm].ee.at_index(*x)).collect())
        .collect();
    let gripper = gripper_command(ctx.demos, ctx.arm, &idx, n_steps);
    SkillSamples {
        k,
        idx,
        n_steps,
        ee_world,
        gripper,
    }
}

/// Per-frame streams: every candidate's stream of the modelled pose `hand_world[demo][step]`
/// in that frame, fitted by the base policy.
fn frame_streams<B: BasePolicy>(
    ctx: &ArmContext<'_, B>,
    skill: &SkillSamples,
    candidates: &[Candidate],
    hand_world: &[Vec<Pose>],
    hand_offsets: &[Vec<Pose>],
) -> Result<Vec<FrameStream<B::Stream>>, TrainError> {
    candidates
        .par_iter()
        .map(|c| frame_stream(ctx, skill, c, hand_world, hand_offsets))
        .collect()
}

/// One candidate's stream (see [`frame_streams`]).
fn frame_stream<B: BasePolicy>(
    ctx: &ArmContext<'_, B>,
    skill: &SkillSamples,
    c: &Candidate,
    hand_world: &[Vec<Pose>],
    hand_offsets: &[Vec<Pose>],
) -> Result<FrameStream<B::Stream>, TrainError> {
    let dynamic = ctx.cfg.method.dynamic_frames();
    let mut frame_world: PerDemo = ctx
        .demos
        .iter()
        .enumerate()
        .map(|(n, d)| {
            skill.idx[n]
                .iter()
                .map(|x| {
                    candidates::frame_pose(
                        c,
                        d,
                        ctx.arm,
                        &ctx.bounds[n],
                        *x,
                        dynamic,
                        |j| hand_offsets.get(j).map_or_else(Pose::identity, |o| o[n]),
                        |other, x| jaw_at(ctx.jaws, other, n, x),
                    )
                })
                .collect()
        })
        .collect();
    if let Some(n) = frame_symmetry(ctx.cfg, c) {
        crate::symmetry::align(&mut frame_world, hand_world, n);
    }
    let local: PerDemo = frame_world
        .iter()
        .zip(hand_world)
        .map(|(fw, ew)| {
            fw.iter()
                .zip(ew)
                .map(|(f, e)| pose::to_local(f, e))
                .collect()
        })
        .collect();
    let fit = || ctx.base.fit_stream(&local);
    let fitted = match ctx.cache {
        Some(c) => c.stream(&local, fit),
        None => fit(),
    };
    let stream = fitted.map_err(|e| TrainError::Stream {
        arm: ctx.arm.into(),
        skill: skill.k,
        frame: c.name.clone(),
        source: Box::new(e),
    })?;
    Ok(FrameStream {
        stream,
        frame_world,
        local,
    })
}

/// `C`: link analysis of every object and other-arm frame (precision and co-motion), a link
/// that persists through a hold with closed jaws, and the human's forced or suppressed links.
fn analyse_links<B: BasePolicy, S: StreamModel + Sync>(
    ctx: &ArmContext<'_, B>,
    skill: &SkillSamples,
    candidates: &[Candidate],
    streams: &[FrameStream<S>],
    previously_linked: &[String],
) -> Vec<LinkDecision> {
    let method = ctx.cfg.method;
    let jaws_stay_closed = skill.k > 0 && skill.gripper.first().is_some_and(|g| *g == 0.0);
    candidates
        .par_iter()
        .zip(streams)
        .map(|(c, s)| {
            let m_curve = s.stream.gmsd_curve();
            let mut evidence =
                matches!(c.kind, FrameKind::Object | FrameKind::OtherArm).then(|| {
                    links::analyse(
                        &m_curve,
                        &s.local,
                        &skill.ee_world,
                        &s.frame_world,
                        &ctx.cfg.links,
                    )
                });
            if let Some(e) = evidence.as_mut()
                && !e.linked
                && jaws_stay_closed
                && previously_linked.contains(&c.name)
                && links::persists(&s.local, &ctx.cfg.links)
            {
                e.linked = true;
                e.persisted = true;
            }
            let analysed = method.link_analysis() && evidence.as_ref().is_some_and(|e| e.linked);
            let mut ruling = analysed.then(|| {
                Ruling::new(Decision::Linked(
                    if evidence.as_ref().is_some_and(|e| e.persisted) {
                        Linked::Persisted
                    } else {
                        Linked::Analysis
                    },
                ))
            });
            let forced = ctx.overrides.link(ctx.arm, skill.k, &c.name);
            if let Some(f) = forced {
                let verdict = if f {
                    Decision::Linked(Linked::Human)
                } else {
                    Decision::Unlinked
                };
                ruling = Some(Ruling::then(ruling, verdict));
            }
            LinkDecision {
                m_curve,
                evidence,
                linked: forced.unwrap_or(analysed),
                ruling,
            }
        })
        .collect()
}

/// What the skill models (the carried object, open jaws, or the end-effector), and per demo
/// the offset from the end-effector to it, aligned across demos against the unlinked frames.
/// Updates this skill's hand and jaw offsets.
#[allow(clippy::too_many_arguments)]
fn fit_hand<B: BasePolicy, S>(
    ctx: &ArmContext<'_, B>,
    skill: &SkillSamples,
    candidates: &[Candidate],
    streams: &[FrameStream<S>],
    links: &[LinkDecision],
    hand_offsets: &mut [Vec<Pose>],
    jaw_offsets: &mut Vec<Vec<Pose>>,
) -> Hand {
    let (cfg, k) = (ctx.cfg, skill.k);
    let carried = cfg
        .carried_object
        .then(|| {
            candidates
                .iter()
                .zip(links)
                .position(|(c, l)| c.kind == FrameKind::Object && l.linked)
        })
        .flatten();
    let hand = Hand::for_skill(
        carried.map(|i| {
            (
                candidates[i].name.as_str(),
                object_symmetry(cfg, &candidates[i]).unwrap_or(1),
            )
        }),
        cfg.jaw_symmetry,
        skill.gripper.first().is_some_and(|g| *g > 0.0),
        k == 0,
    );
    jaw_offsets.push(match k {
        0 => vec![Pose::identity(); ctx.demos.len()],
        _ => jaw_offsets[k - 1].clone(),
    });
    match &hand {
        Hand::Kept => hand_offsets[k] = hand_offsets[k - 1].clone(),
        Hand::Jaws { .. } | Hand::Carried { .. } => {
            let references: Vec<hand::Reference<'_>> = candidates
                .iter()
                .zip(streams)
                .zip(links)
                .filter(|((c, _), l)| c.kind != FrameKind::Virtual && !l.linked)
                .map(|((c, s), _)| hand::Reference {
                    poses: &s.frame_world,
                    symmetry: frame_symmetry(cfg, c).unwrap_or(1),
                })
                .collect();
            let carried_frame = carried.map(|i| candidates[i].source.as_str());
            let chosen = align_hand(&hand, carried_frame, ctx.demos, skill, &references);
            if matches!(hand, Hand::Jaws { .. }) {
                jaw_offsets[k] = chosen.clone();
            }
            hand_offsets[k] = chosen;
        }
        Hand::EndEffector => {}
    }
    hand
}

/// Once the skill models something other than the end-effector, the unlinked streams are
/// fitted again on the modelled pose; linked ones keep what link analysis saw.
fn refit_unlinked<B: BasePolicy>(
    ctx: &ArmContext<'_, B>,
    skill: &SkillSamples,
    candidates: &[Candidate],
    streams: &mut [FrameStream<B::Stream>],
    links: &mut [LinkDecision],
    hand_offsets: &[Vec<Pose>],
) -> Result<(), TrainError> {
    let hand_world: PerDemo = skill
        .ee_world
        .iter()
        .zip(&hand_offsets[skill.k])
        .map(|(e, c)| e.iter().map(|p| p * c).collect())
        .collect();
    for ((c, s), l) in candidates
        .iter()
        .zip(streams.iter_mut())
        .zip(links.iter_mut())
    {
        if !l.linked {
            *s = frame_stream(ctx, skill, c, &hand_world, hand_offsets)?;
            l.m_curve = s.stream.gmsd_curve();
        }
    }
    Ok(())
}

/// `S`: ω over the unlinked candidates and the virtual frames, keeping ω > τ_ω, then the
/// human's pinned and excluded frames.
///
/// ω is computed per block and the larger kept: a determinant over all six axes mixes metres
/// and radians, so a frame that pins the rotation to a milliradian (a virtual frame while
/// carrying) would outweigh one that pins the position to millimetres (the peg the cup goes
/// onto), and the latter would be dropped. Selecting on each block keeps both; the product
/// then takes each axis from the stream that is precise in it. This is the paper's
/// weighted-precision remark made concrete.
fn select_frames<B: BasePolicy, S: StreamModel>(
    ctx: &ArmContext<'_, B>,
    k: usize,
    candidates: &[Candidate],
    streams: &[FrameStream<S>],
    links: &[LinkDecision],
) -> Result<Selection, TrainError> {
    let (cfg, arm) = (ctx.cfg, ctx.arm);
    let pool: Vec<usize> = (0..links.len()).filter(|i| !links[*i].linked).collect();
    let (pos, rot): (Vec<Vec<f64>>, Vec<Vec<f64>>) = pool
        .iter()
        .map(|i| streams[*i].stream.log_det_block_curves())
        .unzip();
    let (wp, wr) = (select::omega(&pos), select::omega(&rot));
    let w: Vec<f64> = wp.iter().zip(&wr).map(|(a, b)| a.max(*b)).collect();
    let mut omega = vec![0.0; links.len()];
    for (p, i) in pool.iter().enumerate() {
        omega[*i] = w[p];
    }
    let tau = cfg.tau_omega;
    let mut rulings: Vec<Ruling> = links
        .iter()
        .enumerate()
        .map(|(i, l)| match &l.ruling {
            Some(r) if l.linked => r.clone(),
            r => {
                let verdict = if !cfg.method.selection() {
                    Decision::Selected(Selected::Unfiltered)
                } else if omega[i] > tau {
                    Decision::Selected(Selected::ByOmega {
                        omega: omega[i],
                        tau,
                    })
                } else {
                    Decision::Dropped(Dropped::BelowTau {
                        omega: omega[i],
                        tau,
                    })
                };
                Ruling::then(r.clone(), verdict)
            }
        })
        .collect();
    for (i, c) in candidates.iter().enumerate() {
        let Some(pin) = ctx.overrides.frame(arm, k, &c.name) else {
            continue;
        };
        if pin && links[i].linked {
            return Err(OverrideError::PinnedButLinked {
                arm: arm.into(),
                skill: k,
                frame: c.name.clone(),
            }
            .into());
        }
        let verdict = if pin {
            Decision::Selected(Selected::Pinned)
        } else {
            Decision::Dropped(Dropped::Excluded)
        };
        if links[i].linked {
            // Excluding a linked frame changes nothing: it is not a candidate.
            rulings[i].note(verdict);
        } else {
            rulings[i].decide(verdict);
        }
    }
    let mut selection = Selection { omega, rulings };
    if !(0..links.len()).any(|i| selection.selected(i)) {
        // Every skill needs at least one stream: fall back to the most precise candidate.
        let omega = &selection.omega;
        let best = pool
            .iter()
            .copied()
            .max_by(|a, b| omega[*a].total_cmp(&omega[*b]))
            .ok_or_else(|| TrainError::NothingToFollow {
                arm: arm.into(),
                skill: k,
            })?;
        let verdict = Decision::Selected(Selected::Fallback { omega: omega[best] });
        selection.rulings[best].decide(verdict);
    }
    Ok(selection)
}

/// The multi-stream skill policy on `S` (the selected frames' per-step Gaussians and the
/// gripper command) and its entry in the report.
fn assemble_skill<B: BasePolicy, S: StreamModel>(
    ctx: &ArmContext<'_, B>,
    skill: &SkillSamples,
    candidates: &[Candidate],
    streams: Vec<FrameStream<S>>,
    links: Vec<LinkDecision>,
    selection: Selection,
    hand: Hand,
) -> (SkillModel, SkillReport) {
    let k = skill.k;
    let same = same_frames(&streams);
    let mut frames = Vec::with_capacity(candidates.len());
    let mut frame_reports = Vec::with_capacity(candidates.len());
    for (i, (((c, s), l), ruling)) in candidates
        .iter()
        .zip(streams)
        .zip(links)
        .zip(selection.rulings)
        .enumerate()
    {
        let selected = matches!(ruling.decision, Decision::Selected(_));
        let steps = if selected {
            (0..skill.n_steps)
                .map(|t| StepGaussian::from_gaussian(s.stream.marginal(t)))
                .collect()
        } else {
            Vec::new()
        };
        let (local_mean, local_std) = local_summary(&s.stream);
        frame_reports.push(FrameReport {
            name: c.name.clone(),
            kind: c.kind,
            m_curve: l.m_curve,
            local_mean,
            local_std,
            evidence: l.evidence,
            omega: selection.omega[i],
            decision: ruling.decision,
            history: ruling.history,
            same_as: same[i]
                .iter()
                .map(|j| candidates[*j].name.clone())
                .collect(),
            shared_by: 1,
        });
        frames.push(FrameModel {
            name: c.name.clone(),
            kind: c.kind,
            source_skill: c.skill,
            arm: (c.kind == FrameKind::OtherArm).then(|| c.source.clone()),
            omega: selection.omega[i],
            linked: l.linked,
            selected,
            symmetry: frame_symmetry(ctx.cfg, c),
            steps,
            shared_by: 1,
            gmm: s
                .stream
                .mixture()
                .filter(|_| selected)
                .map(crate::model::GmmModel::from_mixture),
        });
    }
    let spans = ctx
        .demos
        .iter()
        .zip(ctx.bounds)
        .map(|(d, b)| (d.arms[ctx.arm].ee.t[b[k]], d.arms[ctx.arm].ee.t[b[k + 1]]))
        .collect();
    (
        SkillModel {
            n_steps: skill.n_steps,
            gripper: skill.gripper.clone(),
            frames,
            hand: hand.clone(),
        },
        SkillReport {
            index: k,
            n_steps: skill.n_steps,
            spans,
            frames: frame_reports,
            hand,
        },
    )
}

/// Per step, the stream's mean local position averaged over x, y, z, and its total position
/// std `√tr Σ_pos` (the left axis of the paper's Fig. 3), metres.
fn local_summary<S: StreamModel>(stream: &S) -> (Vec<f64>, Vec<f64>) {
    (0..stream.n_steps())
        .map(|t| {
            let g = stream.marginal(t);
            let p = g.mean.translation.vector;
            let tr = g.cov.fixed_view::<3, 3>(0, 0).trace().max(0.0);
            ((p.x + p.y + p.z) / 3.0, tr.sqrt())
        })
        .unzip()
}

/// The jaw turn of `arm` in demo `n` at fractional sample `x` (identity when unknown).
fn jaw_at(jaws: &Hands, arm: &str, n: usize, x: f64) -> Pose {
    let Some((bounds, offsets)) = jaws.get(arm) else {
        return Pose::identity();
    };
    offsets
        .get(segment::skill_at(&bounds[n], x))
        .and_then(|o| o.get(n))
        .copied()
        .unwrap_or_else(Pose::identity)
}

/// Per demo, the offset from the end-effector to the pose a skill models (see `hand`): among
/// the hand's variants (for a carried object, taken through the grasp at the skill's start, the
/// object as tracked then), the one that agrees best with demo 0 where the skill ends.
fn align_hand(
    hand: &Hand,
    carried: Option<&str>,
    demos: &[Demonstration],
    skill: &SkillSamples,
    references: &[hand::Reference<'_>],
) -> Vec<Pose> {
    let variants: Vec<Vec<Pose>> = demos
        .iter()
        .zip(&skill.idx)
        .zip(&skill.ee_world)
        .map(|((d, ix), ee)| {
            let object = carried
                .and_then(|f| d.frames.get(f))
                .map(|track| track.at_index(ix[0]));
            hand.offsets(object.as_ref(), &ee[0])
        })
        .collect();
    hand::align(&skill.ee_world, &variants, references)
}

/// The declared n-fold symmetry of an object frame (`None` for other kinds and n ≤ 1).
fn object_symmetry(cfg: &TrainConfig, c: &Candidate) -> Option<u32> {
    (c.kind == FrameKind::Object)
        .then(|| cfg.symmetries.get(&c.name).copied())
        .flatten()
        .filter(|n| *n > 1)
}

/// The n-fold symmetry of a frame about its z axis (`None` for n ≤ 1): an object's as
/// declared; another arm's is its open jaws' fold.
///
/// Why another arm's frame too: this arm's pose in it is taught relative to that hand, which
/// looks the same after a half turn of its open jaws, and which way round that arm's own
/// training turns its jaws is decided by its own streams alone. Where those cannot tell (a
/// symmetric cube grasped from above, the demos' wrists a quarter turn apart), one demo of
/// five lands a half turn off the others and the stream spreads by 48°, no longer telling
/// the receiving hand which side of the cube is free (HandOver on the twin, seed 7). Aligned
/// per demo as a symmetric object is, and turned at run time by agreement, the stream keeps
/// what the demos share.
fn frame_symmetry(cfg: &TrainConfig, c: &Candidate) -> Option<u32> {
    match c.kind {
        FrameKind::OtherArm => Some(cfg.jaw_symmetry).filter(|n| *n > 1),
        _ => object_symmetry(cfg, c),
    }
}

/// The gripper command per step: closed (0) where most demos had commanded it closed, else
/// the demos' mean full opening.
///
/// Demos record the *measured* opening, which stops at the object's width when the jaws close
/// on it; replaying that as a command would never close the gripper. The binary command of
/// [`segment::commanded_closed`] is what the operator actually did.
fn gripper_command(
    demos: &[Demonstration],
    arm: &str,
    idx: &[Vec<f64>],
    n_steps: usize,
) -> Vec<f64> {
    let open = demos
        .iter()
        .map(|d| segment::opening_range(&d.arms[arm].gripper.v).1)
        .sum::<f64>()
        / demos.len() as f64;
    let closed: Vec<Vec<bool>> = demos
        .iter()
        .map(|d| segment::commanded_closed(&d.arms[arm].gripper.v))
        .collect();
    (0..n_steps)
        .map(|s| {
            let n = closed
                .iter()
                .zip(idx)
                .filter(|(c, ix)| c[(ix[s].round() as usize).min(c.len() - 1)])
                .count();
            if 2 * n > demos.len() { 0.0 } else { open }
        })
        .collect()
}

/// Selected frames whose poses differ by less than this (metres, radians) from one fixed
/// transform, in every demo and step, carry the same information.
const SAME_POSITION: f64 = 1e-4;
const SAME_ROTATION: f64 = 1e-3;

/// Per candidate, the other candidates that are the same frame to the data: one fixed
/// transform apart in every demo and step of the skill (see `FrameModel::shared_by`, which
/// [`super::share_evidence`] sets from this once the selection is final).
///
/// Why: such frames' streams are copies. In the first skill of demos that all start at the
/// same pose, the world, the start pose (this arm's virtual frame) and a resting other arm are
/// one frame; each claimed the full precision, and from two demos whose cubes happened to
/// give the same grasp yaw the three outvoted the cube three to one (handover, 0.68 of
/// episodes).
fn same_frames<S>(streams: &[FrameStream<S>]) -> Vec<Vec<usize>> {
    let same = |a: &FrameStream<S>, b: &FrameStream<S>| -> bool {
        let Some(r0) = a
            .frame_world
            .first()
            .and_then(|d| d.first())
            .zip(b.frame_world.first().and_then(|d| d.first()))
            .map(|(x, y)| x.inv_mul(y))
        else {
            return false;
        };
        a.frame_world.iter().zip(&b.frame_world).all(|(fa, fb)| {
            fa.iter().zip(fb).all(|(x, y)| {
                let (dp, dr) = pose::distance(&x.inv_mul(y), &r0);
                dp < SAME_POSITION && dr < SAME_ROTATION
            })
        })
    };
    (0..streams.len())
        .map(|i| {
            (0..streams.len())
                .filter(|j| *j != i && same(&streams[i], &streams[*j]))
                .collect()
        })
        .collect()
}
