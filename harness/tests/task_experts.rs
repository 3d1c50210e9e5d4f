//! Each task's expert over 25 seeded episodes. Issue #5's bar is at least 24 successes.

use harness::episode::run_expert;
use harness::sim::SimConfig;

#[test]
fn experts_solve_their_tasks() {
    let mut report = Vec::new();
    for task in tasks::all() {
        let mut successes = 0;
        let mut failures = Vec::new();
        for seed in 0..25 {
            let episode = tasks::episode(task.as_ref(), 0, seed).unwrap();
            let outcome = run_expert(task.as_ref(), &episode, SimConfig::default());
            if outcome.success {
                successes += 1;
            } else {
                failures.push((seed, outcome));
            }
        }
        eprintln!(
            "{}: expert {successes}/25; failures {failures:?}",
            task.name()
        );
        report.push((task.name(), successes));
    }
    for (name, successes) in &report {
        assert!(
            *successes >= 24,
            "{name}: expert solved {successes}/25 (must be >= 24)"
        );
    }
}
