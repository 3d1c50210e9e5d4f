//! The whole analysis on a run folder built so that the outcome is known to be predictable from
//! one latent and from nothing else: the predictor on that latent beats chance, the ones without
//! it do not, and the plots and tables are written.

use std::collections::BTreeMap;
use std::path::Path;

use results::latents::{self, FeatureLog};
use results::{EpisodeRecord, Status};
use robots::random::{gaussian, ChaCha8Rng, SeedableRng};

fn record(task: &str, trial: usize, success: bool, latents: String) -> EpisodeRecord {
    EpisodeRecord {
        task: task.into(),
        variation: "0".into(),
        variation_index: 0,
        instruction: String::new(),
        run: 0,
        trial,
        seed: trial as u64,
        policy: "mind-synthetic".into(),
        checkpoint_hash: String::new(),
        action_mode: "ee_pose".into(),
        success_once: success,
        success_at_end: success,
        first_success_step: success.then_some(12),
        steps: 12,
        control_steps: 300,
        status: if success { Status::Ok } else { Status::Timeout },
        error: String::new(),
        progress: None,
        rejected_actions: 0,
        recording: String::new(),
        video: String::new(),
        latents,
        policy_notes: String::new(),
        perturbation: String::new(),
        sim_time_s: 3.0,
        wall_time_s: 0.5,
        policy_hz: f64::NAN,
        control_hz: 40.0,
        sim_ms_per_step: 20.0,
        render_ms_per_step: f64::NAN,
        policy_ms_per_step: 0.0,
        policy_timing: String::new(),
    }
}

/// 80 episodes over two tasks, a third of them failing; z_t's first 4 values are shifted by 1.5
/// in the failures, everything else is noise.
fn build(run: &Path) {
    build_with(run, true)
}

fn build_with(run: &Path, lodiff: bool) {
    std::fs::create_dir_all(run.join("episodes")).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut records = Vec::new();
    for trial in 0..80 {
        let task = if trial % 2 == 0 {
            "close_box"
        } else {
            "phone_on_base"
        };
        let failed = trial % 3 == 0;
        let mut log = FeatureLog::default();
        for step in [0usize, 4, 8] {
            log.begin_call(step);
            let z: Vec<f32> = (0..24)
                .map(|i| (gaussian(&mut rng) + if failed && i < 4 { 1.5 } else { 0.0 }) as f32)
                .collect();
            log.push_f32("z_t", &[4, 6], &z);
            let latent: Vec<f32> = (0..32).map(|_| gaussian(&mut rng) as f32).collect();
            if lodiff {
                log.push_f32("lodiff_latent", &[2, 1, 4, 4], &latent);
            }
            let state: Vec<f32> = (0..15).map(|_| gaussian(&mut rng) as f32).collect();
            log.push_f32("state", &[15], &state);
        }
        let file = format!("episodes/{task}-r0-t{trial}.latents.safetensors");
        latents::write(&run.join(&file), &log, &BTreeMap::new()).unwrap();
        records.push(record(task, trial, !failed, file));
    }
    results::episodes_csv::write_all(&run.join("episodes.csv"), &records).unwrap();
}

#[test]
fn a_predictable_outcome_is_predicted_from_its_latent_only() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    build(&run);
    let out = run.join("risk");
    let options = risk::Options {
        first_steps: vec![1, 8],
        resamples: 300,
        ..risk::Options::default()
    };
    let report = risk::analyse(&run, &out, &options).unwrap();
    risk::write(&report, &out).unwrap();
    assert_eq!((report.successes, report.failures), (53, 27));
    assert_eq!(report.policy, "mind-synthetic");
    let scores = |k: usize, label: &str| {
        let h = report.horizons.iter().find(|h| h.first_steps == k).unwrap();
        h.scores.iter().find(|s| s.label == label).unwrap().clone()
    };
    for k in [1, 8] {
        let z = scores(k, "task + z_t");
        assert!(z.auroc.low > 0.6, "k {k}: z_t AUROC {:?}", z.auroc);
        assert!(z.tpr.value > 0.6 && z.tnr.value > 0.6, "k {k}: {z:?}");
        for blind in [
            "task",
            "task + robot state (no latents)",
            "task + lodiff_latent",
        ] {
            let s = scores(k, blind);
            assert!(
                s.auroc.low < 0.5 && s.auroc.value < 0.7,
                "k {k} {blind}: {:?}",
                s.auroc
            );
        }
    }
    // More calls averaged, less noise: the prediction improves with k.
    assert!(scores(8, "task + z_t").auroc.value > scores(1, "task + z_t").auroc.value);
    for file in [
        "risk.json",
        "risk.md",
        "pca-z_t-all.png",
        "pca-lodiff_latent-close_box.png",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let md = std::fs::read_to_string(out.join("risk.md")).unwrap();
    assert!(md.contains("74%") && md.contains("task + z_t"), "{md}");
}

#[test]
fn a_run_without_failures_plots_but_does_not_predict() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    build(&run);
    let (mut records, _) = results::episodes_csv::read(&run.join("episodes.csv")).unwrap();
    for r in &mut records {
        r.success_once = true;
    }
    results::episodes_csv::write_all(&run.join("episodes.csv"), &records).unwrap();
    let report = risk::analyse(&run, &run.join("risk"), &risk::Options::default()).unwrap();
    assert!(!report.panels.is_empty());
    assert!(report
        .horizons
        .iter()
        .all(|h| h.not_evaluated.contains("at least 2 of each")));
}

/// An action-only model records no LoDiff latent: the sets that would read it use what there is.
#[test]
fn a_run_without_lodiff_latents_is_analysed_on_z_t() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    build_with(&run, false);
    let report = risk::analyse(&run, &run.join("risk"), &risk::Options::default()).unwrap();
    let labels: Vec<&str> = report.horizons[0]
        .scores
        .iter()
        .map(|s| s.label.as_str())
        .collect();
    assert!(
        labels.contains(&"task + z_t") && !labels.contains(&"task + lodiff_latent"),
        "{labels:?}"
    );
    assert!(report.panels.iter().all(|p| p.feature == "z_t"));
}
