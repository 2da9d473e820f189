//! `dynamac export lerobot`: a dataset read back by other people's tools. Hugging Face
//! `datasets` (CI's venv, `DYNAMAC_INTEROP_PYTHON`) reads every feature of every frame as our
//! reader resamples it; with `DYNAMAC_LEROBOT_PYTHON` (scripts/test-lerobot's venv), lerobot's
//! own `LeRobotDataset` loads it offline, decodes its videos and agrees with its statistics.
//! Without those Pythons the interop checks say so and the rest still runs.
#![cfg(feature = "lerobot")]

#[path = "lerobot_check/mod.rs"]
mod lerobot_check;

use std::path::Path;
use std::process::Command;

use dynamac_core::Control;
use dynamac_sim::DemoOptions;
use dynamac_workflows::lerobot::{self, ExportOptions};
use dynamac_workflows::{Error, sim_data};

fn interop(out: &Path, expected: &serde_json::Value) {
    match lerobot_check::python("DYNAMAC_INTEROP_PYTHON") {
        Some(py) => lerobot_check::check(&py, out, expected, &[]),
        None => eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipping the HF datasets check"),
    }
    match lerobot_check::python("DYNAMAC_LEROBOT_PYTHON") {
        Some(py) => lerobot_check::check(&py, out, expected, &["--lerobot"]),
        None => eprintln!("DYNAMAC_LEROBOT_PYTHON not set: skipping lerobot's own loader"),
    }
}

/// Every file below `dir`.
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).expect("read dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files(&p));
        } else {
            out.push(p.display().to_string());
        }
    }
    out.sort();
    out
}

#[test]
fn a_sim_dataset_exports_the_values_our_reader_reads_and_leaves_excluded_episodes_out() {
    let task = dynamac_sim::task("handover").expect("task");
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("dataset");
    sim_data::simulate_dataset(&data, task.as_ref(), 6, 0, &DemoOptions::default())
        .expect("dataset");
    let notes = data.join("annotations.toml");
    let mut text = std::fs::read_to_string(&notes).unwrap_or_default();
    text.push_str("\n[[exclude]]\nepisode = \"0002.mcap\"\nreason = \"dropped the cube\"\n");
    std::fs::write(&notes, text).expect("annotations");
    let out = dir.path().join("lerobot");
    let options = ExportOptions {
        task_text: Some("hand the cube over".into()),
        ..ExportOptions::default()
    };
    let s = lerobot::export(&data, &out, &options, Control::none()).expect("export");
    assert_eq!(
        s.episodes,
        [
            "0000.mcap",
            "0001.mcap",
            "0003.mcap",
            "0004.mcap",
            "0005.mcap"
        ]
    );
    assert_eq!(
        s.excluded,
        [("0002.mcap".to_string(), "dropped the cube".to_string())]
    );
    let asked = ExportOptions {
        episodes: Some(vec!["0002.mcap".into()]),
        ..ExportOptions::default()
    };
    let err = lerobot::export(&data, &dir.path().join("x"), &asked, Control::none())
        .expect_err("an excluded episode asked for");
    assert!(
        err.to_string()
            .contains("0002.mcap is excluded in annotations.toml (dropped the cube)"),
        "{err}"
    );
    assert!(!dir.path().join("x").exists());
    let expected = lerobot_check::expected(&data, 30, "hand the cube over", false);
    let frames: usize = expected["episodes"]
        .as_array()
        .expect("episodes")
        .iter()
        .map(|e| e["observation.state"].as_array().map_or(0, Vec::len))
        .sum();
    assert_eq!(s.frames, frames);
    for f in [
        "meta/info.json",
        "meta/stats.json",
        "meta/tasks.parquet",
        "meta/episodes/chunk-000/file-000.parquet",
        "data/chunk-000/file-000.parquet",
    ] {
        assert!(out.join(f).is_file(), "{f} missing: {:?}", files(&out));
    }
    interop(&out, &expected);
}

#[test]
fn camera_frames_become_one_lerobot_video_per_camera() {
    use dynamac_recorder::msg::{Header, Image};
    use dynamac_recorder::{CameraKind, CameraTopic, DatasetConfig, DatasetDir, EpisodeMeta};
    let ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok();
    if !ffmpeg {
        assert!(
            lerobot_check::python("DYNAMAC_INTEROP_PYTHON").is_none(),
            "ffmpeg missing where the interop venv is set up: scripts/setup installs it"
        );
        eprintln!("no ffmpeg: skipping the video export");
        return;
    }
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
    let data = dir.path().join("dataset");
    let mut ds = DatasetDir::create(&data, &DatasetConfig::new("handover", 20.0, topics.clone()))
        .expect("dataset");
    let meta = EpisodeMeta::new("handover", &topics);
    let (w, h) = (96u32, 64u32);
    // A camera at 10 Hz whose shade steps every second: each exported frame must show the
    // newest camera frame taken by its time.
    let shade_at = |t: f64| (20.0 + 20.0 * t.floor()).min(240.0) as u8;
    let mut shades = Vec::new();
    for d in &demos {
        let (lo, hi) = d.common_span();
        let mut frames = Vec::new();
        let mut t = 0.0;
        while lo + t <= hi {
            let img = Image {
                header: Header::new(0, "wrist"),
                height: h,
                width: w,
                encoding: "rgb8".into(),
                is_bigendian: 0,
                step: w * 3,
                data: vec![shade_at(t); (w * h * 3) as usize],
            };
            frames.push(("wrist".to_string(), lo + t, img));
            t += 0.1;
        }
        let path = ds.next_episode_path();
        dynamac_recorder::write_demonstration_with_cameras(&path, d, &topics, &meta, &frames)
            .expect("write");
        ds.add_episode(&path).expect("add");
    }
    let out = dir.path().join("lerobot");
    let s =
        lerobot::export(&data, &out, &ExportOptions::default(), Control::none()).expect("export");
    let mut expected = lerobot_check::expected(&data, 30, "handover", false);
    for e in expected["episodes"].as_array().expect("episodes") {
        let n = e["observation.state"].as_array().map_or(0, Vec::len);
        shades.push(
            (0..n)
                .map(|i| {
                    // The newest 10 Hz camera frame at or before i / 30 s.
                    let k = ((i as f64 / 30.0 + 1e-9) / 0.1 + 1e-6).floor();
                    u32::from(shade_at(k * 0.1 + 1e-9))
                })
                .collect::<Vec<_>>(),
        );
    }
    expected["videos"] = serde_json::json!({ "observation.images.wrist": shades });
    let video = out.join("videos/observation.images.wrist/chunk-000/file-000.mp4");
    assert!(video.is_file(), "{:?}", files(&out));
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=nb_read_frames,codec_name,width,height,pix_fmt",
        ])
        .args(["-of", "csv=p=0"])
        .arg(&video)
        .output()
        .expect("ffprobe");
    let said = String::from_utf8_lossy(&probe.stdout).trim().to_string();
    assert_eq!(
        said,
        format!("av1,{w},{h},yuv420p,{}", s.frames),
        "ffprobe: {said}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta/info.json")).expect("info"))
            .expect("json");
    assert_eq!(
        info["features"]["observation.images.wrist"]["shape"],
        serde_json::json!([h, w, 3])
    );
    interop(&out, &expected);

    // Without an encoder: a clear error from the CLI, nothing written.
    let bin = dynamac_e2e::dynamac_bin("export", "lerobot");
    let none = dir.path().join("no-encoder");
    let run = Command::new(&bin)
        .args(["export", "lerobot"])
        .arg(&data)
        .arg("-o")
        .arg(&none)
        .env("PATH", dir.path().join("no-such-bin"))
        .output()
        .expect("run dynamac export");
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "exported without ffmpeg");
    assert!(
        err.contains("need `ffmpeg` on PATH") && err.contains("--no-video"),
        "{err}"
    );
    assert!(!none.exists());

    // Without videos the camera is left out and no encoder is needed.
    let plain = dir.path().join("plain");
    let options = ExportOptions {
        videos: false,
        ..ExportOptions::default()
    };
    lerobot::export(&data, &plain, &options, Control::none()).expect("export without video");
    assert!(!plain.join("videos").exists());
}

#[test]
fn bad_input_is_refused_by_name_and_writes_nothing() {
    let task = dynamac_sim::task("handover").expect("task");
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("dataset");
    sim_data::simulate_dataset(&data, task.as_ref(), 2, 0, &DemoOptions::default())
        .expect("dataset");
    let before = files(dir.path());
    let out = dir.path().join("out");
    let refused = |options: &ExportOptions, out: &Path| -> String {
        match lerobot::export(&data, out, options, Control::none()) {
            Err(e @ Error::Export { .. }) => e.to_string(),
            other => panic!("expected an export error, got {other:?}"),
        }
    };
    let unknown = ExportOptions {
        episodes: Some(vec!["0000.mcap".into(), "0009.mcap".into()]),
        ..ExportOptions::default()
    };
    let said = refused(&unknown, &out);
    assert!(
        said.contains("no episode 0009.mcap") && said.contains("0000.mcap, 0001.mcap"),
        "{said}"
    );
    assert_eq!(
        files(dir.path()),
        before,
        "an unknown episode wrote something"
    );

    std::fs::create_dir(&out).expect("mkdir");
    std::fs::write(out.join("keep.txt"), "mine").expect("write");
    let said = refused(&ExportOptions::default(), &out);
    assert!(said.contains("is not empty"), "{said}");
    assert_eq!(
        std::fs::read_to_string(out.join("keep.txt")).expect("kept"),
        "mine"
    );
    assert_eq!(files(&out).len(), 1);

    // A dataset with no episodes.
    let empty = dir.path().join("empty");
    let cfg = dynamac_recorder::DatasetDir::open(&data)
        .expect("open")
        .config();
    dynamac_recorder::DatasetDir::create(&empty, &cfg).expect("empty dataset");
    let err = lerobot::export(
        &empty,
        &dir.path().join("out2"),
        &ExportOptions::default(),
        Control::none(),
    )
    .expect_err("no episodes");
    assert!(err.to_string().contains("has no episodes"), "{err}");
    assert!(!dir.path().join("out2").exists());
    // No staging folder is left beside the outputs.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .expect("read")
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".lerobot-export")
        })
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// Any dataset, e.g. one of your lab's: `DYNAMAC_LEROBOT_DATASET=DIR cargo test -p dynamac-e2e
/// --features lerobot --test lerobot_export -- --ignored` exports it and checks every frame
/// (joints too, when its topic map records them) with the Pythons that are set.
#[test]
#[ignore = "needs DYNAMAC_LEROBOT_DATASET"]
fn the_dataset_named_by_the_environment_exports_as_our_reader_reads_it() {
    let data = std::path::PathBuf::from(
        std::env::var_os("DYNAMAC_LEROBOT_DATASET").expect("DYNAMAC_LEROBOT_DATASET"),
    );
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("lerobot");
    let s =
        lerobot::export(&data, &out, &ExportOptions::default(), Control::none()).expect("export");
    let joints = s.features.iter().any(|(k, _)| k == lerobot::JOINTS);
    let task = dynamac_recorder::DatasetDir::open(&data)
        .expect("open")
        .config()
        .task;
    let expected = lerobot_check::expected(&data, 30, &task, joints);
    interop(&out, &expected);
}
