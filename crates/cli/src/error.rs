//! User-facing errors: one line saying what went wrong, details below it, and the exit code.
//! One rule for every command: 2 when what the user gave is at fault (the command line, the
//! graph, a file it names: missing, unreadable, corrupt, or a path that is refused), found
//! before or during the run; 1 when the run fails for another reason (the GPU, memory, a
//! time-out, an output that cannot be written).

use warpgraph_runtime::EngineError;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::say::say_err;

pub struct CliError {
    pub code: u8,
    pub message: String,
    pub details: Vec<String>,
}

pub const USAGE: u8 = 2;
pub const FAILURE: u8 = 1;

impl CliError {
    pub fn usage(message: impl Into<String>) -> Self {
        CliError {
            code: USAGE,
            message: message.into(),
            details: Vec::new(),
        }
    }

    pub fn failure(message: impl Into<String>) -> Self {
        CliError {
            code: FAILURE,
            message: message.into(),
            details: Vec::new(),
        }
    }

    pub fn with_details(mut self, details: impl IntoIterator<Item = String>) -> Self {
        self.details.extend(details);
        self
    }

    pub fn print(&self) {
        say_err!("error: {}", self.message);
        for d in &self.details {
            say_err!("  {d}");
        }
    }
}

impl From<EngineError> for CliError {
    fn from(e: EngineError) -> Self {
        match e {
            EngineError::Invalid(diagnostics) => CliError::usage("the graph is not valid")
                .with_details(diagnostics.iter().map(|d| d.to_string())),
            e if e.is_callers_fault() => CliError::usage(e.to_string()),
            other => CliError::failure(other.to_string()),
        }
    }
}

impl From<warpgraph_graph::EditError> for CliError {
    fn from(e: warpgraph_graph::EditError) -> Self {
        CliError::usage(e.to_string())
    }
}

/// Prints `error` and ends the process with its code, at once: without dropping the GPU
/// device or running exit handlers, since after a GPU time-out the driver's teardown would
/// wait for the very work that did not finish. Every file is closed and every temporary
/// removed by the time an error gets here. Of two threads ending the process (the command
/// and the time-out watchdog), only the first prints.
pub fn exit_with(error: CliError) -> ! {
    static ENDING: AtomicBool = AtomicBool::new(false);
    if ENDING.swap(true, Ordering::SeqCst) {
        loop {
            std::thread::park();
        }
    }
    error.print();
    crate::say::flush();
    #[cfg(unix)]
    // SAFETY: ends the process; standard error is unbuffered and standard output flushed.
    unsafe {
        libc::_exit(error.code.into())
    }
    #[cfg(not(unix))]
    std::process::exit(error.code.into())
}
