//! The studio's screens, one module each; each adds an `impl Studio` block with its `*_ui`.

pub mod datasets;
pub mod evaluate;
pub mod record;
pub mod review;
pub mod teleop;
pub mod train;
