//! Standard output that tolerates a reader going away. `warpgraph nodes | head` closes the
//! pipe early; like other Unix tools we then stop printing quietly instead of panicking (as
//! `println!` does). A run keeps going: the files it was asked for still get written, only
//! the report is dropped.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes one line to standard output; after a broken pipe, nothing more is written.
pub fn line(args: std::fmt::Arguments) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    let written = out.write_fmt(args).and_then(|()| out.write_all(b"\n"));
    if written.is_err() {
        // A broken pipe or any other failure to write the report: the report is the only
        // thing lost, so say nothing and stop trying.
        CLOSED.store(true, Ordering::Relaxed);
    }
}

/// Whether the reader of standard output has gone (listing commands stop early then).
pub fn closed() -> bool {
    CLOSED.load(Ordering::Relaxed)
}

/// Flushes what is buffered, noting a closed pipe.
pub fn flush() {
    if !closed() && std::io::stdout().flush().is_err() {
        CLOSED.store(true, Ordering::Relaxed);
    }
}

/// `println!` for the report: `say!("wrote {}", path.display())`.
macro_rules! say {
    () => { $crate::say::line(format_args!("")) };
    ($($arg:tt)*) => { $crate::say::line(format_args!($($arg)*)) };
}
pub(crate) use say;
