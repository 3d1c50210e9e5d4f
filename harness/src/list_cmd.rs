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
    variations: usize,
    instructions: Vec<&'static str>,
    success: Vec<String>,
    step_limits: Vec<(&'static str, usize)>,
}

/// A task by name, or an error that lists the known ones.
pub fn find_task(name: &str) -> Result<Box<dyn tasks::Task>, Failure> {
    tasks::find(name).ok_or_else(|| {
        let known: Vec<&str> = tasks::all().iter().map(|t| t.name()).collect();
        Failure::Input(format!(
            "unknown task '{name}'; the tasks are {}",
            known.join(", ")
        ))
    })
}

pub fn list(args: ListArgs) -> Result<(), Failure> {
    let listings: Vec<TaskListing> = tasks::all()
        .iter()
        .map(|task| {
            let episode = tasks::episode(task.as_ref(), 0, 0).expect("variation 0 exists");
            TaskListing {
                name: task.name(),
                variations: task.variations(),
                instructions: task.instructions(0).to_vec(),
                success: episode.success.iter().map(|c| c.describe()).collect(),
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
            "{} ({} variation{})",
            t.name,
            t.variations,
            if t.variations == 1 { "" } else { "s" }
        );
        println!("  success: {}", t.success.join(" and "));
        let limits: Vec<String> = t
            .step_limits
            .iter()
            .map(|(m, n)| format!("{m} {n}"))
            .collect();
        println!("  step limits: {}", limits.join(", "));
        println!(
            "  instructions: {}",
            t.instructions
                .iter()
                .map(|i| format!("\"{i}\""))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(())
}
