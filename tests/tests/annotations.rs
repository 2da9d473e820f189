//! Corrections by episode: a boundary moved in `annotations.toml` moves in the review (the
//! figures' data) and in the retrained model, and stays on its episode when another episode
//! is recorded or one is excluded.

use dynamac_annotator::annotations::Editor;
use dynamac_core::Control;
use dynamac_recorder::EpisodeMeta;
use dynamac_sim::DemoOptions;
use dynamac_trainer::overrides::BoundaryEdit;
use dynamac_trainer::segment::BoundaryCause;
use dynamac_workflows::{dataset, review, sim_data, training};

fn left_boundaries(loaded: &dataset::Loaded, episode: &str) -> Vec<(f64, BoundaryCause)> {
    let (rev, _) = review::review(loaded, &training::TrainOptions::default(), Control::none())
        .expect("review");
    let arm = rev.arm("left").expect("left arm");
    let d = arm
        .demos
        .iter()
        .find(|d| d.episode == episode)
        .expect("episode reviewed");
    d.boundaries.iter().map(|b| (b.t, b.cause)).collect()
}

#[test]
fn a_moved_boundary_moves_in_the_review_and_the_model_and_stays_on_its_episode() {
    let task = dynamac_sim::task("handover").expect("task");
    let dir = tempfile::tempdir().expect("tmp");
    let (_, demos) =
        sim_data::simulate_dataset(dir.path(), task.as_ref(), 5, 0, &DemoOptions::default())
            .expect("dataset");
    let loaded = dataset::open(dir.path()).expect("open");
    let before = left_boundaries(&loaded, "0000.mcap");
    let (t0, cause) = before[0];
    assert_eq!(cause, BoundaryCause::Gripper);
    let (model_before, _) =
        training::train(&loaded, &training::TrainOptions::default(), Control::none())
            .expect("train");

    let to = t0 + 0.3;
    let mut ed = Editor::open(&loaded.dir.annotations_path()).expect("open annotations");
    ed.edit_boundary("0000.mcap", "left", &BoundaryEdit::Move { from: t0, to })
        .expect("edit");
    ed.save(&loaded.context).expect("save");

    let loaded = dataset::open(dir.path()).expect("reopen");
    let after = left_boundaries(&loaded, "0000.mcap");
    assert!((after[0].0 - to).abs() < 0.026, "moved to {to}: {after:?}");
    assert_eq!(after[0].1, BoundaryCause::Human, "marked as a human's");
    assert_eq!(after[1], before[1], "the other boundary stays");
    let (model_after, _) =
        training::train(&loaded, &training::TrainOptions::default(), Control::none())
            .expect("train");
    assert_ne!(
        model_before.arms[0].skills[0].n_steps, model_after.arms[0].skills[0].n_steps,
        "the retrained model's first skill changed length"
    );

    // Another episode is recorded: the correction stays on 0000.mcap.
    let mut ds = dynamac_recorder::DatasetDir::open(dir.path()).expect("dataset");
    let topics = ds.config().topics;
    let extra = dynamac_sim::demonstrations(task.as_ref(), 6, 0).expect("demos");
    assert_eq!(extra[..5], demos[..], "same seed, same first demos");
    ds.add_demonstration(&extra[5], &EpisodeMeta::new("handover", &topics))
        .expect("record one more");
    let loaded = dataset::open(dir.path()).expect("reopen");
    assert_eq!(loaded.dataset.demos.len(), 6);
    assert_eq!(
        left_boundaries(&loaded, "0000.mcap"),
        after,
        "still on its episode"
    );
    assert_eq!(
        left_boundaries(&loaded, "0005.mcap")[0].1,
        BoundaryCause::Gripper,
        "the new episode is segmented as detected"
    );

    // An earlier episode is excluded: the correction still follows 0000.mcap's name.
    let mut ed = Editor::open(&loaded.dir.annotations_path()).expect("open annotations");
    ed.exclude("0002.mcap", "test: left out").expect("exclude");
    ed.save(&loaded.context).expect("save");
    let loaded = dataset::open(dir.path()).expect("reopen");
    assert_eq!(loaded.dataset.demos.len(), 5);
    assert!(!loaded.episodes.contains(&"0002.mcap".to_string()));
    assert_eq!(left_boundaries(&loaded, "0000.mcap"), after);
}
