//! `dynamac-safety`: the one safety layer between whatever proposes arm motion (a learned
//! policy, a teleoperator) and the robot.
//!
//! The ROS 2 `dynamac deploy` node, `dynamac teleop` and the studio's teleoperation all send
//! their proposals through a [`SafetyLayer`] and command only what it returns. The crate has
//! no ROS dependency and reads no clock (the caller passes monotonic seconds), so the same
//! code runs on the robot, in the simulator and in deterministic tests.
//!
//! What it enforces, always (there is no "off" switch, only limits to configure):
//!
//! * **Nothing moves until started.** The [`Gate`] starts idle; an operator must `start`.
//! * **A stop is latched.** After `stop`, or an implausible input jump, nothing moves until a
//!   human `restart`s *and* `start`s again.
//! * **Stale inputs hold.** The [`Watchdog`] requires every expected input (tracked frames,
//!   end-effector poses, teleop commands) to be fresher than a timeout; a stale or non-finite
//!   input freezes the setpoints in the same period and clears by itself when fresh again.
//! * **Speed and acceleration are limited.** A [`RateLimiter`] per arm moves the setpoint
//!   toward the proposal within [`Limits`] (by default a fraction of the Franka FR3's own) and
//!   lands exactly on a static target.
//! * **A workspace box.** Each arm's target is clamped into its [`Workspace`].
//!
//! The modules each do one of these: [`limits`], [`workspace`], [`watchdog`], [`gate`], and
//! [`layer`] puts them together; [`error`] holds the configuration errors.
#![warn(missing_docs)]

pub mod error;
pub mod gate;
pub mod layer;
pub mod limits;
pub mod watchdog;
pub mod workspace;

pub use error::SafetyError;
pub use gate::{Gate, GateCommand, GateRefusal, GateState, ParseGateCommandError};
pub use layer::{ArmOutput, GraspConfig, Output, Proposed, SafetyConfig, SafetyLayer, Status};
pub use limits::{
    FR3_MAX_ACCEL, FR3_MAX_ANG_ACCEL, FR3_MAX_ANG_SPEED, FR3_MAX_SPEED, Limits, RateLimiter,
    Velocity,
};
pub use watchdog::{Fault, Jump, Watchdog, WatchdogConfig};
pub use workspace::Workspace;
