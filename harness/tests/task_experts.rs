//! Each task's expert over 25 seeded episodes (issue #5's bar: at least 24 successes).

use harness::episode::run_expert;
use harness::sim::SimConfig;

#[test]
fn experts_solve_their_tasks() {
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
        assert!(
            successes >= 24,
            "{}: expert solved {successes}/25",
            task.name()
        );
    }
}
