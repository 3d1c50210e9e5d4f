//! CI's share of the fuzzing: every target, a few thousand mutated inputs each (FUZZ_CASES,
//! default 2,000), from a fixed campaign seed so that a failure reproduces.

use fuzz_decoders::{run, targets, GuardedAlloc, Limits};

#[global_allocator]
static ALLOCATOR: GuardedAlloc = GuardedAlloc;

#[test]
fn every_decoder_survives_mutated_and_random_input() {
    let cases: u64 = std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000);
    let mut failed = Vec::new();
    for mut target in targets::all() {
        let report = run(&mut target, 0, 0, cases, Limits::default(), |_| {});
        eprintln!("{}", report.line());
        for finding in &report.findings {
            eprintln!(
                "  case {}: {:?}\n    input: {:?}",
                finding.case,
                finding.problem,
                String::from_utf8_lossy(&finding.input[..finding.input.len().min(300)])
            );
        }
        if !report.findings.is_empty() {
            failed.push(report.target.clone());
        }
        // Some mutations stay valid and some are rejected, or the target decodes nothing.
        assert!(
            report.rejected > 0,
            "{}: no input was rejected",
            report.target
        );
    }
    assert!(failed.is_empty(), "problems in {failed:?} (above)");
}

/// Cases the long campaign found (target, campaign seed, case), replayed alone: each was a
/// problem once and must stay fixed.
#[test]
fn campaign_findings_stay_fixed() {
    const FOUND: &[(&str, u64, u64)] = &[
        // parquet 60 panicked: "column start and length should not be negative".
        ("lerobot_data", 1, 505),
        // parquet 60 panicked: "Decoder for dict should have been set".
        ("lerobot_data", 1, 883),
        // A manifest with an empty episode list: "--data: no episodes" named no folder.
        ("demo_manifest", 1, 207514),
    ];
    let mut all = targets::all();
    for &(name, seed, case) in FOUND {
        let target = all
            .iter_mut()
            .find(|t| *t.name == name)
            .expect("the target exists");
        let report = run(target, seed, case, 1, Limits::default(), |_| {});
        assert!(
            report.findings.is_empty(),
            "{name} seed {seed} case {case}: {:?}",
            report
                .findings
                .iter()
                .map(|f| &f.problem)
                .collect::<Vec<_>>()
        );
    }
}
