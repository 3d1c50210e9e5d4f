//! Success conditions against hand-set world states, and placement randomisation.

use std::collections::HashMap;

use nalgebra::Isometry3;
use tasks::conditions::all_hold;
use tasks::{Condition, WorldView};

/// A world state set by hand: joint positions, sensor detections and the grasped set.
#[derive(Default)]
struct HandSet {
    joints: HashMap<String, f64>,
    detected: Vec<(String, String)>,
    grasped: Vec<String>,
    speeds: HashMap<String, f64>,
    removed: HashMap<String, f64>,
}

impl WorldView for HandSet {
    fn time(&self) -> f64 {
        0.0
    }
    fn body_pose(&self, _: &str) -> Option<Isometry3<f64>> {
        None
    }
    fn link_pose(&self, _: &str) -> Option<Isometry3<f64>> {
        None
    }
    fn tcp_pose(&self) -> Isometry3<f64> {
        Isometry3::identity()
    }
    fn arm_joints(&self) -> [f64; 7] {
        [0.0; 7]
    }
    fn gripper_opening(&self) -> f64 {
        0.08
    }
    fn grasped(&self) -> Vec<String> {
        self.grasped.clone()
    }
    fn joint_position(&self, joint: &str) -> Option<f64> {
        self.joints.get(joint).copied()
    }
    fn joint_velocity(&self, _: &str) -> Option<f64> {
        Some(0.0)
    }
    fn in_contact(&self, _: &str, _: &str) -> bool {
        false
    }
    fn in_sensor(&self, sensor: &str, body: &str) -> bool {
        self.detected.iter().any(|(s, b)| s == sensor && b == body)
    }
    fn body_speed(&self, body: &str) -> Option<f64> {
        self.speeds.get(body).copied()
    }
    fn removed_fraction(&self, marks: &str) -> Option<f64> {
        self.removed.get(marks).copied()
    }
}

fn success_of(task: &str) -> Vec<Condition> {
    let task = tasks::find(task).unwrap();
    tasks::episode(task.as_ref(), 0, 0).unwrap().success
}

fn with_joint(name: &str, q: f64) -> HandSet {
    HandSet {
        joints: HashMap::from([(name.to_string(), q)]),
        ..HandSet::default()
    }
}

#[test]
fn close_box_succeeds_only_below_minus_0_2351() {
    let success = success_of("close_box");
    for (q, want) in [
        (2.3649, false),
        (0.0, false),
        (-0.2340, false),
        (-0.2352, true),
        (-0.2531, true),
    ] {
        assert_eq!(
            all_hold(&success, &with_joint("box_joint", q)),
            want,
            "box_joint at {q}"
        );
    }
    assert!(
        !all_hold(&success, &HandSet::default()),
        "a missing joint is not a success"
    );
}

#[test]
fn toilet_seat_down_succeeds_only_below_0_0453() {
    let success = success_of("toilet_seat_down");
    let joint = "toilet_seat_up_revolute_joint";
    for (q, want) in [
        (1.7453, false),
        (0.5, false),
        (0.0460, false),
        (0.0450, true),
        (0.0, true),
    ] {
        assert_eq!(
            all_hold(&success, &with_joint(joint, q)),
            want,
            "seat at {q}"
        );
    }
}

#[test]
fn close_laptop_lid_succeeds_only_above_1_79() {
    let success = success_of("close_laptop_lid");
    for (q, want) in [
        (0.0, false),
        (1.0, false),
        (1.789, false),
        (1.791, true),
        (1.8326, true),
    ] {
        assert_eq!(
            all_hold(&success, &with_joint("joint", q)),
            want,
            "lid at {q}"
        );
    }
}

#[test]
fn detected_nothing_grasped_and_grasped_conditions() {
    let phone_on_base = [
        Condition::Detected {
            body: "phone".into(),
            sensor: "success".into(),
            negated: false,
        },
        Condition::NothingGrasped,
    ];
    let mut state = HandSet::default();
    assert!(!all_hold(&phone_on_base, &state));
    state.detected.push(("success".into(), "phone".into()));
    assert!(
        all_hold(&phone_on_base, &state),
        "in the cradle and released"
    );
    state.grasped.push("phone".into());
    assert!(
        !all_hold(&phone_on_base, &state),
        "still held: not yet a success"
    );
    let negated = Condition::Detected {
        body: "phone".into(),
        sensor: "success".into(),
        negated: true,
    };
    assert!(!negated.holds(&state));
    assert!(Condition::Grasped {
        body: "phone".into()
    }
    .holds(&state));
    assert!(!Condition::Grasped {
        body: "umbrella".into()
    }
    .holds(&state));
    assert!(
        !all_hold(&[], &state),
        "a task without conditions never succeeds"
    );
}

#[test]
fn placements_differ_per_seed_stay_in_bounds_and_repeat_per_seed() {
    for task in tasks::all()
        .into_iter()
        .filter(|t| t.suite() == tasks::Suite::Rlbench)
    {
        let root = |seed| {
            let episode = tasks::episode(task.as_ref(), 0, seed).unwrap();
            episode.frame
        };
        let poses: Vec<Isometry3<f64>> = (0..25).map(root).collect();
        for (i, a) in poses.iter().enumerate() {
            let t = a.translation.vector;
            let (cx, cy) = (
                tasks::placement::WORKSPACE_CENTRE[0],
                tasks::placement::WORKSPACE_CENTRE[1],
            );
            let (hx, hy) = (
                tasks::placement::WORKSPACE_HALF[0],
                tasks::placement::WORKSPACE_HALF[1],
            );
            // The model's footprint stays inside the workspace; its root may sit up to the model's
            // extent (under 0.45 m here) beyond, as in RLBench.
            assert!(
                (t.x - cx).abs() <= hx + 0.45 && (t.y - cy).abs() <= hy + 0.45,
                "{} seed {i}: root at {t:?}",
                task.name()
            );
            assert_eq!(t.z, tasks::placement::TABLE_TOP);
            for b in &poses[i + 1..] {
                let moved = (a.translation.vector - b.translation.vector).norm()
                    + a.rotation.angle_to(&b.rotation);
                assert!(
                    moved > 1e-6,
                    "{}: two seeds gave one placement",
                    task.name()
                );
            }
        }
        assert_eq!(
            poses[3],
            root(3),
            "{}: the same seed must give the same scene",
            task.name()
        );
        let a = tasks::episode(task.as_ref(), 0, 7).unwrap();
        let b = tasks::episode(task.as_ref(), 0, 7).unwrap();
        assert_eq!(a.instruction, b.instruction);
        assert_eq!(a.expert, b.expert);
        assert!(task.instructions(0).contains(&a.instruction.as_str()));
        assert!(
            tasks::episode(task.as_ref(), 1, 0).is_err(),
            "variation 1 does not exist"
        );
    }
}

#[test]
fn sensor_tasks_need_their_objects_in_place() {
    let detect = |pairs: &[(&str, &str)], grasped: &[&str]| HandSet {
        detected: pairs
            .iter()
            .map(|(s, b)| (s.to_string(), b.to_string()))
            .collect(),
        grasped: grasped.iter().map(|b| b.to_string()).collect(),
        ..HandSet::default()
    };
    let rubbish = success_of("put_rubbish_in_bin");
    assert!(!all_hold(&rubbish, &detect(&[], &[])));
    assert!(
        !all_hold(&rubbish, &detect(&[("success", "tomato1")], &[])),
        "a tomato in the bin is no success"
    );
    assert!(all_hold(&rubbish, &detect(&[("success", "rubbish")], &[])));
    let phone = success_of("phone_on_base");
    assert!(
        !all_hold(&phone, &detect(&[("success", "phone")], &["phone"])),
        "the phone must be released"
    );
    assert!(all_hold(&phone, &detect(&[("success", "phone")], &[])));
    let umbrella = success_of("take_umbrella_out_of_umbrella_stand");
    assert!(
        !all_hold(&umbrella, &detect(&[("success", "umbrella")], &[])),
        "still in the stand"
    );
    assert!(
        all_hold(&umbrella, &detect(&[], &["umbrella"])),
        "out of the stand"
    );
    let sweep = success_of("sweep_to_dustpan");
    let four: Vec<(&str, &str)> = ["dirt0", "dirt1", "dirt2", "dirt3"]
        .iter()
        .map(|d| ("success", *d))
        .collect();
    assert!(
        !all_hold(&sweep, &detect(&four, &["broom"])),
        "all five bits of dirt are needed"
    );
    let mut five = four.clone();
    five.push(("success", "dirt4"));
    assert!(all_hold(&sweep, &detect(&five, &["broom"])));
}

fn success_of_variation(task: &str, variation: usize) -> Vec<Condition> {
    let task = tasks::find(task).unwrap();
    tasks::episode(task.as_ref(), variation, 0).unwrap().success
}

#[test]
fn pick_and_place_needs_the_named_object_inside_at_rest_and_released() {
    let state = |sensor: &str, body: &str, speed: f64, grasped: bool| HandSet {
        detected: vec![(sensor.to_string(), body.to_string())],
        speeds: HashMap::from([(body.to_string(), speed)]),
        grasped: if grasped {
            vec![body.to_string()]
        } else {
            Vec::new()
        },
        ..HandSet::default()
    };
    let cube = success_of_variation("pick_and_place", 0);
    assert!(all_hold(&cube, &state("bowl_inside", "cube", 0.0, false)));
    assert!(
        !all_hold(&cube, &state("bowl_inside", "cube", 0.0, true)),
        "still held"
    );
    assert!(
        !all_hold(&cube, &state("bowl_inside", "cube", 0.3, false)),
        "still moving: falling through or bouncing"
    );
    assert!(
        !all_hold(&cube, &state("basket_inside", "cube", 0.0, false)),
        "the wrong container"
    );
    assert!(
        !all_hold(&cube, &state("bowl_inside", "croissant", 0.0, false)),
        "the wrong object"
    );
    let croissant = success_of_variation("pick_and_place", 1);
    assert!(all_hold(
        &croissant,
        &state("basket_inside", "croissant", 0.01, false)
    ));
    assert!(!all_hold(
        &croissant,
        &state("bowl_inside", "croissant", 0.0, false)
    ));
    assert!(!all_hold(&croissant, &HandSet::default()));
}

#[test]
fn unplug_charger_needs_4cm_out_and_the_charger_held() {
    let success = success_of("unplug_charger");
    for (q, held, want) in [
        (0.0, true, false),
        (0.039, true, false),
        (0.041, true, true),
        (0.12, true, true),
        (0.12, false, false),
    ] {
        let mut state = with_joint("charger_joint", q);
        if held {
            state.grasped.push("charger".into());
        }
        assert_eq!(
            all_hold(&success, &state),
            want,
            "charger {q} m out, held {held}"
        );
    }
}

#[test]
fn wipe_whiteboard_needs_90_percent_removed_and_reports_progress() {
    let success = success_of("wipe_whiteboard");
    let removed = |f: f64| HandSet {
        removed: HashMap::from([("red_marks".to_string(), f)]),
        ..HandSet::default()
    };
    for (f, want) in [
        (0.0, false),
        (0.5, false),
        (0.899, false),
        (0.9, true),
        (1.0, true),
    ] {
        assert_eq!(all_hold(&success, &removed(f)), want, "{f} removed");
    }
    let progress = tasks::conditions::progress(&success, &removed(0.45)).unwrap();
    assert!((progress - 0.5).abs() < 1e-12, "{progress}");
    assert_eq!(
        tasks::conditions::progress(&success, &removed(1.0)),
        Some(1.0)
    );
    assert_eq!(
        tasks::conditions::progress(&success_of("unplug_charger"), &removed(1.0)),
        None,
        "all-or-nothing tasks have no graded progress"
    );
}

#[test]
fn real_world_layouts_vary_by_seed_stay_on_the_table_and_repeat() {
    for task in tasks::all()
        .into_iter()
        .filter(|t| t.suite() == tasks::Suite::Real)
    {
        assert_eq!(task.default_action_mode(), robots::ActionMode::EeDelta);
        for variation in 0..task.variations() {
            let layout = |seed| {
                let episode = tasks::episode(task.as_ref(), variation, seed).unwrap();
                let names: Vec<String> = episode
                    .scene
                    .cameras
                    .iter()
                    .map(|c| c.name.clone())
                    .collect();
                assert_eq!(names, ["front", "wrist"], "{}", task.name());
                episode
                    .scene
                    .bodies
                    .iter()
                    .filter(|b| b.name != "table")
                    .map(|b| b.pose)
                    .collect::<Vec<_>>()
            };
            let layouts: Vec<_> = (0..25).map(layout).collect();
            for (i, a) in layouts.iter().enumerate() {
                for pose in a {
                    let t = pose.translation.vector;
                    assert!(
                        (-0.05..0.55).contains(&t.x) && t.y.abs() < 0.4,
                        "{} seed {i}: a body at {t:?}",
                        task.name()
                    );
                }
                for b in &layouts[i + 1..] {
                    assert_ne!(a, b, "{}: two seeds gave one layout", task.name());
                }
            }
            assert_eq!(layouts[5], layout(5), "{}: not repeatable", task.name());
        }
        assert!(tasks::episode(task.as_ref(), task.variations(), 0).is_err());
    }
}

#[test]
fn pick_and_place_objects_never_overlap() {
    let task = tasks::find("pick_and_place").unwrap();
    for seed in 0..200 {
        let episode = tasks::episode(task.as_ref(), (seed % 2) as usize, seed).unwrap();
        let bodies: Vec<_> = episode
            .scene
            .bodies
            .iter()
            .filter(|b| b.name != "table")
            .collect();
        for (i, a) in bodies.iter().enumerate() {
            for b in &bodies[i + 1..] {
                let d = (a.pose.translation.vector - b.pose.translation.vector)
                    .xy()
                    .norm();
                assert!(
                    d > 0.09,
                    "seed {seed}: {} and {} {d:.3} m apart",
                    a.name,
                    b.name
                );
            }
        }
    }
}
