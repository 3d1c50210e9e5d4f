use super::*;

/// Owned buffers for a batch's observations, laid out as the vector env's numpy arrays are.
#[derive(Debug, Clone, Default, PartialEq)]
struct Buffers {
    pub agent_pos: Vec<f64>,
    pub rgb: Vec<Vec<u8>>,
    pub depth: Vec<Vec<f32>>,
    pub segmentation: Vec<Vec<i32>>,
}

impl Buffers {
    fn new(spec: &Spec, count: usize) -> Buffers {
        let cameras = spec.cameras.len();
        let pixels = spec.pixels() * count;
        Buffers {
            agent_pos: vec![0.0; AGENT_POS_DIM * count],
            rgb: vec![vec![0; 3 * pixels]; cameras],
            depth: vec![vec![0.0; pixels]; if spec.depth { cameras } else { 0 }],
            segmentation: vec![vec![0; pixels]; if spec.segmentation { cameras } else { 0 }],
        }
    }
}

fn request(task: &str) -> SpecRequest {
    SpecRequest {
        task: task.to_string(),
        cameras: Some(Vec::new()),
        ..SpecRequest::default()
    }
}

fn run_one(slots: &mut Slots, commands: &[Command<'_>], buffers: &mut Buffers) -> Vec<SlotReport> {
    let spec = slots.spec.clone();
    let outs = split_outputs(
        &spec,
        slots.len(),
        &mut buffers.agent_pos,
        buffers.rgb.iter_mut().map(|b| b.as_mut_slice()).collect(),
        buffers.depth.iter_mut().map(|b| b.as_mut_slice()).collect(),
        buffers
            .segmentation
            .iter_mut()
            .map(|b| b.as_mut_slice())
            .collect(),
    );
    slots.run(commands, outs)
}

#[test]
fn bad_settings_name_their_argument() {
    let cases: Vec<(SpecRequest, &str, &str)> = vec![
        (request("close_boxx"), "task", "close_box"),
        (
            SpecRequest {
                variation: 99,
                ..request("close_box")
            },
            "variation",
            "variation",
        ),
        (
            SpecRequest {
                action_mode: Some("teleport".into()),
                ..request("close_box")
            },
            "action_mode",
            "ee_delta",
        ),
        (
            SpecRequest {
                cameras: Some(vec!["front".into(), "ceiling".into()]),
                ..request("pick_and_place")
            },
            "cameras",
            "ceiling",
        ),
        (
            SpecRequest {
                image_size: Some(0),
                ..request("close_box")
            },
            "image_size",
            "1..=2048",
        ),
        (
            SpecRequest {
                grasp: Some("glue".into()),
                ..request("close_box")
            },
            "grasp",
            "physical",
        ),
        (
            SpecRequest {
                max_steps: Some(0),
                ..request("close_box")
            },
            "max_steps",
            "at least 1",
        ),
        (
            SpecRequest {
                depth: true,
                ..request("close_box")
            },
            "depth",
            "camera",
        ),
    ];
    for (request, argument, hint) in cases {
        let error = request.resolve().unwrap_err();
        assert_eq!(error.argument, argument, "{error}");
        assert!(
            error.message.contains(hint),
            "{error} should mention {hint}"
        );
    }
    let spec = request("close_box").resolve().unwrap();
    assert_eq!(spec.action_mode, ActionMode::EePose);
    assert_eq!(spec.max_steps, 15);
    let spec = request("wipe_whiteboard").resolve().unwrap();
    assert_eq!(spec.action_mode, ActionMode::EeDelta);
}

#[test]
fn a_seed_starts_the_episode_harness_run_plays_for_it() {
    let spec = request("close_laptop_lid").resolve().unwrap();
    let mut slots = Slots::new(spec.clone(), 1, 1).unwrap();
    let mut buffers = Buffers::new(&spec, 1);
    let seed = harness::run::plan::episode_seed(0, "close_laptop_lid", 0, 0, 3);
    let report = run_one(&mut slots, &[Command::Reset(seed)], &mut buffers);
    assert_eq!(report[0].error, None);
    assert_eq!(report[0].seed, seed);
    let task = tasks::find("close_laptop_lid").unwrap();
    let mut env = Env::new(spec.episode_config(), None);
    env.reset(task.as_ref(), 0, seed).unwrap();
    assert_eq!(
        slots.slot(0).state_hash(),
        env.world().map(|w| w.state_hash())
    );
    let joints = env.world().unwrap().robot_state().joints;
    assert_eq!(&buffers.agent_pos[..7], &joints[..]);
    assert_eq!(report[0].instruction, env.start().unwrap().instruction);
}

#[test]
fn a_batch_on_two_threads_steps_as_episodes_one_by_one() {
    let spec = SpecRequest {
        action_mode: Some("joint_velocity".into()),
        ..request("close_box")
    }
    .resolve()
    .unwrap();
    let seeds = [11, 12, 13];
    let action = |i: usize, t: usize| -> Vec<f64> {
        let mut a: Vec<f64> = (0..7)
            .map(|j| 0.3 * (((i + 1) * (j + 2) + t) as f64).sin())
            .collect();
        a.push(1.0);
        a
    };
    let mut batch = Slots::new(spec.clone(), 3, 2).unwrap();
    let mut batch_buffers = Buffers::new(&spec, 3);
    let resets: Vec<Command> = seeds.iter().map(|&s| Command::Reset(s)).collect();
    run_one(&mut batch, &resets, &mut batch_buffers);
    let mut singles: Vec<(Slots, Buffers)> = seeds
        .iter()
        .map(|&s| {
            let mut one = Slots::new(spec.clone(), 1, 1).unwrap();
            let mut buffers = Buffers::new(&spec, 1);
            run_one(&mut one, &[Command::Reset(s)], &mut buffers);
            (one, buffers)
        })
        .collect();
    for t in 0..5 {
        let actions: Vec<Vec<f64>> = (0..3).map(|i| action(i, t)).collect();
        let commands: Vec<Command> = actions.iter().map(|a| Command::Step(a)).collect();
        let reports = run_one(&mut batch, &commands, &mut batch_buffers);
        for (i, (one, buffers)) in singles.iter_mut().enumerate() {
            let single = run_one(one, &[Command::Step(&actions[i])], buffers);
            let untimed = |r: &SlotReport| SlotReport {
                physics_seconds: 0.0,
                render_seconds: 0.0,
                ..r.clone()
            };
            assert_eq!(untimed(&reports[i]), untimed(&single[0]));
            assert_eq!(
                &batch_buffers.agent_pos[8 * i..8 * (i + 1)],
                &buffers.agent_pos[..]
            );
            assert_eq!(batch.slot(i).state_hash(), one.slot(0).state_hash());
        }
    }
}

#[test]
fn a_bad_action_is_reported_and_the_episode_stays_usable() {
    let spec = request("close_box").resolve().unwrap();
    let mut slots = Slots::new(spec.clone(), 1, 1).unwrap();
    let mut buffers = Buffers::new(&spec, 1);
    run_one(&mut slots, &[Command::Reset(5)], &mut buffers);
    let before = slots.slot(0).state_hash();
    for bad in [
        vec![0.0; 3],
        vec![0.5, 0.0, 1.0, f64::NAN, 0.0, 0.0, 1.0, 1.0],
        vec![0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    ] {
        let report = run_one(&mut slots, &[Command::Step(&bad)], &mut buffers);
        assert!(report[0].error.is_some(), "{bad:?} was accepted");
        assert_eq!(report[0].steps, 0);
    }
    assert_eq!(slots.slot(0).state_hash(), before);
}
