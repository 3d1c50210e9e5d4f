use std::process::ExitCode;

fn main() -> ExitCode {
    // Without a session (XDG_RUNTIME_DIR unset, as on CI and servers), Mesa's Vulkan device-select
    // layer prints an error per Vulkan instance while probing Wayland; it only orders devices, which
    // the renderer does itself. Set before any thread exists.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        // SAFETY: single-threaded here, at the top of main.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    // Mesa 22's multi-file shader disk cache keeps a shared, memory-mapped index that concurrent
    // processes update without a lock, and writes entries from a helper thread that can still be
    // running at exit. Twice a recording run (three harness processes at once, a fresh cache)
    // ended in a heap-corruption abort after its work was done; the cache is the likeliest cause
    // and saves only a few milliseconds of shader compilation per process, so it is off unless
    // asked for.
    if std::env::var_os("MESA_SHADER_CACHE_DISABLE").is_none()
        && std::env::var_os("MESA_GLSL_CACHE_DISABLE").is_none()
    {
        // SAFETY: single-threaded here, at the top of main.
        unsafe { std::env::set_var("MESA_SHADER_CACHE_DISABLE", "true") };
    }
    let code = harness::cli::main(std::env::args_os());
    exit_without_teardown(code)
}

/// Ends the process without the C library's exit handlers. Mesa's LLVM-based drivers (llvmpipe,
/// lavapipe) run global destructors at exit that can race their own worker threads: a CI run
/// aborted with "double free or corruption" after both its episodes were written. By now every
/// result is on disk and every file closed (everything `run` made is dropped), so nothing is left
/// for those handlers to do but crash.
fn exit_without_teardown(code: u8) -> ExitCode {
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    #[cfg(unix)]
    // SAFETY: _exit ends the process at once; no Rust state is used afterwards.
    unsafe {
        libc::_exit(i32::from(code))
    }
    #[cfg(not(unix))]
    ExitCode::from(code)
}
