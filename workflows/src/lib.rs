//! `dynamac-workflows`: what DynaMAC Studio does, as library calls.
//!
//! Every front end — the `dynamac` CLI, the desktop studio, the deploy node, a user's script —
//! calls these functions and shows their typed results; none of them prints. Long calls take a
//! [`Control`](dynamac_core::Control) so a front end can show progress and cancel.
//!
//! * [`dataset`] — opening a dataset with its human overrides, creating one, where models and
//!   reports go;
//! * [`sim_data`] — simulated demonstrations written as a dataset, with the task's
//!   declarations;
//! * [`training`] — training a dataset (config file, method) and saving the results;
//! * [`describe`] — what a model file holds, for people;
//! * [`review`] — what training decided, as a table and figures, scored against the ground
//!   truth where the episodes carry one;
//! * [`evaluate`] — a model on DynaBench, one condition at a time;
//! * [`bench`] — the benchmark grid (a plain [`bench::BenchSpec`]) and its tables;
//! * [`import`] — rosbag2 bags from elsewhere as dataset episodes;
//! * `lerobot` (feature `lerobot`) — a dataset exported as a LeRobot v3.0 dataset;
//! * [`agent`] — a trained policy as a DynaBench agent;
//! * [`check`] — a new episode checked against its dataset (gripper events, skills, frames,
//!   length), while the operator is still at the robot;
//! * [`teleop`] — a person's velocity input as an arm's targets, behind a deadman;
//! * [`sim_session`] — recording from the built-in sim robot on its own thread, driven by
//!   the expert or by teleoperation;
//! * [`deploy`] — a trained model on a robot behind the safety layer (`dynamac-safety`):
//!   one control period without ROS, and (feature `ros2`) the fixed-rate node;
//! * `record`, `sim_robot`, `teleop_node` (feature `ros2`) — a live recording session; the
//!   simulated robot on ROS 2, playing demonstrations or following commands in closed loop;
//!   teleoperation of arms over ROS 2 through the safety layer, recording as it goes.
//!
//! ```no_run
//! # fn main() -> Result<(), dynamac_workflows::Error> {
//! use dynamac_core::Control;
//! use dynamac_workflows::{dataset, training};
//!
//! let loaded = dataset::open("my-dataset".as_ref())?;
//! let (model, report) = training::train(&loaded, &training::TrainOptions::default(), Control::none())?;
//! print!("{}", report.summary());
//! let path = dataset::model_path(&loaded.dir, &loaded.dataset.task);
//! training::save_model(&model, &path)?;
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod agent;
pub mod bench;
pub mod check;
pub mod dataset;
pub mod deploy;
pub mod describe;
mod error;
pub mod evaluate;
pub mod gamepad;
#[cfg(feature = "ros2")]
pub mod gripper_actions;
pub mod import;
pub mod keys;
#[cfg(feature = "lerobot")]
pub mod lerobot;
#[cfg(feature = "ros2")]
pub mod record;
pub mod review;
pub mod sim_data;
#[cfg(feature = "ros2")]
pub mod sim_robot;
pub mod sim_session;
pub mod teleop;
#[cfg(feature = "ros2")]
pub mod teleop_input;
#[cfg(feature = "ros2")]
pub mod teleop_node;
#[cfg(feature = "ros2")]
pub mod teleop_script;
pub mod training;

pub use error::{Error, Result};
