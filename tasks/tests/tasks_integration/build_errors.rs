//! A scene that cannot be built is an error naming the task, the variation and the seed, never a
//! panic in the middle of a run.

use robots::random::ChaCha8Rng;
use tasks::{Episode, Task};

/// A task whose objects never fit the table: every layout draw fails.
struct Crowded;

impl Task for Crowded {
    fn name(&self) -> &'static str {
        "crowded"
    }
    fn instructions(&self, _variation: usize) -> &'static [&'static str] {
        &["nothing"]
    }
    fn build(&self, rng: &mut ChaCha8Rng, _variation: usize) -> Result<Episode, String> {
        // Ten objects of 0.5 m radius cannot be scattered over the tabletop region.
        let ((), _expert) = tasks::real::place_reachable(rng, self.name(), |rng| {
            tasks::real::scatter(rng, &[0.5; 10], 0.01).map(|_| ((), Vec::new()))
        })?;
        unreachable!("no layout fits")
    }
}

#[test]
fn an_unbuildable_scene_is_an_error_naming_task_variation_and_seed() {
    let error = tasks::episode(&Crowded, 0, 42).expect_err("the scene cannot be built");
    assert!(error.contains("crowded"), "{error}");
    assert!(error.contains("seed 42"), "{error}");
    assert!(error.contains("variation 0"), "{error}");
    assert!(error.contains("tabletop"), "{error}");
}

#[test]
fn unknown_task_and_variation_errors_list_the_choices() {
    let error = tasks::lookup("close_bx").err().expect("no such task");
    assert!(error.contains("close_box"), "{error}");
    let task = tasks::lookup("pick_and_place").expect("a task");
    assert_eq!(tasks::find_variation(task.as_ref(), "1"), Ok(1));
    let error = tasks::find_variation(task.as_ref(), "9").expect_err("no variation 9");
    assert!(
        error.contains("pick_and_place has no variation '9'"),
        "{error}"
    );
}
