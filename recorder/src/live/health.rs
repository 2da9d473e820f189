//! The live recorder's health: per topic its rate, drops and silence, as a status block of
//! one line per arm for a terminal.
//!
//! The old single line named topics by their first and last path parts, so franka_ros2's
//! `/left/franka_gripper/joint_states` and `/left/joint_states` both read
//! `left/joint_states`, and two arms with objects ran off a 160-column terminal. The block
//! names each topic by what it carries (`pose`, `gripper`, `joints`) on its arm's line.

use std::time::Duration;

use crate::msg::MsgType;
use crate::topics::Part;

/// The widest line of [`Health::status_lines`] for a bimanual robot with a few objects, so
/// it fits a 100-column terminal beside nothing else.
pub const STATUS_WIDTH: usize = 100;

/// Live state of one topic.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicHealth {
    /// Topic name.
    pub topic: String,
    /// Its message type.
    pub msg_type: MsgType,
    /// What the topic map uses it for (`arm left end-effector pose`, ...).
    pub roles: Vec<String>,
    /// The same, structured: what the status block names the topic by.
    pub parts: Vec<Part>,
    /// Whether an episode without it is unusable (poses, grippers, objects; joint states
    /// are optional).
    pub required: bool,
    /// Messages received since the recorder started.
    pub received: u64,
    /// Messages received during the current (or last) episode.
    pub episode_messages: u64,
    /// Messages received in the last second.
    pub rate_hz: f64,
    /// Time since the newest message (`None`: never heard).
    pub newest_age: Option<Duration>,
    /// Messages dropped because the queue was full, since the recorder started.
    pub drops: u64,
    /// Of those, during the current (or last) episode.
    pub episode_drops: u64,
}

/// A snapshot of the live recorder, for a status line or the studio's health panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Health {
    /// Per topic, in topic-name order.
    pub topics: Vec<TopicHealth>,
    /// Whether an episode is being recorded.
    pub recording: bool,
    /// Time since the current episode started.
    pub episode_elapsed: Option<Duration>,
    /// Bytes of the current (or last) episode file handed to the OS.
    pub bytes_written: u64,
    /// Messages waiting in the queue.
    pub queue_len: usize,
    /// The first write error of the current episode, if any.
    pub write_error: Option<String>,
    /// Required topics silent for longer than [`LiveConfig::silent_after`] (or never heard).
    pub silent_required: Vec<String>,
}

impl Health {
    /// Dropped messages over all topics since the recorder started.
    pub fn drops(&self) -> u64 {
        self.topics.iter().map(|t| t.drops).sum()
    }

    /// Dropped messages over all topics in the current (or last) episode.
    pub fn episode_drops(&self) -> u64 {
        self.topics.iter().map(|t| t.episode_drops).sum()
    }

    /// Messages of the current (or last) episode over all topics.
    pub fn episode_messages(&self) -> u64 {
        self.topics.iter().map(|t| t.episode_messages).sum()
    }

    /// Required topics that delivered nothing during the current (or last) episode.
    pub fn required_unheard_in_episode(&self) -> Vec<String> {
        self.topics
            .iter()
            .filter(|t| t.required && t.episode_messages == 0)
            .map(|t| t.topic.clone())
            .collect()
    }

    /// The status as a block for a terminal, redrawn in place: the state, time, messages,
    /// bytes and drops; one line per arm with each of its topics named by what it carries
    /// (`pose`, `gripper`, `joints`, or `gripper+joints` for one topic carrying both); the
    /// objects and cameras; what required topic is silent; a write error. A line longer than
    /// [`STATUS_WIDTH`] wraps onto the next, indented.
    pub fn status_lines(&self) -> Vec<String> {
        let state = if self.recording {
            format!(
                "REC {:5.1} s",
                self.episode_elapsed.map_or(0.0, |d| d.as_secs_f64())
            )
        } else {
            "idle".to_string()
        };
        let mut out = vec![format!(
            "{state} · {} msgs · {:.1} MiB · drops {} · queue {}",
            self.episode_messages(),
            self.bytes_written as f64 / (1024.0 * 1024.0),
            self.episode_drops(),
            self.queue_len
        )];
        // Per line (an arm, the objects, the cameras) its entries: (rank, name and rate).
        let mut rows: Vec<(String, Vec<(u8, String)>)> = Vec::new();
        for t in &self.topics {
            for (row, rank, names) in grouped(&t.parts) {
                let entry = (rank, format!("{names} {:.0} Hz", t.rate_hz));
                match rows.iter_mut().find(|r| r.0 == row) {
                    Some(r) => r.1.push(entry),
                    None => rows.push((row, vec![entry])),
                }
            }
            if t.parts.is_empty() {
                rows.push((
                    "topics".into(),
                    vec![(0, format!("{} {:.0} Hz", t.topic, t.rate_hz))],
                ));
            }
        }
        let rows: Vec<(String, Vec<String>)> = rows
            .into_iter()
            .map(|(row, mut entries)| {
                entries.sort_by_key(|e| e.0);
                (row, entries.into_iter().map(|e| e.1).collect())
            })
            .collect();
        let mut rows = rows;
        let label_w = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0);
        rows.sort_by_key(|r| row_order(&r.0));
        for (row, entries) in rows {
            let head = format!("  {row:<label_w$}  ");
            out.extend(wrap(&head, &entries, " · ", STATUS_WIDTH));
        }
        if !self.silent_required.is_empty() {
            let names: Vec<String> = self
                .silent_required
                .iter()
                .map(|topic| self.describe(topic))
                .collect();
            out.extend(wrap("  SILENT: ", &names, ", ", STATUS_WIDTH));
        }
        if let Some(e) = &self.write_error {
            out.push(format!("  WRITE ERROR: {e}"));
        }
        out
    }

    /// [`Health::status_lines`] on one line, for logs.
    pub fn status_line(&self) -> String {
        self.status_lines()
            .iter()
            .map(|l| l.trim())
            .collect::<Vec<_>>()
            .join(" | ")
    }

    /// A topic by what it carries (`left gripper+joints`), else by its name.
    fn describe(&self, topic: &str) -> String {
        let parts: Vec<String> = self
            .topics
            .iter()
            .filter(|t| t.topic == topic)
            .flat_map(|t| grouped(&t.parts))
            .map(|(row, _, names)| match row.as_str() {
                "objects" | "cameras" | "other" => names,
                arm => format!("{arm} {names}"),
            })
            .collect();
        if parts.is_empty() {
            topic.to_string()
        } else {
            format!("{} ({topic})", parts.join(", "))
        }
    }
}

/// The parts one topic carries, by the line they go on: (line, rank of the first part,
/// names joined by `+` in rank order: `gripper+joints`).
fn grouped(parts: &[Part]) -> Vec<(String, u8, String)> {
    let mut by_row: Vec<(String, Vec<(u8, String)>)> = Vec::new();
    for p in parts {
        let (row, name) = part_row(p);
        let rank = match p {
            Part::Pose { .. } => 0,
            Part::Gripper { .. } => 1,
            Part::Joints { .. } => 2,
            _ => 3,
        };
        match by_row.iter_mut().find(|r| r.0 == row) {
            Some(r) => r.1.push((rank, name)),
            None => by_row.push((row, vec![(rank, name)])),
        }
    }
    by_row
        .into_iter()
        .map(|(row, mut names)| {
            names.sort();
            let rank = names.first().map_or(3, |n| n.0);
            let joined: Vec<String> = names.into_iter().map(|n| n.1).collect();
            (row, rank, joined.join("+"))
        })
        .collect()
}

/// The line a part goes on and its name there.
fn part_row(p: &Part) -> (String, String) {
    match p {
        Part::Pose { arm } => (arm.clone(), "pose".into()),
        Part::Gripper { arm } => (arm.clone(), "gripper".into()),
        Part::Joints { arm } => (arm.clone(), "joints".into()),
        Part::Object { name } => ("objects".into(), name.clone()),
        Part::Camera { name } => ("cameras".into(), name.clone()),
        Part::GroundTruth => ("other".into(), "ground truth".into()),
    }
}

/// Arms first (by name), then objects, cameras, the rest.
fn row_order(row: &str) -> (u8, String) {
    let rank = match row {
        "objects" => 1,
        "cameras" => 2,
        "other" | "topics" => 3,
        _ => 0,
    };
    (rank, row.to_string())
}

/// `head` then `items` joined by `sep`, wrapped to `width` columns with continuation lines
/// indented as far as `head` (an item longer than a line gets a line of its own).
fn wrap(head: &str, items: &[String], sep: &str, width: usize) -> Vec<String> {
    let indent = " ".repeat(head.chars().count());
    let mut out = Vec::new();
    let mut line = head.to_string();
    let mut empty = true;
    for item in items {
        let grown = line.chars().count() + sep.chars().count() + item.chars().count();
        if !empty && grown > width {
            out.push(line);
            line = indent.clone();
            empty = true;
        }
        if !empty {
            line.push_str(sep);
        }
        line.push_str(item);
        empty = false;
    }
    out.push(line);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topics::Preset;

    /// Every topic of `map`, `received` messages (half of them this episode) at `rate`.
    fn heard(
        map: &crate::topics::TopicMap,
        received: u64,
        rate: f64,
        newest_age: Option<Duration>,
    ) -> Vec<TopicHealth> {
        super::super::topic_table(map)
            .into_iter()
            .map(|(topic, msg_type, roles, required, parts)| TopicHealth {
                topic,
                msg_type,
                roles,
                parts,
                required,
                received,
                episode_messages: received / 2,
                rate_hz: rate,
                newest_age,
                drops: 0,
                episode_drops: 0,
            })
            .collect()
    }

    /// The health of the franka-bimanual preset with two objects and a camera, every topic
    /// heard at `rate`, the left gripper silent.
    fn bimanual(rate: f64) -> Health {
        let map = Preset::builtin("franka-bimanual")
            .and_then(|p| p.topic_map(&[], &["cup", "tray"]))
            .expect("preset");
        Health {
            topics: heard(&map, 10_000, rate, Some(Duration::from_millis(1))),
            recording: true,
            episode_elapsed: Some(Duration::from_secs_f64(123.4)),
            bytes_written: 123 << 20,
            queue_len: 3,
            write_error: None,
            silent_required: vec!["/left/franka_gripper/joint_states".into()],
        }
    }

    #[test]
    fn one_line_per_arm_that_tells_the_gripper_from_the_joints_within_100_columns() {
        let lines = bimanual(1000.0).status_lines();
        for l in &lines {
            assert!(
                l.chars().count() <= STATUS_WIDTH,
                "{} columns: {l}",
                l.chars().count()
            );
        }
        let left: Vec<&String> = lines
            .iter()
            .filter(|l| l.trim_start().starts_with("left "))
            .collect();
        let right: Vec<&String> = lines
            .iter()
            .filter(|l| l.trim_start().starts_with("right "))
            .collect();
        assert_eq!((left.len(), right.len()), (1, 1), "{lines:#?}");
        for arm in [left[0], right[0]] {
            for part in ["pose 1000 Hz", "gripper 1000 Hz", "joints 1000 Hz"] {
                assert!(arm.contains(part), "{arm}");
            }
            assert!(
                !arm.contains("joint_states"),
                "named by what it carries: {arm}"
            );
        }
        assert!(
            lines
                .iter()
                .any(|l| l.contains("objects") && l.contains("cup") && l.contains("tray"))
        );
        assert!(
            lines
                .iter()
                .any(|l| l.contains("SILENT: left gripper (/left/franka_gripper/joint_states)")),
            "{lines:#?}"
        );
        assert!(
            lines[0].starts_with("REC 123.4 s · 40000 msgs · 123.0 MiB"),
            "{}",
            lines[0]
        );
    }

    #[test]
    fn a_topic_carrying_the_gripper_and_the_joints_says_both_and_long_lines_wrap() {
        let names: Vec<String> = (0..12).map(|i| format!("object_{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let mut map = Preset::builtin("franka-bimanual")
            .and_then(|p| p.topic_map(&[], &names))
            .expect("preset");
        for t in map.arms.values_mut() {
            t.joint_states = t.gripper.clone();
        }
        let mut h = bimanual(15.0);
        h.topics = heard(&map, 0, 15.0, None);
        let lines = h.status_lines();
        assert!(
            lines
                .iter()
                .any(|l| l.contains("left     pose 15 Hz · gripper+joints 15 Hz")),
            "{lines:#?}"
        );
        for l in &lines {
            assert!(l.chars().count() <= STATUS_WIDTH, "{l}");
        }
        let objects = lines.iter().filter(|l| l.contains("object_")).count();
        assert!(objects >= 2, "twelve objects wrap: {lines:#?}");
        assert!(
            lines
                .iter()
                .any(|l| l
                    .ends_with("SILENT: left gripper+joints (/left/franka_gripper/joint_states)")),
            "{lines:#?}"
        );
    }
}
