//! The safety layer: gate, watchdog, workspace and rate limits applied to every command.
//!
//! Every path that moves an arm (the ROS 2 deploy node, `dynamac teleop`, the studio's
//! teleoperation) calls [`SafetyLayer::command`] once per control period with what it
//! *proposes*, and sends only what comes back. Keeping the decision in one function means the
//! three front ends cannot disagree about what is safe.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};
use tracing::{debug, error, info, warn};

use dynamac_core::Pose;

use crate::error::SafetyError;
use crate::gate::{Gate, GateState};
use crate::limits::{Limits, RateLimiter, Velocity, pose_is_finite};
use crate::watchdog::{Fault, Watchdog, WatchdogConfig};
use crate::workspace::Workspace;

/// Everything the lab configures about safety; read from a TOML file.
///
/// ```toml
/// gripper_min = 0.0
/// gripper_max = 0.08
///
/// [limits]
/// max_speed = 0.25
///
/// [watchdog]
/// timeout_s = 0.1
///
/// [workspaces.left]
/// min = [0.2, -0.6, 0.02]
/// max = [0.8, 0.1, 0.7]
/// ```
///
/// Every field has a default, and unknown fields are refused (a misspelt limit must not be
/// silently ignored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// Smallest gripper opening that may be commanded, metres. Default 0.
    pub gripper_min: f64,
    /// Largest gripper opening that may be commanded, metres. Default 0.08 (Franka Hand).
    pub gripper_max: f64,
    /// Speed and acceleration limits of every arm's setpoint.
    pub limits: Limits,
    /// Input watchdog thresholds.
    pub watchdog: WatchdogConfig,
    /// Workspace box per arm name; arms not listed get [`Workspace::default`].
    pub workspaces: BTreeMap<String, Workspace>,
    /// How a closing gripper command grasps with `--gripper actions` (franka_gripper's
    /// `Grasp` goal).
    pub grasp: GraspConfig,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            gripper_min: 0.0,
            gripper_max: 0.08,
            limits: Limits::default(),
            watchdog: WatchdogConfig::default(),
            workspaces: BTreeMap::new(),
            grasp: GraspConfig::default(),
        }
    }
}

/// The `Grasp` goal a closing gripper command becomes with `--gripper actions`
/// (`[grasp]` in the safety file). franka_gripper's grasp succeeds when the fingers stop
/// with the opening in `[width - epsilon_inner, width + epsilon_outer]`; a grasp on nothing
/// closes fully and fails, which the status shows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraspConfig {
    /// Expected width of the grasped object, m. Default 0.0 with the tolerances below: any
    /// object up to the hand's 8 cm succeeds, an empty grasp (0 m) too, since a task's
    /// objects are not known here; set the object's width for a check that means something
    /// (the twin's 6 cm cube: `assets/safety/twin.toml`).
    pub width: f64,
    /// Tolerance below `width`, m. Default 0.005.
    pub epsilon_inner: f64,
    /// Tolerance above `width`, m. Default 0.08 (the hand's full opening).
    pub epsilon_outer: f64,
    /// Finger speed of grasps and moves, m/s. Default 0.1 (franka_gripper's
    /// `default_speed`).
    pub speed: f64,
    /// Grasping force, N. Default 50 (franka_ros2's gripper example; the Franka Hand holds
    /// 70 N continuously).
    pub force: f64,
}

impl Default for GraspConfig {
    fn default() -> Self {
        Self {
            width: 0.0,
            epsilon_inner: 0.005,
            epsilon_outer: 0.08,
            speed: 0.1,
            force: 50.0,
        }
    }
}

impl GraspConfig {
    /// Checks every value against the Franka Hand: width within its 8 cm, tolerances
    /// non-negative, speed in (0, 0.2] m/s, force in (0, 140] N (its peak).
    pub fn validate(&self) -> Result<(), SafetyError> {
        let check = |field: &'static str, v: f64, ok: bool, want: &str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(SafetyError::invalid(
                    field,
                    format!("must be {want}, got {v}"),
                ))
            }
        };
        check(
            "grasp.width",
            self.width,
            (0.0..=0.08).contains(&self.width),
            "in [0, 0.08] m",
        )?;
        check(
            "grasp.epsilon_inner",
            self.epsilon_inner,
            self.epsilon_inner >= 0.0,
            ">= 0",
        )?;
        check(
            "grasp.epsilon_outer",
            self.epsilon_outer,
            self.epsilon_outer >= 0.0,
            ">= 0",
        )?;
        check(
            "grasp.speed",
            self.speed,
            self.speed > 0.0 && self.speed <= 0.2,
            "in (0, 0.2] m/s",
        )?;
        check(
            "grasp.force",
            self.force,
            self.force > 0.0 && self.force <= 140.0,
            "in (0, 140] N",
        )
    }
}

impl SafetyConfig {
    /// Checks every value (see [`Limits::validate`], [`WatchdogConfig::validate`],
    /// [`Workspace::validate`]) and that `0 ≤ gripper_min ≤ gripper_max`, both finite.
    pub fn validate(&self) -> Result<(), SafetyError> {
        self.limits.validate()?;
        self.watchdog.validate()?;
        self.grasp.validate()?;
        for (arm, ws) in &self.workspaces {
            ws.validate_as(&format!("workspaces.{arm}"))?;
        }
        if !(self.gripper_min.is_finite() && self.gripper_min >= 0.0) {
            return Err(SafetyError::invalid(
                "gripper_min",
                format!("must be finite and >= 0, got {}", self.gripper_min),
            ));
        }
        if !(self.gripper_max.is_finite() && self.gripper_max >= self.gripper_min) {
            return Err(SafetyError::invalid(
                "gripper_max",
                format!(
                    "must be finite and >= gripper_min = {}, got {}",
                    self.gripper_min, self.gripper_max
                ),
            ));
        }
        Ok(())
    }

    /// Reads and validates a TOML safety file; the error names the file and the problem.
    pub fn load(path: &Path) -> Result<Self, SafetyError> {
        let problem = |problem: String| SafetyError::Config {
            path: path.to_path_buf(),
            problem,
        };
        let text = std::fs::read_to_string(path).map_err(|e| problem(e.to_string()))?;
        let config: Self = toml::from_str(&text).map_err(|e| problem(e.to_string()))?;
        config.validate().map_err(|e| problem(e.to_string()))?;
        Ok(config)
    }

    /// The configuration as TOML (e.g. to write out the defaults for a lab to edit).
    pub fn to_toml(&self) -> Result<String, SafetyError> {
        toml::to_string(self).map_err(|e| SafetyError::invalid("config", e.to_string()))
    }

    /// The workspace of `arm`: its configured box or the default one.
    pub fn workspace(&self, arm: &str) -> Workspace {
        self.workspaces.get(arm).copied().unwrap_or_default()
    }
}

/// What a policy or teleoperator proposes for one arm this period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposed {
    /// Target end-effector pose, world frame.
    pub target: Pose,
    /// Target gripper opening, metres.
    pub gripper: f64,
    /// How the target moves (a policy's interpolated reference); zero for a target that
    /// stands still, as a teleoperator's does between periods.
    pub velocity: Velocity,
}

impl Proposed {
    /// A target that stands still.
    pub fn at(target: Pose, gripper: f64) -> Self {
        Self {
            target,
            gripper,
            velocity: Velocity::default(),
        }
    }
}

/// What may be sent to one arm this period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmOutput {
    /// The rate-limited setpoint.
    pub setpoint: Pose,
    /// The gripper opening, clamped to `[gripper_min, gripper_max]`.
    pub gripper: f64,
    /// The proposed target was outside the workspace and clamped into it this period.
    pub clamped: bool,
    /// Linear speed of the setpoint, m/s.
    pub speed: f64,
    /// Angular speed of the setpoint, rad/s.
    pub ang_speed: f64,
}

/// Why the arms are (not) moving.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Status {
    /// Not started: nothing moves until an operator starts.
    Idle,
    /// Moving toward the proposals within the limits.
    Running,
    /// Paused by the operator.
    Paused,
    /// Started, but an input is stale or non-finite; clears by itself once it is fresh.
    Holding {
        /// The watchdog's fault, one line.
        reason: String,
    },
    /// Stopped and latched until an operator restarts (and starts again).
    Stopped {
        /// Why.
        reason: String,
    },
}

impl Status {
    /// Whether the arms may move (only when [`Status::Running`]).
    pub fn moving_allowed(&self) -> bool {
        matches!(self, Status::Running)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Idle => f.write_str("idle: not started"),
            Status::Running => f.write_str("running"),
            Status::Paused => f.write_str("paused"),
            Status::Holding { reason } => write!(f, "holding: {reason}"),
            Status::Stopped { reason } => write!(f, "stopped: {reason} (restart to clear)"),
        }
    }
}

/// The result of one [`SafetyLayer::command`].
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// One entry per arm whose setpoint is initialised; send exactly these.
    pub arms: BTreeMap<String, ArmOutput>,
    /// Why the arms are (not) moving.
    pub status: Status,
    /// Number of arms whose proposal had a non-finite target or gripper this period (those
    /// arms held). Counted whether or not motion is allowed, so a policy that emits NaN shows
    /// while paused too.
    pub rejected: usize,
    /// The watchdog's first fault this period, if any, also when the gate is not running (so
    /// a display can say what is missing before the operator starts).
    pub fault: Option<Fault>,
}

/// The safety layer of a set of arms; see the [crate documentation](crate).
#[derive(Debug, Clone)]
pub struct SafetyLayer {
    config: SafetyConfig,
    arms: Vec<String>,
    limiters: BTreeMap<String, RateLimiter>,
    /// Last commanded gripper opening per arm (initially `gripper_max`: open).
    grippers: BTreeMap<String, f64>,
    watchdog: Watchdog,
    gate: Gate,
    jumps_followed: usize,
    /// What was last logged: the state and, when holding, the input at fault (its age
    /// changes every period and is not news).
    last_logged: Option<(std::mem::Discriminant<Status>, Option<String>)>,
    last_rejected: usize,
}

impl SafetyLayer {
    /// A layer for `arms`, validating `config`. Every workspace in the config must name one
    /// of `arms` (a misspelt arm would otherwise silently get the default box). The gate
    /// starts [`Idle`](GateState::Idle).
    pub fn new(config: SafetyConfig, arms: &[String]) -> Result<Self, SafetyError> {
        config.validate()?;
        let mut unique: Vec<String> = Vec::with_capacity(arms.len());
        for arm in arms {
            if unique.contains(arm) {
                return Err(SafetyError::invalid(
                    "arms",
                    format!("arm {arm:?} is listed twice"),
                ));
            }
            unique.push(arm.clone());
        }
        for name in config.workspaces.keys() {
            if !unique.contains(name) {
                return Err(SafetyError::invalid(
                    format!("workspaces.{name}"),
                    format!("no such arm (arms: {})", unique.join(", ")),
                ));
            }
        }
        let watchdog = Watchdog::new(config.watchdog);
        Ok(Self {
            config,
            arms: unique,
            limiters: BTreeMap::new(),
            grippers: BTreeMap::new(),
            watchdog,
            gate: Gate::new(),
            jumps_followed: 0,
            last_logged: None,
            last_rejected: 0,
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &SafetyConfig {
        &self.config
    }

    /// The arms, in the order given to [`new`](Self::new).
    pub fn arms(&self) -> &[String] {
        &self.arms
    }

    /// The watchdog (for [`Watchdog::expect`]; feed poses through
    /// [`feed_pose`](Self::feed_pose) so jumps reach the gate).
    pub fn watchdog(&self) -> &Watchdog {
        &self.watchdog
    }

    /// The watchdog, mutably.
    pub fn watchdog_mut(&mut self) -> &mut Watchdog {
        &mut self.watchdog
    }

    /// The gate.
    pub fn gate(&self) -> &Gate {
        &self.gate
    }

    /// The gate, mutably (operator commands).
    pub fn gate_mut(&mut self) -> &mut Gate {
        &mut self.gate
    }

    /// How many jumps were followed (counted instead of stopping) with `follow_jumps`.
    pub fn jumps_followed(&self) -> usize {
        self.jumps_followed
    }

    /// The current setpoint of `arm`, if initialised.
    pub fn setpoint(&self, arm: &str) -> Option<Pose> {
        self.limiters.get(arm).map(RateLimiter::setpoint)
    }

    /// Feeds a pose sample to the watchdog. A jump latches a stop through the gate, or with
    /// `follow_jumps` is only counted ([`jumps_followed`](Self::jumps_followed)).
    pub fn feed_pose(&mut self, input: &str, pose: &Pose, now: f64) {
        let Some(jump) = self.watchdog.feed_pose(input, pose, now) else {
            return;
        };
        if self.config.watchdog.follow_jumps {
            self.jumps_followed += 1;
            info!(%jump, followed = self.jumps_followed, "input jump followed");
        } else {
            error!(%jump, "input jump: stopping");
            self.gate.latch_stop(jump.to_string());
        }
    }

    /// Feeds a receipt of a non-pose input (teleop commands) to the watchdog.
    pub fn feed(&mut self, input: &str, now: f64) {
        self.watchdog.feed(input, now);
    }

    /// One control period: what may be sent to each arm.
    ///
    /// * An arm's setpoint is initialised from its (finite) `measured` pose the first time
    ///   one is available; until then the arm is absent from [`Output::arms`].
    /// * If the gate is running and the watchdog reports no fault, each arm's setpoint steps
    ///   by `dt` toward its workspace-clamped proposal and its gripper takes the clamped
    ///   proposed opening. An arm without a proposal, or with a non-finite one, holds.
    /// * Otherwise every setpoint holds where it is (zero velocity) in this very period, and
    ///   the grippers keep their last commanded opening (initially `gripper_max`: open);
    ///   [`Output::status`] says why.
    pub fn command(
        &mut self,
        now: f64,
        dt: f64,
        measured: &BTreeMap<String, Pose>,
        proposed: &BTreeMap<String, Proposed>,
    ) -> Output {
        for arm in &self.arms {
            if self.limiters.contains_key(arm) {
                continue;
            }
            match measured.get(arm) {
                Some(m) if pose_is_finite(m) => {
                    info!(
                        arm = arm.as_str(),
                        "setpoint initialised at the measured pose"
                    );
                    self.limiters.insert(arm.clone(), RateLimiter::new(*m));
                }
                Some(_) => debug!(
                    arm = arm.as_str(),
                    "non-finite measured pose: not initialised"
                ),
                None => {}
            }
        }
        for name in proposed.keys() {
            if !self.arms.contains(name) {
                debug!(arm = name.as_str(), "proposal for an unknown arm ignored");
            }
        }

        let fault = self.watchdog.check(now);
        let status = match (self.gate.state(), &fault) {
            (GateState::Running, None) => Status::Running,
            (GateState::Running, Some(f)) => Status::Holding {
                reason: f.to_string(),
            },
            (GateState::Idle, _) => Status::Idle,
            (GateState::Paused, _) => Status::Paused,
            (GateState::Stopped { reason }, _) => Status::Stopped {
                reason: reason.clone(),
            },
        };
        let moving = status.moving_allowed();

        let (gmin, gmax) = (self.config.gripper_min, self.config.gripper_max);
        let mut rejected = 0;
        let mut arms = BTreeMap::new();
        for (arm, limiter) in &mut self.limiters {
            let gripper = self.grippers.entry(arm.clone()).or_insert(gmax);
            let proposal = proposed.get(arm);
            let valid = proposal.filter(|p| pose_is_finite(&p.target) && p.gripper.is_finite());
            if proposal.is_some() && valid.is_none() {
                rejected += 1;
            }
            let mut clamped = false;
            match valid {
                Some(p) if moving => {
                    let (target, was_clamped) = self
                        .config
                        .workspaces
                        .get(arm)
                        .copied()
                        .unwrap_or_default()
                        .clamp(&p.target);
                    clamped = was_clamped;
                    // A target held on the workspace's wall does not move with the
                    // reference that left it.
                    let velocity = if was_clamped {
                        Velocity::default()
                    } else {
                        p.velocity
                    };
                    limiter.follow(&target, &velocity, dt, &self.config.limits);
                    *gripper = p.gripper.clamp(gmin, gmax);
                }
                _ => limiter.hold(),
            }
            let (speed, ang_speed) = limiter.velocity();
            arms.insert(
                arm.clone(),
                ArmOutput {
                    setpoint: limiter.setpoint(),
                    gripper: *gripper,
                    clamped,
                    speed,
                    ang_speed,
                },
            );
        }

        if rejected > 0 && self.last_rejected == 0 {
            warn!(rejected, "non-finite proposal: holding those arms");
        }
        self.last_rejected = rejected;
        let key = (
            std::mem::discriminant(&status),
            fault.as_ref().map(|f| match f {
                Fault::Stale { input, .. } | Fault::NonFinite { input } => input.clone(),
                Fault::Jump(j) => j.input.clone(),
            }),
        );
        if self.last_logged.as_ref() != Some(&key) {
            // Info, not a warning: every front end shows the state itself (a status line, the
            // studio), and a warning would write over a terminal's status block.
            info!(%status, "safety");
            self.last_logged = Some(key);
        }
        Output {
            arms,
            status,
            rejected,
            fault,
        }
    }

    /// Forgets each gripper's last commanded opening, at a new scene: until a proposal says
    /// otherwise the grippers are commanded open (`gripper_max`), as at start-up. A scene
    /// starts with open hands (the simulators reset them so); the old scene's closed command,
    /// held while the policy waits for the new scene's inputs, would close the new scene's
    /// hand, and an episode would run otherwise inside a run than served alone.
    pub fn forget_grippers(&mut self) {
        self.grippers.clear();
    }

    /// Re-initialises the setpoints at the `measured` poses (zero velocity) and rebaselines
    /// the watchdog, at an episode or scene reset: the arms must not sweep back to an old
    /// setpoint, and objects that were moved on purpose are not jumps. An arm without a
    /// finite measured pose is uninitialised (re-initialised at its next measured pose).
    /// Grippers keep their last commanded opening ([`SafetyLayer::forget_grippers`] clears
    /// them at a new scene).
    pub fn reset_setpoints(&mut self, measured: &BTreeMap<String, Pose>) {
        for arm in &self.arms {
            match measured.get(arm) {
                Some(m) if pose_is_finite(m) => {
                    self.limiters.insert(arm.clone(), RateLimiter::new(*m));
                }
                _ => {
                    self.limiters.remove(arm);
                }
            }
        }
        self.watchdog.rebaseline();
        info!("setpoints reset to the measured poses");
    }
}
