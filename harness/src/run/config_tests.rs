//! Tests of the typed run configuration: resolution, the TOML merge, the stored layout.

use super::*;

fn args(tasks: &[&str]) -> RunArgs {
    RunArgs {
        tasks: tasks.iter().map(|t| t.to_string()).collect(),
        ..RunArgs::default()
    }
}

#[test]
fn defaults_are_filled_and_values_checked() {
    let config = resolve(&args(&["close_box"])).unwrap();
    assert_eq!(config.policy, PolicySpec::Expert);
    assert_eq!((config.trials, config.runs, config.seed), (25, 1, 0));
    assert_eq!(config.cameras, ["front", "wrist"]);
    assert_eq!(config.grasp, GraspMode::Attach);
    let all = resolve(&args(&["real", "close_box"])).unwrap();
    assert_eq!(
        all.tasks,
        [
            "pick_and_place",
            "unplug_charger",
            "wipe_whiteboard",
            "close_box"
        ]
    );
    let bad = |a: RunArgs, says: &str| {
        let message = resolve(&a).unwrap_err().to_string();
        assert!(message.contains(says), "{message}");
    };
    bad(args(&["close_bx"]), "unknown task 'close_bx'");
    bad(
        RunArgs {
            policy: Some("mindd".into()),
            checkpoint: Some("x".into()),
            ..args(&["close_box"])
        },
        "unknown policy 'mindd'",
    );
    bad(
        RunArgs {
            checkpoint: Some("x".into()),
            ..args(&["close_box"])
        },
        "--checkpoint: only --policy mind takes it, not expert",
    );
    bad(
        RunArgs {
            replan_steps: Some(3),
            ..args(&["close_box"])
        },
        "--replan-steps: only --policy remote takes it, not expert",
    );
    bad(
        RunArgs {
            policy: Some("remote".into()),
            ..args(&["close_box"])
        },
        "--policy remote needs --policy-url",
    );
    bad(
        RunArgs {
            trials: Some(0),
            ..args(&["close_box"])
        },
        "--trials must be at least 1",
    );
    bad(
        RunArgs {
            grasp: Some("glue".into()),
            ..args(&["close_box"])
        },
        "unknown grasp mode 'glue'",
    );
    bad(
        RunArgs {
            cameras: Some("front,belly".into()),
            ..args(&["close_box"])
        },
        "close_box has no camera 'belly'",
    );
}

#[test]
fn the_config_file_fills_what_the_command_line_leaves_out() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.toml");
    std::fs::write(
        &path,
        "tasks = [\"close_box\"]\ntrials = 7\nseed = 3\ncontinue_after_success = true\n",
    )
    .unwrap();
    let merged = RunArgs {
        trials: Some(2),
        config: Some(path.clone()),
        ..RunArgs::default()
    }
    .with_file()
    .unwrap();
    assert_eq!(merged.tasks, ["close_box"]);
    assert_eq!(merged.trials, Some(2), "the command line wins");
    assert_eq!(merged.seed, Some(3));
    assert!(merged.continue_after_success);
    assert!(merged.defines_experiment());
    assert!(!RunArgs {
        workers: Some(4),
        ..RunArgs::default()
    }
    .defines_experiment());
    std::fs::write(&path, "trails = 7\n").unwrap();
    let error = RunArgs {
        config: Some(path),
        ..RunArgs::default()
    }
    .with_file()
    .unwrap_err()
    .to_string();
    assert!(error.contains("trails"), "{error}");
}

/// `run.json` and the committed baselines keep their layout: a stored configuration reads
/// into the typed one and writes back the same, with two additions: MinD runs now record their
/// `device`, and a configuration from before `--device` ran on the CPU; every run records its
/// `appearance`, and one from before `--appearance` rendered the legacy look.
#[test]
fn stored_configurations_round_trip() {
    for file in ["expert.json", "mind-tiny.json"] {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/baselines/");
        let text = std::fs::read_to_string(format!("{path}{file}")).unwrap();
        let baseline: serde_json::Value = serde_json::from_str(&text).unwrap();
        let written = baseline["config"].clone();
        if written.get("appearance").is_some() {
            // Written since both options existed (mind-tiny.json, regenerated 2026-12-22).
            let typed: RunConfig = serde_json::from_value(written.clone()).unwrap();
            assert_eq!(serde_json::to_value(&typed).unwrap(), written, "{file}");
        }
        // The same configuration as a file from before them stores it.
        let mut stored = written.clone();
        let fields = stored.as_object_mut().unwrap();
        fields.remove("device");
        fields.remove("appearance");
        let typed: RunConfig = serde_json::from_value(stored.clone()).unwrap();
        assert_eq!(typed.appearance, crate::render::Appearance::Legacy);
        stored["appearance"] = "legacy".into();
        if stored["policy"] == "mind" {
            stored["device"] = "cpu".into();
        }
        assert_eq!(serde_json::to_value(&typed).unwrap(), stored, "{file}");
    }
    let unknown = serde_json::from_value::<RunConfig>(serde_json::json!({
        "tasks": ["close_box"], "policy": "robot", "checkpoint": null, "checkpoint_hash": "",
        "trials": 1, "runs": 1, "seed": 0, "variation": null, "max_steps": null,
        "action_mode": null, "cameras": [], "image_size": 128, "grasp": "attach",
        "continue_after_success": false
    }))
    .unwrap_err()
    .to_string();
    assert!(unknown.contains("unknown policy \"robot\""), "{unknown}");
}

/// `--device` is MinD's alone, lands in the typed configuration, names the policy when it is not
/// the CPU, and makes a different experiment (so `--resume` and `merge` do not mix devices).
#[test]
fn the_device_is_minds_and_part_of_the_experiment() {
    let refused = resolve(&RunArgs {
        device: Some(MindDevice::Wgpu),
        ..args(&["close_box"])
    })
    .unwrap_err()
    .to_string();
    assert!(
        refused.contains("--device: only --policy mind takes it"),
        "{refused}"
    );
    let mind = |device| {
        resolve(&RunArgs {
            policy: Some("mind".into()),
            device,
            ..args(&["close_box"])
        })
        .unwrap()
    };
    let cpu = mind(None);
    assert_eq!(cpu, mind(Some(MindDevice::Cpu)));
    assert_eq!(cpu.policy.label(), "mind-tiny (shipped)");
    let stored = serde_json::to_value(&cpu).unwrap();
    assert_eq!(stored["device"], "cpu");
    let mut on_gpu = stored.clone();
    on_gpu["device"] = "wgpu".into();
    let on_gpu: RunConfig = serde_json::from_value(on_gpu).unwrap();
    assert_ne!(on_gpu, cpu);
    assert_eq!(on_gpu.policy.label(), "mind-tiny (shipped) on wgpu");
}

#[test]
fn tasks_come_repeated_or_as_comma_lists_and_a_gap_in_a_list_is_an_error() {
    let names = |list: &[&str]| {
        let owned: Vec<String> = list.iter().map(|s| s.to_string()).collect();
        expand_tasks(&owned)
    };
    assert_eq!(
        names(&["close_box,phone_on_base", "close_box"]).unwrap(),
        ["close_box", "phone_on_base"]
    );
    assert_eq!(
        names(&["real, close_box"]).unwrap(),
        [
            "pick_and_place",
            "unplug_charger",
            "wipe_whiteboard",
            "close_box"
        ]
    );
    let err = names(&["close_box,,phone_on_base"])
        .unwrap_err()
        .to_string();
    assert!(err.contains("an empty name"), "{err}");
    assert!(names(&["close_box,no_such_task"]).is_err());
}
