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
//!
//! Followers close a loop: an arm on its way to a later goal that, where this skill ends,
//! follows this arm (its end-effector or the object it carries) is placed by *us*; following
//! it back makes the two targets chase each other (see [`deselect_followers`]).

use dynamac_core::Demonstration;

use crate::decision::{Decision, Dropped, Selected, Stale};
use crate::model::{ArmModel, FrameKind, SkillModel};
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

/// A selected other-arm frame that no human pinned: arm `a`'s skill `k`, frame `j`, and the
/// model and report of the arm whose end-effector it is.
struct OtherArmFrame<'a> {
    a: usize,
    k: usize,
    j: usize,
    skill: &'a SkillModel,
    report: &'a ArmReport,
    other: (&'a ArmModel, &'a ArmReport),
}

/// A human's pin on frame `j` of skill `k` outranks every stale rule. Only a pin: a link a
/// human suppressed leaves the frame to selection like any other candidate, and to these
/// rules after it.
fn pinned(report: &ArmReport, k: usize, j: usize) -> bool {
    report
        .skills
        .get(k)
        .and_then(|s| s.frames.get(j))
        .is_some_and(|r| {
            let pin = Decision::Selected(Selected::Pinned);
            r.decision == pin || r.history.contains(&pin)
        })
}

/// Every [`OtherArmFrame`] of every arm's skills, decided on the selection as fitted, so the
/// order of arms does not matter.
fn other_arm_frames<'a>(
    models: &'a [ArmModel],
    reports: &'a [ArmReport],
) -> Vec<OtherArmFrame<'a>> {
    let mut out = Vec::new();
    for (a, (model, report)) in models.iter().zip(reports).enumerate() {
        for (k, skill) in model.skills.iter().enumerate() {
            for (j, frame) in skill.frames.iter().enumerate() {
                if !(frame.selected && frame.kind == FrameKind::OtherArm) || pinned(report, k, j) {
                    continue;
                }
                let other = frame
                    .arm
                    .as_deref()
                    .and_then(|name| models.iter().zip(reports).find(|(m, _)| m.name == name));
                if let Some(other) = other {
                    out.push(OtherArmFrame {
                        a,
                        k,
                        j,
                        skill,
                        report,
                        other,
                    });
                }
            }
        }
    }
    out
}

impl OtherArmFrame<'_> {
    /// Whether, in most demos, `other_arm(n, x)` holds of the other arm at every sample `x` of
    /// this skill's goal (where it ends) in demo `n`.
    fn at_goal_in_most_demos(&self, other_arm: impl Fn(usize, usize) -> bool) -> bool {
        let demos = self.report.boundaries.len();
        let agree = (0..demos)
            .filter(|n| {
                let b = &self.report.boundaries[*n];
                let (s, e) = (b[self.k], b[self.k + 1]);
                let goal = s + goal_start(e - s);
                (goal..e.max(goal + 1))
                    .all(|x| self.other.1.boundaries.len() > *n && other_arm(*n, x))
            })
            .count();
        2 * agree > demos
    }
}

/// Deselects the frames `drops` names (arm, skill, frame, rule) and records the rule as
/// their decision in the reports; returns how many.
///
/// A drop that would leave its skill with no selected frame is refused: a skill needs a
/// stream to follow, and `Model::load` refuses a skill without one, so training would save a
/// model it cannot load. The frame stays, with its selection as the decision.
fn drop_frames(
    models: &mut [ArmModel],
    reports: &mut [ArmReport],
    drops: Vec<(usize, usize, usize, Stale)>,
) -> usize {
    let mut dropped = 0;
    for (a, k, j, rule) in drops {
        let Some(skill) = models.get_mut(a).and_then(|m| m.skills.get_mut(k)) else {
            continue;
        };
        if skill.frames.iter().filter(|f| f.selected).count() < 2 {
            tracing::debug!(
                arm = a,
                skill = k,
                frame = j,
                ?rule,
                "kept: the last selected frame of its skill"
            );
            continue;
        }
        let Some(f) = skill.frames.get_mut(j) else {
            continue;
        };
        f.selected = false;
        f.steps.clear();
        f.gmm = None;
        dropped += 1;
        if let Some(r) = reports[a]
            .skills
            .get_mut(k)
            .and_then(|s| s.frames.get_mut(j))
        {
            r.decide(Decision::Dropped(Dropped::Stale(rule)));
        }
    }
    dropped
}

/// Deselects stale other-arm frames in every arm's skills (see the module docs); returns how
/// many were deselected. `models` and `reports` are index-aligned.
pub fn deselect(models: &mut [ArmModel], reports: &mut [ArmReport]) -> usize {
    let drops = other_arm_frames(models, reports)
        .into_iter()
        .filter(|f| {
            let has_live_source =
                f.skill.frames.iter().any(|g| {
                    g.selected && !matches!(g.kind, FrameKind::Virtual | FrameKind::OtherArm)
                });
            has_live_source
                && f.at_goal_in_most_demos(|n, x| follows_itself(f.other.0, f.other.1, n, x))
        })
        .map(|f| (f.a, f.k, f.j, Stale::Snapshot))
        .collect();
    drop_frames(models, reports, drops)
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
/// through its own approach: its end-effector is the object plus that arm's grasp error,
/// levered by the distance between the hands. From two demos whose grasps happened to err
/// alike it looked as precise as the object, and pulled the right hand 17 mm off the tray's
/// handle (lift_tray, 0.27 of episodes). The object is
/// the live source; the relay goes. An arm that holds the object stays: it moves the object,
/// so its hand is where the object is going (the handover, where the receiving arm meets
/// the giving hand).
pub fn deselect_derived(models: &mut [ArmModel], reports: &mut [ArmReport]) -> usize {
    let drops = other_arm_frames(models, reports)
        .into_iter()
        .filter_map(|f| {
            let relayed = f
                .skill
                .frames
                .iter()
                .filter(|g| g.selected && g.kind == FrameKind::Object)
                .find(|o| {
                    f.at_goal_in_most_demos(|n, x| reaches_for(f.other.0, f.other.1, n, x, &o.name))
                })?;
            let rule = Stale::Relays {
                object: relayed.name.clone(),
            };
            Some((f.a, f.k, f.j, rule))
        })
        .collect();
    drop_frames(models, reports, drops)
}

/// How far (metres) the other arm's end-effector must still be from where its skill ends for
/// that arm to be on its way: well beyond how far an arm trails a moving target (about 1 cm,
/// `policy::SETTLE`'s reason) and the 2 cm at which the policy waits for a lagging arm.
const ON_ITS_WAY: f64 = 0.03;

/// Whether `other`'s skill at sample `x` of demo `n` follows what arm `arm` moves in its
/// skill (`arm`'s end-effector, or an object in `carried`) while its own end-effector is
/// still more than [`ON_ITS_WAY`] from where that skill ends.
fn follows_on_its_way(
    other: (&ArmModel, &ArmReport),
    demo: &Demonstration,
    n: usize,
    x: usize,
    arm: &str,
    carried: &[&str],
) -> bool {
    let (model, report) = other;
    let Some(b) = report.boundaries.get(n) else {
        return false;
    };
    let kb = skill_at(b, x as f64);
    let Some(skill) = model.skills.get(kb) else {
        return false;
    };
    let follows = skill.frames.iter().any(|f| {
        f.selected
            && match f.kind {
                FrameKind::OtherArm => f.arm.as_deref() == Some(arm),
                FrameKind::Object => carried.contains(&f.name.as_str()),
                _ => false,
            }
    });
    let Some(ee) = demo.arms.get(&model.name).map(|t| &t.ee.poses) else {
        return false;
    };
    let end = b.get(kb + 1).copied().unwrap_or(ee.len()).min(ee.len());
    match (ee.get(x), end.checked_sub(1).and_then(|e| ee.get(e))) {
        (Some(now), Some(last)) => {
            follows && dynamac_core::pose::distance(now, last).0 > ON_ITS_WAY
        }
        _ => false,
    }
}

/// Deselects frames another arm moves while it follows this skill (see the module docs);
/// returns how many were deselected.
///
/// A frame the other arm moves (its end-effector, or the object it carries in its skill at
/// the time) is a follower of this skill when, where this skill ends in most demos, that
/// arm's skill selects this arm's end-effector or the object this skill carries, and that
/// arm is still on its way to its own goal. Its pose there was set from ours: in
/// sweep_dust the brush waits behind the dust, turned along the line to the pan's lip,
/// until the pan is down. In static demos that makes the brush as precise for placing the pan
/// as the dust is (more, when the few demos' pans happened to be turned alike), so the pan
/// followed the brush while the brush followed the pan; a push on the left arm moved the
/// brush after it, and the pan's target after the brush, until the pan stood 3.6 cm under
/// the table (seed 21, three demos: 0.23 of perturbed episodes). An arm that has arrived
/// where its skill ends stays a frame: two arms meeting at a handover point both wait there,
/// and each is where the other must go.
pub fn deselect_followers(
    models: &mut [ArmModel],
    reports: &mut [ArmReport],
    demos: &[Demonstration],
) -> usize {
    let mut drops = Vec::new();
    for (a, (model, report)) in models.iter().zip(reports.iter()).enumerate() {
        for (k, skill) in model.skills.iter().enumerate() {
            let carried: Vec<&str> = skill
                .frames
                .iter()
                .filter(|f| f.linked && f.kind == FrameKind::Object)
                .map(|f| f.name.as_str())
                .collect();
            for (j, frame) in skill.frames.iter().enumerate() {
                if !frame.selected || pinned(report, k, j) {
                    continue;
                }
                for (b, other) in models.iter().zip(reports.iter()).enumerate() {
                    if b == a {
                        continue;
                    }
                    // Who moves this frame at sample `x` of demo `n`: the other arm, when it
                    // is that arm's end-effector or an object it carries then.
                    let moved_by_other = |n: usize, x: usize| match frame.kind {
                        FrameKind::OtherArm => frame.arm.as_deref() == Some(other.0.name.as_str()),
                        FrameKind::Object => other.1.boundaries.get(n).is_some_and(|bo| {
                            other.0.skills.get(skill_at(bo, x as f64)).is_some_and(|s| {
                                s.frames.iter().any(|f| f.linked && f.name == frame.name)
                            })
                        }),
                        _ => false,
                    };
                    let agree = (0..report.boundaries.len().min(demos.len()))
                        .filter(|n| {
                            let bd = &report.boundaries[*n];
                            let (s, e) = (bd[k], bd[k + 1]);
                            let goal = s + goal_start(e - s);
                            (goal..e.max(goal + 1)).all(|x| {
                                moved_by_other(*n, x)
                                    && follows_on_its_way(
                                        other,
                                        &demos[*n],
                                        *n,
                                        x,
                                        &model.name,
                                        &carried,
                                    )
                            })
                        })
                        .count();
                    if 2 * agree > report.boundaries.len() {
                        let frame = match carried.first() {
                            Some(o) => (*o).to_string(),
                            None => format!("{}_ee", model.name),
                        };
                        drops.push((a, k, j, Stale::Follows { frame }));
                        break;
                    }
                }
            }
        }
    }
    drop_frames(models, reports, drops)
}
