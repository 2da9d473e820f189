//! Teleoperation: a person's velocity input (keys, a gamepad, a drag in a 3D view) turned into
//! Cartesian targets for one arm, held behind a deadman.
//!
//! Why targets and not velocities: every arm we drive (the sim's Cartesian controller, a
//! Cartesian impedance controller) takes a target pose. The target is integrated from the
//! input at the control rate and kept on a short leash around the measured pose, so an arm
//! that is blocked or clamped does not build up a target far away that it would jump to.

use std::time::{Duration, Instant};

use dynamac_core::Pose;
use dynamac_sim::agent::{ArmCommand, Command, GRIPPER_OPEN, Observation};
use nalgebra::{UnitQuaternion, Vector3};

/// Which axes the input is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CommandFrame {
    /// World axes (x forward, y left, z up).
    #[default]
    World,
    /// The tool's own axes (z along the fingers).
    Tool,
}

impl CommandFrame {
    /// Name for people.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::World => "world",
            Self::Tool => "tool",
        }
    }
}

/// One sample of a person's input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TeleopInput {
    /// The deadman (enable) is held; nothing moves without it.
    pub deadman: bool,
    /// Linear velocity as a fraction of the top speed per axis, each in `[-1, 1]`.
    pub linear: Vector3<f64>,
    /// Angular velocity as a fraction of the top angular speed per axis, each in `[-1, 1]`.
    pub angular: Vector3<f64>,
    /// Open (`Some(true)`) or close (`Some(false)`) the gripper.
    pub gripper_open: Option<bool>,
}

/// Limits and settings of teleoperation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeleopConfig {
    /// Top linear speed at full input and scale 1, m/s.
    pub max_speed: f64,
    /// Top angular speed at full input and scale 1, rad/s.
    pub max_ang_speed: f64,
    /// Input older than this counts as released (a stalled front end must not keep an arm
    /// moving); MoveIt Servo's `incoming_command_timeout` is the same idea.
    pub input_timeout: Duration,
    /// Furthest the target may lead the measured pose, metres.
    pub leash_m: f64,
}

impl Default for TeleopConfig {
    fn default() -> Self {
        Self {
            max_speed: 0.25,
            max_ang_speed: 0.5,
            input_timeout: Duration::from_millis(100),
            leash_m: 0.05,
        }
    }
}

/// Teleoperation of one arm.
#[derive(Debug, Clone)]
pub struct Teleop {
    /// The arm driven.
    pub arm: String,
    /// Axes of the input.
    pub frame: CommandFrame,
    /// Speed scaling in `(0, 1]`.
    pub speed_scale: f64,
    /// Limits.
    pub config: TeleopConfig,
    target: Option<Pose>,
    gripper: f64,
    input: TeleopInput,
    input_at: Option<Instant>,
}

impl Teleop {
    /// Teleoperation of `arm`, world axes, half speed, gripper open.
    pub fn new(arm: &str) -> Self {
        Self {
            arm: arm.into(),
            frame: CommandFrame::World,
            speed_scale: 0.5,
            config: TeleopConfig::default(),
            target: None,
            gripper: GRIPPER_OPEN,
            input: TeleopInput::default(),
            input_at: None,
        }
    }

    /// Sets the latest input, stamped now.
    pub fn set_input(&mut self, input: TeleopInput, now: Instant) {
        if let Some(open) = input.gripper_open {
            self.gripper = if open { GRIPPER_OPEN } else { 0.0 };
        }
        self.input = input;
        self.input_at = Some(now);
    }

    /// Whether the arm may move now: the deadman is held and the input is fresh.
    pub fn enabled(&self, now: Instant) -> bool {
        self.input.deadman
            && self
                .input_at
                .is_some_and(|at| now.saturating_duration_since(at) <= self.config.input_timeout)
    }

    /// The command for the next control period of `dt` seconds. Without the deadman (or with
    /// stale input) the target is the measured pose: the arm stops where it is.
    pub fn command(&mut self, obs: &Observation, dt: f64, now: Instant) -> Command {
        let mut out = Command::new();
        let Some(ee) = obs.ee.get(&self.arm).copied() else {
            return out;
        };
        let target = if self.enabled(now) {
            let base = self.target.unwrap_or(ee);
            let scale = self.speed_scale.clamp(0.0, 1.0);
            let clamp = |v: Vector3<f64>| v.map(|x| x.clamp(-1.0, 1.0));
            let v = clamp(self.input.linear) * self.config.max_speed * scale;
            let w = clamp(self.input.angular) * self.config.max_ang_speed * scale;
            let (dv, dw) = match self.frame {
                CommandFrame::World => (v, w),
                CommandFrame::Tool => (base.rotation * v, base.rotation * w),
            };
            let mut next = base;
            next.translation.vector += dv * dt;
            next.rotation = UnitQuaternion::from_scaled_axis(dw * dt) * base.rotation;
            let lead = next.translation.vector - ee.translation.vector;
            next.translation.vector =
                ee.translation.vector + lead.cap_magnitude(self.config.leash_m);
            next
        } else {
            ee
        };
        self.target = Some(target);
        out.insert(
            self.arm.clone(),
            ArmCommand {
                target,
                gripper: self.gripper,
            },
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(p: Vector3<f64>) -> Observation {
        let mut o = Observation {
            t: 0.0,
            ee: Default::default(),
            gripper: Default::default(),
            frames: Default::default(),
        };
        o.ee.insert(
            "left".into(),
            Pose::from_parts(p.into(), UnitQuaternion::identity()),
        );
        o
    }

    #[test]
    fn nothing_moves_without_the_deadman() {
        let mut t = Teleop::new("left");
        let now = Instant::now();
        t.set_input(
            TeleopInput {
                deadman: false,
                linear: Vector3::x(),
                ..Default::default()
            },
            now,
        );
        let c = t.command(&obs(Vector3::new(0.3, 0.0, 0.2)), 0.05, now);
        assert_eq!(
            c["left"].target.translation.vector,
            Vector3::new(0.3, 0.0, 0.2)
        );
    }

    #[test]
    fn held_input_moves_at_the_scaled_speed_and_stale_input_stops() {
        let mut t = Teleop::new("left");
        t.speed_scale = 1.0;
        let now = Instant::now();
        t.set_input(
            TeleopInput {
                deadman: true,
                linear: Vector3::new(2.0, 0.0, 0.0), // clamped to full speed
                ..Default::default()
            },
            now,
        );
        let p = Vector3::new(0.3, 0.0, 0.2);
        let c = t.command(&obs(p), 0.05, now);
        let dx = c["left"].target.translation.vector.x - p.x;
        assert!((dx - 0.25 * 0.05).abs() < 1e-12, "{dx}");
        let later = now + Duration::from_millis(150);
        let c = t.command(&obs(p), 0.05, later);
        assert_eq!(c["left"].target.translation.vector, p, "stale input holds");
    }

    #[test]
    fn tool_frame_turns_the_input_with_the_tool() {
        let mut t = Teleop::new("left");
        t.frame = CommandFrame::Tool;
        t.speed_scale = 1.0;
        let now = Instant::now();
        let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let mut o = obs(Vector3::zeros());
        o.ee.insert(
            "left".into(),
            Pose::from_parts(Vector3::zeros().into(), rot),
        );
        t.set_input(
            TeleopInput {
                deadman: true,
                linear: Vector3::x(),
                ..Default::default()
            },
            now,
        );
        let c = t.command(&o, 0.1, now);
        let v = c["left"].target.translation.vector;
        assert!(v.x.abs() < 1e-12 && (v.y - 0.025).abs() < 1e-12, "{v}");
    }
}
