//! Progress and cancellation for long library calls (training, evaluation, benchmarks,
//! recording), so a front end can draw a bar and offer a Stop button without the library
//! knowing which front end it serves.
//!
//! Both halves are optional: [`Control::none`] is what a script passes.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A flag that asks a running call to stop. Clones share the flag, so the UI thread keeps one
/// and hands the other to the worker.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A flag that is not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every call watching this flag to stop at its next check.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether [`cancel`](Self::cancel) was called.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// Receives `(done, total)` units of work. `Sync` because evaluation reports from worker
/// threads.
pub type ProgressFn<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// What a long call is handed: where to report progress and a flag to stop it.
#[derive(Clone, Copy, Default)]
pub struct Control<'a> {
    progress: Option<ProgressFn<'a>>,
    cancel: Option<&'a Cancel>,
}

impl std::fmt::Debug for Control<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("progress", &self.progress.is_some())
            .field("cancelled", &self.is_cancelled())
            .finish()
    }
}

impl<'a> Control<'a> {
    /// No progress reports and no way to stop.
    pub fn none() -> Self {
        Self::default()
    }

    /// Reports progress to `progress`.
    pub fn with_progress(mut self, progress: ProgressFn<'a>) -> Self {
        self.progress = Some(progress);
        self
    }

    /// Stops when `cancel` is set.
    pub fn with_cancel(mut self, cancel: &'a Cancel) -> Self {
        self.cancel = Some(cancel);
        self
    }

    /// Says how far the call got.
    pub fn report(&self, done: usize, total: usize) {
        if let Some(p) = self.progress {
            p(done, total);
        }
    }

    /// Whether the caller asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.is_some_and(Cancel::is_cancelled)
    }

    /// The cancel flag, to hand on to the parts of a call (each reporting its own progress).
    pub fn cancel_flag(&self) -> Option<&'a Cancel> {
        self.cancel
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn clones_share_the_flag_and_progress_reaches_the_callback() {
        let cancel = Cancel::new();
        let seen = Mutex::new(Vec::new());
        let record = |d: usize, t: usize| seen.lock().expect("lock").push((d, t));
        let c = Control::none().with_progress(&record).with_cancel(&cancel);
        c.report(1, 3);
        assert!(!c.is_cancelled());
        cancel.clone().cancel();
        assert!(c.is_cancelled());
        assert!(!Control::none().is_cancelled());
        assert_eq!(*seen.lock().expect("lock"), vec![(1, 3)]);
    }
}
