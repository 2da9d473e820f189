//! RustDDS reports the end of its event loop through the `log` crate; the watch must see
//! it there, bridged into `tracing`, with the record's target in a field.
#![cfg(feature = "ros2")]

use dynamac_recorder::live::event_loop::{EventLoopWatch, event_loop_stopped};
use tracing_subscriber::prelude::*;

#[test]
fn a_log_record_of_an_ended_event_loop_is_seen() {
    tracing_subscriber::registry().with(EventLoopWatch).init();
    log::error!(target: "rustdds::rtps::dp_event_loop", "dp_event_loop idling");
    log::warn!(target: "rustdds::rtps::dp_event_loop", "dp_event_loop poll failed: warn");
    assert_eq!(
        event_loop_stopped(),
        None,
        "only the error that ends the loop counts"
    );
    log::error!(target: "rustdds::rtps::dp_event_loop",
        "dp_event_loop poll failed: Os {{ code: 4, kind: Interrupted }}");
    assert_eq!(
        event_loop_stopped(),
        Some("dp_event_loop poll failed: Os { code: 4, kind: Interrupted }")
    );
}
