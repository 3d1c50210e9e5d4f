//! Run settings and run folders: the `--config` TOML file, `run.json` and `episodes.csv` as
//! `--resume` and `harness merge` read them, and the `--shard` parser.

use harness::run::args::RunArgs;
use harness::run::config::{resolve, Shard};
use harness::run::output::{self, RunFile};
use harness::run::{merge::merge, pending, plan, Evaluation};
use results::{EpisodeRecord, Status};

use super::{mentions, Scratch, Target};

const CONFIG: &str = r#"# a run config as the README shows it
tasks = ["close_box", "phone_on_base"]
policy = "expert"
trials = 4
runs = 2
seed = 7
cameras = "none"
image_size = 64
action_mode = "ee_pose"
grasp = "physical"
perturb = "object_mass=2,table_color=1"
max_steps = 40
"#;

fn base_args() -> RunArgs {
    RunArgs {
        tasks: vec!["close_box".into()],
        trials: Some(3),
        cameras: Some("none".into()),
        ..RunArgs::default()
    }
}

/// A run folder's files: `run.json` of `shard`, and `episodes.csv` with its first `done`
/// planned episodes finished.
fn run_folder(shard: Option<Shard>, done: usize) -> (Vec<u8>, Vec<u8>) {
    let config = resolve(&base_args()).expect("the base run resolves");
    let planned = plan::plan(&config, shard).expect("it plans");
    let records: Vec<EpisodeRecord> = planned
        .iter()
        .take(done)
        .map(|p| EpisodeRecord {
            task: p.key.task.clone(),
            variation: p.variation_name.clone(),
            variation_index: p.key.variation_index,
            instruction: "close box".into(),
            run: p.key.run,
            trial: p.key.trial,
            seed: p.seed,
            policy: "expert".into(),
            checkpoint_hash: String::new(),
            action_mode: p.action_mode.name().into(),
            success_once: p.key.trial % 2 == 0,
            success_at_end: p.key.trial % 2 == 0,
            first_success_step: (p.key.trial % 2 == 0).then_some(3),
            steps: 3,
            control_steps: 60,
            status: if p.key.trial % 2 == 0 {
                Status::Ok
            } else {
                Status::Timeout
            },
            error: String::new(),
            progress: Some(0.5),
            rejected_actions: 0,
            recording: String::new(),
            video: String::new(),
            latents: String::new(),
            policy_notes: "latent_age=2".into(),
            perturbation: String::new(),
            sim_time_s: 3.0,
            wall_time_s: 0.5,
            policy_hz: f64::NAN,
            control_hz: 40.0,
            sim_ms_per_step: 20.0,
            render_ms_per_step: f64::NAN,
            policy_ms_per_step: 0.0,
            policy_timing: String::new(),
        })
        .collect();
    let file = RunFile {
        format: output::FORMAT.to_string(),
        config,
        shard,
        workers: 2,
        started_utc: "2026-12-18T21:00:00Z".into(),
        versions: output::versions(),
        git_commit: "0000000".into(),
        adapter: None,
        machine: output::machine(),
        merged_from: Vec::new(),
    };
    let scratch = Scratch::new();
    let csv = scratch.path("episodes.csv");
    results::episodes_csv::write_all(&csv, &records).expect("episodes.csv is written");
    (
        serde_json::to_vec_pretty(&file).expect("run.json serialises"),
        std::fs::read(csv).expect("episodes.csv reads back"),
    )
}

/// `--resume DIR` up to the first episode: run.json and episodes.csv read, the plan made.
fn resume(scratch: &Scratch, run_json: &[u8], csv: &[u8]) -> Result<(), String> {
    scratch.write("run/run.json", run_json);
    scratch.write("run/episodes.csv", csv);
    let eval = Evaluation::resume(&scratch.path("run"), 1).map_err(|e| e.to_string())?;
    pending(&eval).map_err(|e| e.to_string())?;
    Ok(())
}

fn run_json_target() -> Target {
    let scratch = Scratch::new();
    let (_, csv) = run_folder(None, 2);
    let seeds = vec![run_folder(None, 0).0];
    let dir = scratch.path("run");
    Target {
        name: &"run_json",
        reads: "`run.json` on `--resume` (then the plan)",
        seeds,
        decode: Box::new(move |bytes| resume(&scratch, bytes, &csv)),
        names_input: Box::new(move |m| mentions(m, &dir)),
    }
}

fn episodes_csv_target() -> Target {
    let scratch = Scratch::new();
    let run_json = run_folder(None, 0).0;
    let seeds = vec![run_folder(None, 2).1, run_folder(None, 3).1];
    let dir = scratch.path("run");
    Target {
        name: &"episodes_csv",
        reads: "`episodes.csv` on `--resume`",
        seeds,
        decode: Box::new(move |bytes| resume(&scratch, &run_json, bytes)),
        names_input: Box::new(move |m| mentions(m, &dir)),
    }
}

fn merge_target() -> Target {
    let scratch = Scratch::new();
    let half = |i| run_folder(Some(Shard { index: i, count: 2 }), 1);
    let (run0, csv0) = half(0);
    scratch.write("shard0/run.json", &run0);
    scratch.write("shard0/episodes.csv", &csv0);
    let (run1, csv1) = half(1);
    let dirs = vec![scratch.path("shard0"), scratch.path("shard1")];
    let shard1 = scratch.path("shard1");
    Target {
        name: &"merge",
        reads: "a shard's `episodes.csv` on `harness merge`",
        seeds: vec![csv1],
        decode: Box::new(move |bytes| {
            scratch.write("shard1/run.json", &run1);
            scratch.write("shard1/episodes.csv", bytes);
            let out = scratch.path("merged");
            let merged = merge(&dirs, &out, true)
                .map(|_| ())
                .map_err(|e| e.to_string());
            let _ = std::fs::remove_dir_all(out);
            merged
        }),
        // A merge error names the folder, or the episode two folders disagree on.
        names_input: Box::new(move |m| mentions(m, &shard1) || m.contains(" trial ")),
    }
}

fn config_target() -> Target {
    let scratch = Scratch::new();
    let path = scratch.path("run.toml");
    let named = path.clone();
    Target {
        name: &"run_config",
        reads: "the `--config` TOML file (then resolved and planned)",
        seeds: vec![
            CONFIG.as_bytes().to_vec(),
            b"tasks = [\"all\"]\ntrials = 1\n".to_vec(),
        ],
        decode: Box::new(move |bytes| {
            let _folder = &scratch;
            std::fs::write(&path, bytes).expect("a scratch file");
            let args = RunArgs {
                config: Some(path.clone()),
                ..RunArgs::default()
            }
            .with_file()
            .map_err(|e| e.to_string())?;
            let config = resolve(&args).map_err(|e| e.to_string())?;
            let shard = args
                .shard
                .as_deref()
                .map(Shard::parse)
                .transpose()
                .map_err(|e| e.to_string())?;
            plan::plan(&config, shard).map_err(|e| e.to_string())?;
            Ok(())
        }),
        // Values from the file are checked as options: the message names the file or the option.
        names_input: Box::new(move |m| {
            mentions(m, &named) || m.contains("--") || m.contains("task")
        }),
    }
}

fn shard_target() -> Target {
    Target {
        name: &"shard",
        reads: "`--shard i/N`",
        seeds: vec![b"0/4".to_vec(), b"3/4".to_vec(), b"12/100".to_vec()],
        decode: Box::new(|bytes| {
            let text = std::str::from_utf8(bytes).map_err(|_| "--shard: not UTF-8".to_string())?;
            Shard::parse(text).map(|_| ()).map_err(|e| e.to_string())
        }),
        names_input: Box::new(|m| m.contains("--shard")),
    }
}

pub(super) fn targets() -> Vec<Target> {
    vec![
        config_target(),
        run_json_target(),
        episodes_csv_target(),
        merge_target(),
        shard_target(),
    ]
}
