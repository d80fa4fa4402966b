//! The anytime method (paper, Section 5): iterate the search over a ladder of growing
//! discretisations, each bounded by the best cost found so far, on a pool of worker threads,
//! pushing every improvement to a [`Sink`] as soon as it is found, until the ladder is done or
//! the budget says stop.
//!
//! - If the direct flights are already separated, that is the only advisory (no orders).
//! - Each rung: generate the trajectory sets, run the greedy (a bound in milliseconds), then
//!   the exact search below the shared bound. Finer rungs are not supersets of coarser ones
//!   (paper, remark on Table 1), so every rung is searched; the shared bound only ever falls,
//!   so the best so far never gets worse.
//! - Workers take rungs in ladder order. With a step budget instead of a clock, one worker
//!   runs them in order, so the result is deterministic.
//!
//! This module may use threads (`std::thread::scope`) but no I/O and no async runtime.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::advisory::Advisory;
use crate::best_effort::{best_effort, BestEffort};
use crate::instance::Instance;
use crate::model::Conflict;
use crate::search::exact::{exact_shared, SharedBound};
use crate::search::greedy::greedy_best;
use crate::search::{Budget, SearchStats, Solution, Solver, StopReason};
use crate::trajectory::Discretisation;

/// What produced an advisory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Producer {
    /// The direct flights are already separated: no search, no orders.
    Direct,
    Solver(Solver),
    /// No separated set exists: the best effort of [`crate::best_effort`].
    BestEffort,
}

impl Producer {
    /// The name in results and on the wire: `direct`, or the solver's name.
    pub fn name(self) -> &'static str {
        match self {
            Producer::Direct => "direct",
            Producer::Solver(s) => s.name(),
            Producer::BestEffort => "best_effort",
        }
    }
}

/// A better solution, as pushed to the sink. It carries no sequence number and no time: the
/// sink sees improvements one at a time, in order, and stamps them itself (the core reads no
/// clock but through the budget).
#[derive(Debug, Clone, PartialEq)]
pub struct Improvement {
    pub producer: Producer,
    pub discretisation: Discretisation,
    /// True when the search proved it optimal within its discretisation.
    pub proven_optimal: bool,
    pub cost_g: i64,
    pub advisory: Advisory,
}

/// What happened to a rung.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Started,
    Finished,
    Abandoned(StopReason),
}

/// A rung's progress report.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    pub discretisation: Discretisation,
    pub phase: Phase,
    /// Legal trajectories per aircraft (empty on `Started`, and when generation was given up).
    pub trajectories: Vec<usize>,
    pub stats: SearchStats,
    /// True when this rung lowered the best cost.
    pub improved: bool,
}

impl Progress {
    fn started(discretisation: Discretisation) -> Self {
        Self {
            discretisation,
            phase: Phase::Started,
            trajectories: Vec::new(),
            stats: SearchStats::default(),
            improved: false,
        }
    }
}

/// Receives results while the driver runs; called from worker threads, one call at a time.
pub trait Sink: Sync {
    fn improvement(&self, improvement: &Improvement);
    fn progress(&self, _progress: &Progress) {}
}

/// Why the driver returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriverStop {
    Deadline,
    /// The ladder's top rung is done.
    Exhausted,
    Cancelled,
    /// The ladder is done and no rung had a solution.
    NoSolution,
    /// The step budget ran out.
    Steps,
}

impl DriverStop {
    /// The driver's end when the budget stopped it. A rung over its memory budget is
    /// abandoned, not the solve, so `Memory` only ends the driver when nothing else can run:
    /// then the ladder is as done as it will get.
    fn of(reason: StopReason) -> Self {
        match reason {
            StopReason::Deadline => DriverStop::Deadline,
            StopReason::Cancelled => DriverStop::Cancelled,
            StopReason::Steps => DriverStop::Steps,
            StopReason::Memory => DriverStop::Exhausted,
        }
    }
}

/// Settings of one anytime solve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AnytimeConfig {
    pub ladder: Vec<Discretisation>,
    pub workers: usize,
}

/// Rungs of growing size: the first answers in milliseconds, the last are the paper's
/// largest settings (Table 1, Table 2).
pub fn default_ladder() -> Vec<Discretisation> {
    [
        (2, 1, 1),
        (2, 2, 1),
        (3, 2, 1),
        (2, 2, 2),
        (4, 2, 1),
        (3, 2, 2),
        (2, 2, 3),
        (4, 2, 2),
        (5, 2, 2),
        (6, 2, 2),
        (4, 3, 2),
        (7, 2, 2),
        (8, 2, 2),
        (6, 2, 3),
        (4, 3, 3),
        (7, 2, 3),
    ]
    .into_iter()
    .map(|(p, m, g)| Discretisation::new(p, m, g))
    .collect()
}

impl Default for AnytimeConfig {
    fn default() -> Self {
        Self {
            ladder: default_ladder(),
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// The driver's result.
#[derive(Debug, Clone, PartialEq)]
pub struct AnytimeResult {
    pub stop: DriverStop,
    pub best: Option<Improvement>,
    /// Improvements pushed to the sink.
    pub improvements: u64,
}

/// What the workers of one solve share: the bound every search prunes with, and the best
/// improvement, under the one lock that orders what reaches the sink.
struct Driver<'a> {
    conflict: &'a Conflict,
    sink: &'a dyn Sink,
    bound: SharedBound,
    best: Mutex<Best>,
}

/// The best improvement so far.
#[derive(Default)]
struct Best {
    pushed: u64,
    improvement: Option<Improvement>,
    /// The rung that produced it, to mark it optimal when that rung completes.
    rung: Option<usize>,
    /// Set while the best is a best effort: the minimum its relaxed pairs keep, NM. Any
    /// separated solution beats it, whatever its cost.
    effort_kept_nm: Option<f64>,
}

impl Best {
    /// The cost a separated solution must beat.
    fn separated_cost(&self) -> i64 {
        match (&self.improvement, self.effort_kept_nm) {
            (Some(b), None) => b.cost_g,
            _ => i64::MAX,
        }
    }
}

/// A solution offered to the driver, with where it comes from.
struct Offer<'i> {
    instance: &'i Instance<'i>,
    rung: usize,
    producer: Producer,
    proven_optimal: bool,
}

impl Driver<'_> {
    /// Pushes `sol` if it is strictly cheaper than the best, or the best itself now proven
    /// optimal by its own rung; true when it pushed.
    fn offer(&self, sol: &Solution, from: Offer<'_>) -> bool {
        let Ok(mut best) = self.best.lock() else {
            return false;
        };
        let current = best.separated_cost();
        let confirms = from.proven_optimal && sol.cost_g == current && best.rung == Some(from.rung);
        if sol.cost_g >= current && !confirms {
            return false;
        }
        if confirms && best.improvement.as_ref().is_some_and(|b| b.proven_optimal) {
            return false;
        }
        self.bound.offer(sol.cost_g);
        let imp = Improvement {
            producer: from.producer,
            discretisation: from.instance.discretisation(),
            proven_optimal: from.proven_optimal,
            cost_g: sol.cost_g,
            advisory: from.instance.advisory(&sol.choice),
        };
        self.sink.improvement(&imp);
        best.pushed += 1;
        best.improvement = Some(imp);
        best.rung = Some(from.rung);
        best.effort_kept_nm = None;
        true
    }

    /// Pushes a best effort if there is no separated solution yet and it keeps a larger
    /// minimum than the last best effort, or the same one for less fuel.
    fn offer_effort(&self, effort: &BestEffort, instance: &Instance<'_>, rung: usize) -> bool {
        let Ok(mut best) = self.best.lock() else {
            return false;
        };
        let better = match (&best.improvement, best.effort_kept_nm) {
            (None, _) => true,
            (Some(_), None) => false,
            (Some(b), Some(kept)) => {
                effort.kept_nm > kept + 1e-9
                    || (effort.kept_nm >= kept - 1e-9 && effort.solution.cost_g < b.cost_g)
            }
        };
        if !better {
            return false;
        }
        let imp = Improvement {
            producer: Producer::BestEffort,
            discretisation: instance.discretisation(),
            proven_optimal: false,
            cost_g: effort.solution.cost_g,
            advisory: instance.advisory(&effort.solution.choice),
        };
        self.sink.improvement(&imp);
        best.pushed += 1;
        best.improvement = Some(imp);
        best.rung = Some(rung);
        best.effort_kept_nm = Some(effort.kept_nm);
        true
    }

    /// True while no separated solution has been found.
    fn lacks_separated(&self) -> bool {
        self.best
            .lock()
            .is_ok_and(|b| b.improvement.is_none() || b.effort_kept_nm.is_some())
    }

    fn progress(&self, p: Progress) {
        if let Ok(_guard) = self.best.lock() {
            self.sink.progress(&p);
        }
    }

    fn finish(self, stop: DriverStop) -> AnytimeResult {
        let best = self.best.into_inner().unwrap_or_default();
        let stop = if stop == DriverStop::Exhausted && best.improvement.is_none() {
            DriverStop::NoSolution
        } else {
            stop
        };
        AnytimeResult {
            stop,
            improvements: best.pushed,
            best: best.improvement,
        }
    }
}

/// Runs the anytime method until the ladder is done or the budget stops it.
pub fn solve_anytime(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    budget: &Budget,
    sink: &dyn Sink,
) -> AnytimeResult {
    let driver = Driver {
        conflict,
        sink,
        bound: SharedBound::new(None),
        best: Mutex::new(Best::default()),
    };
    match direct_flights(&driver, budget) {
        Ok(true) => return driver.finish(DriverStop::Exhausted),
        Ok(false) => {}
        Err(r) => return driver.finish(DriverStop::of(r)),
    }
    let next = AtomicUsize::new(0);
    let workers = if budget.has_step_limit() {
        1
    } else {
        cfg.workers.max(1)
    };
    let stopped: Mutex<Option<StopReason>> = Mutex::new(None);
    let sweep = workers >= 2 && conflict.aircraft.len() >= GREEDY_SWEEP_MIN_AIRCRAFT;
    std::thread::scope(|scope| {
        for w in 0..workers {
            let (driver, stopped, next) = (&driver, &stopped, &next);
            scope.spawn(move || {
                let run = || -> Result<(), StopReason> {
                    if sweep && w == 1 {
                        greedy_sweep(driver, budget, &cfg.ladder)?;
                    }
                    loop {
                        budget.check()?;
                        let rung = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&disc) = cfg.ladder.get(rung) else {
                            return Ok(());
                        };
                        run_rung(driver, budget, rung, disc)?;
                    }
                };
                if let Err(r) = run() {
                    if let Ok(mut s) = stopped.lock() {
                        s.get_or_insert(r);
                    }
                }
            });
        }
    });
    let stop = match stopped.lock().ok().and_then(|s| *s) {
        Some(r) => DriverStop::of(r),
        None => DriverStop::Exhausted,
    };
    driver.finish(stop)
}

/// If the direct flights are already separated, that is the only advisory (no orders); true
/// when it was.
fn direct_flights(driver: &Driver<'_>, budget: &Budget) -> Result<bool, StopReason> {
    let instance = Instance::generate(driver.conflict, Discretisation::new(1, 0, 1), budget)?;
    if !instance.sets().iter().all(|s| s.direct_index == Some(0)) {
        return Ok(false);
    }
    let sep = instance.separation();
    let sol = Solution::from_choice(&sep, vec![0; sep.aircraft()]);
    if !sol.is_feasible(&sep) {
        return Ok(false);
    }
    let from = Offer {
        instance: &instance,
        rung: usize::MAX,
        producer: Producer::Direct,
        proven_optimal: true,
    };
    driver.offer(&sol, from);
    Ok(true)
}

/// From this many aircraft on, one worker first runs the greedy over the whole ladder, largest
/// rung first: the exact search can then take seconds per rung, and the paper (Section 4.3)
/// finds that a greedy on a large rung beats an exact answer on a small one.
pub const GREEDY_SWEEP_MIN_AIRCRAFT: usize = 6;

/// Greedy on every rung, largest first; each improvement goes to the sink. A rung over the
/// memory budget is skipped (the rung worker reports it when it reaches it).
fn greedy_sweep(
    driver: &Driver<'_>,
    budget: &Budget,
    ladder: &[Discretisation],
) -> Result<(), StopReason> {
    for (rung, &disc) in ladder.iter().enumerate().rev() {
        let instance = match Instance::generate(driver.conflict, disc, budget) {
            Ok(instance) => instance,
            Err(StopReason::Memory) => continue,
            Err(r) => return Err(r),
        };
        let sep = instance.separation();
        if let Some(sol) = greedy_best(&sep, &mut budget.meter())? {
            let from = Offer {
                instance: &instance,
                rung,
                producer: Producer::Solver(Solver::Greedy),
                proven_optimal: false,
            };
            driver.offer(&sol, from);
        }
    }
    Ok(())
}

/// One rung: generate, greedy, then the exact search below the shared bound. `Err` only for
/// reasons that stop the whole solve; a rung over its memory budget is abandoned and reported.
fn run_rung(
    driver: &Driver<'_>,
    budget: &Budget,
    rung: usize,
    disc: Discretisation,
) -> Result<(), StopReason> {
    driver.progress(Progress::started(disc));
    let abandon = |reason, trajectories, stats| {
        driver.progress(Progress {
            discretisation: disc,
            phase: Phase::Abandoned(reason),
            trajectories,
            stats,
            improved: false,
        });
    };
    let instance = match Instance::generate(driver.conflict, disc, budget) {
        Ok(instance) => instance,
        Err(StopReason::Memory) => {
            abandon(StopReason::Memory, Vec::new(), SearchStats::default());
            return Ok(());
        }
        Err(r) => return Err(r),
    };
    let counts = instance.trajectory_counts();
    let sep = instance.separation();
    let offer = |sol: &Solution, producer, proven_optimal| {
        let from = Offer {
            instance: &instance,
            rung,
            producer,
            proven_optimal,
        };
        driver.offer(sol, from)
    };
    let exact = Producer::Solver(Solver::Exact);
    let mut improved = false;
    let mut meter = budget.meter();
    match greedy_best(&sep, &mut meter) {
        Ok(Some(sol)) => improved |= offer(&sol, Producer::Solver(Solver::Greedy), false),
        Ok(None) => {}
        Err(r) => {
            abandon(r, counts, SearchStats::default());
            return Err(r);
        }
    }
    let outcome = exact_shared(&sep, &driver.bound, &mut meter, &mut |sol| {
        improved |= offer(sol, exact, false);
    });
    match outcome.stopped {
        None => {
            if let Some(sol) = &outcome.best {
                offer(sol, exact, true);
            } else if driver.lacks_separated() {
                // Proven: no separated set in this rung. Say the least bad one instead.
                match best_effort(&instance, budget) {
                    Ok(Some(effort)) => improved |= driver.offer_effort(&effort, &instance, rung),
                    Ok(None) => {}
                    Err(StopReason::Memory) => {}
                    Err(r) => {
                        abandon(r, counts, outcome.stats);
                        return Err(r);
                    }
                }
            }
            driver.progress(Progress {
                discretisation: disc,
                phase: Phase::Finished,
                trajectories: counts,
                stats: outcome.stats,
                improved,
            });
            Ok(())
        }
        Some(StopReason::Memory) => {
            abandon(StopReason::Memory, counts, outcome.stats);
            Ok(())
        }
        Some(r) => {
            abandon(r, counts, outcome.stats);
            Err(r)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Limits;
    use crate::scenario::{self, Noise};
    use std::time::{Duration, Instant};

    #[derive(Default)]
    struct Collect(Mutex<Vec<Improvement>>, Mutex<Vec<Progress>>);

    impl Sink for Collect {
        fn improvement(&self, i: &Improvement) {
            self.0.lock().expect("lock").push(i.clone());
        }
        fn progress(&self, p: &Progress) {
            self.1.lock().expect("lock").push(p.clone());
        }
    }

    fn small_ladder() -> AnytimeConfig {
        AnytimeConfig {
            ladder: default_ladder().into_iter().take(5).collect(),
            workers: 2,
        }
    }

    #[test]
    fn costs_never_rise_and_every_advisory_is_separated() {
        let c = Conflict::new(
            &scenario::roundabout(4, 3, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let sink = Collect::default();
        let r = solve_anytime(&c, &small_ladder(), &Budget::unlimited(), &sink);
        assert_eq!(r.stop, DriverStop::Exhausted);
        let imps = sink.0.lock().expect("lock");
        assert!(!imps.is_empty());
        for w in imps.windows(2) {
            assert!(w[1].cost_g <= w[0].cost_g);
        }
        for imp in imps.iter() {
            let min = imp.advisory.min_separation_nm.expect("pairs");
            assert!(min >= 5.0, "{min}");
        }
        assert_eq!(
            r.best.as_ref().map(|b| b.cost_g),
            imps.last().map(|b| b.cost_g)
        );
        assert_eq!(r.improvements, imps.len() as u64);
        let progress = sink.1.lock().expect("lock");
        assert_eq!(
            progress
                .iter()
                .filter(|p| p.phase == Phase::Finished)
                .count(),
            5
        );
    }

    #[test]
    fn conflict_free_gives_one_advisory_without_orders() {
        let mut spec = scenario::crossing_flows(2, 1, Noise::NONE);
        spec.aircraft[1].altitude_ft = 37_000.0;
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let sink = Collect::default();
        let r = solve_anytime(&c, &small_ladder(), &Budget::unlimited(), &sink);
        assert_eq!(r.stop, DriverStop::Exhausted);
        let imps = sink.0.lock().expect("lock");
        assert_eq!(imps.len(), 1);
        assert_eq!(imps[0].producer, Producer::Direct);
        assert_eq!(r.improvements, 1);
        assert!(imps[0]
            .advisory
            .aircraft
            .iter()
            .all(|a| a.orders.is_empty()));
    }

    #[test]
    fn step_budget_is_deterministic() {
        let c = Conflict::new(
            &scenario::roundabout(5, 9, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let run = || {
            let sink = Collect::default();
            let b = Budget::unlimited().with_step_limit(300_000);
            let r = solve_anytime(&c, &AnytimeConfig::default(), &b, &sink);
            let costs: Vec<i64> = sink
                .0
                .lock()
                .expect("lock")
                .iter()
                .map(|i| i.cost_g)
                .collect();
            (r.stop, costs)
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        assert!(!a.1.is_empty());
    }

    #[test]
    fn cancel_stops_promptly() {
        let c = Conflict::new(
            &scenario::roundabout(8, 2, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let budget = Budget::unlimited();
        let flag = budget.cancel_flag();
        let sink = Collect::default();
        let t0 = Instant::now();
        let r = std::thread::scope(|s| {
            s.spawn(|| {
                std::thread::sleep(Duration::from_millis(200));
                flag.store(true, Ordering::Relaxed);
            });
            solve_anytime(&c, &AnytimeConfig::default(), &budget, &sink)
        });
        assert_eq!(r.stop, DriverStop::Cancelled);
        // Bounded, not timed: far below the ladder's full run.
        assert!(t0.elapsed() < Duration::from_secs(5));
    }

    /// The greedy sweep (from 6 aircraft, on a second worker) builds its rungs under the same
    /// memory budget as the rung workers: a rung too big for it gives no advisory.
    #[test]
    fn the_greedy_sweep_respects_the_memory_budget() {
        let c = Conflict::new(
            &scenario::roundabout(8, 5, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let (small, big) = (Discretisation::new(2, 1, 1), Discretisation::new(7, 2, 3));
        let bytes = |d| {
            Instance::generate(&c, d, &Budget::unlimited())
                .expect("generates")
                .heap_bytes()
        };
        let (small_bytes, big_bytes) = (bytes(small), bytes(big));
        assert!(4 * small_bytes < big_bytes, "{small_bytes} {big_bytes}");
        let cfg = AnytimeConfig {
            ladder: vec![small, big],
            workers: 2,
        };
        let budget = Budget::unlimited().with_memory_limit(2 * small_bytes);
        let sink = Collect::default();
        solve_anytime(&c, &cfg, &budget, &sink);
        let imps = sink.0.lock().expect("lock");
        assert!(
            imps.iter().all(|i| i.discretisation == small),
            "{:?}",
            imps.iter().map(|i| i.discretisation).collect::<Vec<_>>()
        );
        let progress = sink.1.lock().expect("lock");
        assert!(progress
            .iter()
            .any(|p| p.discretisation == big && p.phase == Phase::Abandoned(StopReason::Memory)));
    }
}
