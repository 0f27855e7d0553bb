//! User-facing errors: one line saying what went wrong, details below it, and the exit code.
//! One rule for every command: 2 when what the user gave is at fault (the command line, the
//! graph, a file it names: missing, unreadable, corrupt, or a path that is refused), found
//! before or during the run; 1 when the run fails for another reason (the GPU, memory, a
//! time-out, an output that cannot be written).

use warpgraph_runtime::EngineError;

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
        eprintln!("error: {}", self.message);
        for d in &self.details {
            eprintln!("  {d}");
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
