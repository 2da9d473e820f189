//! The README's main command, end to end, at a small scale; and `inspect` on good and bad files.

use std::process::Command;

fn dynamac() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dynamac"))
}

#[test]
fn demo_runs_end_to_end_and_its_model_inspects() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let o = dynamac()
        .args(["demo", "--episodes", "4", "--out"])
        .arg(&out)
        .output()
        .expect("run demo");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "demo failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let episodes: Vec<_> = std::fs::read_dir(out.join("dataset/episodes"))
        .expect("episodes")
        .collect();
    assert_eq!(episodes.len(), 5, "five MCAP episodes");
    let model = out.join("dataset/models/handover.dynamac.json");
    assert!(model.exists());
    for needle in ["linked", "selected", "left_ee", "static_frames", "outputs:"] {
        assert!(
            stdout.contains(needle),
            "demo output lacks `{needle}`:\n{stdout}"
        );
    }
    let o = dynamac()
        .arg("inspect")
        .arg(&model)
        .output()
        .expect("inspect");
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("arm right"));

    // Retraining from the folder with `train` gives a valid model too.
    let m2 = dir.path().join("m2.json");
    let o = dynamac()
        .arg("train")
        .arg(out.join("dataset"))
        .arg("-o")
        .arg(&m2)
        .output()
        .expect("train");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(m2.exists());
    // ...the same model: the task's declarations (symmetric jaws) travel in annotations.toml.
    let a = dynamac_trainer::Model::load(&model).expect("demo model");
    let b = dynamac_trainer::Model::load(&m2).expect("retrained model");
    assert_eq!(b.config.jaw_symmetry, 2);
    assert_eq!(
        a.arms, b.arms,
        "retraining from the folder changed the model"
    );

    // `evaluate` (what the studio's Export & evaluate screen shows as its headless command).
    let o = dynamac()
        .args(["evaluate", "--episodes", "5", "--baseline"])
        .arg(&model)
        .output()
        .expect("evaluate");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for needle in [
        "dynamac (this model)",
        "static frames (vanilla)",
        "teleport",
        "[",
    ] {
        assert!(
            text.contains(needle),
            "evaluate output lacks `{needle}`:\n{text}"
        );
    }
}

#[test]
fn inspect_names_the_problem_of_a_bad_model() {
    let dir = tempfile::tempdir().expect("tmp");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "dynamac-model", "version": 7}"#).expect("write");
    let o = dynamac()
        .arg("inspect")
        .arg(&bad)
        .output()
        .expect("inspect");
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.json") && err.contains("version"), "{err}");
    let o = dynamac()
        .arg("inspect")
        .arg(dir.path().join("missing.json"))
        .output()
        .expect("inspect");
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn train_refuses_a_folder_that_is_not_a_dataset() {
    let dir = tempfile::tempdir().expect("tmp");
    let o = dynamac()
        .arg("train")
        .arg(dir.path())
        .output()
        .expect("train");
    assert_eq!(o.status.code(), Some(1));
    assert!(!String::from_utf8_lossy(&o.stderr).is_empty());
}

#[test]
fn bench_writes_the_interface_scripts_rely_on() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("bench");
    let o = dynamac()
        .args([
            "bench",
            "--tasks",
            "handover",
            "--episodes",
            "4",
            "--methods",
            "dynamac,static_frames",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("run bench");
    assert!(
        o.status.success(),
        "bench failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).expect("results.csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("method,task,condition,episodes,successes,rate")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 8, "2 methods × 4 conditions: {csv}");
    for r in &rows {
        assert!(["dynamac", "static_frames"].contains(&r[0]), "{r:?}");
        assert_eq!(r[1], "handover");
        assert!(
            ["static", "smooth", "teleport", "perturb_arm"].contains(&r[2]),
            "{r:?}"
        );
        assert_eq!(r[3], "4");
        let (k, rate): (usize, f64) = (r[4].parse().expect("k"), r[5].parse().expect("rate"));
        assert!((rate - k as f64 / 4.0).abs() < 1e-9, "{r:?}");
    }
    let md = std::fs::read_to_string(out.join("results.md")).expect("results.md");
    for needle in [
        "| method |",
        "handover perturb_arm",
        "dynamic (smooth, teleport, perturb_arm)",
    ] {
        assert!(md.contains(needle), "results.md lacks `{needle}`:\n{md}");
    }
}

/// Every file under `dir` with its bytes.
/// Every file of a dataset folder with its bytes; `cache/` (resampled copies of the episodes,
/// made by any open) is not the person's data and is left out.
fn snapshot(dir: &std::path::Path) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read dir").flatten() {
            let p = e.path();
            if p.is_dir() {
                if p.file_name()
                    .is_some_and(|n| n == dynamac_recorder::dataset::CACHE_DIR)
                {
                    continue;
                }
                stack.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).expect("read"));
            }
        }
    }
    out
}

#[test]
fn bad_annotations_are_refused_naming_file_and_line_and_change_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let o = dynamac()
        .args(["demo", "--episodes", "1", "--out"])
        .arg(&out)
        .output()
        .expect("demo");
    assert!(o.status.success());
    let ds = out.join("dataset");
    let ann = ds.join("annotations.toml");
    let declared = std::fs::read_to_string(&ann).expect("declarations");
    let entry = |body: &str| format!("{declared}\n{body}");
    let cases: [(&str, String, &str); 9] = [
        (
            "unknown episode",
            entry("[[boundary]]\nepisode = \"0042.mcap\"\narm = \"left\"\nadd = 2.0\n"),
            "no episode `0042.mcap`",
        ),
        (
            "unknown arm",
            entry("[[links]]\narm = \"middle\"\nskill = 0\nframe = \"cube\"\nlinked = true\n"),
            "no arm `middle`",
        ),
        (
            "unknown skill",
            entry("[[links]]\narm = \"left\"\nskill = 9\nframe = \"cube\"\nlinked = true\n"),
            "skill 9",
        ),
        (
            "unknown frame",
            entry("[[frames]]\narm = \"left\"\nskill = 0\nframe = \"mug\"\nselected = true\n"),
            "no frame `mug`",
        ),
        (
            "typo in a key",
            entry("[[exclude]]\nepisode = \"0001.mcap\"\nreson = \"x\"\n"),
            "reson",
        ),
        (
            "outside the episode",
            entry("[[boundary]]\nepisode = \"0001.mcap\"\narm = \"left\"\nadd = 99.0\n"),
            "outside the episode",
        ),
        (
            "overlapping",
            entry("[[boundary]]\nepisode = \"0001.mcap\"\narm = \"left\"\nset = [5.0, 3.0]\n"),
            "overlap",
        ),
        (
            "pinned but linked",
            entry("[[frames]]\narm = \"left\"\nskill = 1\nframe = \"cube\"\nselected = true\n"),
            "pinned but linked",
        ),
        (
            "one episode's extra skill",
            entry("[[boundary]]\nepisode = \"0001.mcap\"\narm = \"left\"\nadd = 4.0\n"),
            "0001.mcap",
        ),
    ];
    for (what, text, needle) in cases {
        std::fs::write(&ann, &text).expect("write annotations");
        let before = snapshot(dir.path());
        for verb in ["train", "review"] {
            let o = dynamac().arg(verb).arg(&ds).output().expect(verb);
            let stderr = String::from_utf8_lossy(&o.stderr);
            assert!(!o.status.success(), "{what}: `{verb}` accepted it");
            assert!(
                stderr.contains("annotations.toml:") && stderr.contains(needle),
                "{what}: `{verb}` said:\n{stderr}"
            );
            assert_eq!(
                snapshot(dir.path()),
                before,
                "{what}: `{verb}` changed a file"
            );
        }
    }
}

#[test]
fn a_reader_that_stops_early_gets_no_panic() {
    use std::process::Stdio;
    // `dynamac review DATASET | true`: the pipe is closed before the table is printed.
    let dir = tempfile::tempdir().expect("tmp");
    let sample = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/sample");
    let ds = dir.path().join("sample");
    std::fs::create_dir_all(ds.join("episodes")).expect("mkdir");
    std::fs::copy(sample.join("dataset.toml"), ds.join("dataset.toml")).expect("copy");
    for e in std::fs::read_dir(sample.join("episodes"))
        .expect("episodes")
        .flatten()
    {
        std::fs::copy(e.path(), ds.join("episodes").join(e.file_name())).expect("copy");
    }
    let mut child = dynamac()
        .arg("review")
        .arg(&ds)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.status.success(), "{stderr}");
}

/// A demo whose gripper never closes disagrees with the others on the skills: `train` names
/// its episode file, so a person knows which one to re-record or annotate.
#[test]
fn train_names_the_odd_episode_by_file() {
    let task = dynamac_sim::task("handover").expect("task");
    let mut demos = dynamac_sim::demonstrations(task.as_ref(), 3, 0).expect("demos");
    let arm = demos[1].arms.keys().next().cloned().expect("an arm");
    if let Some(a) = demos[1].arms.get_mut(&arm) {
        let open = a.gripper.v.iter().copied().fold(f64::MIN, f64::max);
        a.gripper.v.iter_mut().for_each(|v| *v = open);
    }
    let dir = tempfile::tempdir().expect("tmp");
    let ds = dir.path().join("ds");
    let written =
        dynamac_workflows::sim_data::write_dataset(&ds, task.name(), &demos).expect("dataset");
    let odd = written.episodes()[1].file.clone();
    let o = dynamac().arg("train").arg(&ds).output().expect("train");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "trained anyway: {stderr}");
    assert!(
        stderr.contains(&format!("odd: {odd}")),
        "the error does not name {odd}:\n{stderr}"
    );
}
