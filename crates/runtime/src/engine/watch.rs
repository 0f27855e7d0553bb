//! What the engine is waiting on the GPU for, readable from another thread.
//!
//! An evaluation's own wait gives up at its deadline, but not every wait can: some drivers
//! (lavapipe) run the work inside `queue.submit`, and a device whose work never finished
//! may block the thread that drops it. A [`GpuWatch`] lets a supervising thread (the
//! command line's watchdog) see that the engine is past its deadline and end the process
//! itself, with the same error the engine would have given.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::EngineError;

/// A handle on an engine's current wait for the GPU ([`super::Engine::gpu_watch`]).
#[derive(Clone, Debug, Default)]
pub struct GpuWatch(Arc<Mutex<Option<Waiting>>>);

#[derive(Clone, Debug)]
struct Waiting {
    deadline: Instant,
    limit: Duration,
    nodes: Vec<String>,
}

impl GpuWatch {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Waiting>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The engine is about to block on the GPU until `deadline` (none: no limit, nothing
    /// to watch) with `nodes`' work in flight.
    pub(super) fn arm(&self, deadline: Option<Instant>, limit: Option<Duration>, nodes: &[String]) {
        *self.lock() = match (deadline, limit) {
            (Some(deadline), Some(limit)) => Some(Waiting {
                deadline,
                limit,
                nodes: nodes.to_vec(),
            }),
            _ => None,
        };
    }

    /// The wait ended in time.
    pub(super) fn disarm(&self) {
        *self.lock() = None;
    }

    /// The time-out error, if the engine has been blocked on the GPU for more than `grace`
    /// past its deadline: by then its own wait would have returned, had it been able to.
    pub fn overdue(&self, grace: Duration) -> Option<EngineError> {
        let waiting = self.lock().clone()?;
        (Instant::now() > waiting.deadline + grace).then_some(EngineError::GpuTimeout {
            seconds: waiting.limit.as_secs_f64(),
            nodes: waiting.nodes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_watch_is_overdue_only_past_its_deadline_and_grace() {
        let watch = GpuWatch::default();
        let nodes = vec!["blur".to_string()];
        assert!(watch.overdue(Duration::ZERO).is_none(), "nothing armed");
        let limit = Duration::from_secs(2);
        watch.arm(
            Some(Instant::now() - Duration::from_secs(3)),
            Some(limit),
            &nodes,
        );
        assert!(
            watch.overdue(Duration::from_secs(10)).is_none(),
            "within the grace"
        );
        match watch.overdue(Duration::from_secs(1)) {
            Some(EngineError::GpuTimeout { seconds, nodes }) => {
                assert_eq!(seconds, 2.0);
                assert_eq!(nodes, ["blur"]);
            }
            other => panic!("expected a time-out, got {other:?}"),
        }
        watch.disarm();
        assert!(watch.overdue(Duration::ZERO).is_none(), "disarmed");
        watch.arm(None, None, &nodes);
        assert!(
            watch.overdue(Duration::ZERO).is_none(),
            "no limit: never overdue"
        );
    }
}
