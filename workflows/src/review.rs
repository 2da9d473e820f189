//! Reviewing a dataset: train it as `train` would and arrange what training decided for a
//! person (table, figures), scored against the simulator's ground truth where the episodes
//! carry one.

use std::path::Path;

use dynamac_annotator::figures::{self, Written};
use dynamac_annotator::review::Review;
use dynamac_core::Control;
use dynamac_trainer::TrainReport;

use crate::dataset::Loaded;
use crate::training::TrainOptions;
use crate::{Error, Result};

/// Reviews a loaded dataset under `options` (the same configuration `train` would use).
pub fn review(
    loaded: &Loaded,
    options: &TrainOptions,
    control: Control<'_>,
) -> Result<(Review, TrainReport)> {
    let cfg = options.config_for(loaded.dataset.rate_hz);
    crate::training::check_rate(loaded, &cfg)?;
    let (mut review, report) = dynamac_annotator::review(
        &loaded.dataset,
        &loaded.episodes,
        &loaded.overrides,
        &cfg,
        control,
    )
    .map_err(|e| loaded.explain(e))?;
    review.excluded = loaded.excluded();
    Ok((review, report))
}

/// Writes the review's figures (Fig. 3 per arm, Fig. 5) as PNG and SVG into `dir`.
pub fn write_figures(review: &Review, dir: &Path) -> Result<Vec<Written>> {
    figures::write_all(review, dir).map_err(|e| Error::Figure(Box::new(e)))
}

/// Writes the review as a rerun recording (feature `rerun`): every demo of the dataset on its
/// own timeline with poses, paths, gripper, `M_t`, ω and skill and link events.
#[cfg(feature = "rerun")]
pub fn write_rrd(loaded: &Loaded, review: &Review, path: &Path) -> Result<()> {
    let resampled = dynamac_core::Dataset {
        rate_hz: review.rate_hz,
        ..loaded.dataset.clone()
    }
    .resampled()
    .map_err(|source| {
        loaded.explain(dynamac_trainer::TrainError::Resample {
            rate_hz: review.rate_hz,
            source,
        })
    })?;
    let has_cameras = !loaded.dir.config().topics.cameras.is_empty();
    let mut cameras = Vec::with_capacity(loaded.episodes.len());
    for (episode, span) in loaded.episodes.iter().zip(&loaded.raw_spans) {
        cameras.push(if has_cameras {
            camera_pictures(&loaded.dir.episodes_dir().join(episode), span.0)?
        } else {
            Vec::new()
        });
    }
    dynamac_annotator::recording::write_rrd(review, &resampled.demos, &cameras, path)
        .map_err(|e| Error::Recording(Box::new(e)))
}

/// An episode's camera frames on its resampled time axis (which starts at `start`, the
/// demo's first common sample), for the studio and rerun. Raw frames other than `rgb8`,
/// `bgr8` and `mono8` are left out (both show those three directly; say so rather than guess
/// at a conversion); compressed frames stay encoded.
pub fn camera_pictures(
    path: &Path,
    start: f64,
) -> Result<Vec<dynamac_annotator::pictures::Picture>> {
    use dynamac_annotator::pictures::{Picture, Pixels};
    use dynamac_recorder::CameraImage;
    let (_, frames) = dynamac_recorder::read_episode_with_cameras(path)?;
    let mut skipped = 0usize;
    let mut out = Vec::with_capacity(frames.len());
    for f in frames {
        let pixels = match f.image {
            CameraImage::Compressed(c) => Pixels::Encoded(c.data),
            CameraImage::Raw(i) => match i.encoding.as_str() {
                "rgb8" => Pixels::Rgb8 {
                    width: i.width,
                    height: i.height,
                    data: i.data,
                },
                "bgr8" => Pixels::Rgb8 {
                    width: i.width,
                    height: i.height,
                    data: i
                        .data
                        .chunks_exact(3)
                        .flat_map(|p| [p[2], p[1], p[0]])
                        .collect(),
                },
                "mono8" => Pixels::Mono8 {
                    width: i.width,
                    height: i.height,
                    data: i.data,
                },
                _ => {
                    skipped += 1;
                    continue;
                }
            },
        };
        out.push(Picture {
            camera: f.camera,
            t: f.t - start,
            pixels,
        });
    }
    if skipped > 0 {
        tracing::warn!(path = %path.display(), skipped, "camera frames of an encoding other than rgb8, bgr8 or mono8 are left out");
    }
    Ok(out)
}

/// Opens a recording in an installed rerun viewer (`rerun` on `PATH`, e.g. from PyPI's
/// `rerun-sdk`) without waiting for it.
pub fn spawn_viewer(path: &Path) -> Result<()> {
    std::process::Command::new("rerun")
        .arg(path)
        .stdin(std::process::Stdio::null())
        .spawn()
        .map(drop)
        .map_err(|e| Error::Invalid {
            field: "spawn",
            problem: format!(
                "could not start the rerun viewer ({e}); install it with `pip install rerun-sdk==0.36.*` and open {} with `rerun`",
                path.display()
            ),
        })
}
