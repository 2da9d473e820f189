//! What the studio's kittest tests share: the real `Studio` in a harness, and stepping it
//! until its background work is done.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use dynamac_studio::{Screen, Studio, StudioOptions};
use egui_kittest::Harness;

/// The studio at 1400 × 900 on wgpu, opening `dataset`, showing `screen`.
pub fn studio(dataset: Option<PathBuf>, screen: Screen) -> Harness<'static, Studio> {
    Harness::builder()
        .with_size([1400.0, 900.0])
        .wgpu()
        .build_eframe(move |cc| {
            Studio::new(
                &cc.egui_ctx,
                StudioOptions {
                    dataset,
                    recent_file: None,
                    seed: 0,
                    screen: Some(screen),
                },
            )
        })
}

/// Steps the window until its background work is done (at most `limit`).
pub fn settle(h: &mut Harness<'_, Studio>, limit: Duration) {
    let t0 = Instant::now();
    loop {
        h.step();
        if !h.state().busy() {
            break;
        }
        assert!(t0.elapsed() < limit, "still busy after {limit:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
    h.run_steps(3);
}
