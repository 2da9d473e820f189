//! The real studio window: `dynamac studio DATASET` under Xvfb with eframe's glow renderer
//! (Mesa's software GL), which writes a screenshot of its second frame and exits.
#![cfg(feature = "gui")]

use std::path::PathBuf;
use std::process::Command;

use dynamac_sim::DemoOptions;

fn dynamac_bin() -> PathBuf {
    dynamac_e2e::dynamac_bin("studio", "gui")
}

#[test]
fn the_window_opens_under_xvfb_and_draws_the_datasets_screen() {
    let has_xvfb = Command::new("xvfb-run").arg("--help").output().is_ok();
    assert!(
        has_xvfb,
        "xvfb-run is missing: .ci/run installs xvfb and xauth"
    );
    let tmp = tempfile::tempdir().expect("tmp");
    let ds = tmp.path().join("handover");
    let task = dynamac_sim::task("handover").expect("task");
    dynamac_workflows::sim_data::simulate_dataset(
        &ds,
        task.as_ref(),
        3,
        0,
        &DemoOptions::default(),
    )
    .expect("dataset");
    let shot = tmp.path().join("window.png");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1400x900x24"])
        .arg(dynamac_bin())
        .args(["studio", "--screen", "datasets"])
        .arg(&ds)
        .env("EFRAME_SCREENSHOT_TO", &shot)
        .env("XDG_CONFIG_HOME", tmp.path())
        .env("LIBGL_ALWAYS_SOFTWARE", "1")
        .output()
        .expect("xvfb-run");
    assert!(
        out.status.success(),
        "the studio failed under Xvfb: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).expect("a PNG screenshot").to_rgba8();
    assert_eq!(
        (img.width(), img.height()),
        (1400, 900),
        "the window's size"
    );
    let mut colours = std::collections::HashSet::new();
    for p in img.pixels().step_by(5) {
        colours.insert(p.0);
    }
    assert!(
        colours.len() > 20,
        "only {} colours: nothing drawn?",
        colours.len()
    );
    // The tab bar is drawn on the panel colour, not left black.
    let top = img.get_pixel(700, 3).0;
    assert!(
        top[..3].iter().any(|&c| c > 10),
        "top bar is black: {top:?}"
    );
}
