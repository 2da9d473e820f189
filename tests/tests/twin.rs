//! Against the physics twin (`twin/`, MuJoCo + Cyclone DDS, no code shared with ours): five
//! HandOver demonstrations taught kinesthetically in the twin and recorded over ROS 2 with
//! `dynamac record --use-sim-time`, trained with `dynamac train`, then deployed closed-loop
//! with `dynamac deploy --use-sim-time` through the safety layer, for DynaMAC and for static
//! frames, in the static and the dynamic condition. This is `python -m dynamac_twin bench`
//! at CI size, the path a lab uses.
//!
//! Needs the `dynamac` binary with feature `ros2` (see `cli_e2e.rs`) and a Python with the
//! twin installed in `DYNAMAC_INTEROP_PYTHON` (`.ci/run` makes one); without that Python the
//! test says so and passes, as the other interop tests do.
#![cfg(feature = "ros2")]

#[cfg(feature = "lerobot")]
#[path = "lerobot_check/mod.rs"]
mod lerobot_check;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// One lockstep episode (HandOver, static, seed 0, episode 1) of `model` through `dynamac
/// deploy --use-sim-time`, with `python -m dynamac_twin serve --trace`; returns the trace (a
/// row per control period: TCPs, commands, gripper widths, the cube) and the serve output.
/// With `load`, two threads spin on the CPU meanwhile.
///
/// A serve whose deploy never answered (the DDS link lost at start-up, docs/twin.md "Lost
/// links") is run again, at most twice, as the bench restarts a cell: what this checks is
/// the trace of an episode that ran, not the link.
fn lockstep_trace(bin: &Path, py: &Path, model: &Path, tmp: &Path, load: bool) -> (String, String) {
    let mut said = String::new();
    for attempt in 0..3 {
        match lockstep_trace_once(bin, py, model, tmp, load, attempt) {
            Ok(out) => return out,
            Err(e) if e.contains("deploy stopped answering") => said += &e,
            Err(e) => panic!("serve failed:\n{e}"),
        }
    }
    panic!("serve never connected in 3 attempts:\n{said}");
}

fn lockstep_trace_once(
    bin: &Path,
    py: &Path,
    model: &Path,
    tmp: &Path,
    load: bool,
    attempt: u32,
) -> Result<(String, String), String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let trace = tmp.join(format!("trace-{load}-{attempt}.csv"));
    let deploy_log = tmp.join(format!("deploy-{load}-{attempt}.log"));
    let domain = "119";
    let mut deploy = Command::new(bin)
        .arg("deploy")
        .arg(model)
        .args(["--preset", "franka-bimanual", "--safety"])
        .arg(root.join("assets/safety/twin.toml"))
        .args([
            "--follow-jumps",
            "--use-sim-time",
            "--autostart",
            "--loopback",
        ])
        .args(["--domain-id", domain])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&deploy_log).expect("deploy log"))
        .spawn()
        .expect("spawn deploy");
    let stop = Arc::new(AtomicBool::new(false));
    let spinners: Vec<_> = (0..if load { 2 } else { 0 })
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let serve = Command::new(py)
        .current_dir(&root)
        .env("ROS_DOMAIN_ID", domain)
        .args(["-m", "dynamac_twin", "serve", "--task", "handover"])
        .args([
            "--episodes",
            "1",
            "--first-episode",
            "1",
            "--condition",
            "static",
        ])
        .args([
            "--seed",
            "0",
            "--connect-timeout",
            "60",
            "--loopback",
            "--trace",
        ])
        .arg(&trace)
        .output()
        .expect("run python -m dynamac_twin serve");
    stop.store(true, Ordering::Relaxed);
    spinners
        .into_iter()
        .for_each(|t| t.join().expect("spinner"));
    let _ = deploy.kill();
    let _ = deploy.wait();
    let say = format!(
        "{}\n{}",
        String::from_utf8_lossy(&serve.stdout),
        String::from_utf8_lossy(&serve.stderr)
    );
    if !serve.status.success() {
        let log = std::fs::read_to_string(&deploy_log).unwrap_or_default();
        let tail: Vec<&str> = log.lines().rev().take(6).collect();
        return Err(format!(
            "{say}\n-- deploy's last lines:\n{}\n",
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        ));
    }
    Ok((std::fs::read_to_string(&trace).expect("trace"), say))
}

/// The live-recorded dataset exported with `dynamac export lerobot`, read back by HF
/// `datasets` (and lerobot's `LeRobotDataset` with `DYNAMAC_LEROBOT_PYTHON`): every feature of
/// every frame, the arms' joints included, as our reader resamples the recording.
#[cfg(feature = "lerobot")]
fn the_recorded_dataset_exports_to_lerobot(dataset: &Path, tmp: &Path, py: &Path) {
    let bin = dynamac_e2e::dynamac_bin("export", "lerobot");
    let out = tmp.join("lerobot");
    let task = "hand the cube over";
    let run = Command::new(&bin)
        .args(["export", "lerobot"])
        .arg(dataset)
        .arg("-o")
        .arg(&out)
        .args(["--task-text", task])
        .output()
        .expect("run dynamac export lerobot");
    assert!(
        run.status.success(),
        "export failed:\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let said = String::from_utf8_lossy(&run.stdout);
    assert!(
        said.contains("observation.joints"),
        "no joints exported:\n{said}"
    );
    let expected = lerobot_check::expected(dataset, 30, task, true);
    lerobot_check::check(py, &out, &expected, &[]);
    if let Some(lr) = lerobot_check::python("DYNAMAC_LEROBOT_PYTHON") {
        lerobot_check::check(&lr, &out, &expected, &["--lerobot"]);
    }
}

/// `(method, condition)` → (successes, episodes), from the bench's `results.csv`.
fn results(csv: &Path) -> BTreeMap<(String, String), (u32, u32)> {
    let text = std::fs::read_to_string(csv).expect("results.csv");
    let mut out = BTreeMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert!(
            f.len() >= 6,
            "a results.csv row has the bench's columns: {line}"
        );
        let k: u32 = f[4].parse().expect("successes");
        let n: u32 = f[3].parse().expect("episodes");
        out.insert((f[0].to_string(), f[2].to_string()), (k, n));
    }
    out
}

#[test]
fn handover_taught_in_the_twin_recorded_trained_and_deployed() {
    let Some(py) = std::env::var_os("DYNAMAC_INTEROP_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipping the physics-twin test");
        return;
    };
    let bin = dynamac_e2e::dynamac_bin("deploy", "ros2");
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("bench");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let run = Command::new(&py)
        .current_dir(&root)
        .env("MUJOCO_GL", "egl")
        .args(["-m", "dynamac_twin", "bench", "--tasks", "handover"])
        .args(["--episodes", "5", "--demos", "5", "--seed", "0"])
        .args([
            "--methods",
            "dynamac,static_frames",
            "--conditions",
            "static,dynamic",
        ])
        .args(["--all-cells", "--loopback", "--domain", "117"])
        .arg("--out")
        .arg(&out)
        .arg("--dynamac")
        .arg(&bin)
        .output()
        .expect("run python -m dynamac_twin bench");
    let say = format!(
        "{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.status.success(), "the twin bench failed:\n{say}");
    let r = results(&out.join("results.csv"));
    let get = |m: &str, c: &str| {
        *r.get(&(m.to_string(), c.to_string()))
            .unwrap_or_else(|| panic!("no {m} {c} cell in results.csv:\n{say}"))
    };
    let (k, n) = get("dynamac", "static");
    assert_eq!(n, 5, "{say}");
    assert!(k >= 4, "DynaMAC static: {k}/{n} (want >= 4)\n{say}");
    let (kd, _) = get("dynamac", "dynamic");
    let (ks, _) = get("static_frames", "dynamic");
    assert!(
        kd > ks,
        "DynaMAC must succeed more often than static frames when the cube is pushed: {kd} vs {ks}\n{say}"
    );
    // The dataset is the one a lab would have: five episodes, recorded, not simulated.
    let episodes = std::fs::read_dir(out.join("handover/dataset/episodes"))
        .expect("episodes folder")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        .count();
    assert_eq!(episodes, 5, "{say}");
    #[cfg(feature = "lerobot")]
    the_recorded_dataset_exports_to_lerobot(
        &out.join("handover/dataset"),
        dir.path(),
        Path::new(&py),
    );
    // Lockstep sim time: the same episode, served once more alone and once with the CPU
    // busy, is the same episode period by period (the issue's "results do not depend on the
    // machine's load").
    let model = out.join("handover/dynamac.dynamac.json");
    let (quiet, said) = lockstep_trace(&bin, Path::new(&py), &model, dir.path(), false);
    let (busy, said_busy) = lockstep_trace(&bin, Path::new(&py), &model, dir.path(), true);
    let rows = quiet.lines().count();
    assert!(rows > 500, "a short trace ({rows} rows):\n{said}");
    if let Some((i, (a, b))) = quiet
        .lines()
        .zip(busy.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        panic!("the busy run parted from the quiet one at row {i}:\n{a}\n{b}\n{said}\n{said_busy}");
    }
    assert_eq!(rows, busy.lines().count(), "{said}\n{said_busy}");
    eprintln!("lockstep: {rows} periods, the same with the CPU busy");
}
