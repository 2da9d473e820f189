//! Teleoperation of real (or sim-robot) arms over ROS 2: a person's input through
//! [`crate::teleop::Teleop`] (deadman, input timeout, leash) and then the same safety layer as
//! `dynamac deploy` (gate, watchdog on the end-effector poses, limits, workspace), published on
//! the preset's command topics; optionally recording episodes with LeRobot's keys, so
//! teleoperated demonstrations train like kinesthetic ones.
//!
//! Input arrives as [`TeleopEvent`]s on a channel, so the terminal, a gamepad or a script
//! drive the same loop.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use dynamac_core::{Control, Pose};
use dynamac_recorder::calibration::TF_STATIC_TOPIC;
use dynamac_recorder::live::{DdsOptions, Payload, SubQos, TopicPublisher, TopicSubscriber};
use dynamac_recorder::msg::{Float64, Header, MsgType, PoseStamped, RosPose};
use dynamac_recorder::writer::wall_now_ns;
use dynamac_recorder::{Bases, CalibrationFile};
use dynamac_safety::{GateCommand, Proposed, SafetyConfig, SafetyLayer, Status};

use crate::deploy::controller::ee_input;
use crate::deploy::node::load_preset;
use crate::keys::{Action, Key, action};
use crate::record::{RecordSetup, Saved, Session};
use crate::teleop::{CommandFrame, Teleop, TeleopConfig, TeleopInput};
use crate::{Error, Result};

/// What `dynamac teleop` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct TeleopSpec {
    /// Topic-map preset (built-in name or file) with `[command]` topics.
    pub preset: String,
    /// The arms that can be driven (empty: all of the preset's); one is selected at a time.
    pub arms: Vec<String>,
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// The safety layer's limits, workspace and watchdog.
    pub safety: SafetyConfig,
    /// Top speeds, input timeout and leash of the input.
    pub teleop: TeleopConfig,
    /// Record episodes into this dataset (LeRobot keys).
    pub record: Option<RecordSetup>,
    /// Who demonstrates (recorded in each episode).
    pub operator: String,
    /// Seconds between status reports.
    pub status_every_s: f64,
    /// Explicit base calibrations (`[bases.<arm>]`) over the preset's; without one an arm's
    /// base comes from its poses' frame and `/tf_static` (see
    /// [`dynamac_recorder::calibration`]).
    pub calibration: Option<PathBuf>,
    /// Drive the Franka Hands through franka_gripper's `move`/`grasp` actions
    /// (`--gripper actions`; grasps as the safety file's `[grasp]` says) instead of the
    /// preset's gripper topic.
    pub gripper_actions: bool,
}

impl TeleopSpec {
    /// Every arm of `preset`, 100 Hz, default limits, not recording.
    pub fn new(preset: &str) -> Self {
        Self {
            preset: preset.into(),
            arms: Vec::new(),
            rate_hz: 100.0,
            safety: SafetyConfig::default(),
            teleop: TeleopConfig::default(),
            record: None,
            operator: String::new(),
            status_every_s: 0.2,
            calibration: None,
            gripper_actions: false,
        }
    }
}

/// One thing a person did.
#[derive(Debug, Clone, PartialEq)]
pub enum TeleopEvent {
    /// Velocity input (with its deadman) for the selected arm, valid for the input timeout.
    Input(TeleopInput),
    /// Start, pause, stop or restart the safety gate.
    Gate(GateCommand),
    /// A recording key (space starts, → saves, ← re-records).
    Record(Key),
    /// Select the next arm.
    NextArm,
    /// Multiply the speed scale (clamped to `[0.05, 1]`).
    Scale(f64),
    /// Toggle world / tool axes.
    ToggleFrame,
    /// Set the axes and the speed scale (a front end with its own controls for them).
    Settings {
        /// World or tool axes.
        frame: CommandFrame,
        /// Speed scale, clamped to `[0.05, 1]`.
        speed_scale: f64,
    },
    /// End the session (an episode in progress is saved).
    Quit,
}

/// The session's state, for a status line.
#[derive(Debug, Clone, PartialEq)]
pub struct TeleopStatus {
    /// Seconds since the session started.
    pub t_s: f64,
    /// The safety layer's state.
    pub state: String,
    /// The selected arm.
    pub arm: String,
    /// Whether the selected arm's deadman is held with fresh input.
    pub enabled: bool,
    /// World or tool axes.
    pub frame: CommandFrame,
    /// Speed scale.
    pub speed_scale: f64,
    /// Whether an episode is being recorded.
    pub recording: bool,
    /// Episodes saved this session.
    pub saved: usize,
    /// What happened last (an episode saved with its verdict, a refusal).
    pub message: Option<String>,
}

impl TeleopStatus {
    /// One terminal line.
    pub fn line(&self) -> String {
        let mut s = format!(
            "[{:6.1} s] {} | arm {} {} | {} axes, speed ×{:.2}",
            self.t_s,
            self.state,
            self.arm,
            if self.enabled {
                "MOVING"
            } else {
                "deadman released"
            },
            self.frame.as_str(),
            self.speed_scale
        );
        if self.recording {
            s.push_str(" | ● recording");
        }
        if self.saved > 0 {
            s.push_str(&format!(" | {} saved", self.saved));
        }
        s
    }
}

/// What the session did.
#[derive(Debug, Clone, PartialEq)]
pub struct TeleopSummary {
    /// Episodes saved (file names in the dataset).
    pub saved: Vec<String>,
    /// The dataset recorded into.
    pub dataset: Option<PathBuf>,
}

/// Runs the session until [`TeleopEvent::Quit`], a cancel, or the channel closing.
pub fn run(
    spec: &TeleopSpec,
    dds: &DdsOptions,
    control: Control<'_>,
    events: &Receiver<TeleopEvent>,
    on_status: &mut dyn FnMut(&TeleopStatus),
) -> Result<TeleopSummary> {
    let preset = load_preset(&spec.preset)?;
    let arms: Vec<String> = if spec.arms.is_empty() {
        preset.arms.clone()
    } else {
        spec.arms.clone()
    };
    let arm_refs: Vec<&str> = arms.iter().map(String::as_str).collect();
    let mut topics = preset.topic_map(&arm_refs, &[])?;
    if let Some(path) = &spec.calibration {
        let cal = CalibrationFile::load(path)?;
        cal.check_arms(path, &arms)?;
        topics.bases.extend(cal.bases);
    }
    // Poses in through each arm's base, targets out in the frame its poses arrive in.
    let mut bases = Bases::new(&topics.world_frame, &topics.bases)?;
    let commands = preset.command_topics(&arm_refs)?;
    let mut safety = SafetyLayer::new(spec.safety.clone(), &arms).map_err(|e| Error::Invalid {
        field: "safety",
        problem: e.to_string(),
    })?;
    for a in &arms {
        safety.watchdog_mut().expect(&ee_input(a));
    }
    let mut teleops: BTreeMap<String, Teleop> = arms
        .iter()
        .map(|a| {
            let mut t = Teleop::new(a);
            t.config = spec.teleop;
            (a.clone(), t)
        })
        .collect();
    let mut session = match &spec.record {
        Some(setup) => Some(Session::open(setup, dds.clone(), &spec.operator)?),
        None => None,
    };
    let ee_topics: BTreeMap<String, String> = topics
        .arms
        .iter()
        .map(|(a, t)| (t.ee_pose.clone(), a.clone()))
        .collect();
    let mut subs: Vec<(String, MsgType, SubQos)> = ee_topics
        .keys()
        .map(|t| (t.clone(), MsgType::PoseStamped, SubQos::Stream))
        .collect();
    subs.push((TF_STATIC_TOPIC.into(), MsgType::TfMessage, SubQos::Latched));
    let subscriber = TopicSubscriber::with_qos(dds, "dynamac_teleop_in", &subs)?;
    let mut pubs = Vec::new();
    for c in commands.values() {
        pubs.push((c.target_pose.clone(), MsgType::PoseStamped, true));
        pubs.push((c.gripper.clone(), MsgType::Float64, true));
    }
    let publisher = TopicPublisher::new(dds, "dynamac_teleop", &pubs)?;
    let mut grippers = crate::gripper_actions::GripperActions::when(
        spec.gripper_actions,
        dds,
        &arms,
        spec.safety.grasp,
    )?;
    let mut gripper_said: Vec<String> = Vec::new();

    let period = Duration::from_secs_f64(1.0 / spec.rate_hz.clamp(1.0, 1000.0));
    let dt = period.as_secs_f64();
    let mut selected = 0usize;
    let mut ee: BTreeMap<String, Pose> = BTreeMap::new();
    let mut saved: Vec<String> = Vec::new();
    let mut message: Option<String> = None;
    let mut last_refusal: Option<String> = None;
    let t0 = Instant::now();
    let mut next_status = 0.0;
    let mut k: u64 = 0;
    let mut quit = false;
    while !quit && !control.is_cancelled() {
        k += 1;
        let deadline = t0 + period.mul_f64(k as f64);
        if let Some(d) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        let wall = Instant::now();
        let now = (wall - t0).as_secs_f64();
        subscriber.drain(&mut |topic, m| {
            if let (TF_STATIC_TOPIC, Payload::Tf(tf)) = (topic, &m) {
                bases.add_tf(tf);
                return;
            }
            let (Some(arm), Payload::Pose(m)) = (ee_topics.get(topic), m) else {
                return;
            };
            let (p, q) = m.pose.parts();
            let pose = dynamac_core::pose::from_parts_checked(|| topic.to_string(), p, q)
                .map_err(|e| e.to_string())
                .and_then(|pose| bases.to_world(arm, &m.header.frame_id, &pose));
            match pose {
                Ok(pose) => {
                    safety.feed_pose(&ee_input(arm), &pose, now);
                    ee.insert(arm.clone(), pose);
                }
                Err(e) => {
                    if last_refusal.as_deref() != Some(e.as_str()) {
                        tracing::warn!("refused {topic}: {e}");
                        message = Some(e.clone());
                        last_refusal = Some(e);
                    }
                }
            }
        });
        loop {
            let ev = match events.try_recv() {
                Ok(ev) => ev,
                Err(std::sync::mpsc::TryRecvError::Empty) => break,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    quit = true;
                    break;
                }
            };
            let arm = &arms[selected];
            match ev {
                TeleopEvent::Input(input) => {
                    if let Some(t) = teleops.get_mut(arm) {
                        t.set_input(input, wall);
                    }
                }
                TeleopEvent::Gate(c) => {
                    if let Err(e) = safety.gate_mut().apply(c, "the operator") {
                        message = Some(e.to_string());
                    }
                }
                TeleopEvent::NextArm => {
                    // The arm left behind stops where it is.
                    if let Some(t) = teleops.get_mut(arm) {
                        t.set_input(TeleopInput::default(), wall);
                    }
                    selected = (selected + 1) % arms.len();
                }
                TeleopEvent::Scale(f) => {
                    for t in teleops.values_mut() {
                        t.speed_scale = (t.speed_scale * f).clamp(0.05, 1.0);
                    }
                }
                TeleopEvent::Settings { frame, speed_scale } => {
                    for t in teleops.values_mut() {
                        t.frame = frame;
                        t.speed_scale = speed_scale.clamp(0.05, 1.0);
                    }
                }
                TeleopEvent::ToggleFrame => {
                    for t in teleops.values_mut() {
                        t.frame = match t.frame {
                            CommandFrame::World => CommandFrame::Tool,
                            CommandFrame::Tool => CommandFrame::World,
                        };
                    }
                }
                TeleopEvent::Record(key) => {
                    if let Some(s) = session.as_mut() {
                        message = Some(record_key(s, key)?);
                        if let Some(f) = s.last_saved()
                            && saved.last().map(String::as_str) != Some(f)
                        {
                            saved.push(f.to_string());
                        }
                    }
                }
                TeleopEvent::Quit => quit = true,
            }
        }

        // Proposals: only arms whose deadman is held with fresh input propose; the others
        // hold in this very period.
        let obs = dynamac_sim::Observation {
            t: now,
            ee: ee.clone(),
            gripper: BTreeMap::new(),
            frames: BTreeMap::new(),
        };
        let mut proposed = BTreeMap::new();
        for (arm, t) in &mut teleops {
            let enabled = t.enabled(wall);
            let cmd = t.command(&obs, dt, wall);
            if let (true, Some(c)) = (enabled, cmd.get(arm)) {
                proposed.insert(arm.clone(), Proposed::at(c.target, c.gripper));
            }
        }
        let out = safety.command(now, dt, &ee, &proposed);
        if !matches!(out.status, Status::Idle) {
            let stamp = wall_now_ns();
            for (arm, o) in &out.arms {
                let Some(c) = commands.get(arm) else { continue };
                let (frame, target) = bases.to_command(arm, &o.setpoint);
                let pose = PoseStamped {
                    header: Header::new(stamp, &frame),
                    pose: RosPose::from_pose(&target),
                };
                let sent = publisher
                    .publish(&c.target_pose, Payload::Pose(pose))
                    .and_then(|()| match grippers.as_mut() {
                        Some(g) => {
                            g.command(arm, o.gripper);
                            Ok(())
                        }
                        None => publisher
                            .publish(&c.gripper, Payload::Float(Float64 { data: o.gripper })),
                    });
                if let Err(e) = sent {
                    tracing::debug!(error = %e, "publish failed");
                }
            }
        }
        if let Some(g) = grippers.as_mut() {
            g.poll();
            // A finished or failed gripper goal is news once, as a person at the robot sees it.
            let said: Vec<String> = g
                .states()
                .into_iter()
                .map(|st| format!("{} gripper: {}", st.arm, st.state))
                .collect();
            for (i, line) in said.iter().enumerate() {
                if gripper_said.get(i) != Some(line)
                    && (line.contains(" ok")
                        || line.contains("FAILED")
                        || line.contains("no answer"))
                {
                    message = Some(line.clone());
                }
            }
            gripper_said = said;
        }
        if now >= next_status || quit {
            next_status = now + spec.status_every_s;
            let arm = &arms[selected];
            let t = &teleops[arm];
            on_status(&TeleopStatus {
                t_s: now,
                state: out.status.to_string(),
                arm: arm.clone(),
                enabled: t.enabled(wall) && out.status.moving_allowed(),
                frame: t.frame,
                speed_scale: t.speed_scale,
                recording: session.as_ref().is_some_and(Session::is_recording),
                saved: saved.len(),
                message: message.take(),
            });
        }
    }
    let dataset = session.as_ref().map(|s| s.root().to_path_buf());
    if let Some(s) = session
        && let Some(Saved::Episode(e)) = s.finish()?
    {
        saved.push(e.entry.file);
    }
    Ok(TeleopSummary { saved, dataset })
}

/// A recording key on the session, as `record`'s terminal does it; the message says what
/// happened (and, for a saved episode, the check against the dataset).
fn record_key(s: &mut Session, key: Key) -> Result<String> {
    Ok(match action(key, s.is_recording()) {
        Action::Start => format!("recording {}", s.start_episode()?.display()),
        Action::Save => match s.save()? {
            Saved::Episode(e) => {
                let verdict = crate::check::check_saved(s.root(), &e.entry.file)
                    .map_or_else(|err| format!("not checked: {err}"), |v| v.to_string());
                format!(
                    "saved {} ({:.1} s): {verdict}",
                    e.entry.file, e.entry.duration_s
                )
            }
            Saved::Discarded { path, silent } => format!(
                "discarded to {}: silent topics {}",
                path.display(),
                silent.join(", ")
            ),
        },
        Action::Rerecord => {
            let (gone, path) = s.rerecord()?;
            format!(
                "re-recording into {} (discarded {})",
                path.display(),
                gone.unwrap_or_else(|| "nothing".into())
            )
        }
        Action::Quit | Action::Ignore => String::new(),
    })
}
