//! Camera frames as LeRobot videos: per camera one MP4 of every episode's frames in order,
//! encoded as lerobot 0.4 encodes (`libsvtav1`, `yuv420p`, a key frame every 2 frames,
//! CRF 30) by the `ffmpeg` on `PATH`, and the per-channel statistics LeRobot computes from
//! a sample of the frames.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use dynamac_annotator::pictures::{Picture, Pixels};

use super::stats::FeatureStats;
use crate::{Error, Result};

/// LeRobot's codec.
pub const CODEC: &str = "libsvtav1";
/// The smallest width and height SVT-AV1 encodes (Debian 12's 1.4: "Source Height must be at
/// least 64").
pub const MIN_SIDE: u32 = 64;

fn export_error(path: &Path, problem: String) -> Error {
    Error::Export {
        path: path.to_path_buf(),
        problem,
    }
}

/// Checks that `ffmpeg` is on `PATH` and has LeRobot's encoder, before anything is written.
pub fn check_encoder(out: &Path) -> Result<()> {
    let listed = Command::new("ffmpeg")
        .args(["-hide_banner", "-encoders"])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| {
            export_error(
                out,
                format!(
                    "the episodes have cameras, and their videos need `ffmpeg` on PATH ({e}): \
                     install it (Debian: apt install ffmpeg) or export with --no-video"
                ),
            )
        })?;
    let text = String::from_utf8_lossy(&listed.stdout);
    if !text.split_whitespace().any(|w| w == CODEC) {
        return Err(export_error(
            out,
            format!(
                "this ffmpeg has no {CODEC} encoder, which LeRobot's videos use: install an \
                 ffmpeg built with SVT-AV1 (Debian 12's has it) or export with --no-video"
            ),
        ));
    }
    Ok(())
}

/// A frame as 8-bit RGB.
#[derive(Debug, Clone, PartialEq)]
pub struct Rgb {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width × height × 3` bytes.
    pub data: Vec<u8>,
}

/// A picture as RGB (grey repeated; JPEG and PNG decoded).
pub fn to_rgb(p: &Picture, episode: &str) -> Result<Rgb> {
    match &p.pixels {
        Pixels::Rgb8 {
            width,
            height,
            data,
        } => Ok(Rgb {
            width: *width,
            height: *height,
            data: data.clone(),
        }),
        Pixels::Mono8 {
            width,
            height,
            data,
        } => Ok(Rgb {
            width: *width,
            height: *height,
            data: data.iter().flat_map(|v| [*v, *v, *v]).collect(),
        }),
        Pixels::Encoded(bytes) => {
            let img = image::load_from_memory(bytes).map_err(|e| {
                export_error(
                    Path::new(episode),
                    format!(
                        "camera {}: a frame at {:.3} s does not decode: {e}",
                        p.camera, p.t
                    ),
                )
            })?;
            let rgb = img.to_rgb8();
            Ok(Rgb {
                width: rgb.width(),
                height: rgb.height(),
                data: rgb.into_raw(),
            })
        }
    }
}

/// Per exported frame of an episode (`n` frames at `fps`), the index into `times` of the
/// camera frame shown then: the newest at or before the frame's time, or the first when the
/// camera had not started yet.
pub fn frame_choice(times: &[f64], n: usize, fps: u32) -> Vec<usize> {
    let mut out = Vec::with_capacity(n);
    let mut k = 0usize;
    for i in 0..n {
        let t = i as f64 / f64::from(fps) + 1e-9;
        while k + 1 < times.len() && times[k + 1] <= t {
            k += 1;
        }
        out.push(k);
    }
    out
}

/// LeRobot's `sample_indices`: which frames of an episode of `n` its image statistics read.
pub fn sample_indices(n: usize) -> Vec<usize> {
    let wanted = if n < 100 {
        n
    } else {
        ((n as f64).powf(0.75) as usize).clamp(100, 10_000)
    };
    if wanted <= 1 {
        return vec![0; wanted.min(n)];
    }
    (0..wanted)
        .map(|i| {
            let x = i as f64 * (n - 1) as f64 / (wanted - 1) as f64;
            // numpy rounds half to even.
            let r = x.round();
            if (x - x.trunc() - 0.5).abs() < 1e-12 && r as usize % 2 == 1 {
                (r - 1.0) as usize
            } else {
                r as usize
            }
        })
        .collect()
}

/// Per-channel statistics of an episode's frames, as LeRobot computes them for a camera: on
/// [`sample_indices`] of them, each taken every `k`-th pixel when its larger side is 300 px
/// or more (`k` = that side / 150), scaled to [0, 1].
pub fn episode_stats(frames: &[&Rgb]) -> FeatureStats {
    let picks = sample_indices(frames.len());
    let mut values = Vec::new();
    for &i in &picks {
        let f = frames[i];
        let (w, h) = (f.width as usize, f.height as usize);
        let step = if w.max(h) < 300 {
            1
        } else if w > h {
            w / 150
        } else {
            h / 150
        };
        for y in (0..h).step_by(step) {
            for x in (0..w).step_by(step) {
                let p = (y * w + x) * 3;
                values.extend(f.data[p..p + 3].iter().map(|v| f64::from(*v)));
            }
        }
    }
    let mut s = FeatureStats::of(&values, 3, picks.len() as u64);
    let scale = |v: &mut Vec<f64>| v.iter_mut().for_each(|x| *x /= 255.0);
    scale(&mut s.min);
    scale(&mut s.max);
    scale(&mut s.mean);
    scale(&mut s.std);
    s.quantiles.iter_mut().for_each(scale);
    s
}

/// Encodes `frames` (all one size) at `fps` into `path` with LeRobot's settings.
pub fn encode<'a>(
    path: &Path,
    camera: &str,
    frames: impl Iterator<Item = &'a Rgb>,
    width: u32,
    height: u32,
    fps: u32,
) -> Result<()> {
    if width % 2 == 1 || height % 2 == 1 {
        return Err(export_error(
            path,
            format!(
                "camera {camera}: frames of {width}×{height} px; LeRobot's yuv420p video needs \
                 an even width and height (export with --no-video to leave the camera out)"
            ),
        ));
    }
    if width < MIN_SIDE || height < MIN_SIDE {
        return Err(export_error(
            path,
            format!(
                "camera {camera}: frames of {width}×{height} px; {CODEC} encodes frames of at \
                 least {MIN_SIDE}×{MIN_SIDE} px (export with --no-video to leave the camera out)"
            ),
        ));
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "creating the folder", e))?;
    }
    let mut child = Command::new("ffmpeg")
        .args([
            "-hide_banner",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
        ])
        .args([
            "-s",
            &format!("{width}x{height}"),
            "-r",
            &fps.to_string(),
            "-i",
            "-",
        ])
        .args([
            "-c:v", CODEC, "-pix_fmt", "yuv420p", "-g", "2", "-crf", "30", "-y",
        ])
        .arg(path)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| Error::io(path, "starting ffmpeg", e))?;
    let mut fed = Ok(());
    if let Some(mut stdin) = child.stdin.take() {
        for f in frames {
            if f.width != width || f.height != height {
                fed = Err(export_error(
                    path,
                    format!(
                        "camera {camera}: a frame of {}×{} px among frames of {width}×{height}",
                        f.width, f.height
                    ),
                ));
                break;
            }
            if let Err(e) = stdin.write_all(&f.data) {
                fed = Err(Error::io(path, "writing frames to ffmpeg", e));
                break;
            }
        }
    }
    let out = child
        .wait_with_output()
        .map_err(|e| Error::io(path, "waiting for ffmpeg", e))?;
    if !out.status.success() {
        return Err(export_error(
            path,
            format!(
                "ffmpeg failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        ));
    }
    fed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_frame_shows_the_newest_picture_taken_by_then() {
        let times = [0.05, 0.1, 0.35];
        assert_eq!(frame_choice(&times, 5, 10), [0, 1, 1, 1, 2]);
    }

    #[test]
    fn sampled_indices_follow_lerobot() {
        assert_eq!(sample_indices(5), [0, 1, 2, 3, 4]);
        let s = sample_indices(1000);
        assert_eq!(s.len(), 177);
        assert_eq!((s[0], s[176]), (0, 999));
    }
}
