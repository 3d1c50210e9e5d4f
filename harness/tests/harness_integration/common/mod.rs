//! What the render tests share: the backends CI requires, renderers on them, golden images and
//! the comparison that tolerates driver noise.

// Each test crate uses its own part of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use harness::render::{self, Renderer};

pub fn backends() -> Vec<(&'static str, wgpu::Backends)> {
    let all = [
        ("gl", wgpu::Backends::GL),
        ("vulkan", wgpu::Backends::VULKAN),
    ];
    match std::env::var("HARNESS_RENDER_BACKENDS") {
        Ok(list) => {
            let wanted: Vec<&str> = list.split(',').map(str::trim).collect();
            all.into_iter()
                .filter(|(name, _)| wanted.contains(name))
                .collect()
        }
        Err(_) => all
            .into_iter()
            .filter(|(name, b)| {
                let ok = render::gpu::open(Some(*b)).is_ok();
                if !ok {
                    eprintln!(
                        "render tests: backend {name} unavailable here, skipped (CI requires it)"
                    );
                }
                ok
            })
            .collect(),
    }
}

/// The legacy look: the golden images from before RLBench parity must stay as they were.
pub fn open(backend: wgpu::Backends) -> Renderer {
    open_with(backend, render::RenderOptions::legacy())
}

/// `WGPU_BACKEND` would override the backend a test asks for; the tests choose it themselves.
pub fn open_with(backend: wgpu::Backends, options: render::RenderOptions) -> Renderer {
    assert!(
        std::env::var("WGPU_BACKEND").is_err(),
        "unset WGPU_BACKEND for the render tests; HARNESS_RENDER_BACKENDS picks them"
    );
    Renderer::with_options(
        render::gpu::open(Some(backend)).expect("backend required by HARNESS_RENDER_BACKENDS"),
        options,
    )
}

pub fn golden_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"))
}

/// Why two images differ beyond driver noise, or `None` when they match: at most 1% of pixels may
/// differ by more than 24 levels in a channel, and the mean difference must stay under 2 levels.
pub fn compare(got: &[u8], want: &[u8]) -> Option<String> {
    if got.len() != want.len() {
        return Some(format!(
            "sizes differ: {} vs {} bytes",
            got.len(),
            want.len()
        ));
    }
    let pixels = got.len() / 3;
    let mut far = 0;
    let mut total = 0u64;
    for (a, b) in got.chunks_exact(3).zip(want.chunks_exact(3)) {
        let d = (0..3)
            .map(|c| (a[c] as i32 - b[c] as i32).unsigned_abs())
            .max()
            .unwrap();
        total += (0..3)
            .map(|c| (a[c] as i32 - b[c] as i32).unsigned_abs() as u64)
            .sum::<u64>();
        if d > 24 {
            far += 1;
        }
    }
    let mean = total as f64 / (pixels * 3) as f64;
    if far * 100 > pixels || mean > 2.0 {
        Some(format!(
            "{far} of {pixels} pixels differ by more than 24 levels; mean difference {mean:.2}"
        ))
    } else {
        None
    }
}
