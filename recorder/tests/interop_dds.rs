//! Live interop with an independent DDS implementation (feature `ros2`, and only when
//! `DYNAMAC_INTEROP_PYTHON` names a Python with `cyclonedds` installed; CI creates that venv).
//!
//! `interop/cyclonedds_pub.py` publishes PoseStamped and JointState with Eclipse CycloneDDS
//! under the ROS 2 DDS naming (`rt/...`, `geometry_msgs::msg::dds_::PoseStamped_`), as a
//! franka_ros2 robot would; our [`LiveRecorder`] (RustDDS underneath) records it. RustDDS
//! talking to RustDDS proves little about talking to a real robot, whose middleware is
//! CycloneDDS or Fast DDS: discovery, type names, CDR flavour and QoS matching must all agree.
#![cfg(feature = "ros2")]

use std::collections::BTreeSet;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use dynamac_recorder::live::{DdsOptions, LiveConfig, LiveRecorder};
use dynamac_recorder::msg::{JointState, PoseStamped, RosMessage};
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, TopicMap, read_episode};
use serde_json::Value;

/// Not used by the other loopback tests, so they cannot cross-talk when run in parallel.
const DOMAIN: u16 = 77;

fn python() -> Option<PathBuf> {
    match std::env::var_os("DYNAMAC_INTEROP_PYTHON") {
        Some(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ => {
            eprintln!("DYNAMAC_INTEROP_PYTHON not set: skipping CycloneDDS interop test");
            None
        }
    }
}

/// Kills the publisher if the test fails half-way.
struct Reap(Option<Child>);

impl Drop for Reap {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn wait_until(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < timeout {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    f()
}

/// Header stamps (ns) of every message of `topic` in the episode file.
fn stamps(bytes: &[u8], topic: &str) -> Vec<i64> {
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes).expect("mcap stream") {
        let m = m.expect("message");
        if m.channel.topic != topic {
            continue;
        }
        let schema = m.channel.schema.as_ref().expect("schema").name.clone();
        let s = match schema.as_str() {
            "geometry_msgs/msg/PoseStamped" => PoseStamped::from_cdr(&m.data)
                .expect("decode pose")
                .header
                .stamp
                .as_nanos(),
            "sensor_msgs/msg/JointState" => JointState::from_cdr(&m.data)
                .expect("decode joints")
                .header
                .stamp
                .as_nanos(),
            other => panic!("{topic}: unexpected schema {other}"),
        };
        out.push(s);
    }
    out
}

#[test]
fn cyclonedds_publisher_at_1khz_for_10s_is_recorded_without_loss() {
    let Some(py) = python() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("interop/cyclonedds_pub.py");
    let probe = Command::new(&py)
        .args(["-c", "import cyclonedds"])
        .output()
        .expect("run python");
    assert!(
        probe.status.success(),
        "{} cannot import cyclonedds (pip install -r recorder/interop/requirements.txt): {}",
        py.display(),
        String::from_utf8_lossy(&probe.stderr)
    );

    let dir = tempfile::tempdir().expect("tmp");
    let topics = TopicMap::from_preset("franka-single", &[], &[]).expect("preset");
    let ds = DatasetDir::create(
        &dir.path().join("ds"),
        &DatasetConfig::new("cyclonedds", 20.0, topics.clone()),
    )
    .expect("dataset");
    let mut rec = LiveRecorder::start(
        ds,
        LiveConfig {
            dds: DdsOptions {
                domain_id: DOMAIN,
                loopback_only: true,
            },
            ..LiveConfig::default()
        },
    )
    .expect("recorder");

    let go = dir.path().join("go");
    let child = Command::new(&py)
        .arg(&script)
        .args(["--domain", &DOMAIN.to_string(), "--go"])
        .arg(&go)
        .args(["--rate", "1000", "--seconds", "10"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start cyclonedds_pub.py");
    let mut child = Reap(Some(child));

    let heard = wait_until(Duration::from_secs(40), || {
        rec.health().topics.iter().all(|t| t.received > 0)
    });
    assert!(
        heard,
        "no discovery between CycloneDDS and the recorder on loopback: {:?}",
        rec.health()
    );
    rec.start_episode(&EpisodeMeta::new("cyclonedds", &topics))
        .expect("start");
    std::fs::write(&go, b"go").expect("go file");

    // 10 s run + 1 s linger; bounded.
    let t0 = Instant::now();
    let status = loop {
        let c = child.0.as_mut().expect("child");
        if let Some(s) = c.try_wait().expect("wait") {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "publisher did not finish"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    // Still owned by the guard, which waits on it (it has exited already).
    let c = child.0.as_mut().expect("child");
    let (mut out, mut err) = (String::new(), String::new());
    c.stdout
        .take()
        .expect("stdout")
        .read_to_string(&mut out)
        .expect("stdout");
    c.stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err)
        .expect("stderr");
    assert!(status.success(), "publisher failed: {out}\n{err}");
    let summary: Value = serde_json::from_str(out.lines().last().expect("summary line"))
        .unwrap_or_else(|e| panic!("publisher summary {out:?}: {e}"));
    let base = summary["base_ns"].as_i64().expect("base_ns");
    let period = summary["period_ns"].as_i64().expect("period_ns");
    let count = summary["count"].as_i64().expect("count");
    eprintln!("publisher: {summary}");

    let saved = rec.stop_and_save().expect("save");
    eprintln!("recorder: {}", saved.health.status_line());
    assert_eq!(saved.health.episode_drops(), 0, "queue drops");
    let bytes = std::fs::read(&saved.path).expect("read episode");
    let mut lost_total = 0usize;
    for topic in [
        &topics.arms["arm"].ee_pose,
        topics.arms["arm"].gripper.as_ref().expect("gripper"),
        topics.arms["arm"].joint_states.as_ref().expect("joints"),
    ] {
        let got: BTreeSet<i64> = stamps(&bytes, topic)
            .into_iter()
            .filter(|s| *s >= base)
            .map(|s| {
                assert_eq!((s - base) % period, 0, "{topic}: stamp {s} off the grid");
                (s - base) / period
            })
            .collect();
        let lost: Vec<i64> = (0..count).filter(|i| !got.contains(i)).collect();
        eprintln!(
            "{topic}: {} of {count} run messages recorded, {} lost{}",
            got.len(),
            lost.len(),
            if lost.is_empty() {
                String::new()
            } else {
                format!(" (first {:?})", &lost[..lost.len().min(10)])
            }
        );
        lost_total += lost.len();
    }
    assert_eq!(lost_total, 0, "messages lost between CycloneDDS and us");

    // And the episode is a demonstration like any other.
    let ep = read_episode(&saved.path).expect("read back");
    assert!(ep.report.complete);
    assert!(ep.demo.arms["arm"].ee.poses.len() >= count as usize);
    rec.close();
}
