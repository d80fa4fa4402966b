//! [`exact_parallel`]: the exact search on several worker threads, for one fixed
//! discretisation (`solve`, `bench`; inside the anytime driver the workers take whole rungs
//! instead). Each worker explores its share of the root's values of the (single) cluster, all
//! sharing the bound, so that one worker's solution prunes the others. Every worker cuts its
//! root with the same bound (the shared one before they start), so that all of them branch
//! on the same aircraft at the root and the shares cover its values whatever the shared bound
//! is when each worker starts.
//!
//! A panic in a worker (in the search or in `on_improve`) is a bug, not a stop: the other
//! workers are told to stop, and the panic is resumed in the caller's thread with its
//! payload, so that the edge that catches panics reports an internal error.
//!
//! This module spawns scoped threads only; no I/O.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use super::component::{Component, ComponentResult, Limit, Share};
use super::{components, exact, SharedBound, Start};
use crate::search::{Budget, Outcome, SearchStats, Solution};
use crate::separation::Separation;

/// Below this many aircraft the search takes milliseconds: starting workers and filling
/// their rows twice would cost more than it saves.
const MIN_AIRCRAFT: usize = 5;

/// [`super::exact`] on `threads` workers: each explores its share of the root values of the
/// (single) cluster, all sharing the bound, so that one worker's solution prunes the others.
/// Falls back to one worker when the conflict splits into several clusters, or has fewer
/// than five aircraft. `on_improve` may be called from any worker, one call at a time.
///
/// # Panics
/// When a worker panics, with that worker's payload.
pub fn exact_parallel(
    sep: &Separation<'_>,
    ub: Option<i64>,
    budget: &Budget,
    threads: usize,
    on_improve: &(dyn Fn(&Solution) + Sync),
) -> Outcome {
    split_root(sep, ub, budget, threads, MIN_AIRCRAFT, on_improve)
}

/// [`exact_parallel`] with the smallest conflict that takes the parallel path as a
/// parameter (tests take it on small instances).
pub(crate) fn split_root(
    sep: &Separation<'_>,
    ub: Option<i64>,
    budget: &Budget,
    threads: usize,
    min_aircraft: usize,
    on_improve: &(dyn Fn(&Solution) + Sync),
) -> Outcome {
    if !splits(sep, threads, min_aircraft) {
        return exact(sep, ub, &mut budget.meter(), &mut |s| on_improve(s));
    }
    let start = match Start::new(sep, ub, &mut budget.meter(), &mut |s| on_improve(s)) {
        Ok(start) => start,
        Err(r) => return Outcome::stopped(r),
    };
    let crew = Crew {
        sep,
        bound: &start.bound,
        budget,
        threads,
        root_ub: start.bound.get(),
        report: Mutex::new(()),
        halt: AtomicBool::new(false),
        on_improve,
    };
    let out = crew.run();
    start.finish(out)
}

/// True when [`split_root`] splits the root between workers: more than one thread, at least
/// `min_aircraft` aircraft, all in one cluster, none without trajectories.
pub(crate) fn splits(sep: &Separation<'_>, threads: usize, min_aircraft: usize) -> bool {
    let n = sep.aircraft();
    threads > 1
        && n >= min_aircraft.max(1)
        && (0..n).all(|i| !sep.set(i).is_empty())
        && components(sep).len() == 1
}

/// What the workers share.
struct Crew<'c, 'a> {
    sep: &'c Separation<'a>,
    bound: &'c SharedBound,
    budget: &'c Budget,
    threads: usize,
    /// The bound every worker cuts its root with: see [`Share::root_ub`].
    root_ub: i64,
    /// Serialises the reports, so that `on_improve` sees one call at a time, each cheaper.
    report: Mutex<()>,
    /// Raised when a worker panics, so that the others stop.
    halt: AtomicBool,
    on_improve: &'c (dyn Fn(&Solution) + Sync),
}

impl Crew<'_, '_> {
    /// Runs the workers to the end; resumes the first worker panic, if any.
    fn run(&self) -> Outcome {
        let joined: Vec<std::thread::Result<(ComponentResult, SearchStats)>> =
            std::thread::scope(|scope| {
                let handles: Vec<_> = (0..self.threads)
                    .map(|t| scope.spawn(move || self.work(t)))
                    .collect();
                handles.into_iter().map(|h| h.join()).collect()
            });
        let mut parts = Vec::with_capacity(joined.len());
        for part in joined {
            match part {
                Ok(part) => parts.push(part),
                Err(payload) => std::panic::resume_unwind(payload),
            }
        }
        merge(parts)
    }

    /// Worker `t`'s share of the search.
    fn work(&self, t: usize) -> (ComponentResult, SearchStats) {
        let _raise = RaiseOnPanic(&self.halt);
        let mut meter = self.budget.meter();
        let vars = (0..self.sep.aircraft()).collect();
        let share = Share {
            index: t,
            count: self.threads,
            root_ub: self.root_ub,
        };
        let mut search = Component::new(self.sep, vars).with_share(share);
        let limit = Limit {
            shared: self.bound,
            others: 0,
            halt: Some(&self.halt),
        };
        let result = search.run(&limit, &mut meter, &mut |choice, cost| {
            self.report(choice, cost)
        });
        (result, search.stats())
    }

    /// Passes a worker's solution on when it is still the cheapest.
    fn report(&self, choice: &[usize], cost: i64) {
        // Poisoned only when another worker panicked in `on_improve`: that panic is the
        // answer, and the search is stopping.
        if let Ok(_one_at_a_time) = self.report.lock() {
            if self.bound.offer(cost) {
                (self.on_improve)(&Solution {
                    choice: choice.to_vec(),
                    cost_g: cost,
                });
            }
        }
    }
}

/// Raises its flag when dropped by a panicking thread.
struct RaiseOnPanic<'f>(&'f AtomicBool);

impl Drop for RaiseOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Relaxed);
        }
    }
}

/// The workers' answers as one outcome: the cheapest solution, the first stop reason, the
/// counters summed (the workers held their memory at the same time).
fn merge(parts: Vec<(ComponentResult, SearchStats)>) -> Outcome {
    let mut stats = SearchStats::default();
    let mut best: Option<Solution> = None;
    let mut stopped = None;
    for (result, s) in parts {
        stats.nodes += s.nodes;
        stats.compat_checks += s.compat_checks;
        stats.peak_bytes += s.peak_bytes;
        let found = match result {
            Ok(found) => found,
            Err((reason, found)) => {
                stopped.get_or_insert(reason);
                found
            }
        };
        if let Some((choice, cost_g)) = found {
            if best.as_ref().is_none_or(|b| cost_g < b.cost_g) {
                best = Some(Solution { choice, cost_g });
            }
        }
    }
    Outcome {
        best,
        stopped,
        stats,
    }
}
