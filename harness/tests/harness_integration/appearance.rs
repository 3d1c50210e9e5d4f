//! RLBench's camera rig and look as rendered: world points land on the pixels RLBench's recorded
//! extrinsics and intrinsics predict, the wrist camera looks along the gripper, the room is seen
//! (with depth, as background in segmentation), golden images of the RLBench look, and the legacy
//! appearance brings back the old rig.

use harness::engine::{Env, EpisodeConfig};
use harness::render::{self, CameraRequest, Frame, Outputs, RenderOptions, Renderer};
use harness::sim::{SimConfig, World};
use nalgebra::{Point3, Vector3};
use tasks::{Body, BodyKind};

use crate::common::{backends, compare, golden_path, open_with};

const SIZE: u32 = 128;

fn render(
    renderer: &mut Renderer,
    world: &World,
    cameras: &[&str],
    outputs: Outputs,
) -> Vec<Frame> {
    renderer.load(world).unwrap();
    let requests: Vec<CameraRequest> = cameras
        .iter()
        .map(|name| CameraRequest {
            name: name.to_string(),
            width: SIZE,
            height: SIZE,
        })
        .collect();
    renderer.render(world, &requests, outputs).unwrap()
}

/// RLBench's (PyRep's) pinhole from the reference's numbers: camera-to-world axes with x to the
/// image's left and y up, focal length -(W/2)/tan(FoV/2).
fn rlbench_pixel(
    position: [f64; 3],
    z_axis: [f64; 3],
    x_axis: [f64; 3],
    p: Point3<f64>,
) -> [f64; 2] {
    let z = Vector3::from(z_axis).normalize();
    let x = Vector3::from(x_axis);
    let x = (x - z * x.dot(&z)).normalize();
    let y = z.cross(&x);
    let d = p - Point3::from(position);
    let f = -(SIZE as f64 / 2.0) / 20f64.to_radians().tan();
    let c = SIZE as f64 / 2.0;
    [f * d.dot(&x) / d.dot(&z) + c, f * d.dot(&y) / d.dot(&z) + c]
}

#[test]
fn world_points_land_on_the_pixels_rlbench_predicts() {
    let points = [
        Point3::new(0.25, 0.0, 0.80),
        Point3::new(0.35, 0.22, 0.78),
        Point3::new(0.10, -0.20, 0.95),
        Point3::new(0.45, -0.15, 1.00),
    ];
    let markers: Vec<Body> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            Body::compound(
                &format!("marker{i}"),
                BodyKind::Fixed,
                nalgebra::Isometry3::translation(p.x, p.y, p.z),
                vec![tasks::Shape::at(
                    tasks::Geometry::Sphere { radius: 0.008 },
                    [0.0; 3],
                )],
            )
            .without_collisions()
        })
        .collect();
    let scene = tasks::rlbench::scene(markers, Vec::new(), Vec::new());
    let world = World::new(&scene, SimConfig::default()).unwrap();
    let recorded = [
        (
            "front",
            [1.35, 0.0, 1.58],
            [-0.90631, 0.0, -0.42262],
            [0.0, -1.0, 0.0],
        ),
        (
            "left_shoulder",
            [-0.175, 0.2, 1.97999],
            [0.41620, -0.07339, -0.90631],
            [0.17365, 0.98481, 0.0],
        ),
        (
            "right_shoulder",
            [-0.175, -0.2, 1.97999],
            [0.41620, 0.07339, -0.90631],
            [-0.17365, 0.98481, 0.0],
        ),
    ];
    let names: Vec<&str> = recorded.iter().map(|r| r.0).collect();
    for (backend_name, backend) in backends() {
        let mut renderer = open_with(backend, RenderOptions::default());
        let frames = render(&mut renderer, &world, &names, Outputs::ALL);
        let labels = renderer.segmentation_labels().to_vec();
        for ((name, position, z, x), frame) in recorded.iter().zip(&frames) {
            let seg = frame.segmentation.as_ref().unwrap();
            for (i, p) in points.iter().enumerate() {
                let want = rlbench_pixel(*position, *z, *x, *p);
                let id = labels
                    .iter()
                    .find(|(_, l)| *l == format!("marker{i}"))
                    .unwrap()
                    .0;
                let hits: Vec<[f64; 2]> = (0..seg.len())
                    .filter(|&k| seg[k] == id)
                    .map(|k| {
                        [
                            (k % SIZE as usize) as f64 + 0.5,
                            (k / SIZE as usize) as f64 + 0.5,
                        ]
                    })
                    .collect();
                if hits.is_empty() {
                    // Hidden behind the robot from this camera: RLBench would not see it either.
                    assert!(
                        (0.0..SIZE as f64).contains(&want[0]) && (0.0..SIZE as f64).contains(&want[1]),
                        "{backend_name} {name}: marker {i} predicted at {want:?}, outside the image"
                    );
                    continue;
                }
                let n = hits.len() as f64;
                let got = [
                    hits.iter().map(|h| h[0]).sum::<f64>() / n,
                    hits.iter().map(|h| h[1]).sum::<f64>() / n,
                ];
                assert!(
                    (got[0] - want[0]).abs() < 1.0 && (got[1] - want[1]).abs() < 1.0,
                    "{backend_name} {name}: marker {i} at {p} rendered at {got:?}, RLBench's camera puts it at {want:?}"
                );
            }
        }
    }
}

#[test]
fn the_wrist_camera_looks_down_the_gripper_from_behind_the_fingers() {
    let task = tasks::find("close_box").unwrap();
    let episode = tasks::episode(task.as_ref(), 0, 0).unwrap();
    let world = harness::engine::start_world(&episode, SimConfig::default()).unwrap();
    let view = render::camera_view(&world, "wrist", SIZE, SIZE).unwrap();
    let r = view.pose.rotation;
    let (right, forward) = (r * Vector3::x(), r * Vector3::z());
    let tcp = tasks::WorldView::link_pose(&world, "panda_hand_tcp").unwrap();
    // RLBench's start pose points the gripper down: so does the camera, from above the tip.
    assert!(forward.z < -0.95, "wrist camera looks along {forward}");
    assert!(view.pose.translation.vector.z > tcp.translation.vector.z + 0.08);
    // RLBench's recorded wrist x axis is world +y (image-left), so image-right is world -y.
    assert!(right.y < -0.95, "wrist image-right is {right}");
    assert_eq!((view.near, view.far), (0.01, 3.5));
}

#[test]
fn the_room_is_seen_with_depth_and_is_background_in_segmentation() {
    let task = tasks::find("close_box").unwrap();
    let episode = tasks::episode(task.as_ref(), 0, 0).unwrap();
    let world = harness::engine::start_world(&episode, SimConfig::default()).unwrap();
    for (backend_name, backend) in backends() {
        for (options, room) in [
            (RenderOptions::default(), true),
            (RenderOptions::legacy(), false),
        ] {
            let mut renderer = open_with(backend, options);
            let frame = render(&mut renderer, &world, &["front"], Outputs::ALL).remove(0);
            let (seg, depth) = (frame.segmentation.unwrap(), frame.depth.unwrap());
            let background: Vec<f32> = (0..seg.len())
                .filter(|&k| seg[k] == 0)
                .map(|k| depth[k])
                .collect();
            assert!(
                background.len() > 500,
                "{backend_name}: {} background pixels",
                background.len()
            );
            let walls = background
                .iter()
                .filter(|&&d| d < frame.camera.far as f32 - 0.01)
                .count();
            if room {
                assert_eq!(
                    walls,
                    background.len(),
                    "{backend_name}: the room leaves holes"
                );
            } else {
                assert_eq!(walls, 0, "{backend_name}: legacy draws no room");
            }
        }
    }
}

/// The RLBench look of three tasks' front and wrist views (`UPDATE_GOLDEN=1` rewrites them).
#[test]
fn rlbench_look_golden_images_match_on_every_backend() {
    let update = std::env::var("UPDATE_GOLDEN").is_ok();
    let cases = [
        ("close_box", "front"),
        ("close_box", "wrist"),
        ("pick_and_place", "front"),
    ];
    for (backend_name, backend) in backends() {
        let mut renderer = open_with(backend, RenderOptions::default());
        for (task_name, camera) in cases {
            let task = tasks::find(task_name).unwrap();
            let episode = tasks::episode(task.as_ref(), 0, 0).unwrap();
            let world = harness::engine::start_world(&episode, SimConfig::default()).unwrap();
            let rgb = render(&mut renderer, &world, &[camera], Outputs::RGB)
                .remove(0)
                .rgb
                .unwrap();
            let path = golden_path(&format!("rlbench_{task_name}_{camera}"));
            if update && backend_name == "gl" {
                results::png::write_rgb(&path, SIZE, SIZE, &rgb).unwrap();
                continue;
            }
            let (_, _, want) = results::png::read_rgb(&path)
                .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 writes it)", path.display()));
            if let Some(why) = compare(&rgb, &want) {
                let failed = std::env::temp_dir().join(format!(
                    "rlbench_{task_name}_{camera}_{backend_name}_got.png"
                ));
                results::png::write_rgb(&failed, SIZE, SIZE, &rgb).unwrap();
                panic!(
                    "{task_name} {camera} on {backend_name}: {why}; the render is at {}",
                    failed.display()
                );
            }
        }
    }
}

#[test]
fn the_legacy_appearance_renders_through_the_old_camera_rig() {
    let task = tasks::find("close_box").unwrap();
    for (options, legacy) in [
        (RenderOptions::default(), false),
        (RenderOptions::legacy(), true),
    ] {
        let Some((_, backend)) = backends().into_iter().next() else {
            return;
        };
        let renderer = open_with(backend, options);
        let mut config = EpisodeConfig::for_task(task.as_ref(), None);
        config.cameras = vec!["front".into(), "wrist".into()];
        let mut env = Env::new(config, Some(renderer));
        env.reset(task.as_ref(), 0, 3).unwrap();
        let frames = env.render_frames(Outputs::RGB).unwrap();
        let rig = tasks::rlbench_cameras(tasks::placement::TABLE_TOP);
        let want = if legacy {
            tasks::legacy_camera(&rig[0], tasks::placement::TABLE_TOP)
        } else {
            rig[0].clone()
        };
        assert_eq!(frames[0].camera.pose, want.pose);
        assert_eq!(frames[0].camera.far, want.far);
        assert_eq!(frames[1].camera.far, if legacy { 10.0 } else { 3.5 });
        // Camera jitter moves the rig of the appearance rendered, by at most Colosseum's 0.1 m.
        let mut config = EpisodeConfig::for_task(task.as_ref(), None);
        config.cameras = vec!["front".into()];
        config.perturbations = harness::perturb::Perturbations::parse("camera_pose").unwrap();
        let mut env = Env::new(config, Some(open_with(backend, options)));
        env.reset(task.as_ref(), 0, 3).unwrap();
        let jittered = &env.render_frames(Outputs::RGB).unwrap()[0].camera;
        let shift = jittered.pose.translation.vector - want.pose.translation.vector;
        assert!(
            shift.norm() > 1e-4 && shift.amax() <= 0.1 + 1e-12,
            "{shift}"
        );
        assert_eq!(jittered.far, want.far);
    }
}
