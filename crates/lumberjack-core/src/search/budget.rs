//! What bounds a solve: a deadline, a cancel flag, a step budget and a memory budget. The
//! only place in the core that reads the clock.
//!
//! Hot loops hold a [`Meter`] and call [`Meter::step`] once per node or check: it counts
//! locally and, every [`FLUSH_STEPS`] steps, adds to the shared count and looks at the flag
//! and the clock. Hitting a limit is an outcome ([`StopReason`]), not an error.
//!
//! Memory has two limits. Each search may hold at most [`Budget::memory_limit_bytes`]; and
//! every solve of a process may draw on one shared [`MemoryAccount`] (the service's
//! `--memory-limit`), so that four solves cannot each take what only one may. What a rung
//! holds (its trajectory sets, the oracle built on them, the search's memo) is charged to
//! the account as it grows, as a [`Charge`] that gives the bytes back when it is dropped; a
//! charge the account cannot cover is refused with [`StopReason::Memory`], and the rung is
//! abandoned instead of the process running out of memory. The account is a number and an
//! atomic: where the limit comes from (cgroup, `/proc/meminfo`) is the shell's business.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often a meter looks at the clock and the flag.
pub const FLUSH_STEPS: u64 = 1024;

/// A meter charges the shared account in multiples of this.
pub const CHARGE_GRANULE_BYTES: usize = 64 << 10;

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
    /// A second flag, the caller's own (a sector stops a cluster at its first plan with it):
    /// reported as a cancel.
    halt: Option<Arc<AtomicBool>>,
    step_limit: Option<u64>,
    steps: AtomicU64,
    /// Most bytes one search may hold in memoised rows and heap entries.
    pub memory_limit_bytes: usize,
    /// The process-wide account every charge is also drawn on (none: only the limit above).
    account: Option<Arc<MemoryAccount>>,
}

/// The default memory budget of one search: 1 GiB.
pub const DEFAULT_MEMORY_LIMIT_BYTES: usize = 1 << 30;

impl Budget {
    /// No limit at all but memory.
    pub fn unlimited() -> Self {
        Self {
            deadline: None,
            cancel: Arc::new(AtomicBool::new(false)),
            halt: None,
            step_limit: None,
            steps: AtomicU64::new(0),
            memory_limit_bytes: DEFAULT_MEMORY_LIMIT_BYTES,
            account: None,
        }
    }

    pub fn with_deadline(mut self, deadline: Instant) -> Self {
        self.deadline = Some(deadline);
        self
    }

    pub fn with_timeout(self, timeout: Duration) -> Self {
        self.with_deadline(Instant::now() + timeout)
    }

    /// The earlier of its deadline and `slice` from now.
    pub fn with_slice(self, slice: Duration) -> Self {
        let end = Instant::now() + slice;
        match self.deadline {
            Some(d) if d <= end => self,
            _ => self.with_deadline(end),
        }
    }

    /// A budget for a part of this one's work that may take at most `slice` from now: the
    /// same flags, memory limit and account, the earlier deadline; `None` for a step-limited
    /// budget, which stays deterministic (no clock) by running the part on itself.
    pub fn sliced(&self, slice: Duration) -> Option<Budget> {
        if self.has_step_limit() {
            return None;
        }
        let mut part = Budget::unlimited()
            .with_cancel(Arc::clone(&self.cancel))
            .with_memory_limit(self.memory_limit_bytes);
        part.halt = self.halt.clone();
        part.account = self.account.clone();
        part.deadline = self.deadline;
        Some(part.with_slice(slice))
    }

    pub fn with_cancel(mut self, cancel: Arc<AtomicBool>) -> Self {
        self.cancel = cancel;
        self
    }

    /// Also stops (as cancelled) once `halt` is set.
    pub fn with_halt(mut self, halt: Arc<AtomicBool>) -> Self {
        self.halt = Some(halt);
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

    /// Draws every charge of this budget on `account` too, shared with other solves.
    pub fn with_memory_account(mut self, account: Arc<MemoryAccount>) -> Self {
        self.account = Some(account);
        self
    }

    pub fn memory_account(&self) -> Option<&Arc<MemoryAccount>> {
        self.account.as_ref()
    }

    /// An empty charge against this budget's account, to grow with [`Budget::recharge`].
    pub fn no_charge(&self) -> Charge {
        Charge {
            account: self.account.clone(),
            bytes: 0,
        }
    }

    /// Makes `charge` hold `bytes` (more or fewer than it does): refused with
    /// [`StopReason::Memory`], and `charge` left as it was, when `bytes` are over this
    /// budget's own limit or the shared account cannot cover the growth.
    pub fn recharge(&self, charge: &mut Charge, bytes: usize) -> Result<(), StopReason> {
        if bytes > self.memory_limit_bytes {
            return Err(StopReason::Memory);
        }
        charge.resize(bytes)
    }

    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.cancel)
    }

    /// The second stop flag ([`Budget::with_halt`]), for a budget derived from this one.
    pub fn halt_flag(&self) -> Option<Arc<AtomicBool>> {
        self.halt.clone()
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

    /// The step budget, when there is one.
    pub fn step_limit(&self) -> Option<u64> {
        self.step_limit
    }

    pub fn steps_used(&self) -> u64 {
        self.steps.load(Ordering::Relaxed)
    }

    /// Checks the flag, the clock and the step count now.
    pub fn check(&self) -> Result<(), StopReason> {
        if self.cancel.load(Ordering::Relaxed)
            || self
                .halt
                .as_ref()
                .is_some_and(|h| h.load(Ordering::Relaxed))
        {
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
            charge: self.no_charge(),
        }
    }

    fn add_steps(&self, n: u64) {
        self.steps.fetch_add(n, Ordering::Relaxed);
    }
}

/// A per-thread step counter over a shared [`Budget`], and the memory its search holds.
#[derive(Debug)]
pub struct Meter<'a> {
    budget: &'a Budget,
    local: u64,
    /// What the search told [`Meter::memory`] last, charged to the shared account.
    charge: Charge,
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

    /// The search now holds `bytes` (more or fewer than last time): charged to the shared
    /// account, and given back when the meter is dropped. Fails when `bytes` exceed the
    /// search's memory budget or the account cannot cover them.
    ///
    /// Searches call this on every new row or node, so the account (an atomic other solves
    /// touch too) is charged in whole [`CHARGE_GRANULE_BYTES`] and only when that changes.
    #[inline]
    pub fn memory(&mut self, bytes: usize) -> Result<(), StopReason> {
        if bytes > self.budget.memory_limit_bytes {
            return Err(StopReason::Memory);
        }
        let granules = bytes.div_ceil(CHARGE_GRANULE_BYTES) * CHARGE_GRANULE_BYTES;
        if granules == self.charge.bytes {
            return Ok(());
        }
        self.charge.resize(granules)
    }
}

impl Drop for Meter<'_> {
    fn drop(&mut self) {
        self.budget.add_steps(self.local);
    }
}

/// The memory all solves of a process share: a limit, and the bytes charged against it.
#[derive(Debug)]
pub struct MemoryAccount {
    limit_bytes: usize,
    used_bytes: AtomicUsize,
    /// The most bytes charged at once since the account was made.
    peak_bytes: AtomicUsize,
    /// Charges refused: each is a rung given up (or skipped by the greedy sweep) or a solve
    /// not admitted.
    refusals: AtomicU64,
}

impl MemoryAccount {
    pub fn new(limit_bytes: usize) -> Self {
        Self {
            limit_bytes,
            used_bytes: AtomicUsize::new(0),
            peak_bytes: AtomicUsize::new(0),
            refusals: AtomicU64::new(0),
        }
    }

    pub fn limit_bytes(&self) -> usize {
        self.limit_bytes
    }

    pub fn used_bytes(&self) -> usize {
        self.used_bytes.load(Ordering::Relaxed)
    }

    pub fn available_bytes(&self) -> usize {
        self.limit_bytes.saturating_sub(self.used_bytes())
    }

    pub fn peak_bytes(&self) -> usize {
        self.peak_bytes.load(Ordering::Relaxed)
    }

    pub fn refusals(&self) -> u64 {
        self.refusals.load(Ordering::Relaxed)
    }

    /// `bytes` charged now, given back when the charge is dropped; `None` when they are more
    /// than is left.
    pub fn try_charge(self: &Arc<Self>, bytes: usize) -> Option<Charge> {
        self.try_add(bytes).then(|| Charge {
            account: Some(Arc::clone(self)),
            bytes,
        })
    }

    /// A charge of nothing yet on this account that [`Charge::grow_past_limit`] grows: memory
    /// the service holds whatever the limit (event logs), counted so that new work sees it.
    pub fn tally(self: &Arc<Self>) -> Charge {
        Charge {
            account: Some(Arc::clone(self)),
            bytes: 0,
        }
    }

    /// Adds `bytes` if they fit under the limit, all or nothing, whatever other threads do.
    fn try_add(&self, bytes: usize) -> bool {
        let grown = self
            .used_bytes
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |used| {
                used.checked_add(bytes).filter(|&u| u <= self.limit_bytes)
            });
        match grown {
            Ok(before) => {
                self.peak_bytes.fetch_max(before + bytes, Ordering::Relaxed);
                true
            }
            Err(_) => {
                self.refusals.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    fn sub(&self, bytes: usize) {
        self.used_bytes.fetch_sub(bytes, Ordering::AcqRel);
    }
}

/// Bytes charged to a [`MemoryAccount`] (or to none, the default), given back when dropped.
#[derive(Debug, Default)]
pub struct Charge {
    account: Option<Arc<MemoryAccount>>,
    bytes: usize,
}

impl Charge {
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// Grows the charge by `bytes` even past the account's limit: for memory already in use,
    /// which must be counted, not refused.
    pub fn grow_past_limit(&mut self, bytes: usize) {
        if let Some(account) = &self.account {
            let before = account.used_bytes.fetch_add(bytes, Ordering::AcqRel);
            account
                .peak_bytes
                .fetch_max(before + bytes, Ordering::Relaxed);
        }
        self.bytes += bytes;
    }

    /// Grows or shrinks the charge to `bytes`; a growth the account cannot cover is refused
    /// and the charge stays as it was.
    fn resize(&mut self, bytes: usize) -> Result<(), StopReason> {
        if let Some(account) = &self.account {
            if bytes > self.bytes {
                if !account.try_add(bytes - self.bytes) {
                    return Err(StopReason::Memory);
                }
            } else {
                account.sub(self.bytes - bytes);
            }
        }
        self.bytes = bytes;
        Ok(())
    }
}

impl Drop for Charge {
    fn drop(&mut self) {
        if let Some(account) = &self.account {
            account.sub(self.bytes);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A slice shares the solve's flags and account and ends at the earlier deadline; a
    /// step-limited budget gives none (it must not read the clock).
    #[test]
    fn a_slice_shares_the_flags_and_ends_first() {
        let account = Arc::new(MemoryAccount::new(1 << 20));
        let far = Budget::unlimited()
            .with_timeout(Duration::from_secs(3600))
            .with_memory_account(Arc::clone(&account));
        let part = far.sliced(Duration::from_millis(1)).expect("a slice");
        assert!(part.deadline() < far.deadline());
        assert!(part
            .memory_account()
            .is_some_and(|a| Arc::ptr_eq(a, &account)));
        std::thread::sleep(Duration::from_millis(5));
        assert_eq!(part.check(), Err(StopReason::Deadline));
        assert_eq!(far.check(), Ok(()));
        let near = Budget::unlimited().with_timeout(Duration::from_millis(1));
        let part = near.sliced(Duration::from_secs(3600)).expect("a slice");
        assert_eq!(part.deadline(), near.deadline());
        far.cancel();
        let part = far.sliced(Duration::from_secs(3600)).expect("a slice");
        assert_eq!(part.check(), Err(StopReason::Cancelled));
        assert!(Budget::unlimited()
            .with_step_limit(10)
            .sliced(Duration::from_secs(1))
            .is_none());
    }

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

    #[test]
    fn an_account_refuses_what_is_not_left_and_gets_everything_back() {
        let account = Arc::new(MemoryAccount::new(1000));
        let a = account.try_charge(600).expect("fits");
        assert!(account.try_charge(401).is_none());
        assert_eq!(account.used_bytes(), 600, "a refused charge takes nothing");
        let b = account.try_charge(400).expect("fits exactly");
        assert_eq!(account.available_bytes(), 0);
        drop(a);
        assert_eq!(account.available_bytes(), 600);
        drop(b);
        assert_eq!(account.used_bytes(), 0);
        assert_eq!(account.peak_bytes(), 1000);
        assert_eq!(account.refusals(), 1);
    }

    #[test]
    fn budgets_sharing_an_account_stop_each_other_with_memory() {
        const G: usize = CHARGE_GRANULE_BYTES;
        let account = Arc::new(MemoryAccount::new(10 * G));
        let one = Budget::unlimited().with_memory_account(Arc::clone(&account));
        let two = Budget::unlimited().with_memory_account(Arc::clone(&account));
        let mut m1 = one.meter();
        m1.memory(8 * G - 10).expect("fits");
        assert_eq!(account.used_bytes(), 8 * G, "whole granules");
        let mut m2 = two.meter();
        assert_eq!(m2.memory(2 * G + 1), Err(StopReason::Memory));
        m2.memory(2 * G).expect("what is left");
        // A search that holds less gives the difference back at once.
        m1.memory(G).expect("shrinks");
        assert_eq!(account.used_bytes(), 3 * G);
        m2.memory(9 * G).expect("fits now");
        drop((m1, m2));
        assert_eq!(account.used_bytes(), 0);
    }

    #[test]
    fn the_own_limit_holds_with_room_in_the_account() {
        let account = Arc::new(MemoryAccount::new(1 << 40));
        let b = Budget::unlimited()
            .with_memory_limit(100)
            .with_memory_account(Arc::clone(&account));
        let mut charge = b.no_charge();
        assert_eq!(b.recharge(&mut charge, 101), Err(StopReason::Memory));
        b.recharge(&mut charge, 100).expect("at the limit");
        assert_eq!(account.used_bytes(), 100);
        drop(charge);
        assert_eq!(account.used_bytes(), 0);
    }

    /// Threads racing for one account never take more than it holds, and give it all back.
    #[test]
    fn racing_charges_never_overdraw() {
        let account = Arc::new(MemoryAccount::new(64 * 1000));
        std::thread::scope(|s| {
            for _ in 0..4 {
                let account = Arc::clone(&account);
                s.spawn(move || {
                    let mut held = Vec::new();
                    for _ in 0..1000 {
                        if let Some(c) = account.try_charge(1000) {
                            held.push(c);
                        }
                        assert!(account.used_bytes() <= account.limit_bytes());
                        if held.len() > 20 {
                            held.clear();
                        }
                    }
                });
            }
        });
        assert_eq!(account.used_bytes(), 0);
        assert!(account.peak_bytes() <= account.limit_bytes());
    }
}
