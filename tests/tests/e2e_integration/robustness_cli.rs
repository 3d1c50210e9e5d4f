//! `harness robustness` end to end: every condition is a run folder on the unperturbed run's
//! seeds, the table, CSV and plot come out, a second call finishes nothing twice, and bad input
//! is a clear error. Its own test binary: its runs would load the machine while `compare_cli`'s
//! nightly test measures speed.

use e2e::{harness, stderr, stdout};

#[test]
fn robustness_runs_each_factor_on_the_unperturbed_seeds_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("campaign");
    let args = [
        "robustness",
        "--task",
        "close_box",
        "--trials",
        "3",
        "--cameras",
        "none",
        "--factors",
        "object_mass,distractors",
        "--levels",
        "1,2",
        "--out",
        out.to_str().unwrap(),
    ];
    let first = harness(&args);
    assert!(first.status.success(), "{}", stderr(&first));
    let table = stdout(&first);
    let conditions = [
        "none",
        "distractors=1",
        "object_mass=1",
        "distractors=2",
        "object_mass=2",
    ];
    for condition in conditions {
        assert!(
            out.join(condition).join("episodes.csv").exists(),
            "{condition}"
        );
        assert!(table.contains(&format!("| {condition} |")), "{table}");
    }
    // The expert reads no images: a visual factor leaves its episodes as they were.
    assert!(table.contains("| distractors=1 | 3/3 (100%)"), "{table}");
    assert!(table.contains("Holm"), "{table}");
    let csv = std::fs::read_to_string(out.join("robustness.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + conditions.len(), "{csv}");
    let svg = std::fs::read_to_string(out.join("robustness.svg")).unwrap();
    assert_eq!(svg.matches("<rect x=").count(), conditions.len());
    let (records, _) =
        results::episodes_csv::read(&out.join("object_mass=2").join("episodes.csv")).unwrap();
    assert!(records.iter().all(|r| r.perturbation == "object_mass=2"));
    // Run again: every condition is finished, nothing is re-run, the same table comes out.
    let again = harness(&args);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_eq!(stdout(&again), table);
    let bad = harness(&["robustness", "--task", "close_box", "--factors", "fog"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("unknown factor 'fog'"),
        "{}",
        stderr(&bad)
    );
    let bad = harness(&[
        "robustness",
        "--task",
        "close_box",
        "--perturb",
        "distractors",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("--perturb is not allowed"),
        "{}",
        stderr(&bad)
    );
}
