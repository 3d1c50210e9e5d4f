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

pub fn list(args: ListArgs) -> Result<(), Failure> {
    let listings: Vec<TaskListing> = tasks::all()
        .iter()
        .map(|task| {
            let episode = |v| tasks::episode(task.as_ref(), v, 0).expect("the variation exists");
            TaskListing {
                name: task.name(),
                suite: task.suite().name(),
                default_action_mode: task.default_action_mode().name(),
                cameras: episode(0)
                    .scene
                    .cameras
                    .iter()
                    .map(|c| c.name.clone())
                    .collect(),
                variations: (0..task.variations())
                    .map(|v| VariationListing {
                        index: v,
                        name: task.variation_name(v),
                        instructions: task.instructions(v).to_vec(),
                        success: episode(v).success.iter().map(|c| c.describe()).collect(),
                    })
                    .collect(),
                step_limits: ActionMode::ALL
                    .iter()
                    .map(|m| (m.name(), task.step_limit(*m)))
                    .collect(),
            }
        })
        .collect();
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
