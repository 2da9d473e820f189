//! What the studio's kittest tests share: the real `Studio` in a harness, and stepping it
//! until its background work is done.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use dynamac_studio::{Studio, StudioOptions, Tab};
use egui_kittest::Harness;

/// The studio at 1400 × 900 on wgpu, opening `dataset`, showing `screen`.
pub fn studio(dataset: Option<PathBuf>, screen: Tab) -> Harness<'static, Studio> {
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

/// Steps the window in real time for `d` (the sim robot runs on the wall clock).
pub fn step_for(h: &mut Harness<'_, Studio>, d: Duration) {
    let t0 = Instant::now();
    while t0.elapsed() < d {
        h.step();
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Steps the window until `done` holds, failing with the status log after `limit`.
pub fn step_until(
    h: &mut Harness<'_, Studio>,
    limit: Duration,
    mut done: impl FnMut(&Studio) -> bool,
) {
    let t0 = Instant::now();
    loop {
        h.step();
        if done(h.state()) {
            return;
        }
        assert!(
            t0.elapsed() < limit,
            "not done after {limit:?}: {:?}",
            h.state().ctx.messages
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The sim robot's latest snapshot (the test connected it).
pub fn snapshot(h: &Harness<'_, Studio>) -> dynamac_workflows::sim_session::Snapshot {
    h.state()
        .ctx
        .recording
        .sim
        .as_ref()
        .expect("the sim robot is connected")
        .snapshot()
}
