//! The Review screen's camera frames: the frame nearest the cursor, per camera, read off the
//! UI thread.

use dynamac_annotator::pictures::Pixels;

use super::ReviewState;
use crate::context::StudioContext;
use crate::jobs::Job;

impl ReviewState {
    /// Reads the camera frames of the demo under the cursor (off the UI thread) when the
    /// dataset has cameras.
    pub(super) fn poll_pictures(&mut self, ctx: &mut StudioContext) {
        if let Some(job) = self.pictures_job.as_mut()
            && let Some(r) = job.poll()
        {
            self.pictures_job = None;
            match r {
                Ok(p) => self.pictures = Some(p),
                Err(e) => ctx.error(format!("camera frames: {e}")),
            }
        }
        let Some(o) = &ctx.open else { return };
        if o.loaded.dir.config().topics.cameras.is_empty() || self.pictures_job.is_some() {
            return;
        }
        let demo = self.demo;
        if self.pictures.as_ref().is_some_and(|p| p.0 == demo) {
            return;
        }
        let Some(episode) = o.loaded.episodes.get(demo) else {
            return;
        };
        let path = o.loaded.dir.episodes_dir().join(episode);
        let start = o.loaded.raw_spans.get(demo).map_or(0.0, |s| s.0);
        self.pictures_job = Some(Job::spawn(
            "reading camera frames",
            ctx.repaint(),
            move |_| {
                dynamac_workflows::review::camera_pictures(&path, start)
                    .map(|p| (demo, p))
                    .map_err(|e| e.to_string())
            },
        ));
    }

    /// The camera frame nearest the cursor, per camera.
    pub(super) fn camera_ui(&mut self, ui: &mut egui::Ui) {
        let Some((demo, pictures)) = &self.pictures else {
            if self.pictures_job.is_some() {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("reading camera frames…");
                });
            }
            return;
        };
        if *demo != self.demo || pictures.is_empty() {
            return;
        }
        let demo = *demo;
        let t = self.cursor_t;
        let mut cameras: Vec<&str> = pictures.iter().map(|p| p.camera.as_str()).collect();
        cameras.sort_unstable();
        cameras.dedup();
        let mut show: Vec<(usize, String)> = Vec::new();
        for cam in cameras {
            if let Some((i, _)) = pictures
                .iter()
                .enumerate()
                .filter(|(_, p)| p.camera == cam)
                .min_by(|a, b| (a.1.t - t).abs().total_cmp(&(b.1.t - t).abs()))
            {
                show.push((i, cam.to_string()));
            }
        }
        ui.separator();
        for (i, cam) in show {
            let p = &pictures[i];
            ui.label(format!(
                "camera {cam} · frame at {:.2} s (cursor {t:.2} s)",
                p.t
            ));
            let key = (demo, i);
            if self.texture.as_ref().map(|x| x.0) != Some(key) {
                match color_image(&p.pixels) {
                    Ok(img) => {
                        let tex = ui.ctx().load_texture(
                            format!("camera-{cam}"),
                            img,
                            egui::TextureOptions::LINEAR,
                        );
                        self.texture = Some(Shown(key, tex));
                    }
                    Err(e) => {
                        ui.colored_label(ui.visuals().error_fg_color, e);
                        continue;
                    }
                }
            }
            if let Some(Shown(_, tex)) = &self.texture {
                let size = tex.size_vec2();
                let w = ui.available_width().min(300.0);
                let scale = if size.x > 0.0 { w / size.x } else { 1.0 };
                ui.add(egui::Image::new((tex.id(), size * scale)))
                    .on_hover_text(format!("{cam}: {} × {} px", size.x, size.y));
            }
        }
    }
}

/// The camera frame on screen: (demo, frame index) and its texture.
pub(super) struct Shown((usize, usize), egui::TextureHandle);

impl std::fmt::Debug for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Shown").field(&self.0).finish()
    }
}

/// A picture as an egui image; a frame whose size does not match its bytes, or that does
/// not decode, is an error (never a panic).
fn color_image(p: &Pixels) -> Result<egui::ColorImage, String> {
    match p {
        Pixels::Rgb8 {
            width,
            height,
            data,
        } => {
            let size = [*width as usize, *height as usize];
            if data.len() != size[0] * size[1] * 3 {
                return Err(format!(
                    "rgb8 frame of {}×{} has {} bytes",
                    size[0],
                    size[1],
                    data.len()
                ));
            }
            Ok(egui::ColorImage::from_rgb(size, data))
        }
        Pixels::Mono8 {
            width,
            height,
            data,
        } => {
            let size = [*width as usize, *height as usize];
            if data.len() != size[0] * size[1] {
                return Err(format!(
                    "mono8 frame of {}×{} has {} bytes",
                    size[0],
                    size[1],
                    data.len()
                ));
            }
            Ok(egui::ColorImage::from_gray(size, data))
        }
        Pixels::Encoded(bytes) => {
            let img = image::load_from_memory(bytes)
                .map_err(|e| format!("compressed frame: {e}"))?
                .to_rgba8();
            let size = [img.width() as usize, img.height() as usize];
            Ok(egui::ColorImage::from_rgba_unmultiplied(size, img.as_raw()))
        }
    }
}
