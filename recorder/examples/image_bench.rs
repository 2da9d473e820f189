//! Raw writer throughput for camera frames: 640×480 `rgb8` `sensor_msgs/msg/Image` written
//! through [`EpisodeWriter`] (CDR encode, zstd chunks, fsync at finish), compared with
//! `dd if=/dev/zero bs=1M conv=fdatasync` of the same size into the same directory, in the
//! same run, so the number says how close the recorder gets to what the disk takes.
//!
//! ```text
//! cargo run --release -p dynamac-recorder --example image_bench -- [DIR] [FRAMES]
//! ```
//! DIR defaults to the current directory (the disk a dataset would live on), FRAMES to 600
//! (20 s at 30 fps, 553 MB). Two contents are measured: a camera-like frame (smooth
//! gradients that move, plus sensor noise in the low bits) and pure noise (incompressible,
//! the worst case for zstd).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use dynamac_recorder::msg::{Header, Image};
use dynamac_recorder::{CameraKind, CameraTopic, EpisodeMeta, EpisodeWriter, TopicMap};

const W: u32 = 640;
const H: u32 = 480;

/// xorshift64: fast, deterministic pixel noise.
fn next(s: &mut u64) -> u64 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    *s
}

fn frame(i: u32, noise_only: bool, seed: &mut u64) -> Vec<u8> {
    let mut data = vec![0u8; (W * H * 3) as usize];
    for y in 0..H {
        for x in 0..W {
            let k = ((y * W + x) * 3) as usize;
            let n = next(seed);
            if noise_only {
                data[k..k + 3].copy_from_slice(&n.to_le_bytes()[..3]);
            } else {
                let base = [(x + i * 2) / 3, (y + i) / 2, (x + y + 3 * i) / 5];
                for c in 0..3 {
                    // ±2 counts of noise on a smooth scene, like a real sensor.
                    data[k + c] = (base[c] as u8).wrapping_add((n >> (8 * c)) as u8 & 3);
                }
            }
        }
    }
    data
}

fn writer_run(dir: &Path, frames: u32, noise_only: bool) -> (f64, u64, PathBuf) {
    let mut topics = TopicMap::from_preset("franka-single", &[], &[]).expect("preset");
    topics.cameras.insert(
        "scene".into(),
        CameraTopic {
            topic: "/scene/image_raw".into(),
            kind: CameraKind::Raw,
        },
    );
    let meta = EpisodeMeta::new("image_bench", &topics);
    let path = dir.join(format!(
        "image_bench_{}.mcap",
        if noise_only { "noise" } else { "scene" }
    ));
    let _ = std::fs::remove_file(&path);
    // Frames are made before the clock starts: the camera driver, not the recorder, makes them.
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let pool: Vec<Vec<u8>> = (0..8).map(|i| frame(i, noise_only, &mut seed)).collect();
    let t0 = Instant::now();
    let mut w = EpisodeWriter::create(&path, &meta, &topics).expect("create");
    let origin = meta.start_wall_time_ns;
    let mut payload = 0u64;
    for i in 0..frames {
        let stamp = origin + i64::from(i) * 33_333_333;
        let img = Image {
            header: Header::new(stamp, "scene_optical"),
            height: H,
            width: W,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: W * 3,
            data: pool[(i % 8) as usize].clone(),
        };
        payload += img.data.len() as u64;
        w.write_message("/scene/image_raw", stamp as u64, stamp as u64, &img)
            .expect("write");
    }
    let out = w.finish().expect("finish");
    let secs = t0.elapsed().as_secs_f64();
    (secs, payload, out)
}

fn dd_run(dir: &Path, mib: u64) -> (f64, String) {
    let target = dir.join("image_bench_dd.bin");
    let t0 = Instant::now();
    let out = Command::new("dd")
        .arg("if=/dev/zero")
        .arg(format!("of={}", target.display()))
        .args(["bs=1M", &format!("count={mib}"), "conv=fdatasync"])
        .output()
        .expect("run dd");
    let secs = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_file(&target);
    let line = String::from_utf8_lossy(&out.stderr)
        .lines()
        .last()
        .unwrap_or("")
        .to_string();
    (secs, line)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().unwrap_or_else(|| ".".into()));
    let frames: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(600);
    std::fs::create_dir_all(&dir).expect("dir");
    let mb = |b: u64, s: f64| b as f64 / 1e6 / s;
    println!(
        "{frames} frames of {W}x{H} rgb8 ({:.1} MB each) into {}",
        f64::from(W * H * 3) / 1e6,
        dir.display()
    );
    for noise in [false, true] {
        let (s, payload, path) = writer_run(&dir, frames, noise);
        let file = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!(
            "EpisodeWriter, {}: {:.0} MB of pixels in {s:.2} s = {:.0} MB/s of pixels ({:.0} fps); file {:.0} MB ({:.0} MB/s to disk)",
            if noise { "pure noise" } else { "camera-like" },
            payload as f64 / 1e6,
            mb(payload, s),
            f64::from(frames) / s,
            file as f64 / 1e6,
            mb(file, s),
        );
        let _ = std::fs::remove_file(&path);
    }
    let mib = (u64::from(frames) * u64::from(W * H * 3)).div_ceil(1 << 20);
    let (s, line) = dd_run(&dir, mib);
    println!(
        "dd if=/dev/zero bs=1M count={mib} conv=fdatasync: {:.0} MB/s ({line})",
        mb(mib << 20, s)
    );
}
