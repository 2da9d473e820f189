//! The deploy node on ROS 2: subscribe to the model's frames and both end-effectors, run
//! the policy runtime behind the safety layer at a fixed rate, publish the setpoints.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use dynamac_core::{Control, Pose};
use dynamac_recorder::calibration::TF_STATIC_TOPIC;
use dynamac_recorder::live::{
    CLOCK_TOPIC, DdsOptions, Payload, SubQos, TopicPublisher, TopicSubscriber,
};
use dynamac_recorder::msg::{
    Float64, Float64MultiArray, Header, MsgType, PoseStamped, RosPose, StringMsg, TwistStamped,
    Vector3,
};
use dynamac_recorder::writer::wall_now_ns;
use dynamac_recorder::{Bases, CalibrationFile, CommandTopics, ObjectSource, Preset, TopicMap};
use dynamac_safety::{GateCommand, Status};
use dynamac_trainer::{Model, Observation};

use super::controller::{Controller, ee_input, frame_input, model_objects};
use super::timing::LoopTiming;
use super::{CONTROL_TOPIC, DeploySpec, DeployStatus, SCENE_TOPIC, STATUS_TOPIC, SceneReset};
use crate::{Error, Result};

/// Everything checked before a single DDS entity exists: the model, the topics that feed
/// its frames and the topics that command its arms.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The loaded, validated model.
    pub model: Model,
    /// Where each arm's pose and each object frame come from.
    pub topics: TopicMap,
    /// Where each arm is commanded.
    pub commands: BTreeMap<String, CommandTopics>,
}

impl Plan {
    /// Adds the explicit bases of a calibration file (`[bases.<arm>]`) over the preset's;
    /// refused with the file named when it does not parse, a base is not a valid pose, or it
    /// names an arm the model does not have.
    pub fn with_calibration(mut self, path: &Path) -> Result<Self> {
        let cal = CalibrationFile::load(path)?;
        cal.check_arms(path, &self.topics.arm_names())?;
        self.topics.bases.extend(cal.bases);
        Ok(self)
    }
}

/// A preset by built-in name, or a preset file.
pub fn load_preset(preset: &str) -> Result<Preset> {
    let path = Path::new(preset);
    if preset.ends_with(".toml") || path.is_file() {
        Ok(Preset::load(path)?)
    } else {
        Ok(Preset::builtin(preset)?)
    }
}

/// Loads the model and resolves its topics, refusing a model the preset cannot serve: an
/// unknown model-file version, an arm the preset does not have, a frame it does not map,
/// a preset without command topics.
pub fn plan(model_path: &Path, preset: &str) -> Result<Plan> {
    let model = Model::load(model_path)?;
    let preset = load_preset(preset)?;
    let arms: Vec<&str> = model.arms.iter().map(|a| a.name.as_str()).collect();
    for a in &arms {
        if !preset.arms.iter().any(|p| p == a) {
            return Err(Error::Invalid {
                field: "preset",
                problem: format!(
                    "{}: model arm {a} is not an arm of preset {} (its arms: {})",
                    model_path.display(),
                    preset.name,
                    preset.arms.join(", ")
                ),
            });
        }
    }
    let objects = model_objects(&model);
    let objs: Vec<&str> = objects.iter().map(String::as_str).collect();
    let topics = preset.topic_map(&arms, &objs)?;
    if let Some(f) = objects.iter().find(|f| !topics.objects.contains_key(*f)) {
        return Err(Error::Invalid {
            field: "preset",
            problem: format!(
                "{}: frame {f} is not mapped by preset {}",
                model_path.display(),
                preset.name
            ),
        });
    }
    let commands = preset.command_topics(&arms)?;
    Ok(Plan {
        model,
        topics,
        commands,
    })
}

/// What a received message is to the node.
#[derive(Debug, Clone)]
enum Role {
    Ee(String),
    /// An object; for TF, the child frame and required parent.
    Object(String, Option<(String, Option<String>)>),
}

fn roles(topics: &TopicMap) -> BTreeMap<String, Vec<Role>> {
    let mut out: BTreeMap<String, Vec<Role>> = BTreeMap::new();
    for (arm, t) in &topics.arms {
        out.entry(t.ee_pose.clone())
            .or_default()
            .push(Role::Ee(arm.clone()));
    }
    for (name, src) in &topics.objects {
        let tf = match src {
            ObjectSource::Pose { .. } => None,
            ObjectSource::Tf {
                child_frame,
                parent_frame,
                ..
            } => Some((child_frame.clone(), parent_frame.clone())),
        };
        out.entry(src.topic().to_string())
            .or_default()
            .push(Role::Object(name.clone(), tf));
    }
    out
}

/// Sleeps until `deadline`: the OS sleep for all but the last `spin`, then a busy wait,
/// because a control loop cannot afford the scheduler's wake-up slack.
fn sleep_until(deadline: Instant, spin: Duration) {
    let now = Instant::now();
    if let Some(d) = deadline.checked_duration_since(now)
        && d > spin
    {
        std::thread::sleep(d - spin);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

/// The latest observation, filled from received messages.
#[derive(Debug, Default)]
struct Inputs {
    obs: Observation,
    /// Poses stamped before this (ns) belong to the previous scene.
    scene_stamp: i64,
    /// Messages refused: non-finite or non-unit poses, stamps of a previous scene.
    refused: u64,
}

impl Inputs {
    /// A received pose as a world pose through `base` (identity for world-frame inputs),
    /// fed to the watchdog; `None` (counted) when it is of a previous scene or invalid.
    fn take_pose(
        &mut self,
        ctl: &mut Controller,
        input: String,
        pose: &RosPose,
        stamp: i64,
        now: f64,
        base: &Pose,
    ) -> Option<Pose> {
        if stamp < self.scene_stamp {
            self.refused += 1;
            return None;
        }
        let (p, q) = pose.parts();
        match dynamac_core::pose::from_parts_checked(|| input.clone(), p, q) {
            Ok(pose) => {
                let pose = base * pose;
                ctl.feed_pose(&input, &pose, now);
                Some(pose)
            }
            Err(e) => {
                tracing::warn!("refused {input}: {e}");
                self.refused += 1;
                None
            }
        }
    }
}

/// Simulated time (`--use-sim-time`): the newest `/clock` and when it last advanced.
#[derive(Debug, Default)]
struct SimClock {
    /// Newest `/clock`, ns.
    now_ns: Option<i64>,
    /// The first `/clock`, ns (the node's time 0 in sim time).
    first_ns: Option<i64>,
    /// Wall time of the newest advance.
    advanced: Option<Instant>,
    /// The clock time of the last control period, ns.
    last_tick_ns: Option<i64>,
}

impl SimClock {
    fn feed(&mut self, ns: i64) {
        if self.now_ns.is_none_or(|n| ns > n) {
            self.now_ns = Some(ns);
            self.first_ns.get_or_insert(ns);
            self.advanced = Some(Instant::now());
        }
    }

    /// Seconds since the first `/clock`.
    fn secs(&self, ns: i64) -> f64 {
        (ns - self.first_ns.unwrap_or(ns)) as f64 * 1e-9
    }
}

/// Runs the node until cancelled or `spec.duration_s` has passed. Gate commands arrive from
/// `keys` (the terminal) and from [`CONTROL_TOPIC`]; `on_status` is told every
/// `spec.status_every_s` (wall time).
///
/// Each arm's poses are read through its base ([`Bases`]: the plan's explicit bases, else
/// world-frame poses as they are, else `/tf_static`), and its setpoints go out in the frame
/// its poses arrive in (the base frame the Cartesian impedance controller takes), the
/// twist turned with it.
pub fn run(
    spec: &DeploySpec,
    plan: &Plan,
    dds: &DdsOptions,
    control: Control<'_>,
    keys: Option<&Receiver<GateCommand>>,
    on_status: &mut dyn FnMut(&DeployStatus),
) -> Result<DeployStatus> {
    if !(spec.rate_hz.is_finite() && spec.rate_hz > 0.0 && spec.rate_hz <= 2000.0) {
        return Err(Error::Invalid {
            field: "rate_hz",
            problem: format!("must be in (0, 2000] Hz, got {}", spec.rate_hz),
        });
    }
    let mut ctl = Controller::new(&plan.model, spec.policy, spec.safety.clone())?;
    let mut bases = Bases::new(&plan.topics.world_frame, &plan.topics.bases)?;
    let roles = roles(&plan.topics);
    let mut subs: Vec<(String, MsgType, SubQos)> = roles
        .keys()
        .map(|t| {
            let ty = plan.topics.topic_type(t).unwrap_or(MsgType::PoseStamped);
            (t.clone(), ty, SubQos::Stream)
        })
        .collect();
    subs.push((CONTROL_TOPIC.into(), MsgType::String, SubQos::Stream));
    subs.push((SCENE_TOPIC.into(), MsgType::String, SubQos::Stream));
    if !roles.contains_key(TF_STATIC_TOPIC) {
        subs.push((TF_STATIC_TOPIC.into(), MsgType::TfMessage, SubQos::Latched));
    }
    if spec.use_sim_time {
        subs.push((CLOCK_TOPIC.into(), MsgType::Clock, SubQos::Clock));
    }
    let subscriber = TopicSubscriber::with_qos(dds, "dynamac_deploy_in", &subs)?;
    let mut pubs: Vec<(String, MsgType, bool)> = Vec::new();
    for c in plan.commands.values() {
        for (t, ty) in c.channels() {
            pubs.push((t, ty, true));
        }
    }
    pubs.push((STATUS_TOPIC.into(), MsgType::String, false));
    let publisher = TopicPublisher::new(dds, "dynamac_deploy", &pubs)?;
    let arms: Vec<String> = plan.commands.keys().cloned().collect();
    let mut grippers = crate::gripper_actions::GripperActions::when(
        spec.gripper_actions,
        dds,
        &arms,
        spec.safety.grasp,
    )?;

    if spec.autostart {
        ctl.gate(GateCommand::Start, "--autostart")
            .map_err(|problem| Error::Invalid {
                field: "autostart",
                problem,
            })?;
    }
    let period = Duration::from_secs_f64(1.0 / spec.rate_hz);
    let dt = period.as_secs_f64();
    let period_ns = period.as_nanos() as i64;
    // How long to busy-wait before each deadline. A core idle for most of a long period
    // wakes late (measured here: p99 0.5 ms at 100 Hz with 150 µs of spin, 3 µs at 1 kHz),
    // so a tenth of the period, between 150 µs and 1 ms: 10 % of a core at 100 Hz, 15 % at
    // 1 kHz.
    let spin = (period / 10).clamp(Duration::from_micros(150), Duration::from_millis(1));
    // In sim time a stopped /clock holds within the watchdog's timeout of wall time.
    let clock_timeout = Duration::from_secs_f64(spec.safety.watchdog.timeout_s);
    let mut inputs = Inputs::default();
    let mut timing = LoopTiming::default();
    let mut scene_resets = 0u64;
    let mut last_setpoint: BTreeMap<String, Pose> = BTreeMap::new();
    let mut last_status = None;
    let mut refused_bases: BTreeMap<String, String> = BTreeMap::new();
    let mut clock = SimClock::default();
    let mut last_state = String::new();
    // Newest header stamp of each arm's pose (sim time: a period waits for them).
    let mut ee_stamp: BTreeMap<String, i64> = BTreeMap::new();
    // Sim time: the last period's messages per topic, for a simulator that asks again.
    let mut last_answer: BTreeMap<String, Payload> = BTreeMap::new();
    let t0 = Instant::now();
    let mut next_status = 0.0;
    let mut k: u64 = 0;
    loop {
        let woke;
        let deadline;
        if spec.use_sim_time {
            // Driven by /clock: look for input often, never for longer than a period.
            std::thread::sleep(Duration::from_micros(200));
            woke = Instant::now();
            deadline = woke;
        } else {
            k += 1;
            deadline = t0 + period.mul_f64(k as f64);
            sleep_until(deadline, spin);
            woke = Instant::now();
        }
        let wall_s = (woke - t0).as_secs_f64();

        // Inputs. In sim time their ages are in the clock's seconds: stamp them with the
        // newest /clock (a pose arriving between two periods is as old as that clock).
        let mut gate_msgs: Vec<(GateCommand, &'static str)> = Vec::new();
        let mut scene: Option<SceneReset> = None;
        let feed_now = |clock: &SimClock| match (spec.use_sim_time, clock.now_ns) {
            (true, Some(ns)) => clock.secs(ns),
            (true, None) => 0.0,
            (false, _) => wall_s,
        };
        let mut now = feed_now(&clock);
        let mut asked_again = false;
        subscriber.drain(&mut |topic, payload| match (topic, payload) {
            (CONTROL_TOPIC, Payload::Text(m)) => match m.data.parse::<GateCommand>() {
                Ok(c) => gate_msgs.push((c, CONTROL_TOPIC)),
                Err(e) => tracing::warn!("{CONTROL_TOPIC}: {e}"),
            },
            (SCENE_TOPIC, Payload::Text(m)) => match serde_json::from_str::<SceneReset>(&m.data) {
                Ok(s) => scene = Some(s),
                Err(e) => tracing::warn!("{SCENE_TOPIC}: not a scene reset: {e}"),
            },
            (CLOCK_TOPIC, Payload::Clock(c)) => {
                let ns = c.clock.as_nanos();
                // The instant already answered, again: the simulator did not get the answer
                // (best-effort) and asks once more.
                if clock.last_tick_ns == Some(ns) {
                    asked_again = true;
                }
                clock.feed(ns);
                now = feed_now(&clock);
            }
            (TF_STATIC_TOPIC, Payload::Tf(m)) if !roles.contains_key(TF_STATIC_TOPIC) => {
                bases.add_tf(&m);
            }
            (t, Payload::Pose(m)) => {
                for role in roles.get(t).into_iter().flatten() {
                    let stamp = m.header.stamp.as_nanos();
                    match role {
                        Role::Ee(arm) => match bases.resolve(arm, &m.header.frame_id) {
                            Ok(r) => {
                                refused_bases.remove(arm);
                                if let Some(p) = inputs.take_pose(
                                    &mut ctl,
                                    ee_input(arm),
                                    &m.pose,
                                    stamp,
                                    now,
                                    &r.base,
                                ) {
                                    inputs.obs.ee.insert(arm.clone(), p);
                                    bases.remember(arm, r);
                                    let e = ee_stamp.entry(arm.clone()).or_insert(stamp);
                                    *e = (*e).max(stamp);
                                }
                            }
                            Err(problem) => {
                                inputs.refused += 1;
                                if refused_bases.insert(arm.clone(), problem.clone()).is_none() {
                                    tracing::warn!("{problem}");
                                }
                            }
                        },
                        Role::Object(name, None) => {
                            if let Some(p) = inputs.take_pose(
                                &mut ctl,
                                frame_input(name),
                                &m.pose,
                                stamp,
                                now,
                                &Pose::identity(),
                            ) {
                                inputs.obs.frames.insert(name.clone(), p);
                            }
                        }
                        Role::Object(_, Some(_)) => {}
                    }
                }
            }
            (t, Payload::Tf(m)) => {
                for role in roles.get(t).into_iter().flatten() {
                    let Role::Object(name, Some((child, parent))) = role else {
                        continue;
                    };
                    for tr in m.transforms.iter().filter(|tr| {
                        &tr.child_frame_id == child
                            && parent.as_ref().is_none_or(|p| &tr.header.frame_id == p)
                    }) {
                        let stamp = tr.header.stamp.as_nanos();
                        if let Some(p) = inputs.take_pose(
                            &mut ctl,
                            frame_input(name),
                            &tr.transform,
                            stamp,
                            now,
                            &Pose::identity(),
                        ) {
                            inputs.obs.frames.insert(name.clone(), p);
                        }
                    }
                }
            }
            _ => {}
        });
        if let Some(s) = scene {
            inputs.scene_stamp = s.stamp_ns;
            ctl.scene_reset(now);
            scene_resets += 1;
            last_setpoint.clear();
            // The old scene's setpoints are no answer to an instant of the new one.
            last_answer.clear();
        }
        if let Some(rx) = keys {
            while let Ok(c) = rx.try_recv() {
                gate_msgs.push((c, "the keyboard"));
            }
        }
        for (c, who) in gate_msgs {
            if let Err(e) = ctl.gate(c, who) {
                tracing::warn!("{who}: {e}");
            }
        }

        // Whether a control period is due: every period of wall time, or each time the
        // simulated clock has advanced by one (to within 1 µs of rounding).
        let (due, dt_now, clock_problem) = if spec.use_sim_time {
            match (clock.now_ns, clock.advanced) {
                (None, _) | (_, None) => (
                    false,
                    dt,
                    Some(format!(
                        "holding: no {CLOCK_TOPIC} yet (--use-sim-time: nothing moves until a simulator publishes rosgraph_msgs/msg/Clock)"
                    )),
                ),
                (Some(ns), Some(at)) => {
                    let stalled = at.elapsed();
                    let problem = (stalled > clock_timeout).then(|| {
                        format!(
                            "holding: {CLOCK_TOPIC} stopped {:.2} s ago (wall time)",
                            stalled.as_secs_f64()
                        )
                    });
                    // The arms' poses of this step are published with the clock: wait for
                    // them briefly (20 ms of wall time), so what a period sees does not
                    // depend on which message the machine happened to deliver first.
                    let poses_in = plan
                        .commands
                        .keys()
                        .all(|arm| ee_stamp.get(arm).is_some_and(|s| *s >= ns - period_ns / 2))
                        || stalled > Duration::from_millis(20);
                    match clock.last_tick_ns {
                        None => (poses_in, dt, problem),
                        Some(last) if ns - last >= period_ns - 1_000 => (
                            poses_in,
                            ((ns - last) as f64 * 1e-9).min(10.0 * dt),
                            problem,
                        ),
                        Some(_) => (false, dt, problem),
                    }
                }
            }
        } else {
            (true, dt, None)
        };

        // A simulator that re-sends the instant it waits on gets the same answer again.
        if asked_again && !due {
            for (topic, m) in &last_answer {
                if let Err(e) = publisher.publish(topic, m.clone()) {
                    tracing::debug!(%topic, error = %e, "publish failed");
                }
            }
        }

        // Control.
        let mut tick_status = None;
        if due {
            if spec.use_sim_time {
                clock.last_tick_ns = clock.now_ns;
            }
            let tick = ctl.tick(now, dt_now, &inputs.obs);
            let stamp = match (spec.use_sim_time, clock.now_ns) {
                (true, Some(ns)) => ns,
                _ => wall_now_ns(),
            };
            if !matches!(tick.output.status, Status::Idle) {
                for (arm, out) in &tick.output.arms {
                    let Some(topics) = plan.commands.get(arm) else {
                        continue;
                    };
                    let mut send = |topic: &str, m: Payload| {
                        if spec.use_sim_time {
                            last_answer.insert(topic.to_string(), m.clone());
                        }
                        if let Err(e) = publisher.publish(topic, m) {
                            tracing::debug!(%topic, error = %e, "publish failed");
                        }
                    };
                    // In the frame the arm's poses arrive in: its base frame for franka_ros2.
                    let (frame, target) = bases.to_command(arm, &out.setpoint);
                    send(
                        &topics.target_pose,
                        Payload::Pose(PoseStamped {
                            header: Header::new(stamp, &frame),
                            pose: RosPose::from_pose(&target),
                        }),
                    );
                    match grippers.as_mut() {
                        Some(g) => g.command(arm, out.gripper),
                        None => send(
                            &topics.gripper,
                            Payload::Float(Float64 { data: out.gripper }),
                        ),
                    }
                    if let Some(t) = &topics.twist {
                        let (lin, ang) = last_setpoint.get(arm).map_or(
                            (nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros()),
                            |prev| {
                                (
                                    (out.setpoint.translation.vector - prev.translation.vector)
                                        / dt_now,
                                    (out.setpoint.rotation * prev.rotation.inverse()).scaled_axis()
                                        / dt_now,
                                )
                            },
                        );
                        let (lin, ang) = bases.velocity_to_command(arm, &lin, &ang);
                        let v = |v: nalgebra::Vector3<f64>| Vector3 {
                            x: v.x,
                            y: v.y,
                            z: v.z,
                        };
                        send(
                            t,
                            Payload::Twist(TwistStamped {
                                header: Header::new(stamp, &frame),
                                linear: v(lin),
                                angular: v(ang),
                            }),
                        );
                    }
                    last_setpoint.insert(arm.clone(), out.setpoint);
                }
                if let Some(cmds) = &tick.policy {
                    for (arm, c) in cmds {
                        let Some(t) = plan.commands.get(arm).and_then(|c| c.covariance.as_ref())
                        else {
                            continue;
                        };
                        let cov = &c.fused.cov;
                        let data: Vec<f64> = (0..6)
                            .flat_map(|r| (0..6).map(move |col| cov[(r, col)]))
                            .collect();
                        if let Err(e) = publisher.publish(
                            t,
                            Payload::FloatArray(Float64MultiArray::matrix(6, 6, data)),
                        ) {
                            tracing::debug!(topic = %t, error = %e, "publish failed");
                        }
                    }
                }
            }
            if spec.use_sim_time {
                // A clocked loop has no deadline to miss: only the policy's time counts.
                timing.record(Duration::ZERO, tick.policy_time, period, false);
            } else {
                let missed = Instant::now() > deadline + period;
                timing.record(woke - deadline, tick.policy_time, period, missed);
            }
            let moving = tick.output.status.moving_allowed();
            last_state = if ctl.awaiting_scene(now) {
                format!(
                    "{} (waiting for every input from the new scene)",
                    tick.output.status
                )
            } else {
                tick.output.status.to_string()
            };
            tick_status = Some((
                moving,
                tick.output
                    .arms
                    .iter()
                    .filter(|(_, o)| o.clamped)
                    .map(|(a, _)| a.clone())
                    .collect::<Vec<_>>(),
            ));
        }

        if let Some(g) = grippers.as_mut() {
            g.poll();
        }
        let run_s = if spec.use_sim_time { now } else { wall_s };
        let done = control.is_cancelled() || spec.duration_s.is_some_and(|d| run_s >= d);
        if wall_s >= next_status || done {
            next_status = wall_s + spec.status_every_s;
            let (moving, clamped) = match (&clock_problem, tick_status) {
                (Some(_), _) => (false, Vec::new()),
                (None, Some(t)) => t,
                (None, None) => (
                    last_status
                        .as_ref()
                        .is_some_and(|s: &DeployStatus| s.moving),
                    Vec::new(),
                ),
            };
            let state = match &clock_problem {
                Some(p) => p.clone(),
                None if last_state.is_empty() => "starting".to_string(),
                None => last_state.clone(),
            };
            let status = DeployStatus {
                t_s: run_s,
                state,
                moving,
                arms: ctl.phases(moving),
                timing: timing.summary(),
                jumps_followed: ctl.safety().jumps_followed(),
                scene_resets,
                refused_inputs: inputs.refused,
                finished: ctl.finished(),
                clamped,
                bases: plan
                    .commands
                    .keys()
                    .map(|arm| match (refused_bases.get(arm), bases.resolved(arm)) {
                        (Some(problem), _) => problem.clone(),
                        (None, Some(r)) => format!("{arm}: {} ({})", r.frame, r.source),
                        (None, None) => format!("{arm}: no pose yet"),
                    })
                    .collect(),
                grippers: grippers.as_ref().map_or_else(Vec::new, |g| {
                    g.states()
                        .into_iter()
                        .map(|s| {
                            if s.failed_grasps > 0 {
                                format!(
                                    "{}: {} ({} failed grasps)",
                                    s.arm, s.state, s.failed_grasps
                                )
                            } else {
                                format!("{}: {}", s.arm, s.state)
                            }
                        })
                        .collect()
                }),
            };
            if let Ok(json) = serde_json::to_string(&status)
                && let Err(e) =
                    publisher.publish(STATUS_TOPIC, Payload::Text(StringMsg { data: json }))
            {
                tracing::debug!(error = %e, "status publish failed");
            }
            on_status(&status);
            last_status = Some(status);
        }
        if done {
            break;
        }
    }
    last_status.ok_or(Error::Cancelled)
}
