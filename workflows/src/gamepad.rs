//! Gamepad input for teleoperation (feature `gamepad`, through gilrs). The left shoulder
//! button is the deadman, as teleop_twist_joy's `require_enable_button`: without it held the
//! sticks do nothing.
//!
//! Axes (a standard-layout pad): left stick forward / left = +x / +y, the triggers z (right
//! up, left down), the right stick pitch and yaw, the d-pad left / right roll; South (A) opens
//! the gripper, East (B) closes it.

use crate::teleop::TeleopInput;
use nalgebra::Vector3;

/// Stick travel that counts as zero (worn sticks rest off centre).
pub const DEADZONE: f32 = 0.12;

/// What a pad reports, in gilrs' conventions (sticks in [-1, 1], up and right positive;
/// triggers in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PadState {
    /// Left stick, right positive.
    pub left_x: f32,
    /// Left stick, up positive.
    pub left_y: f32,
    /// Right stick, right positive.
    pub right_x: f32,
    /// Right stick, up positive.
    pub right_y: f32,
    /// Left analog trigger.
    pub left_trigger: f32,
    /// Right analog trigger.
    pub right_trigger: f32,
    /// Left shoulder button (the deadman).
    pub enable: bool,
    /// D-pad left.
    pub dpad_left: bool,
    /// D-pad right.
    pub dpad_right: bool,
    /// South face button (open).
    pub open: bool,
    /// East face button (close).
    pub close: bool,
}

fn dead(v: f32) -> f64 {
    if v.abs() < DEADZONE {
        0.0
    } else {
        f64::from(v.clamp(-1.0, 1.0))
    }
}

/// The teleoperation input a pad state means.
pub fn input_of(p: &PadState) -> TeleopInput {
    let roll = f64::from(u8::from(p.dpad_right)) - f64::from(u8::from(p.dpad_left));
    TeleopInput {
        deadman: p.enable,
        linear: Vector3::new(
            dead(p.left_y),
            -dead(p.left_x),
            dead(p.right_trigger) - dead(p.left_trigger),
        ),
        angular: Vector3::new(roll, dead(p.right_y), -dead(p.right_x)),
        gripper_open: match (p.open, p.close) {
            (true, false) => Some(true),
            (false, true) => Some(false),
            _ => None,
        },
    }
}

/// The first connected gamepad, read through gilrs.
#[cfg(feature = "gamepad")]
pub struct Pad {
    gilrs: gilrs::Gilrs,
}

#[cfg(feature = "gamepad")]
impl std::fmt::Debug for Pad {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pad").finish_non_exhaustive()
    }
}

#[cfg(feature = "gamepad")]
impl Pad {
    /// Opens the gamepad subsystem (udev on Linux).
    pub fn new() -> Result<Self, String> {
        gilrs::Gilrs::new()
            .map(|gilrs| Self { gilrs })
            .map_err(|e| format!("gamepads unavailable: {e}"))
    }

    /// The first connected pad's name and state, after taking every pending event.
    pub fn state(&mut self) -> Option<(String, PadState)> {
        use gilrs::{Axis, Button};
        while self.gilrs.next_event().is_some() {}
        let (_, pad) = self.gilrs.gamepads().find(|(_, g)| g.is_connected())?;
        let trigger = |b: Button| pad.button_data(b).map_or(0.0, |d| d.value());
        Some((
            pad.name().to_string(),
            PadState {
                left_x: pad.value(Axis::LeftStickX),
                left_y: pad.value(Axis::LeftStickY),
                right_x: pad.value(Axis::RightStickX),
                right_y: pad.value(Axis::RightStickY),
                left_trigger: trigger(Button::LeftTrigger2),
                right_trigger: trigger(Button::RightTrigger2),
                enable: pad.is_pressed(Button::LeftTrigger),
                dpad_left: pad.is_pressed(Button::DPadLeft),
                dpad_right: pad.is_pressed(Button::DPadRight),
                open: pad.is_pressed(Button::South),
                close: pad.is_pressed(Button::East),
            },
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sticks_do_nothing_without_the_enable_button_and_rest_in_the_deadzone() {
        let p = PadState {
            left_y: 0.8,
            ..Default::default()
        };
        let i = input_of(&p);
        assert!(!i.deadman, "not enabled: the teleop holds the arm");
        let rest = input_of(&PadState {
            left_x: 0.05,
            right_y: -0.1,
            enable: true,
            ..Default::default()
        });
        assert_eq!(rest.linear, Vector3::zeros());
        assert_eq!(rest.angular, Vector3::zeros());
    }

    #[test]
    fn axes_map_to_the_world_directions() {
        let i = input_of(&PadState {
            left_y: 1.0,
            left_x: -0.5,
            right_trigger: 0.6,
            right_x: 0.5,
            dpad_left: true,
            enable: true,
            close: true,
            ..Default::default()
        });
        assert!(i.deadman);
        assert_eq!(i.linear, Vector3::new(1.0, 0.5, 0.6000000238418579));
        assert_eq!(i.angular, Vector3::new(-1.0, 0.0, -0.5));
        assert_eq!(i.gripper_open, Some(false));
    }
}
