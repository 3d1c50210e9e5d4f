//! `harness bench policy`: MinD's latency per call split into its stages, with parameter counts
//! and the policy rates with a full re-plan every step and with chunked execution.

use std::time::Instant;

use mind::config::MindConfig;
use mind::device::MindDevice;
use mind::model::Mind;
use policy::{Image, RobotState};
use robots::random::{ChaCha8Rng, SeedableRng};
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct Stage {
    pub name: &'static str,
    pub parameters: usize,
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

#[derive(Debug, Serialize)]
pub struct Report {
    pub what: String,
    pub model: String,
    pub random_init: bool,
    /// `cpu`, `wgpu`, `cuda` or `libtorch`.
    pub device: MindDevice,
    /// The device in words (the CPU's thread count).
    pub device_detail: String,
    pub threads: usize,
    pub calls: usize,
    pub ddim_steps: usize,
    pub cfg_scale: f64,
    pub chunk: usize,
    pub execute_steps: usize,
    pub lodiff_refresh_every: usize,
    pub parameters_total: usize,
    /// Once per episode (the instruction does not change).
    pub text_encoder: Stage,
    pub stages: Vec<Stage>,
    /// LoDiff + DiffMatcher + HiDiff, medians summed: one action chunk from a new observation.
    pub full_replan_ms: f64,
    /// Policy steps per second when every step re-plans (LoDiff, matcher and HiDiff each step).
    pub full_replan_hz: f64,
    /// Policy steps per second with the config's chunked execution: HiDiff every
    /// `execute_steps`, LoDiff at most every `lodiff_refresh_every`.
    pub chunked_hz: f64,
    pub reference: &'static str,
    /// The model's full configuration (what `scripts/bench_mind_torch.py` rebuilds).
    pub config: MindConfig,
    /// Each network alone, inference and a training step (`--networks`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub networks: Vec<super::networks::Network>,
    /// The training batch of `networks`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub train_batch: Option<usize>,
}

fn median_ms(mut samples: Vec<f64>) -> (f64, f64, f64) {
    samples.sort_by(f64::total_cmp);
    (
        samples[samples.len() / 2],
        samples[0],
        samples[samples.len() - 1],
    )
}

fn time<T>(calls: usize, warmup: usize, mut f: impl FnMut() -> T) -> (f64, f64, f64) {
    for _ in 0..warmup {
        std::hint::black_box(f());
    }
    let samples = (0..calls)
        .map(|_| {
            let began = Instant::now();
            std::hint::black_box(f());
            1e3 * began.elapsed().as_secs_f64()
        })
        .collect();
    median_ms(samples)
}

/// LoDiff and HiDiff calls over a long run of the policy's schedule, per action.
fn calls_per_action(execute: usize, refresh: usize) -> (f64, f64) {
    let steps = 10_000;
    let (mut lodiff, mut hidiff, mut made) = (0, 0, None::<usize>);
    for step in (0..steps).step_by(execute) {
        if made.is_none_or(|m| step - m >= refresh) {
            lodiff += 1;
            made = Some(step);
        }
        hidiff += 1;
    }
    (lodiff as f64 / steps as f64, hidiff as f64 / steps as f64)
}

/// `calls` timed calls (after `warmup` untimed ones) of each of `mind`'s stages on a synthetic
/// frame and state.
pub fn measure(mind: &Mind, device: MindDevice, calls: usize, warmup: usize) -> Report {
    let config = &mind.config;
    let side = config.image_size as u32;
    // Content does not change the work; a fixed pattern keeps the figures reproducible.
    let image = Image {
        camera: config.camera.clone(),
        width: side,
        height: side,
        rgb: (0..side * side * 3).map(|i| (i * 7 % 256) as u8).collect(),
    };
    let state = RobotState {
        joints: [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8],
        joint_velocities: [0.0; 7],
        joint_command: [0.0; 7],
        tcp_pose: [0.3, 0.0, 1.2, 0.0, 1.0, 0.0, 0.0],
        tcp_command: [0.3, 0.0, 1.2, 0.0, 1.0, 0.0, 0.0],
        gripper_opening: 0.08,
        gripper_open: true,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let instruction = "close the lid on the box";
    let counts = mind.parameter_counts();

    let text_ms = time(calls, warmup, || {
        mind.encode_instruction(instruction).pooled.into_data()
    });
    let text = mind.encode_instruction(instruction);
    let lodiff_ms = time(calls, warmup, || {
        let first = mind.encode_image(&image).expect("a valid image");
        mind.imagine(first, &text, &mut rng).clip.into_data()
    });
    let first = mind.encode_image(&image).expect("a valid image");
    let latent = mind.imagine(first, &text, &mut rng);
    let matcher_ms = time(calls, warmup, || mind.match_latent(&latent).into_data());
    let tokens = mind.match_latent(&latent);
    let hidiff_ms = time(calls, warmup, || {
        mind.plan(
            mind.condition(&state, None, &text),
            tokens.clone(),
            &mut rng,
        )
    });

    let stage = |name, parameters, (median_ms, min_ms, max_ms): (f64, f64, f64)| Stage {
        name,
        parameters,
        median_ms,
        min_ms,
        max_ms,
    };
    let full = lodiff_ms.0 + matcher_ms.0 + hidiff_ms.0;
    let (lodiff_rate, hidiff_rate) =
        calls_per_action(config.hidiff.execute_steps, config.lodiff.refresh_every);
    let per_action_ms = lodiff_rate * (lodiff_ms.0 + matcher_ms.0) + hidiff_rate * hidiff_ms.0;
    let threads = mind::device::cpu_threads();
    let report = Report {
        what: format!(
            "MinD latency per call on a synthetic {side}x{side} frame, read back to the CPU \
             (device {device})"
        ),
        model: format!("{} ({})", config.name, mind.provenance),
        random_init: mind.random_init,
        device,
        device_detail: format!("{device}: {}", mind::device::describe(&mind.device)),
        threads,
        calls,
        ddim_steps: config.hidiff.ddim_steps,
        cfg_scale: config.hidiff.cfg_scale,
        chunk: config.dit.chunk,
        execute_steps: config.hidiff.execute_steps,
        lodiff_refresh_every: config.lodiff.refresh_every,
        parameters_total: counts.total(),
        text_encoder: stage("text encoder", counts.text, text_ms),
        stages: vec![
            stage("LoDiff-Visual", counts.lodiff(), lodiff_ms),
            stage("DiffMatcher", counts.matcher, matcher_ms),
            stage("HiDiff-Policy", counts.dit, hidiff_ms),
        ],
        full_replan_ms: full,
        full_replan_hz: 1e3 / full,
        chunked_hz: 1e3 / per_action_ms,
        reference: "paper: MinD-S 11.3 FPS on an RTX 4090 (Table 2)",
        config: config.clone(),
        networks: Vec::new(),
        train_batch: None,
    };
    report
}
