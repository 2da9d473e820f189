//! Status lines printed off the control loop's thread.
//!
//! A control loop must never wait on its terminal: a paused terminal (Ctrl-S), a full pipe
//! nobody reads, or a slow SSH link would stall the loop and freeze the arms. The loop hands
//! each line to this printer without blocking; when the printer is behind, lines are
//! dropped (the next one says the same, newer).

use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Sender};

/// What to print.
#[derive(Debug)]
pub enum Line {
    /// Redraw the status line in place (a terminal) or print it (a log).
    Status(String),
    /// Redraw a status block of several lines in place (a terminal); a log gets them joined
    /// on one line.
    Block(Vec<String>),
    /// A line above the status line.
    Message(String),
}

/// The sending end; dropping it ends the printer thread.
#[derive(Debug, Clone)]
pub struct Printer {
    tx: Sender<Line>,
    /// Status lines queued and not yet printed.
    pending: Arc<AtomicUsize>,
}

impl Printer {
    /// A printer thread writing to stderr; `interactive` redraws the status line in place,
    /// cut to the terminal's width.
    pub fn spawn(interactive: bool) -> (Self, std::thread::JoinHandle<()>) {
        let (tx, rx) = mpsc::channel::<Line>();
        let pending = Arc::new(AtomicUsize::new(0));
        let queued = pending.clone();
        let handle = std::thread::spawn(move || {
            // Rows of the status block now on screen.
            let mut shown = 0usize;
            for line in rx {
                if !matches!(line, Line::Message(_)) {
                    queued.fetch_sub(1, Ordering::Relaxed);
                }
                let mut e = std::io::stderr();
                let width = crossterm::terminal::size().map_or(120, |(w, _)| usize::from(w));
                let cut = |s: &str| -> String { s.chars().take(width.saturating_sub(1)).collect() };
                // Back to the first row of the block on screen (the cursor rests on its last).
                let up = |e: &mut std::io::Stderr, shown: usize| {
                    if shown > 1 {
                        let _ = write!(e, "\x1b[{}A", shown - 1);
                    }
                    let _ = write!(e, "\r\x1b[J");
                };
                match (line, interactive) {
                    (Line::Status(s), true) => {
                        up(&mut e, shown);
                        let _ = write!(e, "{}", cut(&s));
                        shown = 1;
                    }
                    (Line::Block(lines), true) => {
                        up(&mut e, shown);
                        let text: Vec<String> = lines.iter().map(|l| cut(l)).collect();
                        let _ = write!(e, "{}", text.join("\r\n"));
                        shown = lines.len();
                    }
                    (Line::Message(m), true) => {
                        up(&mut e, shown);
                        let _ = write!(e, "{m}\r\n");
                        shown = 0;
                    }
                    (Line::Block(lines), false) => {
                        let joined: Vec<&str> = lines.iter().map(|l| l.trim()).collect();
                        let _ = writeln!(e, "{}", joined.join(" | "));
                    }
                    (Line::Status(s) | Line::Message(s), false) => {
                        let _ = writeln!(e, "{s}");
                    }
                }
                let _ = e.flush();
            }
        });
        (Self { tx, pending }, handle)
    }

    /// Queues a line without waiting. A status line is dropped while two are still
    /// unprinted (the printer is behind); messages (an episode saved, a refusal) are rare
    /// and always queued.
    pub fn send(&self, line: Line) {
        if !matches!(line, Line::Message(_)) {
            if self.pending.load(Ordering::Relaxed) >= 2 {
                return;
            }
            self.pending.fetch_add(1, Ordering::Relaxed);
        }
        let _ = self.tx.send(line);
    }
}
