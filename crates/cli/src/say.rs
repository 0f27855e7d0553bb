//! Everything the command line prints goes through here, for two rules:
//!
//! - Standard output that tolerates a reader going away. `warpgraph nodes | head` closes
//!   the pipe early; like other Unix tools we then stop printing quietly instead of
//!   panicking (as `println!` does). Any other failure to write (a full disk, an I/O error)
//!   is remembered, and the command then exits non-zero: a report redirected to a file that
//!   could not be written is not a success.
//! - No control character reaches the terminal raw. File names, node ids and output names
//!   come from users and from graphs someone sent: an escape sequence among them could
//!   retitle or reprogram the terminal. They are printed as `\u{1b}` instead. (The log's
//!   own fields are escaped the same way by `tracing-subscriber`.)

use std::borrow::Cow;
use std::io::Write;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

static CLOSED: AtomicBool = AtomicBool::new(false);
static QUIET: AtomicBool = AtomicBool::new(false);
static FAILED: OnceLock<String> = OnceLock::new();

/// `text` with every control character but newline and tab written as a Rust-style escape.
pub fn terminal_safe(text: &str) -> Cow<'_, str> {
    let unsafe_char = |c: char| c.is_control() && c != '\n' && c != '\t';
    if !text.contains(unsafe_char) {
        return Cow::Borrowed(text);
    }
    let mut safe = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if unsafe_char(c) {
            safe.push_str(&c.escape_unicode().to_string());
        } else {
            safe.push(c);
        }
    }
    Cow::Owned(safe)
}

fn note_write_error(error: &std::io::Error) {
    CLOSED.store(true, Ordering::Relaxed);
    if error.kind() != std::io::ErrorKind::BrokenPipe {
        let _ = FAILED.set(error.to_string());
    }
}

/// Writes one line to standard output; after a failed write, nothing more is written.
pub fn line(args: std::fmt::Arguments) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let text = std::fmt::format(args);
    let mut out = std::io::stdout().lock();
    let written = out
        .write_all(terminal_safe(&text).as_bytes())
        .and_then(|()| out.write_all(b"\n"));
    if let Err(e) = written {
        note_write_error(&e);
    }
}

/// Writes one line to standard error, control characters escaped. Standard error is where
/// errors go: if it cannot be written, there is nowhere left to say so.
pub fn error_line(args: std::fmt::Arguments) {
    let text = std::fmt::format(args);
    let _ = writeln!(std::io::stderr().lock(), "{}", terminal_safe(&text));
}

/// `-q`: warnings and notes are not printed from now on; errors still are.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// A warning or note on standard error, unless `-q` was given.
pub fn warning_line(args: std::fmt::Arguments) {
    if !QUIET.load(Ordering::Relaxed) {
        error_line(args);
    }
}

/// Whether the reader of standard output has gone (listing commands stop early then).
pub fn closed() -> bool {
    CLOSED.load(Ordering::Relaxed)
}

/// Flushes what is buffered, noting a closed pipe or a failed write.
pub fn flush() {
    if !closed()
        && let Err(e) = std::io::stdout().flush()
    {
        note_write_error(&e);
    }
}

/// Why standard output could not be written, other than a reader that went away.
pub fn write_failure() -> Option<&'static str> {
    FAILED.get().map(String::as_str)
}

/// `println!` for the report: `say!("wrote {}", path.display())`.
macro_rules! say {
    () => { $crate::say::line(format_args!("")) };
    ($($arg:tt)*) => { $crate::say::line(format_args!($($arg)*)) };
}
pub(crate) use say;

/// `eprintln!` with control characters escaped: `say_err!("warning: {}", why)`.
macro_rules! say_err {
    ($($arg:tt)*) => { $crate::say::error_line(format_args!($($arg)*)) };
}
pub(crate) use say_err;

/// A warning or a note, which `-q` silences: `say_warn!("warning: {}", why)`.
macro_rules! say_warn {
    ($($arg:tt)*) => { $crate::say::warning_line(format_args!($($arg)*)) };
}
pub(crate) use say_warn;
