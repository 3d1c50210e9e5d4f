//! `harness bench policy`: MinD's latency per call split into its stages (LoDiff-Visual's single
//! step, DiffMatcher, HiDiff-Policy's guided DDIM), measured by `crate::bench::policy`.

use std::path::PathBuf;

use clap::Args;
use mind::config::{MindConfig, PRESETS};
use mind::device::MindDevice;
use mind::model::Mind;
use policy::ActionMode;

use crate::failure::Failure;

#[derive(Debug, Args)]
pub struct PolicyBenchArgs {
    /// The preset, built with random weights: tiny, small (MinD-S, DiT-S) or base (MinD-B, DiT-B).
    #[arg(long, default_value = "tiny", conflicts_with = "checkpoint")]
    pub config: String,
    /// Time a checkpoint's model instead of a preset.
    #[arg(long, value_name = "DIR")]
    pub checkpoint: Option<PathBuf>,
    /// Timed calls of each stage; the figures are their median (min and max shown).
    #[arg(long, default_value_t = 10)]
    pub calls: usize,
    /// Untimed calls first (allocations, caches).
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Also time each network alone (text encoder, autoencoder, 3-D UNet, DiffMatcher, DiT): an
    /// inference call and a training step (forward, backward, AdamW) at --batch.
    #[arg(long)]
    pub networks: bool,
    /// The training batch of --networks (`harness train`'s default).
    #[arg(long, default_value_t = 16, requires = "networks")]
    pub batch: usize,
    /// Where MinD computes: cpu, wgpu, cuda or libtorch (see `harness run --help`).
    #[arg(long, default_value_t = MindDevice::Cpu, value_name = "DEVICE")]
    pub device: MindDevice,
    #[arg(long)]
    pub json: bool,
}

pub fn bench_policy(args: &PolicyBenchArgs) -> Result<(), Failure> {
    if args.calls == 0 {
        return Err(Failure::Input("--calls must be at least 1".into()));
    }
    let device = args
        .device
        .open()
        .map_err(|e| Failure::Input(e.to_string()))?;
    let mind = match &args.checkpoint {
        Some(dir) => {
            Mind::load_on(dir, device).map_err(|e| Failure::Input(format!("--checkpoint: {e}")))?
        }
        None => {
            let config =
                MindConfig::preset(&args.config, ActionMode::EeDelta).ok_or_else(|| {
                    Failure::Input(format!(
                        "--config '{}': the presets are {}",
                        args.config,
                        PRESETS.join(", ")
                    ))
                })?;
            Mind::random_init_on(config, 0, device).map_err(|e| Failure::Input(e.to_string()))?
        }
    };
    if args.batch == 0 {
        return Err(Failure::Input("--batch must be at least 1".into()));
    }
    let mut report = crate::bench::policy::measure(&mind, args.device, args.calls, args.warmup);
    if args.networks {
        report.networks = crate::bench::networks::measure(
            &mind.config,
            &mind.device,
            args.batch,
            args.calls,
            args.warmup,
        )
        .map_err(Failure::Input)?;
        report.train_batch = Some(args.batch);
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("serialisable")
        );
        return Ok(());
    }
    println!(
        "MinD {} on {}; median of {} calls after {} warm-up{}",
        report.model,
        report.device_detail,
        args.calls,
        args.warmup,
        if mind.random_init {
            " (random weights: timing only)"
        } else {
            ""
        }
    );
    println!(
        "{:<16} {:>12} {:>10} {:>10} {:>10}",
        "stage", "parameters", "median ms", "min ms", "max ms"
    );
    for s in std::iter::once(&report.text_encoder).chain(&report.stages) {
        println!(
            "{:<16} {:>12} {:>10.2} {:>10.2} {:>10.2}",
            s.name, s.parameters, s.median_ms, s.min_ms, s.max_ms
        );
    }
    println!(
        "HiDiff: {} DDIM steps, CFG {} ({} rows per DiT call), chunk {}",
        report.ddim_steps,
        report.cfg_scale,
        if report.cfg_scale == 1.0 { 1 } else { 2 },
        report.chunk
    );
    println!(
        "full re-plan every step: {:.1} ms = {:.1} Hz; chunked (execute {} of {}, LoDiff every >= {} steps): {:.1} Hz policy steps",
        report.full_replan_ms,
        report.full_replan_hz,
        report.execute_steps,
        report.chunk,
        report.lodiff_refresh_every,
        report.chunked_hz
    );
    println!(
        "{} parameters in all (text encoder once per episode, not in the rates); {}",
        report.parameters_total, report.reference
    );
    if !report.networks.is_empty() {
        println!(
            "\neach network alone (median ms; training step = forward, backward, AdamW at batch {}):",
            args.batch
        );
        println!(
            "{:<14} {:>12} {:>12} {:>14}  inference input",
            "network", "parameters", "inference", "train step"
        );
        for n in &report.networks {
            println!(
                "{:<14} {:>12} {:>12.2} {:>14.2}  {}",
                n.name,
                n.parameters,
                n.inference.median_ms,
                n.train_step.median_ms,
                n.inference_input
            );
        }
    }
    Ok(())
}
