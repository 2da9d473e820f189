//! One module per CLI verb: flags → a `dynamac-workflows` call → print.

pub mod bench;
pub mod demo;
#[cfg(feature = "ros2")]
pub mod deploy;
pub mod evaluate;
pub mod inspect;
#[cfg(feature = "ros2")]
pub mod keys;
#[cfg(feature = "ros2")]
pub mod live;
pub mod record;
pub mod review;
#[cfg(feature = "gui")]
pub mod studio;
#[cfg(feature = "ros2")]
pub mod teleop;
pub mod train;
