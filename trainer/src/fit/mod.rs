//! Algorithm 1 of the paper, for every arm of a dataset.
//!
//! ```text
//! {t_k} ← segment the task into skills                  segment::segment_arm
//! V ← ∅
//! for k = 1..K                                           skill::fit_arm
//!     V ← V ∪ {EE_{t_k}}                                 candidates::virtual_frame
//!     streams of every candidate                         skill::frame_streams
//!     C ← frames not linked (M_t ≥ τ_M, co-motion)       skill::analyse_links
//!     what the skill models (jaws, carried object)       skill::fit_hand
//!     S ← {c ∈ C ∪ V | ω(c) > τ_ω}                       skill::select_frames
//!     fit the multi-stream skill policy on S             skill::assemble_skill
//! sequence the skill policies                            (the model's skill order)
//! ```
//!
//! Bimanual: each arm's candidates include the other arm's end-effector; no leader anywhere.
//! Generic over the base policy through [`BasePolicy`]; [`train`] uses the one the
//! configuration names ([`ConfiguredBase`]).

mod cache;
mod candidates;
mod skill;

pub use cache::FitCache;
pub use candidates::candidate_names;

use std::collections::BTreeMap;
use std::time::Instant;

use dynamac_core::pose::Pose;
use dynamac_core::{ArmTrack, Control, Dataset};

use crate::config::TrainConfig;
use crate::error::{OverrideError, TrainError};
use crate::model::{ArmModel, FORMAT, Model, VERSION};
use crate::overrides::Overrides;
use crate::report::{ArmReport, TrainReport};
use crate::segment::{self, Boundaries, BoundaryCause};
use crate::stream::{BasePolicy, ConfiguredBase};

/// Per arm: its skill boundaries per demo and, per skill and demo, the turn of its jaws.
type Hands = BTreeMap<String, (Boundaries, Vec<Vec<Pose>>)>;

/// Trains DynaMAC (or the configured ablation) with the configured base policy (MiDiGaP
/// unless `config.base` says otherwise).
pub fn train(
    dataset: &Dataset,
    config: &TrainConfig,
    overrides: &Overrides,
) -> Result<(Model, TrainReport), TrainError> {
    train_with(
        &ConfiguredBase::from(config),
        dataset,
        config,
        overrides,
        Control::none(),
    )
}

/// Trains with any base policy. `control` receives `(skills done, skills in all arms)` and
/// can cancel between skills ([`TrainError::Cancelled`]).
pub fn train_with<B: BasePolicy>(
    base: &B,
    dataset: &Dataset,
    config: &TrainConfig,
    overrides: &Overrides,
    control: Control<'_>,
) -> Result<(Model, TrainReport), TrainError> {
    fit(base, dataset, config, overrides, control, None)
}

/// [`train_with`], reusing what earlier trainings of the same demos left in `cache` (the
/// resampled demos, streams of identical local poses): a review that changes a threshold
/// trains again at a fraction of the cost, with exactly the same result.
pub fn train_cached<B: BasePolicy>(
    base: &B,
    dataset: &Dataset,
    config: &TrainConfig,
    overrides: &Overrides,
    control: Control<'_>,
    cache: &FitCache<B::Stream>,
) -> Result<(Model, TrainReport), TrainError> {
    fit(base, dataset, config, overrides, control, Some(cache))
}

fn fit<B: BasePolicy>(
    base: &B,
    dataset: &Dataset,
    config: &TrainConfig,
    overrides: &Overrides,
    control: Control<'_>,
    cache: Option<&FitCache<B::Stream>>,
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
    let resample = || {
        Dataset {
            rate_hz: config.rate_hz,
            ..dataset.clone()
        }
        .resampled()
        .map_err(|source| TrainError::Resample {
            rate_hz: config.rate_hz,
            source,
        })
    };
    if let Some(c) = cache {
        c.use_base(&config.base);
    }
    let resampled = match cache {
        Some(c) => c.resampled(dataset, config.rate_hz, resample)?,
        None => std::sync::Arc::new(resample()?),
    };
    let demos = &resampled.demos;
    let arm_names: Vec<String> = demos[0].arms.keys().cloned().collect();
    check_override_arms(overrides, &arm_names)?;

    let per_arm = segment_arms(demos, &arm_names, config, overrides)?;
    let total: usize = per_arm.iter().map(|s| s.bounds[0].len() - 1).sum();
    let mut done = 0;
    let arm_refs: Vec<&String> = arm_names.iter().collect();
    let objects: Vec<&String> = demos[0].frames.keys().collect();

    // Another arm's frame is that arm's end-effector turned by its jaw variant (see `hand`): a
    // gripper that turned its open jaws the other way must not turn the frame this arm
    // follows. (Not its full hand: a carrying arm's hand is the carried object, which is a
    // frame of its own; counting it twice would double its weight in the product.) Jaw turns
    // are known only after fitting, so fit again with them until they no longer change (one
    // extra pass when any arm turns its jaws).
    let mut jaws: Hands = BTreeMap::new();
    let mut passes = 0;
    let (mut arms, mut reports) = loop {
        passes += 1;
        let mut arms = Vec::new();
        let mut reports = Vec::new();
        let mut fitted_hands: Hands = BTreeMap::new();
        for Segmented {
            arm,
            bounds,
            causes,
        } in &per_arm
        {
            let ctx = skill::ArmContext {
                base,
                arm,
                demos,
                bounds,
                cfg: config,
                overrides,
                jaws: &jaws,
                cache,
            };
            let candidates = candidates::candidate_frames(arm, &arm_refs, &objects, config);
            let fitted = skill::fit_arm(&ctx, candidates, &mut || {
                if control.is_cancelled() {
                    return Err(TrainError::Cancelled);
                }
                if passes == 1 {
                    done += 1;
                    control.report(done, total);
                }
                Ok(())
            })?;
            fitted_hands.insert(arm.clone(), (bounds.clone(), fitted.jaw_offsets));
            arms.push(fitted.model);
            reports.push(ArmReport {
                causes: causes.clone(),
                ..fitted.report
            });
        }
        let bare = fitted_hands
            .values()
            .all(|(_, o)| o.iter().flatten().all(|p| *p == Pose::identity()));
        if (passes == 1 && bare) || fitted_hands == jaws || passes == 3 {
            break (arms, reports);
        }
        jaws = fitted_hands;
    };
    if config.method.selection() && config.method.virtual_frames() {
        crate::stale::deselect(&mut arms, &mut reports);
        crate::stale::deselect_derived(&mut arms, &mut reports);
        crate::stale::deselect_followers(&mut arms, &mut reports, demos);
    }
    share_evidence(&mut arms, &mut reports);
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
    check_loads(&model)?;
    let report = TrainReport {
        format: crate::report::REPORT_FORMAT.into(),
        version: crate::report::REPORT_VERSION,
        task: dataset.task.clone(),
        method: config.method,
        n_demos: demos.len(),
        rate_hz: config.rate_hz,
        arms: reports,
        fit_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok((model, report))
}

/// The invariant that a trained model loads: the assembled model passes the validation
/// [`Model::load`] applies (every skill follows a frame, every selected frame has its steps,
/// every number is in range), so training never hands out a model that `inspect` or a robot
/// would refuse.
fn check_loads(model: &Model) -> Result<(), TrainError> {
    model
        .validate("the trained model")
        .map_err(|e| TrainError::InvalidModel {
            source: Box::new(e),
        })
}

/// One arm's `{t_k}` per demo, and where each interior boundary came from.
struct Segmented {
    arm: String,
    bounds: Boundaries,
    causes: Vec<Vec<BoundaryCause>>,
}

/// `{t_k}` per arm: the human's boundaries where `annotations.toml` gives them, else
/// segmentation by gripper events (and speed minima when configured).
fn segment_arms(
    demos: &[dynamac_core::Demonstration],
    arm_names: &[String],
    config: &TrainConfig,
    overrides: &Overrides,
) -> Result<Vec<Segmented>, TrainError> {
    arm_names
        .iter()
        .map(|arm| {
            let tracks: Vec<&ArmTrack> = demos.iter().map(|d| &d.arms[arm]).collect();
            let (bounds, causes) = match overrides.boundaries.get(arm) {
                Some(times) => {
                    let b = segment::boundaries_from_times(arm, &tracks, times, config.rate_hz)?;
                    let c = b
                        .iter()
                        .map(|d| vec![BoundaryCause::Human; d.len().saturating_sub(2)])
                        .collect();
                    (b, c)
                }
                None => match overrides.boundary_edits.get(arm) {
                    Some(edits) if edits.iter().any(|e| !e.is_empty()) => {
                        edited_boundaries(arm, &tracks, edits, config, overrides)?
                    }
                    _ => {
                        let b = segment::segment_arm(
                            arm,
                            &tracks,
                            config.rate_hz,
                            &config.segmentation,
                        )
                        .map_err(|e| e.with_demo_names(&overrides.demo_names))?;
                        let c = segment::boundary_causes(&tracks, &b, &config.segmentation);
                        (b, c)
                    }
                },
            };
            Ok(Segmented {
                arm: arm.clone(),
                bounds,
                causes,
            })
        })
        .collect()
}

/// How far from a detected boundary a human's `move` or `remove` may point, seconds.
const EDIT_TOLERANCE_S: f64 = 1.0;

/// Segmentation with a human's per-demo edits: the detected boundaries (each demo on its own
/// when the demos disagree, since the edits may be what makes them agree), edited, then
/// checked to agree in number across demos.
fn edited_boundaries(
    arm: &str,
    tracks: &[&ArmTrack],
    edits: &[Vec<crate::overrides::BoundaryEdit>],
    config: &TrainConfig,
    overrides: &Overrides,
) -> Result<(Boundaries, Vec<Vec<BoundaryCause>>), TrainError> {
    let seg = &config.segmentation;
    let (mut bounds, mut causes) = match segment::segment_arm(arm, tracks, config.rate_hz, seg) {
        Ok(b) => {
            let c = segment::boundary_causes(tracks, &b, seg);
            (b, c)
        }
        Err(TrainError::Segmentation { .. }) => {
            let mut bounds = Vec::with_capacity(tracks.len());
            for t in tracks {
                let one = segment::segment_arm(arm, std::slice::from_ref(t), config.rate_hz, seg)?;
                bounds.extend(one);
            }
            let c = segment::boundary_causes(tracks, &bounds, seg);
            (bounds, c)
        }
        Err(e) => return Err(e),
    };
    let no_edits = Vec::new();
    for (n, (b, c)) in bounds.iter_mut().zip(causes.iter_mut()).enumerate() {
        segment::apply_edits(
            b,
            c,
            edits.get(n).unwrap_or(&no_edits),
            config.rate_hz,
            EDIT_TOLERANCE_S,
        )
        .map_err(|problem| OverrideError::Boundaries {
            arm: arm.into(),
            problem: format!("{}: {problem}", overrides.demo_name(n)),
        })?;
    }
    if bounds.windows(2).any(|w| w[0].len() != w[1].len()) {
        let counts: Vec<String> = bounds
            .iter()
            .enumerate()
            .map(|(n, b)| format!("{} {}", overrides.demo_name(n), b.len().saturating_sub(2)))
            .collect();
        return Err(OverrideError::Boundaries {
            arm: arm.into(),
            problem: format!(
                "after the edits the demos still differ in their number of boundaries ({}); every demo needs the same skills",
                counts.join(", ")
            ),
        }
        .into());
    }
    Ok((bounds, causes))
}

/// Every arm an override names exists.
fn check_override_arms(overrides: &Overrides, arm_names: &[String]) -> Result<(), TrainError> {
    for o in overrides
        .boundaries
        .keys()
        .chain(overrides.boundary_edits.keys())
        .chain(overrides.links.iter().map(|l| &l.arm))
        .chain(overrides.frames.iter().map(|f| &f.arm))
    {
        if !arm_names.contains(o) {
            return Err(OverrideError::UnknownArm {
                arm: o.clone(),
                known: arm_names.to_vec(),
            }
            .into());
        }
    }
    Ok(())
}

/// The skill and frame an override names exist.
fn check_override_target(
    reports: &[ArmReport],
    arm: &str,
    skill: usize,
    frame: &str,
) -> Result<(), TrainError> {
    let a = reports
        .iter()
        .find(|r| r.arm == arm)
        .ok_or_else(|| OverrideError::UnknownArm {
            arm: arm.into(),
            known: reports.iter().map(|r| r.arm.clone()).collect(),
        })?;
    let s = a
        .skills
        .get(skill)
        .ok_or_else(|| OverrideError::UnknownSkill {
            arm: arm.into(),
            skill,
            skills: a.skills.len(),
        })?;
    if s.frame(frame).is_none() {
        return Err(OverrideError::UnknownFrame {
            arm: arm.into(),
            skill,
            frame: frame.into(),
            known: s.frames.iter().map(|f| f.name.clone()).collect(),
        }
        .into());
    }
    Ok(())
}

/// Sets every selected frame's `shared_by` from the frames its report names `same_as` that
/// are selected too, once nothing more is deselected (a stale other-arm frame no longer
/// shares).
pub(crate) fn share_evidence(models: &mut [ArmModel], reports: &mut [ArmReport]) {
    for (model, report) in models.iter_mut().zip(reports.iter_mut()) {
        for (skill, sr) in model.skills.iter_mut().zip(report.skills.iter_mut()) {
            let selected: Vec<&str> = skill
                .frames
                .iter()
                .filter(|f| f.selected)
                .map(|f| f.name.as_str())
                .collect();
            let shares: Vec<u32> = skill
                .frames
                .iter()
                .zip(&sr.frames)
                .map(|(f, r)| {
                    let copies = r
                        .same_as
                        .iter()
                        .filter(|n| selected.contains(&n.as_str()))
                        .count();
                    if f.selected {
                        u32::try_from(copies + 1).unwrap_or(u32::MAX)
                    } else {
                        1
                    }
                })
                .collect();
            for ((f, r), n) in skill
                .frames
                .iter_mut()
                .zip(sr.frames.iter_mut())
                .zip(shares)
            {
                f.shared_by = n;
                r.shared_by = n;
            }
        }
    }
}
