//! CPU time: the application thread's (which a fence wait does not advance) and the whole
//! process's (every thread, lavapipe's "GPU" included). Elsewhere than Unix, wall time.
//!
//! Read next: `step.rs`.

use std::time::{Duration, Instant};

/// The application thread's CPU time (user + system) so far. Sleeping in a fence wait does not
/// advance it. Elsewhere than Unix, wall time (which does include waits).
pub(super) fn thread_cpu_time() -> Duration {
    cpu_time(
        #[cfg(unix)]
        libc::CLOCK_THREAD_CPUTIME_ID,
    )
}

/// The whole process's CPU time so far, every thread's: on a CPU driver such as lavapipe this
/// includes the "GPU"'s work, and unlike wall time it does not grow when other programs take
/// the cores. Elsewhere than Unix, wall time.
pub(super) fn process_cpu_time() -> Duration {
    cpu_time(
        #[cfg(unix)]
        libc::CLOCK_PROCESS_CPUTIME_ID,
    )
}

fn cpu_time(#[cfg(unix)] clock: libc::clockid_t) -> Duration {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes one timespec into `ts`, which outlives the call.
        let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
        if rc == 0 {
            return Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32);
        }
    }
    use std::sync::OnceLock;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed()
}
