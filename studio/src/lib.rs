//! `dynamac-studio`: DynaMAC Studio's desktop window (eframe + egui, egui_plot).
//!
//! The studio shows what the libraries compute and calls them; it holds no algorithm of its
//! own. Datasets, recording from the built-in sim robot, the review of what training decided
//! (the paper's Fig. 3 and Fig. 5, live, with corrections written to `annotations.toml`),
//! training, export and DynaBench evaluation, and teleoperation of the sim robot are each a
//! screen over `dynamac-workflows`, behind the [`Screen`] trait, over a shared
//! [`StudioContext`].
//!
//! `core`, `trainer` and the policy runtime never depend on this crate or on egui.
#![warn(missing_docs)]

pub mod app;
pub mod context;
pub mod decimate;
pub mod gamepad;
pub mod jobs;
pub mod labels;
pub mod palette;
pub mod recent;
pub mod recording;
pub mod screens;
pub mod view3d;

pub use app::{Studio, StudioOptions, Tab};
pub use context::StudioContext;
pub use screens::Screen;

/// Every key of the studio, for the help screen and tooltips.
pub const HELP_KEYS: &[(&str, &str)] = &[
    ("F1", "this help"),
    (
        "F2 … F7",
        "Datasets, Record, Review, Train, Export & evaluate, Teleoperate",
    ),
    ("Ctrl+T", "train the open dataset"),
    ("Space", "Record / Teleoperate: start an episode"),
    ("→", "Record / Teleoperate: stop and save the episode"),
    (
        "←",
        "Record / Teleoperate: discard the episode and start again",
    ),
    ("Esc", "cancel the running job (training, evaluation)"),
    (
        "Shift (hold)",
        "Teleoperate: deadman; nothing moves unless it is held",
    ),
    ("W / S, A / D, R / F", "Teleoperate: move along x, y, z"),
    ("J / L, I / K, Q / E", "Teleoperate: turn about x, y, z"),
    ("O / C", "Teleoperate: open / close the gripper"),
    ("+ / −", "Teleoperate: speed up / down"),
    ("T", "Teleoperate: command frame world ↔ tool"),
    (
        "drag / scroll",
        "3D view: orbit / zoom (Shift-drag moves the teleop target)",
    ),
];

/// Opens the studio window and runs it until it is closed.
pub fn run(options: StudioOptions) -> Result<(), eframe::Error> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("DynaMAC Studio")
            .with_inner_size([1400.0, 900.0])
            .with_min_inner_size([900.0, 600.0]),
        // glow (OpenGL 3 / GLES) runs on every lab machine and on Mesa's software GL; when the
        // workspace is built with kittest, eframe also has wgpu, and would pick it.
        renderer: eframe::Renderer::Glow,
        ..Default::default()
    };
    eframe::run_native(
        "DynaMAC Studio",
        native,
        Box::new(move |cc| Ok(Box::new(Studio::new(&cc.egui_ctx, options)))),
    )
}
