//! Gamepad input for the Teleoperate screen: the pad's mapping and reader live in
//! `dynamac-workflows` (its feature `gamepad`), shared with `dynamac teleop`.

pub use dynamac_workflows::gamepad::*;
