//! How a batch reports: a progress bar with count, rate and ETA on a terminal; a plain line
//! per item otherwise (logs of a farm job); with `--json`, one JSON event per line on
//! standard output for a program that watches it. Called from the batch's threads.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::say::say_err;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Bar,
    Lines,
    Json,
    /// Failures and the summary only (`-q`).
    Quiet,
}

impl Mode {
    pub fn choose(json: bool, quiet: bool) -> Mode {
        if json {
            Mode::Json
        } else if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Bar
        } else {
            Mode::Lines
        }
    }
}

/// Times of one finished item, in milliseconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct Times {
    pub decode_ms: f64,
    pub evaluate_ms: f64,
    pub write_ms: f64,
    /// From the start of its decoding to its last file in place (time in the queues
    /// included).
    pub latency_ms: f64,
}

#[derive(Clone, Default)]
struct Counts {
    done: usize,
    skipped: usize,
    failed: Vec<(String, String)>,
}

pub struct Progress {
    mode: Mode,
    total: usize,
    bar: Option<ProgressBar>,
    counts: Mutex<Counts>,
    started: Instant,
    /// Set by the first [`Progress::finish`]: the summary is given once, whichever of the
    /// batch, the time-out watchdog or a second Ctrl-C gets there first.
    finished: AtomicBool,
}

/// What the batch did, for its last lines and its exit code.
pub struct Summary {
    pub done: usize,
    pub skipped: usize,
    pub failed: Vec<(String, String)>,
    pub elapsed: Duration,
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl Progress {
    pub fn new(mode: Mode, total: usize) -> Progress {
        let bar = (mode == Mode::Bar).then(|| {
            let bar =
                ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(
                    "{bar:32} {pos}/{len} [{elapsed_precise}] {per_sec:.1}, ETA {eta} {wide_msg}",
                )
                .expect("a valid template"),
            );
            bar.enable_steady_tick(Duration::from_millis(250));
            bar
        });
        Progress {
            mode,
            total,
            bar,
            counts: Mutex::new(Counts::default()),
            started: Instant::now(),
            finished: AtomicBool::new(false),
        }
    }

    fn counts(&self) -> std::sync::MutexGuard<'_, Counts> {
        self.counts.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn position(&self) -> usize {
        let c = self.counts();
        c.done + c.skipped + c.failed.len()
    }

    fn json(&self, value: serde_json::Value) {
        // Standard output is line-buffered: each event reaches its reader as it happens.
        crate::say::line(format_args!("{value}"));
    }

    /// A line on standard error that does not tear the bar.
    pub fn note(&self, text: &str) {
        self.above_bar(|| say_err!("{text}"));
    }

    /// A warning, unless `-q`: a line that does not tear the bar.
    pub fn warn(&self, text: &str) {
        self.above_bar(|| crate::say::warning_line(format_args!("{text}")));
    }

    fn above_bar(&self, print: impl FnOnce()) {
        match &self.bar {
            Some(bar) => bar.suspend(print),
            None => print(),
        }
    }

    pub fn start(&self, index: usize, label: &str) {
        match self.mode {
            Mode::Json => self.json(serde_json::json!({
                "event": "start", "index": index, "item": label, "time": now(),
            })),
            Mode::Bar => {
                if let Some(bar) = &self.bar {
                    bar.set_message(crate::say::terminal_safe(label).into_owned());
                }
            }
            Mode::Lines | Mode::Quiet => {}
        }
    }

    pub fn skipped(&self, index: usize, label: &str) {
        self.counts().skipped += 1;
        match self.mode {
            Mode::Json => self.json(serde_json::json!({
                "event": "skipped", "index": index, "item": label, "reason": "up to date", "time": now(),
            })),
            Mode::Lines => say_err!("[{}/{}] {label}: up to date", self.position(), self.total),
            Mode::Bar | Mode::Quiet => {}
        }
        self.tick();
    }

    pub fn done(&self, index: usize, label: &str, outputs: &[String], times: Times) {
        self.counts().done += 1;
        match self.mode {
            Mode::Json => self.json(serde_json::json!({
                "event": "done", "index": index, "item": label, "outputs": outputs,
                "decode_ms": round(times.decode_ms), "evaluate_ms": round(times.evaluate_ms),
                "write_ms": round(times.write_ms), "latency_ms": round(times.latency_ms),
                "time": now(),
            })),
            Mode::Lines => say_err!(
                "[{}/{}] {label}: done (decode {:.0} ms, GPU {:.0} ms, write {:.0} ms)",
                self.position(),
                self.total,
                times.decode_ms,
                times.evaluate_ms,
                times.write_ms
            ),
            Mode::Bar | Mode::Quiet => {}
        }
        self.tick();
    }

    pub fn failed(&self, index: usize, label: &str, reason: &str) {
        self.counts()
            .failed
            .push((label.to_string(), reason.to_string()));
        match self.mode {
            Mode::Json => self.json(serde_json::json!({
                "event": "failed", "index": index, "item": label, "error": reason, "time": now(),
            })),
            _ => self.note(&format!("failed: {label}: {reason}")),
        }
        self.tick();
    }

    fn tick(&self) {
        if let Some(bar) = &self.bar {
            bar.set_position(self.position() as u64);
        }
    }

    /// Ends the bar and says what happened (the first time it is called).
    pub fn finish(&self, interrupted: bool) -> Summary {
        let counts = self.counts().clone();
        let summary = Summary {
            done: counts.done,
            skipped: counts.skipped,
            failed: counts.failed,
            elapsed: self.started.elapsed(),
        };
        if self.finished.swap(true, Ordering::SeqCst) {
            return summary;
        }
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        let seconds = summary.elapsed.as_secs_f64();
        let rate = if seconds > 0.0 {
            summary.done as f64 / seconds
        } else {
            0.0
        };
        let left = self.total - summary.done - summary.skipped - summary.failed.len();
        if self.mode == Mode::Json {
            self.json(serde_json::json!({
                "event": "summary", "done": summary.done, "skipped": summary.skipped,
                "failed": summary.failed.len(), "not_reached": left,
                "interrupted": interrupted, "seconds": round(seconds * 1e3) / 1e3,
                "items_per_second": round(rate * 1e3) / 1e3,
            }));
            return summary;
        }
        say_err!(
            "{} {} item{}: {} done, {} up to date, {} failed{} in {:.1} s ({:.2} items/s)",
            if interrupted {
                "interrupted batch of"
            } else {
                "batch of"
            },
            self.total,
            if self.total == 1 { "" } else { "s" },
            summary.done,
            summary.skipped,
            summary.failed.len(),
            if left > 0 {
                format!(", {left} not reached")
            } else {
                String::new()
            },
            seconds,
            rate
        );
        if !summary.failed.is_empty() {
            say_err!("failed:");
            for (label, reason) in &summary.failed {
                say_err!("  {label}: {reason}");
            }
        }
        summary
    }
}

fn round(ms: f64) -> f64 {
    (ms * 100.0).round() / 100.0
}
