//! Whether RustDDS's threads still run.
//!
//! RustDDS 0.15 ends a participant's event loop, and its discovery thread, on any error of
//! their `poll`, `Interrupted` (EINTR) included. A process that is stopped and continued
//! (Ctrl-Z and `fg`, a debugger, a suspended machine or container) gets exactly that: the
//! participant then receives nothing more and says so only in one log line, while the node
//! goes on and holds for want of inputs, silently and for good. Measured on the physics twin:
//! `kill -STOP` and `kill -CONT` 0.5 s apart on a running `dynamac deploy` ended all four
//! threads of its two participants, and the twin heard no answer again.
//!
//! [`EventLoopWatch`] is a `tracing` layer that sees that line; [`event_loop_stopped`] tells a
//! node, which then holds and says why instead of waiting forever.

use std::fmt::Write as _;
use std::sync::OnceLock;

use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// The first report of a RustDDS thread that ended, as RustDDS logged it.
static STOPPED: OnceLock<String> = OnceLock::new();

/// Targets and message starts of the errors after which a RustDDS thread has ended.
const FATAL: [(&str, &str); 2] = [
    ("rustdds::rtps::dp_event_loop", "dp_event_loop poll failed"),
    (
        "rustdds::discovery::discovery",
        "Failed in waiting of poll in discovery",
    ),
];

/// Why this process's DDS participants receive nothing any more, once a RustDDS thread ended
/// (see the module docs); `None` while they run, or when no [`EventLoopWatch`] is installed.
pub fn event_loop_stopped() -> Option<&'static str> {
    STOPPED.get().map(String::as_str)
}

/// A `tracing` layer that notes the end of a RustDDS event loop for [`event_loop_stopped`].
/// The subscriber's filter must let `rustdds::rtps::dp_event_loop` errors through.
///
/// # Example
///
/// ```
/// use dynamac_recorder::live::event_loop::{EventLoopWatch, event_loop_stopped};
/// use tracing_subscriber::prelude::*;
///
/// let subscriber = tracing_subscriber::registry().with(EventLoopWatch);
/// tracing::subscriber::with_default(subscriber, || {
///     tracing::error!(target: "rustdds::rtps::dp_event_loop", "dp_event_loop poll failed: \
///         Os {{ code: 4, kind: Interrupted }}");
/// });
/// assert!(event_loop_stopped().is_some_and(|why| why.contains("Interrupted")));
/// ```
#[derive(Debug, Clone, Copy, Default)]
pub struct EventLoopWatch;

impl<S: Subscriber> Layer<S> for EventLoopWatch {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        if *meta.level() != Level::ERROR || STOPPED.get().is_some() {
            return;
        }
        let mut fields = Fields::default();
        event.record(&mut fields);
        // RustDDS logs through `log`: bridged records carry their target in a field.
        let target = fields.log_target.as_deref().unwrap_or(meta.target());
        let fatal = FATAL
            .iter()
            .any(|(t, start)| target == *t && fields.message.starts_with(start));
        if fatal {
            let _ = STOPPED.set(fields.message);
        }
    }
}

/// The fields of an event this layer reads: its message, and a `log` record's target.
#[derive(Default)]
struct Fields {
    message: String,
    log_target: Option<String>,
}

impl Visit for Fields {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        match field.name() {
            "message" => {
                let _ = write!(self.message, "{value:?}");
            }
            "log.target" => self.log_target = Some(format!("{value:?}")),
            _ => {}
        }
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        match field.name() {
            "message" => self.message.push_str(value),
            "log.target" => self.log_target = Some(value.to_string()),
            _ => {}
        }
    }
}
