//! `harness bench render`: renders per second of a scene's cameras (the anchor scene's, or a
//! task's), and control steps with one render each.

use policy::ActionMode;
use serde::Serialize;

use super::{q_target, timed, Spread};
use crate::render::{self, CameraRequest, Outputs, RenderOptions, Renderer};
use crate::sim::{SimConfig, World};

#[derive(Debug, Serialize)]
pub struct RenderBenchResult {
    pub adapter: render::gpu::AdapterReport,
    pub image_size: u32,
    pub msaa: bool,
    pub shadows: bool,
    pub appearance: render::Appearance,
    /// Front camera, RGB only, read back to the CPU.
    pub front_rgb_renders_per_s: Spread,
    /// Front and wrist cameras in one call, RGB only: calls per second.
    pub front_and_wrist_renders_per_s: Spread,
    /// Front camera with RGB, depth and segmentation.
    pub front_rgb_depth_segmentation_renders_per_s: Spread,
    /// One front RGB render plus one control step of physics at the anchors' settings (dt 2 ms,
    /// 25 substeps), the anchors' "control steps / s, lean render".
    pub control_steps_with_render_per_s: Spread,
    pub repeats: usize,
}

/// `repeats` timed runs of `seconds` each, at `size` x `size` with `options`.
pub fn measure(
    scene: &tasks::Scene,
    repeats: usize,
    seconds: f64,
    size: u32,
    options: RenderOptions,
) -> Result<RenderBenchResult, String> {
    let anchor = SimConfig {
        physics_hz: 500.0,
        ..SimConfig::default()
    };
    let mut world = World::new(scene, anchor).map_err(|e| e.to_string())?;
    world.cameras = options.appearance.cameras(&world.cameras);
    let gpu = render::gpu::open(None).map_err(|e| e.to_string())?;
    let mut renderer = Renderer::with_options(gpu, options);
    renderer.load(&world).map_err(|e| e.to_string())?;
    let camera = |name: &str| CameraRequest {
        name: name.to_string(),
        width: size,
        height: size,
    };
    let front = [camera("front")];
    let both = [camera("front"), camera("wrist")];
    // Warm up: the first frames compile shaders and allocate targets.
    for _ in 0..5 {
        renderer
            .render(&world, &both, Outputs::ALL)
            .map_err(|e| e.to_string())?;
    }
    let (mut one, mut two, mut all, mut control) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut never = |_: &World| false;
    for _ in 0..repeats {
        one.push(timed(seconds, || {
            renderer
                .render(&world, &front, Outputs::RGB)
                .map(|_| ())
                .map_err(|e| e.to_string())
        })?);
        two.push(timed(seconds, || {
            renderer
                .render(&world, &both, Outputs::RGB)
                .map(|_| ())
                .map_err(|e| e.to_string())
        })?);
        all.push(timed(seconds, || {
            renderer
                .render(&world, &front, Outputs::ALL)
                .map(|_| ())
                .map_err(|e| e.to_string())
        })?);
        control.push(timed(seconds, || {
            let q = q_target(world.time());
            let action = [q[0], q[1], q[2], q[3], q[4], q[5], q[6], 1.0];
            world
                .act(ActionMode::JointPosition, &action, &mut never)
                .map_err(|e| e.to_string())?;
            renderer
                .render(&world, &front, Outputs::RGB)
                .map(|_| ())
                .map_err(|e| e.to_string())
        })?);
    }
    let result = RenderBenchResult {
        adapter: renderer.adapter().clone(),
        image_size: size,
        msaa: options.msaa,
        shadows: options.shadows,
        appearance: options.appearance,
        front_rgb_renders_per_s: Spread::of(one),
        front_and_wrist_renders_per_s: Spread::of(two),
        front_rgb_depth_segmentation_renders_per_s: Spread::of(all),
        control_steps_with_render_per_s: Spread::of(control),
        repeats: repeats,
    };
    Ok(result)
}
