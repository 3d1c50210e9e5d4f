//! The renderer on every available backend (GL llvmpipe and Vulkan lavapipe on CI): golden images,
//! depth, segmentation, the wrist camera, and renderers on parallel threads.
//!
//! `HARNESS_RENDER_BACKENDS=gl,vulkan` names the backends that must work (CI sets it); without it,
//! the tests use whichever of the two open and say so when none does. `UPDATE_GOLDEN=1` rewrites the
//! golden images from the GL backend.

use std::path::Path;

use harness::render::{self, CameraRequest, Frame, Outputs, Renderer};
use harness::sim::world::SCENE_SEGMENT_BASE;
use harness::sim::{scenes, SimConfig, World};
use nalgebra::{Isometry3, Point3, Vector3};
use policy::{ActionMode, Policy};
use tasks::{Body, BodyKind, CameraSpec, Geometry, Shape, WorldView};

const SIZE: u32 = 128;

use crate::common::{backends, compare, golden_path, open, open_with};

fn render_one(renderer: &mut Renderer, world: &World, camera: &str, outputs: Outputs) -> Frame {
    renderer.load(world).unwrap();
    let request = [CameraRequest {
        name: camera.to_string(),
        width: SIZE,
        height: SIZE,
    }];
    renderer.render(world, &request, outputs).unwrap().remove(0)
}

fn golden_scenes() -> Vec<(&'static str, tasks::Scene, &'static str)> {
    vec![
        ("anchor_front", scenes::anchor_scene(), "front"),
        ("anchor_wrist", scenes::anchor_scene(), "wrist"),
        (
            "robot_front",
            scenes::robot_on_table(robots::panda::RLBENCH_START),
            "front",
        ),
    ]
}

#[test]
fn golden_images_match_on_every_backend() {
    let update = std::env::var("UPDATE_GOLDEN").is_ok();
    for (backend_name, backend) in backends() {
        let mut renderer = open(backend);
        for (name, scene, camera) in golden_scenes() {
            let world = World::new(&scene, SimConfig::default()).unwrap();
            let rgb = render_one(&mut renderer, &world, camera, Outputs::RGB)
                .rgb
                .unwrap();
            let path = golden_path(name);
            if update && backend_name == "gl" {
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                results::png::write_rgb(&path, SIZE, SIZE, &rgb).unwrap();
                continue;
            }
            let (w, h, want) = results::png::read_rgb(&path)
                .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 writes it)", path.display()));
            assert_eq!((w, h), (SIZE, SIZE));
            if let Some(why) = compare(&rgb, &want) {
                let failed = std::env::temp_dir().join(format!("{name}_{backend_name}_got.png"));
                results::png::write_rgb(&failed, SIZE, SIZE, &rgb).unwrap();
                panic!(
                    "{name} on {backend_name}: {why}; the render is at {}",
                    failed.display()
                );
            }
        }
    }
}

#[test]
fn the_golden_comparison_catches_blank_mirrored_and_miscoloured_images() {
    let (_, _, want) = results::png::read_rgb(&golden_path("anchor_front")).unwrap();
    assert!(compare(&want, &want).is_none());
    let blank = vec![want[0]; want.len()];
    assert!(compare(&blank, &want).is_some(), "a blank image must fail");
    let row = SIZE as usize * 3;
    let mirrored: Vec<u8> = want
        .chunks_exact(row)
        .flat_map(|r| {
            r.chunks_exact(3)
                .rev()
                .flatten()
                .copied()
                .collect::<Vec<u8>>()
        })
        .collect();
    assert!(
        compare(&mirrored, &want).is_some(),
        "a mirrored image must fail"
    );
    let flipped: Vec<u8> = want.chunks_exact(row).rev().flatten().copied().collect();
    assert!(
        compare(&flipped, &want).is_some(),
        "an upside-down image must fail"
    );
    let swapped: Vec<u8> = want
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect();
    assert!(
        compare(&swapped, &want).is_some(),
        "a red/blue swapped image must fail"
    );
}

/// A camera 1 m above a table top at z = 0, looking straight down, and a red cube in view.
fn depth_scene() -> tasks::Scene {
    let mut scene = scenes::robot_on_table(robots::panda::READY);
    scene.bodies.push(
        Body::cuboid(
            "marker",
            BodyKind::Fixed,
            Isometry3::translation(0.9, 0.3, 0.05),
            Vector3::new(0.05, 0.05, 0.05),
        )
        .with_color([0.9, 0.1, 0.1, 1.0]),
    );
    scene.cameras.push(CameraSpec::looking_at(
        "down",
        Point3::new(0.9, 0.0, 1.0),
        Point3::new(0.9, 0.0, 0.0),
        60f64.to_radians(),
    ));
    scene
}

/// A single triangle (an open mesh, no volume) 0.5 m above the table, and a camera looking up
/// at it from 0.3 m below (the depth scene's "down" camera looks at it from above).
fn open_mesh_scene() -> tasks::Scene {
    let mut scene = depth_scene();
    scene.bodies.push(
        Body::compound(
            "sheet",
            BodyKind::Fixed,
            Isometry3::translation(0.9, 0.0, 0.5),
            vec![Shape::at(
                Geometry::TriMesh {
                    vertices: vec![
                        Point3::new(-0.3, -0.3, 0.0),
                        Point3::new(0.3, -0.3, 0.0),
                        Point3::new(0.0, 0.3, 0.0),
                    ],
                    triangles: vec![[0, 1, 2]],
                },
                [0.0, 0.0, 0.0],
            )],
        )
        .with_color([0.1, 0.8, 0.1, 1.0]),
    );
    scene.cameras.push(CameraSpec::looking_at(
        "up",
        Point3::new(0.9, 0.0, 0.2),
        Point3::new(0.9, 0.0, 1.0),
        60f64.to_radians(),
    ));
    scene
}

#[test]
fn an_open_mesh_is_seen_from_both_sides_though_back_faces_are_culled() {
    let sheet = SCENE_SEGMENT_BASE + 2;
    for (backend_name, backend) in backends() {
        let mut renderer = open(backend);
        let world = World::new(&open_mesh_scene(), SimConfig::default()).unwrap();
        // The sheet lies 0.5 m below the down camera and 0.3 m above the up one.
        for (camera, distance) in [("down", 0.5), ("up", 0.3)] {
            let frame = render_one(&mut renderer, &world, camera, Outputs::ALL);
            let centre = (SIZE / 2 * SIZE + SIZE / 2) as usize;
            let seg = frame.segmentation.unwrap();
            assert_eq!(
                seg[centre], sheet,
                "{backend_name}: the {camera} camera should see the sheet at its centre"
            );
            let depth = frame.depth.unwrap()[centre];
            assert!(
                (depth - distance).abs() < 2e-3,
                "{backend_name}, {camera}: sheet at {depth} m, not {distance} m"
            );
        }
    }
}

#[test]
fn depth_reads_metres_and_segmentation_names_the_bodies() {
    for (backend_name, backend) in backends() {
        let mut renderer = open(backend);
        let world = World::new(&depth_scene(), SimConfig::default()).unwrap();
        let frame = render_one(&mut renderer, &world, "down", Outputs::ALL);
        let (depth, seg) = (frame.depth.unwrap(), frame.segmentation.unwrap());
        // The centre pixel's ray hits the table top 1 m away (pixel centres sit half a pixel off
        // the axis, which changes the distance along the axis by nothing).
        let centre = (SIZE / 2 * SIZE + SIZE / 2) as usize;
        assert!(
            (depth[centre] - 1.0).abs() < 1e-3,
            "{backend_name}: depth at centre {}",
            depth[centre]
        );
        let table = SCENE_SEGMENT_BASE; // the table is the scene's first body
        assert_eq!(
            seg[centre], table,
            "{backend_name}: centre pixel should see the table"
        );
        // The marker's top face centre (0.9, 0.3, 0.1) projects through the intrinsics.
        let k = frame.camera.intrinsics;
        let p = frame.camera.pose.inverse() * Point3::new(0.9, 0.3, 0.1);
        let (u, v) = (k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy);
        let pixel = (v as usize) * SIZE as usize + u as usize;
        assert_eq!(
            seg[pixel],
            SCENE_SEGMENT_BASE + 1,
            "{backend_name}: pixel ({u:.0}, {v:.0}) should see the marker"
        );
        assert!(
            (depth[pixel] - 0.9).abs() < 2e-3,
            "{backend_name}: marker top at {} m",
            depth[pixel]
        );
        let rgb = frame.rgb.unwrap();
        let px = &rgb[pixel * 3..pixel * 3 + 3];
        assert!(
            px[0] > 200 && px[0] > px[1] + 100 && px[0] > px[2] + 100,
            "{backend_name}: the marker should be red, got {px:?}"
        );
        let labels = renderer.segmentation_labels();
        assert!(
            labels.contains(&(SCENE_SEGMENT_BASE + 1, "marker".to_string())),
            "{labels:?}"
        );
        assert!(labels.iter().any(|(_, name)| name == "panda_hand"));
    }
}

#[test]
fn the_wrist_camera_moves_with_the_hand_and_the_front_background_stays() {
    for (backend_name, backend) in backends() {
        let mut renderer = open(backend);
        let mut world = World::new(&scenes::anchor_scene(), SimConfig::default()).unwrap();
        renderer.load(&world).unwrap();
        let requests = [
            CameraRequest {
                name: "front".into(),
                width: SIZE,
                height: SIZE,
            },
            CameraRequest {
                name: "wrist".into(),
                width: SIZE,
                height: SIZE,
            },
        ];
        let before = renderer.render(&world, &requests, Outputs::ALL).unwrap();
        let mut never = |_: &World| false;
        for _ in 0..20 {
            world
                .act(
                    ActionMode::JointPosition,
                    &[0.6, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8, 1.0],
                    &mut never,
                )
                .unwrap();
        }
        let after = renderer.render(&world, &requests, Outputs::ALL).unwrap();
        let wrist_change = compare(
            after[1].rgb.as_ref().unwrap(),
            before[1].rgb.as_ref().unwrap(),
        );
        assert!(
            wrist_change.is_some(),
            "{backend_name}: the wrist image did not change when the arm moved"
        );
        assert_ne!(before[1].camera.pose, after[1].camera.pose);
        // Front: wherever neither frame sees the robot (ids below the scene base) nor a cube the
        // arm may have pushed, the pixels are the same.
        let robot_or_cube = |id: u32| id != 0 && id != SCENE_SEGMENT_BASE;
        let (seg0, seg1) = (
            before[0].segmentation.as_ref().unwrap(),
            after[0].segmentation.as_ref().unwrap(),
        );
        let (rgb0, rgb1) = (
            before[0].rgb.as_ref().unwrap(),
            after[0].rgb.as_ref().unwrap(),
        );
        let mut compared = 0;
        for i in 0..seg0.len() {
            if !robot_or_cube(seg0[i]) && !robot_or_cube(seg1[i]) {
                assert_eq!(
                    rgb0[i * 3..i * 3 + 3],
                    rgb1[i * 3..i * 3 + 3],
                    "{backend_name}: background pixel {i} changed"
                );
                compared += 1;
            }
        }
        assert!(
            compared > seg0.len() / 2,
            "{backend_name}: only {compared} background pixels"
        );
        assert_eq!(before[0].camera.pose, after[0].camera.pose);
        assert!(
            world.tcp_pose().translation.y > 0.1,
            "the arm should have swung sideways"
        );
    }
}

#[test]
fn renderers_on_parallel_threads_agree() {
    for (backend_name, backend) in backends() {
        let render_in_thread = move || {
            std::thread::spawn(move || {
                let mut renderer = open(backend);
                let world = World::new(&scenes::anchor_scene(), SimConfig::default()).unwrap();
                render_one(&mut renderer, &world, "front", Outputs::RGB)
                    .rgb
                    .unwrap()
            })
        };
        let (a, b) = (render_in_thread(), render_in_thread());
        let (a, b) = (a.join().unwrap(), b.join().unwrap());
        assert_eq!(
            a, b,
            "{backend_name}: two threads rendered different images"
        );
    }
}

#[test]
fn bad_camera_requests_are_errors() {
    for (_, backend) in backends() {
        let mut renderer = open(backend);
        let world = World::new(&scenes::anchor_scene(), SimConfig::default()).unwrap();
        renderer.load(&world).unwrap();
        let unknown = renderer.render(
            &world,
            &[CameraRequest {
                name: "nope".into(),
                width: 64,
                height: 64,
            }],
            Outputs::RGB,
        );
        assert!(
            matches!(unknown, Err(render::RenderError::Input(m)) if m.contains("nope") && m.contains("front"))
        );
        let empty = renderer.render(
            &world,
            &[CameraRequest {
                name: "front".into(),
                width: 0,
                height: 64,
            }],
            Outputs::RGB,
        );
        assert!(empty.is_err());
        // A size whose rows need padding for the copy (224 * 4 bytes is not a multiple of 256).
        let frames = renderer
            .render(
                &world,
                &[CameraRequest {
                    name: "front".into(),
                    width: 224,
                    height: 224,
                }],
                Outputs::ALL,
            )
            .unwrap();
        assert_eq!(frames[0].rgb.as_ref().unwrap().len(), 224 * 224 * 3);
        assert_eq!(frames[0].depth.as_ref().unwrap().len(), 224 * 224);
    }
}

#[test]
fn shadows_and_msaa_change_the_image_but_not_depth_or_segmentation() {
    for (backend_name, backend) in backends() {
        let world = World::new(&scenes::anchor_scene(), SimConfig::default()).unwrap();
        let mut lean = open(backend);
        let plain = render_one(&mut lean, &world, "front", Outputs::ALL);
        let options = render::RenderOptions {
            msaa: true,
            shadows: true,
            ..render::RenderOptions::legacy()
        };
        let mut fancy = open_with(backend, options);
        let rich = render_one(&mut fancy, &world, "front", Outputs::ALL);
        let (a, b) = (plain.rgb.as_ref().unwrap(), rich.rgb.as_ref().unwrap());
        // Shadows only darken: the table under the arm and the cubes' far sides lose light.
        let brightness = |p: &[u8]| p.iter().map(|&v| v as u32).sum::<u32>();
        let darker = a
            .chunks_exact(3)
            .zip(b.chunks_exact(3))
            .filter(|(p, q)| brightness(q) + 30 < brightness(p))
            .count();
        assert!(
            darker > 50,
            "{backend_name}: shadows darkened only {darker} pixels"
        );
        assert_eq!(
            plain.segmentation, rich.segmentation,
            "{backend_name}: segmentation must not depend on image quality"
        );
        assert_eq!(
            plain.depth, rich.depth,
            "{backend_name}: depth must not depend on image quality"
        );
        if std::env::var("UPDATE_GOLDEN").is_ok() && backend_name == "gl" {
            results::png::write_rgb(&golden_path("anchor_front_shadows_msaa"), SIZE, SIZE, b)
                .unwrap();
        }
        let (_, _, want) =
            results::png::read_rgb(&golden_path("anchor_front_shadows_msaa")).unwrap();
        if let Some(why) = compare(b, &want) {
            panic!("shadows + MSAA golden on {backend_name}: {why}");
        }
    }
}

/// Red marker pixels (RGB) where the segmentation sees the board in both frames.
fn red_on_board(frames: [&Frame; 2], board: u32) -> [usize; 2] {
    let seg = |f: &Frame| f.segmentation.clone().unwrap();
    let (s0, s1) = (seg(frames[0]), seg(frames[1]));
    frames.map(|f| {
        let rgb = f.rgb.as_ref().unwrap();
        (0..s0.len())
            .filter(|&i| s0[i] == board && s1[i] == board)
            .filter(|&i| {
                let (r, g, b) = (rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]);
                r > 150 && g < 100 && b < 100
            })
            .count()
    })
}

#[test]
fn wiped_marks_disappear_from_the_rendered_board() {
    let task = tasks::find("wipe_whiteboard").unwrap();
    let episode = tasks::episode(task.as_ref(), 0, 0).unwrap();
    for (backend_name, backend) in backends() {
        // The default look (shadows on the board included), which docs/tasks shows.
        let mut renderer = open_with(backend, render::RenderOptions::default());
        let mut world = harness::engine::start_world(&episode, SimConfig::default()).unwrap();
        let board = renderer_board_id(&mut renderer, &world);
        let first = render_one(&mut renderer, &world, "front", Outputs::ALL);
        let config = harness::engine::EpisodeConfig {
            action_mode: ActionMode::EeDelta,
            max_steps: 400,
            cameras: Vec::new(),
            image_size: SIZE,
            sim: SimConfig::default(),
            continue_after_success: false,
            force_render: false,
            perturbations: Default::default(),
        };
        let start = harness::engine::episode_start(task.as_ref(), 0, 0, &episode, &config);
        let mut expert = policy::expert::Expert::new();
        expert.reset(&start).unwrap();
        let mut never = |_: &World| false;
        let mut halfway = None;
        while !expert.finished() {
            let observation = policy::Observation {
                step: 0,
                time: world.time(),
                instruction: String::new(),
                images: Vec::new(),
                state: world.robot_state(),
            };
            let action = expert.act(&observation).unwrap();
            world.act(ActionMode::EeDelta, &action, &mut never).unwrap();
            if halfway.is_none() && world.removed_fraction("red_marks").unwrap() >= 0.5 {
                halfway = Some(render_one(&mut renderer, &world, "front", Outputs::ALL));
            }
        }
        let removed = world.removed_fraction("red_marks").unwrap();
        assert!(removed >= 0.9, "the expert removed only {removed}");
        let last = render_one(&mut renderer, &world, "front", Outputs::ALL);
        let [before, after] = red_on_board([&first, &last], board);
        assert!(
            before > 40,
            "{backend_name}: only {before} red pixels to start with"
        );
        assert!(
            after as f64 <= 0.15 * before as f64,
            "{backend_name}: {after} of {before} red pixels left with {removed:.2} removed"
        );
        let halfway = halfway.expect("the expert passed half way");
        let [before, middle] = red_on_board([&first, &halfway], board);
        assert!(
            middle < before,
            "{backend_name}: half way, {middle} of {before} red pixels"
        );
        if backend_name == "gl" && std::env::var("UPDATE_GOLDEN").is_ok() {
            let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/tasks");
            for (frame, stage) in [(&first, "start"), (&halfway, "half"), (&last, "end")] {
                results::png::write_rgb(
                    &docs.join(format!("wipe_whiteboard_{stage}.png")),
                    SIZE,
                    SIZE,
                    frame.rgb.as_ref().unwrap(),
                )
                .unwrap();
            }
        }
    }
}

/// The board's segmentation id.
fn renderer_board_id(renderer: &mut Renderer, world: &World) -> u32 {
    renderer.load(world).unwrap();
    renderer
        .segmentation_labels()
        .iter()
        .find(|(_, label)| label == "whiteboard")
        .map(|(id, _)| *id)
        .expect("the board has a segmentation id")
}

/// The expert, reading the images it is given: what a vision policy sees in the loop.
struct LookingExpert {
    expert: policy::expert::Expert,
    seen: Vec<Vec<policy::Image>>,
}

impl Policy for LookingExpert {
    fn name(&self) -> &str {
        "looking-expert"
    }
    fn reset(&mut self, start: &policy::EpisodeStart) -> Result<(), policy::PolicyError> {
        self.expert.reset(start)
    }
    fn act(&mut self, observation: &policy::Observation) -> Result<Vec<f64>, policy::PolicyError> {
        self.seen.push(observation.images.clone());
        self.expert.act(observation)
    }
}

#[test]
fn the_episode_loop_hands_a_vision_policy_its_cameras_every_step() {
    let task = tasks::find("unplug_charger").unwrap();
    let episode = tasks::episode(task.as_ref(), 0, 1).unwrap();
    let config = harness::engine::EpisodeConfig {
        action_mode: ActionMode::EeDelta,
        max_steps: 200,
        cameras: vec!["front".into(), "wrist".into()],
        image_size: 64,
        sim: SimConfig::default(),
        continue_after_success: false,
        force_render: false,
        perturbations: Default::default(),
    };
    let start = harness::engine::episode_start(task.as_ref(), 0, 1, &episode, &config);
    for (backend_name, backend) in backends() {
        let renderer = open(backend);
        let mut policy = LookingExpert {
            expert: policy::expert::Expert::new(),
            seen: Vec::new(),
        };
        let mut env = harness::engine::Env::new(config.clone(), Some(renderer));
        let result =
            harness::rollout::rollout(&mut env, episode.clone(), &start, &mut policy, &mut []);
        assert!(result.success_once, "{backend_name}: {result:?}");
        assert_eq!(policy.seen.len(), result.steps);
        for images in &policy.seen {
            let names: Vec<&str> = images.iter().map(|i| i.camera.as_str()).collect();
            assert_eq!(names, ["front", "wrist"]);
            for image in images {
                assert_eq!((image.width, image.height), (64, 64));
                assert_eq!(image.rgb.len(), 64 * 64 * 3);
            }
        }
        let (first, last) = (&policy.seen[0], policy.seen.last().unwrap());
        assert_ne!(
            first[1].rgb, last[1].rgb,
            "{backend_name}: the wrist view never changed"
        );
        assert!(result.render_seconds > 0.0);
    }
}
