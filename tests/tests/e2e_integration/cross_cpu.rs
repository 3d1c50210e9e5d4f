//! Determinism across CPUs: MinD episodes recorded natively replay bit for bit (every action's
//! state hash) under `qemu-x86_64 -cpu Nehalem`, an x86-64 without AVX or FMA. On a CPU with
//! AVX2 and FMA (CI's, and most since 2015) this sends every library that picks its code path at
//! run time (matrixmultiply, glibc's libm, gemm) down another one than the recording took; the
//! IK's J J^T went through matrixmultiply's FMA kernel and made exactly this replay diverge at
//! the second action (toilet_seat_down trial 1).
//!
//! The replay re-runs the physics and the controller from the recorded actions (not MinD, nor
//! the renderer, which has its own test below: llvmpipe's images are the same across CPUs only
//! when Mesa is told to leave out AVX and FMA; see the README's Hardening section).

use std::path::Path;
use std::process::Command;

use e2e::{harness_bin, run_ok, stderr};

fn qemu() -> Option<&'static str> {
    let found = Command::new("qemu-x86_64")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if found && cfg!(target_arch = "x86_64") {
        return Some("qemu-x86_64");
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "qemu-x86_64 is missing under CI (.ci/run installs qemu-user)"
    );
    eprintln!("SKIPPED the cross-CPU replay test: it needs qemu-x86_64 (qemu-user) on x86-64");
    None
}

#[test]
fn mind_episodes_replay_bit_for_bit_on_an_instruction_set_without_avx_or_fma() {
    let Some(qemu) = qemu() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("native");
    run_ok(&[
        "--task",
        "toilet_seat_down",
        "--policy",
        "mind",
        "--appearance",
        "legacy",
        "--trials",
        "2",
        "--workers",
        "1",
        "--record",
        "mcap",
        "--out",
        out.to_str().unwrap(),
    ]);
    for trial in 0..2 {
        let recording = out.join(format!("episodes/toilet_seat_down-r0-t{trial}.mcap"));
        let natively = Command::new(harness_bin());
        let mut emulated = Command::new(qemu);
        emulated.args(["-cpu", "Nehalem"]).arg(harness_bin());
        for (how, mut command) in [
            ("natively", natively),
            ("under qemu -cpu Nehalem", emulated),
        ] {
            let output = command
                .args(["replay", "--verify"])
                .arg(&recording)
                .env_remove("RUST_LOG")
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&output.stdout).into_owned()
                + &String::from_utf8_lossy(&output.stderr);
            assert!(
                output.status.success() && text.contains("reproduce the recorded state hashes"),
                "{} replayed {how}: {text}",
                display(&recording)
            );
        }
    }
}

/// Mesa's software rasterisers compile shaders for the CPU they run on. Told to leave out AVX and
/// FMA (`GALLIUM_OVERRIDE_CPU_CAPS=sse4.1`, what every x86-64 since 2008 has), their images are the
/// same byte for byte natively and under `qemu -cpu Nehalem`, whose SSE is emulated rather than the
/// host's: with the sRGB encode the colour target used to do (a fast reciprocal square root whose
/// last bits follow the CPU), most RGB images differed.
#[test]
fn renders_are_byte_identical_on_an_emulated_cpu_with_portable_mesa_code() {
    let Some(qemu) = qemu() else {
        return;
    };
    let required = std::env::var("HARNESS_RENDER_BACKENDS").ok();
    let backends = required.clone().unwrap_or_else(|| "gl".to_string());
    for backend in backends.split(',') {
        for look in ["rlbench", "legacy"] {
            let tmp = tempfile::tempdir().unwrap();
            let render = |mut command: Command, out: &Path| {
                command
                    .args([
                        "render",
                        "--task",
                        "close_box",
                        "--appearance",
                        look,
                        "--out",
                    ])
                    .arg(out)
                    .env("WGPU_BACKEND", backend)
                    .env("GALLIUM_OVERRIDE_CPU_CAPS", "sse4.1")
                    .env_remove("RUST_LOG")
                    .output()
                    .unwrap()
            };
            let native = tmp.path().join("native");
            let output = render(Command::new(harness_bin()), &native);
            if !output.status.success() && required.is_none() {
                eprintln!("SKIPPED the cross-CPU render test: no {backend} adapter here");
                return;
            }
            assert!(output.status.success(), "{}", stderr(&output));
            let emulated = tmp.path().join("emulated");
            let mut command = Command::new(qemu);
            command.args(["-cpu", "Nehalem"]).arg(harness_bin());
            let output = render(command, &emulated);
            assert!(output.status.success(), "under qemu: {}", stderr(&output));
            let mut images = 0;
            for entry in std::fs::read_dir(&native).unwrap() {
                let path = entry.unwrap().path();
                if path.extension().is_some_and(|e| e == "png") {
                    let other = emulated.join(path.file_name().unwrap());
                    assert!(
                        std::fs::read(&path).unwrap() == std::fs::read(&other).unwrap(),
                        "{} ({backend}, {look}) differs natively and under qemu -cpu Nehalem",
                        display(&path)
                    );
                    images += 1;
                }
            }
            // Five cameras, each RGB, depth and segmentation.
            assert_eq!(images, 15, "{backend}, {look}");
        }
    }
}

fn display(path: &Path) -> String {
    path.file_name().unwrap().to_string_lossy().into_owned()
}
