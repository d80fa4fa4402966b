//! What bounds a solve: a deadline, a cancel flag, a step budget and a memory budget. The
//! only place in the core that reads the clock.
//!
//! Hot loops hold a [`Meter`] and call [`Meter::step`] once per node or check: it counts
//! locally and, every [`FLUSH_STEPS`] steps, adds to the shared count and looks at the flag
//! and the clock. Hitting a limit is an outcome ([`StopReason`]), not an error.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often a meter looks at the clock and the flag.
pub const FLUSH_STEPS: u64 = 1024;

/// Why a search stopped before finishing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    Deadline,
    Cancelled,
    Steps,
    Memory,
}

/// Shared limits of one solve.
#[derive(Debug)]
pub struct Budget {
    deadline: Option<Instant>,
    cancel: Arc<AtomicBool>,
    step_limit: Option<u64>,
    steps: AtomicU64,
    /// Most bytes one search may hold in memoised rows and heap entries.
    pub memory_limit_bytes: usize,
}

/// The default memory budget of one search: 1 GiB.
pub const DEFAULT_MEMORY_LIMIT_BYTES: usize = 1 << 30;

impl Budget {
    /// No limit at all but memory.
    pub fn unlimited() -> Self {
        Self {
            deadline: None,
            cancel: Arc::new(AtomicBool::new(false)),
            step_limit: None,
            steps: AtomicU64::new(0),
            memory_limit_bytes: DEFAULT_MEMORY_LIMIT_BYTES,
        }
    }

    pub fn with_deadline(mut self, deadline: Instant) -> Self {
        self.deadline = Some(deadline);
        self
    }

    pub fn with_timeout(self, timeout: Duration) -> Self {
        self.with_deadline(Instant::now() + timeout)
    }

    pub fn with_cancel(mut self, cancel: Arc<AtomicBool>) -> Self {
        self.cancel = cancel;
        self
    }

    /// A deterministic budget: stop after this many steps (nodes, checks, candidates).
    pub fn with_step_limit(mut self, steps: u64) -> Self {
        self.step_limit = Some(steps);
        self
    }

    pub fn with_memory_limit(mut self, bytes: usize) -> Self {
        self.memory_limit_bytes = bytes;
        self
    }

    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.cancel)
    }

    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    pub fn deadline(&self) -> Option<Instant> {
        self.deadline
    }

    pub fn has_step_limit(&self) -> bool {
        self.step_limit.is_some()
    }

    pub fn steps_used(&self) -> u64 {
        self.steps.load(Ordering::Relaxed)
    }

    /// Checks the flag, the clock and the step count now.
    pub fn check(&self) -> Result<(), StopReason> {
        if self.cancel.load(Ordering::Relaxed) {
            return Err(StopReason::Cancelled);
        }
        if let Some(limit) = self.step_limit {
            if self.steps.load(Ordering::Relaxed) >= limit {
                return Err(StopReason::Steps);
            }
        }
        if let Some(deadline) = self.deadline {
            if Instant::now() >= deadline {
                return Err(StopReason::Deadline);
            }
        }
        Ok(())
    }

    pub fn meter(&self) -> Meter<'_> {
        Meter {
            budget: self,
            local: 0,
        }
    }

    fn add_steps(&self, n: u64) {
        self.steps.fetch_add(n, Ordering::Relaxed);
    }
}

/// A per-thread step counter over a shared [`Budget`].
#[derive(Debug)]
pub struct Meter<'a> {
    budget: &'a Budget,
    local: u64,
}

impl Meter<'_> {
    #[inline]
    pub fn step(&mut self) -> Result<(), StopReason> {
        self.local += 1;
        if self.local >= FLUSH_STEPS {
            self.flush()
        } else {
            Ok(())
        }
    }

    #[cold]
    pub fn flush(&mut self) -> Result<(), StopReason> {
        self.budget.add_steps(self.local);
        self.local = 0;
        self.budget.check()
    }

    pub fn budget(&self) -> &Budget {
        self.budget
    }

    /// Fails when `bytes` exceed the memory budget.
    pub fn memory(&self, bytes: usize) -> Result<(), StopReason> {
        if bytes > self.budget.memory_limit_bytes {
            Err(StopReason::Memory)
        } else {
            Ok(())
        }
    }
}

impl Drop for Meter<'_> {
    fn drop(&mut self) {
        self.budget.add_steps(self.local);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_limit_stops() {
        let b = Budget::unlimited().with_step_limit(5000);
        let mut m = b.meter();
        let mut n = 0;
        while m.step().is_ok() {
            n += 1;
        }
        assert!((5000..5000 + FLUSH_STEPS as i32).contains(&n), "{n}");
    }

    #[test]
    fn cancel_and_deadline() {
        let b = Budget::unlimited();
        b.cancel();
        assert_eq!(b.check(), Err(StopReason::Cancelled));
        let b = Budget::unlimited().with_deadline(Instant::now());
        assert_eq!(b.check(), Err(StopReason::Deadline));
    }
}
