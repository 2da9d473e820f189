//! Work that runs off the UI thread (opening a dataset, training, evaluating, reviewing) with
//! progress and a cancel button: the window never freezes and every long call can be stopped.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::time::Instant;

use dynamac_core::{Cancel, Control};

/// A background computation producing a `T`.
#[derive(Debug)]
pub struct Job<T> {
    /// What it does, for the status line ("training", "evaluating").
    pub what: String,
    rx: Receiver<T>,
    done: Arc<AtomicUsize>,
    total: Arc<AtomicUsize>,
    cancel: Cancel,
    started: Instant,
}

impl<T: Send + 'static> Job<T> {
    /// Runs `work` on a new thread. `work` gets a [`Control`] that reports progress here and
    /// sees the cancel button; `repaint` is called when it finishes (so the window wakes up).
    pub fn spawn(
        what: &str,
        repaint: impl Fn() + Send + 'static,
        work: impl FnOnce(Control<'_>) -> T + Send + 'static,
    ) -> Self {
        let (tx, rx) = mpsc::channel();
        let done = Arc::new(AtomicUsize::new(0));
        let total = Arc::new(AtomicUsize::new(0));
        let cancel = Cancel::new();
        let (d, t, c) = (Arc::clone(&done), Arc::clone(&total), cancel.clone());
        let spawned = std::thread::Builder::new()
            .name(format!("dynamac-studio {what}"))
            .spawn(move || {
                let progress = |k: usize, n: usize| {
                    d.store(k, Ordering::Relaxed);
                    t.store(n, Ordering::Relaxed);
                };
                let out = work(Control::none().with_progress(&progress).with_cancel(&c));
                let _ = tx.send(out);
                repaint();
            });
        if let Err(e) = spawned {
            tracing::error!("could not start the {what} thread: {e}");
        }
        Self {
            what: what.into(),
            rx,
            done,
            total,
            cancel,
            started: Instant::now(),
        }
    }

    /// The result once the work is over; `Some` exactly once.
    pub fn poll(&mut self) -> Option<T> {
        self.rx.try_recv().ok()
    }

    /// `(done, total)` as last reported.
    pub fn progress(&self) -> (usize, usize) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// Fraction done in `[0, 1]` (0 before the first report).
    pub fn fraction(&self) -> f32 {
        let (d, t) = self.progress();
        if t == 0 { 0.0 } else { d as f32 / t as f32 }
    }

    /// Asks the work to stop; it ends at its next check.
    pub fn cancel(&self) {
        self.cancel.cancel();
    }

    /// Whether cancel was pressed.
    pub fn cancelled(&self) -> bool {
        self.cancel.is_cancelled()
    }

    /// Seconds since it started.
    pub fn elapsed_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// A progress bar with the job's name, elapsed time and a cancel button; whether cancel was
/// pressed.
pub fn progress_ui<T: Send + 'static>(ui: &mut egui::Ui, job: &Job<T>) -> bool {
    let mut cancel = false;
    ui.horizontal(|ui| {
        let (d, t) = job.progress();
        let text = if t > 0 {
            format!("{} {d}/{t} · {:.1} s", job.what, job.elapsed_s())
        } else {
            format!("{} · {:.1} s", job.what, job.elapsed_s())
        };
        ui.add(
            egui::ProgressBar::new(job.fraction())
                .text(text)
                .desired_width(320.0)
                .animate(true),
        );
        if job.cancelled() {
            ui.label("cancelling…");
        } else if ui
            .button("Cancel")
            .on_hover_text(format!("Stop {} (Esc)", job.what))
            .clicked()
        {
            cancel = true;
        }
    });
    if cancel {
        job.cancel();
    }
    cancel
}
