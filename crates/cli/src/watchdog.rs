//! `--timeout` for the whole process: when the GPU overruns it and the engine cannot say so
//! itself (lavapipe runs the work inside the submission; a device may block the thread
//! that drops it), a watchdog thread reports the time-out and ends the process. Unattended
//! jobs (Slurm, Kubernetes) then end at the time-out, not at their wall time.

use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::Duration;

use warpgraph_runtime::{EngineError, GpuWatch};

use crate::error::{CliError, exit_with};

/// How long past its deadline the engine's own wait is given to return its error first.
const GRACE: Duration = Duration::from_secs(2);
/// How often the watchdog looks.
const EVERY: Duration = Duration::from_millis(100);

/// Runs `body`. If meanwhile the engine behind `watch` is stuck on the GPU past its
/// deadline, calls `before_exit` with the time-out (to finish a report: a batch's `failed`
/// event and summary), prints the error and exits with code 1.
pub fn guard<R>(
    watch: &GpuWatch,
    before_exit: impl Fn(&EngineError) + Sync,
    body: impl FnOnce() -> R,
) -> R {
    let (done, finished) = channel::<()>();
    let before_exit = &before_exit;
    std::thread::scope(|scope| {
        scope.spawn(move || {
            while let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(EVERY) {
                if let Some(timeout) = watch.overdue(GRACE) {
                    before_exit(&timeout);
                    exit_with(CliError::from(timeout));
                }
            }
        });
        let result = body();
        drop(done);
        result
    })
}
