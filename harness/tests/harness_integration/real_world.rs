//! The engine pieces behind the real-world tasks: a plug's friction and detent in its socket, and
//! marks that a wiper removes only where its face passes over them in contact.

use harness::engine::start_world as start;
use harness::sim::{scenes, SimConfig, World};
use nalgebra::{Isometry3, Point3, Vector3};
use tasks::{Body, BodyKind, Marks, Shape, WorldView};

fn run_for(world: &mut World, seconds: f64) {
    let steps = (seconds * world.config.control_hz).round() as usize;
    for _ in 0..steps {
        world.step_control().unwrap();
    }
}

fn charger_world() -> World {
    let task = tasks::find("unplug_charger").unwrap();
    let episode = tasks::episode(task.as_ref(), 0, 0).unwrap();
    start(&episode, SimConfig::default()).unwrap()
}

fn out(world: &World) -> f64 {
    world.joint_position("charger_joint").unwrap()
}

#[test]
fn the_charger_stays_plugged_until_pulled_past_friction_and_detent_then_drops_back() {
    // Weight 1.18 N, friction 3 N while engaged, detent 6 N over the first 4 mm.
    let up = |newtons: f64| Vector3::new(0.0, 0.0, newtons);
    let mut world = charger_world();
    run_for(&mut world, 1.0);
    assert!(out(&world).abs() < 1e-3, "unpulled: {}", out(&world));

    assert!(world.set_external_force("charger", up(3.0)));
    run_for(&mut world, 1.0);
    assert!(
        out(&world) < 1e-3,
        "3 N is less than weight and friction: {}",
        out(&world)
    );

    // More than weight and friction, less than that plus the detent: held in the detent.
    world.set_external_force("charger", up(8.0));
    run_for(&mut world, 1.0);
    assert!(
        out(&world) < 0.004,
        "8 N must not pull it past the detent: {}",
        out(&world)
    );

    world.set_external_force("charger", up(14.0));
    run_for(&mut world, 1.0);
    assert!(
        out(&world) > tasks::real::unplug_charger::PULLED_OUT,
        "14 N pulls it out: {}",
        out(&world)
    );

    // Let go: past the prongs nothing holds it, so it falls back into its socket.
    world.set_external_force("charger", up(0.0));
    run_for(&mut world, 2.0);
    assert!(
        out(&world) < 0.002,
        "released, it drops back: {}",
        out(&world)
    );
}

/// A 30 x 30 cm board on the table with a 1 cm grid of marks over it, and an eraser.
fn board_and_eraser(eraser_pose: Isometry3<f64>, kind: BodyKind) -> tasks::Scene {
    let mut scene = scenes::robot_on_table(robots::panda::READY);
    scene.bodies.push(
        Body::compound(
            "board",
            BodyKind::Fixed,
            Isometry3::translation(0.5, 0.0, 0.0),
            vec![Shape::cuboid([0.3, 0.3, 0.01], [0.0, 0.0, 0.005])],
        )
        .with_friction(0.3),
    );
    scene.bodies.push(
        Body::compound(
            "eraser",
            kind,
            eraser_pose,
            vec![Shape::cuboid([0.12, 0.05, 0.035], [0.0, 0.0, 0.0175])],
        )
        .with_mass(0.05)
        .with_friction(0.5),
    );
    let mut cells = Vec::new();
    for i in -12..=12 {
        for j in -12..=12 {
            let (x, y) = (0.01 * i as f64, 0.01 * j as f64);
            cells.push(Point3::new(x, y, 0.01));
        }
    }
    scene.marks.push(Marks {
        name: "marks".into(),
        surface: "board".into(),
        wiper: "eraser".into(),
        face: Isometry3::rotation(Vector3::x() * std::f64::consts::PI),
        face_half_extents: [0.06, 0.025],
        cells,
        cell_size: 0.01,
        color: [0.9, 0.1, 0.1, 1.0],
    });
    scene
}

/// The eraser rests 2.5 mm off the board's centre in x and y, so no cell centre lies on the edge of
/// its 12 x 5 cm face: x in [-0.0575, 0.0625] and y in [-0.0225, 0.0275] hold 12 x 5 of the 1 cm grid.
const CELLS_UNDER_FACE: f64 = 12.0 * 5.0 / 625.0;

#[test]
fn a_resting_eraser_removes_exactly_the_cells_under_its_face() {
    let pose = Isometry3::translation(0.5025, 0.0025, 0.0101);
    let mut world = World::new(
        &board_and_eraser(pose, BodyKind::Dynamic),
        SimConfig::default(),
    )
    .unwrap();
    run_for(&mut world, 0.5);
    let removed = world.removed_fraction("marks").unwrap();
    assert!(
        (removed - CELLS_UNDER_FACE).abs() < 1e-9,
        "removed {removed}, expected {CELLS_UNDER_FACE}"
    );
}

#[test]
fn an_eraser_upside_down_or_hovering_removes_nothing() {
    // Face up: the felt is on top.
    let flipped = Isometry3::new(
        Vector3::new(0.5, 0.0, 0.0101 + 0.035),
        Vector3::x() * std::f64::consts::PI,
    );
    let mut world = World::new(
        &board_and_eraser(flipped, BodyKind::Dynamic),
        SimConfig::default(),
    )
    .unwrap();
    run_for(&mut world, 0.5);
    assert_eq!(world.removed_fraction("marks"), Some(0.0), "face up");

    // Held 3 mm above the board: close, not touching.
    let hovering = Isometry3::translation(0.5, 0.0, 0.013);
    let mut world = World::new(
        &board_and_eraser(hovering, BodyKind::Kinematic),
        SimConfig::default(),
    )
    .unwrap();
    run_for(&mut world, 0.5);
    assert_eq!(world.removed_fraction("marks"), Some(0.0), "hovering");
}

#[test]
fn a_pushed_eraser_wipes_the_band_it_slides_over() {
    let pose = Isometry3::translation(0.44, 0.0025, 0.0101);
    let mut world = World::new(
        &board_and_eraser(pose, BodyKind::Dynamic),
        SimConfig::default(),
    )
    .unwrap();
    run_for(&mut world, 0.3);
    let before = world.removed_fraction("marks").unwrap();
    // Friction 0.4 x 0.49 N; 0.5 N slides it along +x.
    world.set_external_force("eraser", Vector3::new(0.5, 0.0, 0.0));
    run_for(&mut world, 0.6);
    world.set_external_force("eraser", Vector3::zeros());
    run_for(&mut world, 0.3);
    let travelled = world.body_pose("eraser").unwrap().translation.x - 0.44;
    let after = world.removed_fraction("marks").unwrap();
    assert!(travelled > 0.03, "the eraser slid {travelled} m");
    assert!(
        after > before,
        "sliding removed nothing more: {before} -> {after}"
    );
    // Only the 5 cm band: at most 5 of the 25 rows of cells, however far it slid.
    assert!(
        after <= 5.0 / 25.0 + 1e-9,
        "removed {after} beyond its band"
    );
}
