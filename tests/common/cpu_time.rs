//! The CPU time of the calling thread: what a test measures when it asks how much work a call
//! does on this thread (a frame, a parse), not how long the machine took to give it the CPU.
//! Wall time on a loaded 2-core machine (other test binaries, a browser, the compiler) grew
//! several times for the same work; this thread's CPU time does not.
#![allow(dead_code)]

use std::time::Duration;

/// CPU time consumed by this thread so far (`CLOCK_THREAD_CPUTIME_ID`).
#[cfg(unix)]
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec and the clock id is a constant of the platform.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// Elsewhere: the wall clock since the first call (an upper bound of the thread's CPU time).
#[cfg(not(unix))]
pub fn thread_cpu_time() -> Duration {
    use std::sync::OnceLock;
    static START: OnceLock<std::time::Instant> = OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed()
}

/// The CPU time `f` takes on this thread, and its result.
pub fn on_this_thread<T>(f: impl FnOnce() -> T) -> (Duration, T) {
    let start = thread_cpu_time();
    let out = f();
    (thread_cpu_time() - start, out)
}
