use super::*;

fn scene() -> Scene {
    scene_of("close_box")
}

fn scene_of(task: &str) -> Scene {
    let task = tasks::find(task).unwrap();
    tasks::episode(task.as_ref(), 0, 5).unwrap().scene
}

fn physical(s: &Scene) -> Vec<String> {
    s.bodies
        .iter()
        .filter(|b| !b.name.starts_with("distractor"))
        .map(|b| {
            format!(
                "{} {:?} {:?} {} {} {}",
                b.name, b.pose, b.shapes, b.mass, b.friction, b.collides
            )
        })
        .collect()
}

#[test]
fn parsing_names_the_bad_item_and_the_canonical_form_round_trips() {
    let p = Perturbations::parse("light_direction=0.5, table_color").unwrap();
    assert_eq!(p.to_string(), "table_color=1,light_direction=0.5");
    assert_eq!(Perturbations::parse(&p.to_string()).unwrap(), p);
    assert!(Perturbations::parse("").unwrap().is_empty());
    assert!(Perturbations::parse("none").unwrap().is_empty());
    assert_eq!(
        Perturbations::parse("all").unwrap().factors.len(),
        FACTORS.len()
    );
    for (bad, words) in [
        ("table_colour", &["table_colour", "table_color"][..]),
        ("camera_pose=3", &["camera_pose=3", "(0, 2]"]),
        ("camera_pose=0", &["(0, 2]"]),
        ("camera_pose=far", &["far", "not a number"]),
        ("distractors,distractors=2", &["distractors", "twice"]),
    ] {
        let error = Perturbations::parse(bad).unwrap_err();
        for word in words {
            assert!(error.contains(word), "{bad}: {error}");
        }
    }
    let json = serde_json::to_string(&p).unwrap();
    assert_eq!(json, "\"table_color=1,light_direction=0.5\"");
    assert_eq!(serde_json::from_str::<Perturbations>(&json).unwrap(), p);
}

#[test]
fn each_factor_changes_what_it_names_the_same_way_for_the_same_seed() {
    for factor in FACTORS {
        let p = Perturbations {
            factors: vec![(factor, 1.0)],
        };
        // close_box has no free object to resize; pick_and_place has four.
        let scene = || match factor {
            Factor::ObjectSize => scene_of("pick_and_place"),
            _ => scene(),
        };
        let (mut a, mut b, mut c) = (scene(), scene(), scene());
        p.apply(&mut a, 11);
        p.apply(&mut b, 11);
        p.apply(&mut c, 12);
        let summary = |s: &Scene| {
            format!(
                "{:?} {:?} {:?} {:?} {:?}",
                s.bodies, s.decor, s.light, s.cameras, s.robot
            )
        };
        assert_eq!(
            summary(&a),
            summary(&b),
            "{}: not a function of the seed",
            factor.name()
        );
        assert_ne!(
            summary(&a),
            summary(&c),
            "{}: the seed changes nothing",
            factor.name()
        );
        assert_ne!(
            summary(&a),
            summary(&scene()),
            "{}: changes nothing",
            factor.name()
        );
        // A visual factor leaves physics untouched: the same bodies (distractors aside) with the
        // same shapes, masses, frictions and poses, the same joints and robot.
        let original = scene();
        if factor.is_physical() {
            assert!(physical(&a) != physical(&original) || a.robot != original.robot);
            continue;
        }
        assert_eq!(physical(&a), physical(&original), "{}", factor.name());
        assert_eq!(a.robot, original.robot);
        assert!(a
            .bodies
            .iter()
            .filter(|b| b.name.starts_with("distractor"))
            .all(|b| !b.collides));
    }
}

#[test]
fn factors_draw_from_their_own_streams() {
    let light = Perturbations::parse("light_direction").unwrap();
    let both = Perturbations::parse("light_direction,camera_pose").unwrap();
    let (mut a, mut b) = (scene(), scene());
    light.apply(&mut a, 3);
    both.apply(&mut b, 3);
    assert_eq!(a.light, b.light, "adding a factor changed another's draw");
    assert_ne!(a.cameras, b.cameras);
}

#[test]
fn camera_jitter_stays_in_colosseums_range_and_leaves_the_wrist_camera() {
    let p = Perturbations::parse("camera_pose").unwrap();
    for seed in 0..20 {
        let (original, mut moved) = (scene(), scene());
        p.apply(&mut moved, seed);
        for (o, m) in original.cameras.iter().zip(&moved.cameras) {
            let shift = m.pose.translation.vector - o.pose.translation.vector;
            let turn = (m.pose.rotation * o.pose.rotation.inverse()).angle();
            if o.mount == CameraMount::World {
                assert!(shift.amax() <= 0.1 + 1e-12 && turn <= 0.05 * 3f64.sqrt() + 1e-9);
            } else {
                assert_eq!(o.pose, m.pose);
            }
        }
    }
}

#[test]
fn the_light_stays_above_the_table_and_colours_stay_in_range() {
    let p = Perturbations::parse("all=2").unwrap();
    for seed in 0..50 {
        let mut s = scene();
        p.apply(&mut s, seed);
        assert!(Vector3::from(s.light.direction).normalize().z < -0.2);
        assert!(s.light.intensity > 0.0);
        for body in s.bodies.iter().chain(&s.decor) {
            assert!(
                body.color.iter().all(|c| (0.0..=1.0).contains(c)),
                "{}",
                body.name
            );
        }
        assert!(s.light.color.iter().all(|c| (0.0..=1.0).contains(c)));
    }
}

#[test]
fn physical_factors_stay_in_their_ranges() {
    let level = 2.0;
    for seed in 0..20 {
        for task in ["pick_and_place", "put_rubbish_in_bin", "close_box"] {
            let original = scene_of(task);
            let mut s = scene_of(task);
            Perturbations::parse("object_size=2,object_mass=2,object_friction=2,robot_pose=2")
                .unwrap()
                .apply(&mut s, seed);
            for (o, m) in original.bodies.iter().zip(&s.bodies) {
                let mass = m.mass / o.mass;
                let friction = m.friction / o.friction;
                if o.kind == BodyKind::Dynamic {
                    assert!((0.5 - 1e-12..=2.0 + 1e-12).contains(&mass), "{}", o.name);
                } else {
                    assert_eq!(o.mass, m.mass);
                }
                if o.name == "table" {
                    assert_eq!(o.friction, m.friction);
                } else if o.friction > 0.0 && o.collides {
                    assert!(
                        (0.5 - 1e-12..=2.0 + 1e-12).contains(&friction),
                        "{}",
                        o.name
                    );
                }
                // Resized objects still rest where they rested.
                assert!(
                    (lowest_point(o) - lowest_point(m)).abs() < 1e-9,
                    "{}",
                    o.name
                );
                let jointed = original
                    .joints
                    .iter()
                    .any(|j| j.parent == o.name || j.child == o.name);
                if o.kind != BodyKind::Dynamic || jointed {
                    assert_eq!(format!("{:?}", o.shapes), format!("{:?}", m.shapes));
                }
            }
            let arm = &robots::panda::Panda::shared().arm;
            for (i, (o, m)) in original
                .robot
                .arm_joints
                .iter()
                .zip(&s.robot.arm_joints)
                .enumerate()
            {
                assert!((o - m).abs() <= 0.05 * level + 1e-12);
                assert!(arm.lower[i] <= *m && *m <= arm.upper[i]);
            }
        }
    }
}

#[test]
fn resizing_scales_every_shape_of_an_object_by_one_factor() {
    let p = Perturbations::parse("object_size").unwrap();
    let original = scene_of("pick_and_place");
    let mut s = scene_of("pick_and_place");
    p.apply(&mut s, 4);
    let mut resized = 0;
    for (o, m) in original.bodies.iter().zip(&s.bodies) {
        let radii: Vec<f64> = o
            .shapes
            .iter()
            .zip(&m.shapes)
            .filter_map(|(a, b)| match (&a.geometry, &b.geometry) {
                (Geometry::Cuboid { half_extents: a }, Geometry::Cuboid { half_extents: b }) => {
                    Some(b.x / a.x)
                }
                (Geometry::Sphere { radius: a }, Geometry::Sphere { radius: b })
                | (Geometry::Cylinder { radius: a, .. }, Geometry::Cylinder { radius: b, .. })
                | (Geometry::Capsule { radius: a, .. }, Geometry::Capsule { radius: b, .. }) => {
                    Some(b / a)
                }
                _ => None,
            })
            .collect();
        if radii.iter().any(|r| (r - 1.0).abs() > 1e-12) {
            resized += 1;
            assert!(
                radii.iter().all(|r| (r - radii[0]).abs() < 1e-12),
                "{}",
                o.name
            );
            assert!((0.9..=1.1).contains(&radii[0]));
        }
    }
    assert!(resized >= 3, "only {resized} objects resized");
}
