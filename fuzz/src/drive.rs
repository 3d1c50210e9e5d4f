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
    // Read on the thread that runs the cases: the watchdog measures that thread's CPU time.
    let cpu = CpuClock::of_this_thread();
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
            let now_cpu = cpu.as_ref().and_then(CpuClock::read);
            let ran = clock.tick(began, tick, now_cpu);
            if let Some(why) = ran.hang(hang) {
                eprintln!(
                    "fuzz: target {name} case {} has {why}: a hang (replay it with \
                     fuzz-campaign --target {name} --case {})",
                    c.load(Relaxed),
                    c.load(Relaxed)
                );
                std::process::exit(3);
            }
        }
    });
    (started, case)
}

/// How often the watchdog looks, and the most one look may add to a case's wall time.
const TICK: Duration = Duration::from_millis(200);
const MAX_TICK: Duration = Duration::from_secs(1);

/// The CPU-time clock of one thread (Linux; elsewhere the watchdog counts wall time only).
struct CpuClock(#[cfg_attr(not(target_os = "linux"), allow(dead_code))] i32);

impl CpuClock {
    #[cfg(target_os = "linux")]
    fn of_this_thread() -> Option<CpuClock> {
        let mut id: libc::clockid_t = 0;
        // SAFETY: pthread_self is always a valid thread, and `id` is a valid out-pointer.
        let rc = unsafe { libc::pthread_getcpuclockid(libc::pthread_self(), &mut id) };
        (rc == 0).then_some(CpuClock(id))
    }

    #[cfg(not(target_os = "linux"))]
    fn of_this_thread() -> Option<CpuClock> {
        None
    }

    #[cfg(target_os = "linux")]
    fn read(&self) -> Option<Duration> {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid out-pointer; a clock of a thread that has exited gives an error.
        let rc = unsafe { libc::clock_gettime(self.0, &mut t) };
        (rc == 0).then(|| Duration::new(t.tv_sec as u64, t.tv_nsec as u32))
    }

    #[cfg(not(target_os = "linux"))]
    fn read(&self) -> Option<Duration> {
        None
    }
}

/// What the running case has had so far. Wall times are counted in the watchdog's ticks with
/// each tick capped: a stopped process (SIGSTOP, Ctrl-Z, a suspended machine) stops the watchdog
/// too, and the wall time that passed meanwhile is no case's, so a campaign resumed with SIGCONT
/// reports no hang.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Ran {
    wall: Duration,
    /// CPU time of the thread that runs the cases (None where it cannot be read). A process
    /// starved of CPU by other load runs its case slowly but gets no more CPU time per case, so
    /// it reports no hang however long the case takes on the wall clock.
    cpu: Option<Duration>,
    /// Wall time since that thread last used any CPU: a case blocked on a lock or a socket.
    stalled: Duration,
}

impl Ran {
    /// Why this is a hang under `limit`, or None.
    fn hang(&self, limit: Duration) -> Option<String> {
        let secs = limit.as_secs_f64();
        match self.cpu {
            Some(cpu) if cpu > limit => Some(format!("used over {secs:.1} s of CPU time")),
            Some(_) if self.stalled > limit => {
                Some(format!("used no CPU for over {secs:.1} s (blocked)"))
            }
            None if self.wall > limit => Some(format!("run for over {secs:.1} s")),
            _ => None,
        }
    }
}

/// The running case's time, reset when a new case begins.
#[derive(Debug, Default)]
struct HangClock {
    /// The start stamp of the case being timed (0: none).
    watched: u64,
    wall: Duration,
    stalled: Duration,
    /// The thread's CPU time at the first look at this case, and at the last look.
    cpu_at_first_look: Option<Duration>,
    cpu_at_last_look: Option<Duration>,
}

impl HangClock {
    /// One look: `began` is the running case's start stamp, `tick` the wall time since the last
    /// look, `cpu` the case thread's CPU time now.
    fn tick(&mut self, began: u64, tick: Duration, cpu: Option<Duration>) -> Ran {
        let tick = tick.min(MAX_TICK);
        if began == 0 || began != self.watched {
            self.watched = began;
            self.wall = Duration::ZERO;
            self.stalled = Duration::ZERO;
            self.cpu_at_first_look = cpu;
        } else {
            self.wall += tick;
            let progressed = match (cpu, self.cpu_at_last_look) {
                (Some(now), Some(last)) => now > last,
                _ => true,
            };
            self.stalled = if progressed {
                Duration::ZERO
            } else {
                self.stalled + tick
            };
        }
        self.cpu_at_last_look = cpu;
        Ran {
            wall: self.wall,
            cpu: cpu
                .zip(self.cpu_at_first_look)
                .map(|(now, first)| now.saturating_sub(first)),
            stalled: self.stalled,
        }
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

    const LIMIT: Duration = Duration::from_secs(20);

    #[test]
    fn a_case_that_keeps_computing_is_a_hang_after_the_limit_of_cpu_time() {
        let mut clock = HangClock::default();
        let mut ran = clock.tick(7, TICK, Some(Duration::from_secs(3)));
        for i in 1..=101 {
            ran = clock.tick(7, TICK, Some(Duration::from_secs(3) + TICK * i));
        }
        assert_eq!(ran.cpu, Some(TICK * 101));
        assert!(ran.hang(LIMIT).unwrap().contains("CPU time"));
        let ran = clock.tick(7, TICK, Some(Duration::from_secs(3) + TICK * 99));
        assert_eq!(ran.hang(LIMIT), None);
    }

    #[test]
    fn a_starved_process_is_no_hang_while_its_case_gets_little_cpu() {
        let mut clock = HangClock::default();
        clock.tick(7, TICK, Some(Duration::ZERO));
        // 100 s of wall time at 5% of a core: 5 s of CPU time.
        let mut ran = clock.tick(7, TICK, Some(Duration::ZERO));
        for i in 1..=500 {
            ran = clock.tick(7, TICK, Some(TICK * i / 20));
        }
        assert_eq!(ran.wall, TICK * 501);
        assert_eq!(ran.hang(LIMIT), None);
    }

    #[test]
    fn a_blocked_case_is_a_hang_once_it_has_used_no_cpu_for_the_limit() {
        let mut clock = HangClock::default();
        let mut ran = clock.tick(7, TICK, Some(Duration::ZERO));
        for i in 1..=50 {
            ran = clock.tick(7, TICK, Some(TICK * i / 20));
        }
        let cpu = ran.cpu.unwrap();
        for _ in 0..100 {
            ran = clock.tick(7, TICK, Some(cpu));
        }
        assert_eq!(ran.stalled, TICK * 100);
        assert_eq!(ran.hang(LIMIT), None);
        ran = clock.tick(7, TICK, Some(cpu));
        assert!(ran.hang(LIMIT).unwrap().contains("blocked"));
        ran = clock.tick(7, TICK, Some(cpu + Duration::from_micros(1)));
        assert_eq!(ran.stalled, Duration::ZERO);
    }

    #[test]
    fn without_a_cpu_clock_the_wall_time_decides() {
        let mut clock = HangClock::default();
        let mut ran = clock.tick(7, TICK, None);
        for _ in 0..=100 {
            ran = clock.tick(7, TICK, None);
        }
        assert_eq!(ran.cpu, None);
        assert!(ran.hang(LIMIT).is_some());
    }

    #[test]
    fn a_stopped_process_adds_one_capped_tick_not_the_time_it_was_stopped() {
        let mut clock = HangClock::default();
        clock.tick(7, TICK, None);
        assert_eq!(
            clock.tick(7, Duration::from_secs(1800), None).wall,
            MAX_TICK
        );
        assert_eq!(clock.tick(7, TICK, None).wall, MAX_TICK + TICK);
    }

    #[test]
    fn each_new_case_starts_from_zero() {
        let mut clock = HangClock::default();
        clock.tick(7, TICK, Some(Duration::from_secs(1)));
        clock.tick(7, Duration::from_secs(15), Some(Duration::from_secs(9)));
        let ran = clock.tick(9, TICK, Some(Duration::from_secs(10)));
        assert_eq!((ran.wall, ran.cpu), (Duration::ZERO, Some(Duration::ZERO)));
        assert_eq!(clock.tick(0, TICK, None).wall, Duration::ZERO);
        assert_eq!(
            clock.tick(9, TICK, Some(Duration::from_secs(11))).wall,
            Duration::ZERO
        );
        let ran = clock.tick(9, TICK, Some(Duration::from_secs(12)));
        assert_eq!((ran.wall, ran.cpu), (TICK, Some(Duration::from_secs(1))));
    }

    #[test]
    fn this_threads_cpu_clock_advances_with_work() {
        let Some(clock) = CpuClock::of_this_thread() else {
            return; // not Linux
        };
        let before = clock.read().unwrap();
        let mut x = 0u64;
        for i in 0..20_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        assert!(clock.read().unwrap() > before);
    }
}
