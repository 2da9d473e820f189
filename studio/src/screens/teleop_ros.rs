//! The Teleoperate screen's ROS 2 source (feature `ros2`): real arms, or the closed-loop sim
//! robot, driven through `dynamac teleop`'s session — the same safety layer (nothing moves
//! until Start, latched stops, stale poses hold, limits, workspace) — on its own thread.

use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

use dynamac_core::{Cancel, Control};
use dynamac_recorder::live::DdsOptions;
use dynamac_workflows::record::RecordSetup;
use dynamac_workflows::teleop_node::{self, TeleopEvent, TeleopSpec, TeleopStatus};

/// A running teleoperation session over ROS 2.
#[derive(Debug)]
pub struct RosTeleop {
    tx: Sender<TeleopEvent>,
    status: Arc<Mutex<Option<TeleopStatus>>>,
    messages: Arc<Mutex<Vec<String>>>,
    stop: Cancel,
    thread: Option<JoinHandle<Result<(), String>>>,
    /// The arm driven.
    pub arm: String,
    /// The preset.
    pub preset: String,
    /// Why the session ended, once it has.
    pub ended: Option<String>,
}

impl RosTeleop {
    /// Starts a session driving `arm` of `preset`, recording into `record` if given.
    pub fn connect(preset: &str, arm: &str, dds: DdsOptions, record: Option<RecordSetup>) -> Self {
        let (tx, rx) = mpsc::channel();
        let status: Arc<Mutex<Option<TeleopStatus>>> = Arc::default();
        let messages: Arc<Mutex<Vec<String>>> = Arc::default();
        let stop = Cancel::new();
        let mut spec = TeleopSpec::new(preset);
        spec.arms = vec![arm.to_string()];
        spec.record = record;
        spec.operator = "studio".into();
        spec.status_every_s = 0.1;
        let thread = {
            let (status, messages, stop) = (status.clone(), messages.clone(), stop.clone());
            std::thread::spawn(move || {
                teleop_node::run(
                    &spec,
                    &dds,
                    Control::none().with_cancel(&stop),
                    &rx,
                    &mut |s| {
                        if let Some(m) = &s.message
                            && !m.is_empty()
                        {
                            messages
                                .lock()
                                .unwrap_or_else(PoisonError::into_inner)
                                .push(m.clone());
                        }
                        *status.lock().unwrap_or_else(PoisonError::into_inner) = Some(s.clone());
                    },
                )
                .map(|_| ())
                .map_err(|e| e.to_string())
            })
        };
        Self {
            tx,
            status,
            messages,
            stop,
            thread: Some(thread),
            arm: arm.into(),
            preset: preset.into(),
            ended: None,
        }
    }

    /// Sends an event (dropped if the session has ended).
    pub fn send(&self, ev: TeleopEvent) {
        let _ = self.tx.send(ev);
    }

    /// The latest status.
    pub fn status(&self) -> Option<TeleopStatus> {
        self.status
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Messages since the last call (episodes saved, refusals).
    pub fn take_messages(&self) -> Vec<String> {
        std::mem::take(&mut *self.messages.lock().unwrap_or_else(PoisonError::into_inner))
    }

    /// Whether the session's thread has ended (an error, or a quit); sets [`Self::ended`].
    pub fn poll_ended(&mut self) -> bool {
        if self.thread.as_ref().is_some_and(JoinHandle::is_finished)
            && let Some(t) = self.thread.take()
        {
            self.ended = Some(match t.join() {
                Ok(Ok(())) => "session ended".into(),
                Ok(Err(e)) => e,
                Err(_) => "the session's thread panicked".into(),
            });
        }
        self.ended.is_some()
    }

    /// Ends the session: an episode in progress is saved, the arms hold.
    pub fn shut_down(&mut self) {
        let _ = self.tx.send(TeleopEvent::Quit);
        if let Some(t) = self.thread.take() {
            // Quit is handled within a period; the cancel covers a session still connecting.
            std::thread::sleep(std::time::Duration::from_millis(50));
            self.stop.cancel();
            let _ = t.join();
        }
    }
}

impl Drop for RosTeleop {
    fn drop(&mut self) {
        self.shut_down();
    }
}
