//! Writes `assets/sample/`: a small dataset of scripted handover demonstrations, written by
//! the recorder exactly as `dynamac demo` writes its dataset, kept in the repository so that
//! `tests/sample_dataset.rs` can check that today's reader still reads files written by an
//! older recorder.
//!
//! ```text
//! cargo run --release -p dynamac-recorder --example make_sample -- [OUT] [EVERY]
//! ```
//! OUT defaults to `assets/sample` (it must not exist yet: the sample is regenerated on
//! purpose, never overwritten by accident); EVERY (default 10) keeps every EVERY-th sample of
//! each track, so the sim's 100 Hz tracks become 10 Hz and the five episodes stay small.
//!
//! After regenerating, the values hard-coded in `tests/sample_dataset.rs` change (the sim's
//! expert may have changed since): update them from this example's output, in the same
//! commit as the new files, and say why in the commit message.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use dynamac_core::{ArmTrack, Demonstration, PoseTrack, ScalarTrack};
use dynamac_recorder::{DatasetConfig, DatasetDir, EpisodeMeta, TopicMap, read_episode};

/// Fixed wall-clock start of episode 0 (2023-11-14T22:13:20Z), then one minute apart, so the
/// files do not depend on when they were made.
const START_NS: i64 = 1_700_000_000_000_000_000;

fn every<T: Clone>(v: &[T], k: usize) -> Vec<T> {
    // Always keep the last sample so the span stays the demonstration's.
    let mut out: Vec<T> = v.iter().step_by(k).cloned().collect();
    if v.len() > 1
        && !(v.len() - 1).is_multiple_of(k)
        && let Some(last) = v.last()
    {
        out.push(last.clone());
    }
    out
}

fn decimate(d: &Demonstration, k: usize) -> Result<Demonstration> {
    let track = |what: &str, t: &PoseTrack| {
        PoseTrack::new(what, every(&t.t, k), every(&t.poses, k))
            .with_context(|| format!("decimating {what}"))
    };
    let mut out = d.clone();
    for (name, a) in &d.arms {
        out.arms.insert(
            name.clone(),
            ArmTrack {
                ee: track(name, &a.ee)?,
                gripper: ScalarTrack {
                    t: every(&a.gripper.t, k),
                    v: every(&a.gripper.v, k),
                },
            },
        );
    }
    for (name, f) in &d.frames {
        out.frames.insert(name.clone(), track(name, f)?);
    }
    // Ground truth (object meshes, success) is the sim's, not something a recorder stores.
    out.ground_truth = None;
    Ok(out)
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "assets/sample".into()));
    let k: usize = args.next().map_or(Ok(10), |s| s.parse()).context("EVERY")?;
    if k == 0 {
        bail!("EVERY must be at least 1");
    }
    if out.exists() {
        bail!("{} exists; remove it first to regenerate", out.display());
    }
    let task = dynamac_sim::task("handover")?;
    let demos = dynamac_sim::demonstrations(task.as_ref(), 5, 0)?;
    let first = demos.first().context("no demonstrations")?;
    let arms: Vec<&str> = first.arms.keys().map(String::as_str).collect();
    let objects: Vec<&str> = first.frames.keys().map(String::as_str).collect();
    let topics = TopicMap::from_preset("franka-bimanual", &arms, &objects)?;
    let config = DatasetConfig::new("handover", 20.0, topics.clone());
    let mut ds = DatasetDir::create(&out, &config)?;
    for (i, d) in demos.iter().enumerate() {
        let mut meta = EpisodeMeta::new("handover", &topics);
        meta.operator = "dynamac-sim expert".into();
        meta.notes =
            format!("dynamac_sim::demonstrations(handover, 5, seed 0) #{i}, every {k}th sample");
        meta.start_wall_time_ns = START_NS + i as i64 * 60_000_000_000;
        meta.stop_wall_time_ns = None;
        let e = ds.add_demonstration(&decimate(d, k)?, &meta)?;
        let ep = read_episode(&ds.root().join("episodes").join(&e.file))?;
        let (lo, hi) = ep.demo.common_span();
        println!(
            "{}: {} messages, span {lo:.3}..{hi:.3} s, samples per arm {:?}, frames {:?}",
            e.file,
            e.messages,
            ep.demo
                .arms
                .iter()
                .map(|(n, a)| (n.clone(), a.ee.poses.len(), a.gripper.v.len()))
                .collect::<Vec<_>>(),
            ep.demo
                .frames
                .iter()
                .map(|(n, f)| (n.clone(), f.poses.len()))
                .collect::<Vec<_>>(),
        );
        for (n, a) in &ep.demo.arms {
            let p = &a.ee.poses[0];
            let q = &a.ee.poses[a.ee.poses.len() - 1];
            println!(
                "  {n}: first {:?} {:?}, last {:?}, gripper first {} last {}",
                p.translation.vector.as_slice(),
                p.rotation.coords.as_slice(),
                q.translation.vector.as_slice(),
                a.gripper.v[0],
                a.gripper.v[a.gripper.v.len() - 1]
            );
        }
        for (n, f) in &ep.demo.frames {
            println!(
                "  {n}: first {:?}",
                f.poses[0].translation.vector.as_slice()
            );
        }
    }
    Ok(())
}
