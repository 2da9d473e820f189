//! `record --task T` against a robot side that announces its task on `/dynamac/task`
//! (latched), as the MuJoCo twin does: the dataset takes the announced objects, not a
//! DynaBench task's of the same name, and its `annotations.toml` holds the announced
//! symmetries, which training then uses.
#![cfg(feature = "ros2")]
#![allow(clippy::unwrap_used)]

use dynamac_recorder::live::{DdsOptions, Payload, TopicPublisher, dds};
use dynamac_recorder::msg::{MsgType, StringMsg};
use dynamac_workflows::record::{RecordSetup, Session};

#[test]
fn an_announced_twin_task_sets_up_the_dataset_and_its_declarations() {
    let dir = tempfile::tempdir().unwrap();
    let opts = DdsOptions {
        domain_id: 145,
        loopback_only: true,
    };
    let twin = TopicPublisher::with_qos(
        &opts,
        "test_twin",
        &[(
            dynamac_recorder::TASK_TOPIC.into(),
            MsgType::String,
            dds::latched_publisher_qos(),
        )],
    )
    .unwrap();
    // A made-up object name, so a DynaBench lookup of "handover" could not produce it.
    let json = r#"{"source":"dynamac_twin","task":"handover","arms":["left","right"],"objects":["red_cube"],"symmetries":{"red_cube":4},"jaw_symmetry":2}"#;
    twin.publish(
        dynamac_recorder::TASK_TOPIC,
        Payload::Text(StringMsg { data: json.into() }),
    )
    .unwrap();
    let ds = dir.path().join("ds");
    let setup = RecordSetup {
        dataset: ds.clone(),
        preset: "franka-bimanual".into(),
        task: Some("handover".into()),
        objects: None,
        rate_hz: 20.0,
        ground_truth: false,
        calibration: None,
        use_sim_time: false,
    };
    let session = Session::open(&setup, opts, "test").unwrap();
    let config = session.dataset().config();
    assert_eq!(config.frames, vec!["red_cube"]);
    assert_eq!(config.task, "handover");
    let annotations = std::fs::read_to_string(ds.join("annotations.toml")).unwrap();
    assert!(annotations.contains("red_cube = 4"), "{annotations}");
    assert!(annotations.contains("jaw_symmetry = 2"), "{annotations}");
    session.finish().unwrap();
    // The training side reads them as the dataset's declarations.
    let loaded = dynamac_workflows::dataset::open(&ds).unwrap();
    let dbg = format!("{:?}", loaded.overrides);
    assert!(dbg.contains("red_cube") && dbg.contains("4"), "{dbg}");
}
