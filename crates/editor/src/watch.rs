//! Watching the node library's folders with the operating system's file events (`notify`),
//! so that a saved shader or a new manifest is seen at once, even while the pointer rests:
//! an event wakes the UI, whose next frame reloads the library.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use notify::{RecursiveMode, Watcher};

pub struct LibraryWatch {
    /// Kept alive for its events; `None` where watching failed (then only Reload helps).
    _watcher: Option<notify::RecommendedWatcher>,
    changed: Arc<AtomicBool>,
}

/// Whether a file event concerns the library: manifests and shaders.
fn is_library_file(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "ron" || e == "wgsl")
}

impl LibraryWatch {
    /// Watches `folders` (and what is below them); `wake` is called from the watcher's
    /// thread on every relevant change. Returns the watch and what could not be watched.
    pub fn start(
        folders: &[PathBuf],
        wake: impl Fn() + Send + 'static,
    ) -> (LibraryWatch, Vec<String>) {
        let changed = Arc::new(AtomicBool::new(false));
        let flag = changed.clone();
        let mut problems = Vec::new();
        let watcher = notify::recommended_watcher(move |event: notify::Result<notify::Event>| {
            let Ok(event) = event else { return };
            let relevant =
                !event.kind.is_access() && event.paths.iter().any(|p| is_library_file(p));
            if relevant {
                flag.store(true, Ordering::Release);
                wake();
            }
        });
        let watcher = match watcher {
            Ok(mut watcher) => {
                for folder in folders.iter().filter(|f| f.is_dir()) {
                    if let Err(e) = watcher.watch(folder, RecursiveMode::Recursive) {
                        problems.push(format!("cannot watch {}: {e}", folder.display()));
                    }
                }
                Some(watcher)
            }
            Err(e) => {
                problems.push(format!("cannot watch the node library's folders: {e}"));
                None
            }
        };
        (
            LibraryWatch {
                _watcher: watcher,
                changed,
            },
            problems,
        )
    }

    /// Whether a library file changed since the last call.
    pub fn take_changed(&self) -> bool {
        self.changed.swap(false, Ordering::AcqRel)
    }
}
