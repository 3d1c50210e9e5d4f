//! SIGINT and SIGTERM during a run: the first one stops it cleanly (no new episode starts, the
//! running ones are abandoned at their next step, everything finished is already written), and
//! the command exits with 128 + the signal's number, as a shell reports a killed process. A second
//! signal ends the process at once (the default action is restored after the first).
//!
//! SIGXFSZ (a file grew past `ulimit -f`) is ignored for every command, so that the write fails
//! with an error the harness reports (the I/O exit code, the path) instead of killing it.

use std::sync::atomic::{AtomicI32, Ordering};

/// The signal that asked the run to stop; 0: none.
static REQUESTED: AtomicI32 = AtomicI32::new(0);

/// The signal received since [`on_signals_stop_the_run`], if any.
pub fn requested() -> Option<i32> {
    match REQUESTED.load(Ordering::Relaxed) {
        0 => None,
        signal => Some(signal),
    }
}

/// The name of a signal the run stops on.
pub fn name(signal: i32) -> &'static str {
    match signal {
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

#[cfg(unix)]
extern "C" fn record(signal: libc::c_int) {
    // Only an atomic store: anything else is not async-signal-safe.
    REQUESTED.store(signal, Ordering::Relaxed);
}

/// While this lives, SIGINT and SIGTERM stop the run instead of killing the process; dropping it
/// puts the previous handlers back and forgets a signal received, so that a long-lived process
/// (the Python package calls the CLI in process) does not abandon every later rollout after one
/// Ctrl-C.
#[must_use = "the handlers are removed when the guard is dropped"]
pub struct StopOnSignals {
    #[cfg(unix)]
    previous: Vec<(libc::c_int, libc::sigaction)>,
}

/// From now on, until the guard is dropped, SIGINT and SIGTERM stop the run.
pub fn on_signals_stop_the_run() -> StopOnSignals {
    REQUESTED.store(0, Ordering::Relaxed);
    #[cfg(unix)]
    {
        let mut previous = Vec::new();
        for signal in [libc::SIGINT, libc::SIGTERM] {
            // SAFETY: a zeroed sigaction is a valid value of the C struct; the handler only stores
            // to an atomic, which is async-signal-safe; both pointers are to live locals.
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = record as extern "C" fn(libc::c_int) as libc::sighandler_t;
                // SA_RESETHAND: the second signal kills; SA_RESTART: reads and writes go on.
                action.sa_flags = libc::SA_RESETHAND | libc::SA_RESTART;
                libc::sigemptyset(&mut action.sa_mask);
                let mut old: libc::sigaction = std::mem::zeroed();
                if libc::sigaction(signal, &action, &mut old) == 0 {
                    previous.push((signal, old));
                } else {
                    tracing::warn!(
                        "cannot handle {}: {}; it kills the process",
                        name(signal),
                        std::io::Error::last_os_error()
                    );
                }
            }
        }
        StopOnSignals { previous }
    }
    #[cfg(not(unix))]
    StopOnSignals {}
}

impl Drop for StopOnSignals {
    fn drop(&mut self) {
        #[cfg(unix)]
        for (signal, old) in &self.previous {
            // SAFETY: `old` is the action sigaction returned for this signal.
            unsafe {
                libc::sigaction(*signal, old, std::ptr::null_mut());
            }
        }
        REQUESTED.store(0, Ordering::Relaxed);
    }
}

/// Writes past `ulimit -f` fail with EFBIG (reported, exit code 3) instead of killing the process.
pub fn file_size_limit_is_an_error() {
    // SAFETY: SIG_IGN is a valid disposition for SIGXFSZ.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::{on_signals_stop_the_run, requested};

    fn handler(signal: libc::c_int) -> libc::sighandler_t {
        // SAFETY: a query (no new action) into a zeroed struct.
        unsafe {
            let mut current: libc::sigaction = std::mem::zeroed();
            assert_eq!(libc::sigaction(signal, std::ptr::null(), &mut current), 0);
            current.sa_sigaction
        }
    }

    #[test]
    fn a_run_stops_on_a_signal_and_leaves_no_trace_once_it_is_over() {
        let before = handler(libc::SIGTERM);
        {
            let _guard = on_signals_stop_the_run();
            assert_ne!(handler(libc::SIGTERM), before);
            // SAFETY: raising a signal this process handles.
            unsafe {
                libc::raise(libc::SIGTERM);
            }
            assert_eq!(requested(), Some(libc::SIGTERM));
        }
        assert_eq!(requested(), None, "a later run would stop at once");
        assert_eq!(
            handler(libc::SIGTERM),
            before,
            "the previous handler is back"
        );
        assert_eq!(handler(libc::SIGINT), before);
    }
}
