//! MinD: the paper's shapes in every preset, CFG, checkpoints that reproduce outputs bitwise, and
//! episodes that are a pure function of their seed. (The schedules' endpoints, zero terminal SNR
//! and DDIM with an oracle denoiser are tested in `policy/mind/src/schedule.rs`.)

use crate::state;
use mind::config::MindConfig;
use mind::device::MindDevice;
use mind::model::Mind;
use mind::policy::{Intervention, MindPolicy, Weights};
use policy::{ActionMode, EpisodeStart, Image, Observation, Policy};
use robots::random::{ChaCha8Rng, SeedableRng};

fn image(side: u32, shift: u8) -> Image {
    Image {
        camera: "front".into(),
        width: side,
        height: side,
        rgb: (0..side * side * 3)
            .map(|i| ((i % 251) as u8).wrapping_add(shift))
            .collect(),
    }
}

fn tiny(mode: ActionMode) -> Mind {
    Mind::random_init(MindConfig::preset("tiny", mode).unwrap(), 7).unwrap()
}

fn chunk(mind: &Mind, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let text = mind.encode_instruction("close the box");
    let latent = mind.imagine(mind.encode_image(&image(128, 0)).unwrap(), &text, &mut rng);
    let z = mind.match_latent(&latent);
    mind.plan(mind.condition(&state(), None, &text), z, &mut rng)
}

#[test]
fn every_preset_has_the_papers_shapes() {
    for name in ["tiny", "small", "base"] {
        let config = MindConfig::preset(name, ActionMode::EeDelta).unwrap();
        let mind = Mind::random_init(config.clone(), 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let latent = mind.encode_image(&image(128, 0)).unwrap();
        assert_eq!(
            latent.dims(),
            [1, 4, 16, 16],
            "{name}: 128x128x3 -> 16x16x4"
        );
        let text = mind.encode_instruction("close the box");
        assert_eq!(
            text.tokens.dims(),
            [1, config.text.context_length, config.text.context_dim]
        );
        assert_eq!(text.pooled.dims(), [1, config.text.width]);
        let clip = mind.imagine(latent, &text, &mut rng);
        assert_eq!(clip.clip.dims(), [1, 4, 4, 16, 16], "{name}: [C, T, H, W]");
        assert_eq!(clip.timestep, 998, "one step from pure noise at T' - 1");
        let z = mind.match_latent(&clip);
        assert_eq!(z.dims(), [1, config.matcher.tokens, config.dit.hidden]);
        let actions = mind.plan(mind.condition(&state(), None, &text), z, &mut rng);
        assert_eq!(actions.len(), 16, "{name}: a 16-action chunk");
        assert!(actions
            .iter()
            .all(|a| a.len() == 7 && a.iter().all(|v| v.is_finite())));
        // The autoencoder decodes back to the image size.
        let decoded = mind
            .net
            .autoencoder
            .decode(mind.encode_image(&image(128, 0)).unwrap());
        assert_eq!(decoded.dims(), [1, 3, 128, 128]);
    }
}

#[test]
fn the_code_variants_have_their_shapes_too() {
    let mut config = MindConfig::preset("tiny", ActionMode::JointVelocity).unwrap();
    config.matcher.query_tokens = false;
    config.dit.separate_gripper_head = false;
    config.lodiff.readout = mind::config::Readout::RawV;
    config.lodiff.timestep = 900;
    config.text_input = false;
    let mind = Mind::random_init(config, 2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let text = mind.encode_instruction("anything");
    let latent = mind.imagine(mind.encode_image(&image(64, 0)).unwrap(), &text, &mut rng);
    assert_eq!(latent.timestep, 900);
    let z = mind.match_latent(&latent);
    assert_eq!(z.dims(), [1, 4, 128], "one token per frame");
    let actions = mind.plan(mind.condition(&state(), None, &text), z, &mut rng);
    assert!(
        actions.iter().all(|a| a.len() == 8),
        "joint modes predict 8 values"
    );
}

#[test]
fn dit_sizes_match_cogact() {
    // CogACT's DiT-S and DiT-B with MinD's cross-attention blocks (mind-policy.md §3.6 counts 14.6 M
    // and 114.8 M for the same blocks with a 4096-wide condition).
    let count = |name| {
        Mind::random_init(MindConfig::preset(name, ActionMode::EeDelta).unwrap(), 0)
            .unwrap()
            .parameter_counts()
            .dit
    };
    let (s, b) = (count("small"), count("base"));
    eprintln!("DiT-S {s} parameters, DiT-B {b}");
    assert!((14_000_000..15_500_000).contains(&s), "DiT-S has {s}");
    assert!((110_000_000..118_000_000).contains(&b), "DiT-B has {b}");
}

#[test]
fn cfg_scale_one_is_the_conditional_prediction() {
    let mind = tiny(ActionMode::EeDelta);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let text = mind.encode_instruction("close the box");
    let latent = mind.imagine(mind.encode_image(&image(128, 0)).unwrap(), &text, &mut rng);
    let z = mind.match_latent(&latent);
    let condition = mind.condition(&state(), None, &text);
    let x: Vec<f64> = (0..16 * 7).map(|i| (i as f64 * 0.37).sin()).collect();
    let conditional = mind.conditional_prediction(&x, 50, &condition, &z);
    assert_eq!(
        mind.guided_prediction(&x, 50, &condition, &z, 1.0),
        conditional
    );
    let guided = mind.guided_prediction(&x, 50, &condition, &z, 1.5);
    let gap: f64 = guided
        .iter()
        .zip(&conditional)
        .map(|(a, b)| (a - b).abs())
        .sum();
    assert!(
        gap > 1e-4,
        "the null condition changes the prediction ({gap})"
    );
}

#[test]
fn save_then_load_reproduces_outputs_bitwise() {
    let mind = tiny(ActionMode::EeDelta);
    let dir = tempfile::tempdir().unwrap();
    mind.save(dir.path()).unwrap();
    let loaded = Mind::load(dir.path()).unwrap();
    assert!(loaded.random_init, "saved random weights still say so");
    assert_eq!(loaded.config, mind.config);
    let (a, b) = (chunk(&mind, 11), chunk(&loaded, 11));
    let bits = |c: &Vec<Vec<f64>>| c.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    // A checkpoint whose weights do not fit its config is refused with the file named.
    let mut other = mind.config.clone();
    other.dit.depth += 1;
    let file = mind::model::CheckpointFile {
        format: mind::model::CHECKPOINT_FORMAT.into(),
        config: other,
        provenance: "test".into(),
    };
    std::fs::write(
        dir.path().join("config.json"),
        serde_json::to_string(&file).unwrap(),
    )
    .unwrap();
    let error = Mind::load(dir.path()).unwrap_err().to_string();
    assert!(error.contains("model.safetensors"), "{error}");
}

#[test]
fn half_precision_checkpoint_is_half_the_size_and_close() {
    use mind::model::WeightsDtype;
    let mind = tiny(ActionMode::EeDelta);
    let (full, half) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    mind.save(full.path()).unwrap();
    mind.save_as(half.path(), WeightsDtype::F16).unwrap();
    let size = |d: &tempfile::TempDir| {
        std::fs::metadata(d.path().join("model.safetensors"))
            .unwrap()
            .len()
    };
    let ratio = size(&half) as f64 / size(&full) as f64;
    assert!(
        (0.49..0.56).contains(&ratio),
        "f16 file / f32 file = {ratio}"
    );
    let loaded = Mind::load(half.path()).unwrap();
    let (a, b) = (chunk(&mind, 11), chunk(&loaded, 11));
    let gap = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let scale = a.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(gap > 0.0, "f16 weights round, so the outputs move a little");
    assert!(
        gap < 0.02 * scale.max(1.0),
        "f16 weights change the chunk by {gap} (scale {scale})"
    );
    // Saved again in f16, the loaded model loses nothing more: rounding happens once.
    let again = tempfile::tempdir().unwrap();
    loaded.save_as(again.path(), WeightsDtype::F16).unwrap();
    let reloaded = Mind::load(again.path()).unwrap();
    let bits = |c: &Vec<Vec<f64>>| c.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert!(
        bits(&chunk(&reloaded, 11)) == bits(&b),
        "a second f16 save changed the outputs"
    );
}

#[test]
fn random_weights_follow_their_seed_on_any_thread() {
    let reference = chunk(&tiny(ActionMode::EeDelta), 1);
    let from_threads: Vec<Vec<Vec<f64>>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..3)
            .map(|_| s.spawn(|| chunk(&tiny(ActionMode::EeDelta), 1)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for c in from_threads {
        assert_eq!(c, reference);
    }
    let other =
        Mind::random_init(MindConfig::preset("tiny", ActionMode::EeDelta).unwrap(), 8).unwrap();
    assert_ne!(chunk(&other, 1), reference, "another seed, other weights");
}

fn start(seed: u64) -> EpisodeStart {
    EpisodeStart {
        task: "close_box".into(),
        variation: 0,
        seed,
        instruction: "close the box".into(),
        action_mode: ActionMode::EeDelta,
        control_dt: 0.05,
        gripper_travel_time: 0.5,
        expert_plan: Vec::new(),
    }
}

fn episode(policy: &mut MindPolicy, seed: u64, steps: usize) -> Vec<Vec<f64>> {
    policy.reset(&start(seed)).unwrap();
    (0..steps)
        .map(|step| {
            let observation = Observation {
                step,
                time: step as f64 * 0.05,
                instruction: "close the box".into(),
                images: vec![image(128, step as u8)],
                state: state(),
            };
            policy.act(&observation).unwrap()
        })
        .collect()
}

fn random_init() -> Weights {
    Weights::RandomInit {
        preset: "tiny".into(),
        seed: 0,
    }
}

#[test]
fn the_same_seed_gives_the_same_actions() {
    let mut policy = MindPolicy::new(random_init(), None, MindDevice::Cpu).unwrap();
    let a = episode(&mut policy, 42, 20);
    let b = episode(&mut policy, 42, 20);
    assert_eq!(a, b);
    let mut fresh = MindPolicy::new(random_init(), None, MindDevice::Cpu).unwrap();
    assert_eq!(episode(&mut fresh, 42, 20), a, "a fresh policy too");
    assert_ne!(
        episode(&mut policy, 43, 20),
        a,
        "another seed, other actions"
    );
    assert!(a.iter().all(|action| action.len() == 7
        && action[..3].iter().all(|v| v.abs() <= 0.05)
        && (action[6] == 0.0 || action[6] == 1.0)));
    // 20 steps, chunks of 8 and a latent at most 4 steps old when a chunk is planned: 3 of each.
    let notes = policy.notes();
    assert!(notes.contains("lodiff_calls=3 hidiff_calls=3"), "{notes}");
    assert!(notes.contains("random_init=true"), "{notes}");
}

#[test]
fn interventions_change_what_hidiff_sees() {
    let baseline = episode(
        &mut MindPolicy::new(random_init(), None, MindDevice::Cpu).unwrap(),
        3,
        16,
    );
    for intervention in [
        Intervention::LodiffNoise,
        Intervention::MaskLatent,
        Intervention::RandomLatent,
        Intervention::SwapInstruction("open the drawer".into()),
    ] {
        let mut policy =
            MindPolicy::new(random_init(), Some(intervention.clone()), MindDevice::Cpu).unwrap();
        let actions = episode(&mut policy, 3, 16);
        // Random weights drive most actions to their bounds, where another instruction's small
        // change of the condition is clamped away; its effect is checked on the raw chunk below.
        if !matches!(intervention, Intervention::SwapInstruction(_)) {
            assert_ne!(actions, baseline, "{intervention:?}");
        }
        assert!(policy.name().contains(&intervention.label()));
        assert!(policy.notes().contains("intervention="));
    }
    let mind = tiny(ActionMode::EeDelta);
    let raw_plan = |instruction: &str| {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let text = mind.encode_instruction(instruction);
        let latent = mind.imagine(mind.encode_image(&image(128, 0)).unwrap(), &text, &mut rng);
        let tokens = mind.match_latent(&latent);
        mind.plan(mind.condition(&state(), None, &text), tokens, &mut rng)
    };
    assert_ne!(raw_plan("close the box"), raw_plan("open the drawer"));
    let mut frozen = MindPolicy::new(
        random_init(),
        Some(Intervention::FreezeLodiff),
        MindDevice::Cpu,
    )
    .unwrap();
    episode(&mut frozen, 3, 24);
    assert!(
        frozen.notes().contains("lodiff_calls=1 hidiff_calls=3"),
        "{}",
        frozen.notes()
    );
    assert!(Intervention::parse("dream-harder").is_err());
}

#[test]
fn a_missing_camera_is_an_episode_error_naming_it() {
    let mut policy = MindPolicy::new(random_init(), None, MindDevice::Cpu).unwrap();
    policy.reset(&start(0)).unwrap();
    let observation = Observation {
        step: 0,
        time: 0.0,
        instruction: String::new(),
        images: Vec::new(),
        state: state(),
    };
    let error = policy.act(&observation).unwrap_err().to_string();
    assert!(
        error.contains("front") && error.contains("--cameras"),
        "{error}"
    );
}

/// MinD without its video pathway (the action-only ablation), random weights saved as a checkpoint.
fn action_only_policy() -> (tempfile::TempDir, MindPolicy) {
    let mut config = MindConfig::preset("tiny", ActionMode::EeDelta).unwrap();
    config.video_pathway = false;
    let dir = tempfile::tempdir().unwrap();
    Mind::random_init(config, 3)
        .unwrap()
        .save(dir.path())
        .unwrap();
    let policy = MindPolicy::new(
        Weights::Checkpoint(dir.path().to_path_buf()),
        None,
        MindDevice::Cpu,
    )
    .unwrap();
    (dir, policy)
}

#[test]
fn an_action_only_model_never_runs_lodiff_and_ignores_the_image() {
    let (_dir, mut policy) = action_only_policy();
    let run = |policy: &mut MindPolicy, shift: u8| -> Vec<Vec<f64>> {
        policy.reset(&start(9)).unwrap();
        (0..16)
            .map(|step| {
                let observation = Observation {
                    step,
                    time: step as f64 * 0.05,
                    instruction: "close the box".into(),
                    images: vec![match shift {
                        0 => image(128, step as u8),
                        // A black frame: as far from the pattern as a frame gets.
                        _ => Image {
                            rgb: vec![0; 128 * 128 * 3],
                            ..image(128, 0)
                        },
                    }],
                    state: state(),
                };
                policy.act(&observation).unwrap()
            })
            .collect()
    };
    let a = run(&mut policy, 0);
    let notes = policy.notes();
    assert!(notes.contains("lodiff_calls=0 hidiff_calls=2"), "{notes}");
    assert_eq!(run(&mut policy, 1), a, "other images, the same actions");
}

/// The action-only model of Table 3 row A: no LoDiff, DiffMatcher on the current frame.
#[test]
fn an_action_only_model_with_observation_tokens_reads_the_frame_and_never_runs_lodiff() {
    let mut config = MindConfig::preset("tiny", ActionMode::EeDelta).unwrap();
    config.video_pathway = false;
    config.observation_tokens = true;
    let dir = tempfile::tempdir().unwrap();
    Mind::random_init(config, 3)
        .unwrap()
        .save(dir.path())
        .unwrap();
    let mut policy = MindPolicy::new(
        Weights::Checkpoint(dir.path().to_path_buf()),
        None,
        MindDevice::Cpu,
    )
    .unwrap();
    assert!(policy.uses_images());
    let mut run = |rgb: u8| -> Vec<f64> {
        policy.reset(&start(9)).unwrap();
        let observation = Observation {
            step: 0,
            time: 0.0,
            instruction: "close the box".into(),
            images: vec![Image {
                rgb: vec![rgb; 128 * 128 * 3],
                ..image(128, 0)
            }],
            state: state(),
        };
        let action = policy.act(&observation).unwrap();
        let notes = policy.notes();
        assert!(notes.contains("lodiff_calls=0 hidiff_calls=1"), "{notes}");
        assert!(policy.times().unwrap().matcher_calls == 1);
        action
    };
    let (black, white) = (run(0), run(255));
    assert_eq!(run(0), black, "a seed gives the same action");
    assert_ne!(black, white, "the frame reaches the plan");
}

#[test]
fn an_action_only_model_reads_no_camera_and_acts_without_one() {
    let (_dir, mut policy) = action_only_policy();
    assert!(!policy.uses_images(), "the engine would render for nothing");
    policy.reset(&start(9)).unwrap();
    let observation = Observation {
        step: 0,
        time: 0.0,
        instruction: "close the box".into(),
        images: Vec::new(),
        state: state(),
    };
    let action = policy.act(&observation).expect("no camera is needed");
    assert_eq!(action.len(), ActionMode::EeDelta.dim());
}

#[test]
fn a_model_conditioned_on_the_previous_action_reads_it_and_its_checkpoint_says_so() {
    let mut config = MindConfig::preset("tiny", ActionMode::EeDelta).unwrap();
    assert_eq!(config.condition_state_dim(), mind::config::STATE_DIM);
    config.previous_action = true;
    assert_eq!(
        config.condition_state_dim(),
        mind::config::STATE_DIM + ActionMode::EeDelta.dim() + 1,
        "the action and a flag that there was one"
    );
    let mind = Mind::random_init(config, 5).unwrap();
    let features = |previous: Option<&[f64]>| {
        mind::model::condition_features(&mind.config, &state(), previous)
    };
    let none = features(None);
    assert!(none[mind::config::STATE_DIM..].iter().all(|v| *v == 0.0));
    let moved = [0.01, 0.0, -0.01, 0.0, 0.0, 0.02, 1.0];
    let some = features(Some(&moved));
    assert_eq!(some.len(), none.len());
    assert_eq!(*some.last().unwrap(), 1.0);
    assert_eq!(
        some[..mind::config::STATE_DIM],
        none[..mind::config::STATE_DIM]
    );

    // The plan depends on the previous action.
    let text = mind.encode_instruction("close the box");
    let tokens = mind.blank_video_tokens();
    let plan = |previous: Option<&[f64]>| {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        mind.plan(
            mind.condition(&state(), previous, &text),
            tokens.clone(),
            &mut rng,
        )
    };
    assert_ne!(plan(None), plan(Some(&moved)));

    // The checkpoint keeps the choice; an episode feeds each action back in.
    let dir = tempfile::tempdir().unwrap();
    mind.save(dir.path()).unwrap();
    let config_json = std::fs::read_to_string(dir.path().join("config.json")).unwrap();
    assert!(
        config_json.contains("\"previous_action\": true"),
        "{config_json}"
    );
    let mut policy = MindPolicy::new(
        Weights::Checkpoint(dir.path().to_path_buf()),
        None,
        MindDevice::Cpu,
    )
    .unwrap();
    let a = episode(&mut policy, 2, 12);
    assert_eq!(
        episode(&mut policy, 2, 12),
        a,
        "still a pure function of the seed"
    );

    // Checkpoints from before the option read as without it, and write nothing new.
    let plain = tiny(ActionMode::EeDelta);
    let dir = tempfile::tempdir().unwrap();
    plain.save(dir.path()).unwrap();
    let config_json = std::fs::read_to_string(dir.path().join("config.json")).unwrap();
    assert!(!config_json.contains("previous_action"), "{config_json}");
}
