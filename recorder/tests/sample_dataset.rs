//! Regression: `assets/sample/` (five handover episodes written by an earlier recorder, see
//! its README) must keep reading to the same demonstrations. A reader or format change that
//! breaks files already on users' disks fails here, with the numbers that changed.
//!
//! The expected values are the generator's output (`examples/make_sample.rs`) when the files
//! were made; they are *not* recomputed from the sim, whose expert may change.

use std::path::{Path, PathBuf};

use dynamac_recorder::{DatasetDir, read_episode};

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/sample")
}

fn close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= 1e-12, "{what}: {a:?} vs {b:?}");
    }
}

/// (file, messages, end of span s, samples per track, left first/last position, right last
/// position, right last gripper, cube first position)
type Expected = (
    &'static str,
    u64,
    f64,
    usize,
    [f64; 3],
    [f64; 3],
    [f64; 3],
    f64,
    [f64; 3],
);

const EXPECTED: [Expected; 5] = [
    (
        "0000.mcap",
        460,
        9.1,
        92,
        [0.4, 0.3, 0.35],
        [
            0.49329425955628836,
            0.061808482605888726,
            0.44103042399382447,
        ],
        [
            0.4914407599621115,
            -0.15926710502453734,
            0.46310882149628224,
        ],
        0.05,
        [0.5547239124516008, 0.14790833935455733, 0.025],
    ),
    (
        "0001.mcap",
        480,
        9.5,
        96,
        [0.4, 0.3, 0.35],
        [0.5221285006455821, 0.03852972681721916, 0.4465668342525036],
        [
            0.5190023688267852,
            -0.18626662355331683,
            0.46481380451034476,
        ],
        0.05,
        [0.554309299784171, 0.2522962572384326, 0.025],
    ),
    (
        "0002.mcap",
        470,
        9.3,
        94,
        [0.4, 0.3, 0.35],
        [0.4435839160972007, 0.10590957982867462, 0.48126537193035795],
        [0.44838324222016324, -0.1163569932204148, 0.5022257979375127],
        0.05,
        [0.43634624137303324, 0.12654458749071848, 0.025],
    ),
    (
        "0003.mcap",
        460,
        9.05,
        92,
        [0.4, 0.3, 0.35],
        [0.455302863159745, 0.10523020979431412, 0.49099235501356614],
        [
            0.45612746641604374,
            -0.11455498338958725,
            0.5076369148100253,
        ],
        0.05,
        [0.3475696101104076, 0.15609344651543938, 0.025],
    ),
    (
        "0004.mcap",
        515,
        10.2,
        103,
        [0.4, 0.3, 0.35],
        [0.5991350580167479, 0.05996389027951023, 0.4716467141381685],
        [0.6017984621330205, -0.15537743838753115, 0.4894722359813891],
        0.05,
        [0.45559377642667404, 0.37350160288259143, 0.025],
    ),
];

#[test]
fn sample_dataset_reads_as_it_did_when_written() {
    // Opened from a copy: opening creates missing sub-folders, and tests must not write
    // into the source tree.
    let tmp = tempfile::tempdir().expect("tmp");
    let copy = tmp.path().join("sample");
    std::fs::create_dir_all(copy.join("episodes")).expect("mkdir");
    std::fs::copy(sample().join("dataset.toml"), copy.join("dataset.toml")).expect("copy toml");
    for (file, ..) in EXPECTED {
        std::fs::copy(
            sample().join("episodes").join(file),
            copy.join("episodes").join(file),
        )
        .expect("copy episode");
    }
    let ds = DatasetDir::open(&copy).expect("open sample dataset");
    let cfg = ds.config();
    assert_eq!(cfg.task, "handover");
    assert_eq!(cfg.rate_hz, 20.0);
    assert_eq!(cfg.arms, vec!["left", "right"]);
    assert_eq!(cfg.frames, vec!["cube"]);
    assert_eq!(
        cfg.topics.arms["left"].ee_pose,
        "/left/franka_robot_state_broadcaster/current_pose"
    );
    assert_eq!(ds.episodes().len(), 5);
    let demos = ds.load_demonstrations().expect("load all");
    assert_eq!(demos.len(), 5);

    for (i, (file, messages, end, n, left0, left_last, right_last, grip_last, cube0)) in
        EXPECTED.into_iter().enumerate()
    {
        let entry = &ds.episodes()[i];
        assert_eq!(entry.file, file);
        assert_eq!(entry.messages, messages, "{file}: messages in dataset.toml");
        assert_eq!(entry.operator, "dynamac-sim expert");
        assert_eq!(
            entry.start_wall_time_ns,
            1_700_000_000_000_000_000 + i as i64 * 60_000_000_000
        );

        let ep = read_episode(&sample().join("episodes").join(file)).expect("read");
        assert!(ep.report.complete, "{file}: {:?}", ep.report);
        assert!(ep.report.warnings.is_empty(), "{file}: {:?}", ep.report);
        assert_eq!(ep.status.as_deref(), Some("complete"));
        assert_eq!(ep.report.messages_total, messages as usize, "{file}");
        assert_eq!(ep.report.messages_used, messages as usize, "{file}");
        let meta = ep.meta.as_ref().expect("metadata");
        assert_eq!(meta.task, "handover");
        assert!(meta.recorder_version.starts_with("dynamac-recorder "));
        let d = &ep.demo;
        assert_eq!(
            d.arms.keys().collect::<Vec<_>>(),
            vec!["left", "right"],
            "{file}"
        );
        assert_eq!(d.frames.keys().collect::<Vec<_>>(), vec!["cube"], "{file}");
        let (lo, hi) = d.common_span();
        assert!(
            lo.abs() < 1e-9 && (hi - end).abs() < 1e-9,
            "{file}: span {lo}..{hi}"
        );
        for (arm, a) in &d.arms {
            assert_eq!(a.ee.poses.len(), n, "{file} {arm}: pose samples");
            assert_eq!(a.gripper.v.len(), n, "{file} {arm}: gripper samples");
            assert!((a.ee.t[1] - 0.1).abs() < 1e-9, "{file} {arm}: 10 Hz");
            assert!((a.gripper.v[0] - 0.08).abs() < 1e-12, "{file} {arm}: open");
            // Both arms start pointing down: quaternion (x, y, z, w) = (1, 0, 0, ~0).
            close(
                a.ee.poses[0].rotation.coords.as_slice(),
                &[1.0, 0.0, 0.0, 6.123233995736766e-17],
                &format!("{file} {arm}: first orientation"),
            );
        }
        let left = &d.arms["left"];
        let right = &d.arms["right"];
        close(
            left.ee.poses[0].translation.vector.as_slice(),
            &left0,
            &format!("{file}: left first position"),
        );
        close(
            left.ee.poses[n - 1].translation.vector.as_slice(),
            &left_last,
            &format!("{file}: left last position"),
        );
        close(
            right.ee.poses[n - 1].translation.vector.as_slice(),
            &right_last,
            &format!("{file}: right last position"),
        );
        assert!(
            (right.gripper.v[n - 1] - grip_last).abs() < 1e-12,
            "{file}: right gripper closed on the cube"
        );
        let cube = &d.frames["cube"];
        assert_eq!(cube.poses.len(), n);
        close(
            cube.poses[0].translation.vector.as_slice(),
            &cube0,
            &format!("{file}: cube first position"),
        );
        // The same demonstration through the dataset API.
        assert_eq!(demos[i].1.arms["left"].ee.poses.len(), n);
    }
}
