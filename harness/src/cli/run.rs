//! `harness run` (the default subcommand): resolve the options into an [`Evaluation`], run it,
//! print its table.

use crate::failure::Failure;
use crate::run::args::RunArgs;
use crate::run::{config, output, Evaluation};

/// The evaluation the options describe: a new run, or the one `--resume` names.
pub fn evaluation(args: RunArgs) -> Result<Evaluation, Failure> {
    let workers = crate::run::worker_count(args.workers)?;
    if let Some(dir) = &args.resume {
        if args.defines_experiment() {
            return Err(Failure::Input(format!(
                "--resume {} continues that run with its own settings (its run.json); only \
                 --workers may be given with it",
                dir.display()
            )));
        }
        let eval = Evaluation::resume(dir, workers)?;
        if !eval.done.is_empty() {
            eprintln!(
                "resuming {}: {} episodes already finished",
                dir.display(),
                eval.done.len()
            );
        }
        return Ok(eval);
    }
    let args = args.with_file()?;
    let config = config::resolve(&args)?;
    let shard = match args.shard.as_deref() {
        Some("auto") => {
            let env = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
            let resolved = crate::run::scheduler::resolve_auto(args.shard_count, &env)?;
            tracing::info!(
                "--shard auto: shard {}/{} from {}",
                resolved.shard.index,
                resolved.shard.count,
                resolved.source
            );
            Some(resolved.shard)
        }
        Some(spec) if args.shard_count.is_some() => {
            return Err(Failure::Input(format!(
                "--shard-count goes with --shard auto; --shard {spec} already gives the count"
            )))
        }
        Some(spec) => Some(config::Shard::parse(spec)?),
        None => None,
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| output::default_out(&config, &args.tasks));
    let mut eval = Evaluation::new(config, out, workers)?;
    eval.shard = shard;
    Ok(eval)
}

pub fn run(args: RunArgs) -> Result<(), Failure> {
    let eval = evaluation(args)?;
    let outcome = crate::run::execute(&eval)?;
    println!("{}", outcome.summary.to_table());
    println!(
        "{} episodes ({} run now in {:.1} s with {} worker{}); results in {}",
        outcome.records.len(),
        outcome.ran,
        outcome.wall_seconds,
        eval.workers,
        if eval.workers == 1 { "" } else { "s" },
        eval.out.display()
    );
    Ok(())
}
