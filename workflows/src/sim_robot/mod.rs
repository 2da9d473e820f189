//! The simulated robot on ROS 2: dynamac-sim's scripted demonstrations published on a
//! preset's topics at robot rates (arms 1 kHz, objects 100 Hz), so there is a robot to record
//! from without a robot.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use dynamac_core::{Control, Demonstration, Pose};
use dynamac_recorder::live::{DdsOptions, Payload, TopicPublisher};
use dynamac_recorder::msg::{
    Header, JointState, MsgType, PoseStamped, RosPose, StringMsg, TfMessage, TransformStamped,
};
use dynamac_recorder::writer::wall_now_ns;
use dynamac_recorder::{
    EPISODE_TOPIC, EpisodeMarker, GROUND_TRUTH_TOPIC, MarkerEvent, ObjectSource, TopicMap,
};

use crate::{Error, Result};

pub mod closed_loop;

/// What the simulated robot plays.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRobotSpec {
    /// dynamac-sim task whose scripted demonstrations are played.
    pub task: String,
    /// Topic-map preset naming the topics.
    pub preset: String,
    /// Demonstrations to play, one after the other.
    pub episodes: usize,
    /// Seed of the demonstrations.
    pub seed: u64,
    /// Multiplies every publishing rate (1 = arms 1 kHz, objects 100 Hz).
    pub rate_scale: f64,
    /// Seconds of holding the first pose before each demonstration and the last after.
    pub hold_s: f64,
    /// Also publish the simulator's ground truth (grasps, skill changes) as JSON on
    /// [`GROUND_TRUTH_TOPIC`], once a second, so `record --ground-truth` stores it.
    pub ground_truth: bool,
}

/// One demonstration about to be played.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Playing {
    /// 0-based index.
    pub index: usize,
    /// Demonstrations in all.
    pub of: usize,
    /// Its length, seconds (without the holds).
    pub length_s: f64,
    /// Seconds of holding, before and after together.
    pub hold_s: f64,
    /// Topics published.
    pub topics: usize,
}

/// What was published.
#[derive(Debug, Clone, PartialEq)]
pub struct Published {
    /// Messages per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// Wall time, seconds.
    pub elapsed_s: f64,
}

impl Published {
    /// Messages over all topics.
    pub fn total(&self) -> u64 {
        self.per_topic.values().sum()
    }
}

/// Placeholder arm joints: dynamac-sim is Cartesian (floating grippers), so there are no joint
/// angles; the topic exists so recorders see the same topics as on a Franka.
const ARM_JOINTS: [&str; 7] = [
    "fr3_joint1",
    "fr3_joint2",
    "fr3_joint3",
    "fr3_joint4",
    "fr3_joint5",
    "fr3_joint6",
    "fr3_joint7",
];

fn joints(stamp: i64, names: Vec<String>, position: Vec<f64>) -> Payload {
    Payload::Joints(JointState {
        header: Header::new(stamp, ""),
        name: names,
        position,
        velocity: Vec::new(),
        effort: Vec::new(),
    })
}

/// Publishes the spec's demonstrations in real time until done or cancelled. `on_demo` is
/// told when each demonstration starts.
pub fn run(
    spec: &SimRobotSpec,
    dds: &DdsOptions,
    control: Control<'_>,
    on_demo: &mut dyn FnMut(Playing),
) -> Result<Published> {
    if !(spec.rate_scale.is_finite() && spec.rate_scale > 0.0) {
        return Err(Error::Invalid {
            field: "rate_scale",
            problem: format!("must be positive, got {}", spec.rate_scale),
        });
    }
    let task = dynamac_sim::task(&spec.task)?;
    let demos = dynamac_sim::demonstrations(task.as_ref(), spec.episodes, spec.seed)?;
    let first = demos.first().ok_or(Error::Invalid {
        field: "episodes",
        problem: "no demonstrations to play".into(),
    })?;
    let mut topics = crate::sim_data::topic_map(first, &spec.preset)?;
    if spec.ground_truth {
        topics.ground_truth = Some(GROUND_TRUTH_TOPIC.into());
    }
    let object_topics: Vec<String> = topics
        .objects
        .values()
        .map(|o| o.topic().to_string())
        .collect();
    let pub_topics: Vec<(String, MsgType, bool)> = topics
        .channels()
        .into_iter()
        .map(|(t, ty)| {
            // Robot state is best-effort at 1 kHz; objects and the ground truth are reliable.
            let fast = !object_topics.contains(&t) && topics.ground_truth.as_ref() != Some(&t);
            (t, ty, fast)
        })
        .collect();
    let mut all_topics = pub_topics.clone();
    // The demonstrations' start and end, as a foot pedal marks them (reliable).
    all_topics.push((EPISODE_TOPIC.into(), MsgType::String, false));
    let publisher = TopicPublisher::new(dds, "dynamac_sim_robot", &all_topics)?;
    let mut out = Publisher {
        publisher: &publisher,
        per_topic: BTreeMap::new(),
    };
    // Half a second for discovery before the first message: a recorder already listening
    // matches the new writers meanwhile, so the first demonstration is whole from its start
    // marker on (a lab's teacher, too, starts a while after the robot comes up).
    std::thread::sleep(Duration::from_millis(500));
    let t_start = Instant::now();
    for (k, demo) in demos.iter().enumerate() {
        let (lo, hi) = demo.common_span();
        on_demo(Playing {
            index: k,
            of: demos.len(),
            length_s: hi - lo,
            hold_s: 2.0 * spec.hold_s,
            topics: pub_topics.len(),
        });
        play(k, demo, &topics, spec, control, &mut out);
        if control.is_cancelled() {
            break;
        }
    }
    Ok(Published {
        per_topic: out.per_topic,
        elapsed_s: t_start.elapsed().as_secs_f64(),
    })
}

pub(crate) struct Publisher<'a> {
    pub(crate) publisher: &'a TopicPublisher,
    pub(crate) per_topic: BTreeMap<String, u64>,
}

impl Publisher<'_> {
    /// One arm's state as franka_ros2 publishes it: the end-effector pose, the finger joints
    /// (each half the opening) and placeholder arm joints.
    pub(crate) fn arm_state(
        &mut self,
        topics: &TopicMap,
        arm: &str,
        stamp: i64,
        ee: &Pose,
        opening: f64,
    ) {
        let Some(t) = topics.arms.get(arm) else {
            return;
        };
        let pose = PoseStamped {
            header: Header::new(stamp, &topics.world_frame),
            pose: RosPose::from_pose(ee),
        };
        self.send(&t.ee_pose, Payload::Pose(pose));
        if let Some(g) = &t.gripper {
            let n = t.gripper_joints.len().max(1) as f64;
            self.send(
                g,
                joints(
                    stamp,
                    t.gripper_joints.clone(),
                    vec![opening / n; t.gripper_joints.len()],
                ),
            );
        }
        if let Some(js) = &t.joint_states {
            self.send(
                js,
                joints(
                    stamp,
                    ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
                    vec![0.0; ARM_JOINTS.len()],
                ),
            );
        }
    }

    /// One object's pose, as a pose topic or a transform, as its source says.
    pub(crate) fn object(&mut self, topics: &TopicMap, name: &str, stamp: i64, pose: &Pose) {
        let Some(src) = topics.objects.get(name) else {
            return;
        };
        let world = &topics.world_frame;
        let p = RosPose::from_pose(pose);
        let m = match src {
            ObjectSource::Pose { .. } => Payload::Pose(PoseStamped {
                header: Header::new(stamp, world),
                pose: p,
            }),
            ObjectSource::Tf {
                child_frame,
                parent_frame,
                ..
            } => Payload::Tf(TfMessage {
                transforms: vec![TransformStamped {
                    header: Header::new(stamp, parent_frame.as_deref().unwrap_or(world)),
                    child_frame_id: child_frame.clone(),
                    transform: p,
                }],
            }),
        };
        self.send(src.topic(), m);
    }

    pub(crate) fn send(&mut self, topic: &str, m: Payload) {
        match self.publisher.publish(topic, m) {
            Ok(()) => *self.per_topic.entry(topic.to_string()).or_insert(0) += 1,
            // A full reliable window is the subscriber's problem, not a reason to stop.
            Err(e) => tracing::debug!(error = %e, "publish failed"),
        }
    }
}

/// Plays one demonstration in real time, holding its first and last pose for `hold_s`, between
/// a start marker stamped at its first message and an end marker stamped at its last, on
/// [`EPISODE_TOPIC`].
fn play(
    index: usize,
    demo: &Demonstration,
    topics: &TopicMap,
    spec: &SimRobotSpec,
    control: Control<'_>,
    out: &mut Publisher<'_>,
) {
    let arm_dt = 1e-3 / spec.rate_scale;
    let object_every = 10usize;
    let (lo, hi) = demo.common_span();
    let total = (hi - lo) + 2.0 * spec.hold_s;
    let steps = (total / arm_dt).ceil() as usize;
    let t0 = Instant::now();
    let wall0 = wall_now_ns();
    // The truth in header-stamp seconds: demonstration time `td` is stamped
    // `wall0 + (td - lo + hold)`.
    let truth = topics.ground_truth.as_ref().and_then(|topic| {
        let mut gt = demo.ground_truth.clone()?;
        let shift = wall0 as f64 * 1e-9 - lo + spec.hold_s;
        for g in &mut gt.grasps {
            g.start += shift;
            g.end += shift;
        }
        for c in &mut gt.skill_changes {
            c.t += shift;
        }
        let data = serde_json::to_string(&gt).ok()?;
        Some((topic.clone(), StringMsg { data }))
    });
    let once_a_second = (1.0 / arm_dt).round().max(1.0) as usize;
    let marker = |event, stamp_ns| {
        Payload::Text(StringMsg {
            data: EpisodeMarker {
                event,
                episode: index as u64,
                stamp_ns,
            }
            .to_json(),
        })
    };
    // The start again every 100 ms of the lead-in hold: a recorder whose subscription was
    // still being matched when the first one went out (volatile, reliable: it would be lost)
    // gets a later copy, and takes the messages since the stamp from its pre-roll; copies
    // of the marker it already acted on are ignored.
    let resend_every = (0.1 / arm_dt).round().max(1.0) as usize;
    let resend_until = (spec.hold_s / arm_dt).round() as usize;
    out.send(EPISODE_TOPIC, marker(MarkerEvent::Start, wall0));
    let mut last_stamp = wall0;
    for i in 0..steps {
        if i > 0 && i % resend_every == 0 && i <= resend_until {
            out.send(EPISODE_TOPIC, marker(MarkerEvent::Start, wall0));
        }
        if control.is_cancelled() {
            return;
        }
        if let Some((topic, msg)) = &truth
            && i % once_a_second == 0
        {
            out.send(topic, Payload::Text(msg.clone()));
        }
        let due = t0 + Duration::from_secs_f64(i as f64 * arm_dt);
        if let Some(d) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        // Demonstration time (simulated seconds), clamped during the holds.
        let td = (lo + i as f64 * arm_dt - spec.hold_s).clamp(lo, hi);
        let stamp = wall0 + (i as f64 * arm_dt * 1e9) as i64;
        last_stamp = stamp;
        for (arm, track) in &demo.arms {
            out.arm_state(
                topics,
                arm,
                stamp,
                &track.ee.sample(td),
                track.gripper.sample(td),
            );
        }
        // Objects at 100 Hz, and at the last step, so every topic has a message stamped
        // at the end marker.
        if i % object_every == 0 || i + 1 == steps {
            for (name, track) in &demo.frames {
                out.object(topics, name, stamp, &track.sample(td));
            }
        }
    }
    out.send(EPISODE_TOPIC, marker(MarkerEvent::End, last_stamp));
}
