//! `harness doctor` and `harness render`: is rendering possible here, and what does a scene look like.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use serde::Serialize;

use crate::failure::Failure;
use crate::render::{self, CameraRequest, Outputs, Renderer};
use crate::sim::{scenes, SimConfig, World};

/// Built-in scenes to look at until the tasks (issue #5) bring their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BuiltinScene {
    /// The performance-anchor scene: Panda on a table, five cubes.
    Anchor,
    /// The Panda alone on a table.
    Robot,
}

impl BuiltinScene {
    pub fn scene(self) -> tasks::Scene {
        match self {
            BuiltinScene::Anchor => scenes::anchor_scene(),
            BuiltinScene::Robot => scenes::robot_on_table(robots::panda::READY),
        }
    }
}

#[derive(Debug, Args)]
pub struct DoctorArgs {
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A task to render (its episode for --seed); see `harness list`.
    #[arg(long, conflicts_with = "scene")]
    pub task: Option<String>,
    /// The episode's seed (with --task).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The task variation (with --task): its index or name (`harness list` shows them).
    #[arg(long, default_value = "0")]
    pub variation: String,
    /// Visual perturbations of the task's scene, as on runs (`FACTOR[=LEVEL],...`), drawn from
    /// --seed.
    #[arg(long, requires = "task")]
    pub perturb: Option<String>,
    /// A built-in scene to render instead of a task.
    #[arg(long, value_enum, default_value = "anchor")]
    pub scene: BuiltinScene,
    /// A camera of the scene, or `all`.
    #[arg(long, default_value = "all")]
    pub camera: String,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 128)]
    pub size: u32,
    /// Folder for the PNGs: CAMERA_rgb.png, CAMERA_depth.png (16-bit, millimetres),
    /// CAMERA_segmentation.png (16-bit ids) and scene.json (what each id is, camera intrinsics and poses).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub quality: QualityArgs,
}

/// The look and image quality; by default what runs render (RLBench's appearance with shadows,
/// no MSAA).
#[derive(Debug, Args)]
pub struct QualityArgs {
    /// RLBench's camera rig, room and materials, or the flat look from before them (`legacy`).
    #[arg(long, value_enum, default_value_t = render::Appearance::Rlbench)]
    pub appearance: render::Appearance,
    /// 4x multisampled RGB.
    #[arg(long)]
    pub msaa: bool,
    /// A shadow map for the directional light (on by default with `--appearance rlbench`).
    #[arg(long, conflicts_with = "no_shadows")]
    pub shadows: bool,
    /// No shadow map.
    #[arg(long)]
    pub no_shadows: bool,
}

impl QualityArgs {
    pub fn options(&self) -> render::RenderOptions {
        let default = render::RenderOptions::for_appearance(self.appearance);
        render::RenderOptions {
            msaa: self.msaa,
            shadows: (default.shadows || self.shadows) && !self.no_shadows,
            appearance: self.appearance,
        }
    }

    /// The options in words, as benchmark tables print them.
    pub fn describe(&self) -> String {
        let o = self.options();
        format!(
            "{} appearance, {}, {}",
            o.appearance,
            if o.shadows { "shadows" } else { "no shadows" },
            if o.msaa { "4x MSAA" } else { "no MSAA" }
        )
    }
}

#[derive(Serialize)]
struct DoctorReport {
    adapter: render::gpu::AdapterReport,
    wgpu_backend_env: Option<String>,
    first_render_ms: f64,
    render_ms_median_of_20: f64,
    image: String,
    /// For a software rasteriser: whether Mesa was told to compile for SSE4.1 or less, so that its
    /// images are the same on every x86-64 CPU (README, Hardening). None on a GPU.
    portable_across_cpus: Option<bool>,
}

pub fn doctor(args: DoctorArgs) -> Result<(), Failure> {
    let gpu = render::gpu::open(None).map_err(|e| Failure::Negative(e.to_string()))?;
    let world = World::new(&scenes::anchor_scene(), SimConfig::default())
        .map_err(|e| Failure::Negative(e.to_string()))?;
    let mut renderer = Renderer::new(gpu);
    renderer
        .load(&world)
        .map_err(|e| Failure::Negative(e.to_string()))?;
    let request = [CameraRequest {
        name: "front".into(),
        width: 128,
        height: 128,
    }];
    let started = Instant::now();
    let frames = renderer
        .render(&world, &request, Outputs::RGB)
        .map_err(|e| Failure::Negative(e.to_string()))?;
    let first = started.elapsed().as_secs_f64() * 1e3;
    let mut times = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        renderer
            .render(&world, &request, Outputs::RGB)
            .map_err(|e| Failure::Negative(e.to_string()))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let rgb = frames[0].rgb.as_ref().expect("rgb requested");
    let distinct = rgb
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect::<std::collections::HashSet<_>>()
        .len();
    let report = DoctorReport {
        adapter: renderer.adapter().clone(),
        wgpu_backend_env: std::env::var("WGPU_BACKEND").ok(),
        first_render_ms: first,
        render_ms_median_of_20: times[times.len() / 2],
        image: if distinct > 8 {
            format!("ok ({distinct} distinct colours)")
        } else {
            format!("suspicious: only {distinct} distinct colours")
        },
        portable_across_cpus: (renderer.adapter().device_type == "Cpu")
            .then(render::gpu::mesa_code_is_portable),
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("serialisable")
        );
    } else {
        let a = &report.adapter;
        println!("adapter:  {} ({}, {})", a.name, a.backend, a.device_type);
        println!("driver:   {} {}", a.driver, a.driver_info);
        println!(
            "WGPU_BACKEND: {}",
            report
                .wgpu_backend_env
                .as_deref()
                .unwrap_or("(unset: all backends tried)")
        );
        println!("test render (anchor scene, front camera, 128x128 RGB): first {:.1} ms, then median {:.2} ms of 20", report.first_render_ms, report.render_ms_median_of_20);
        println!("image:    {}", report.image);
        match report.portable_across_cpus {
            Some(true) => println!(
                "images:   independent of the CPU model: Mesa's CPU features are capped at \
                 SSE4.1 or less (checked against qemu's Nehalem; README, Hardening)"
            ),
            Some(false) => println!(
                "images:   may differ in single pixels on another CPU model; \
                 GALLIUM_OVERRIDE_CPU_CAPS=sse4.1 makes them the same everywhere, at about a \
                 quarter of the render speed (README, Hardening)"
            ),
            None => {}
        }
    }
    Ok(())
}

pub fn render(args: RenderArgs) -> Result<(), Failure> {
    if args.size == 0 || args.size > 4096 {
        return Err(Failure::Input(format!(
            "--size must be in 1..=4096, got {}",
            args.size
        )));
    }
    let mut world = match &args.task {
        Some(name) => {
            let task = tasks::lookup(name).map_err(Failure::Input)?;
            let variation = crate::cli::list::find_variation(task.as_ref(), &args.variation)?;
            let mut episode =
                tasks::episode(task.as_ref(), variation, args.seed).map_err(Failure::Input)?;
            // The appearance's rig first, so that camera jitter moves the cameras it renders.
            let appearance = args.quality.options().appearance;
            episode.scene.cameras = appearance.cameras(&episode.scene.cameras);
            crate::perturb::Perturbations::parse(args.perturb.as_deref().unwrap_or(""))
                .map_err(Failure::Input)?
                .apply(&mut episode.scene, args.seed);
            crate::engine::start_world(&episode, SimConfig::default())
                .map_err(|e| Failure::Negative(e.to_string()))?
        }
        None => World::new(&args.scene.scene(), SimConfig::default())
            .map_err(|e| Failure::Negative(e.to_string()))?,
    };
    let options = args.quality.options();
    world.cameras = options.appearance.cameras(&world.cameras);
    let names: Vec<String> = if args.camera == "all" {
        world.cameras.iter().map(|c| c.name.clone()).collect()
    } else if world.cameras.iter().any(|c| c.name == args.camera) {
        vec![args.camera.clone()]
    } else {
        let known: Vec<&str> = world.cameras.iter().map(|c| c.name.as_str()).collect();
        return Err(Failure::Input(format!(
            "--camera {}: this scene has {} (or all)",
            args.camera,
            known.join(", ")
        )));
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::Io(format!("cannot create {}: {e}", args.out.display())))?;
    let gpu = render::gpu::open(None).map_err(|e| Failure::Negative(e.to_string()))?;
    let mut renderer = Renderer::with_options(gpu, options);
    renderer
        .load(&world)
        .map_err(|e| Failure::Negative(e.to_string()))?;
    let requests: Vec<CameraRequest> = names
        .iter()
        .map(|n| CameraRequest {
            name: n.clone(),
            width: args.size,
            height: args.size,
        })
        .collect();
    let frames = renderer
        .render(&world, &requests, Outputs::ALL)
        .map_err(|e| Failure::Negative(e.to_string()))?;
    let (w, h) = (args.size, args.size);
    for frame in &frames {
        let name = &frame.camera.name;
        let path = |kind: &str| args.out.join(format!("{name}_{kind}.png"));
        results::png::write_rgb(&path("rgb"), w, h, frame.rgb.as_deref().unwrap_or_default())
            .map_err(|e| Failure::io(&path("rgb"), e))?;
        results::png::write_depth_mm(
            &path("depth"),
            w,
            h,
            frame.depth.as_deref().unwrap_or_default(),
        )
        .map_err(|e| Failure::io(&path("depth"), e))?;
        results::png::write_segmentation(
            &path("segmentation"),
            w,
            h,
            frame.segmentation.as_deref().unwrap_or_default(),
        )
        .map_err(|e| Failure::io(&path("segmentation"), e))?;
        println!("{}", path("rgb").display());
    }
    let labels: serde_json::Map<String, serde_json::Value> = renderer
        .segmentation_labels()
        .iter()
        .map(|(id, name)| (id.to_string(), serde_json::Value::String(name.clone())))
        .collect();
    let cameras: Vec<_> = frames
        .iter()
        .map(|f| {
            serde_json::json!({
                "name": f.camera.name,
                "intrinsics": f.camera.intrinsics,
                "pose_position": f.camera.pose.translation.vector.as_slice(),
                "pose_quaternion_wxyz": robots::pose::PlainPose::from(&f.camera.pose).quaternion_wxyz,
            })
        })
        .collect();
    let meta = serde_json::json!({ "segmentation_ids": labels, "cameras": cameras, "adapter": renderer.adapter() });
    let scene = args.out.join("scene.json");
    std::fs::write(
        &scene,
        serde_json::to_string_pretty(&meta).expect("serialisable"),
    )
    .map_err(|e| Failure::io(&scene, e))?;
    Ok(())
}
