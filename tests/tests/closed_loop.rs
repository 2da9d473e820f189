//! Record → train → export → deploy on one machine, across processes over ROS 2 on
//! loopback: `dynamac demo` exports the handover model, `dynamac sim-robot --closed-loop`
//! runs DynaBench episodes in real time and follows the targets `dynamac deploy` publishes
//! through the safety layer. The static and the teleport condition run at the same time on
//! two domains.
//!
//! Needs the `dynamac` binary built with feature `ros2` (see `cli_e2e.rs`).
#![cfg(feature = "ros2")]

use std::path::Path;
use std::process::{Child, Command, Stdio};

/// Kills the child when dropped, so a failing assertion leaves no process behind.
struct Reap(Option<Child>);
impl Drop for Reap {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

const EPISODES: usize = 10;

/// Starts a deploy node and a closed-loop sim robot on `domain`; returns the sim robot's
/// output once it has run every episode, and the deploy node's last status line.
fn closed_loop(bin: &Path, model: &Path, condition: &str, domain: u16) -> (String, String) {
    let safety = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/safety/sim-robot.toml");
    let mut deploy = Command::new(bin);
    deploy
        .arg("deploy")
        .arg(model)
        .arg("--safety")
        .arg(&safety)
        .args([
            "--autostart",
            "--loopback",
            "--domain-id",
            &domain.to_string(),
        ])
        .args(["--duration", "600"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if condition == "teleport" {
        deploy.arg("--follow-jumps");
    }
    let mut child = deploy.spawn().expect("spawn deploy");
    // Read its status lines as they come: a pipe nobody reads fills up.
    let err = child.stderr.take().expect("stderr");
    let log = std::thread::spawn(move || {
        use std::io::Read;
        let mut s = String::new();
        let _ = std::io::BufReader::new(err).read_to_string(&mut s);
        s
    });
    let mut deploy = Reap(Some(child));
    let sim = Command::new(bin)
        .args(["sim-robot", "--closed-loop", "--task", "handover"])
        .args([
            "--episodes",
            &EPISODES.to_string(),
            "--condition",
            condition,
        ])
        .args(["--loopback", "--domain-id", &domain.to_string()])
        .stdin(Stdio::null())
        .output()
        .expect("run sim-robot");
    assert!(
        sim.status.success(),
        "sim-robot {condition}: {}",
        String::from_utf8_lossy(&sim.stderr)
    );
    // SIGTERM: deploy finishes its loop and prints its last status.
    let child = deploy.0.take().expect("deploy");
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let out = child.wait_with_output().expect("deploy output");
    (
        String::from_utf8_lossy(&sim.stdout).into_owned(),
        log.join().expect("deploy log") + &String::from_utf8_lossy(&out.stdout),
    )
}

fn successes(out: &str) -> usize {
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix("success "))
        .unwrap_or_else(|| panic!("no `success K/N` line in:\n{out}"));
    let (k, n) = line.split_once('/').expect("K/N");
    assert_eq!(n.trim().parse::<usize>().expect("N"), EPISODES, "{out}");
    k.trim().parse().expect("K")
}

#[test]
fn the_demo_model_deployed_over_ros2_solves_static_and_teleport_scenes() {
    let bin = dynamac_e2e::dynamac_bin("deploy", "ros2");
    let dir = tempfile::tempdir().expect("tmp");
    let demo = Command::new(&bin)
        .args(["demo", "--episodes", "2", "--out"])
        .arg(dir.path())
        .output()
        .expect("run demo");
    assert!(
        demo.status.success(),
        "{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    let model = dir.path().join("dataset/models/handover.dynamac.json");
    assert!(model.is_file(), "demo exported no model");

    let (static_run, teleport_run) = std::thread::scope(|s| {
        let a = s.spawn(|| closed_loop(&bin, &model, "static", 86));
        let b = s.spawn(|| closed_loop(&bin, &model, "teleport", 87));
        (a.join().expect("static"), b.join().expect("teleport"))
    });
    for (name, (sim, deploy)) in [("static", &static_run), ("teleport", &teleport_run)] {
        eprintln!("== {name}\n{sim}\n-- deploy (last line):");
        if let Some(l) = deploy.lines().rev().find(|l| !l.trim().is_empty()) {
            eprintln!("{l}");
        }
        // What deploy warned about (stale or jumping inputs, a lost link), for tracing the
        // runs where it stops commanding mid-run (issue 20): the first 30 such lines.
        let warned: Vec<&str> = deploy
            .lines()
            .filter(|l| l.contains("WARN") || l.contains("ERROR") || l.contains("stale"))
            .take(30)
            .collect();
        if !warned.is_empty() {
            eprintln!("-- deploy warnings:\n{}", warned.join("\n"));
        }
    }
    let k_static = successes(&static_run.0);
    let k_teleport = successes(&teleport_run.0);
    assert!(
        k_static >= 9,
        "static: {k_static}/{EPISODES}\n{}",
        static_run.0
    );
    assert!(
        k_teleport >= 9,
        "teleport: {k_teleport}/{EPISODES}\n{}",
        teleport_run.0
    );
    // The teleports were seen and followed, not missed.
    assert!(
        teleport_run.1.contains("jumps followed"),
        "the deploy node reported no followed jump:\n{}",
        teleport_run.1
    );
}
