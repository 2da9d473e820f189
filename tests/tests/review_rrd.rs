//! `dynamac review --rrd`: the recording is a real `.rrd` that the official rerun CLI of the
//! same minor version (PyPI `rerun-sdk` 0.36, in CI's venv) verifies and lists with the
//! expected entity paths. Runs when `DYNAMAC_INTEROP_PYTHON` names that venv's Python, as the
//! other interop tests do; with it set, a missing `rerun` next to it fails the test.
#![cfg(feature = "rerun")]

use std::path::PathBuf;
use std::process::Command;

use dynamac_core::Control;
use dynamac_sim::DemoOptions;
use dynamac_workflows::{dataset, review, sim_data, training};

fn rerun_cli() -> Option<PathBuf> {
    let py = std::env::var_os("DYNAMAC_INTEROP_PYTHON").filter(|p| !p.is_empty());
    let Some(py) = py else {
        eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipping the rerun interop test");
        return None;
    };
    let bin = PathBuf::from(py).with_file_name("rerun");
    assert!(
        bin.exists(),
        "{} missing: install rerun-sdk==0.36.* into the interop venv (.ci/run does)",
        bin.display()
    );
    Some(bin)
}

#[test]
fn the_review_recording_verifies_with_the_official_rerun_cli() {
    let task = dynamac_sim::task("handover").expect("task");
    let dir = tempfile::tempdir().expect("tmp");
    sim_data::simulate_dataset(dir.path(), task.as_ref(), 3, 0, &DemoOptions::default())
        .expect("dataset");
    let loaded = dataset::open(dir.path()).expect("open");
    let (rev, _) = review::review(&loaded, &training::TrainOptions::default(), Control::none())
        .expect("review");
    let rrd = dir.path().join("review.rrd");
    review::write_rrd(&loaded, &rev, &rrd).expect("write rrd");
    let size = std::fs::metadata(&rrd).expect("rrd written").len();
    assert!(size > 10_000, "{size} bytes");
    let Some(cli) = rerun_cli() else { return };
    let verify = Command::new(&cli)
        .args(["rrd", "verify"])
        .arg(&rrd)
        .output()
        .expect("rerun rrd verify");
    assert!(
        verify.status.success(),
        "rerun rrd verify failed:\n{}\n{}",
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );
    let print = Command::new(&cli)
        .args(["rrd", "print", "--verbose"])
        .arg(&rrd)
        .output()
        .expect("rerun rrd print");
    assert!(
        print.status.success(),
        "{}",
        String::from_utf8_lossy(&print.stderr)
    );
    let text = String::from_utf8_lossy(&print.stdout);
    for path in [
        "/world/0000.mcap/left/ee",
        "/world/0000.mcap/left/path",
        "/world/0002.mcap/frames/cube",
        "/plots/0001.mcap/right/gripper",
        "/plots/0000.mcap/right/M/left_ee",
        "/plots/0000.mcap/left/omega/cube",
        "/log/0000.mcap/left",
    ] {
        assert!(
            text.contains(path),
            "`rerun rrd print` lists no {path}:\n{}",
            &text[..text.len().min(3000)]
        );
    }
}

#[test]
fn camera_frames_of_an_episode_reach_the_recording() {
    use dynamac_recorder::msg::{Header, Image};
    use dynamac_recorder::{CameraKind, CameraTopic, DatasetConfig, DatasetDir, EpisodeMeta};
    let task = dynamac_sim::task("handover").expect("task");
    let demos = dynamac_sim::demonstrations(task.as_ref(), 2, 0).expect("demos");
    let mut topics = sim_data::topic_map(&demos[0], "franka-bimanual").expect("topics");
    topics.cameras.insert(
        "wrist".into(),
        CameraTopic {
            topic: "/wrist/image_raw".into(),
            kind: CameraKind::Raw,
        },
    );
    let dir = tempfile::tempdir().expect("tmp");
    let mut ds = DatasetDir::create(
        dir.path(),
        &DatasetConfig::new("handover", 20.0, topics.clone()),
    )
    .expect("dataset");
    let meta = EpisodeMeta::new("handover", &topics);
    let frame = |shade: u8| Image {
        header: Header::new(0, "wrist"),
        height: 3,
        width: 4,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: 12,
        data: vec![shade; 36],
    };
    for d in &demos {
        let (lo, _) = d.common_span();
        let frames = vec![
            ("wrist".to_string(), lo + 0.5, frame(40)),
            ("wrist".to_string(), lo + 1.0, frame(200)),
        ];
        let path = ds.next_episode_path();
        dynamac_recorder::write_demonstration_with_cameras(&path, d, &topics, &meta, &frames)
            .expect("write");
        ds.add_episode(&path).expect("add");
    }
    let (_, read) =
        dynamac_recorder::read_episode_with_cameras(&ds.episodes_dir().join("0000.mcap"))
            .expect("read with cameras");
    assert_eq!(read.len(), 2, "two frames back");
    let loaded = dataset::open(dir.path()).expect("open");
    let (rev, _) = review::review(&loaded, &training::TrainOptions::default(), Control::none())
        .expect("review");
    let rrd = dir.path().join("cameras.rrd");
    review::write_rrd(&loaded, &rev, &rrd).expect("write rrd");
    let Some(cli) = rerun_cli() else { return };
    let verify = Command::new(&cli)
        .args(["rrd", "verify"])
        .arg(&rrd)
        .output()
        .expect("verify");
    assert!(
        verify.status.success(),
        "{}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let print = Command::new(&cli)
        .args(["rrd", "print", "--verbose"])
        .arg(&rrd)
        .output()
        .expect("print");
    let text = String::from_utf8_lossy(&print.stdout);
    assert!(
        text.contains("/world/0001.mcap/cameras/wrist"),
        "no camera entity"
    );
}
