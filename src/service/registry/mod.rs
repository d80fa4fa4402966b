//! The solves the service knows, by id ([`Registry`]), and what each has said so far: `log`
//! (the events, what readers see, the store's records), `solve` (one solve: its log, what its
//! thread pushes, cancel, `done`), `policy` (when a new advisory replaces the one streamed),
//! `mirror` (a solve's part in the shared event store: the gate, hand-over, records applied),
//! `choice` (the `alternative` events of issue 24 and each label's rule).
//! Two rules hold here: nothing is added after `done`, and `extra_fuel_kg` never rises along
//! the log among separated advisories.
//!
//! Finished solves are kept for `--retain-s` and at most [`MAX_FINISHED`] of them, then
//! forgotten by [`Registry::sweep`]. This module does not start threads or tasks, does not
//! verify advisories (the sink does, before pushing) and does not talk to the store.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use lumberjack_core::search::budget::MemoryAccount;
use std::time::{Duration, Instant};

mod choice;
#[cfg(test)]
mod fixtures;
mod log;
mod mirror;
mod policy;
mod solve;

pub use log::{Done, Event, Gate, Log, Record, SentAdvisory, SentAlternative};
pub use solve::{Pushed, Solve};

/// Most finished solves kept, whatever `--retain-s` says: bounds memory under a flood of
/// quick solves.
pub const MAX_FINISHED: usize = 10_000;

/// Every solve by id.
#[derive(Debug)]
pub struct Registry {
    solves: Mutex<HashMap<String, Arc<Solve>>>,
    retain: Duration,
    gated: bool,
    /// The account every log registered here is counted in, once set.
    memory: OnceLock<Arc<MemoryAccount>>,
}

impl Registry {
    pub fn new(retain: Duration) -> Self {
        Self {
            solves: Mutex::new(HashMap::new()),
            retain,
            gated: false,
            memory: OnceLock::new(),
        }
    }

    /// Counts every log registered from now on in `account` (the solves' memory budget), so
    /// that retained logs and logs held by readers leave less to new solves.
    pub fn count_logs_in(&self, account: Arc<MemoryAccount>) {
        let _first = self.memory.set(account);
    }

    fn map(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Solve>>> {
        // A panic while holding this lock cannot leave the map inconsistent (every
        // operation is a single insert, lookup or retain), so poisoning is ignored.
        self.solves
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Readers of the solves this replica runs see only what the store holds (a shared
    /// store is configured).
    pub fn gated(mut self) -> Self {
        self.gated = true;
        self
    }

    pub fn insert(&self, solve: Arc<Solve>) {
        if self.gated {
            solve.hold_until_durable();
        }
        if let Some(account) = self.memory.get() {
            solve.count_log_in(account);
        }
        self.map().insert(solve.id.clone(), solve);
    }

    /// Inserts `solve` unless a solve of that id is known: returns the one kept, and whether
    /// it is `solve`. Not gated (a mirror of the store).
    pub fn insert_mirror(&self, solve: Arc<Solve>) -> (Arc<Solve>, bool) {
        let mut map = self.map();
        if let Some(known) = map.get(&solve.id) {
            return (Arc::clone(known), false);
        }
        if let Some(account) = self.memory.get() {
            solve.count_log_in(account);
        }
        map.insert(solve.id.clone(), Arc::clone(&solve));
        (solve, true)
    }

    pub fn get(&self, id: &str) -> Option<Arc<Solve>> {
        self.map().get(id).cloned()
    }

    /// Solves not done yet.
    pub fn running(&self) -> Vec<Arc<Solve>> {
        self.map()
            .values()
            .filter(|s| !s.is_done())
            .cloned()
            .collect()
    }

    /// Time until the first running solve reaches its deadline (for `Retry-After`).
    pub fn soonest_deadline_in(&self, now: Instant) -> Option<Duration> {
        self.running()
            .iter()
            .map(|s| s.deadline.saturating_duration_since(now))
            .min()
    }

    /// Forgets solves finished more than `retain` ago, and the oldest finished ones beyond
    /// [`MAX_FINISHED`]. Returns how many were forgotten.
    pub fn sweep(&self, now: Instant) -> usize {
        let mut map = self.map();
        let before = map.len();
        map.retain(|_, s| {
            s.done_at()
                .is_none_or(|at| now.saturating_duration_since(at) < self.retain)
        });
        let mut finished: Vec<(Instant, String)> = map
            .iter()
            .filter_map(|(id, s)| s.done_at().map(|at| (at, id.clone())))
            .collect();
        if finished.len() > MAX_FINISHED {
            finished.sort();
            let excess = finished.len() - MAX_FINISHED;
            for (_, id) in finished.into_iter().take(excess) {
                map.remove(&id);
            }
        }
        before - map.len()
    }

    pub fn len(&self) -> usize {
        self.map().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::metrics::Metrics;
    use crate::service::registry::fixtures::adv;
    use crate::wire::DoneReason;

    #[test]
    fn sweep_forgets_finished_solves_after_retention() {
        let m = Metrics::new();
        let r = Registry::new(Duration::from_secs(10));
        let running = Arc::new(Solve::new("run".into(), Instant::now(), 5.0));
        let finished = Arc::new(Solve::new("fin".into(), Instant::now(), 5.0));
        finished.finish(DoneReason::Exhausted, &m);
        r.insert(Arc::clone(&running));
        r.insert(finished);
        assert_eq!(r.sweep(Instant::now()), 0);
        assert_eq!(r.sweep(Instant::now() + Duration::from_secs(11)), 1);
        assert!(r.get("run").is_some() && r.get("fin").is_none());
        assert_eq!(r.running().len(), 1);
        assert!(r
            .soonest_deadline_in(Instant::now())
            .is_some_and(|d| d <= Duration::from_secs(5)));
    }

    /// A finished log is counted in the memory account: the charge stays while the solve is
    /// retained or a reader holds it, and is given back once it is forgotten and let go.
    #[test]
    fn a_log_is_counted_in_the_memory_account_until_it_is_let_go() {
        let account = Arc::new(MemoryAccount::new(1 << 30));
        let r = Registry::new(Duration::ZERO);
        r.count_logs_in(Arc::clone(&account));
        let m = Metrics::new();
        let s = Arc::new(Solve::new("a".into(), Instant::now(), 5.0));
        s.push_event(Event::Progress(r#"{"phase":"started"}"#.into()));
        r.insert(Arc::clone(&s));
        s.push_advisory(adv(10.0), &m);
        assert_eq!(
            account.used_bytes(),
            0,
            "a running solve's log is in its reserve"
        );
        s.finish(DoneReason::Exhausted, &m);
        assert!(account.used_bytes() > 200, "a finished log is counted");
        // An SSE stream holds its solve (`sse::stream` takes an `Arc<Solve>`).
        let stream = Arc::clone(&s);
        assert_eq!(r.sweep(Instant::now() + Duration::from_secs(1)), 1);
        drop(s);
        assert!(account.used_bytes() > 0, "a stream still holds the log");
        drop(stream);
        assert_eq!(account.used_bytes(), 0);
    }
}
