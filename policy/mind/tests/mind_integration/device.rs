//! MinD on burn's wgpu backend, and on its LibTorch backend (`--features tch`), agrees with the
//! CPU (`flex`): every network's forward output and a few co-training steps of the tiny preset,
//! from the same seed.
//!
//! wgpu needs an adapter (any GPU, or Mesa's lavapipe). Without one the tests say so and pass,
//! unless `MIND_TEST_WGPU=required` (CI sets it), where a missing adapter fails them.

use crate::state;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::Device;
use mind::config::MindConfig;
use mind::device::MindDevice;
use mind::layers::{from_vec, to_vec};
use mind::model::Mind;
use mind::train::{losses, Batch, LossWeights};
use policy::{ActionMode, Image};
use robots::random::{uniform, ChaCha8Rng, SeedableRng};

/// Relative tolerance: float32 kernels that sum in another order (GPU matmul tiles, tree
/// reductions) differ from the CPU's in the last bits, and those differences grow through the
/// layers; 1e-3 of the output's scale holds for every network here with a wide margin.
const TOLERANCE: f64 = 1e-3;

fn wgpu() -> Option<Device> {
    // Burn's autotuner times every candidate kernel of each new shape, 3 to 10 times; on a
    // software rasteriser that is most of the test's time. The test is about agreement, not
    // speed: the fewest candidates (unless CUBECL_AUTOTUNE_LEVEL says otherwise), each timed once.
    static SETTINGS: std::sync::Once = std::sync::Once::new();
    SETTINGS.call_once(|| {
        use cubecl::config::autotune::AutotuneLevel;
        use cubecl::config::{CubeClRuntimeConfig, RuntimeConfig};
        let mut config = CubeClRuntimeConfig::from_current_dir().override_from_env();
        if std::env::var_os("CUBECL_AUTOTUNE_LEVEL").is_none() {
            config.autotune.level = AutotuneLevel::Minimal;
        }
        config.autotune.bench.min_samples = 1;
        config.autotune.bench.max_samples = 1;
        CubeClRuntimeConfig::try_set(config);
    });
    match MindDevice::Wgpu.open() {
        Ok(device) => Some(device),
        Err(e) if std::env::var("MIND_TEST_WGPU").as_deref() == Ok("required") => {
            panic!("MIND_TEST_WGPU=required but {e}")
        }
        Err(e) => {
            eprintln!("skipped: {e}");
            None
        }
    }
}

/// The tiny preset at a quarter of its pixels and with three DDIM steps: the same networks, layers
/// and kernels, in a fraction of the time on CI's software rasteriser, where each kernel's work
/// and burn's autotuning of it are most of the test's time.
fn tiny() -> MindConfig {
    let mut config = MindConfig::preset("tiny", ActionMode::EePose).unwrap();
    config.image_size = 64;
    config.hidiff.ddim_steps = 3;
    config
}

/// The largest difference relative to the largest magnitude of the CPU's output.
fn relative_difference(cpu: &[f32], gpu: &[f32]) -> f64 {
    assert_eq!(cpu.len(), gpu.len());
    let scale = cpu
        .iter()
        .fold(0f64, |m, v| m.max(v.abs() as f64))
        .max(1e-6);
    let worst = cpu
        .iter()
        .zip(gpu)
        .fold(0f64, |m, (a, b)| m.max((a - b).abs() as f64));
    worst / scale
}

fn agree(what: &str, cpu: Vec<f32>, other: Vec<f32>, device: &str) {
    let d = relative_difference(&cpu, &other);
    eprintln!(
        "{what}: {} values, max |cpu - {device}| / max |cpu| = {d:.2e}",
        cpu.len()
    );
    assert!(
        d.is_finite() && d < TOLERANCE,
        "{what}: {device} differs from the CPU by {d:.2e}"
    );
    assert!(
        cpu.iter().any(|v| *v != 0.0),
        "{what}: an all-zero output compares nothing"
    );
}

fn image() -> Image {
    Image {
        camera: "front".into(),
        width: 128,
        height: 128,
        rgb: (0..128 * 128 * 3).map(|i| (i * 13 % 251) as u8).collect(),
    }
}

/// Every network's output, in the order the policy calls them.
fn forward_outputs(mind: &Mind) -> Vec<(&'static str, Vec<f32>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let text = mind.encode_instruction("close the box");
    let first = mind.encode_image(&image()).unwrap();
    let latent = mind.imagine(first.clone(), &text, &mut rng);
    let tokens = mind.match_latent(&latent);
    let condition = mind.condition(&state(), None, &text);
    let chunk = mind.config.dit.chunk * mind.config.actions.dim();
    let x: Vec<f64> = (0..chunk)
        .map(|i| ((i * 37 % 17) as f64 - 8.0) / 8.0)
        .collect();
    let noise = mind.guided_prediction(&x, 40, &condition, &tokens, mind.config.hidiff.cfg_scale);
    let plan = mind.plan(condition.clone(), tokens.clone(), &mut rng);
    vec![
        ("text encoder (tokens)", to_vec(text.tokens)),
        ("text encoder (pooled)", to_vec(text.pooled)),
        ("autoencoder (encode)", to_vec(first)),
        ("3-D UNet (LoDiff single step)", to_vec(latent.clip)),
        ("DiffMatcher (z_t)", to_vec(tokens)),
        (
            "DiT (guided noise)",
            noise.iter().map(|v| *v as f32).collect(),
        ),
        (
            "HiDiff (3 DDIM steps)",
            plan.iter().flatten().map(|v| *v as f32).collect(),
        ),
    ]
}

/// Random weights drawn for `device` equal the CPU's (both are drawn on the CPU), every network's
/// output agrees within the tolerance, a saved checkpoint loaded on `device` acts bit for bit as
/// the model it was saved from, and a second model from the same seed gives the same outputs.
fn networks_agree_with_the_cpu(device: Device, name: &str) {
    let cpu = Mind::random_init_on(tiny(), 11, Device::flex()).unwrap();
    let on_device = Mind::random_init_on(tiny(), 11, device.clone()).unwrap();
    let outputs = forward_outputs(&on_device);
    for ((what, a), (_, b)) in forward_outputs(&cpu).into_iter().zip(outputs.clone()) {
        agree(what, a, b, name);
    }
    let dir = tempfile::tempdir().unwrap();
    cpu.save(dir.path()).unwrap();
    let loaded = Mind::load_on(dir.path(), device).unwrap();
    assert_eq!(
        forward_outputs(&loaded),
        outputs,
        "the same weights on the same device gave different outputs"
    );
}

#[test]
fn every_network_agrees_with_the_cpu_on_wgpu_and_follows_its_seed() {
    let Some(gpu) = wgpu() else { return };
    networks_agree_with_the_cpu(gpu, "wgpu");
}

#[cfg(feature = "tch")]
#[test]
fn every_network_agrees_with_the_cpu_on_libtorch_and_follows_its_seed() {
    networks_agree_with_the_cpu(MindDevice::LibTorch.open().unwrap(), "libtorch");
}

/// A co-training batch of latent clips (the recipe's second stage), from `seed`.
fn batch(mind: &Mind, seed: u64) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let config = &mind.config;
    let b = 2;
    let side = config.image_size / 8;
    let shape = [
        b,
        config.autoencoder.latent_channels,
        config.frames,
        side,
        side,
    ];
    let n: usize = shape.iter().product();
    let latents = (0..n)
        .map(|_| uniform(&mut rng, -1.0, 1.0) as f32)
        .collect();
    let state_dim = config.condition_state_dim();
    let states = (0..b * state_dim)
        .map(|_| uniform(&mut rng, -1.0, 1.0) as f32)
        .collect();
    let dim = config.dit.chunk * config.actions.dim();
    let actions = (0..b * dim)
        .map(|_| uniform(&mut rng, -1.0, 1.0) as f32)
        .collect();
    Batch {
        frames: None,
        latents: Some(from_vec(latents, shape, &mind.device)),
        instructions: vec!["close the box".into(), "put the rubbish in the bin".into()],
        states: from_vec(states, [b, state_dim], &mind.device),
        actions: from_vec(
            actions,
            [b, config.dit.chunk, config.actions.dim()],
            &mind.device,
        ),
    }
}

/// Two AdamW steps of the co-training loss; the loss of each and every network's output after.
fn train(device: Device) -> (Vec<f64>, Vec<(&'static str, Vec<f32>)>) {
    let mut mind = Mind::random_init_on(tiny(), 9, device.autodiff()).unwrap();
    let mut optimizer = AdamWConfig::new().with_weight_decay(1e-4).init();
    let mut totals = Vec::new();
    for step in 0..2 {
        let batch = batch(&mind, step);
        let mut rng = ChaCha8Rng::seed_from_u64(100 + step);
        let (loss, values) = losses(&mind, &batch, &LossWeights::default(), &mut rng);
        let grads = GradientsParams::from_grads(loss.backward(), &mind.net);
        mind.net = optimizer.step(1e-3, mind.net.clone(), grads);
        totals.push(values.total);
    }
    (totals, forward_outputs(&mind))
}

/// Two AdamW steps on `device` give the CPU's losses and outputs within the tolerance.
fn training_agrees_with_the_cpu(device: Device, name: &str) {
    let (cpu_losses, cpu_after) = train(Device::flex());
    let (losses, after) = train(device);
    eprintln!("losses: cpu {cpu_losses:?}, {name} {losses:?}");
    for (a, b) in cpu_losses.iter().zip(&losses) {
        assert!(
            ((a - b) / a).abs() < TOLERANCE,
            "a training loss differs: cpu {a}, {name} {b}"
        );
    }
    for ((what, a), (_, b)) in cpu_after.into_iter().zip(after) {
        agree(&format!("{what} after 2 AdamW steps"), a, b, name);
    }
}

#[test]
fn training_steps_agree_with_the_cpu_on_wgpu() {
    let Some(gpu) = wgpu() else { return };
    training_agrees_with_the_cpu(gpu, "wgpu");
}

#[cfg(feature = "tch")]
#[test]
fn training_steps_agree_with_the_cpu_on_libtorch() {
    let device = MindDevice::LibTorch.open().unwrap();
    training_agrees_with_the_cpu(device.clone(), "libtorch");
    // A training is a pure function of its seed on one device: PyTorch's CPU kernels run in a
    // fixed order for a fixed thread count (wgpu's autotuner picks kernels by timing, so there
    // the CPU stays the reference).
    assert_eq!(
        train(device.clone()),
        train(device),
        "two trainings on libtorch from the same seed differ"
    );
}
