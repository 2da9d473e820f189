//! The studio's screens, one module each, behind one trait as egui's demo app has its demos:
//! each screen owns its state and its jobs, and sees the others only through the
//! [`StudioContext`] (the open dataset, the status log, the training settings, the model
//! trained, the sim robot). The window loops over them (`Studio::screens_mut`): every
//! screen's [`Screen::logic`] each frame, the shown one's [`Screen::ui`].

use crate::context::StudioContext;

pub mod datasets;
pub mod evaluate;
#[cfg(feature = "lerobot")]
pub mod lerobot;
pub mod record;
#[cfg(feature = "ros2")]
pub mod record_ros;
pub mod review;
pub mod teleop;
#[cfg(feature = "ros2")]
pub mod teleop_ros;
pub mod train;

/// A screen of the studio.
pub trait Screen {
    /// Draws the screen (the window's central panel) and acts on its input.
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut StudioContext);

    /// Runs every frame, shown or not, before any screen is drawn: polls the screen's jobs
    /// and starts the ones it waits for.
    fn logic(&mut self, _ctx: &mut StudioContext) {}

    /// Whether its background work runs; tests step the window until no screen is busy.
    fn busy(&self) -> bool {
        false
    }

    /// Whether it shows live data (a robot's streams): the window redraws at ~30 fps.
    fn live(&self) -> bool {
        false
    }

    /// A dataset was opened: `same` when the one that was open was read again (its files
    /// changed), else another, and what belonged to the old one goes.
    fn opened(&mut self, _same: bool) {}

    /// The window closes: ends what runs in the background (a recording is saved first).
    fn shut_down(&mut self, _ctx: &mut StudioContext) {}
}
