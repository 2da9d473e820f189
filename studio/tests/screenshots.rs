//! Every screen of the studio for each of DynaBench's eight tasks, rendered by the real
//! studio on wgpu (Mesa's software rasterizer on CI), compared against stored snapshots as
//! egui's own tests do (`try_snapshot_options`), and written where a person can look at
//! them.
//!
//! Datasets, Review, Train and Export & evaluate are deterministic (seeded demos, seeded
//! evaluation) and are compared with egui_kittest's per-pixel tolerance; what varies from
//! run to run (the temporary folder's path, wall-clock and fit times) is masked first.
//! Record and Teleoperate show the sim robot running on the wall clock, so their pictures
//! differ every run: they are checked for being drawn and written beside the others, not
//! compared. `UPDATE_SNAPSHOTS=1` rewrites the stored snapshots (`studio/tests/snapshots/`);
//! `DYNAMAC_UPDATE_SCREENSHOTS=1` also writes handover's to `docs/screenshots/`, which the
//! README shows. Every picture also goes to `$TMPDIR/dynamac-screenshots/`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use dynamac_sim::DemoOptions;
use dynamac_studio::{Studio, Tab};
use egui_kittest::kittest::{Queryable, by};
use egui_kittest::{Harness, SnapshotOptions};

mod common;

/// Per-pixel colour tolerance: egui's fallback (0.6) holds across wgpu backends; text
/// antialiasing on Mesa's llvmpipe against the GPU backends needs a little more.
const THRESHOLD: f32 = 1.0;
/// Pixels that may exceed it (a handful of antialiased glyph edges on a 1400 × 900 screen).
const MAX_FAILED_PIXELS: usize = 40;

fn settle(h: &mut Harness<'_, Studio>) {
    common::settle(h, Duration::from_secs(180));
}

/// Where every picture goes for a person to look at.
fn picture_dir() -> PathBuf {
    std::env::temp_dir().join("dynamac-screenshots")
}

/// Renders, checks that the screen is drawn, and writes it for viewing.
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
    let dir = picture_dir();
    std::fs::create_dir_all(&dir).expect("screenshot folder");
    img.save(dir.join(format!("{name}.png"))).expect("png");
    if std::env::var_os("DYNAMAC_UPDATE_SCREENSHOTS").is_some() && name.starts_with("handover-") {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/screenshots");
        std::fs::create_dir_all(&docs).expect("docs/screenshots");
        let short = name.trim_start_matches("handover-");
        img.save(docs.join(format!("{short}.png"))).expect("png");
    }
}

/// Masks what differs between runs (the dataset's temporary path, times), then compares
/// the screen with its stored snapshot; a failure is returned, so every screen of every
/// task is compared before the test fails.
fn compare(h: &mut Harness<'_, Studio>, name: &str, volatile: &[&str]) -> Option<String> {
    shoot(h, name);
    let rects: Vec<egui::Rect> = h
        .query_all(by().predicate(|n| {
            let label = n.label().unwrap_or_default();
            let value = n.value().unwrap_or_default();
            volatile
                .iter()
                .any(|v| label.contains(v) || value.contains(v))
        }))
        .map(|n| n.rect())
        .collect();
    // To the right edge: how wide a time is must not move what follows it either.
    for r in rects {
        h.mask(egui::Rect::from_min_max(
            r.min - egui::vec2(2.0, 2.0),
            egui::pos2(f32::MAX / 4.0, r.max.y + 2.0),
        ));
    }
    let options = SnapshotOptions::new()
        .threshold(THRESHOLD)
        .max_failed_pixels(MAX_FAILED_PIXELS)
        .output_path(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots"));
    h.try_snapshot_options(name, &options)
        .err()
        .map(|e| format!("{name}: {e}"))
}

/// Every screen of `task`'s dataset of 5 demos (in the current folder, so its path reads
/// the same on every machine); returns the snapshots that differ.
fn screens_of(task: &str) -> Vec<String> {
    let ds = PathBuf::from(task);
    let t = dynamac_sim::task(task).expect("task");
    dynamac_workflows::sim_data::simulate_dataset(&ds, t.as_ref(), 5, 0, &DemoOptions::default())
        .expect("dataset");
    let path = ds.display().to_string();
    // Texts that change from run to run: the folder, wall-clock and fit times.
    let volatile = [
        path.as_str(),
        " ms",
        "opened ",
        "trained ",
        "evaluated ",
        "…",
    ];
    let mut failed = Vec::new();
    let mut h = common::studio(Some(ds.clone()), Tab::Datasets);
    settle(&mut h);
    failed.extend(compare(&mut h, &format!("{task}-datasets"), &volatile));
    h.state_mut().tab = Tab::Review;
    h.run_steps(2);
    h.state_mut().review.cursor_t = 3.0;
    h.run_steps(3);
    failed.extend(compare(&mut h, &format!("{task}-review"), &volatile));

    h.state_mut().tab = Tab::Train;
    h.run_steps(2);
    h.get_by_label("▶ Train").click();
    settle(&mut h);
    failed.extend(compare(&mut h, &format!("{task}-train"), &volatile));
    h.state_mut().tab = Tab::Evaluate;
    h.state_mut().evaluate.episodes = 3;
    h.run_steps(2);
    h.get_by_label("Save model").click();
    h.run_steps(2);
    h.get_by_label("Evaluate").click();
    settle(&mut h);
    failed.extend(compare(&mut h, &format!("{task}-evaluate"), &volatile));

    // The sim robot mid-episode.
    h.state_mut().tab = Tab::Record;
    h.state_mut().ctx.recording.speed = 4.0;
    h.run_steps(2);
    h.get_by_label("Connect to the sim robot").click();
    h.run_steps(2);
    h.key_press(egui::Key::Space);
    common::step_until(&mut h, Duration::from_secs(30), |s| {
        s.ctx
            .recording
            .sim
            .as_ref()
            .is_some_and(|s| s.snapshot().recorded_s >= 4.0)
    });
    shoot(&mut h, &format!("{task}-record"));

    // Teleoperation: the recording above is saved, then the first arm is driven with the
    // deadman held and a new episode records it.
    h.state_mut().ctx.disconnect_sim();
    h.state_mut().tab = Tab::Teleoperate;
    h.run_steps(2);
    h.get_by_label("Connect to the sim robot").click();
    h.run_steps(2);
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.key_down(egui::Key::W);
    common::step_for(&mut h, Duration::from_millis(800));
    let snap = common::snapshot(&h);
    assert!(snap.teleop_enabled, "{task}: the deadman is held");
    shoot(&mut h, &format!("{task}-teleoperate"));
    h.key_up(egui::Key::W);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.state_mut().shut_down();
    failed
}

#[test]
fn every_screen_of_every_task_matches_its_snapshot() {
    // The one test of this binary, so changing its folder affects no other.
    let tmp = tempfile::tempdir().expect("tmp");
    std::env::set_current_dir(tmp.path()).expect("cd");
    let mut failed = Vec::new();
    for task in dynamac_sim::task_names() {
        failed.extend(screens_of(task));
    }
    assert!(
        failed.is_empty(),
        "{} snapshots differ:\n{}",
        failed.len(),
        failed.join("\n")
    );
}
