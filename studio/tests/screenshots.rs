//! Screenshots of the Review, Record, Teleoperate and Evaluate screens on a handover dataset,
//! rendered by the real studio on wgpu (Mesa's software rasterizer on CI). Each is checked
//! for being a drawn screen (not blank); with `DYNAMAC_UPDATE_SCREENSHOTS=1` they are written
//! to `docs/screenshots/`, which the README shows.

use std::path::{Path, PathBuf};
use std::time::Duration;

use dynamac_sim::DemoOptions;
use dynamac_studio::{Screen, Studio};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

mod common;

fn harness(dataset: PathBuf, screen: Screen) -> Harness<'static, Studio> {
    common::studio(Some(dataset), screen)
}

fn settle(h: &mut Harness<'_, Studio>) {
    common::settle(h, Duration::from_secs(180));
}

/// Renders, checks that the screen is drawn, and writes it where asked.
fn shoot(h: &mut Harness<'_, Studio>, name: &str) {
    h.remove_cursor();
    h.run_steps(2);
    let img = h.render().expect("render");
    let mut colours = std::collections::HashSet::new();
    for p in img.pixels().step_by(7) {
        colours.insert(p.0);
    }
    assert!(
        colours.len() > 50,
        "{name}: only {} colours: a blank screen?",
        colours.len()
    );
    let dir = if std::env::var_os("DYNAMAC_UPDATE_SCREENSHOTS").is_some() {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/screenshots")
    } else {
        std::env::temp_dir().join("dynamac-screenshots")
    };
    std::fs::create_dir_all(&dir).expect("screenshot folder");
    img.save(dir.join(format!("{name}.png"))).expect("png");
}

#[test]
fn screens_of_a_handover_dataset() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = tmp.path().join("handover");
    let task = dynamac_sim::task("handover").expect("task");
    dynamac_workflows::sim_data::simulate_dataset(
        &ds,
        task.as_ref(),
        5,
        0,
        &DemoOptions::default(),
    )
    .expect("dataset");

    let mut h = harness(ds.clone(), Screen::Datasets);
    settle(&mut h);
    shoot(&mut h, "datasets");
    h.state_mut().screen = Screen::Review;
    h.run_steps(2);
    h.state_mut().review.cursor_t = 3.0;
    h.run_steps(2);
    shoot(&mut h, "review");

    // Train and evaluate (10 episodes per condition keeps the test short).
    h.state_mut().screen = Screen::Train;
    h.run_steps(2);
    h.get_by_label("▶ Train").click();
    settle(&mut h);
    shoot(&mut h, "train");
    h.state_mut().screen = Screen::Evaluate;
    h.state_mut().evaluate.episodes = 10;
    h.run_steps(2);
    h.get_by_label("Save model").click();
    h.run_steps(2);
    h.get_by_label("Evaluate").click();
    settle(&mut h);
    shoot(&mut h, "evaluate");

    // The sim robot mid-episode.
    h.state_mut().screen = Screen::Record;
    h.state_mut().record.speed = 4.0;
    h.run_steps(2);
    h.get_by_label("Connect to the sim robot").click();
    h.run_steps(2);
    h.key_press(egui::Key::Space);
    common::step_until(&mut h, Duration::from_secs(30), |s| {
        s.record
            .session
            .as_ref()
            .is_some_and(|s| s.snapshot().recorded_s >= 4.0)
    });
    shoot(&mut h, "record");

    // Teleoperation: the recording above is saved, then the left arm is driven with the
    // deadman held and a new episode records it.
    h.state_mut().disconnect_sim();
    h.state_mut().screen = Screen::Teleoperate;
    h.run_steps(2);
    h.get_by_label("Connect to the sim robot").click();
    h.run_steps(2);
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    // Shift (the deadman) held down, then W: as a keyboard sends them.
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.key_down(egui::Key::W);
    common::step_for(&mut h, Duration::from_millis(800));
    let snap = common::snapshot(&h);
    assert!(snap.teleop_enabled, "the deadman is held");
    shoot(&mut h, "teleoperate");
    h.key_up(egui::Key::W);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.state_mut().shut_down();
}
