//! The long fuzzing campaign: a million (or `--cases`) mutated inputs per decoder, a table of the
//! results, and any finding's input saved for replay. `--case K` replays one case of a target.

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use fuzz_decoders::{mutate, run, targets, GuardedAlloc, Limits, Report};

#[global_allocator]
static ALLOCATOR: GuardedAlloc = GuardedAlloc;

#[derive(Debug, Parser)]
#[command(about = "Fuzz every decoder of outside input of the harness")]
struct Args {
    /// Targets to run (repeat, or comma-separated) [default: all]; `--list` names them.
    #[arg(long, value_delimiter = ',')]
    target: Vec<String>,
    /// Cases per target.
    #[arg(long, default_value_t = 1_000_000)]
    cases: u64,
    /// The first case to run: a campaign cut short goes on from where it stopped (cases
    /// FIRST..FIRST+CASES; a case is the same input whichever run draws it).
    #[arg(long, default_value_t = 0)]
    first_case: u64,
    /// The campaign's seed (case K of seed S is always the same input).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replay this one case of each target: print its input and what the decoder made of it.
    #[arg(long)]
    case: Option<u64>,
    /// Append a markdown table row per target to this file.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Save each finding's input here as TARGET-CASE.bin.
    #[arg(long, default_value = "fuzz-findings")]
    findings: PathBuf,
    /// A case is a hang once it has used this much CPU time, or has used none for this long
    /// (blocked).
    #[arg(long, default_value_t = 20.0, value_parser = positive_seconds)]
    hang_seconds: f64,
    /// List the targets and what each reads.
    #[arg(long)]
    list: bool,
}

fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 && s < 1e6 => Ok(s),
        _ => Err(format!("{text:?} is not a number of seconds in (0, 1e6)")),
    }
}

fn row(report: &Report, reads: &str, first_case: u64) -> String {
    let cases = if first_case == 0 {
        report.cases.to_string()
    } else {
        format!(
            "{} (cases {}..{})",
            report.cases,
            first_case,
            first_case + report.cases
        )
    };
    format!(
        "| `{}` | {} | {} | {} / {} | {} | {:.1} ms | {:.1} MiB | {:.0} s |",
        report.target,
        reads,
        cases,
        report.accepted,
        report.rejected,
        if report.findings.is_empty() {
            "no panic, hang, unbounded allocation or unnamed error".to_string()
        } else {
            format!("{} problems", report.findings.len())
        },
        report.slowest.as_secs_f64() * 1e3,
        report.peak_bytes as f64 / (1 << 20) as f64,
        report.seconds
    )
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    let mut all = targets::all();
    if args.list {
        for t in &all {
            println!("{:20} {}", t.name, t.reads);
        }
        return std::process::ExitCode::SUCCESS;
    }
    let known = targets::names();
    if let Some(bad) = args.target.iter().find(|t| !known.contains(&t.as_str())) {
        eprintln!(
            "error: --target {bad}: no such target; the targets are {}",
            known.join(", ")
        );
        return std::process::ExitCode::from(2);
    }
    all.retain(|t| args.target.is_empty() || args.target.iter().any(|n| n == *t.name));
    let mut problems = 0;
    for mut target in all {
        if let Some(case) = args.case {
            let input = mutate::input(&target.seeds, args.seed, case);
            println!(
                "{} case {case}: {} bytes\n{:?}",
                target.name,
                input.len(),
                String::from_utf8_lossy(&input)
            );
            println!("-> {:?}", (target.decode)(&input));
            continue;
        }
        let name = *target.name;
        let mut shown = 0;
        let report = run(
            &mut target,
            args.seed,
            args.first_case,
            args.cases,
            Limits {
                hang: std::time::Duration::from_secs_f64(args.hang_seconds),
                ..Limits::default()
            },
            |r| {
                // Findings as they come, input saved, so a campaign cut short loses none.
                for f in &r.findings[shown..] {
                    eprintln!("{name}: case {}: {:?}", f.case, f.problem);
                    save_finding(&args.findings, &name, f.case, &f.input);
                }
                shown = r.findings.len();
                if r.cases % 50_000 == 0 {
                    eprintln!(
                        "{name}: {} cases, {:.0} s, {} problems so far",
                        r.cases,
                        r.seconds,
                        r.findings.len()
                    );
                }
            },
        );
        println!("{}", report.line());
        for f in &report.findings {
            println!(
                "  case {}: {:?} (input: {})",
                f.case,
                f.problem,
                finding_path(&args.findings, &name, f.case).display()
            );
        }
        problems += report.findings.len();
        if let Some(path) = &args.report {
            let mut file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(path)
                .expect("the report file opens");
            let _ = writeln!(file, "{}", row(&report, target.reads, args.first_case));
        }
    }
    if problems > 0 {
        std::process::ExitCode::from(1)
    } else {
        std::process::ExitCode::SUCCESS
    }
}

fn finding_path(dir: &std::path::Path, target: &str, case: u64) -> std::path::PathBuf {
    dir.join(format!("{target}-{case}.bin"))
}

fn save_finding(dir: &std::path::Path, target: &str, case: u64, input: &[u8]) {
    let path = finding_path(dir, target, case);
    if let Err(e) = std::fs::create_dir_all(dir).and_then(|()| std::fs::write(&path, input)) {
        eprintln!(
            "{target}: case {case}: its input was not saved to {}: {e}",
            path.display()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finding_is_saved_where_the_summary_says_and_a_bad_folder_is_no_panic() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("findings");
        save_finding(&dir, "urdf", 42, b"<robot");
        let path = finding_path(&dir, "urdf", 42);
        assert_eq!(path, dir.join("urdf-42.bin"));
        assert_eq!(std::fs::read(&path).unwrap(), b"<robot");
        let file = tmp.path().join("a-file");
        std::fs::write(&file, b"").unwrap();
        save_finding(&file, "urdf", 43, b"x");
        assert!(!finding_path(&file, "urdf", 43).exists());
    }
}
