//! The check of a freshly recorded episode against the rest of its dataset, shown while the
//! operator is still at the robot: a demo with a missed grasp, a frame that was never seen or
//! an odd length is re-recorded there and then, not discovered at training time.
//!
//! The checks are the ones training itself depends on: every demo must have the same number
//! of gripper events per arm (segmentation refuses otherwise), every frame must be tracked,
//! and a demo far longer or shorter than the others usually means something went wrong.

use std::fmt;

use dynamac_core::Demonstration;
use dynamac_trainer::config::SegmentationConfig;
use dynamac_trainer::segment::{gripper_events, segment_arm};

/// Rate the skills are counted at (the trainer's default resampling rate).
const SKILL_RATE_HZ: f64 = 20.0;
/// A duration outside `[median / DURATION_FACTOR, median · DURATION_FACTOR]` is an outlier.
const DURATION_FACTOR: f64 = 1.5;

/// What one arm did in the new episode.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmCounts {
    /// Arm name.
    pub arm: String,
    /// Gripper open/close events.
    pub gripper_events: usize,
    /// Skills the default segmentation finds.
    pub skills: usize,
}

/// The verdict on one new episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Episode file name.
    pub episode: String,
    /// Length, seconds.
    pub duration_s: f64,
    /// Per arm counts.
    pub arms: Vec<ArmCounts>,
    /// Episodes it was compared with.
    pub compared_with: usize,
    /// Everything that looks wrong, each a sentence; empty when the episode looks fine.
    pub problems: Vec<String>,
}

impl Verdict {
    /// Whether nothing looks wrong.
    pub fn ok(&self) -> bool {
        self.problems.is_empty()
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let counts = self
            .arms
            .iter()
            .map(|a| {
                format!(
                    "{}: {} gripper event{}, {} skill{}",
                    a.arm,
                    a.gripper_events,
                    plural(a.gripper_events),
                    a.skills,
                    plural(a.skills)
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        if self.ok() {
            write!(
                f,
                "episode {} looks fine ({:.1} s; {counts}",
                self.episode, self.duration_s
            )?;
            if self.compared_with > 0 {
                write!(f, "; like the other {}", self.compared_with)?;
            }
            write!(f, ")")
        } else {
            write!(
                f,
                "episode {}: {}: re-record?",
                self.episode,
                self.problems.join("; ")
            )
        }
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// The most common value (the smallest on ties), or `None` for no values.
fn mode(values: &[usize]) -> Option<usize> {
    let mut best: Option<(usize, usize)> = None;
    for &v in values {
        let n = values.iter().filter(|&&w| w == v).count();
        if best.is_none_or(|(bv, bn)| n > bn || (n == bn && v < bv)) {
            best = Some((v, n));
        }
    }
    best.map(|(v, _)| v)
}

fn skills(demo: &Demonstration, arm: &str, cfg: &SegmentationConfig) -> usize {
    let Ok(resampled) = demo.resample(SKILL_RATE_HZ) else {
        return 0;
    };
    let Some(track) = resampled.arms.get(arm) else {
        return 0;
    };
    segment_arm(arm, &[track], SKILL_RATE_HZ, cfg)
        .ok()
        .and_then(|b| b.first().map(|b| b.len().saturating_sub(1)))
        .unwrap_or(0)
}

/// A frame that never moves more than this (m) in an episode where others see it move is
/// probably not tracked.
const FROZEN_M: f64 = 1e-6;

fn travel(track: &dynamac_core::PoseTrack) -> f64 {
    let Some(first) = track.poses.first() else {
        return 0.0;
    };
    track
        .poses
        .iter()
        .map(|p| (p.translation.vector - first.translation.vector).norm())
        .fold(0.0, f64::max)
}

/// Checks `new` (recorded as `episode`) against the dataset's other demos. `late_topics` are
/// topics the recorder saw start late or go silent (empty for the sim robot).
pub fn check_episode(
    episode: &str,
    new: &Demonstration,
    others: &[Demonstration],
    late_topics: &[String],
    cfg: &SegmentationConfig,
) -> Verdict {
    let (lo, hi) = new.common_span();
    let duration_s = (hi - lo).max(0.0);
    let mut problems = Vec::new();
    let mut arms = Vec::new();
    for (arm, track) in &new.arms {
        let events = gripper_events(&track.gripper.v, cfg).len();
        let counts: Vec<usize> = others
            .iter()
            .filter_map(|d| d.arms.get(arm))
            .map(|t| gripper_events(&t.gripper.v, cfg).len())
            .collect();
        if let Some(usual) = mode(&counts)
            && usual != events
        {
            problems.push(format!(
                "{events} gripper event{} on {arm}, the others {usual}",
                plural(events)
            ));
        }
        arms.push(ArmCounts {
            arm: arm.clone(),
            gripper_events: events,
            skills: skills(new, arm, cfg),
        });
    }
    for d in others {
        for arm in d.arms.keys() {
            if !new.arms.contains_key(arm) && !problems.iter().any(|p| p.contains(arm.as_str())) {
                problems.push(format!("arm {arm} was not recorded"));
            }
        }
    }
    let mut frames: Vec<&String> = others.iter().flat_map(|d| d.frames.keys()).collect();
    frames.sort();
    frames.dedup();
    for name in frames {
        match new.frames.get(name) {
            None => problems.push(format!("frame {name} was never seen")),
            Some(track) => {
                let moved_elsewhere = others
                    .iter()
                    .filter_map(|d| d.frames.get(name))
                    .any(|t| travel(t) > 0.01);
                if moved_elsewhere && travel(track) < FROZEN_M {
                    problems.push(format!(
                        "frame {name} never moved (the others saw it move): is it tracked?"
                    ));
                }
            }
        }
    }
    let mut durations: Vec<f64> = others
        .iter()
        .map(|d| {
            let (a, b) = d.common_span();
            b - a
        })
        .collect();
    durations.sort_by(f64::total_cmp);
    if durations.len() >= 2 {
        let median = durations[durations.len() / 2];
        if duration_s > median * DURATION_FACTOR || duration_s < median / DURATION_FACTOR {
            problems.push(format!(
                "{duration_s:.1} s long, the others {median:.1} s (median)"
            ));
        }
    }
    for t in late_topics {
        problems.push(format!("topic {t} was silent or late"));
    }
    Verdict {
        episode: episode.into(),
        duration_s,
        arms,
        compared_with: others.len(),
        problems,
    }
}

/// How long a stream may start after the episode's first sample, stop before its last, or
/// go quiet in between, seconds, before it counts as late or silent. Robot state comes at
/// 100 Hz–1 kHz and trackers at 30–100 Hz, so half a second is many missed samples.
pub const LATE_S: f64 = 0.5;

/// The streams of `demo` (named by their topics in `topics`) that started more than
/// [`LATE_S`] after the episode's first sample, ended more than that before its last, or fell
/// silent for longer than that in between: what a recorder saw as a late or silent topic,
/// read back from the episode itself, so every front end gets the same answer.
pub fn late_topics(demo: &Demonstration, topics: &dynamac_recorder::TopicMap) -> Vec<String> {
    let mut streams: Vec<(String, &[f64])> = Vec::new();
    for (arm, track) in &demo.arms {
        let t = topics.arms.get(arm);
        let ee = t.map_or_else(|| format!("arm {arm} pose"), |t| t.ee_pose.clone());
        streams.push((ee, &track.ee.t));
        // An arm without a gripper topic has no gripper stream to be late (its track is
        // the constant the reader gives it at the pose's stamps).
        match t.map(|t| t.gripper.as_ref()) {
            Some(None) => {}
            Some(Some(g)) => streams.push((g.clone(), &track.gripper.t)),
            None => streams.push((format!("arm {arm} gripper"), &track.gripper.t)),
        }
    }
    for (name, track) in &demo.frames {
        let topic = topics
            .objects
            .get(name)
            .map_or_else(|| format!("frame {name}"), |o| o.topic().to_string());
        streams.push((topic, &track.t));
    }
    let first = streams
        .iter()
        .filter_map(|(_, t)| t.first())
        .copied()
        .fold(f64::INFINITY, f64::min);
    let last = streams
        .iter()
        .filter_map(|(_, t)| t.last())
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let mut out: Vec<String> = Vec::new();
    for (topic, t) in streams {
        let (Some(a), Some(b)) = (t.first(), t.last()) else {
            out.push(topic);
            continue;
        };
        let gap = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        if a - first > LATE_S || last - b > LATE_S || gap > LATE_S {
            out.push(topic);
        }
    }
    out.sort();
    out.dedup();
    out
}

/// Checks episode `file` of the dataset at `dir` against the dataset's other episodes (what
/// `dynamac record` prints after each saved episode), including the topics the episode shows
/// late or silent ([`late_topics`]).
pub fn check_saved(dir: &std::path::Path, file: &str) -> crate::Result<Verdict> {
    let ds = dynamac_recorder::DatasetDir::open(dir)?;
    let mut new = None;
    let mut others = Vec::new();
    for (entry, (_, demo)) in ds.episodes().iter().zip(ds.load_demonstrations()?) {
        if entry.file == file {
            new = Some(demo);
        } else {
            others.push(demo);
        }
    }
    let new = new.ok_or_else(|| crate::Error::Invalid {
        field: "episode",
        problem: format!("{file} is not listed in {}", dir.display()),
    })?;
    let late = late_topics(&new, &ds.config().topics);
    Ok(check_episode(
        file,
        &new,
        &others,
        &late,
        &SegmentationConfig::default(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_that_starts_late_or_goes_quiet_is_named_by_its_topic() {
        let mut d = demos(1).remove(0);
        let topics = crate::sim_data::topic_map(&d, "franka-bimanual").expect("topics");
        assert!(
            late_topics(&d, &topics).is_empty(),
            "a simulated demo is on time"
        );
        // The cube's tracker starts a second late.
        let cube = d.frames.get_mut("cube").expect("cube");
        let keep = cube
            .t
            .iter()
            .position(|t| *t > cube.t[0] + 1.0)
            .expect("long demo");
        cube.t.drain(..keep);
        cube.poses.drain(..keep);
        assert_eq!(
            late_topics(&d, &topics),
            vec!["/objects/cube/pose".to_string()]
        );
        // The left gripper goes quiet for a second in the middle.
        let mut d = demos(1).remove(0);
        let g = &mut d.arms.get_mut("left").expect("left").gripper;
        let mid = g.t.len() / 2;
        let end =
            g.t.iter()
                .position(|t| *t > g.t[mid] + 1.0)
                .expect("long demo");
        g.t.drain(mid..end);
        g.v.drain(mid..end);
        assert_eq!(
            late_topics(&d, &topics),
            vec!["/left/franka_gripper/joint_states".to_string()]
        );
    }

    fn demos(n: usize) -> Vec<Demonstration> {
        let task = dynamac_sim::task("handover").expect("task");
        dynamac_sim::demonstrations(task.as_ref(), n, 5).expect("demos")
    }

    #[test]
    fn a_demo_like_the_others_is_fine() {
        let d = demos(4);
        let v = check_episode(
            "0003.mcap",
            &d[3],
            &d[..3],
            &[],
            &SegmentationConfig::default(),
        );
        assert!(v.ok(), "{v}");
        assert!(v.to_string().contains("looks fine"), "{v}");
        // Handover: the left arm grasps and lets go, the right arm grasps and keeps.
        let events: Vec<usize> = v.arms.iter().map(|a| a.gripper_events).collect();
        assert_eq!(events, [2, 1], "{v:?}");
    }

    #[test]
    fn a_missed_grasp_asks_for_a_re_record() {
        let d = demos(3);
        let mut odd = d[2].clone();
        // The left gripper never closes: no grasp, no hand-over.
        if let Some(a) = odd.arms.get_mut("left") {
            let open = a.gripper.v[0];
            a.gripper.v.iter_mut().for_each(|v| *v = open);
        }
        let v = check_episode(
            "0002.mcap",
            &odd,
            &d[..2],
            &[],
            &SegmentationConfig::default(),
        );
        assert!(!v.ok());
        let text = v.to_string();
        assert!(
            text.contains("0 gripper events on left, the others 2") && text.ends_with("re-record?"),
            "{text}"
        );
    }

    #[test]
    fn an_untracked_frame_and_an_odd_length_are_named() {
        let d = demos(3);
        let mut odd = d[2].clone();
        odd.frames.remove("cube");
        let (_, end) = odd.common_span();
        for a in odd.arms.values_mut() {
            a.ee.t.iter_mut().for_each(|t| *t *= 2.0);
            a.gripper.t.iter_mut().for_each(|t| *t *= 2.0);
        }
        let v = check_episode(
            "0002.mcap",
            &odd,
            &d[..2],
            &[],
            &SegmentationConfig::default(),
        );
        let text = v.to_string();
        assert!(text.contains("frame cube was never seen"), "{text}");
        assert!(text.contains(" s long, the others "), "{text} (end {end})");
    }
}
