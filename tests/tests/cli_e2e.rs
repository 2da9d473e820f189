//! Across processes, as on a robot: `dynamac sim-robot` publishes over DDS on loopback,
//! `dynamac record` records in another process, `dynamac train` trains on the result; and a
//! recording killed with SIGKILL comes back through `dynamac recover`.
//!
//! Needs the `dynamac` binary built with feature `ros2`, as `cargo test --workspace
//! --all-features` builds it before any test runs; found next to this test's executable or at
//! `$DYNAMAC_BIN`. Without it the tests fail, saying how to build it: a test that cannot find
//! what it tests must not pass.
#![cfg(feature = "ros2")]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use dynamac_recorder::read_episode;

/// The tests each run a 1 kHz publisher and a recorder; on two cores they run one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn dynamac_bin() -> PathBuf {
    dynamac_e2e::dynamac_bin("sim-robot", "ros2")
}

/// Kills the child when dropped, so a failing assertion leaves no process behind.
struct Reap(Child);
impl Drop for Reap {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `sim-robot` and returns it with the length of its demonstration (from the first
/// stderr line), after which its remaining stderr is drained in the background.
fn sim_robot(bin: &Path, domain: u16, seed: u64, hold: f64, truth: bool) -> (Reap, f64) {
    let mut c = Command::new(bin)
        .args([
            "sim-robot",
            "--task",
            "handover",
            "--episodes",
            "1",
            "--loopback",
        ])
        .args([
            "--domain-id",
            &domain.to_string(),
            "--seed",
            &seed.to_string(),
        ])
        .args(["--hold", &hold.to_string()])
        .args(truth.then_some("--ground-truth"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn sim-robot");
    let err = c.stderr.take().expect("stderr");
    let mut lines = BufReader::new(err).lines();
    let first = lines
        .next()
        .and_then(|l| l.ok())
        .expect("sim-robot says what it plays");
    // "sim-robot: demonstration 1/1 (9.3 s + 2.0 s hold) on 9 topics"
    let len: f64 = first
        .split('(')
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("cannot parse {first:?}"));
    std::thread::spawn(move || for _ in lines.by_ref() {});
    (Reap(c), len)
}

fn record(
    bin: &Path,
    dataset: &Path,
    domain: u16,
    (duration, wait): (f64, f64),
    truth: bool,
) -> Command {
    let mut c = Command::new(bin);
    c.arg("record")
        .arg(dataset)
        .args([
            "--preset",
            "franka-bimanual",
            "--task",
            "handover",
            "--loopback",
        ])
        .args(["--episodes", "1", "--duration", &duration.to_string()])
        .args([
            "--domain-id",
            &domain.to_string(),
            "--wait",
            &wait.to_string(),
        ])
        .args(truth.then_some("--ground-truth"));
    c
}

#[test]
fn sim_robot_to_record_to_train_across_processes() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let bin = dynamac_bin();
    let dir = tempfile::tempdir().expect("tmp");
    let ds = dir.path().join("ds");
    // Two rounds (the trainer needs two demonstrations); the second appends to the dataset.
    for seed in 0..2u64 {
        let t0 = Instant::now();
        let (mut sim, len) = sim_robot(&bin, 81, seed, 2.0, true);
        // Recording starts when every topic is heard (inside the 2 s lead-in) and lasts
        // the motion plus 3 s, so it covers the whole demonstration.
        let out = record(&bin, &ds, 81, (len + 3.0, 20.0), true)
            .output()
            .expect("run record");
        let stderr = String::from_utf8_lossy(&out.stderr);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "record failed (round {seed}):\n{stdout}\n{stderr}"
        );
        assert!(stdout.contains("0 dropped"), "{stdout}");
        assert!(
            stderr.contains("REC"),
            "no health line on stderr:\n{stderr}"
        );
        let _ = sim.0.wait();
        eprintln!(
            "round {seed}: {:.1} s; {}",
            t0.elapsed().as_secs_f64(),
            stdout.trim()
        );
    }
    let dsdir = dynamac_recorder::DatasetDir::open(&ds).expect("dataset");
    assert_eq!(dsdir.episodes().len(), 2);
    for (p, demo) in dsdir.load_demonstrations().expect("episodes read") {
        let arm = &demo.arms["left"];
        assert!(
            arm.ee.poses.len() > 5000,
            "{}: {} poses",
            p.display(),
            arm.ee.poses.len()
        );
        assert!(!demo.frames.is_empty(), "{}: no objects", p.display());
        let truth = demo
            .ground_truth
            .as_ref()
            .expect("the sim-robot's truth was recorded");
        assert!(
            truth.skill_changes.iter().any(|c| c.arm == "left"),
            "{}: {truth:?}",
            p.display()
        );
    }
    let out = Command::new(&bin)
        .arg("train")
        .arg(&ds)
        .output()
        .expect("run train");
    assert!(
        out.status.success(),
        "train failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(ds.join("models/handover.dynamac.json").exists());
    // The recorded truth scores the review of the live-recorded dataset.
    let out = Command::new(&bin)
        .arg("review")
        .arg(&ds)
        .output()
        .expect("run review");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{stdout}");
    assert!(
        stdout.contains("against the simulator's ground truth: links P 1.000 R 1.000 F1 1.000"),
        "{stdout}"
    );
}

#[test]
fn record_fails_naming_silent_topics_when_nothing_publishes() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let bin = dynamac_bin();
    let dir = tempfile::tempdir().expect("tmp");
    let out = record(&bin, &dir.path().join("ds"), 82, (1.0, 2.0), false)
        .output()
        .expect("run record");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("/left/franka_robot_state_broadcaster/current_pose"),
        "{stderr}"
    );
}

#[test]
fn a_recording_killed_with_sigkill_is_recovered_to_its_last_chunk() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let bin = dynamac_bin();
    let dir = tempfile::tempdir().expect("tmp");
    let ds = dir.path().join("ds");
    let (_sim, _len) = sim_robot(&bin, 83, 0, 2.0, false);
    let mut rec = Reap(
        record(&bin, &ds, 83, (60.0, 20.0), false)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn record"),
    );
    let partial = ds.join("episodes/0000.mcap.partial");
    let t0 = Instant::now();
    while !partial.exists() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(partial.exists(), "recording never started");
    let started = Instant::now();
    std::thread::sleep(Duration::from_secs(3));
    rec.0.kill().expect("SIGKILL");
    let recorded = started.elapsed().as_secs_f64();
    let _ = rec.0.wait();
    assert!(partial.exists(), "the partial file must survive the kill");

    let out = Command::new(&bin)
        .arg("recover")
        .arg(&partial)
        .output()
        .expect("run recover");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let kept: usize = stdout
        .split(": ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("cannot parse {stdout:?}"));
    let ep = read_episode(&ds.join("episodes/0000.mcap")).expect("recovered episode reads");
    assert_eq!(ep.report.messages_total, kept);
    assert_eq!(ep.status.as_deref(), Some("recovered"));
    // A chunk is closed at least every 250 ms of log time and flushed every 250 ms: at most
    // about half a second before the kill may be lost, never more.
    let (lo, hi) = ep.demo.common_span();
    let span = hi - lo;
    eprintln!(
        "recorded {recorded:.2} s before SIGKILL; recovered {kept} messages spanning {span:.2} s"
    );
    assert!(
        span > recorded - 0.8,
        "recovered span {span:.2} s of {recorded:.2} s"
    );
    assert!(kept as f64 > (recorded - 0.8) * 5000.0, "{kept} messages");
}

/// `record --episodes 2` without `--duration` against `sim-robot --episodes 2`, which marks
/// each demonstration's start and end on /dynamac/episode: exactly two episodes, each the
/// demonstration with its two holds, cut by the markers' stamps. The recorder starts first
/// (it listens for a task announcement and discovers the topics meanwhile), the robot a
/// moment later, as a lab's teacher starts after the recorder.
#[test]
fn markers_cut_sim_robot_demonstrations_into_exactly_as_many_episodes() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let bin = dynamac_bin();
    let dir = tempfile::tempdir().expect("tmp");
    let ds = dir.path().join("ds");
    let rec = Command::new(&bin)
        .arg("record")
        .arg(&ds)
        .args(["--preset", "franka-bimanual", "--task", "handover"])
        .args(["--episodes", "2", "--loopback", "--domain-id", "84"])
        .args(["--wait", "30"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn record");
    let rec = Reap(rec);
    std::thread::sleep(Duration::from_millis(1500));
    let sim = Command::new(&bin)
        .args(["sim-robot", "--task", "handover", "--episodes", "2"])
        .args([
            "--loopback",
            "--domain-id",
            "84",
            "--seed",
            "3",
            "--hold",
            "0.5",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .expect("run sim-robot");
    let sim_err = String::from_utf8_lossy(&sim.stderr).to_string();
    // "sim-robot: demonstration 1/2 (9.3 s + 1.0 s hold) on 9 topics"
    let lengths: Vec<f64> = sim_err
        .lines()
        .filter(|l| l.contains("demonstration "))
        .filter_map(|l| {
            let a: f64 = l.split('(').nth(1)?.split(' ').next()?.parse().ok()?;
            let b: f64 = l.split("+ ").nth(1)?.split(' ').next()?.parse().ok()?;
            Some(a + b)
        })
        .collect();
    assert_eq!(lengths.len(), 2, "{sim_err}");
    let mut rec = rec;
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = rec.0.try_wait().expect("wait") {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(30) {
            let _ = rec.0.kill();
            let mut err = String::new();
            use std::io::Read;
            if let Some(mut e) = rec.0.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            let tail: String = err
                .chars()
                .rev()
                .take(3000)
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect();
            panic!(
                "record did not end after the second end marker:\n{tail}\nsim-robot:\n{sim_err}"
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut stdout = String::new();
    let mut stderr = String::new();
    use std::io::Read;
    rec.0
        .stdout
        .take()
        .expect("stdout")
        .read_to_string(&mut stdout)
        .expect("read");
    rec.0
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut stderr)
        .expect("read");
    assert!(status.success(), "record failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("2 episodes saved"), "{stdout}\n{stderr}");
    let files: Vec<PathBuf> = (0..2)
        .map(|i| ds.join("episodes").join(format!("{i:04}.mcap")))
        .collect();
    for (f, want) in files.iter().zip(&lengths) {
        let ep = read_episode(f).expect("episode");
        let (lo, hi) = ep.demo.common_span();
        eprintln!(
            "{}: {:.3} s (demonstration with holds {want:.3} s)",
            f.display(),
            hi - lo
        );
        // sim-robot prints the motion's length to 0.1 s, and publishes the objects at
        // 100 Hz: within 0.05 + 0.01 s.
        assert!(
            (hi - lo - want).abs() < 0.065,
            "{}: {:.3} s vs {want:.3} s",
            f.display(),
            hi - lo
        );
    }
    assert!(!ds.join("episodes").join("0002.mcap").exists());
}
