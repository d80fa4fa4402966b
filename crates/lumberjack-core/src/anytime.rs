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
use std::time::{Duration, Instant};

use crate::advisory::{self, Advisory};
use crate::model::Conflict;
use crate::search::exact::{exact_shared, SharedBound};
use crate::search::greedy::greedy_best;
use crate::search::{Budget, SearchStats, Solution, StopReason};
use crate::separation::Separation;
use crate::trajectory::{generate, Discretisation, TrajectorySet};

/// The solver that produced an advisory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Producer {
    /// The direct flights: no conflict to solve.
    Direct,
    Greedy,
    Exact,
}

impl Producer {
    pub fn as_str(self) -> &'static str {
        match self {
            Producer::Direct => "direct",
            Producer::Greedy => "greedy",
            Producer::Exact => "exact",
        }
    }
}

/// A better solution, as pushed to the sink.
#[derive(Debug, Clone, PartialEq)]
pub struct Improvement {
    /// 1, 2, ... in the order pushed.
    pub seq: u64,
    pub elapsed: Duration,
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
    pub elapsed: Duration,
    /// Legal trajectories per aircraft (empty on `Started`).
    pub trajectories: Vec<usize>,
    pub stats: SearchStats,
    /// True when this rung lowered the best cost.
    pub improved: bool,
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
    pub fn as_str(self) -> &'static str {
        match self {
            DriverStop::Deadline => "deadline",
            DriverStop::Exhausted => "exhausted",
            DriverStop::Cancelled => "cancelled",
            DriverStop::NoSolution => "no_solution",
            DriverStop::Steps => "steps",
        }
    }
}

/// Settings of one anytime solve.
#[derive(Debug, Clone, PartialEq)]
pub struct AnytimeConfig {
    pub ladder: Vec<Discretisation>,
    pub workers: usize,
    /// Added to the requested separation inside the solver, so that an emitted advisory keeps
    /// a margin over the minimum when re-checked from its rounded breakpoints.
    pub margin_nm: f64,
}

/// Added to the separation inside the solver (about 6 ft).
pub const SOLVER_MARGIN_NM: f64 = 0.001;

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
            margin_nm: SOLVER_MARGIN_NM,
        }
    }
}

/// The driver's result.
#[derive(Debug, Clone, PartialEq)]
pub struct AnytimeResult {
    pub stop: DriverStop,
    pub best: Option<Improvement>,
    pub improvements: u64,
}

struct Shared<'a> {
    conflict: &'a Conflict,
    sink: &'a dyn Sink,
    started: Instant,
    bound: SharedBound,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    seq: u64,
    best: Option<Improvement>,
    /// The rung that produced the best, to mark it optimal when that rung completes.
    best_rung: Option<usize>,
}

impl Shared<'_> {
    fn offer(
        &self,
        sets: &[&TrajectorySet],
        sol: &Solution,
        producer: Producer,
        rung: usize,
        disc: Discretisation,
        proven_optimal: bool,
    ) -> bool {
        let Ok(mut st) = self.state.lock() else {
            return false;
        };
        let current = st.best.as_ref().map_or(i64::MAX, |b| b.cost_g);
        let confirms = proven_optimal && sol.cost_g == current && st.best_rung == Some(rung);
        if sol.cost_g >= current && !confirms {
            return false;
        }
        if confirms && st.best.as_ref().is_some_and(|b| b.proven_optimal) {
            return false;
        }
        self.bound.offer(sol.cost_g);
        st.seq += 1;
        let imp = Improvement {
            seq: st.seq,
            elapsed: self.started.elapsed(),
            producer,
            discretisation: disc,
            proven_optimal,
            cost_g: sol.cost_g,
            advisory: advisory::build(self.conflict, sets, &sol.choice),
        };
        self.sink.improvement(&imp);
        st.best = Some(imp);
        st.best_rung = Some(rung);
        true
    }

    fn progress(&self, p: Progress) {
        if let Ok(_guard) = self.state.lock() {
            self.sink.progress(&p);
        }
    }
}

fn stop_of(r: StopReason) -> DriverStop {
    match r {
        StopReason::Deadline => DriverStop::Deadline,
        StopReason::Cancelled => DriverStop::Cancelled,
        StopReason::Steps => DriverStop::Steps,
        // A rung over its memory is abandoned, not the solve; this is not reached.
        StopReason::Memory => DriverStop::Exhausted,
    }
}

/// Runs the anytime method until the ladder is done or the budget stops it.
pub fn solve_anytime(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    budget: &Budget,
    sink: &dyn Sink,
) -> AnytimeResult {
    let shared = Shared {
        conflict,
        sink,
        started: Instant::now(),
        bound: SharedBound::new(None),
        state: Mutex::new(State::default()),
    };
    let check_nm = conflict.separation.horizontal_nm + cfg.margin_nm;

    // Already separated? Then no orders at all.
    let direct_disc = Discretisation::new(1, 0, 1);
    let direct: Vec<TrajectorySet> = conflict
        .aircraft
        .iter()
        .map(|a| generate(a, &conflict.zones, &direct_disc, &|| false).set)
        .collect();
    if direct.iter().all(|s| s.direct_index == Some(0)) {
        let sep = Separation::new(conflict, direct.iter().collect(), check_nm);
        let choice = vec![0; direct.len()];
        let sol = Solution::from_choice(&sep, choice);
        if sol.is_feasible(&sep) {
            let sets: Vec<&TrajectorySet> = direct.iter().collect();
            shared.offer(&sets, &sol, Producer::Direct, usize::MAX, direct_disc, true);
            return finish(shared, DriverStop::Exhausted);
        }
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
            let (shared, stopped, next) = (&shared, &stopped, &next);
            scope.spawn(move || loop {
                if sweep && w == 1 {
                    if let Err(r) = greedy_sweep(shared, budget, &cfg.ladder, check_nm) {
                        record(stopped, r);
                        return;
                    }
                }
                if let Err(r) = budget.check() {
                    record(stopped, r);
                    return;
                }
                let rung = next.fetch_add(1, Ordering::Relaxed);
                let Some(&disc) = cfg.ladder.get(rung) else {
                    return;
                };
                if let Err(r) = run_rung(shared, budget, rung, disc, check_nm) {
                    record(stopped, r);
                    return;
                }
            });
        }
    });
    let stop = match stopped.lock().ok().and_then(|s| *s) {
        Some(r) => stop_of(r),
        None => DriverStop::Exhausted,
    };
    finish(shared, stop)
}

/// From this many aircraft on, one worker first runs the greedy over the whole ladder, largest
/// rung first: the exact search can then take seconds per rung, and the paper (Section 4.3)
/// finds that a greedy on a large rung beats an exact answer on a small one.
pub const GREEDY_SWEEP_MIN_AIRCRAFT: usize = 6;

/// Greedy on every rung, largest first; each improvement goes to the sink.
fn greedy_sweep(
    shared: &Shared<'_>,
    budget: &Budget,
    ladder: &[Discretisation],
    check_nm: f64,
) -> Result<(), StopReason> {
    let conflict = shared.conflict;
    let stop = || budget.check().is_err();
    for (rung, &disc) in ladder.iter().enumerate().rev() {
        budget.check()?;
        let sets: Vec<TrajectorySet> = conflict
            .aircraft
            .iter()
            .map(|a| generate(a, &conflict.zones, &disc, &stop).set)
            .collect();
        budget.check()?;
        let refs: Vec<&TrajectorySet> = sets.iter().collect();
        let sep = Separation::new(conflict, refs.clone(), check_nm);
        if let Some(sol) = greedy_best(&sep, &mut budget.meter())? {
            shared.offer(&refs, &sol, Producer::Greedy, rung, disc, false);
        }
    }
    Ok(())
}

fn record(stopped: &Mutex<Option<StopReason>>, r: StopReason) {
    if let Ok(mut s) = stopped.lock() {
        s.get_or_insert(r);
    }
}

fn finish(shared: Shared<'_>, stop: DriverStop) -> AnytimeResult {
    let st = shared.state.into_inner().unwrap_or_default();
    let stop = if stop == DriverStop::Exhausted && st.best.is_none() {
        DriverStop::NoSolution
    } else {
        stop
    };
    AnytimeResult {
        stop,
        improvements: st.seq,
        best: st.best,
    }
}

/// One rung; `Err` only for reasons that stop the whole solve.
fn run_rung(
    shared: &Shared<'_>,
    budget: &Budget,
    rung: usize,
    disc: Discretisation,
    check_nm: f64,
) -> Result<(), StopReason> {
    let conflict = shared.conflict;
    shared.progress(Progress {
        discretisation: disc,
        phase: Phase::Started,
        elapsed: shared.started.elapsed(),
        trajectories: Vec::new(),
        stats: SearchStats::default(),
        improved: false,
    });
    let stop = || budget.check().is_err();
    let mut sets = Vec::with_capacity(conflict.aircraft.len());
    let mut bytes = 0;
    for a in &conflict.aircraft {
        let g = generate(a, &conflict.zones, &disc, &stop);
        if g.interrupted {
            budget.check()?;
        }
        bytes += g.set.heap_bytes();
        sets.push(g.set);
    }
    let counts: Vec<usize> = sets.iter().map(TrajectorySet::len).collect();
    let abandon = |reason, stats| {
        shared.progress(Progress {
            discretisation: disc,
            phase: Phase::Abandoned(reason),
            elapsed: shared.started.elapsed(),
            trajectories: counts.clone(),
            stats,
            improved: false,
        });
    };
    if bytes > budget.memory_limit_bytes {
        abandon(StopReason::Memory, SearchStats::default());
        return Ok(());
    }
    let refs: Vec<&TrajectorySet> = sets.iter().collect();
    let sep = Separation::new(conflict, refs.clone(), check_nm);
    let mut improved = false;
    let mut meter = budget.meter();
    match greedy_best(&sep, &mut meter) {
        Ok(Some(sol)) => {
            improved |= shared.offer(&refs, &sol, Producer::Greedy, rung, disc, false);
        }
        Ok(None) => {}
        Err(r) => {
            abandon(r, SearchStats::default());
            return Err(r);
        }
    }
    let outcome = exact_shared(&sep, &shared.bound, &mut meter, &mut |sol| {
        improved |= shared.offer(&refs, sol, Producer::Exact, rung, disc, false);
    });
    match outcome.stopped {
        None => {
            if let Some(sol) = &outcome.best {
                shared.offer(&refs, sol, Producer::Exact, rung, disc, true);
            }
            shared.progress(Progress {
                discretisation: disc,
                phase: Phase::Finished,
                elapsed: shared.started.elapsed(),
                trajectories: counts,
                stats: outcome.stats,
                improved,
            });
            Ok(())
        }
        Some(StopReason::Memory) => {
            abandon(StopReason::Memory, outcome.stats);
            Ok(())
        }
        Some(r) => {
            abandon(r, outcome.stats);
            Err(r)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Limits;
    use crate::scenario::{self, Noise};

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
            margin_nm: SOLVER_MARGIN_NM,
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
            assert_eq!(w[1].seq, w[0].seq + 1);
        }
        for imp in imps.iter() {
            let min = imp.advisory.min_separation_nm.expect("pairs");
            assert!(min >= 5.0, "{min}");
        }
        assert_eq!(
            r.best.as_ref().map(|b| b.cost_g),
            imps.last().map(|b| b.cost_g)
        );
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
}
