//! Teleoperation input devices that live on ROS 2: a 3Dconnexion SpaceMouse through
//! spacenav_node, whose cap publishes `/spacenav/twist` and whose buttons `/spacenav/joy`.
//!
//! The deadman is a button held (the left one by default), as teleop_twist_joy's
//! `require_enable_button`: pushing the cap alone moves nothing. The other button toggles the
//! gripper. spacenav_node normalises the cap to about [-1, 1] per axis (its `full_scale`),
//! which is what [`TeleopInput`] takes as fractions of the top speed.

use std::sync::mpsc::Sender;
use std::time::Duration;

use dynamac_core::Cancel;
use dynamac_recorder::live::{DdsOptions, Payload, TopicSubscriber};
use dynamac_recorder::msg::MsgType;
use nalgebra::Vector3;

use crate::Result;
use crate::teleop::TeleopInput;
use crate::teleop_node::TeleopEvent;

/// spacenav_node's cap topic (`geometry_msgs/msg/Twist`).
pub const SPACENAV_TWIST: &str = "/spacenav/twist";
/// spacenav_node's button topic (`sensor_msgs/msg/Joy`).
pub const SPACENAV_JOY: &str = "/spacenav/joy";

/// Which SpaceMouse buttons do what.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpacenavButtons {
    /// Held: the deadman.
    pub enable: usize,
    /// Pressed: open the gripper if closed, close it if open.
    pub gripper: usize,
}

impl Default for SpacenavButtons {
    fn default() -> Self {
        Self {
            enable: 0,
            gripper: 1,
        }
    }
}

/// Turns spacenav messages into teleop events: one [`TeleopEvent::Input`] per cap message,
/// and one when a button changes.
#[derive(Debug, Clone, Default)]
pub struct Spacenav {
    /// The button map.
    pub buttons: SpacenavButtons,
    enabled: bool,
    gripper_pressed: bool,
    open: bool,
    linear: Vector3<f64>,
    angular: Vector3<f64>,
}

impl Spacenav {
    /// A SpaceMouse with the default buttons; the gripper starts open.
    pub fn new(buttons: SpacenavButtons) -> Self {
        Self {
            buttons,
            open: true,
            ..Default::default()
        }
    }

    /// The event a message means, if any.
    pub fn event(&mut self, payload: &Payload) -> Option<TeleopEvent> {
        let mut gripper_open = None;
        match payload {
            Payload::BareTwist(t) => {
                let c = |v: f64| {
                    if v.is_finite() {
                        v.clamp(-1.0, 1.0)
                    } else {
                        0.0
                    }
                };
                self.linear = Vector3::new(c(t.linear.x), c(t.linear.y), c(t.linear.z));
                self.angular = Vector3::new(c(t.angular.x), c(t.angular.y), c(t.angular.z));
            }
            Payload::Joy(j) => {
                let pressed = |i: usize| j.buttons.get(i).is_some_and(|b| *b != 0);
                let enabled = pressed(self.buttons.enable);
                let g = pressed(self.buttons.gripper);
                let edge = g && !self.gripper_pressed;
                self.gripper_pressed = g;
                if edge {
                    self.open = !self.open;
                    gripper_open = Some(self.open);
                }
                if enabled == self.enabled && !edge {
                    return None;
                }
                self.enabled = enabled;
            }
            _ => return None,
        }
        Some(TeleopEvent::Input(TeleopInput {
            deadman: self.enabled,
            linear: self.linear,
            angular: self.angular,
            gripper_open,
        }))
    }
}

/// Reads the SpaceMouse on its own thread until `stop`, sending events to `tx`.
pub fn spawn_spacenav(
    dds: &DdsOptions,
    buttons: SpacenavButtons,
    tx: Sender<TeleopEvent>,
    stop: Cancel,
) -> Result<std::thread::JoinHandle<()>> {
    let sub = TopicSubscriber::new(
        dds,
        "dynamac_teleop_spacenav",
        &[
            (SPACENAV_TWIST.into(), MsgType::Twist),
            (SPACENAV_JOY.into(), MsgType::Joy),
        ],
    )?;
    Ok(std::thread::spawn(move || {
        let mut dev = Spacenav::new(buttons);
        while !stop.is_cancelled() {
            let mut events = Vec::new();
            sub.drain(&mut |_, m| events.extend(dev.event(&m)));
            for e in events {
                if tx.send(e).is_err() {
                    return;
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dynamac_recorder::msg::{Header, Joy, Twist, Vector3 as V3};

    fn joy(buttons: Vec<i32>) -> Payload {
        Payload::Joy(Joy {
            header: Header::new(0, ""),
            axes: vec![0.0; 6],
            buttons,
        })
    }

    fn twist(x: f64) -> Payload {
        Payload::BareTwist(Twist {
            linear: V3 { x, y: 0.0, z: 0.0 },
            angular: V3::default(),
        })
    }

    #[test]
    fn the_cap_moves_only_with_the_enable_button_and_the_other_button_toggles_the_gripper() {
        let mut d = Spacenav::new(SpacenavButtons::default());
        let Some(TeleopEvent::Input(i)) = d.event(&twist(0.7)) else {
            panic!("no input")
        };
        assert!(!i.deadman);
        assert!(d.event(&joy(vec![1, 0])).is_some());
        let Some(TeleopEvent::Input(i)) = d.event(&twist(2.0)) else {
            panic!("no input")
        };
        assert!(i.deadman);
        assert_eq!(i.linear.x, 1.0, "clamped to the top speed");
        let Some(TeleopEvent::Input(i)) = d.event(&joy(vec![1, 1])) else {
            panic!("no toggle")
        };
        assert_eq!(i.gripper_open, Some(false));
        assert!(
            d.event(&joy(vec![1, 1])).is_none(),
            "held, not pressed again"
        );
        let Some(TeleopEvent::Input(i)) = d.event(&joy(vec![0, 0])) else {
            panic!("no release")
        };
        assert!(!i.deadman);
    }
}
