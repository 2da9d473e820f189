//! What a LeRobot export must hold, from our own reader, independently of the exporter's
//! code: per exported episode and frame the resampled samples (per arm position, quaternion
//! w first, gripper; per frame its pose; per arm its joints), and the Python checks that
//! compare an export with them (`tests/interop/lerobot_check.py`: HF `datasets` with pyarrow
//! in CI's venv; with `--lerobot`, lerobot's own `LeRobotDataset` in scripts/test-lerobot's).

use std::path::{Path, PathBuf};
use std::process::Command;

use dynamac_core::quat;
use serde_json::{Value, json};

fn pose(p: &dynamac_core::Pose) -> Vec<f64> {
    let t = p.translation.vector;
    let q = quat::to_wxyz(&p.rotation);
    vec![t.x, t.y, t.z, q[0], q[1], q[2], q[3]]
}

/// The values the export of `dataset` at `fps` must hold, as JSON for the checker: the
/// episode files in order, per episode per frame each feature's row, and the feature names.
pub fn expected(dataset: &Path, fps: u32, task: &str, joints: bool) -> Value {
    let loaded = dynamac_workflows::dataset::open_at(dataset, Some(f64::from(fps)))
        .expect("the reader opens the dataset");
    let mut episodes = Vec::new();
    for (k, demo) in loaded.dataset.demos.iter().enumerate() {
        let n = demo.len();
        let state = |i: usize| -> Vec<f64> {
            demo.arms
                .values()
                .flat_map(|a| {
                    let mut v = pose(&a.ee.poses[i]);
                    v.push(a.gripper.v[i]);
                    v
                })
                .collect()
        };
        let mut ep = json!({
            "file": loaded.episodes[k],
            "observation.state": (0..n).map(state).collect::<Vec<_>>(),
            "action": (0..n).map(|i| state((i + 1).min(n - 1))).collect::<Vec<_>>(),
        });
        if !demo.frames.is_empty() {
            ep["observation.environment_state"] = json!(
                (0..n)
                    .map(|i| demo
                        .frames
                        .values()
                        .flat_map(|f| pose(&f.poses[i]))
                        .collect::<Vec<_>>())
                    .collect::<Vec<_>>()
            );
        }
        if joints {
            let path = loaded.dir.episodes_dir().join(&loaded.episodes[k]);
            let (_, js) = dynamac_recorder::read_episode_with_joints(&path).expect("joints");
            let start = loaded.raw_spans[k].0;
            let rows: Vec<Vec<f64>> = (0..n)
                .map(|i| {
                    js.values()
                        .flat_map(|t| t.sample(start + i as f64 / f64::from(fps)))
                        .collect()
                })
                .collect();
            ep["observation.joints"] = json!(rows);
        }
        episodes.push(ep);
    }
    let arms: Vec<String> = loaded.dataset.demos[0].arms.keys().cloned().collect();
    let frames: Vec<String> = loaded.dataset.demos[0].frames.keys().cloned().collect();
    let dims = ["x", "y", "z", "qw", "qx", "qy", "qz"];
    let state_names: Vec<String> = arms
        .iter()
        .flat_map(|a| {
            dims.iter()
                .map(move |d| format!("{a}.{d}"))
                .chain([format!("{a}.gripper")])
        })
        .collect();
    let env_names: Vec<String> = frames
        .iter()
        .flat_map(|f| dims.iter().map(move |d| format!("{f}.{d}")))
        .collect();
    json!({
        "fps": fps,
        "task": task,
        "episodes": episodes,
        "names": {
            "observation.state": state_names,
            "action": state_names,
            "observation.environment_state": env_names,
        },
    })
}

/// The checker script.
pub fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("interop/lerobot_check.py")
}

/// A Python from the environment variable `var`, or `None` (the caller says what it skips).
pub fn python(var: &str) -> Option<PathBuf> {
    std::env::var_os(var)
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
}

/// Runs the checker with `py` on the export `out` against `expected`; panics with its output
/// when it fails.
pub fn check(py: &Path, out: &Path, expected: &Value, extra: &[&str]) {
    let file = out.with_extension("expected.json");
    std::fs::write(&file, expected.to_string()).expect("write expected values");
    let run = Command::new(py)
        .arg(script())
        .arg(out)
        .arg(&file)
        .args(extra)
        .output()
        .expect("run the LeRobot checker");
    let say = format!(
        "{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.status.success(), "lerobot_check.py failed:\n{say}");
    eprintln!("{say}");
}
