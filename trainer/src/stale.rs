//! Stale arms: another arm's end-effector is a live frame only while that arm follows the
//! scene.
//!
//! An arm whose skill is driven by nothing but its own virtual frames (retreating from a
//! drawer it let go of) moves relative to where *it* was when the skill started: its
//! end-effector is a snapshot of the scene at that moment, a static frame in disguise. In
//! static demos it looks as precise as the object it copied (the drawer), so the other arm
//! selects both; once the drawer moves, the two disagree and the product lands between them
//! (store_bottle in docs/benchmark.md: 0.21 with the stale frame). So after selection, an
//! other-arm frame is deselected from a skill when, where that skill ends (its goal), the
//! other arm follows only its virtual frames in most demos, and the skill keeps another frame
//! that is not a virtual frame of its own (the live source of the same information). When
//! the other arm is the only scene information left (a handover to a point tied to nothing
//! else), it stays.
//!
//! Derived frames are the same mistake the other way round: an arm that, where the skill
//! ends, reaches for an object the skill also follows relays that object through its own
//! grasp (see [`deselect_derived`]).

use crate::model::{ArmModel, FrameKind};
use crate::report::ArmReport;
use crate::segment::skill_at;
use crate::symmetry::goal_start;

/// Whether `arm`'s skill at sample `x` of demo `n` selects only its own virtual frames.
fn follows_itself(model: &ArmModel, report: &ArmReport, n: usize, x: usize) -> bool {
    let skill = skill_at(&report.boundaries[n], x as f64);
    model.skills.get(skill).is_some_and(|s| {
        s.frames
            .iter()
            .filter(|f| f.selected)
            .all(|f| f.kind == FrameKind::Virtual)
    })
}

/// Deselects stale other-arm frames in every arm's skills (see the module docs); returns how
/// many were deselected. `models` and `reports` are index-aligned.
pub fn deselect(models: &mut [ArmModel], reports: &mut [ArmReport]) -> usize {
    // Decide on the selection as fitted, then apply, so the order of arms does not matter.
    let mut drops = Vec::new();
    for (a, (model, report)) in models.iter().zip(reports.iter()).enumerate() {
        for (k, skill) in model.skills.iter().enumerate() {
            let has_live_source = skill
                .frames
                .iter()
                .any(|f| f.selected && !matches!(f.kind, FrameKind::Virtual | FrameKind::OtherArm));
            if !has_live_source {
                continue;
            }
            for (j, frame) in skill.frames.iter().enumerate() {
                let pinned = report
                    .skills
                    .get(k)
                    .and_then(|s| s.frames.get(j))
                    .is_some_and(|r| r.overridden);
                if !(frame.selected && frame.kind == FrameKind::OtherArm) || pinned {
                    continue;
                }
                let Some(b) = frame.arm.as_deref().and_then(|name| {
                    models
                        .iter()
                        .zip(reports.iter())
                        .find(|(m, _)| m.name == name)
                }) else {
                    continue;
                };
                let demos = report.boundaries.len();
                let stale = (0..demos)
                    .filter(|n| {
                        let (s, e) = (report.boundaries[*n][k], report.boundaries[*n][k + 1]);
                        let goal = s + goal_start(e - s);
                        (goal..e.max(goal + 1))
                            .all(|x| b.1.boundaries.len() > *n && follows_itself(b.0, b.1, *n, x))
                    })
                    .count();
                if 2 * stale > demos {
                    drops.push((a, k, j));
                }
            }
        }
    }
    for (a, k, j) in &drops {
        let f = &mut models[*a].skills[*k].frames[*j];
        f.selected = false;
        f.steps.clear();
        f.gmm = None;
        if let Some(r) = reports[*a]
            .skills
            .get_mut(*k)
            .and_then(|s| s.frames.get_mut(*j))
        {
            r.selected = false;
            r.stale = true;
        }
    }
    drops.len()
}

/// Whether `arm`'s skill at sample `x` of demo `n` reaches for object frame `object`: `x` is in
/// the second half of a skill that follows the object and ends grasping it (it is linked in
/// the next skill). In the first half the arm may still be waiting (the handover's receiving
/// arm rests at home for most of its first skill).
fn reaches_for(model: &ArmModel, report: &ArmReport, n: usize, x: usize, object: &str) -> bool {
    let b = &report.boundaries[n];
    let k = skill_at(b, x as f64);
    let (start, end) = (b[k], b.get(k + 1).copied().unwrap_or(b[k]));
    if 2 * (x.saturating_sub(start)) < end.saturating_sub(start) {
        return false;
    }
    let has = |k: usize, pick: fn(&crate::model::FrameModel) -> bool| {
        model.skills.get(k).is_some_and(|s| {
            s.frames
                .iter()
                .any(|f| f.kind == FrameKind::Object && f.name == object && pick(f))
        })
    };
    has(k, |f| f.selected) && has(k + 1, |f| f.linked)
}

/// Deselects other-arm frames that only relay an object this skill follows itself (see
/// the module docs on derived frames); returns how many were deselected.
///
/// Another arm that, where this skill ends, is reaching for an object this skill also
/// follows (following it in a skill that ends grasping it) carries that object's pose
/// through its own approach: its end-effector is the
/// object plus that arm's grasp error, levered by the distance between the hands. From two
/// demos whose grasps happened to err alike it looked as precise as the object, and pulled
/// the right hand 17 mm off the tray's handle (lift_tray, 0.27 of episodes). The object is
/// the live source; the relay goes. An arm that holds the object stays: it moves the object,
/// so its hand is where the object is going (the handover, where the receiving arm meets
/// the giving hand).
pub fn deselect_derived(models: &mut [ArmModel], reports: &mut [ArmReport]) -> usize {
    let mut drops = Vec::new();
    for (a, (model, report)) in models.iter().zip(reports.iter()).enumerate() {
        for (k, skill) in model.skills.iter().enumerate() {
            let objects: Vec<&str> = skill
                .frames
                .iter()
                .filter(|f| f.selected && f.kind == FrameKind::Object)
                .map(|f| f.name.as_str())
                .collect();
            if objects.is_empty() {
                continue;
            }
            for (j, frame) in skill.frames.iter().enumerate() {
                let pinned = report
                    .skills
                    .get(k)
                    .and_then(|s| s.frames.get(j))
                    .is_some_and(|r| r.overridden);
                if !(frame.selected && frame.kind == FrameKind::OtherArm) || pinned {
                    continue;
                }
                let Some(b) = frame.arm.as_deref().and_then(|name| {
                    models
                        .iter()
                        .zip(reports.iter())
                        .find(|(m, _)| m.name == name)
                }) else {
                    continue;
                };
                let demos = report.boundaries.len();
                let relayed = objects.iter().find(|o| {
                    let n_relayed = (0..demos)
                        .filter(|n| {
                            let (s, e) = (report.boundaries[*n][k], report.boundaries[*n][k + 1]);
                            let goal = s + goal_start(e - s);
                            (goal..e.max(goal + 1)).all(|x| {
                                b.1.boundaries.len() > *n && reaches_for(b.0, b.1, *n, x, o)
                            })
                        })
                        .count();
                    2 * n_relayed > demos
                });
                if let Some(o) = relayed {
                    drops.push((a, k, j, (*o).to_string()));
                }
            }
        }
    }
    for (a, k, j, o) in &drops {
        let f = &mut models[*a].skills[*k].frames[*j];
        f.selected = false;
        f.steps.clear();
        f.gmm = None;
        if let Some(r) = reports[*a]
            .skills
            .get_mut(*k)
            .and_then(|s| s.frames.get_mut(*j))
        {
            r.selected = false;
            r.stale = true;
            r.relays = Some(o.clone());
        }
    }
    drops.len()
}
