//! A small 3D view drawn with egui's painter: end-effectors as triads with their gripper
//! opening, objects as triads with their names, paths as polylines, a floor grid. Drag to
//! orbit, scroll to zoom, double-click to reset.
//!
//! Why not a 3D engine: the view has to show where things are and how they are turned, on any
//! machine that runs the window (software GL included), at no extra build cost.

use dynamac_core::Pose;
use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};
use nalgebra::{Point3, Vector3};

/// An orbit camera around a target point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Azimuth, radians.
    pub yaw: f32,
    /// Elevation, radians.
    pub pitch: f32,
    /// Metres shown across the shorter side of the view.
    pub span: f32,
    /// Point looked at.
    pub target: [f32; 3],
    /// Follow the scene (look at the middle of what is shown) until the person moves the view.
    pub auto: bool,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            yaw: -2.2,
            pitch: 0.55,
            span: 0.9,
            target: [0.45, 0.0, 0.1],
            auto: true,
        }
    }
}

/// An end-effector to draw.
#[derive(Debug, Clone)]
pub struct Gripper {
    /// Arm name.
    pub name: String,
    /// Pose.
    pub pose: Pose,
    /// Opening, metres.
    pub opening: f64,
    /// Colour.
    pub color: Color32,
}

/// What the view shows.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// End-effectors.
    pub grippers: Vec<Gripper>,
    /// Object frames by name.
    pub frames: Vec<(String, Pose)>,
    /// Paths (e.g. a demo's end-effector track) with their colour.
    pub paths: Vec<(Vec<Point3<f64>>, Color32)>,
    /// A marker (e.g. a teleoperation target).
    pub marker: Option<(Pose, String)>,
}

impl Camera {
    fn basis(&self) -> (Vector3<f32>, Vector3<f32>, Vector3<f32>) {
        let (cy, sy, cp, sp) = (
            self.yaw.cos(),
            self.yaw.sin(),
            self.pitch.cos(),
            self.pitch.sin(),
        );
        // Direction from the target to the eye.
        let back = Vector3::new(cp * cy, cp * sy, sp);
        let right = Vector3::new(-sy, cy, 0.0);
        let up = back.cross(&right);
        (right, up, back)
    }

    /// Screen position of a world point in `rect` (orthographic).
    pub fn project(&self, rect: Rect, p: &Point3<f64>) -> Pos2 {
        let (right, up, _) = self.basis();
        let d = Vector3::new(
            p.x as f32 - self.target[0],
            p.y as f32 - self.target[1],
            p.z as f32 - self.target[2],
        );
        let scale = rect.width().min(rect.height()) / self.span.max(1e-3);
        rect.center() + Vec2::new(d.dot(&right) * scale, -d.dot(&up) * scale)
    }

    /// The world vector a screen drag of `delta` pixels means in the plane of the view.
    pub fn unproject_delta(&self, rect: Rect, delta: Vec2) -> Vector3<f64> {
        let (right, up, _) = self.basis();
        let scale = rect.width().min(rect.height()) / self.span.max(1e-3);
        let v = right * (delta.x / scale) - up * (delta.y / scale);
        Vector3::new(v.x as f64, v.y as f64, v.z as f64)
    }
}

const AXES: [Color32; 3] = [
    Color32::from_rgb(220, 60, 60),
    Color32::from_rgb(60, 180, 60),
    Color32::from_rgb(70, 110, 230),
];

fn triad(painter: &egui::Painter, cam: &Camera, rect: Rect, pose: &Pose, len: f64, width: f32) {
    let o = Point3::from(pose.translation.vector);
    let so = cam.project(rect, &o);
    for (i, c) in AXES.iter().enumerate() {
        let mut axis = Vector3::zeros();
        axis[i] = len;
        let tip = o + pose.rotation * axis;
        painter.line_segment([so, cam.project(rect, &tip)], Stroke::new(width, *c));
    }
}

/// Shows the scene; `drag_plane` receives world-space drags made with Shift held (the
/// gizmo of teleoperation) instead of orbiting.
pub fn show(
    ui: &mut egui::Ui,
    scene: &Scene,
    cam: &mut Camera,
    size: Vec2,
    mut drag_plane: Option<&mut dyn FnMut(Vector3<f64>)>,
) -> egui::Response {
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
    let response = response.on_hover_text(
        "Drag to orbit, scroll to zoom, double-click to reset the view.\nShift-drag moves the teleoperation target (Teleoperate screen).",
    );
    let shift = ui.input(|i| i.modifiers.shift);
    if cam.auto {
        let pts: Vec<[f64; 3]> = scene
            .grippers
            .iter()
            .map(|g| g.pose.translation.vector.into())
            .chain(scene.frames.iter().map(|f| f.1.translation.vector.into()))
            .collect();
        if !pts.is_empty() {
            let n = pts.len() as f64;
            for k in 0..3 {
                cam.target[k] = (pts.iter().map(|p| p[k]).sum::<f64>() / n) as f32;
            }
        }
    }
    if response.dragged() && !(shift && drag_plane.is_some()) {
        cam.auto = false;
    }
    if response.dragged() {
        let d = response.drag_delta();
        match drag_plane.as_mut() {
            Some(f) if shift => f(cam.unproject_delta(rect, d)),
            _ => {
                cam.yaw -= d.x * 0.01;
                cam.pitch = (cam.pitch + d.y * 0.01).clamp(-1.5, 1.5);
            }
        }
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            cam.auto = false;
            cam.span = (cam.span * (-scroll * 0.002).exp()).clamp(0.1, 10.0);
        }
    }
    if response.double_clicked() {
        *cam = Camera::default();
    }
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
    // Floor grid, 10 cm.
    let grid = Stroke::new(1.0, ui.visuals().weak_text_color().gamma_multiply(0.35));
    for i in -5..=10 {
        let x = i as f64 * 0.1;
        painter.line_segment(
            [
                cam.project(rect, &Point3::new(x, -0.6, 0.0)),
                cam.project(rect, &Point3::new(x, 0.6, 0.0)),
            ],
            grid,
        );
    }
    for j in -6..=6 {
        let y = j as f64 * 0.1;
        painter.line_segment(
            [
                cam.project(rect, &Point3::new(-0.5, y, 0.0)),
                cam.project(rect, &Point3::new(1.0, y, 0.0)),
            ],
            grid,
        );
    }
    triad(&painter, cam, rect, &Pose::identity(), 0.15, 2.0);
    for (path, color) in &scene.paths {
        let pts: Vec<Pos2> = path.iter().map(|p| cam.project(rect, p)).collect();
        painter.add(egui::Shape::line(
            pts,
            Stroke::new(1.5, color.gamma_multiply(0.8)),
        ));
    }
    let text = ui.visuals().text_color();
    // Labels are placed after every shape, each clear of those before it: a tray held by
    // both hands had its name printed over the grippers' (lift_tray).
    let mut labels = Labels::default();
    labels.add(
        cam.project(rect, &Point3::origin()) + Vec2::new(4.0, 4.0),
        egui::Align2::LEFT_TOP,
        "world".into(),
        ui.visuals().weak_text_color(),
    );
    for (name, pose) in &scene.frames {
        triad(&painter, cam, rect, pose, 0.06, 2.0);
        labels.add(
            cam.project(rect, &Point3::from(pose.translation.vector)) + Vec2::new(6.0, -6.0),
            egui::Align2::LEFT_BOTTOM,
            name.clone(),
            text,
        );
    }
    for g in &scene.grippers {
        triad(&painter, cam, rect, &g.pose, 0.08, 2.5);
        // Two fingers along the tool's y axis, opening apart, 5 cm long along z.
        let half = (g.opening * 0.5).max(0.003);
        for s in [-1.0, 1.0] {
            let base = g.pose * Point3::new(0.0, s * half, -0.02);
            let tip = g.pose * Point3::new(0.0, s * half, 0.03);
            painter.line_segment(
                [cam.project(rect, &base), cam.project(rect, &tip)],
                Stroke::new(4.0, g.color),
            );
        }
        labels.add(
            cam.project(rect, &Point3::from(g.pose.translation.vector)) + Vec2::new(8.0, 8.0),
            egui::Align2::LEFT_TOP,
            format!("{} ({:.0} mm)", g.name, g.opening * 1000.0),
            g.color,
        );
    }
    if let Some((pose, label)) = &scene.marker {
        let c = cam.project(rect, &Point3::from(pose.translation.vector));
        painter.circle_stroke(c, 7.0, Stroke::new(2.0, Color32::from_rgb(240, 180, 40)));
        labels.add(
            c + Vec2::new(9.0, -9.0),
            egui::Align2::LEFT_BOTTOM,
            label.clone(),
            Color32::from_rgb(240, 180, 40),
        );
    }
    labels.paint(&painter, ui.visuals().extreme_bg_color);
    response
}

/// Text labels of the 3D view, painted so that none covers another, each on a plate of the
/// view's background so the lines under it (a gripper's axes, a path) do not cross the text.
#[derive(Default)]
struct Labels {
    items: Vec<(Pos2, egui::Align2, String, Color32)>,
}

impl Labels {
    fn add(&mut self, at: Pos2, align: egui::Align2, text: String, color: Color32) {
        self.items.push((at, align, text, color));
    }

    /// Paints each label where it was asked for, or moved down, a line at a time, until it
    /// clears every label already painted (at most eight lines).
    fn paint(self, painter: &egui::Painter, background: Color32) {
        let mut placed: Vec<Rect> = Vec::new();
        for (at, align, text, color) in self.items {
            let galley = painter.layout_no_wrap(text, egui::FontId::proportional(12.0), color);
            let mut r = align.anchor_size(at, galley.size());
            for _ in 0..8 {
                match placed.iter().find(|p| p.intersects(r)) {
                    Some(p) => r = r.translate(Vec2::new(0.0, p.bottom() - r.top() + 1.0)),
                    None => break,
                }
            }
            placed.push(r);
            painter.rect_filled(r.expand(1.0), 2.0, background.gamma_multiply(0.85));
            painter.galley(r.min, galley, color);
        }
    }
}
