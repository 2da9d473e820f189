//! The review as a rerun recording (`.rrd`, feature `rerun`): every demo on its own timeline
//! (named after its episode file, in seconds), with
//!
//! * `world/<episode>/<arm>/ee` — the end-effector pose (Transform3D with axes) and its path
//!   (`…/path`, LineStrips3D);
//! * `world/<episode>/frames/<frame>` — each object's pose and path;
//! * `plots/<episode>/<arm>/gripper` — the gripper opening (m);
//! * `plots/<episode>/<arm>/M/<frame>` — each candidate frame's precision `M_t`;
//! * `plots/<episode>/<arm>/omega/<frame>` — ω of each frame over its skill;
//! * `log/<episode>/<arm>` — skill changes (and their cause) and link starts and ends;
//! * `world/<episode>/cameras/<camera>` — camera images, where the episode has them.

use std::path::Path;

use dynamac_core::{Demonstration, Pose};
use rerun::RecordingStream;
use thiserror::Error;

use crate::review::Review;
use crate::table::cause_code;

/// A recording could not be made.
#[derive(Debug, Error)]
#[error("{path}: writing the rerun recording: {problem}")]
pub struct RecordingError {
    /// The file.
    pub path: std::path::PathBuf,
    /// What failed.
    pub problem: String,
}

pub use crate::pictures::{Picture, Pixels};

fn transform(p: &Pose) -> rerun::Transform3D {
    let t = p.translation.vector;
    let q = p.rotation.quaternion().coords;
    rerun::Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
    )
}

fn path_of(poses: &[Pose]) -> rerun::LineStrips3D {
    rerun::LineStrips3D::new([poses
        .iter()
        .map(|p| {
            let t = p.translation.vector;
            [t.x as f32, t.y as f32, t.z as f32]
        })
        .collect::<Vec<_>>()])
    .with_radii([0.002])
}

/// Writes `review` of `demos` (resampled as the review's training resampled them), with each
/// demo's camera frames (`cameras[demo]`, may be empty), to `path`.
pub fn write_rrd(
    review: &Review,
    demos: &[Demonstration],
    cameras: &[Vec<Picture>],
    path: &Path,
) -> Result<(), RecordingError> {
    let fail = |e: &dyn std::fmt::Display| RecordingError {
        path: path.into(),
        problem: e.to_string(),
    };
    let rec = rerun::RecordingStreamBuilder::new("dynamac_review")
        .save(path)
        .map_err(|e| fail(&e))?;
    log_review(&rec, review, demos, cameras).map_err(|e| fail(&e))?;
    rec.flush_blocking().map_err(|e| fail(&e))?;
    Ok(())
}

fn log_review(
    rec: &RecordingStream,
    review: &Review,
    demos: &[Demonstration],
    cameras: &[Vec<Picture>],
) -> Result<(), String> {
    let failed = |e: rerun::RecordingStreamError| e.to_string();
    for (n, (episode, demo)) in review.episodes.iter().zip(demos).enumerate() {
        let timeline = rerun::TimelineName::try_new(episode).map_err(|e| e.to_string())?;
        for (arm, track) in &demo.arms {
            rec.log_static(
                format!("world/{episode}/{arm}/path"),
                &path_of(&track.ee.poses),
            )
            .map_err(failed)?;
            rec.log_static(
                format!("world/{episode}/{arm}/ee"),
                &rerun::TransformAxes3D::new(0.05),
            )
            .map_err(failed)?;
            for (i, (t, p)) in track.ee.t.iter().zip(&track.ee.poses).enumerate() {
                rec.set_duration_secs(timeline, *t);
                rec.log(format!("world/{episode}/{arm}/ee"), &transform(p))
                    .map_err(failed)?;
                if let Some(g) = track.gripper.v.get(i) {
                    rec.log(
                        format!("plots/{episode}/{arm}/gripper"),
                        &rerun::Scalars::single(*g),
                    )
                    .map_err(failed)?;
                }
            }
        }
        for (name, track) in &demo.frames {
            rec.log_static(
                format!("world/{episode}/frames/{name}/path"),
                &path_of(&track.poses),
            )
            .map_err(failed)?;
            rec.log_static(
                format!("world/{episode}/frames/{name}"),
                &rerun::TransformAxes3D::new(0.04),
            )
            .map_err(failed)?;
            for (t, p) in track.t.iter().zip(&track.poses) {
                rec.set_duration_secs(timeline, *t);
                rec.log(format!("world/{episode}/frames/{name}"), &transform(p))
                    .map_err(failed)?;
            }
        }
        for arm in &review.arms {
            let log = format!("log/{episode}/{}", arm.arm);
            let causes = arm
                .demos
                .get(n)
                .map(|d| d.boundaries.as_slice())
                .unwrap_or(&[]);
            for (k, skill) in arm.skills.iter().enumerate() {
                let Some(&(start, end)) = skill.spans.get(n) else {
                    continue;
                };
                rec.set_duration_secs(timeline, start);
                let why = match k.checked_sub(1).and_then(|b| causes.get(b)) {
                    Some(b) => format!(" (boundary cause: {})", cause_code(b.cause)),
                    None => String::new(),
                };
                rec.log(
                    log.as_str(),
                    &rerun::TextLog::new(format!(
                        "skill {k} begins{why}: models {}; selected {}",
                        skill.hand.describe(),
                        skill.selected().join(", ")
                    )),
                )
                .map_err(failed)?;
                for f in skill.frames.iter().filter(|f| f.linked()) {
                    rec.log(
                        log.as_str(),
                        &rerun::TextLog::new(format!(
                            "link starts: {} moves with the end-effector",
                            f.name
                        )),
                    )
                    .map_err(failed)?;
                }
                for f in &skill.frames {
                    for (step, m) in f.m_curve.iter().enumerate() {
                        rec.set_duration_secs(timeline, skill.time_of(n, step));
                        rec.log(
                            format!("plots/{episode}/{}/M/{}", arm.arm, f.name),
                            &rerun::Scalars::single(*m),
                        )
                        .map_err(failed)?;
                    }
                    for t in [start, end] {
                        rec.set_duration_secs(timeline, t);
                        rec.log(
                            format!("plots/{episode}/{}/omega/{}", arm.arm, f.name),
                            &rerun::Scalars::single(f.omega),
                        )
                        .map_err(failed)?;
                    }
                }
                rec.set_duration_secs(timeline, end);
                for f in skill.frames.iter().filter(|f| f.linked()) {
                    rec.log(
                        log.as_str(),
                        &rerun::TextLog::new(format!("link ends: {}", f.name)),
                    )
                    .map_err(failed)?;
                }
            }
        }
        for pic in cameras.get(n).map(Vec::as_slice).unwrap_or(&[]) {
            rec.set_duration_secs(timeline, pic.t);
            let entity = format!("world/{episode}/cameras/{}", pic.camera);
            match pic.pixels {
                Pixels::Rgb8 {
                    width,
                    height,
                    ref data,
                } => rec.log(
                    entity,
                    &rerun::Image::from_rgb24(data.clone(), [width, height]),
                ),
                Pixels::Mono8 {
                    width,
                    height,
                    ref data,
                } => rec.log(
                    entity,
                    &rerun::Image::from_l8(data.clone(), [width, height]),
                ),
                Pixels::Encoded(ref bytes) => rec.log(
                    entity,
                    &rerun::EncodedImage::from_file_contents(bytes.clone()),
                ),
            }
            .map_err(failed)?;
        }
        rec.disable_timeline(timeline);
    }
    Ok(())
}
