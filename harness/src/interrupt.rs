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

/// From now on SIGINT and SIGTERM stop the run instead of killing the process.
pub fn on_signals_stop_the_run() {
    #[cfg(unix)]
    unsafe {
        for signal in [libc::SIGINT, libc::SIGTERM] {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = record as extern "C" fn(libc::c_int) as libc::sighandler_t;
            // SA_RESETHAND: the second signal kills; SA_RESTART: reads and writes go on.
            action.sa_flags = libc::SA_RESETHAND | libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}

/// Writes past `ulimit -f` fail with EFBIG (reported, exit code 3) instead of killing the process.
pub fn file_size_limit_is_an_error() {
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}
