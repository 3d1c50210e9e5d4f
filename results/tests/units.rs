//! The pure modules on their own: episodes.csv reading (a cut-short last line), the summary's
//! counts and intervals, and run comparison on paired seeds.

use results::compare::{compare, CompareOptions};
use results::robustness::robustness;
use results::{EpisodeRecord, Status, Summary};

fn record(task: &str, trial: usize, success: bool) -> EpisodeRecord {
    EpisodeRecord {
        task: task.into(),
        variation: "0".into(),
        variation_index: 0,
        instruction: "close the box".into(),
        run: 0,
        trial,
        seed: 1000 + trial as u64,
        policy: "expert".into(),
        checkpoint_hash: String::new(),
        action_mode: "ee_pose".into(),
        success_once: success,
        success_at_end: success,
        first_success_step: success.then_some(3),
        steps: 3,
        control_steps: 60,
        status: if success { Status::Ok } else { Status::Timeout },
        error: String::new(),
        progress: None,
        rejected_actions: 0,
        recording: String::new(),
        video: String::new(),
        latents: String::new(),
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

#[test]
fn episodes_csv_round_trips_and_drops_a_cut_short_last_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("episodes.csv");
    let records: Vec<EpisodeRecord> = (0..3).map(|t| record("close_box", t, t != 1)).collect();
    let mut writer = results::episodes_csv::EpisodeWriter::append(&path).unwrap();
    for r in &records {
        writer.write(r).unwrap();
    }
    drop(writer);
    let (read, truncated) = results::episodes_csv::read(&path).unwrap();
    assert!(!truncated);
    assert_eq!(read.len(), 3);
    assert_eq!(
        read.iter().map(|r| r.success_once).collect::<Vec<_>>(),
        [true, false, true]
    );
    // A kill in the middle of the last line: it is dropped and said to be.
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() - 12]).unwrap();
    let (read, truncated) = results::episodes_csv::read(&path).unwrap();
    assert!(truncated);
    assert_eq!(read.len(), 2);
    // A damaged line in the middle is an error naming the file and the line.
    let mut lines: Vec<&str> = text.lines().collect();
    lines[2] = "close_box,not,a,record";
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let error = results::episodes_csv::read(&path).unwrap_err().to_string();
    assert!(
        error.contains("episodes.csv") && error.contains("line 3"),
        "{error}"
    );
}

#[test]
fn the_summary_counts_successes_with_wilson_intervals() {
    let mut records: Vec<EpisodeRecord> = (0..25).map(|t| record("close_box", t, t < 20)).collect();
    records.push(EpisodeRecord {
        status: Status::Error,
        error: "simulation: boom".into(),
        ..record("close_box", 25, false)
    });
    let summary = Summary::of(&records);
    let row = summary
        .rows
        .iter()
        .find(|r| r.task == "close_box")
        .expect("a close_box row");
    assert_eq!((row.n, row.successes, row.errors), (26, 20, 1));
    assert!((row.rate - 20.0 / 26.0).abs() < 1e-12);
    // Wilson's 95% score interval for 20/26, from its formula.
    let (p, n, z) = (20.0 / 26.0, 26.0, 1.959963984540054_f64);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n);
    assert!(
        (row.ci95_low - (centre - half)).abs() < 1e-6,
        "{}",
        row.ci95_low
    );
    assert!(
        (row.ci95_high - (centre + half)).abs() < 1e-6,
        "{}",
        row.ci95_high
    );
}

#[test]
fn comparison_flags_flipped_seeds_and_not_equal_runs() {
    let options = CompareOptions {
        alpha: 0.05,
        fps_tolerance: 0.2,
    };
    let base: Vec<EpisodeRecord> = (0..25).map(|t| record("close_box", t, true)).collect();
    let same = compare(&base, &base, options).unwrap();
    assert!(!same.regression);
    assert!(same.tasks.iter().all(|t| t.pass_to_fail.is_empty()));
    // Ten seeds that passed now fail: exact one-sided McNemar p = 2^-10.
    let worse: Vec<EpisodeRecord> = (0..25).map(|t| record("close_box", t, t >= 10)).collect();
    let comparison = compare(&base, &worse, options).unwrap();
    assert!(comparison.regression);
    let task = &comparison.tasks[0];
    assert_eq!(task.pass_to_fail.len(), 10);
    assert!(task.p_value < 0.01, "{}", task.p_value);
}

#[test]
fn the_table_prints_no_rate_for_a_policy_that_takes_no_time() {
    assert_eq!(results::summary::policy_rate(1_886_518.6), "-");
    assert_eq!(results::summary::policy_rate(f64::NAN), "-");
    assert_eq!(results::summary::policy_rate(38.25), "38.2");
    let records: Vec<EpisodeRecord> = (0..3)
        .map(|t| EpisodeRecord {
            policy_hz: 1_886_518.6,
            ..record("close_box", t, true)
        })
        .collect();
    let table = Summary::of(&records).to_table();
    assert!(!table.contains("1886518"), "{table}");
    assert!(
        table.lines().last().unwrap().trim_end().ends_with('-'),
        "{table}"
    );
}

fn records(outcomes: &[bool]) -> Vec<EpisodeRecord> {
    outcomes
        .iter()
        .enumerate()
        .map(|(trial, &success)| record("close_box", trial, success))
        .collect()
}

#[test]
fn robustness_pairs_conditions_by_episode_and_holm_spans_them() {
    let base = records(&[true; 10]);
    let mut broken = vec![false; 10];
    broken[0] = true;
    let perturbed = vec![
        ("light_color=1".to_string(), records(&[true; 10])),
        ("distractors=1".to_string(), records(&broken)),
    ];
    let r = robustness(&base, &perturbed, 0.05).unwrap();
    assert_eq!(r.rows.len(), 3);
    assert_eq!((r.rows[0].successes, r.rows[0].n), (10, 10));
    assert!(r.rows[0].p_value.is_nan());
    let light = &r.rows[1];
    assert_eq!((light.pass_to_fail, light.fail_to_pass), (0, 0));
    assert_eq!(light.p_holm, 1.0);
    let distractors = &r.rows[2];
    assert_eq!((distractors.pass_to_fail, distractors.fail_to_pass), (9, 0));
    assert!((distractors.p_value - 2.0 / 512.0).abs() < 1e-12);
    // Holm over two conditions: the smallest p doubled.
    assert!((distractors.p_holm - 4.0 / 512.0).abs() < 1e-12);
    assert!(distractors.significant && !light.significant);
    assert!((distractors.change + 0.9).abs() < 1e-12);
    assert_eq!(r.tasks[0].successes, vec![10, 10, 1]);
    let table = r.to_markdown();
    assert!(table.contains("| distractors=1 | 1/10 (10%)"), "{table}");
    assert!(table.contains("-90 pts"), "{table}");
    assert_eq!(r.to_csv().lines().count(), 4);
    let svg = r.to_svg("expert");
    assert_eq!(svg.matches("<rect x=").count(), 3);
    assert!(svg.contains("#c0392b"));
}

#[test]
fn robustness_refuses_runs_on_other_episodes_or_seeds() {
    let base = records(&[true; 4]);
    let short = vec![("camera_pose=1".to_string(), records(&[true; 3]))];
    let error = robustness(&base, &short, 0.05).unwrap_err();
    assert!(error.contains("camera_pose=1"), "{error}");
    let mut reseeded = records(&[true; 4]);
    reseeded[2].seed = 7;
    let error = robustness(&base, &[("x=1".to_string(), reseeded)], 0.05).unwrap_err();
    assert!(error.contains("seed 7"), "{error}");
    assert!(robustness(&[], &[], 0.05).is_err());
}

#[test]
fn appending_to_an_older_layout_rewrites_it_first() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("episodes.csv");
    let mut writer = results::episodes_csv::EpisodeWriter::append(&path).unwrap();
    writer.write(&record("close_box", 0, true)).unwrap();
    drop(writer);
    // The file as a version before the `latents` column wrote it.
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let column = header.iter().position(|h| *h == "latents").unwrap();
    let drop_column = |line: &str| {
        let mut cells: Vec<&str> = line.split(',').collect();
        cells.remove(column);
        cells.join(",")
    };
    std::fs::write(
        &path,
        format!("{}\n{}\n", drop_column(lines[0]), drop_column(lines[1])),
    )
    .unwrap();
    let mut writer = results::episodes_csv::EpisodeWriter::append(&path).unwrap();
    writer.write(&record("close_box", 1, false)).unwrap();
    drop(writer);
    let (read, _) = results::episodes_csv::read(&path).unwrap();
    assert_eq!(read.len(), 2);
    assert_eq!(read[1].trial, 1);
    assert!(!read[1].success_once);
    assert!(std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .contains("latents"));
}
