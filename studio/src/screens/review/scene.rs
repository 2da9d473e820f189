//! The Review screen's 3D view: every arm and object of the demo under the cursor.

use nalgebra::Point3;

use super::ReviewState;
use crate::app::arm_color;
use crate::context::StudioContext;
use crate::view3d::{Gripper, Scene};

impl ReviewState {
    pub(super) fn scene_at_cursor(&self, ctx: &StudioContext) -> Scene {
        let mut scene = Scene::default();
        let Some(o) = &ctx.open else { return scene };
        let Some(d) = o.loaded.dataset.demos.get(self.demo) else {
            return scene;
        };
        // Loaded demos are resampled: their time is the review's.
        let t = self.cursor_t;
        for (name, a) in &d.arms {
            scene.grippers.push(Gripper {
                name: name.clone(),
                pose: a.ee.sample(t),
                opening: a.gripper.sample(t),
                color: arm_color(name),
            });
            let step = (a.ee.poses.len() / 300).max(1);
            scene.paths.push((
                a.ee.poses
                    .iter()
                    .step_by(step)
                    .map(|p| Point3::from(p.translation.vector))
                    .collect(),
                arm_color(name),
            ));
        }
        for (name, f) in &d.frames {
            scene.frames.push((name.clone(), f.sample(t)));
        }
        scene
    }
}
