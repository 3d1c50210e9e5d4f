//! Contacts that a random action can provoke: an object knocked off the table.

use harness::sim::{SimConfig, World};
use nalgebra::Vector3;
use tasks::WorldView;

/// pick_and_place's scene (croissant_to_basket): light free objects on the table, the room
/// around it; and the scene's bodies.
fn pick_and_place_world() -> (World, Vec<tasks::Body>) {
    let task = tasks::find("pick_and_place").unwrap();
    let episode = tasks::episode(task.as_ref(), 1, 3).unwrap();
    let world = harness::engine::start_world(&episode, SimConfig::default()).unwrap();
    (world, episode.scene.bodies)
}

#[test]
fn an_object_pushed_off_the_table_lands_on_the_floor_and_stops_at_the_wall() {
    // Pushed sideways until it falls, then across the floor: the room's floor and walls collide,
    // so the episode goes on instead of ending when the object has fallen 5 m.
    let (mut world, bodies) = pick_and_place_world();
    let cube = bodies.iter().find(|b| b.name == "cube").unwrap();
    // Twice its weight: more than any friction of the table's and the floor's (at most 1).
    let push = 2.0 * cube.mass * 9.81;
    assert!(world.set_external_force("cube", Vector3::new(0.0, push, 0.0)));
    for step in 0..200 {
        world
            .step_control()
            .unwrap_or_else(|e| panic!("control step {step}: {e}"));
    }
    let p = world.body_pose("cube").unwrap().translation.vector;
    assert!(p.z < 0.1, "not on the floor: {p:?}");
    // The side wall's face is at y = 2.2 m; pushed against it the cube sinks in a little (the
    // soft contact) but stays there.
    assert!(
        p.y > 0.75 && p.y < 2.3,
        "not between the table and the wall: {p:?}"
    );
    let speed = world.body_speed("cube").unwrap();
    assert!(speed < 0.05, "still moving at {speed:.3} m/s at {p:?}");
}
