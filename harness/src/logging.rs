//! `tracing` to stderr: `RUST_LOG` wins when set, otherwise `-v` raises the level from warnings.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

pub fn init(verbose: u8) {
    // Mesa's EGL logs an ERROR when it probes a hardware driver before settling on a software one
    // (`DRI2: failed to load driver`) although the adapter then works; a real failure to open one is
    // reported by the harness itself, so the probe stays quiet unless asked for with -v.
    let default = match verbose {
        // The progress of long commands (a training's steps, a run's episodes off a terminal)
        // is logged at info by the libraries, and shown by default.
        0 => "warn,wgpu_hal::gles::egl=off,mind=info,harness::progress=info",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}
