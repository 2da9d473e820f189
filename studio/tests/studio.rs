//! The real studio driven through egui_kittest: the same `Studio` the window runs, its widgets
//! found by their labels, clicks, keys and drags sent as input events, and every result read
//! back from the files it writes.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use dynamac_sim::DemoOptions;
use dynamac_studio::{Screen, Studio, StudioOptions};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

fn sim_dataset(dir: &Path, task: &str, n: usize) -> PathBuf {
    let path = dir.join(task);
    let t = dynamac_sim::task(task).expect("task");
    dynamac_workflows::sim_data::simulate_dataset(&path, t.as_ref(), n, 0, &DemoOptions::default())
        .expect("dataset");
    path
}

fn studio(dataset: Option<PathBuf>, screen: Screen) -> Harness<'static, Studio> {
    Harness::builder()
        .with_size([1400.0, 900.0])
        .wgpu()
        .build_eframe(move |cc| {
            Studio::new(
                &cc.egui_ctx,
                StudioOptions {
                    dataset,
                    recent_file: None,
                    seed: 0,
                    screen: Some(screen),
                },
            )
        })
}

/// Steps the window until its background work is done (at most `limit`).
fn settle(h: &mut Harness<'_, Studio>, limit: Duration) {
    let t0 = Instant::now();
    loop {
        h.step();
        if !h.state().busy() {
            break;
        }
        assert!(t0.elapsed() < limit, "still busy after {limit:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
    h.run_steps(3);
}

fn selected_frames(h: &Harness<'_, Studio>) -> usize {
    h.state()
        .review
        .review
        .as_ref()
        .expect("a review")
        .arms
        .iter()
        .flat_map(|a| &a.skills)
        .map(|s| s.selected().len())
        .sum()
}

#[test]
fn opens_a_sim_dataset_and_lists_its_episodes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 3);
    let mut h = studio(Some(ds), Screen::Datasets);
    settle(&mut h, Duration::from_secs(60));
    assert!(h.state().open.is_some(), "{:?}", h.state().messages);
    for e in ["0000.mcap", "0001.mcap", "0002.mcap"] {
        h.get_by_label(e);
    }
    // Exclude one through the table: annotations.toml names it and training leaves it out.
    h.get_by_label("Delete 0001.mcap"); // present, not pressed
    let before = h
        .state()
        .open
        .as_ref()
        .map(|o| o.loaded.dataset.demos.len());
    h.get_all_by_label("Exclude")
        .next()
        .expect("an Exclude button")
        .click();
    settle(&mut h, Duration::from_secs(60));
    let after = h
        .state()
        .open
        .as_ref()
        .map(|o| o.loaded.dataset.demos.len());
    assert_eq!(before, Some(3));
    assert_eq!(after, Some(2));
    let ann =
        std::fs::read_to_string(tmp.path().join("handover/annotations.toml")).expect("annotations");
    assert!(
        ann.contains("[[exclude]]") && ann.contains("0000.mcap"),
        "{ann}"
    );
}

#[test]
fn moving_tau_omega_changes_the_selection() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 4);
    let mut h = studio(Some(ds), Screen::Review);
    settle(&mut h, Duration::from_secs(60));
    let default = selected_frames(&h);
    h.get_all_by_label("τ_ω (selection)")
        .next()
        .expect("the τ_ω slider")
        .set_value_accesskit(0.0);
    settle(&mut h, Duration::from_secs(60));
    assert!((h.state().review.tau_omega - 0.0).abs() < 1e-9);
    let all = selected_frames(&h);
    assert!(
        all > default,
        "τ_ω 0 selects every unlinked frame: {all} vs {default} at the default"
    );
}

#[test]
fn dragging_a_boundary_writes_annotations_toml() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 3);
    let mut h = studio(Some(ds.clone()), Screen::Review);
    settle(&mut h, Duration::from_secs(60));
    let label = "boundary 0 of 0001.mcap (left)";
    let rect = h.get_by_label(label).rect();
    let from = rect.center();
    h.hover_at(from);
    h.step();
    h.drag_at(from);
    h.step();
    for dx in [10.0, 20.0, 30.0, 40.0] {
        h.hover_at(from + egui::vec2(dx, 0.0));
        h.step();
    }
    h.drop_at(from + egui::vec2(40.0, 0.0));
    settle(&mut h, Duration::from_secs(60));
    let ann = std::fs::read_to_string(ds.join("annotations.toml")).expect("annotations");
    assert!(ann.contains("[[boundary]]"), "{ann}");
    assert!(
        ann.contains("episode = \"0001.mcap\"") && ann.contains("arm = \"left\""),
        "{ann}"
    );
    assert!(ann.contains("move = ["), "{ann}");
    // The review now reports the boundary as placed by a person.
    let r = h.state().review.review.as_ref().expect("review");
    let left = r.arm("left").expect("left");
    assert_eq!(
        left.demos[1].boundaries[0].cause,
        dynamac_trainer::segment::BoundaryCause::Human
    );
}

#[test]
fn train_then_export_writes_a_model_that_loads() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 3);
    let mut h = studio(Some(ds.clone()), Screen::Train);
    settle(&mut h, Duration::from_secs(60));
    h.get_by_label("▶ Train").click();
    settle(&mut h, Duration::from_secs(120));
    h.get_by_label_contains("Report: task handover");
    h.get_by_label_contains("First model of this dataset");
    h.get_by_label("Export & evaluate").click();
    h.run_steps(2);
    h.get_by_label("Save model").click();
    h.run_steps(2);
    let model = ds.join("models/handover.dynamac.json");
    let m = dynamac_trainer::Model::load(&model).expect("the exported model loads");
    assert_eq!(m.task, "handover");
    assert!(ds.join("models/handover.report.json").exists());
    // Training again with the same settings reports no change.
    h.get_by_label("Train").click();
    h.run_steps(2);
    h.get_by_label("▶ Train").click();
    settle(&mut h, Duration::from_secs(120));
    h.get_by_label_contains("Same decisions as the previous model");
}

#[test]
fn a_key_during_sim_recording_saves_an_episode() {
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = sim_dataset(tmp.path(), "handover", 2);
    let mut h = studio(Some(ds.clone()), Screen::Record);
    settle(&mut h, Duration::from_secs(60));
    h.state_mut().record.speed = 10.0;
    h.get_by_label("Connect to the sim robot").click();
    h.run_steps(2);
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    // The expert demonstrates at 10× real time; wait for it to finish its script.
    let t0 = Instant::now();
    loop {
        h.step();
        let snap = h
            .state()
            .record
            .session
            .as_ref()
            .expect("session")
            .snapshot();
        if snap.expert_done {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "expert did not finish: {snap:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    h.key_press(egui::Key::ArrowRight);
    let t0 = Instant::now();
    while h.state().record.verdicts.is_empty() {
        h.step();
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "{:?}",
            h.state().messages
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let v = h.state().record.verdicts[0].clone();
    assert!(v.ok(), "{v}");
    let dir = dynamac_recorder::DatasetDir::open(&ds).expect("dataset");
    assert_eq!(
        dir.episodes().len(),
        3,
        "the recorded episode is in dataset.toml"
    );
    let demos = dir.load_demonstrations().expect("episodes read back");
    assert_eq!(demos.len(), 3);
    h.state_mut().shut_down();
}
