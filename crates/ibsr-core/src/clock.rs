//! The two clocks a run is timed with (docs/design.md §7): the CPU time of the calling thread,
//! which counts only the work of that thread and so does not grow with the machine's load,
//! and the wall clock, which does.

use std::time::{Duration, Instant};

/// The CPU time the calling thread has used since it started (`CLOCK_THREAD_CPUTIME_ID`).
/// Differences of two readings on the same thread are the CPU time of the code between them.
/// On platforms without a per-thread CPU clock (not Unix) it is always zero.
///
/// ```
/// use ibsr_core::clock::thread_cpu_time;
/// let t0 = thread_cpu_time();
/// let mut x = 0u64;
/// for i in 0..2_000_000u64 {
///     x = x.wrapping_mul(31).wrapping_add(std::hint::black_box(i));
/// }
/// std::hint::black_box(x);
/// assert!(thread_cpu_time() > t0);
/// ```
#[cfg(unix)]
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; clock_gettime only writes into it. The
    // thread CPU clock exists on every supported Unix, so the call cannot fail; if it did,
    // `ts` keeps its zeros and the reading is 0.
    unsafe {
        libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts);
    }
    Duration::new(
        ts.tv_sec.max(0) as u64,
        ts.tv_nsec.clamp(0, 999_999_999) as u32,
    )
}

/// See the Unix version: no per-thread CPU clock here, always zero.
#[cfg(not(unix))]
pub fn thread_cpu_time() -> Duration {
    Duration::ZERO
}

/// CPU and wall time spent, accumulated over timed sections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Spent {
    /// CPU time of the thread.
    pub cpu: Duration,
    /// Wall-clock time.
    pub wall: Duration,
}

/// A reading of both clocks, to measure what was spent since.
#[derive(Debug, Clone, Copy)]
pub struct Stamp {
    cpu: Duration,
    wall: Instant,
}

impl Stamp {
    /// Both clocks now.
    #[inline]
    pub fn now() -> Self {
        Stamp {
            cpu: thread_cpu_time(),
            wall: Instant::now(),
        }
    }

    /// What was spent since this reading (on this thread, for the CPU time).
    #[inline]
    pub fn elapsed(&self) -> Spent {
        Spent {
            cpu: thread_cpu_time().saturating_sub(self.cpu),
            wall: self.wall.elapsed(),
        }
    }
}

impl std::ops::AddAssign for Spent {
    fn add_assign(&mut self, other: Spent) {
        self.cpu += other.cpu;
        self.wall += other.wall;
    }
}
