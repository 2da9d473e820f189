//! The sim robot in closed loop: DynaBench episodes stepped in real time, the world published
//! on a preset's state topics, the arms following the targets that arrive on the preset's
//! command topics. With `dynamac deploy` on the other end, record → train → export → deploy
//! runs on one machine, with moving objects.
//!
//! The targets are a setpoint stream (the deploy node's safety layer sends one every loop
//! period), so each new one is tracked within the physics step it arrives in, as a robot's
//! streaming controller does; sampling them at the 20 Hz control rate and interpolating
//! again, as DynaBench does for a policy's own commands, would add a second 50 ms of delay
//! that the deployed policy never met in evaluation.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use dynamac_core::{Control, Pose};
use dynamac_recorder::live::{DdsOptions, Payload, TopicPublisher, TopicSubscriber};
use dynamac_recorder::msg::{MsgType, StringMsg};
use dynamac_recorder::writer::wall_now_ns;
use dynamac_sim::{ArmCommand, Condition, DT, EpisodeResult, SteppedEpisode};

use super::Publisher;
use crate::deploy::{SCENE_TOPIC, SceneReset, node::load_preset};
use crate::{Error, Result};

/// What the closed-loop sim robot runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopSpec {
    /// dynamac-sim task.
    pub task: String,
    /// Topic-map preset (built-in name or file) with `[command]` topics.
    pub preset: String,
    /// Episodes to run.
    pub episodes: usize,
    /// Seed: episode `i` is DynaBench's episode `i` of this seed.
    pub seed: u64,
    /// Scene dynamics.
    pub condition: Condition,
    /// Seconds each new scene is published, standing still, before its clock starts. The
    /// default 0 starts the clock at once, as a real scene does: the policy, which restarts
    /// on the first fresh poses of the new scene, starts a moment later and must not find
    /// its clock ahead of a frozen world.
    pub settle_s: f64,
    /// A target older than this (seconds of wall time) is not followed: the arm keeps its
    /// last command, as a robot controller does when its command stream stops.
    pub command_timeout_s: f64,
    /// Simulated seconds an episode may last (`None`: the task's own limit, as in
    /// DynaBench); teleoperation needs longer.
    pub time_limit_s: Option<f64>,
}

impl ClosedLoopSpec {
    /// `episodes` episodes of `task` under `condition` on the `franka-bimanual` preset.
    pub fn new(task: &str, condition: Condition, episodes: usize, seed: u64) -> Self {
        Self {
            task: task.to_string(),
            preset: "franka-bimanual".into(),
            episodes,
            seed,
            condition,
            settle_s: 0.0,
            command_timeout_s: 0.2,
            time_limit_s: None,
        }
    }
}

/// One finished episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeDone {
    /// 0-based index.
    pub index: usize,
    /// Episodes in all.
    pub of: usize,
    /// DynaBench's verdict.
    pub result: EpisodeResult,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall-clock seconds the episode took (equal to `sim_s` when the loop kept real time).
    pub wall_s: f64,
    /// Setpoints applied, per arm (each new one that arrived in time).
    pub commanded: BTreeMap<String, u64>,
}

/// The run's episodes and successes.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopSummary {
    /// Each episode.
    pub episodes: Vec<EpisodeDone>,
    /// Successful episodes.
    pub successes: usize,
}

/// The latest target of one arm, when it arrived, and whether it is yet to be applied.
#[derive(Debug, Clone, Copy)]
struct Latest {
    target: Option<(Pose, Instant)>,
    gripper: Option<f64>,
    fresh: bool,
}

/// Runs the episodes in real time; `on_done` is told as each one ends.
pub fn run(
    spec: &ClosedLoopSpec,
    dds: &DdsOptions,
    control: Control<'_>,
    on_done: &mut dyn FnMut(&EpisodeDone),
) -> Result<ClosedLoopSummary> {
    if spec.episodes == 0 {
        return Err(Error::Invalid {
            field: "episodes",
            problem: "no episodes to run".into(),
        });
    }
    let scene = |index: usize| -> Result<SteppedEpisode> {
        let ep = SteppedEpisode::new(
            dynamac_sim::task(&spec.task)?,
            spec.condition,
            dynamac_sim::geometry::episode_seed(spec.seed, index as u64),
        )?;
        Ok(match spec.time_limit_s {
            Some(s) => ep.with_time_limit(s),
            None => ep,
        })
    };
    let first = scene(0)?;
    let obs = first.observe();
    let arms: Vec<&str> = obs.ee.keys().map(String::as_str).collect();
    let objects: Vec<&str> = obs.frames.keys().map(String::as_str).collect();
    let preset = load_preset(&spec.preset)?;
    let topics = preset.topic_map(&arms, &objects)?;
    let commands = preset.command_topics(&arms)?;

    let mut pubs: Vec<(String, MsgType, bool)> = topics
        .channels()
        .into_iter()
        .map(|(t, ty)| (t, ty, true))
        .collect();
    pubs.push((SCENE_TOPIC.into(), MsgType::String, false));
    let publisher = TopicPublisher::new(dds, "dynamac_sim_robot", &pubs)?;
    let mut subs = Vec::new();
    // Which arm a command topic drives, and whether it carries the pose or the gripper.
    let mut routes: BTreeMap<String, (String, bool)> = BTreeMap::new();
    for (arm, c) in &commands {
        subs.push((c.target_pose.clone(), MsgType::PoseStamped));
        subs.push((c.gripper.clone(), MsgType::Float64));
        routes.insert(c.target_pose.clone(), (arm.clone(), true));
        routes.insert(c.gripper.clone(), (arm.clone(), false));
    }
    let subscriber = TopicSubscriber::new(dds, "dynamac_sim_robot_in", &subs)?;
    let mut out = Publisher {
        publisher: &publisher,
        per_topic: BTreeMap::new(),
    };
    let timeout = Duration::from_secs_f64(spec.command_timeout_s.max(0.0));
    let mut done = Vec::new();
    let mut episode = Some(first);
    for index in 0..spec.episodes {
        if control.is_cancelled() {
            break;
        }
        let mut ep = match episode.take() {
            Some(e) => e,
            None => scene(index)?,
        };
        tracing::info!(episode = index, "new scene");
        // Announce the new scene, then stay silent briefly so nothing of it can arrive
        // before the announcement, then publish it standing still.
        let reset = SceneReset {
            episode: index as u64,
            stamp_ns: wall_now_ns(),
        };
        let data = serde_json::to_string(&reset).map_err(|e| Error::Invalid {
            field: "scene",
            problem: e.to_string(),
        })?;
        out.send(SCENE_TOPIC, Payload::Text(StringMsg { data }));
        std::thread::sleep(Duration::from_millis(200));
        let mut latest: BTreeMap<String, Latest> = BTreeMap::new();
        let mut commanded: BTreeMap<String, u64> = BTreeMap::new();
        let settle_steps = (spec.settle_s / DT).round() as usize;
        let t0 = Instant::now();
        let mut k: usize = 0;
        let result = loop {
            if control.is_cancelled() {
                break None;
            }
            let due = t0 + Duration::from_secs_f64(k as f64 * DT);
            if let Some(d) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            subscriber.drain(&mut |topic, payload| {
                let Some((arm, is_pose)) = routes.get(topic) else {
                    return;
                };
                let l = latest.entry(arm.clone()).or_insert(Latest {
                    target: None,
                    gripper: None,
                    fresh: false,
                });
                match (payload, is_pose) {
                    (Payload::Pose(m), true) => {
                        let (p, q) = m.pose.parts();
                        match dynamac_core::pose::from_parts_checked(|| topic.to_string(), p, q) {
                            Ok(pose) => {
                                l.target = Some((pose, Instant::now()));
                                l.fresh = true;
                            }
                            Err(e) => tracing::warn!("refused target: {e}"),
                        }
                    }
                    (Payload::Float(f), false) if f.data.is_finite() => l.gripper = Some(f.data),
                    _ => {}
                }
            });
            let stamp = wall_now_ns();
            let world = ep.world();
            for (name, arm) in &world.arms {
                out.arm_state(&topics, name, stamp, &arm.pose, arm.opening);
            }
            for (name, pose) in world.frames() {
                out.object(&topics, &name, stamp, &pose);
            }
            k += 1;
            if k <= settle_steps {
                continue;
            }
            let now = Instant::now();
            let mut cmd = dynamac_sim::Command::new();
            for (arm, l) in latest.iter_mut() {
                let Some((target, at)) = l.target else {
                    continue;
                };
                // A stream that stopped: the arm stays at its last setpoint.
                if !std::mem::take(&mut l.fresh) || now.duration_since(at) > timeout {
                    continue;
                }
                let gripper = l
                    .gripper
                    .or_else(|| ep.world().arms.get(arm).map(|a| a.gripper_cmd))
                    .unwrap_or(dynamac_sim::GRIPPER_OPEN);
                cmd.insert(arm.clone(), ArmCommand { target, gripper });
                *commanded.entry(arm.clone()).or_insert(0) += 1;
            }
            if !cmd.is_empty() {
                ep.stream(&cmd);
            }
            if let Some(r) = ep.step() {
                break Some(r.clone());
            }
        };
        let Some(result) = result else { break };
        let d = EpisodeDone {
            index,
            of: spec.episodes,
            sim_s: ep.steps() as f64 * DT,
            wall_s: t0.elapsed().as_secs_f64(),
            result,
            commanded,
        };
        on_done(&d);
        done.push(d);
    }
    let successes = done.iter().filter(|d| d.result.success).count();
    Ok(ClosedLoopSummary {
        episodes: done,
        successes,
    })
}
