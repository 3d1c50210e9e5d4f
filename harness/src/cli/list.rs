//! `harness list`: the tasks, their variations, instructions, success conditions and step limits.

use clap::Args;
use policy::ActionMode;
use serde::Serialize;

use crate::failure::Failure;

#[derive(Debug, Args)]
pub struct ListArgs {
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct TaskListing {
    name: &'static str,
    /// `rlbench` or `real`.
    suite: &'static str,
    default_action_mode: &'static str,
    cameras: Vec<String>,
    variations: Vec<VariationListing>,
    step_limits: Vec<(&'static str, usize)>,
}

#[derive(Serialize)]
struct VariationListing {
    index: usize,
    name: String,
    instructions: Vec<&'static str>,
    success: Vec<String>,
}

/// A task by name, or an input error that lists the known ones.
pub fn find_task(name: &str) -> Result<Box<dyn tasks::Task>, Failure> {
    tasks::lookup(name).map_err(Failure::Input)
}

/// A variation of `task` by index or name, or an input error that lists them.
pub fn find_variation(task: &dyn tasks::Task, variation: &str) -> Result<usize, Failure> {
    tasks::find_variation(task, variation).map_err(Failure::Input)
}

/// One task's listing; a variation that cannot be built is an error naming it.
fn listing(task: &dyn tasks::Task) -> Result<TaskListing, Failure> {
    let episode = |v: usize| tasks::episode(task, v, 0).map_err(Failure::Negative);
    let mut variations = Vec::new();
    for v in 0..task.variations() {
        variations.push(VariationListing {
            index: v,
            name: task.variation_name(v),
            instructions: task.instructions(v).to_vec(),
            success: episode(v)?.success.iter().map(|c| c.describe()).collect(),
        });
    }
    Ok(TaskListing {
        name: task.name(),
        suite: task.suite().name(),
        default_action_mode: task.default_action_mode().name(),
        cameras: episode(0)?
            .scene
            .cameras
            .iter()
            .map(|c| c.name.clone())
            .collect(),
        variations,
        step_limits: ActionMode::ALL
            .iter()
            .map(|m| (m.name(), task.step_limit(*m)))
            .collect(),
    })
}

pub fn list(args: ListArgs) -> Result<(), Failure> {
    let listings = tasks::all()
        .iter()
        .map(|task| listing(task.as_ref()))
        .collect::<Result<Vec<TaskListing>, Failure>>()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&listings).expect("serialisable")
        );
        return Ok(());
    }
    for t in &listings {
        println!(
            "{} ({}; default actions {}; cameras {})",
            t.name,
            t.suite,
            t.default_action_mode,
            t.cameras.join(", ")
        );
        let limits: Vec<String> = t
            .step_limits
            .iter()
            .map(|(m, n)| format!("{m} {n}"))
            .collect();
        println!("  step limits: {}", limits.join(", "));
        for v in &t.variations {
            let label = if t.variations.len() == 1 {
                String::new()
            } else {
                format!("variation {} ({}) ", v.index, v.name)
            };
            println!("  {label}success: {}", v.success.join(" and "));
            println!(
                "  {label}instructions: {}",
                v.instructions
                    .iter()
                    .map(|i| format!("\"{i}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::listing;
    use robots::random::ChaCha8Rng;
    use tasks::Episode;

    /// A task whose scene cannot be built.
    struct Unbuildable;

    impl tasks::Task for Unbuildable {
        fn name(&self) -> &'static str {
            "unbuildable"
        }

        fn instructions(&self, _: usize) -> &'static [&'static str] {
            &["do nothing"]
        }

        fn build(&self, _: &mut ChaCha8Rng, _: usize) -> Result<Episode, String> {
            Err("no room for the table".into())
        }
    }

    #[test]
    fn a_task_that_cannot_be_built_is_an_error_naming_it() {
        let error = listing(&Unbuildable).err().expect("an error, not a panic");
        assert_eq!(
            error.to_string(),
            "unbuildable variation 0 seed 0: the scene cannot be built: no room for the table"
        );
        assert!(listing(tasks::all()[0].as_ref()).is_ok());
    }
}
