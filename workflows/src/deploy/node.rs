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
    Float64, Float64MultiArray, Header, MsgType, PoseStamped, RosPose, StringMsg, TfMessage,
    TwistStamped, Vector3,
};
use dynamac_recorder::writer::wall_now_ns;
use dynamac_recorder::{Bases, CalibrationFile, CommandTopics, ObjectSource, Preset, TopicMap};
use dynamac_safety::{ArmOutput, GateCommand, Status};
use dynamac_trainer::{Command, Model, Observation};

use super::controller::{Controller, Tick, ee_input, frame_input, model_objects};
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

/// The longest deploy sleeps in sim time without an input: the watchdog, the status and
/// the gripper actions still come round at least this often when the simulator is silent.
const SIM_TIME_WAIT: Duration = Duration::from_millis(1);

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

/// A `/clock` this far behind the newest one is not a late copy of an instant (a simulator
/// re-sends only the instant it waits on) but another clock: a second simulator on the domain,
/// or one that restarted.
const CLOCK_WENT_BACK_NS: i64 = 1_000_000_000;

/// The status after RustDDS's event loop ended (`report`: its log line, printed in full on
/// stderr): what to do first, so a terminal-wide status line never cuts it off, then the OS
/// error alone (`Interrupted system call`) rather than the whole `Os { .. }` debug text.
fn event_loop_problem(report: &str) -> String {
    let cause = report
        .split_once("message: \"")
        .and_then(|(_, rest)| rest.split_once('"'))
        .map_or(report, |(message, _)| message);
    format!(
        "holding: restart deploy: RustDDS stopped receiving ({cause}), as after a stop and \
         continue"
    )
}

/// Simulated time (`--use-sim-time`): the newest `/clock` and when it last advanced.
#[derive(Debug, Default)]
struct SimClock {
    /// Newest `/clock`, ns.
    now_ns: Option<i64>,
    /// The first `/clock` that went back by more than [`CLOCK_WENT_BACK_NS`]: (newest, it).
    /// Latched: following the newest of two clocks would mix two simulators' poses and send
    /// one scene's targets into the other, so the node holds until it is restarted.
    went_back: Option<(i64, i64)>,
    /// The first `/clock`, ns (the node's time 0 in sim time).
    first_ns: Option<i64>,
    /// Wall time of the newest advance.
    advanced: Option<Instant>,
    /// The clock time of the last control period, ns.
    last_tick_ns: Option<i64>,
    /// Samples of the newest instant received after the first (a simulator waiting for an
    /// answer re-sends it): when the clock stops, they tell whether the simulator is still
    /// heard.
    repeats: u64,
    /// Answers sent again since the newest instant came (see [`Node::answer_again`]).
    answered_again: u64,
}

impl SimClock {
    fn feed(&mut self, ns: i64) {
        if self.now_ns == Some(ns) {
            self.repeats += 1;
        }
        match self.now_ns {
            Some(n) if ns <= n => {
                if ns < n - CLOCK_WENT_BACK_NS {
                    self.went_back.get_or_insert((n, ns));
                }
            }
            _ => {
                self.now_ns = Some(ns);
                self.first_ns.get_or_insert(ns);
                self.advanced = Some(Instant::now());
                self.repeats = 0;
                self.answered_again = 0;
            }
        }
    }

    /// Why the clock cannot be followed, once it went back.
    fn went_back_problem(&self) -> Option<String> {
        self.went_back.map(|(newest, back)| {
            format!(
                "holding: {CLOCK_TOPIC} went back from {:.2} s to {:.2} s: a second simulator \
                 on this ROS domain, or a restarted one; restart deploy",
                newest as f64 * 1e-9,
                back as f64 * 1e-9
            )
        })
    }

    /// Seconds since the first `/clock`.
    fn secs(&self, ns: i64) -> f64 {
        (ns - self.first_ns.unwrap_or(ns)) as f64 * 1e-9
    }

    /// When a message stamped `stamp_ns` counts as received, in the node's time: in sim time
    /// its stamp (a simulator stamps an instant's messages with that instant), at most
    /// `ahead` seconds past the clock, since an instant's poses may come just before its
    /// `/clock` but a stamp far ahead must not keep a stopped stream fresh; else `now`.
    ///
    /// Stamping inputs with the clock at the moment they were drained made their ages, and
    /// so the period a new scene's policy restarts at, depend on which topic a drain visited
    /// first: two lockstep runs of one scene parted at its second period.
    fn received_at(&self, use_sim_time: bool, stamp_ns: i64, now: f64, ahead: f64) -> f64 {
        if use_sim_time && self.first_ns.is_some() {
            self.secs(stamp_ns).min(now + ahead)
        } else {
            now
        }
    }

    /// The node's time for inputs: in sim time the newest `/clock`'s seconds (0 before
    /// the first), else `wall_s`.
    fn now_s(&self, use_sim_time: bool, wall_s: f64) -> f64 {
        match (use_sim_time, self.now_ns) {
            (true, Some(ns)) => self.secs(ns),
            (true, None) => 0.0,
            (false, _) => wall_s,
        }
    }
}

/// When a period began: the deadline it was due at and when the loop woke for it.
#[derive(Debug, Clone, Copy)]
struct Wake {
    /// When the period was due (sim time: when the loop woke).
    deadline: Instant,
    /// When the loop woke.
    woke: Instant,
    /// Wall seconds since the node started.
    wall_s: f64,
}

/// What draining the inputs found out about time.
#[derive(Debug, Clone, Copy)]
struct Drained {
    /// The node's time for the inputs (sim time: the newest `/clock`'s seconds).
    now: f64,
    /// The simulator published the instant already answered again (it missed the answer).
    asked_again: bool,
    /// Sim time: this drain saw `/clock` advance to a new instant.
    advanced: bool,
}

/// Whether a control period is due, with its `dt`, and why the arms hold in sim time.
#[derive(Debug, Clone)]
struct Due {
    due: bool,
    dt: f64,
    clock_problem: Option<String>,
}

/// What one control period did, for the status: whether the arms may move, and which were
/// clamped into the workspace.
type Ticked = (bool, Vec<String>);

/// The status's summary of a period.
fn ticked(tick: &Tick) -> Ticked {
    let clamped = tick
        .output
        .arms
        .iter()
        .filter(|(_, o)| o.clamped)
        .map(|(a, _)| a.clone())
        .collect();
    (tick.output.status.moving_allowed(), clamped)
}

/// The inputs side of the node: the latest observation, the arms' bases, and what was
/// refused. Fed by [`Node::drain_inputs`], one message at a time.
#[derive(Debug)]
struct Received {
    inputs: Inputs,
    bases: Bases,
    /// Per arm, why its latest pose's frame could not be resolved to a base.
    refused_bases: BTreeMap<String, String>,
    /// Newest header stamp of each arm's pose (sim time: a period waits for them).
    ee_stamp: BTreeMap<String, i64>,
    /// Newest header stamp of each object pose of this scene (sim time: a period waits for
    /// the objects seen so far too; a tracker's gap costs a short wait, not a stale input).
    object_stamp: BTreeMap<String, i64>,
}

impl Received {
    /// A `PoseStamped` on a topic with `roles`: an arm's pose (through its base) or an
    /// object's.
    fn pose(&mut self, ctl: &mut Controller, roles: &[Role], m: &PoseStamped, now: f64) {
        let stamp = m.header.stamp.as_nanos();
        for role in roles {
            match role {
                Role::Ee(arm) => match self.bases.resolve(arm, &m.header.frame_id) {
                    Ok(r) => {
                        self.refused_bases.remove(arm);
                        if let Some(p) =
                            self.inputs
                                .take_pose(ctl, ee_input(arm), &m.pose, stamp, now, &r.base)
                        {
                            self.inputs.obs.ee.insert(arm.clone(), p);
                            self.bases.remember(arm, r);
                            let e = self.ee_stamp.entry(arm.clone()).or_insert(stamp);
                            *e = (*e).max(stamp);
                        }
                    }
                    Err(problem) => {
                        self.inputs.refused += 1;
                        if self
                            .refused_bases
                            .insert(arm.clone(), problem.clone())
                            .is_none()
                        {
                            tracing::warn!("{problem}");
                        }
                    }
                },
                Role::Object(name, None) => {
                    if let Some(p) = self.inputs.take_pose(
                        ctl,
                        frame_input(name),
                        &m.pose,
                        stamp,
                        now,
                        &Pose::identity(),
                    ) {
                        self.inputs.obs.frames.insert(name.clone(), p);
                        let e = self.object_stamp.entry(name.clone()).or_insert(stamp);
                        *e = (*e).max(stamp);
                    }
                }
                Role::Object(_, Some(_)) => {}
            }
        }
    }

    /// A `TFMessage` on a topic with `roles`: the transforms of the objects read from TF.
    fn tf(&mut self, ctl: &mut Controller, roles: &[Role], m: &TfMessage, now: f64) {
        for role in roles {
            let Role::Object(name, Some((child, parent))) = role else {
                continue;
            };
            for tr in m.transforms.iter().filter(|tr| {
                &tr.child_frame_id == child
                    && parent.as_ref().is_none_or(|p| &tr.header.frame_id == p)
            }) {
                let stamp = tr.header.stamp.as_nanos();
                if let Some(p) = self.inputs.take_pose(
                    ctl,
                    frame_input(name),
                    &tr.transform,
                    stamp,
                    now,
                    &Pose::identity(),
                ) {
                    self.inputs.obs.frames.insert(name.clone(), p);
                }
            }
        }
    }
}

/// The running node: its DDS entities, the controller, and what it remembers between
/// periods. [`run`] drives it one period at a time: wait → drain inputs → control →
/// publish → status.
struct Node<'a> {
    spec: &'a DeploySpec,
    plan: &'a Plan,
    ctl: Controller,
    roles: BTreeMap<String, Vec<Role>>,
    subscriber: TopicSubscriber,
    publisher: TopicPublisher,
    grippers: Option<crate::gripper_actions::GripperActions>,
    received: Received,
    clock: SimClock,
    timing: LoopTiming,
    period: Duration,
    /// How long to busy-wait before each deadline.
    spin: Duration,
    /// In sim time, a `/clock` stopped for longer than this (wall time) holds the arms.
    clock_timeout: Duration,
    t0: Instant,
    /// Periods since the start (wall time).
    k: u64,
    scene_resets: u64,
    /// Each arm's last setpoint, for the twist.
    last_setpoint: BTreeMap<String, Pose>,
    /// Sim time: the last period's messages per topic, for a simulator that asks again.
    last_answer: BTreeMap<String, Payload>,
    /// The last period's state, as the status says it.
    last_state: String,
    last_status: Option<DeployStatus>,
    /// Since when poses have arrived in frames only `/tf_static` can place while it has
    /// said nothing (wall time), and how often it was subscribed again.
    tf_static_silent: Option<Instant>,
    tf_static_retries: u32,
}

/// How long poses may arrive in frames that only `/tf_static` places, with `/tf_static`
/// silent, before deploy subscribes to it again ([`TopicSubscriber::resubscribe`]). A latched
/// sample reaches a late reader within milliseconds when it reaches it at all.
const TF_STATIC_RETRY: Duration = Duration::from_secs(2);

impl<'a> Node<'a> {
    /// Checks the rate, creates the controller, subscribes to every input topic and the
    /// control, scene, `/tf_static` (and `/clock`) topics, offers every command topic, and
    /// starts the gate with `--autostart`.
    fn open(spec: &'a DeploySpec, plan: &'a Plan, dds: &DdsOptions) -> Result<Self> {
        if !(spec.rate_hz.is_finite() && spec.rate_hz > 0.0 && spec.rate_hz <= 2000.0) {
            return Err(Error::Invalid {
                field: "rate_hz",
                problem: format!("must be in (0, 2000] Hz, got {}", spec.rate_hz),
            });
        }
        let mut ctl = Controller::new(&plan.model, spec.policy, spec.safety.clone())?;
        let bases = Bases::new(&plan.topics.world_frame, &plan.topics.bases)?;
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
        let grippers = crate::gripper_actions::GripperActions::when(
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
        Ok(Self {
            spec,
            plan,
            ctl,
            roles,
            subscriber,
            publisher,
            grippers,
            received: Received {
                inputs: Inputs::default(),
                bases,
                refused_bases: BTreeMap::new(),
                ee_stamp: BTreeMap::new(),
                object_stamp: BTreeMap::new(),
            },
            clock: SimClock::default(),
            timing: LoopTiming::default(),
            period,
            // A core idle for most of a long period wakes late (measured here: p99 0.5 ms
            // at 100 Hz with 150 µs of spin, 3 µs at 1 kHz), so a tenth of the period,
            // between 150 µs and 1 ms: 10 % of a core at 100 Hz, 15 % at 1 kHz.
            spin: (period / 10).clamp(Duration::from_micros(150), Duration::from_millis(1)),
            // In sim time a stopped /clock holds within the watchdog's timeout of wall time.
            clock_timeout: Duration::from_secs_f64(spec.safety.watchdog.timeout_s),
            t0: Instant::now(),
            k: 0,
            scene_resets: 0,
            last_setpoint: BTreeMap::new(),
            last_answer: BTreeMap::new(),
            last_state: String::new(),
            last_status: None,
            tf_static_silent: None,
            tf_static_retries: 0,
        })
    }

    /// The period's `dt`, seconds.
    fn dt(&self) -> f64 {
        self.period.as_secs_f64()
    }

    /// Waits for the next period: its deadline on the wall clock, or (sim time, driven by
    /// `/clock`) until an input arrives, at most [`SIM_TIME_WAIT`]. A simulator in lockstep
    /// waits for each answer, so the time from its `/clock` to deploy's wake-up is time
    /// the whole loop stands still.
    fn wait_for_period(&mut self) -> Wake {
        let (deadline, woke) = if self.spec.use_sim_time {
            self.subscriber.wait(SIM_TIME_WAIT);
            let woke = Instant::now();
            (woke, woke)
        } else {
            self.k += 1;
            let deadline = self.t0 + self.period.mul_f64(self.k as f64);
            sleep_until(deadline, self.spin);
            (deadline, Instant::now())
        };
        Wake {
            deadline,
            woke,
            wall_s: (woke - self.t0).as_secs_f64(),
        }
    }

    /// Takes every message received since the last period: poses and TF into the
    /// observation (fed to the watchdog), `/clock`, `/tf_static` into the bases, a scene
    /// reset, and gate commands from the control topic and from `keys`, which are applied.
    /// In sim time the inputs' ages are in the clock's seconds: a pose, and a scene reset,
    /// count as received at their header stamps ([`SimClock::received_at`]).
    fn drain_inputs(&mut self, keys: Option<&Receiver<GateCommand>>, wall_s: f64) -> Drained {
        let Self {
            spec,
            ctl,
            roles,
            subscriber,
            received,
            clock,
            ..
        } = self;
        let use_sim_time = spec.use_sim_time;
        let ahead = 2.0 * self.period.as_secs_f64();
        let mut gate_msgs: Vec<(GateCommand, &'static str)> = Vec::new();
        let mut scene: Option<SceneReset> = None;
        let mut now = clock.now_s(use_sim_time, wall_s);
        let mut asked_again = false;
        let before_ns = clock.now_ns;
        let tf_static_is_input = roles.contains_key(TF_STATIC_TOPIC);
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
                now = clock.now_s(use_sim_time, wall_s);
            }
            (TF_STATIC_TOPIC, Payload::Tf(m)) if !tf_static_is_input => {
                received.bases.add_tf(&m);
            }
            (t, Payload::Pose(m)) => {
                let at = clock.received_at(use_sim_time, m.header.stamp.as_nanos(), now, ahead);
                received.pose(ctl, roles.get(t).map_or(&[], Vec::as_slice), &m, at);
            }
            (t, Payload::Tf(m)) => {
                received.tf(ctl, roles.get(t).map_or(&[], Vec::as_slice), &m, now);
            }
            _ => {}
        });
        if let Some(s) = scene {
            let at = self.clock.received_at(use_sim_time, s.stamp_ns, now, ahead);
            self.reset_scene(&s, at);
        }
        if let Some(rx) = keys {
            while let Ok(c) = rx.try_recv() {
                gate_msgs.push((c, "the keyboard"));
            }
        }
        for (c, who) in gate_msgs {
            if let Err(e) = self.ctl.gate(c, who) {
                tracing::warn!("{who}: {e}");
            }
        }
        Drained {
            now,
            asked_again,
            advanced: self.clock.now_ns != before_ns,
        }
    }

    /// Subscribes to `/tf_static` again when poses keep arriving in frames it has to place
    /// and it has delivered nothing for [`TF_STATIC_RETRY`]: a transient-local reader that
    /// missed the latched sample would otherwise hold the arms for good ("nothing places it
    /// in the world frame"), as a deploy facing the twin did now and then at start-up.
    fn retry_tf_static(&mut self) {
        let silent = !self.roles.contains_key(TF_STATIC_TOPIC)
            && self.received.bases.static_frames().is_empty()
            && !self.received.refused_bases.is_empty();
        if !silent {
            self.tf_static_silent = None;
            return;
        }
        let since = *self.tf_static_silent.get_or_insert_with(Instant::now);
        if since.elapsed() < TF_STATIC_RETRY {
            return;
        }
        self.tf_static_retries += 1;
        // Said once: a lab with no tf publisher at all would otherwise read it every 2 s,
        // and the status's bases line already says what is missing.
        if self.tf_static_retries == 1 {
            tracing::warn!(
                "{TF_STATIC_TOPIC}: nothing for {} s while the arms' poses need it; \
                 subscribing again every {} s until it comes",
                TF_STATIC_RETRY.as_secs(),
                TF_STATIC_RETRY.as_secs()
            );
        } else {
            tracing::debug!(
                retries = self.tf_static_retries,
                "{TF_STATIC_TOPIC}: subscribing again"
            );
        }
        if let Err(e) =
            self.subscriber
                .resubscribe(TF_STATIC_TOPIC, MsgType::TfMessage, SubQos::Latched)
        {
            tracing::warn!("{TF_STATIC_TOPIC}: subscribing again failed: {e}");
        }
        self.tf_static_silent = Some(Instant::now());
    }

    /// [`Node::drain_inputs`], and in sim time once more after a drain that saw a new
    /// instant. The simulator publishes an instant's poses and objects before its `/clock`,
    /// and DDS hands them to the readers in that order, but a drain visits the topics one
    /// after another: a pass that reads the clock can have passed the objects' topic just
    /// before their sample came in. The second pass takes it, so the period computes on
    /// everything published for its instant, however the machine's threads interleave, and a
    /// lockstep run gives the same episodes whatever the load.
    fn drain_period(&mut self, keys: Option<&Receiver<GateCommand>>, wall_s: f64) -> Drained {
        let first = self.drain_inputs(keys, wall_s);
        if !(self.spec.use_sim_time && first.advanced) {
            return first;
        }
        let again = self.drain_inputs(keys, wall_s);
        Drained {
            now: again.now,
            asked_again: first.asked_again || again.asked_again,
            advanced: true,
        }
    }

    /// A new scene: poses stamped before it are refused, the controller waits for every
    /// input of the new scene, and the old scene's setpoints are forgotten (they are no
    /// answer to an instant of the new one).
    fn reset_scene(&mut self, s: &SceneReset, now: f64) {
        self.received.inputs.scene_stamp = s.stamp_ns;
        self.received.object_stamp.clear();
        self.ctl.scene_reset(now);
        self.scene_resets += 1;
        self.last_setpoint.clear();
        self.last_answer.clear();
    }

    /// Whether a control period is due: every period of wall time, or each time the
    /// simulated clock has advanced by one (to within 1 µs of rounding).
    fn period_due(&self) -> Due {
        let dt = self.dt();
        if let Some(report) = dynamac_recorder::live::event_loop::event_loop_stopped() {
            return Due {
                due: false,
                dt,
                clock_problem: Some(event_loop_problem(report)),
            };
        }
        if !self.spec.use_sim_time {
            return Due {
                due: true,
                dt,
                clock_problem: None,
            };
        }
        let (Some(ns), Some(at)) = (self.clock.now_ns, self.clock.advanced) else {
            return Due {
                due: false,
                dt,
                clock_problem: Some(format!(
                    "holding: no {CLOCK_TOPIC} yet (--use-sim-time: nothing moves until a simulator publishes rosgraph_msgs/msg/Clock)"
                )),
            };
        };
        if let Some(problem) = self.clock.went_back_problem() {
            return Due {
                due: false,
                dt,
                clock_problem: Some(problem),
            };
        }
        let stalled = at.elapsed();
        let clock_problem = (stalled > self.clock_timeout).then(|| {
            format!(
                "holding: {CLOCK_TOPIC} stopped {:.2} s ago (wall time; its instant heard {} \
                 times more since, answered again {} times)",
                stalled.as_secs_f64(),
                self.clock.repeats,
                self.clock.answered_again
            )
        });
        // The arms' and the objects' poses of this step are published with the clock: wait
        // for them briefly (20 ms of wall time), so what a period sees does not depend on
        // which message the machine happened to deliver first. A reliable object stream can
        // arrive after the best-effort clock published behind it (measured: the cube's
        // sample of an instant missing from its period in one run of two, which set the two
        // runs apart from 0.3 s on). Objects count once seen in the scene; during a tracker's
        // gap nothing comes and the period goes on after the wait.
        let period_ns = self.period.as_nanos() as i64;
        let fresh = |s: Option<&i64>| s.is_some_and(|s| *s >= ns - period_ns / 2);
        let poses_in = (self
            .plan
            .commands
            .keys()
            .all(|arm| fresh(self.received.ee_stamp.get(arm)))
            && self.received.object_stamp.values().all(|s| fresh(Some(s))))
            || stalled > Duration::from_millis(20);
        let (due, dt) = match self.clock.last_tick_ns {
            None => (poses_in, dt),
            Some(last) if ns - last >= period_ns - 1_000 => {
                (poses_in, ((ns - last) as f64 * 1e-9).min(10.0 * dt))
            }
            Some(_) => (false, dt),
        };
        Due {
            due,
            dt,
            clock_problem,
        }
    }

    /// A simulator that re-sends the instant it waits on gets the same answer again, the
    /// targets last (see [`Node::publish_arm`]).
    fn answer_again(&mut self) {
        self.clock.answered_again += 1;
        let targets: Vec<&str> = self
            .plan
            .commands
            .values()
            .map(|c| c.target_pose.as_str())
            .collect();
        let (last, first): (Vec<_>, Vec<_>) = self
            .last_answer
            .iter()
            .partition(|(topic, _)| targets.contains(&topic.as_str()));
        for (topic, m) in first.into_iter().chain(last) {
            if let Err(e) = self.publisher.publish(topic, m.clone()) {
                tracing::debug!(%topic, error = %e, "publish failed");
            }
        }
    }

    /// One control period: the policy behind the safety layer on the latest observation.
    fn control(&mut self, now: f64, dt: f64) -> Tick {
        if self.spec.use_sim_time {
            self.clock.last_tick_ns = self.clock.now_ns;
        }
        let tick = self.ctl.tick(now, dt, &self.received.inputs.obs);
        self.last_state = if self.ctl.awaiting_scene(now) {
            format!(
                "{} (waiting for every input from the new scene)",
                tick.output.status
            )
        } else {
            tick.output.status.to_string()
        };
        tick
    }

    /// Publishes a period's setpoints (and covariances), stamped with the clock's time in
    /// sim time, unless the gate is idle: an idle node commands nothing.
    fn publish(&mut self, tick: &Tick, dt: f64) {
        if matches!(tick.output.status, Status::Idle) {
            return;
        }
        let stamp = match (self.spec.use_sim_time, self.clock.now_ns) {
            (true, Some(ns)) => ns,
            _ => wall_now_ns(),
        };
        for (arm, out) in &tick.output.arms {
            self.publish_arm(arm, out, stamp, dt);
        }
        if let Some(cmds) = &tick.policy {
            self.publish_covariances(cmds);
        }
    }

    /// Records the period's timing once its setpoints are out: how late it woke, the
    /// policy's time, and whether it overran into the next period (sim time: the policy's
    /// time only, a clocked loop has no deadline to miss).
    fn record_timing(&mut self, tick: &Tick, wake: &Wake) {
        if self.spec.use_sim_time {
            self.timing
                .record(Duration::ZERO, tick.policy_time, self.period, false);
        } else {
            let missed = Instant::now() > wake.deadline + self.period;
            self.timing.record(
                wake.woke - wake.deadline,
                tick.policy_time,
                self.period,
                missed,
            );
        }
    }

    /// Publishes one arm's setpoint, in the frame its poses arrive in (its base frame for
    /// franka_ros2), its gripper (as an action or an opening), and its twist (the setpoint's
    /// change over `dt`, turned with the frame).
    fn publish_arm(&mut self, arm: &str, out: &ArmOutput, stamp: i64, dt: f64) {
        let Some(topics) = self.plan.commands.get(arm) else {
            return;
        };
        let Self {
            spec,
            publisher,
            grippers,
            received,
            last_setpoint,
            last_answer,
            ..
        } = self;
        let mut send = |topic: &str, m: Payload| {
            if spec.use_sim_time {
                last_answer.insert(topic.to_string(), m.clone());
            }
            if let Err(e) = publisher.publish(topic, m) {
                tracing::debug!(%topic, error = %e, "publish failed");
            }
        };
        let (frame, target) = received.bases.to_command(arm, &out.setpoint);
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
                        (out.setpoint.translation.vector - prev.translation.vector) / dt,
                        (out.setpoint.rotation * prev.rotation.inverse()).scaled_axis() / dt,
                    )
                },
            );
            let (lin, ang) = received.bases.velocity_to_command(arm, &lin, &ang);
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
        // The target last: a lockstep simulator steps once it has the period's target, so
        // the gripper and twist of the period must be on their way before it (sent after
        // it, the gripper's change now and then landed a period late, and two runs of one
        // scene parted).
        send(
            &topics.target_pose,
            Payload::Pose(PoseStamped {
                header: Header::new(stamp, &frame),
                pose: RosPose::from_pose(&target),
            }),
        );
        last_setpoint.insert(arm.to_string(), out.setpoint);
    }

    /// The fused command's covariance, row-major 6 × 6, for each arm with a covariance
    /// topic (a compliant controller).
    fn publish_covariances(&self, cmds: &[(String, Command)]) {
        for (arm, c) in cmds {
            let Some(t) = self
                .plan
                .commands
                .get(arm)
                .and_then(|c| c.covariance.as_ref())
            else {
                continue;
            };
            let cov = &c.fused.cov;
            let data: Vec<f64> = (0..6)
                .flat_map(|r| (0..6).map(move |col| cov[(r, col)]))
                .collect();
            if let Err(e) = self.publisher.publish(
                t,
                Payload::FloatArray(Float64MultiArray::matrix(6, 6, data)),
            ) {
                tracing::debug!(topic = %t, error = %e, "publish failed");
            }
        }
    }

    /// The status at `run_s`: the clock's problem wins, else this period's state (or the
    /// last one's when no period ran), with the arms' phases, timing, bases and grippers.
    fn status(
        &self,
        run_s: f64,
        clock_problem: Option<String>,
        ticked: Option<Ticked>,
    ) -> DeployStatus {
        let (moving, clamped) = match (&clock_problem, ticked) {
            (Some(_), _) => (false, Vec::new()),
            (None, Some(t)) => t,
            (None, None) => (
                self.last_status.as_ref().is_some_and(|s| s.moving),
                Vec::new(),
            ),
        };
        let state = match clock_problem {
            Some(p) => p,
            None if self.last_state.is_empty() => "starting".to_string(),
            None => self.last_state.clone(),
        };
        let r = &self.received;
        DeployStatus {
            t_s: run_s,
            state,
            moving,
            arms: self.ctl.phases(moving),
            timing: self.timing.summary(),
            jumps_followed: self.ctl.safety().jumps_followed(),
            scene_resets: self.scene_resets,
            refused_inputs: r.inputs.refused,
            finished: self.ctl.finished(),
            clamped,
            bases: self
                .plan
                .commands
                .keys()
                .map(
                    |arm| match (r.refused_bases.get(arm), r.bases.resolved(arm)) {
                        (Some(problem), _) => problem.clone(),
                        (None, Some(b)) => format!("{arm}: {} ({})", b.frame, b.source),
                        (None, None) => format!("{arm}: no pose yet"),
                    },
                )
                .collect(),
            grippers: self.grippers.as_ref().map_or_else(Vec::new, |g| {
                g.states()
                    .into_iter()
                    .map(|s| {
                        if s.failed_grasps > 0 {
                            format!("{}: {} ({} failed grasps)", s.arm, s.state, s.failed_grasps)
                        } else {
                            format!("{}: {}", s.arm, s.state)
                        }
                    })
                    .collect()
            }),
        }
    }

    /// Moves the gripper actions' goals and results on, every loop, due or not.
    fn poll_grippers(&mut self) {
        if let Some(g) = self.grippers.as_mut() {
            g.poll();
        }
    }

    /// Publishes the status on [`STATUS_TOPIC`] as JSON, tells `on_status`, and keeps it.
    fn publish_status(&mut self, status: DeployStatus, on_status: &mut dyn FnMut(&DeployStatus)) {
        if let Ok(json) = serde_json::to_string(&status)
            && let Err(e) = self
                .publisher
                .publish(STATUS_TOPIC, Payload::Text(StringMsg { data: json }))
        {
            tracing::debug!(error = %e, "status publish failed");
        }
        on_status(&status);
        self.last_status = Some(status);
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
///
/// Each period hands off to one function per step: wait for it, drain the inputs, and
/// when a period is due control, publish and record its timing; then the status, when it
/// is time.
pub fn run(
    spec: &DeploySpec,
    plan: &Plan,
    dds: &DdsOptions,
    control: Control<'_>,
    keys: Option<&Receiver<GateCommand>>,
    on_status: &mut dyn FnMut(&DeployStatus),
) -> Result<DeployStatus> {
    let mut node = Node::open(spec, plan, dds)?;
    let mut next_status = 0.0;
    loop {
        let wake = node.wait_for_period();
        let drained = node.drain_period(keys, wake.wall_s);
        node.retry_tf_static();
        let due = node.period_due();
        if drained.asked_again && !due.due {
            node.answer_again();
        }
        let ticked = due.due.then(|| {
            let tick = node.control(drained.now, due.dt);
            node.publish(&tick, due.dt);
            node.record_timing(&tick, &wake);
            ticked(&tick)
        });
        node.poll_grippers();
        let run_s = if spec.use_sim_time {
            drained.now
        } else {
            wake.wall_s
        };
        let done = control.is_cancelled() || spec.duration_s.is_some_and(|d| run_s >= d);
        if wake.wall_s >= next_status || done {
            next_status = wake.wall_s + spec.status_every_s;
            let status = node.status(run_s, due.clock_problem, ticked);
            node.publish_status(status, on_status);
        }
        if done {
            break;
        }
    }
    node.last_status.ok_or(Error::Cancelled)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_ended_event_loop_says_what_to_do_first_and_the_os_error_alone() {
        let p = event_loop_problem(
            "dp_event_loop poll failed: Os { code: 4, kind: Interrupted, message: \
             \"Interrupted system call\" }",
        );
        assert!(p.starts_with("holding: restart deploy: "), "{p}");
        assert!(p.contains("(Interrupted system call)"), "{p}");
        assert!(p.len() < 120, "{p}");
        let other = event_loop_problem("dp_event_loop poll failed: something else");
        assert!(
            other.contains("(dp_event_loop poll failed: something else)"),
            "{other}"
        );
    }

    #[test]
    fn a_clock_that_goes_back_is_latched_and_a_repeated_instant_is_not() {
        let mut c = SimClock::default();
        c.feed(5_000_000_000);
        c.feed(5_010_000_000);
        c.feed(5_010_000_000); // the instant re-sent
        c.feed(5_000_000_000); // a late copy of the last instant but one
        assert_eq!(c.went_back_problem(), None);
        assert_eq!(c.now_ns, Some(5_010_000_000));
        assert_eq!(c.repeats, 1);
        c.feed(2_000_000); // another simulator's clock, or a restarted one
        let p = c.went_back_problem().expect("went back");
        assert!(p.contains("went back from 5.01 s to 0.00 s"), "{p}");
        c.feed(5_020_000_000); // the newest clock goes on: still latched
        assert!(c.went_back_problem().is_some());
        assert_eq!(c.repeats, 0);
    }
}
