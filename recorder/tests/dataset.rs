//! The dataset folder: layout, atomic updates, setup checks, loading.

mod common;

use dynamac_recorder::{DatasetConfig, DatasetDir, RecorderError, TopicMap, write_demonstration};

fn config() -> DatasetConfig {
    DatasetConfig::new("pour", 20.0, common::topic_map())
}

#[test]
fn record_add_reopen_and_load() {
    let dir = tempfile::tempdir().expect("tmp");
    let root = dir.path().join("pour-data");
    let mut ds = DatasetDir::create(&root, &config()).expect("create");
    for sub in ["episodes", "models", "discarded"] {
        assert!(root.join(sub).is_dir(), "{sub}/");
    }
    assert!(
        ds.annotations().expect("annotations").is_none(),
        "annotations.toml may be absent"
    );
    assert!(
        DatasetDir::create(&root, &config()).is_err(),
        "refuses to create twice"
    );

    let topics = ds.config().topics;
    let demo = common::demo(1.0, 200.0);
    let p0 = ds.next_episode_path();
    assert!(p0.ends_with("episodes/0000.mcap"));
    // Live path: start, write, finish, add.
    let mut w = ds
        .start_episode(&config(), &common::meta(&topics))
        .expect("start");
    assert!(w.partial_path().ends_with("episodes/0000.mcap.partial"));
    assert_eq!(
        ds.next_episode_path().file_name().expect("name"),
        "0001.mcap",
        "a partial reserves its number"
    );
    for (i, (t, p)) in demo.arms["left"]
        .ee
        .t
        .iter()
        .zip(&demo.arms["left"].ee.poses)
        .enumerate()
    {
        let ns = (t * 1e9) as i64 + 1_000;
        w.write_pose(&topics.arms["left"].ee_pose, ns as u64, ns, p)
            .expect("pose");
        if i % 10 == 0 {
            for arm in ["left", "right"] {
                let a = &topics.arms[arm];
                let g = a.gripper.as_deref().expect("the preset's gripper");
                w.write_joint_state(g, ns as u64, ns, &a.gripper_joints, &[0.01, 0.01])
                    .expect("js");
            }
            w.write_pose(&topics.arms["right"].ee_pose, ns as u64, ns, p)
                .expect("pose");
            w.write_pose("/objects/cup/pose", ns as u64, ns, p)
                .expect("cup");
            let tf = dynamac_recorder::msg::TfMessage {
                transforms: vec![dynamac_recorder::msg::TransformStamped {
                    header: dynamac_recorder::msg::Header::new(ns, "world"),
                    child_frame_id: "bowl".into(),
                    transform: dynamac_recorder::msg::RosPose::from_pose(p),
                }],
            };
            w.write_tf("/tf", ns as u64, &tf).expect("tf");
        }
    }
    let f0 = w.finish().expect("finish");
    let e0 = ds.add_episode(&f0).expect("add");
    assert_eq!(e0.file, "0000.mcap");
    assert_eq!(e0.operator, "ada");
    // Offline path: a demonstration written elsewhere is copied in.
    let outside = dir.path().join("elsewhere.mcap");
    write_demonstration(&outside, &demo, &topics, &common::meta(&topics)).expect("write");
    let e1 = ds.add_episode(&outside).expect("add outside");
    assert_eq!(e1.file, "0001.mcap");
    assert!(root.join("episodes/0001.mcap").exists());

    let ds = DatasetDir::open(&root).expect("reopen");
    assert_eq!(ds.episodes().len(), 2);
    assert_eq!(ds.config(), config());
    let demos = ds.load_demonstrations().expect("load");
    assert_eq!(demos.len(), 2);
    assert!(demos[0].0.ends_with("0000.mcap"));
    common::assert_demo_eq(&demo, &demos[1].1);
    let gripper = &demos[0].1.arms["left"].gripper;
    assert!(
        gripper.v.iter().all(|v| (v - 0.02).abs() < 1e-15),
        "opening = sum of finger joints"
    );
    let text = std::fs::read_to_string(root.join("dataset.toml")).expect("toml");
    assert!(
        text.contains("task = \"pour\"") && text.contains("[[episodes]]"),
        "{text}"
    );
    assert!(!root.join(".dataset.toml.tmp").exists());
}

#[test]
fn mismatched_setup_is_refused_with_the_difference_named() {
    let dir = tempfile::tempdir().expect("tmp");
    let ds = DatasetDir::create(dir.path(), &config()).expect("create");
    let topics = ds.config().topics;

    let mut other = config();
    other.rate_hz = 50.0;
    let e = ds
        .start_episode(&other, &common::meta(&topics))
        .expect_err("rate differs");
    assert!(matches!(e, RecorderError::SetupMismatch { .. }));
    assert!(e.to_string().contains("rate 20 Hz vs 50 Hz"), "{e}");

    let single = TopicMap::from_preset("franka-single", &[], &["cup"]).expect("preset");
    let e = ds
        .start_episode(
            &DatasetConfig::new("pour", 20.0, single.clone()),
            &common::meta(&single),
        )
        .expect_err("arms");
    assert!(
        e.to_string()
            .contains("arms [\"left\", \"right\"] vs [\"arm\"]"),
        "{e}"
    );

    let mut moved = config();
    moved.topics.objects.insert(
        "cup".into(),
        dynamac_recorder::ObjectSource::Pose {
            topic: "/mocap/cup".into(),
        },
    );
    let e = ds
        .start_episode(&moved, &common::meta(&topics))
        .expect_err("topic differs");
    assert!(e.to_string().contains("object cup source"), "{e}");
    assert!(
        !dir.path().join("episodes/0000.mcap.partial").exists(),
        "nothing written when refused"
    );
}

#[test]
fn adding_an_episode_of_another_setup_is_refused() {
    let dir = tempfile::tempdir().expect("tmp");
    let mut ds = DatasetDir::create(&dir.path().join("ds"), &config()).expect("create");
    let mut topics = common::topic_map();
    topics.objects.remove("bowl");
    let mut demo = common::demo(0.5, 100.0);
    demo.frames.remove("bowl");
    let p = dir.path().join("x.mcap");
    write_demonstration(&p, &demo, &topics, &common::meta(&topics)).expect("write");
    let e = ds.add_episode(&p).expect_err("frames differ");
    assert!(e.to_string().contains("object bowl missing"), "{e}");
    assert!(ds.episodes().is_empty());
}

#[test]
fn open_reports_a_broken_dataset_toml_by_path() {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("dataset.toml"), "task = 3\n").expect("write");
    let e = DatasetDir::open(dir.path()).expect_err("broken");
    assert!(e.to_string().contains("dataset.toml"), "{e}");
}

/// Opening reads episodes resampled, in parallel, and keeps a copy in `cache/` that the next
/// open reads instead: the same demonstrations to the bit, and a cache that is damaged (or
/// made from another file) is a miss, never an error.
#[test]
fn resampled_episodes_are_cached_exactly_and_a_bad_cache_is_a_miss() {
    let dir = tempfile::tempdir().expect("tmp");
    let root = dir.path().join("pour-data");
    let mut ds = DatasetDir::create(&root, &config()).expect("create");
    let topics = ds.config().topics;
    for len in [1.0, 1.3] {
        ds.add_demonstration(&common::demo(len, 200.0), &common::meta(&topics))
            .expect("add");
    }
    let cache = ds.cache_path("0000.mcap", 20.0);
    assert!(
        cache.exists(),
        "adding an episode writes its copy: {}",
        cache.display()
    );
    std::fs::remove_dir_all(root.join("cache")).expect("drop the cache");
    let fresh = ds.load_resampled(20.0).expect("decode");
    assert_eq!(fresh.len(), 2);
    assert!(cache.exists(), "{} written again", cache.display());
    let cached = ds.load_resampled(20.0).expect("from the cache");
    assert_eq!(cached, fresh, "the cached copy is bit-identical");
    let full = ds.load_demonstrations().expect("full rate");
    assert_eq!(
        fresh[1].demo,
        full[1].1.resample(20.0).expect("resample"),
        "what training would have resampled"
    );
    std::fs::write(&cache, b"{ not json").expect("damage");
    let again = ds.load_resampled(20.0).expect("a damaged cache is a miss");
    assert_eq!(again, fresh);
    // Rewriting the episode (another size, another mtime) makes its old copy stale.
    let other = ds.cache_path("0001.mcap", 20.0);
    let stale = std::fs::read(&other).expect("cache of 0001");
    std::fs::copy(
        root.join("episodes/0000.mcap"),
        root.join("episodes/0001.mcap"),
    )
    .expect("copy");
    let after = ds.load_resampled(20.0).expect("reread");
    assert_eq!(after[1].demo, fresh[0].demo, "0001 now holds 0000's data");
    assert_ne!(
        std::fs::read(&other).expect("cache"),
        stale,
        "the stale copy was replaced"
    );
}
