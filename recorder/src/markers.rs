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
