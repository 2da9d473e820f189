//! Live-recording load test over DDS on loopback: two franka arms (pose, gripper and joint
//! states at 1 kHz each) and ten objects at 100 Hz, 7 000 messages/s, published by a child
//! process and recorded by this one. Reports DDS loss, queue drops and the recorder's CPU.
//!
//! ```text
//! cargo run --release -p dynamac-recorder --features ros2 --example live_bench -- [SECONDS]
//! ```
//!
//! CPU is read from `/proc/<pid>/stat` (utime + stime, the whole process: RustDDS threads,
//! receive and writer threads), as % of one core over the measured window.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use dynamac_recorder::live::{DdsOptions, LiveConfig, LiveRecorder, Payload, TopicPublisher};
use dynamac_recorder::msg::{
    Header, JointState, MsgType, PoseStamped, Quat, RosMessage, RosPose, Vector3,
};
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, TopicMap};

const DOMAIN: u16 = 91;
/// Header stamps of the measured phase start here (warm-up stamps are far below).
const MEASURED_FROM_NS: i64 = 1_000_000_000_000_000;

fn topics() -> TopicMap {
    let objs: Vec<String> = (0..10).map(|i| format!("obj{i}")).collect();
    let o: Vec<&str> = objs.iter().map(String::as_str).collect();
    TopicMap::from_preset("franka-bimanual", &[], &o).expect("preset")
}

fn dds() -> DdsOptions {
    DdsOptions {
        domain_id: DOMAIN,
        loopback_only: true,
    }
}

fn cpu_seconds(pid: u32) -> f64 {
    let tck: f64 = Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8_lossy(&o.stdout).trim().parse().ok())
        .unwrap_or(100.0);
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / tck
}

fn pose(stamp: i64, k: f64) -> Payload {
    Payload::Pose(PoseStamped {
        header: Header::new(stamp, "world"),
        pose: RosPose {
            position: Vector3 {
                x: k.sin(),
                y: k.cos(),
                z: 0.3,
            },
            orientation: Quat::default(),
        },
    })
}

fn joints(stamp: i64, n: usize) -> Payload {
    // Two joints: the gripper's fingers; more: an arm.
    let name = if n == 2 {
        vec![
            "fr3_finger_joint1".to_string(),
            "fr3_finger_joint2".to_string(),
        ]
    } else {
        (1..=n).map(|i| format!("fr3_joint{i}")).collect()
    };
    Payload::Joints(JointState {
        header: Header::new(stamp, ""),
        name,
        position: vec![0.1; n],
        velocity: vec![0.0; n],
        effort: vec![0.0; n],
    })
}

/// Child: warm up until `go` exists, then publish for `secs`, print counts per topic.
fn publish(secs: f64, go: &Path) {
    let map = topics();
    let objects: Vec<String> = map
        .objects
        .values()
        .map(|o| o.topic().to_string())
        .collect();
    let list: Vec<(String, MsgType, bool)> = map
        .channels()
        .into_iter()
        .map(|(t, ty)| {
            let fast = !objects.contains(&t);
            (t, ty, fast)
        })
        .collect();
    let p = TopicPublisher::new(&dds(), "bench_robot", &list).expect("publisher");
    let t0 = Instant::now();
    let mut i = 0i64;
    while !go.exists() && t0.elapsed() < Duration::from_secs(30) {
        for (t, ty, _) in &list {
            let m = match ty {
                MsgType::PoseStamped => pose(1 + i, 0.0),
                _ => joints(1 + i, 2),
            };
            let _ = p.publish(t, m);
        }
        i += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut failed = 0u64;
    let n = (secs * 1000.0) as usize;
    let start = Instant::now();
    let cpu0 = cpu_seconds(std::process::id());
    for k in 0..n {
        let due = start + Duration::from_micros(1000 * k as u64);
        if let Some(d) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        let stamp = MEASURED_FROM_NS + 1_000_000 * k as i64;
        let mut send = |t: &str, m: Payload| match p.publish(t, m) {
            Ok(()) => *counts.entry(t.to_string()).or_insert(0) += 1,
            Err(_) => failed += 1,
        };
        for arm in map.arms.values() {
            send(&arm.ee_pose, pose(stamp, k as f64 * 1e-3));
            if let Some(g) = &arm.gripper {
                send(g, joints(stamp, 2));
            }
            if let Some(js) = &arm.joint_states {
                send(js, joints(stamp, 7));
            }
        }
        if k % 10 == 0 {
            for o in &objects {
                send(o, pose(stamp, k as f64 * 1e-3));
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_seconds(std::process::id()) - cpu0;
    for (t, c) in &counts {
        println!("{t} {c}");
    }
    println!("#failed {failed}");
    println!("#publisher_cpu_percent {:.1}", 100.0 * cpu / wall);
    println!("#wall {wall:.2}");
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("publish") {
        let secs = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(60.0);
        publish(secs, Path::new(&args[3]));
        return;
    }
    let secs: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(60.0);
    let dir = tempfile_dir();
    let map = topics();
    let ds = DatasetDir::create(
        &dir.join("ds"),
        &DatasetConfig::new("bench", 20.0, map.clone()),
    )
    .expect("dataset");
    let mut rec = LiveRecorder::start(
        ds,
        LiveConfig {
            dds: dds(),
            ..LiveConfig::default()
        },
    )
    .expect("recorder");
    rec.start_episode(&EpisodeMeta::new("bench", &map))
        .expect("start");
    let go = dir.join("go");
    let mut child = Command::new(std::env::current_exe().expect("exe"))
        .args(["publish", &secs.to_string()])
        .arg(&go)
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn publisher");
    let t0 = Instant::now();
    while !rec.health().topics.iter().all(|t| t.received > 0) {
        assert!(t0.elapsed() < Duration::from_secs(30), "discovery failed");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    let me = std::process::id();
    let cpu0 = cpu_seconds(me);
    let w0 = Instant::now();
    std::fs::write(&go, b"go").expect("go");
    let out = child.stdout.take().expect("stdout");
    let mut published: BTreeMap<String, u64> = BTreeMap::new();
    let mut extra = Vec::new();
    for line in BufReader::new(out).lines().map_while(Result::ok) {
        if line.starts_with('#') {
            extra.push(line);
        } else if let Some((t, c)) = line.split_once(' ') {
            published.insert(t.to_string(), c.parse().unwrap_or(0));
        }
    }
    let _ = child.wait();
    let wall = w0.elapsed().as_secs_f64();
    let cpu = cpu_seconds(me) - cpu0;
    std::thread::sleep(Duration::from_secs(1));
    let saved = rec.stop_and_save().expect("save");
    // Count the measured phase in the file, by header stamp.
    let received = count_measured(&saved.path);
    let total_pub: u64 = published.values().sum();
    let total_rec: u64 = received.values().sum();
    println!(
        "measured {secs} s: published {total_pub}, recorded {total_rec}, lost {}",
        total_pub.saturating_sub(total_rec)
    );
    for (t, p) in &published {
        let r = received.get(t).copied().unwrap_or(0);
        if r != *p {
            println!("  {t}: published {p}, recorded {r}");
        }
    }
    println!("queue drops {}", saved.health.episode_drops());
    println!(
        "recorder CPU {:.1} % of one core over {wall:.1} s",
        100.0 * cpu / wall
    );
    println!(
        "file {:.1} MiB",
        std::fs::metadata(&saved.path).map_or(0, |m| m.len()) as f64 / 1048576.0
    );
    for e in extra {
        println!("{e}");
    }
    rec.close();
    let _ = std::fs::remove_dir_all(&dir);
}

fn tempfile_dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("dynamac-live-bench-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("tmp");
    d
}

fn count_measured(path: &Path) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).expect("read episode");
    let mut out = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("message");
        let stamp = if m
            .channel
            .schema
            .as_ref()
            .is_some_and(|s| s.name.contains("PoseStamped"))
        {
            PoseStamped::from_cdr(&m.data).map(|p| p.header.stamp.as_nanos())
        } else {
            JointState::from_cdr(&m.data).map(|j| j.header.stamp.as_nanos())
        }
        .unwrap_or(0);
        if stamp >= MEASURED_FROM_NS {
            *out.entry(m.channel.topic.clone()).or_insert(0) += 1;
        }
    }
    out
}
