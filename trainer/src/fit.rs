//! Algorithm 1 of the paper, per arm: segment → per skill: streams of every candidate, link
//! analysis, virtual frames, selection → the model and the report.
//!
//! Generic over the base policy through [`BasePolicy`]; [`train`] uses MiDiGaP-style streams.

use std::collections::BTreeMap;
use std::time::Instant;

use dynamac_core::pose::{self, Pose};
use dynamac_core::{ArmTrack, Dataset, Demonstration};

use crate::config::TrainConfig;
use crate::error::TrainError;
use crate::hand::{self, Hand};
use crate::links::{self, LinkEvidence};
use crate::model::{
    ArmModel, FORMAT, FrameKind, FrameModel, Model, SkillModel, StepGaussian, VERSION,
};
use crate::overrides::Overrides;
use crate::report::{ArmReport, FrameReport, SkillReport, TrainReport};
use crate::segment::{self, Boundaries};
use crate::select;
use crate::stream::{BasePolicy, MiDiGaP, StreamModel};

/// A candidate frame of an arm and where its pose comes from in the demos.
#[derive(Debug, Clone)]
struct Candidate {
    name: String,
    kind: FrameKind,
    /// Object frame name or other arm name.
    source: String,
    /// Virtual frames: the skill whose start pose they are.
    skill: Option<usize>,
}

/// Poses per demo and step.
type PerDemo = Vec<Vec<Pose>>;

/// Per arm: its skill boundaries per demo and, per skill and demo, the turn of its jaws.
type Hands = BTreeMap<String, (Boundaries, Vec<Vec<Pose>>)>;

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

/// Progress of a training run: `(done, total)` units of work (skills over all arms).
pub type Progress<'a> = &'a mut dyn FnMut(usize, usize);

/// Trains DynaMAC (or the configured ablation) with MiDiGaP-style streams.
pub fn train(
    dataset: &Dataset,
    config: &TrainConfig,
    overrides: &Overrides,
) -> Result<(Model, TrainReport), TrainError> {
    train_with(
        &MiDiGaP {
            estimation: config.estimation,
        },
        dataset,
        config,
        overrides,
        &mut |_, _| {},
    )
}

/// Trains with any base policy, reporting progress.
pub fn train_with<B: BasePolicy>(
    base: &B,
    dataset: &Dataset,
    config: &TrainConfig,
    overrides: &Overrides,
    progress: Progress<'_>,
) -> Result<(Model, TrainReport), TrainError> {
    let start = Instant::now();
    let declared = overrides.declared(config);
    let config = &declared;
    if dataset.demos.len() < config.min_demos.max(2) {
        return Err(TrainError::TooFewDemos {
            needed: config.min_demos.max(2),
            got: dataset.demos.len(),
        });
    }
    let resampled = Dataset {
        rate_hz: config.rate_hz,
        ..dataset.clone()
    }
    .resampled()
    .map_err(|e| TrainError::Data(e.to_string()))?;
    let demos = &resampled.demos;
    let arm_names: Vec<String> = demos[0].arms.keys().cloned().collect();
    for o in overrides
        .boundaries
        .keys()
        .chain(overrides.links.iter().map(|l| &l.arm))
        .chain(overrides.frames.iter().map(|f| &f.arm))
    {
        if !arm_names.contains(o) {
            return Err(TrainError::Override(format!(
                "names arm `{o}`, dataset has {arm_names:?}"
            )));
        }
    }

    let mut per_arm = Vec::new();
    for arm in &arm_names {
        let tracks: Vec<&ArmTrack> = demos.iter().map(|d| &d.arms[arm]).collect();
        let bounds = match overrides.boundaries.get(arm) {
            Some(times) => segment::boundaries_from_times(arm, &tracks, times, config.rate_hz)?,
            None => segment::segment_arm(arm, &tracks, config.rate_hz, &config.segmentation)?,
        };
        per_arm.push((arm.clone(), bounds));
    }
    let total: usize = per_arm.iter().map(|(_, b)| b[0].len() - 1).sum();
    let mut done = 0;

    // Another arm's frame is that arm's end-effector turned by its jaw variant (see `hand`): a
    // gripper that turned its open jaws the other way must not turn the frame this arm
    // follows. (Not its full hand: a carrying arm's hand is the carried object, which is a
    // frame of its own; counting it twice would double its weight in the product.) Jaw turns
    // are known only after fitting, so fit again with them until they no longer change (one
    // extra pass when any arm turns its jaws).
    let mut jaws: Hands = BTreeMap::new();
    let mut passes = 0;
    let (arms, reports) = loop {
        passes += 1;
        let mut arms = Vec::new();
        let mut reports = Vec::new();
        let mut fitted_hands: Hands = BTreeMap::new();
        for (arm, bounds) in &per_arm {
            let mut candidates = Vec::new();
            if config.world_frame {
                candidates.push(Candidate {
                    name: "world".into(),
                    kind: FrameKind::World,
                    source: String::new(),
                    skill: None,
                });
            }
            for name in demos[0].frames.keys() {
                candidates.push(Candidate {
                    name: name.clone(),
                    kind: FrameKind::Object,
                    source: name.clone(),
                    skill: None,
                });
            }
            for other in arm_names.iter().filter(|o| *o != arm) {
                candidates.push(Candidate {
                    name: format!("{other}_ee"),
                    kind: FrameKind::OtherArm,
                    source: other.clone(),
                    skill: None,
                });
            }
            let (model, report, offsets) = fit_arm(
                base,
                arm,
                demos,
                bounds,
                candidates,
                config,
                overrides,
                &jaws,
                &mut || {
                    if passes == 1 {
                        done += 1;
                        progress(done, total);
                    }
                },
            )?;
            fitted_hands.insert(arm.clone(), (bounds.clone(), offsets));
            arms.push(model);
            reports.push(report);
        }
        let bare = fitted_hands
            .values()
            .all(|(_, o)| o.iter().flatten().all(|p| *p == Pose::identity()));
        if (passes == 1 && bare) || fitted_hands == jaws || passes == 3 {
            break (arms, reports);
        }
        jaws = fitted_hands;
    };
    let (mut arms, mut reports) = (arms, reports);
    if config.method.selection() && config.method.virtual_frames() {
        crate::stale::deselect(&mut arms, &mut reports);
    }
    for o in &overrides.links {
        check_override_target(&reports, &o.arm, o.skill, &o.frame)?;
    }
    for o in &overrides.frames {
        check_override_target(&reports, &o.arm, o.skill, &o.frame)?;
    }

    let model = Model {
        format: FORMAT.into(),
        version: VERSION,
        created_by: format!("dynamac-trainer {}", env!("CARGO_PKG_VERSION")),
        task: dataset.task.clone(),
        config: config.clone(),
        arms,
    };
    let report = TrainReport {
        task: dataset.task.clone(),
        method: config.method,
        n_demos: demos.len(),
        rate_hz: config.rate_hz,
        arms: reports,
        fit_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok((model, report))
}

fn check_override_target(
    reports: &[ArmReport],
    arm: &str,
    skill: usize,
    frame: &str,
) -> Result<(), TrainError> {
    let a = reports
        .iter()
        .find(|r| r.arm == arm)
        .ok_or_else(|| TrainError::Override(format!("unknown arm `{arm}`")))?;
    let s = a.skills.get(skill).ok_or_else(|| {
        TrainError::Override(format!(
            "arm `{arm}` has {} skills, override names skill {skill}",
            a.skills.len()
        ))
    })?;
    if s.frame(frame).is_none() {
        let names: Vec<&str> = s.frames.iter().map(|f| f.name.as_str()).collect();
        return Err(TrainError::Override(format!(
            "arm `{arm}` skill {skill} has no frame `{frame}` (has {names:?})"
        )));
    }
    Ok(())
}

/// Pose of a candidate frame in demo `n` at fractional sample `x`.
///
/// A virtual frame is the pose skill `j` models (its hand, `hand_offset`) at that skill's start.
/// Another arm's frame is that arm's end-effector turned by its jaws, `other_hand(arm, x)`.
#[allow(clippy::too_many_arguments)]
fn frame_pose(
    c: &Candidate,
    demo: &Demonstration,
    arm: &str,
    bounds: &[usize],
    x: f64,
    dynamic: bool,
    hand_offset: impl Fn(usize) -> Pose,
    other_hand: impl Fn(&str, f64) -> Pose,
) -> Pose {
    let x = if dynamic { x } else { 0.0 };
    let sample = |track: &dynamac_core::PoseTrack| {
        if dynamic {
            track.at_index(x)
        } else {
            track.poses[0]
        }
    };
    match c.kind {
        FrameKind::World => Pose::identity(),
        FrameKind::Virtual => {
            let j = c.skill.unwrap_or(0);
            demo.arms[arm].ee.poses[bounds[j]] * hand_offset(j)
        }
        FrameKind::Object => sample(&demo.frames[&c.source]),
        // Frozen frames are frozen unturned: the jaws' turn is chosen after the snapshot.
        FrameKind::OtherArm if !dynamic => sample(&demo.arms[&c.source].ee),
        FrameKind::OtherArm => sample(&demo.arms[&c.source].ee) * other_hand(&c.source, x),
    }
}

#[allow(clippy::too_many_arguments)]
fn fit_arm<B: BasePolicy>(
    base: &B,
    arm: &str,
    demos: &[Demonstration],
    bounds: &Boundaries,
    mut candidates: Vec<Candidate>,
    cfg: &TrainConfig,
    ov: &Overrides,
    jaws: &Hands,
    tick: &mut dyn FnMut(),
) -> Result<(ArmModel, ArmReport, Vec<Vec<Pose>>), TrainError> {
    let method = cfg.method;
    let n_skills = bounds[0].len() - 1;
    let mut skills = Vec::with_capacity(n_skills);
    let mut skill_reports = Vec::with_capacity(n_skills);
    // Frames linked in the previous skill (a link may persist through a hold).
    let mut previously_linked: Vec<String> = Vec::new();
    // Per skill, per demo: the offset from the end-effector to the pose the skill models.
    let mut hand_offsets: Vec<Vec<Pose>> = Vec::with_capacity(n_skills);
    // Per skill, per demo: the turn of the jaws in effect (chosen by the last open-jaw skill;
    // what another arm's frame of this arm is turned by).
    let mut jaw_offsets: Vec<Vec<Pose>> = Vec::with_capacity(n_skills);
    for k in 0..n_skills {
        if method.virtual_frames() {
            // V ← V ∪ {EE_{t_k}}: the end-effector pose at this skill's start, kept for later skills.
            candidates.push(Candidate {
                name: format!("{arm}_ee@skill{k}"),
                kind: FrameKind::Virtual,
                source: arm.into(),
                skill: Some(k),
            });
        }
        let idx = segment::normalised_indices(bounds, k);
        let n_steps = idx[0].len();
        let ee_world: Vec<Vec<Pose>> = demos
            .iter()
            .zip(&idx)
            .map(|(d, ix)| ix.iter().map(|x| d.arms[arm].ee.at_index(*x)).collect())
            .collect();
        let gripper = gripper_command(demos, arm, &idx, n_steps);

        struct Fitted<S> {
            stream: S,
            /// `M_t` per step, computed once for link analysis and the report.
            m_curve: Vec<f64>,
            evidence: Option<LinkEvidence>,
            linked: bool,
            overridden: bool,
            /// World poses per demo and step (turned for symmetric frames).
            frame_world: Vec<Vec<Pose>>,
        }
        // Streams of candidate `c` seen by the modelled poses `hand_world[demo][step]`.
        let fit_candidate = |c: &Candidate,
                             hand_world: &[Vec<Pose>],
                             offsets: &[Vec<Pose>]|
         -> Result<(PerDemo, PerDemo, B::Stream), TrainError> {
            let mut frame_world: Vec<Vec<Pose>> = demos
                .iter()
                .enumerate()
                .map(|(n, d)| {
                    idx[n]
                        .iter()
                        .map(|x| {
                            frame_pose(
                                c,
                                d,
                                arm,
                                &bounds[n],
                                *x,
                                method.dynamic_frames(),
                                |j| offsets.get(j).map_or_else(Pose::identity, |o| o[n]),
                                |other, x| jaw_at(jaws, other, n, x),
                            )
                        })
                        .collect()
                })
                .collect();
            if let Some(n) = object_symmetry(cfg, c) {
                crate::symmetry::align(&mut frame_world, hand_world, n);
            }
            let local: Vec<Vec<Pose>> = frame_world
                .iter()
                .zip(hand_world)
                .map(|(fw, ew)| {
                    fw.iter()
                        .zip(ew)
                        .map(|(f, e)| pose::to_local(f, e))
                        .collect()
                })
                .collect();
            let stream = base.fit_stream(&local)?;
            Ok((frame_world, local, stream))
        };
        // Link analysis sees the end-effector itself (this skill's virtual frame unturned).
        hand_offsets.push(vec![Pose::identity(); demos.len()]);
        let jaws_stay_closed = k > 0 && gripper.first().is_some_and(|g| *g == 0.0);
        let mut fitted = Vec::with_capacity(candidates.len());
        for c in &candidates {
            let (frame_world, local, stream) = fit_candidate(c, &ee_world, &hand_offsets)?;
            let m_curve = stream.gmsd_curve();
            let mut evidence = matches!(c.kind, FrameKind::Object | FrameKind::OtherArm)
                .then(|| links::analyse(&m_curve, &local, &ee_world, &frame_world, &cfg.links));
            if let Some(e) = evidence.as_mut()
                && !e.linked
                && jaws_stay_closed
                && previously_linked.contains(&c.name)
                && links::persists(&local, &cfg.links)
            {
                e.linked = true;
                e.persisted = true;
            }
            let analysed = method.link_analysis() && evidence.as_ref().is_some_and(|e| e.linked);
            let forced = ov.link(arm, k, &c.name);
            fitted.push(Fitted {
                stream,
                m_curve,
                evidence,
                linked: forced.unwrap_or(analysed),
                overridden: forced.is_some(),
                frame_world,
            });
        }

        // What this skill models: the carried object, open jaws, or the end-effector.
        let carried = cfg
            .carried_object
            .then(|| {
                candidates
                    .iter()
                    .zip(&fitted)
                    .position(|(c, f)| c.kind == FrameKind::Object && f.linked)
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
            gripper.first().is_some_and(|g| *g > 0.0),
            k == 0,
        );
        jaw_offsets.push(match k {
            0 => vec![Pose::identity(); demos.len()],
            _ => jaw_offsets[k - 1].clone(),
        });
        match &hand {
            Hand::Kept => hand_offsets[k] = hand_offsets[k - 1].clone(),
            Hand::Jaws { .. } | Hand::Carried { .. } => {
                let references: Vec<hand::Reference<'_>> = candidates
                    .iter()
                    .zip(&fitted)
                    .filter(|(c, f)| c.kind != FrameKind::Virtual && !f.linked)
                    .map(|(c, f)| hand::Reference {
                        poses: &f.frame_world,
                        symmetry: object_symmetry(cfg, c).unwrap_or(1),
                    })
                    .collect();
                let carried_frame = carried.map(|i| candidates[i].source.as_str());
                let chosen = align_hand(&hand, carried_frame, demos, &idx, &ee_world, &references);
                if matches!(hand, Hand::Jaws { .. }) {
                    jaw_offsets[k] = chosen.clone();
                }
                hand_offsets[k] = chosen;
            }
            Hand::EndEffector => {}
        }
        if hand_offsets[k].iter().any(|c| *c != Pose::identity()) {
            // Unlinked streams see the modelled pose; linked ones keep what link analysis saw.
            let hand_world: Vec<Vec<Pose>> = ee_world
                .iter()
                .zip(&hand_offsets[k])
                .map(|(e, c)| e.iter().map(|p| p * c).collect())
                .collect();
            for (c, f) in candidates.iter().zip(fitted.iter_mut()) {
                if !f.linked {
                    let (frame_world, _, stream) = fit_candidate(c, &hand_world, &hand_offsets)?;
                    f.m_curve = stream.gmsd_curve();
                    f.stream = stream;
                    f.frame_world = frame_world;
                }
            }
        }

        // Selection over the unlinked candidates and the virtual frames.
        let pool: Vec<usize> = (0..fitted.len()).filter(|i| !fitted[*i].linked).collect();
        // ω per block, then the larger: a determinant over all six axes mixes metres and
        // radians, so a frame that pins the rotation to a milliradian (a virtual frame while
        // carrying) outweighs one that pins the position to millimetres (the peg the cup goes
        // onto) and the latter would be dropped. Selecting on each block keeps both; the
        // product then takes each axis from the stream that is precise in it. This is the
        // paper's weighted-precision remark made concrete.
        let (pos, rot): (Vec<Vec<f64>>, Vec<Vec<f64>>) = pool
            .iter()
            .map(|i| fitted[*i].stream.log_det_block_curves())
            .unzip();
        let (wp, wr) = (select::omega(&pos), select::omega(&rot));
        let w: Vec<f64> = wp.iter().zip(&wr).map(|(a, b)| a.max(*b)).collect();
        let mut omega = vec![0.0; fitted.len()];
        for (p, i) in pool.iter().enumerate() {
            omega[*i] = w[p];
        }
        let mut selected: Vec<bool> = (0..fitted.len())
            .map(|i| !fitted[i].linked && (!method.selection() || omega[i] > cfg.tau_omega))
            .collect();
        let mut sel_overridden = vec![false; fitted.len()];
        for (i, c) in candidates.iter().enumerate() {
            if let Some(s) = ov.frame(arm, k, &c.name) {
                if s && fitted[i].linked {
                    return Err(TrainError::Override(format!(
                        "arm `{arm}` skill {k}: frame `{}` is pinned but linked; suppress the link too",
                        c.name
                    )));
                }
                selected[i] = s;
                sel_overridden[i] = true;
            }
        }
        if !selected.iter().any(|s| *s) {
            // Every skill needs at least one stream: fall back to the most precise candidate.
            if let Some(best) = pool
                .iter()
                .copied()
                .max_by(|a, b| omega[*a].total_cmp(&omega[*b]))
            {
                selected[best] = true;
            } else {
                return Err(TrainError::Data(format!(
                    "arm `{arm}` skill {k}: every candidate frame is linked; nothing to drive the skill"
                )));
            }
        }

        let mut frames = Vec::with_capacity(candidates.len());
        let mut frame_reports = Vec::with_capacity(candidates.len());
        for (i, (c, f)) in candidates.iter().zip(fitted).enumerate() {
            let steps = if selected[i] {
                (0..n_steps)
                    .map(|t| StepGaussian::from_gaussian(f.stream.marginal(t)))
                    .collect()
            } else {
                Vec::new()
            };
            frame_reports.push(FrameReport {
                name: c.name.clone(),
                kind: c.kind,
                m_curve: f.m_curve,
                evidence: f.evidence,
                linked: f.linked,
                omega: omega[i],
                selected: selected[i],
                overridden: f.overridden || sel_overridden[i],
                stale: false,
            });
            frames.push(FrameModel {
                name: c.name.clone(),
                kind: c.kind,
                source_skill: c.skill,
                arm: (c.kind == FrameKind::OtherArm).then(|| c.source.clone()),
                omega: omega[i],
                linked: f.linked,
                selected: selected[i],
                symmetry: object_symmetry(cfg, c),
                steps,
            });
        }
        let spans = demos
            .iter()
            .zip(bounds)
            .map(|(d, b)| (d.arms[arm].ee.t[b[k]], d.arms[arm].ee.t[b[k + 1]]))
            .collect();
        previously_linked = candidates
            .iter()
            .zip(&frames)
            .filter(|(_, f)| f.linked)
            .map(|(c, _)| c.name.clone())
            .collect();
        skills.push(SkillModel {
            n_steps,
            gripper,
            frames,
            hand: hand.clone(),
        });
        skill_reports.push(SkillReport {
            index: k,
            n_steps,
            spans,
            frames: frame_reports,
            hand,
        });
        tick();
    }
    let report = ArmReport {
        arm: arm.into(),
        boundaries: bounds.clone(),
        skills: skill_reports,
    };
    Ok((
        ArmModel {
            name: arm.into(),
            skills,
        },
        report,
        jaw_offsets,
    ))
}

/// Per demo, the offset from the end-effector to the pose a skill models (see `hand`): among
/// the hand's variants (for a carried object, taken through the grasp at the skill's start, the
/// object as tracked then), the one that agrees best with demo 0 where the skill ends.
fn align_hand(
    hand: &Hand,
    carried: Option<&str>,
    demos: &[Demonstration],
    idx: &[Vec<f64>],
    ee_world: &[Vec<Pose>],
    references: &[hand::Reference<'_>],
) -> Vec<Pose> {
    let variants: Vec<Vec<Pose>> = demos
        .iter()
        .zip(idx)
        .zip(ee_world)
        .map(|((d, ix), ee)| {
            let object = carried
                .and_then(|f| d.frames.get(f))
                .map(|track| track.at_index(ix[0]));
            hand.offsets(object.as_ref(), &ee[0])
        })
        .collect();
    hand::align(ee_world, &variants, references)
}

/// The declared n-fold symmetry of an object frame (`None` for other kinds and n ≤ 1).
fn object_symmetry(cfg: &TrainConfig, c: &Candidate) -> Option<u32> {
    (c.kind == FrameKind::Object)
        .then(|| cfg.symmetries.get(&c.name).copied())
        .flatten()
        .filter(|n| *n > 1)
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

/// Frame names per arm a dataset offers as candidates (for reports before training).
pub fn candidate_names(
    demo: &Demonstration,
    config: &TrainConfig,
) -> BTreeMap<String, Vec<String>> {
    let arms: Vec<&String> = demo.arms.keys().collect();
    arms.iter()
        .map(|a| {
            let mut v = Vec::new();
            if config.world_frame {
                v.push("world".to_string());
            }
            v.extend(demo.frames.keys().cloned());
            v.extend(arms.iter().filter(|o| *o != a).map(|o| format!("{o}_ee")));
            ((*a).clone(), v)
        })
        .collect()
}
