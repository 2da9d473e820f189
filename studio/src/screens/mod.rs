//! The studio's screens, one module each; each adds an `impl Studio` block with its `*_ui`.

pub mod datasets;
pub mod evaluate;
pub mod record;
#[cfg(feature = "ros2")]
pub mod record_ros;
pub mod review;
pub mod teleop;
#[cfg(feature = "ros2")]
pub mod teleop_ros;
pub mod train;
