//! A global allocator for fuzzing binaries: the system allocator, counting live bytes (for a
//! case's peak) and refusing any single allocation over a limit, so that a length field of 2^40
//! is caught as the bug it is, naming the target and case, instead of paging the machine to death.
//!
//! A binary opts in with `#[global_allocator] static A: fuzz_decoders::GuardedAlloc = GuardedAlloc;`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering::Relaxed};

pub struct GuardedAlloc;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
/// The largest single allocation allowed while a case runs; 0 outside cases.
static LIMIT: AtomicUsize = AtomicUsize::new(0);
static TARGET: AtomicPtr<&'static str> = AtomicPtr::new(std::ptr::null_mut());
static CASE: AtomicU64 = AtomicU64::new(0);

/// Marks the start of `case` of `target`: resets the peak and arms the limit. Returns the live
/// bytes, for [`case_peak`].
pub fn begin_case(target: &'static &'static str, case: u64, limit: usize) -> usize {
    TARGET.store(target as *const _ as *mut _, Relaxed);
    CASE.store(case, Relaxed);
    let live = LIVE.load(Relaxed);
    PEAK.store(live, Relaxed);
    LIMIT.store(limit, Relaxed);
    live
}

/// Bytes above `baseline` at the peak of the case now ending; disarms the limit.
pub fn case_peak(baseline: usize) -> usize {
    LIMIT.store(0, Relaxed);
    PEAK.load(Relaxed).saturating_sub(baseline)
}

fn digits(mut n: u64, buffer: &mut [u8; 20]) -> &[u8] {
    let mut at = buffer.len();
    loop {
        at -= 1;
        buffer[at] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            return &buffer[at..];
        }
    }
}

/// Says which case asked for what, without allocating (the allocator is the caller).
fn refuse(size: usize) {
    let target = TARGET.load(Relaxed);
    let name: &str = if target.is_null() {
        "?"
    } else {
        unsafe { *target }
    };
    let (mut a, mut b) = ([0u8; 20], [0u8; 20]);
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(b"\nfuzz: refused an allocation of ");
    let _ = err.write_all(digits(size as u64, &mut a));
    let _ = err.write_all(b" bytes while decoding target ");
    let _ = err.write_all(name.as_bytes());
    let _ = err.write_all(b" case ");
    let _ = err.write_all(digits(CASE.load(Relaxed), &mut b));
    let _ = err.write_all(
        b" (an unbounded allocation; replay it with fuzz-campaign --target NAME --case N)\n",
    );
}

fn over_limit(size: usize) -> bool {
    let limit = LIMIT.load(Relaxed);
    if limit != 0 && size > limit {
        refuse(size);
        return true;
    }
    false
}

fn grew(size: usize) {
    let live = LIVE.fetch_add(size, Relaxed) + size;
    PEAK.fetch_max(live, Relaxed);
}

unsafe impl GlobalAlloc for GuardedAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if over_limit(layout.size()) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if over_limit(layout.size()) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if over_limit(new_size) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE.fetch_sub(layout.size(), Relaxed);
            grew(new_size);
        }
        p
    }
}
