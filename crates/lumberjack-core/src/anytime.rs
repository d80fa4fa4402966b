//! The anytime method (paper, Section 5): iterate the search over a ladder of growing
//! discretisations, each bounded by the best cost found so far, on a pool of worker threads,
//! pushing every improvement to a [`Sink`] as soon as it is found, until the ladder is done or
//! the budget says stop.
//!
//! - If the direct flights are already separated, that is the only advisory (no orders).
//! - Each rung: generate the trajectory sets, run the greedy (a bound in milliseconds), then
//!   the exact search below the shared bound (or, when asked, the paper's SBF:
//!   [`RungSolver`]). Finer rungs are not supersets of coarser ones (paper, remark on
//!   Table 1), so every rung is searched; the shared bound only ever falls, so the best so
//!   far never gets worse.
//! - Workers take rungs in ladder order. With a step budget instead of a clock, one worker
//!   runs them in order, so the result is deterministic.
//! - From [`LNS_MIN_AIRCRAFT`] aircraft, where the exact search cannot close the large rungs
//!   in seconds, one worker first runs the greedy on the largest rung that fits in memory and
//!   then the large-neighbourhood search ([`crate::search::lns`]) from it, until the budget
//!   stops it or it proves that rung's optimum; its improvements go through the same offer
//!   as every other (labelled [`Producer::Lns`]).
//! - How good the answer is: each rung's exact search reports its root lower bound as soon
//!   as it is known (a `Bounded` progress, [`RungBound`]), a finished rung its optimum, and
//!   the search's rung its optimum when it proves it; the gap to the best so far is never
//!   negative (the bound is capped at the best).
//!
//! This module may use threads (`std::thread::scope`) but no I/O and no async runtime.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::advisory::Advisory;
use crate::alternatives::{self, Choice, Label, Movers, Plan};
use crate::best_effort::{best_effort, BestEffort, Effort, EVERYONE_SLICE};
use crate::instance::Instance;
use crate::model::Conflict;
use crate::search::budget::Meter;
use crate::search::exact::{exact_shared_bounded, SharedBound};
use crate::search::greedy::greedy_best;
use crate::search::lns::{lns, LnsConfig};
use crate::search::sbf_classic::sbf_classic;
use crate::search::{Budget, Outcome, SearchStats, Solution, Solver, StopReason};
use crate::separation::Separation;
use crate::trajectory::Discretisation;

/// What produced an advisory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Producer {
    /// The direct flights are already separated: no search, no orders.
    Direct,
    Solver(Solver),
    /// No separated set exists: the best effort of [`crate::best_effort`].
    BestEffort,
    /// The large-neighbourhood search ([`crate::search::lns`]).
    Lns,
    /// The plan the aircraft already had (a superseded solve's), still legal and separated.
    CarriedOver,
}

impl Producer {
    /// The name in results and on the wire: `direct`, `lns`, `best_effort`, or the solver's
    /// name.
    pub fn name(self) -> &'static str {
        match self {
            Producer::Direct => "direct",
            Producer::Solver(s) => s.name(),
            Producer::BestEffort => "best_effort",
            Producer::Lns => "lns",
            Producer::CarriedOver => "carried_over",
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
    /// A sector solved cluster by cluster ([`crate::sector`]): what each cluster stands at in
    /// this advisory, in order of urgency. Empty for a conflict solved as one instance.
    pub clusters: Vec<ClusterView>,
}

/// A better plan of one alternative's label ([`crate::alternatives`]), as pushed to the
/// sink: strictly better by the label's measure than the last one of its label, and pushed
/// after the improvement it stands beside. Like an [`Improvement`], no time and no number.
#[derive(Debug, Clone, PartialEq)]
pub struct Alternative {
    pub label: Label,
    /// What found it: the exact search of the label, or the search whose least-fuel plan
    /// stands for the label.
    pub producer: Producer,
    pub discretisation: Discretisation,
    pub cost_g: i64,
    /// Aircraft given at least one order.
    pub aircraft_moved: usize,
    /// Orders over every aircraft (manoeuvres and resumptions).
    pub orders: usize,
    /// The label's best within its discretisation (its search finished).
    pub proven_optimal: bool,
    pub advisory: Advisory,
}

/// How long the alternatives of one finished rung may search, all labels together: they
/// run on the worker that finished the rung, before it takes the next, so this is what they
/// may hold the least-fuel search back per rung (measured: `docs/alternatives.md`).
pub const ALTERNATIVES_SLICE: std::time::Duration = std::time::Duration::from_millis(200);

/// What a cluster of a sector stands at, as its advisories and progress name it.
#[derive(Debug, Clone, PartialEq)]
pub struct ClusterView {
    /// Its place in the order of urgency (0: the earliest loss of separation).
    pub id: usize,
    /// Its aircraft in conflict (sector indices, ascending).
    pub members: Vec<usize>,
    /// How many of them may manoeuvre.
    pub moving: usize,
    /// How many aircraft its instance holds on their nominal trajectories (locked members
    /// and neighbours).
    pub locked: usize,
    pub state: ClusterState,
    /// When its first loss of separation begins on the nominal trajectories, seconds.
    pub first_loss_s: f64,
}

/// Where a cluster stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClusterState {
    /// No plan yet: its aircraft fly their nominal trajectories in the advisory.
    Pending,
    /// Only a best effort (flagged, with its losses); in a partial advisory its aircraft fly
    /// their nominal trajectories.
    BestEffort,
    /// A separated plan: its orders are in the advisory.
    Resolved,
}

impl ClusterState {
    pub const ALL: [ClusterState; 3] = [
        ClusterState::Pending,
        ClusterState::BestEffort,
        ClusterState::Resolved,
    ];
}

/// What happened to a rung.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Started,
    /// The rung's lower bound is known (the exact search's root, or the optimum the
    /// large-neighbourhood search proved); its search goes on.
    Bounded,
    Finished,
    Abandoned(StopReason),
}

/// How good the best answer is against one rung: a lower bound of that rung's optimum, and
/// the best cost when it was reported. The bound is capped at the best (a lower value is
/// still a lower bound), so the gap is never negative.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RungBound {
    /// No solution of the rung costs less (grams, as `cost_g`).
    pub lower_bound_g: i64,
    /// Every aircraft's cheapest trajectory in the rung, summed: where the extra cost of the
    /// gap is counted from.
    pub floor_g: i64,
    /// The best cost so far, `None` before any solution.
    pub best_cost_g: Option<i64>,
}

impl RungBound {
    /// The bound `lower_bound_g` against `best_cost_g`, capped at it.
    pub fn new(lower_bound_g: i64, floor_g: i64, best_cost_g: Option<i64>) -> Self {
        Self {
            lower_bound_g: best_cost_g.map_or(lower_bound_g, |b| lower_bound_g.min(b)),
            floor_g,
            best_cost_g,
        }
    }

    /// The same bound against a newer best (the best only falls).
    pub fn with_best(self, best_cost_g: i64) -> Self {
        Self::new(self.lower_bound_g, self.floor_g, Some(best_cost_g))
    }

    /// The most the best could still fall within the rung, grams; never negative.
    pub fn gap_g(&self) -> Option<i64> {
        self.best_cost_g.map(|b| (b - self.lower_bound_g).max(0))
    }

    /// [`Self::gap_g`] as a fraction of the best's cost above the floor, in `[0, 1]`: 0 when
    /// the best is proven optimal within the rung, 1 when the bound says no more than the
    /// floor.
    pub fn gap(&self) -> Option<f64> {
        let (gap_g, best) = (self.gap_g()?, self.best_cost_g?);
        if gap_g == 0 {
            return Some(0.0);
        }
        // At least `gap_g`, so the fraction stays within [0, 1] whatever the floor.
        let base = (best - self.floor_g).max(gap_g);
        Some(gap_g as f64 / base as f64)
    }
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
    /// On `Bounded` and `Finished`: the rung's lower bound against the best so far.
    pub bound: Option<RungBound>,
    /// The cluster the rung belongs to, in a sector solved cluster by cluster.
    pub cluster: Option<ClusterView>,
}

impl Progress {
    fn started(discretisation: Discretisation) -> Self {
        Self {
            discretisation,
            phase: Phase::Started,
            trajectories: Vec::new(),
            stats: SearchStats::default(),
            improved: false,
            bound: None,
            cluster: None,
        }
    }

    /// A rung given up for `reason`, with what it had generated and searched.
    fn abandoned(
        discretisation: Discretisation,
        reason: StopReason,
        trajectories: Vec<usize>,
        stats: SearchStats,
    ) -> Self {
        Self {
            phase: Phase::Abandoned(reason),
            trajectories,
            stats,
            ..Self::started(discretisation)
        }
    }
}

/// Receives results while the driver runs; called from worker threads, one call at a time.
pub trait Sink: Sync {
    fn improvement(&self, improvement: &Improvement);
    fn progress(&self, _progress: &Progress) {}
    /// A better alternative of one label (only for solves that ask for them).
    fn alternative(&self, _alternative: &Alternative) {}
}

/// A [`Sink`] that keeps everything it is given, in order: for callers that read the reports
/// after the solve (tests, offline tools) rather than as they come.
#[derive(Debug, Default)]
pub struct Collect {
    improvements: Mutex<Vec<Improvement>>,
    progress: Mutex<Vec<Progress>>,
    alternatives: Mutex<Vec<Alternative>>,
}

impl Collect {
    /// The improvements so far, in the order they were pushed.
    pub fn improvements(&self) -> Vec<Improvement> {
        lock_or_recover(&self.improvements).clone()
    }

    /// The progress reports so far, in the order they were pushed.
    pub fn progress(&self) -> Vec<Progress> {
        lock_or_recover(&self.progress).clone()
    }

    /// The alternatives so far, in the order they were pushed.
    pub fn alternatives(&self) -> Vec<Alternative> {
        lock_or_recover(&self.alternatives).clone()
    }
}

impl Sink for Collect {
    fn improvement(&self, improvement: &Improvement) {
        lock_or_recover(&self.improvements).push(improvement.clone());
    }
    fn progress(&self, progress: &Progress) {
        lock_or_recover(&self.progress).push(progress.clone());
    }
    fn alternative(&self, alternative: &Alternative) {
        lock_or_recover(&self.alternatives).push(alternative.clone());
    }
}

/// A record stays readable after a worker panicked while pushing to it (the panic itself is
/// re-raised to the caller: see the panic invariant in ARCHITECTURE.md).
fn lock_or_recover<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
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
    /// The search each rung runs after its greedy, below the shared bound.
    pub rung_solver: RungSolver,
}

/// The search of a rung: the fastest exact search (the default), or the paper's SBF
/// (Algorithm 1), which makes the driver the paper's "anytime iterative SBF" (Section 5).
/// Both prove the rung's optimum below the bound; SBF reports it only when it finishes,
/// and no root bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RungSolver {
    #[default]
    Exact,
    SbfClassic,
}

impl RungSolver {
    /// The search it names.
    pub fn solver(self) -> Solver {
        match self {
            RungSolver::Exact => Solver::Exact,
            RungSolver::SbfClassic => Solver::SbfClassic,
        }
    }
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

/// When a worker runs the large-neighbourhood search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LnsPolicy {
    /// Never: the anytime method as before it (the benchmark's baseline).
    Off,
    /// From this many aircraft, on the second worker (so never with one worker, nor under a
    /// step budget).
    FromAircraft(usize),
}

/// From this many aircraft the second worker runs the large-neighbourhood search instead of
/// the greedy sweep: at 10 and 12 aircraft (10 s) and at 15, 20 and 30 (20 s) it ended
/// cheaper than the sweep (docs/benchmarks.md). Below 10 it has not been measured, so the
/// sweep stays there.
pub const LNS_MIN_AIRCRAFT: usize = 10;

impl Default for LnsPolicy {
    fn default() -> Self {
        LnsPolicy::FromAircraft(LNS_MIN_AIRCRAFT)
    }
}

impl Default for AnytimeConfig {
    fn default() -> Self {
        Self {
            ladder: default_ladder(),
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
            rung_solver: RungSolver::default(),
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
    /// How many best efforts with every pair relaxed gave way at the end of their slice:
    /// each next one gets twice as long, so that traffic no rung can separate still gets
    /// a best effort, while one the next rung resolves is not held up behind it.
    efforts_cut: AtomicUsize,
    /// The alternatives asked for (none: the least-fuel stream alone), and the movers.
    labels: Vec<Label>,
    movers: Movers,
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
    /// Per label, the rank of the last alternative pushed ([`Plan::rank`]).
    alternatives: Vec<(Label, (usize, usize, i64))>,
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

/// Where an alternative was found, and whether it is its label's best in that rung.
struct Found<'i> {
    instance: &'i Instance<'i>,
    producer: Producer,
    proven: bool,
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
            clusters: Vec::new(),
        };
        self.sink.improvement(&imp);
        best.pushed += 1;
        best.improvement = Some(imp);
        best.rung = Some(from.rung);
        best.effort_kept_nm = None;
        if from.producer != Producer::Direct {
            let sets = from.instance.sets();
            for &label in &self.labels {
                if alternatives::qualifies(&sets, label, &self.movers, &sol.choice) {
                    let plan = Plan::of(&sets, label, sol.clone());
                    // The rung's least fuel is its least fuel of one kind or movers too,
                    // not its fewest clearances.
                    let found = Found {
                        instance: from.instance,
                        producer: from.producer,
                        proven: from.proven_optimal && label != Label::FewestClearances,
                    };
                    self.push_alternative(&mut best, &plan, found);
                }
            }
        }
        true
    }

    /// Pushes `plan` if it beats the last alternative of its label; under the best's lock,
    /// so that alternatives reach the sink in order with the improvements.
    fn push_alternative(&self, best: &mut Best, plan: &Plan, found: Found<'_>) {
        let rank = plan.rank();
        let last = best.alternatives.iter_mut().find(|(l, _)| *l == plan.label);
        if last.as_ref().is_some_and(|(_, r)| *r <= rank) {
            return;
        }
        match last {
            Some(entry) => entry.1 = rank,
            None => best.alternatives.push((plan.label, rank)),
        }
        self.sink.alternative(&Alternative {
            label: plan.label,
            producer: found.producer,
            discretisation: found.instance.discretisation(),
            cost_g: plan.solution.cost_g,
            aircraft_moved: plan.aircraft_moved,
            orders: plan.orders,
            proven_optimal: found.proven,
            advisory: found.instance.advisory(&plan.solution.choice),
        });
    }

    /// The alternatives of a rung whose search finished, within [`ALTERNATIVES_SLICE`]:
    /// each label's search over the rung's own sets and oracle, its plan pushed when it
    /// beats the last of its label. Only beside a separated least-fuel plan (a rung with no
    /// separated set has no alternative either), and only on a rung that `improved` the
    /// least fuel or before any alternative was found: run after every finished rung they
    /// cost the least-fuel search up to 0.4 kg at 5 s on the Roundabout of 4 to 6
    /// (`bench choice`, docs/alternatives.md).
    fn rung_alternatives(
        &self,
        (instance, sep): (&Instance<'_>, &Separation<'_>),
        improved: bool,
        budget: &Budget,
    ) {
        if self.labels.is_empty() || self.lacks_separated() {
            return;
        }
        let none_yet = self.best.lock().is_ok_and(|b| b.alternatives.is_empty());
        if !improved && !none_yet {
            return;
        }
        let part = budget.sliced(ALTERNATIVES_SLICE);
        let mut meter = part.as_ref().unwrap_or(budget).meter();
        for &label in &self.labels {
            let searched = alternatives::search(sep, label, &self.movers, &mut meter);
            if let Some(plan) = &searched.plan {
                if let Ok(mut best) = self.best.lock() {
                    let found = Found {
                        instance,
                        producer: Producer::Solver(Solver::Exact),
                        proven: searched.stopped.is_none(),
                    };
                    self.push_alternative(&mut best, plan, found);
                }
            }
            if searched.stopped.is_some() {
                return;
            }
        }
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
            clusters: Vec::new(),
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

    /// Reports a lower bound of rung `disc`'s optimum against the best so far.
    fn bounded(&self, disc: Discretisation, lower_bound_g: i64, sep: &Separation<'_>) {
        let Ok(best) = self.best.lock() else {
            return;
        };
        let best_g = best.improvement.as_ref().map(|b| b.cost_g);
        self.sink.progress(&Progress {
            discretisation: disc,
            phase: Phase::Bounded,
            trajectories: (0..sep.aircraft()).map(|i| sep.set(i).len()).collect(),
            stats: SearchStats::default(),
            improved: false,
            bound: Some(RungBound::new(lower_bound_g, floor_g(sep), best_g)),
            cluster: None,
        });
    }

    /// The bound of a rung whose search finished: its optimum below the bound when it found
    /// one, else the bound itself (nothing cheaper in it); `None` when there was no bound.
    fn finished_bound(&self, found: Option<i64>, sep: &Separation<'_>) -> Option<RungBound> {
        let best_g = self
            .best
            .lock()
            .ok()
            .and_then(|b| b.improvement.as_ref().map(|i| i.cost_g));
        let lb = found.or_else(|| Some(self.bound.get()).filter(|&b| b < i64::MAX))?;
        Some(RungBound::new(lb, floor_g(sep), best_g))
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

/// Every aircraft's cheapest trajectory, summed.
fn floor_g(sep: &Separation<'_>) -> i64 {
    (0..sep.aircraft())
        .filter_map(|i| sep.set(i).cost_g.first())
        .sum()
}

/// Runs the anytime method until the ladder is done or the budget stops it, with the
/// large-neighbourhood search from [`LNS_MIN_AIRCRAFT`] aircraft.
pub fn solve_anytime(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    budget: &Budget,
    sink: &dyn Sink,
) -> AnytimeResult {
    solve_anytime_with(conflict, cfg, LnsPolicy::default(), budget, sink)
}

/// [`solve_anytime`] with the large-neighbourhood search as `policy` says.
pub fn solve_anytime_with(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    policy: LnsPolicy,
    budget: &Budget,
    sink: &dyn Sink,
) -> AnytimeResult {
    solve_anytime_choosing(conflict, cfg, policy, &Choice::none(), budget, sink)
}

/// [`solve_anytime_with`], pushing to the sink the alternatives `choice` asks for beside the
/// least-fuel stream ([`Sink::alternative`]).
pub fn solve_anytime_choosing(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    policy: LnsPolicy,
    choice: &Choice,
    budget: &Budget,
    sink: &dyn Sink,
) -> AnytimeResult {
    let driver = Driver {
        conflict,
        sink,
        bound: SharedBound::new(None),
        best: Mutex::new(Best::default()),
        efforts_cut: AtomicUsize::new(0),
        labels: choice.labels(),
        movers: choice.movers(conflict),
    };
    match direct_flights(&driver, budget) {
        Ok(true) => return driver.finish(DriverStop::Exhausted),
        Ok(false) => {}
        Err(r) => return driver.finish(DriverStop::of(r)),
    }
    if let Err(r) = carried_over(&driver, budget) {
        return driver.finish(DriverStop::of(r));
    }
    let next = AtomicUsize::new(0);
    let workers = if budget.has_step_limit() {
        1
    } else {
        cfg.workers.max(1)
    };
    let stopped: Mutex<Option<StopReason>> = Mutex::new(None);
    let n = conflict.aircraft.len();
    let sweep = workers >= 2 && n >= GREEDY_SWEEP_MIN_AIRCRAFT;
    let improve = workers >= 2 && matches!(policy, LnsPolicy::FromAircraft(m) if n >= m);
    std::thread::scope(|scope| {
        for w in 0..workers {
            let (driver, stopped, next) = (&driver, &stopped, &next);
            scope.spawn(move || {
                let _halt = CancelOnPanic(budget);
                let run = || -> Result<(), StopReason> {
                    if improve && w == 1 {
                        lns_worker(driver, budget, &cfg.ladder)?;
                    } else if sweep && w == 1 {
                        greedy_sweep(driver, budget, &cfg.ladder)?;
                    }
                    loop {
                        budget.check()?;
                        let rung = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&disc) = cfg.ladder.get(rung) else {
                            return Ok(());
                        };
                        run_rung(driver, budget, rung, disc, cfg.rung_solver)?;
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

/// Cancels the solve's budget when dropped by a panicking worker, so that its peers stop at
/// their next poll instead of searching on to the deadline behind a poisoned best (which
/// would take no more offers): the scope then re-raises the panic to the caller at once, and
/// the service ends the solve with `error`. The solve is over either way: nothing reads the
/// flag as a client's cancel.
struct CancelOnPanic<'b>(&'b Budget);

impl Drop for CancelOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.cancel();
        }
    }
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

/// The plan the aircraft already have, first, when it is still legal and separated: the
/// stream then never starts worse than carrying on with it.
fn carried_over(driver: &Driver<'_>, budget: &Budget) -> Result<(), StopReason> {
    let Some(instance) = Instance::carried_over(driver.conflict, budget)? else {
        return Ok(());
    };
    let sep = instance.separation();
    let sol = Solution::from_choice(&sep, vec![0; sep.aircraft()]);
    if sol.is_feasible(&sep) {
        let from = Offer {
            instance: &instance,
            rung: usize::MAX,
            producer: Producer::CarriedOver,
            proven_optimal: false,
        };
        driver.offer(&sol, from);
    }
    Ok(())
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

/// The large-neighbourhood search's worker: the greedy on the largest rung that fits in
/// memory and has a greedy solution, then the search from it until the
/// budget stops it or it proves that rung's optimum (then the worker joins the ladder).
///
/// Why the largest rung: on many aircraft the exact search does not close rungs past the
/// smallest within the deadline, and a good solution of a large rung beats the optimum of a
/// small one (paper, Section 4.3); the search needs one instance to improve, and the largest
/// holds the most trajectories to improve with.
fn lns_worker(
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
        let mut meter = budget.meter();
        let Some(start) = greedy_best(&sep, &mut meter)? else {
            continue;
        };
        let offer = |sol: &Solution, producer, proven_optimal| {
            let from = Offer {
                instance: &instance,
                rung,
                producer,
                proven_optimal,
            };
            driver.offer(sol, from)
        };
        offer(&start, Producer::Solver(Solver::Greedy), false);
        // No root bound here: on the 20-aircraft Roundabout's largest rung its pair scan
        // takes longer than the deadline (the rungs the exact search takes report theirs).
        let out = lns(&sep, start, &LnsConfig::default(), &mut meter, &mut |sol| {
            offer(sol, Producer::Lns, false);
        });
        if let Some(r) = out.stopped {
            return Err(r);
        }
        // Proven optimal in this rung: the best there, now known to be its optimum.
        offer(&out.best, Producer::Lns, true);
        driver.bounded(disc, out.best.cost_g, &sep);
        return Ok(());
    }
    Ok(())
}

impl Driver<'_> {
    /// A rung proved that no separated set exists in it: offer its best effort, the one
    /// with every pair relaxed within a slice that doubles each time one gives way. True
    /// when it was streamed; a best effort over its memory budget is skipped.
    fn offer_best_effort(
        &self,
        instance: &Instance<'_>,
        budget: &Budget,
        rung: usize,
    ) -> Result<bool, StopReason> {
        let cut = self.efforts_cut.load(Ordering::Relaxed).min(8);
        let slice = EVERYONE_SLICE * (1 << cut);
        match best_effort(instance, budget, slice) {
            Ok(Effort::Found(effort)) => Ok(self.offer_effort(&effort, instance, rung)),
            Ok(Effort::GaveWay) => {
                self.efforts_cut.fetch_add(1, Ordering::Relaxed);
                Ok(false)
            }
            Ok(Effort::None) | Err(StopReason::Memory) => Ok(false),
            Err(r) => Err(r),
        }
    }
}

/// One rung: generate, greedy, then the exact search below the shared bound. `Err` only for
/// reasons that stop the whole solve; a rung over its memory budget is abandoned and reported.
fn run_rung(
    driver: &Driver<'_>,
    budget: &Budget,
    rung: usize,
    disc: Discretisation,
    solver: RungSolver,
) -> Result<(), StopReason> {
    driver.progress(Progress::started(disc));
    let abandon = |reason, trajectories, stats| {
        driver.progress(Progress::abandoned(disc, reason, trajectories, stats));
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
    let searcher = Producer::Solver(solver.solver());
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
    let outcome = search_below_bound(driver, &sep, disc, solver, &mut meter, &mut |sol| {
        improved |= offer(sol, searcher, false);
    });
    match outcome.stopped {
        None => {
            if let Some(sol) = &outcome.best {
                offer(sol, searcher, true);
            } else if driver.lacks_separated() {
                // Proven: no separated set in this rung. Say the least bad one instead.
                match driver.offer_best_effort(&instance, budget, rung) {
                    Ok(offered) => improved |= offered,
                    Err(r) => {
                        abandon(r, counts, outcome.stats);
                        return Err(r);
                    }
                }
            }
            let bound = driver.finished_bound(outcome.best.as_ref().map(|s| s.cost_g), &sep);
            driver.progress(Progress {
                phase: Phase::Finished,
                trajectories: counts,
                stats: outcome.stats,
                improved,
                bound,
                ..Progress::started(disc)
            });
            driver.rung_alternatives((&instance, &sep), improved, budget);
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

/// The rung's own search, below the shared bound; each improvement to `on_improve`.
fn search_below_bound(
    driver: &Driver<'_>,
    sep: &Separation<'_>,
    disc: Discretisation,
    solver: RungSolver,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> Outcome {
    match solver {
        RungSolver::Exact => exact_shared_bounded(
            sep,
            &driver.bound,
            meter,
            &mut |lb| driver.bounded(disc, lb, sep),
            on_improve,
        ),
        // Below the bound as it stands when the rung starts: SBF takes a fixed one.
        RungSolver::SbfClassic => {
            let ub = Some(driver.bound.get()).filter(|&b| b < i64::MAX);
            sbf_classic(sep, ub, meter)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Limits;
    use crate::scenario::{self, Noise};
    use std::time::{Duration, Instant};

    fn small_ladder() -> AnytimeConfig {
        AnytimeConfig {
            ladder: default_ladder().into_iter().take(5).collect(),
            workers: 2,
            ..AnytimeConfig::default()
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
        let imps = sink.improvements();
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
        let progress = sink.progress();
        assert_eq!(
            progress
                .iter()
                .filter(|p| p.phase == Phase::Finished)
                .count(),
            5
        );
    }

    /// Improvements and alternatives in the one order the sink saw them.
    #[derive(Default)]
    struct Sequence(Mutex<Vec<Result<i64, Alternative>>>);

    impl Sink for Sequence {
        fn improvement(&self, i: &Improvement) {
            lock_or_recover(&self.0).push(Ok(i.cost_g));
        }
        fn alternative(&self, a: &Alternative) {
            lock_or_recover(&self.0).push(Err(a.clone()));
        }
    }

    /// The stream's rules for each label: an alternative comes after a least-fuel plan at
    /// most as costly, is separated, and beats the last one of its label by its measure; the
    /// fewest clearances move no more aircraft than the least-fuel plan; asked for nothing,
    /// the driver streams none.
    #[test]
    fn alternatives_follow_the_stream_rules_per_label() {
        let c = Conflict::new(
            &scenario::roundabout(3, 5, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        // Aircraft 2 kept on its direct flight: the other two can still make room for it.
        let choice = Choice::all(Vec::new(), vec![c.aircraft[2].callsign.clone()]);
        let sink = Sequence::default();
        let r = solve_anytime_choosing(
            &c,
            &small_ladder(),
            LnsPolicy::Off,
            &choice,
            &Budget::unlimited(),
            &sink,
        );
        let events = lock_or_recover(&sink.0).clone();
        let (mut least, mut ranks) = (None::<i64>, Vec::<(Label, (usize, usize, i64))>::new());
        for e in &events {
            match e {
                Ok(cost) => least = Some(*cost),
                Err(a) => {
                    let shown = least.expect("an alternative follows a least-fuel plan");
                    assert!(a.cost_g >= shown, "{a:?} is cheaper than {shown}");
                    assert!(a.advisory.separated, "{:?}", a.label);
                    assert!(a.advisory.min_separation_nm.is_none_or(|m| m >= 5.0));
                    let rank = match a.label {
                        Label::FewestClearances => (a.aircraft_moved, a.orders, a.cost_g),
                        _ => (0, 0, a.cost_g),
                    };
                    if let Some((_, last)) = ranks.iter_mut().find(|(l, _)| *l == a.label) {
                        assert!(rank < *last, "{:?}: {rank:?} after {last:?}", a.label);
                        *last = rank;
                    } else {
                        ranks.push((a.label, rank));
                    }
                }
            }
        }
        let alts: Vec<&Alternative> = events.iter().filter_map(|e| e.as_ref().err()).collect();
        let last_of = |l: Label| alts.iter().rev().find(|a| a.label == l).copied();
        let fewest = last_of(Label::FewestClearances).expect("a fewest-clearances plan");
        let best = r.best.expect("solved");
        let moved = best
            .advisory
            .aircraft
            .iter()
            .filter(|a| !a.orders.is_empty())
            .count();
        assert!(fewest.aircraft_moved <= moved);
        let preferred = last_of(Label::PreferredMovers).expect("two movers resolve it");
        assert!(
            preferred.advisory.aircraft[2].orders.is_empty(),
            "the avoided one moved"
        );

        let plain = Sequence::default();
        solve_anytime(&c, &small_ladder(), &Budget::unlimited(), &plain);
        assert!(lock_or_recover(&plain.0).iter().all(Result::is_ok));
    }

    #[test]
    fn conflict_free_gives_one_advisory_without_orders() {
        let mut spec = scenario::crossing_flows(2, 1, Noise::NONE);
        spec.aircraft[1].altitude_ft = 37_000.0;
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let sink = Collect::default();
        let r = solve_anytime(&c, &small_ladder(), &Budget::unlimited(), &sink);
        assert_eq!(r.stop, DriverStop::Exhausted);
        let imps = sink.improvements();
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
            let costs: Vec<i64> = sink.improvements().iter().map(|i| i.cost_g).collect();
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

    /// A sink that panics at the first improvement, as a broken sink would.
    struct PanicAtFirst;

    impl Sink for PanicAtFirst {
        fn improvement(&self, _: &Improvement) {
            panic!("sink fault");
        }
    }

    /// A panic in one worker (here inside the sink, holding the best's lock, which it
    /// poisons) stops the others: the budget is cancelled, and the panic reaches the caller
    /// long before the ladder of 12 aircraft, which takes its peers the whole 60 s deadline,
    /// would end.
    #[test]
    fn a_panicking_worker_stops_its_peers() {
        let c = Conflict::new(
            &scenario::roundabout(12, 2, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let budget = Budget::unlimited().with_timeout(Duration::from_secs(60));
        let cfg = AnytimeConfig {
            workers: 2,
            ..AnytimeConfig::default()
        };
        let t0 = Instant::now();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            solve_anytime(&c, &cfg, &budget, &PanicAtFirst)
        }));
        assert!(r.is_err(), "the worker's panic reaches the caller");
        assert!(
            budget.cancel_flag().load(Ordering::Relaxed),
            "the peers were told to stop"
        );
        // Bounded, not timed: a sixth of the deadline the peers would otherwise search to.
        assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
    }

    /// From [`LNS_MIN_AIRCRAFT`] aircraft the second worker improves the largest rung with the
    /// large-neighbourhood search: on a ladder of one small rung it proves that rung's
    /// optimum, so the solve ends; what it pushed never raised the cost and was separated,
    /// and the best is the exact search's optimum of the rung.
    #[test]
    fn the_lns_worker_improves_and_ends_on_a_small_ladder() {
        let c = Conflict::new(
            &scenario::roundabout(LNS_MIN_AIRCRAFT, 4, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let d = Discretisation::new(2, 1, 1);
        let cfg = AnytimeConfig {
            ladder: vec![d],
            workers: 2,
            ..AnytimeConfig::default()
        };
        let sink = Collect::default();
        let r = solve_anytime(&c, &cfg, &Budget::unlimited(), &sink);
        assert_eq!(r.stop, DriverStop::Exhausted);
        let imps = sink.improvements();
        for w in imps.windows(2) {
            assert!(w[1].cost_g < w[0].cost_g || (w[1].proven_optimal && !w[0].proven_optimal));
        }
        for imp in imps.iter() {
            assert!(imp.advisory.min_separation_nm.expect("pairs") >= 5.0);
        }
        let instance = Instance::generate(&c, d, &Budget::unlimited()).expect("generates");
        let sep = instance.separation();
        let b = Budget::unlimited();
        let optimum = crate::search::exact(&sep, None, &mut b.meter(), &mut |_| {});
        assert_eq!(r.best.map(|b| b.cost_g), optimum.best.map(|s| s.cost_g));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
        /// Whatever the bound, the floor and the best, the gap is never negative and its
        /// fraction stays within [0, 1].
        #[test]
        fn the_gap_is_never_negative(
            lb in -1_000_000i64..1_000_000,
            floor in -1_000_000i64..1_000_000,
            best in proptest::option::of(-1_000_000i64..1_000_000),
            newer in -1_000_000i64..1_000_000,
        ) {
            for b in [RungBound::new(lb, floor, best), RungBound::new(lb, floor, best).with_best(newer)] {
                if let Some(best) = b.best_cost_g {
                    proptest::prop_assert!(b.lower_bound_g <= best);
                    proptest::prop_assert!(b.gap_g().expect("a best") >= 0);
                    let gap = b.gap().expect("a best");
                    proptest::prop_assert!((0.0..=1.0).contains(&gap), "{gap}");
                } else {
                    proptest::prop_assert!(b.gap().is_none() && b.gap_g().is_none());
                }
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
        /// Over seeds: every bound the driver reports is a true lower bound of its rung's
        /// optimum (or at the best so far, which it is capped at), with a gap never negative.
        #[test]
        fn reported_bounds_are_lower_bounds_with_gaps_never_negative(
            seed in 0u64..10_000,
            n in 2usize..4,
        ) {
            let c = Conflict::new(&scenario::roundabout(n, seed, Noise::PAPER), &Limits::default())
                .expect("valid");
            let sink = Collect::default();
            let ladder: Vec<Discretisation> = default_ladder().into_iter().take(3).collect();
            let cfg = AnytimeConfig {
                ladder,
                workers: 1,
                ..AnytimeConfig::default()
            };
            solve_anytime(&c, &cfg, &Budget::unlimited().with_step_limit(2_000_000), &sink);
            let progress = sink.progress();
            proptest::prop_assert!(progress.iter().any(|p| p.bound.is_some()), "no bound");
            for p in progress.iter().filter(|p| p.bound.is_some()) {
                let b = p.bound.expect("filtered");
                let best = b.best_cost_g.expect("a best before any bound here");
                proptest::prop_assert!(b.lower_bound_g <= best);
                proptest::prop_assert!(b.gap_g().expect("a best") >= 0);
                proptest::prop_assert!(b.gap().expect("a best") >= 0.0);
                let instance = Instance::generate(&c, p.discretisation, &Budget::unlimited())
                    .expect("generates");
                let sep = instance.separation();
                let optimum = crate::search::tests::brute_force(&sep, None).map(|s| s.cost_g);
                if let Some(opt) = optimum {
                    proptest::prop_assert!(b.lower_bound_g <= opt, "{b:?} above the optimum {opt}");
                }
            }
        }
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
            ..AnytimeConfig::default()
        };
        let budget = Budget::unlimited().with_memory_limit(2 * small_bytes);
        let sink = Collect::default();
        solve_anytime(&c, &cfg, &budget, &sink);
        let imps = sink.improvements();
        assert!(
            imps.iter().all(|i| i.discretisation == small),
            "{:?}",
            imps.iter().map(|i| i.discretisation).collect::<Vec<_>>()
        );
        let progress = sink.progress();
        assert!(progress
            .iter()
            .any(|p| p.discretisation == big && p.phase == Phase::Abandoned(StopReason::Memory)));
    }
}
