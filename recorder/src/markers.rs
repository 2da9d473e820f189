//! Episode markers: a robot side's foot pedal or teach button, as messages.
//!
//! `/dynamac/episode` carries `std_msgs/msg/String` JSON
//! `{"event": "start"|"end", "episode": k, "stamp_ns": t}` (reliable). The stamps are in the
//! robot's clock (header-stamp time: sim time for a simulator), so `dynamac record` cuts each
//! episode by the messages' own stamps, `[start, end]`, whenever the markers arrive.
//! `dynamac sim-robot` publishes them around each demonstration it plays; the MuJoCo twin
//! around each one it teaches.

use serde::{Deserialize, Serialize};

/// The topic of the markers.
pub const EPISODE_TOPIC: &str = "/dynamac/episode";

/// Start or end of a demonstration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MarkerEvent {
    /// The demonstration starts (its first message is stamped at or after the marker).
    Start,
    /// The demonstration ended (its last message is stamped at or before the marker).
    End,
}

/// One marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeMarker {
    /// Start or end.
    pub event: MarkerEvent,
    /// The robot side's number of the demonstration.
    pub episode: u64,
    /// When, in the robot's header-stamp clock, ns.
    pub stamp_ns: i64,
}

impl EpisodeMarker {
    /// Parses the JSON of one marker message; the error says what is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        serde_json::from_str(text)
            .map_err(|e| format!("{EPISODE_TOPIC}: not a marker ({e}): {text}"))
    }

    /// The JSON text of the marker.
    pub fn to_json(&self) -> String {
        // A struct of a unit enum and two integers always serialises.
        serde_json::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markers_parse_the_twins_json_and_refuse_others() {
        let m = EpisodeMarker::parse(r#"{"event":"start","episode":3,"stamp_ns":1500000000}"#)
            .expect("marker");
        assert_eq!(
            m,
            EpisodeMarker {
                event: MarkerEvent::Start,
                episode: 3,
                stamp_ns: 1_500_000_000
            }
        );
        assert_eq!(EpisodeMarker::parse(&m.to_json()).expect("round trip"), m);
        let e = EpisodeMarker::parse(r#"{"event":"pause","episode":3,"stamp_ns":1}"#)
            .expect_err("unknown event");
        assert!(e.contains(EPISODE_TOPIC), "{e}");
    }
}

/// The topic a robot side announces its task on (`std_msgs/msg/String` JSON, reliable and
/// transient-local, so a recorder that starts later still reads it).
pub const TASK_TOPIC: &str = "/dynamac/task";

/// What a robot side says about its task: the objects it tracks and their symmetries, so
/// `dynamac record --task T` sets the dataset up without hand-written flags. The MuJoCo twin
/// sends `{"source": "dynamac_twin", "task": "handover", "arms": ["left", "right"],
/// "objects": ["cube"], "symmetries": {"cube": 4}, "jaw_symmetry": 2}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskAnnouncement {
    /// Who announces (`dynamac_twin`); a DynaBench task of the same name is another task.
    pub source: String,
    /// The task's name.
    pub task: String,
    /// Arm names.
    #[serde(default)]
    pub arms: Vec<String>,
    /// Object (frame) names, as their topics name them.
    #[serde(default)]
    pub objects: Vec<String>,
    /// Per object its n-fold symmetry about its z axis.
    #[serde(default)]
    pub symmetries: std::collections::BTreeMap<String, u32>,
    /// The gripper's jaw symmetry (2 for a parallel gripper).
    #[serde(default)]
    pub jaw_symmetry: Option<u32>,
}

impl TaskAnnouncement {
    /// Parses the JSON of one announcement; the error names the topic and the problem.
    pub fn parse(text: &str) -> Result<Self, String> {
        let a: TaskAnnouncement = serde_json::from_str(text)
            .map_err(|e| format!("{TASK_TOPIC}: not a task announcement ({e}): {text}"))?;
        if let Some(o) = a.symmetries.keys().find(|o| !a.objects.contains(o)) {
            return Err(format!(
                "{TASK_TOPIC}: symmetry for {o}, which is not one of the objects {:?}",
                a.objects
            ));
        }
        if a.symmetries.values().any(|n| *n == 0) || a.jaw_symmetry == Some(0) {
            return Err(format!("{TASK_TOPIC}: a symmetry of 0 (1 is none): {text}"));
        }
        Ok(a)
    }
}

#[cfg(test)]
mod announcement_tests {
    use super::*;

    #[test]
    fn the_twins_announcement_parses_and_bad_symmetries_are_refused() {
        let a = TaskAnnouncement::parse(
            r#"{"source":"dynamac_twin","task":"handover","arms":["left","right"],"objects":["cube"],"symmetries":{"cube":4},"jaw_symmetry":2}"#,
        )
        .expect("announcement");
        assert_eq!(a.objects, vec!["cube"]);
        assert_eq!(a.symmetries["cube"], 4);
        assert_eq!(a.jaw_symmetry, Some(2));
        let e = TaskAnnouncement::parse(
            r#"{"source":"x","task":"t","objects":["cube"],"symmetries":{"cup":2}}"#,
        )
        .expect_err("unknown object");
        assert!(e.contains("cup"), "{e}");
    }
}
