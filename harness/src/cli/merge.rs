//! `harness merge`: the shards (or resumed parts) of one run joined into one run folder.

use std::path::PathBuf;

use clap::Args;

use crate::failure::Failure;

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Run folders to merge (shards or parts of one run).
    #[arg(required = true, num_args = 1..)]
    pub dirs: Vec<PathBuf>,
    /// The merged run's folder (new).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Merge even when some planned episodes are in none of the folders.
    #[arg(long)]
    pub allow_incomplete: bool,
}

pub fn merge(args: MergeArgs) -> Result<(), Failure> {
    let merged = crate::run::merge::merge(&args.dirs, &args.out, args.allow_incomplete)?;
    println!("{}", merged.summary.to_table());
    println!(
        "merged {} episodes from {} folders into {}{}",
        merged.episodes,
        args.dirs.len(),
        args.out.display(),
        if merged.missing > 0 {
            format!(" ({} planned episodes missing)", merged.missing)
        } else {
            String::new()
        }
    );
    Ok(())
}
