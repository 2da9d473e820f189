//! The parts of rosbag2's MCAP layout that are YAML: the per-channel `offered_qos_profiles`
//! and the `rosbag2` metadata record (`serialized_metadata`, the bag's `metadata.yaml` body).
//!
//! We write bag format version 8, with QoS enums as integers: Humble's rosbag2 (what
//! franka_ros2 mostly runs on) parses channel QoS only as integers and ignores the metadata
//! record, while Jazzy and later read a version-8 record with integer QoS correctly; version
//! 9's string enums would break `ros2 bag play` on Humble. `ros2 bag info`/`play` on a single
//! `.mcap` (Iron and later) read the metadata record instead of a `metadata.yaml`, so episodes
//! in one shared `episodes/` folder stay playable on their own. The YAML is emitted by hand:
//! the structure is fixed and tiny, and every string is double-quoted (JSON escaping is valid
//! YAML), so no YAML library is needed.

use std::collections::BTreeMap;

use crate::msg::MsgType;

/// Largest ROS 2 duration, which rosbag2 writes for "infinite" deadline/lifespan/lease.
const INFINITE: &str = "sec: 9223372036\n    nsec: 854775807";

/// The QoS a default ROS 2 publisher offers (reliable, volatile, keep-last 10), in the
/// channel-metadata form: a YAML list with one profile, rmw enum values as integers
/// (history 1 = keep_last, reliability 1 = reliable, durability 2 = volatile, liveliness 1 =
/// automatic).
pub(crate) fn default_offered_qos() -> String {
    format!(
        "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n    {INFINITE}\n  lifespan:\n    {INFINITE}\n  liveliness: 1\n  liveliness_lease_duration:\n    {INFINITE}\n  avoid_ros_namespace_conventions: false"
    )
}

fn q(s: &str) -> String {
    // serde_json never fails on a &str.
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".to_string())
}

impl TopicSummary {
    /// A summary line for one of our own message types.
    pub fn known(topic: &str, msg_type: MsgType, count: u64) -> Self {
        Self {
            topic: topic.to_string(),
            type_name: msg_type.name().into(),
            type_hash: msg_type.type_hash().into(),
            count,
        }
    }
}

/// One topic's line in the bag summary.
#[derive(Debug, Clone)]
pub(crate) struct TopicSummary {
    pub topic: String,
    pub type_name: String,
    pub type_hash: String,
    pub count: u64,
}

/// Everything `serialized_metadata` reports.
#[derive(Debug, Clone)]
pub(crate) struct BagSummary {
    pub file_name: String,
    pub start_ns: u64,
    pub duration_ns: u64,
    pub topics: Vec<TopicSummary>,
    pub custom_data: BTreeMap<String, String>,
}

/// The `serialized_metadata` value of the `rosbag2` metadata record.
pub(crate) fn serialized_metadata(s: &BagSummary) -> String {
    let total: u64 = s.topics.iter().map(|t| t.count).sum();
    let mut y = String::new();
    y.push_str("version: 8\n");
    y.push_str("storage_identifier: mcap\n");
    y.push_str(&format!("duration:\n  nanoseconds: {}\n", s.duration_ns));
    y.push_str(&format!(
        "starting_time:\n  nanoseconds_since_epoch: {}\n",
        s.start_ns
    ));
    y.push_str(&format!("message_count: {total}\n"));
    y.push_str("topics_with_message_count:\n");
    // Version 8 stores each topic's QoS as a YAML string inside the YAML.
    let qos = q(&default_offered_qos());
    for t in &s.topics {
        y.push_str("  - topic_metadata:\n");
        y.push_str(&format!("      name: {}\n", q(&t.topic)));
        y.push_str(&format!("      type: {}\n", q(&t.type_name)));
        y.push_str("      serialization_format: cdr\n");
        y.push_str(&format!("      offered_qos_profiles: {qos}\n"));
        y.push_str(&format!(
            "      type_description_hash: {}\n",
            q(&t.type_hash)
        ));
        y.push_str(&format!("    message_count: {}\n", t.count));
    }
    y.push_str("compression_format: \"\"\n");
    y.push_str("compression_mode: \"\"\n");
    y.push_str(&format!("relative_file_paths:\n  - {}\n", q(&s.file_name)));
    y.push_str("files:\n");
    y.push_str(&format!("  - path: {}\n", q(&s.file_name)));
    y.push_str(&format!(
        "    starting_time:\n      nanoseconds_since_epoch: {}\n",
        s.start_ns
    ));
    y.push_str(&format!(
        "    duration:\n      nanoseconds: {}\n",
        s.duration_ns
    ));
    y.push_str(&format!("    message_count: {total}\n"));
    if s.custom_data.is_empty() {
        y.push_str("custom_data: {}\n");
    } else {
        y.push_str("custom_data:\n");
        for (k, v) in &s.custom_data {
            y.push_str(&format!("  {}: {}\n", q(k), q(v)));
        }
    }
    y.push_str("ros_distro: \"\"\n");
    y
}
