//! Writes a lab-scale dataset for measuring open and train: `N` handover episodes of
//! `SECONDS` s each at `RATE` Hz per topic (a dynamac-sim demo time-stretched and resampled),
//! through the recorder's episode writer.
//!
//! `cargo run --release -p dynamac-recorder --example lab_scale -- OUT [N=30] [SECONDS=90] [RATE=1000]`

use std::collections::BTreeMap;
use std::path::PathBuf;

use dynamac_core::{ArmTrack, Demonstration, PoseTrack, ScalarTrack};
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, TopicMap};

fn stretch(d: &Demonstration, seconds: f64, rate: f64) -> Demonstration {
    let (lo, hi) = d.common_span();
    let n = (seconds * rate).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / rate).collect();
    let warp = |x: f64| lo + (hi - lo) * x / seconds;
    let track = |p: &PoseTrack, what: &str| {
        PoseTrack::new(
            what,
            t.clone(),
            t.iter().map(|x| p.sample(warp(*x))).collect(),
        )
        .expect("track")
    };
    let arms: BTreeMap<String, ArmTrack> = d
        .arms
        .iter()
        .map(|(name, a)| {
            (
                name.clone(),
                ArmTrack {
                    ee: track(&a.ee, name),
                    gripper: ScalarTrack {
                        t: t.clone(),
                        v: t.iter().map(|x| a.gripper.sample(warp(*x))).collect(),
                    },
                },
            )
        })
        .collect();
    let frames = d
        .frames
        .iter()
        .map(|(name, f)| (name.clone(), track(f, name)))
        .collect();
    Demonstration {
        arms,
        frames,
        ground_truth: None,
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().expect("OUT folder"));
    let n: usize = args.next().map_or(30, |s| s.parse().expect("N"));
    let seconds: f64 = args.next().map_or(90.0, |s| s.parse().expect("SECONDS"));
    let rate: f64 = args.next().map_or(1000.0, |s| s.parse().expect("RATE"));
    let task = dynamac_sim::task("handover").expect("task");
    let demos = dynamac_sim::demonstrations(task.as_ref(), n, 0).expect("demos");
    let arms: Vec<&str> = demos[0].arms.keys().map(String::as_str).collect();
    let objects: Vec<&str> = demos[0].frames.keys().map(String::as_str).collect();
    let topics = TopicMap::from_preset("franka-bimanual", &arms, &objects).expect("topics");
    let mut ds = DatasetDir::create(&out, &DatasetConfig::new("handover", 20.0, topics.clone()))
        .expect("dataset");
    let meta = EpisodeMeta::new("handover", &topics);
    let mut messages = 0;
    for d in &demos {
        let e = ds
            .add_demonstration(&stretch(d, seconds, rate), &meta)
            .expect("episode");
        messages += e.messages;
        eprintln!(
            "{} · {:.0} s · {} messages",
            e.file, e.duration_s, e.messages
        );
    }
    println!("{n} episodes, {messages} messages in {}", out.display());
}
