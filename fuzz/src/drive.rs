//! Runs a target's cases: each decode under `catch_unwind`, a watchdog for hangs, the allocation
//! guard for unbounded allocations, and the check that every error names its input.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::alloc;
use crate::mutate;

/// What one decode made of its input.
pub type Outcome = Result<(), String>;

/// One decoder of outside input, with valid inputs to mutate.
pub struct Target {
    /// Its name in reports and on the command line (`--target`).
    pub name: &'static &'static str,
    /// What it reads, in words, for the README's table.
    pub reads: &'static str,
    /// Valid inputs (each decodes without error).
    pub seeds: Vec<Vec<u8>>,
    /// Decodes one input the way the harness does (through files where the harness reads files).
    pub decode: Box<dyn FnMut(&[u8]) -> Outcome>,
    /// Whether an error message names the input (its file, flag or peer), as the harness
    /// promises; the message is all a user sees.
    pub names_input: Box<dyn Fn(&str) -> bool>,
}

/// Limits of one case.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// The largest single allocation a case may make.
    pub allocation: usize,
    /// The longest a case may take before it counts as a hang (the process is ended, naming it).
    pub hang: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            allocation: 256 << 20,
            hang: Duration::from_secs(20),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    Panic(String),
    /// The decoder rejected the input with a message that does not say which input.
    Unnamed(String),
    /// A valid seed was rejected.
    SeedRejected(String),
}

#[derive(Debug, Clone)]
pub struct Finding {
    pub case: u64,
    pub problem: Problem,
    pub input: Vec<u8>,
}

#[derive(Debug, Clone, Default)]
pub struct Report {
    pub target: String,
    pub cases: u64,
    /// Inputs decoded without error (mutations that stayed valid).
    pub accepted: u64,
    pub rejected: u64,
    pub findings: Vec<Finding>,
    pub slowest: Duration,
    pub slowest_case: u64,
    /// The largest peak of memory above the start of a case, over all cases.
    pub peak_bytes: usize,
    pub seconds: f64,
}

/// Cases of different targets never overlap: the allocation guard's counters are global.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

thread_local! {
    static LAST_PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// Replaces the panic hook with one that records the message for the report; returns the hook it
/// replaced, which [`run`] puts back.
#[allow(clippy::type_complexity)]
fn quiet_panics() -> Box<dyn Fn(&std::panic::PanicHookInfo<'_>) + Sync + Send + 'static> {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        let message = match info.payload().downcast_ref::<&str>() {
            Some(s) => s.to_string(),
            None => info
                .payload()
                .downcast_ref::<String>()
                .cloned()
                .unwrap_or_else(|| "a panic".into()),
        };
        let at = info
            .location()
            .map(|l| format!(" at {l}"))
            .unwrap_or_default();
        LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{message}{at}")));
    }));
    previous
}

/// Ends the process when a case runs past the hang limit (a hang cannot be unwound).
fn watchdog(name: &'static str, hang: Duration) -> (Arc<AtomicU64>, Arc<AtomicU64>) {
    // Milliseconds since the run's epoch (plus one) at which the running case began (0: none; MAX: the
    // run is over), and its number.
    let started = Arc::new(AtomicU64::new(0));
    let case = Arc::new(AtomicU64::new(0));
    let (s, c) = (started.clone(), case.clone());
    std::thread::spawn(move || {
        let mut clock = HangClock::default();
        let mut last = Instant::now();
        loop {
            std::thread::sleep(TICK);
            let tick = last.elapsed();
            last = Instant::now();
            let began = s.load(Relaxed);
            if began == u64::MAX {
                return;
            }
            if clock.tick(began, tick) > hang {
                eprintln!(
                    "fuzz: target {name} case {} has run for over {} s: a hang (replay it with \
                     fuzz-campaign --target {name} --case {})",
                    c.load(Relaxed),
                    hang.as_secs(),
                    c.load(Relaxed)
                );
                std::process::exit(3);
            }
        }
    });
    (started, case)
}

/// How often the watchdog looks, and the most one look may add to a case's time.
const TICK: Duration = Duration::from_millis(200);
const MAX_TICK: Duration = Duration::from_secs(1);

/// The time the running case has had, counted in the watchdog's ticks with each tick capped: a
/// stopped process (SIGSTOP, Ctrl-Z, a suspended machine) stops the watchdog too, and the wall
/// time that passed meanwhile is no case's, so a campaign resumed with SIGCONT reports no hang.
#[derive(Debug, Default)]
struct HangClock {
    /// The start stamp of the case being timed (0: none).
    watched: u64,
    ran: Duration,
}

impl HangClock {
    /// One look: `began` is the running case's start stamp, `tick` the wall time since the last
    /// look. Returns how long the case has run.
    fn tick(&mut self, began: u64, tick: Duration) -> Duration {
        if began == 0 || began != self.watched {
            self.watched = began;
            self.ran = Duration::ZERO;
        } else {
            self.ran += tick.min(MAX_TICK);
        }
        self.ran
    }
}

/// Runs cases `first..first + count` of `target` in campaign `seed`. Seeds are decoded first:
/// each must be accepted. `progress` is called every 1,000 cases.
pub fn run(
    target: &mut Target,
    seed: u64,
    first: u64,
    count: u64,
    limits: Limits,
    mut progress: impl FnMut(&Report),
) -> Report {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let previous_hook = quiet_panics();
    let name: &'static str = target.name;
    let mut report = Report {
        target: name.to_string(),
        ..Report::default()
    };
    for (i, seed_input) in target.seeds.clone().iter().enumerate() {
        let outcome = catch_unwind(AssertUnwindSafe(|| (target.decode)(seed_input)));
        let rejected = match outcome {
            Ok(Ok(())) => continue,
            Ok(Err(e)) => e,
            Err(_) => format!(
                "panic: {}",
                LAST_PANIC
                    .with(|p| p.borrow_mut().take())
                    .unwrap_or_default()
            ),
        };
        report.findings.push(Finding {
            case: i as u64,
            problem: Problem::SeedRejected(rejected),
            input: seed_input.clone(),
        });
    }
    let epoch = Instant::now();
    let (started, running) = watchdog(name, limits.hang);
    let began = Instant::now();
    for case in first..first + count {
        let input = mutate::input(&target.seeds, seed, case);
        running.store(case, Relaxed);
        started.store(epoch.elapsed().as_millis() as u64 + 1, Relaxed);
        let t = Instant::now();
        let baseline = alloc::begin_case(target.name, case, limits.allocation);
        let outcome = catch_unwind(AssertUnwindSafe(|| (target.decode)(&input)));
        let peak = alloc::case_peak(baseline);
        let took = t.elapsed();
        started.store(0, Relaxed);
        report.cases += 1;
        report.peak_bytes = report.peak_bytes.max(peak);
        if took > report.slowest {
            (report.slowest, report.slowest_case) = (took, case);
        }
        let problem = match outcome {
            Ok(Ok(())) => {
                report.accepted += 1;
                None
            }
            Ok(Err(message)) => {
                report.rejected += 1;
                (!(target.names_input)(&message)).then_some(Problem::Unnamed(message))
            }
            Err(_) => Some(Problem::Panic(
                LAST_PANIC
                    .with(|p| p.borrow_mut().take())
                    .unwrap_or_else(|| "a panic".into()),
            )),
        };
        if let Some(problem) = problem {
            // Keep the first few of each kind: one bug tends to fire thousands of times.
            let same = report
                .findings
                .iter()
                .filter(|f| std::mem::discriminant(&f.problem) == std::mem::discriminant(&problem))
                .count();
            if same < 5 {
                report.findings.push(Finding {
                    case,
                    problem,
                    input,
                });
            }
        }
        if report.cases % 1000 == 0 {
            report.seconds = began.elapsed().as_secs_f64();
            progress(&report);
        }
    }
    started.store(u64::MAX, Relaxed);
    report.seconds = began.elapsed().as_secs_f64();
    std::panic::set_hook(previous_hook);
    report
}

impl Report {
    /// One line: cases, accepted and rejected, the slowest case and the memory peak.
    pub fn line(&self) -> String {
        format!(
            "{}: {} cases in {:.1} s ({} accepted, {} rejected), {} problems; slowest case {} \
             ({:.1} ms), peak {:.1} MiB above the case's start",
            self.target,
            self.cases,
            self.seconds,
            self.accepted,
            self.rejected,
            self.findings.len(),
            self.slowest_case,
            self.slowest.as_secs_f64() * 1e3,
            self.peak_bytes as f64 / (1 << 20) as f64
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_that_keeps_running_is_a_hang_after_the_limit() {
        let mut clock = HangClock::default();
        let mut ran = Duration::ZERO;
        for _ in 0..=100 {
            ran = clock.tick(7, TICK);
        }
        assert_eq!(ran, TICK * 100);
        assert!(ran > Duration::from_secs(19));
    }

    #[test]
    fn a_stopped_process_adds_one_capped_tick_not_the_time_it_was_stopped() {
        let mut clock = HangClock::default();
        clock.tick(7, TICK);
        assert_eq!(clock.tick(7, Duration::from_secs(1800)), MAX_TICK);
        assert_eq!(clock.tick(7, TICK), MAX_TICK + TICK);
    }

    #[test]
    fn each_new_case_starts_from_zero() {
        let mut clock = HangClock::default();
        clock.tick(7, TICK);
        clock.tick(7, Duration::from_secs(15));
        assert_eq!(clock.tick(9, TICK), Duration::ZERO);
        assert_eq!(clock.tick(0, TICK), Duration::ZERO);
        assert_eq!(clock.tick(9, TICK), Duration::ZERO);
        assert_eq!(clock.tick(9, TICK), TICK);
    }
}
