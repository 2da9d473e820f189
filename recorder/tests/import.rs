//! Bags recorded by other tools, through `import_bag`: an arm without a gripper (a tool on its
//! flange) imports with the documented constant gripper track and keeps it through a
//! dataset; bad input is refused naming the file and the problem.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use dynamac_recorder::msg::{Header, JointState, MsgType, PoseStamped, RosMessage, RosPose};
use dynamac_recorder::{
    DatasetConfig, DatasetDir, EpisodeMeta, NO_GRIPPER_OPENING, RecorderError, TopicMap, import_bag,
};

/// Messages of one channel of a raw bag: (log time ns, CDR payload).
type Channel = (&'static str, MsgType, Vec<(u64, Vec<u8>)>);

/// A rosbag2-profile MCAP as `ros2 bag record -s mcap` writes it: no metadata of ours, one
/// channel per topic.
fn raw_bag(path: &Path, channels: &[Channel]) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(f)
        .expect("writer");
    let mut seq = 0u32;
    for (topic, ty, msgs) in channels {
        let sid = w
            .add_schema(ty.name(), "ros2msg", ty.definition().as_bytes())
            .expect("schema");
        let cid = w
            .add_channel(sid, topic, "cdr", &BTreeMap::new())
            .expect("channel");
        for (t, payload) in msgs {
            let h = mcap::records::MessageHeader {
                channel_id: cid,
                sequence: seq,
                log_time: *t,
                publish_time: *t,
            };
            seq += 1;
            w.write_to_known_channel(&h, payload).expect("msg");
        }
    }
    w.finish().expect("finish");
}

fn pose(stamp: i64, x: f64) -> Vec<u8> {
    let mut m = PoseStamped {
        header: Header::new(stamp, "world"),
        pose: RosPose::default(),
    };
    m.pose.position.x = x;
    m.pose.orientation.w = 1.0;
    m.to_cdr()
}

fn fingers(stamp: i64, each: f64) -> Vec<u8> {
    JointState {
        header: Header::new(stamp, ""),
        name: vec!["f1".into(), "f2".into()],
        position: vec![each, each],
        velocity: Vec::new(),
        effort: Vec::new(),
    }
    .to_cdr()
}

/// Two arms and a cup over 2 s: `left` with a gripper (closing half-way through), `right`
/// holding a tool, so it has no gripper topic at all.
fn tool_arm_bag(path: &Path) {
    let ns = |i: usize| 1_000_000_000 + 50_000_000 * i as i64;
    let steps = 0..=40;
    let at = |f: &dyn Fn(usize) -> Vec<u8>| -> Vec<(u64, Vec<u8>)> {
        steps.clone().map(|i| (ns(i) as u64, f(i))).collect()
    };
    raw_bag(
        path,
        &[
            (
                "/left/ee",
                MsgType::PoseStamped,
                at(&|i| pose(ns(i), 0.01 * i as f64)),
            ),
            (
                "/left/fingers",
                MsgType::JointState,
                at(&|i| fingers(ns(i), if i < 20 { 0.04 } else { 0.01 })),
            ),
            (
                "/right/ee",
                MsgType::PoseStamped,
                at(&|i| pose(ns(i), -0.01 * i as f64)),
            ),
            ("/cup", MsgType::PoseStamped, at(&|i| pose(ns(i), 0.5))),
        ],
    );
}

/// The map of [`tool_arm_bag`]; `right_gripper` adds lines to the right arm's table.
fn map(right_gripper: &str) -> TopicMap {
    let text = format!(
        "[arms.left]\nee_pose = \"/left/ee\"\ngripper = \"/left/fingers\"\n\
         gripper_joints = [\"f1\", \"f2\"]\n\n\
         [arms.right]\nee_pose = \"/right/ee\"\n{right_gripper}\n\
         [objects.cup]\nkind = \"pose\"\ntopic = \"/cup\"\n"
    );
    TopicMap::from_toml_str(&text, Path::new("tool.toml")).expect("map")
}

#[test]
fn an_arm_without_a_gripper_imports_with_the_closed_constant_track() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = dir.path().join("wipe.mcap");
    tool_arm_bag(&bag);
    let topics = map("");
    assert_eq!(topics.arms["right"].gripper, None);
    let demo = import_bag(&bag, &topics).expect("a tool arm imports");
    let right = &demo.arms["right"];
    assert_eq!(right.gripper.t, right.ee.t, "at the pose's stamps");
    assert_eq!(right.ee.t.len(), 41);
    assert!(
        right.gripper.v.iter().all(|v| *v == NO_GRIPPER_OPENING),
        "{:?}",
        right.gripper.v
    );
    // The arm with a gripper is read from its joints as ever (two fingers, each half).
    let left = &demo.arms["left"].gripper.v;
    assert_eq!(left.len(), 41);
    assert!((left[0] - 0.08).abs() < 1e-12 && (left[40] - 0.02).abs() < 1e-12);
    demo.validate().expect("a valid demonstration");

    // Through a dataset: the episode is written without a gripper topic for the tool arm,
    // and reading it back gives the same constant track.
    let root = dir.path().join("ds");
    let mut ds =
        DatasetDir::create(&root, &DatasetConfig::new("wipe", 20.0, topics.clone())).expect("ds");
    let entry = ds
        .add_demonstration(&demo, &EpisodeMeta::new("wipe", &topics))
        .expect("added");
    let bytes = std::fs::read(ds.episodes_dir().join(&entry.file)).expect("episode");
    let written: BTreeSet<String> = mcap::MessageStream::new(&bytes)
        .expect("mcap")
        .map(|m| m.expect("message").channel.topic.clone())
        .collect();
    assert_eq!(
        written,
        BTreeSet::from(["/left/ee", "/left/fingers", "/right/ee", "/cup"].map(String::from)),
        "no gripper topic is made up for the tool arm"
    );
    let back = DatasetDir::open(&root)
        .expect("reopen")
        .load_demonstrations()
        .expect("episodes read back");
    let right = &back[0].1.arms["right"];
    assert_eq!(right.gripper.t.len(), right.ee.t.len());
    assert!(right.gripper.v.iter().all(|v| *v == NO_GRIPPER_OPENING));
}

#[test]
fn a_gripper_topic_the_bag_lacks_is_still_an_error_naming_file_and_topic() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = dir.path().join("wipe.mcap");
    tool_arm_bag(&bag);
    let topics = map("gripper = \"/right/fingers\"\ngripper_joints = [\"f1\", \"f2\"]\n");
    let e = import_bag(&bag, &topics).expect_err("the map names a gripper the bag lacks");
    let s = e.to_string();
    assert!(
        s.contains("wipe.mcap")
            && s.contains("arm right gripper")
            && s.contains("/right/fingers")
            && s.contains("is not in the file"),
        "{s}"
    );
}

#[test]
fn finger_joints_without_a_gripper_topic_are_refused_naming_the_map() {
    let text = "[arms.right]\nee_pose = \"/right/ee\"\ngripper_joints = [\"f1\"]\n";
    let e = TopicMap::from_toml_str(text, Path::new("tool.toml")).expect_err("joints, no topic");
    assert!(matches!(e, RecorderError::Config { .. }), "{e:?}");
    let s = e.to_string();
    assert!(
        s.contains("tool.toml") && s.contains("arm right") && s.contains("without a gripper topic"),
        "{s}"
    );
    // And a gripper topic without its joints, as before, now with the file's name.
    let text = "[arms.right]\nee_pose = \"/right/ee\"\ngripper = \"/g\"\n";
    let e = TopicMap::from_toml_str(text, Path::new("tool.toml")).expect_err("topic, no joints");
    let s = e.to_string();
    assert!(
        s.contains("tool.toml") && s.contains("gripper_joints is empty"),
        "{s}"
    );
}
