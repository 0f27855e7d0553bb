//! Temporaries that must not outlive an interrupted process. A signal ends the process
//! without running destructors, so every temporary [`crate::write_atomic`] creates is listed
//! here while it exists, and [`remove_temporaries_on_signals`] removes the listed ones on
//! SIGINT, SIGTERM or SIGHUP before exiting.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Runs `create` (which makes a temporary and returns it with its path) with the list held,
/// so that a signal cannot fall between the creation and the listing.
pub(crate) fn create_listed<T>(
    create: impl FnOnce() -> std::io::Result<(T, PathBuf)>,
) -> std::io::Result<T> {
    let mut live = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    let (value, path) = create()?;
    live.push(path);
    Ok(value)
}

/// Runs `work` with the list held: a signal arriving meanwhile is handled only once it is
/// done (for an in-place rewrite, which cannot be undone half-way).
pub(crate) fn uninterrupted<T>(work: impl FnOnce() -> T) -> T {
    let _live = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    work()
}

/// Takes a temporary off the list once it was renamed into place or removed.
pub(crate) fn unlist(path: &Path) {
    let mut live = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    live.retain(|p| p != path);
}

/// The temporaries that exist now (for tests and diagnostics).
pub fn live_temporaries() -> Vec<PathBuf> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// Child processes writing into temporaries (a video encoder): ended before the sweep, so
/// that none recreates its file after it is removed.
static CHILDREN: Mutex<Vec<u32>> = Mutex::new(Vec::new());

/// Lists a child process to be killed on a signal that ends the process.
pub fn list_child(pid: u32) {
    CHILDREN.lock().unwrap_or_else(|e| e.into_inner()).push(pid);
}

/// Takes a child off the list once it has ended.
pub fn unlist_child(pid: u32) {
    CHILDREN
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .retain(|p| *p != pid);
}

/// Kills the listed children and waits for them, so that their files are closed.
#[cfg(unix)]
fn kill_children() {
    let children = CHILDREN.lock().unwrap_or_else(|e| e.into_inner());
    for &pid in children.iter() {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            continue;
        };
        // SAFETY: signals and reaps a child this process started and still lists.
        unsafe {
            libc::kill(pid, libc::SIGKILL);
            libc::waitpid(pid, std::ptr::null_mut(), 0);
        }
    }
}

/// Removes every listed temporary, after ending the children that write into them. Holds
/// the list so that none is created meanwhile.
fn remove_all() {
    #[cfg(unix)]
    kill_children();
    let live = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    for path in live.iter() {
        let _ = std::fs::remove_file(path);
    }
    // The lock is kept (leaked) on purpose: the process is about to exit, and no new
    // temporary may appear after the sweep.
    std::mem::forget(live);
}

/// Once set, the first SIGINT or SIGTERM asks the work to stop instead of ending the process
/// (see [`stop_gracefully`]); this runs then.
static ON_STOP: Mutex<Option<fn(i32)>> = Mutex::new(None);
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);
/// The signal that asked the work to stop (0: none).
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

/// What runs when a signal ends the process, after the temporaries are removed and before
/// the exit: a batch's closing report ([`last_words_on_signal`]).
type LastWords = Box<dyn Fn(i32) + Send>;
static LAST_WORDS: Mutex<Option<LastWords>> = Mutex::new(None);

/// Sets what runs when a signal ends the process (a report's closing summary), or clears
/// it (`None`) once the work has given that report itself.
pub fn last_words_on_signal(words: Option<LastWords>) {
    *LAST_WORDS.lock().unwrap_or_else(|e| e.into_inner()) = words;
}

/// From now on the first SIGINT or SIGTERM only asks the work to stop ([`stop_requested`]
/// turns true, and `on_stop` runs to say so): a batch finishes the item in hand and writes
/// it whole. A second signal (or SIGHUP) ends the process as before, temporaries removed.
pub fn stop_gracefully(on_stop: fn(i32)) {
    *ON_STOP.lock().unwrap_or_else(|e| e.into_inner()) = Some(on_stop);
}

/// Whether a signal asked the work to stop (after [`stop_gracefully`]).
pub fn stop_requested() -> bool {
    STOP_REQUESTED.load(Ordering::SeqCst)
}

/// The exit code for work a signal stopped: 128 + its number, as a shell reports a process
/// that signal ended (130 for SIGINT, 143 for SIGTERM); `None` if none did.
pub fn stop_exit_code() -> Option<u8> {
    match STOP_SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        signal => u8::try_from(128 + signal).ok(),
    }
}

/// Installs a handler thread for SIGINT, SIGTERM and SIGHUP: it removes the temporaries and
/// exits at once with 128 + the signal's number, as a shell reports a process killed by it
/// (unless [`stop_gracefully`] turned the first one into a request). Call once, early in
/// `main`; `on_signal` runs first (to print a line, say).
#[cfg(unix)]
pub fn remove_temporaries_on_signals(on_signal: fn(i32)) -> std::io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new()
        .name("signal cleanup".to_string())
        .spawn(move || {
            for signal in signals.forever() {
                let on_stop = *ON_STOP.lock().unwrap_or_else(|e| e.into_inner());
                if let Some(on_stop) = on_stop
                    && signal != SIGHUP
                    && !STOP_REQUESTED.swap(true, Ordering::SeqCst)
                {
                    STOP_SIGNAL.store(signal, Ordering::SeqCst);
                    on_stop(signal);
                    continue;
                }
                on_signal(signal);
                remove_all();
                if let Some(words) = &*LAST_WORDS.lock().unwrap_or_else(|e| e.into_inner()) {
                    words(signal);
                }
                // `_exit`, not `exit`: exit handlers of GPU drivers may wait for the work in
                // flight, which is what the user is interrupting.
                // SAFETY: ends the process; nothing runs after it.
                unsafe { libc::_exit(128 + signal) };
            }
        })?;
    Ok(())
}

#[cfg(not(unix))]
pub fn remove_temporaries_on_signals(_on_signal: fn(i32)) -> std::io::Result<()> {
    Ok(())
}
