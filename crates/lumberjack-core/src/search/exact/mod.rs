//! The default exact search: provably optimal within the same search space as
//! [`super::sbf_classic()`], and far faster on many aircraft.
//!
//! Depth-first branch and bound over cost-sorted bitset domains. This module holds what
//! spans the whole conflict; its children hold the search over one cluster:
//! - **Greedy incumbent.** [`exact`] and [`exact_parallel`] start from the greedy's cost (in
//!   its four aircraft orders), so that only strictly better solutions are searched for.
//! - **Independent clusters.** Aircraft that can never interact ([`Separation::interacts`])
//!   are split into connected components, solved one after the other, smallest first. Each
//!   searches below the global bound less what the others cost at least (their optimum once
//!   solved, their cheapest values until then), and below its own best so far; only the
//!   last, the largest, streams full solutions.
//! - **Shared bound.** The bound is re-read from a [`SharedBound`] at every node, so that
//!   workers on other discretisations (or other shares of the root) prune this one too.
//! - `component`: the tree over one cluster: dom/wdeg ordering (the aircraft with the fewest
//!   values left per unit of recent trouble), values cheapest first, forward checking.
//! - `domains`: the domains of every depth as bitsets, cut by the bound at every node.
//! - `rows`: lazily filled, memoised compatibility rows, the paper's laziness kept.
//! - `pairs`: the admissible bound: cost so far, every unassigned aircraft's cheapest value,
//!   and over disjoint pairs of neighbours what their cheapest compatible pair costs more.
//! - `parallel`: [`exact_parallel`], the root's values split between worker threads.
//! - **For the anytime driver and the large-neighbourhood search**: [`exact_shared_bounded`]
//!   reports the root's lower bound as soon as it is known, and [`exact_restricted`]
//!   searches some aircraft with the others held at one trajectory each.
//! - **For the controller's alternatives**: [`exact_within`], the same search with each
//!   aircraft limited to a subset of its trajectories (one manoeuvre type, named movers).
//!
//! Like all of `search`, this module may not do I/O; `parallel` spawns scoped threads only.

mod component;
mod domains;
mod pairs;
mod parallel;
mod rows;

use std::sync::atomic::{AtomicI64, Ordering};

use super::greedy::greedy_best;
use super::{Meter, Outcome, SearchStats, Solution, StopReason};
use crate::separation::Separation;
use component::{Component, ComponentResult, Limit};

pub use parallel::exact_parallel;

#[cfg(test)]
pub(crate) use parallel::{split_root, splits};

/// The best cost known across workers; searches look for strictly cheaper solutions.
#[derive(Debug)]
pub struct SharedBound(AtomicI64);

impl SharedBound {
    pub fn new(ub: Option<i64>) -> Self {
        Self(AtomicI64::new(ub.unwrap_or(i64::MAX)))
    }

    pub fn get(&self) -> i64 {
        self.0.load(Ordering::Relaxed)
    }

    /// Lowers the bound to `cost` if that is lower; true when it did.
    pub fn offer(&self, cost: i64) -> bool {
        self.0.fetch_min(cost, Ordering::Relaxed) > cost
    }
}

/// Exact search below `ub` (strictly), reporting each improvement to `on_improve` as found.
///
/// The greedy (in its four aircraft orders) runs first: its cost is the initial bound, and it is
/// the optimum when nothing cheaper exists.
pub fn exact(
    sep: &Separation<'_>,
    ub: Option<i64>,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> Outcome {
    let start = match Start::new(sep, ub, meter, on_improve) {
        Ok(start) => start,
        Err(r) => return Outcome::stopped(r),
    };
    let out = exact_shared(sep, &start.bound, meter, &mut |s| {
        start.bound.offer(s.cost_g);
        on_improve(s);
    });
    start.finish(out)
}

/// Where [`exact`] and [`exact_parallel`] start: the bound, lowered to the greedy's cost
/// when that beats it, and the greedy's solution then (already reported).
struct Start {
    bound: SharedBound,
    incumbent: Option<Solution>,
}

impl Start {
    fn new(
        sep: &Separation<'_>,
        ub: Option<i64>,
        meter: &mut Meter<'_>,
        on_improve: &mut dyn FnMut(&Solution),
    ) -> Result<Self, StopReason> {
        let bound = SharedBound::new(ub);
        let incumbent = match greedy_best(sep, meter)? {
            Some(sol) if sol.cost_g < bound.get() => {
                bound.offer(sol.cost_g);
                on_improve(&sol);
                Some(sol)
            }
            _ => None,
        };
        Ok(Self { bound, incumbent })
    }

    /// The search's outcome, with the greedy's solution when the search found nothing
    /// cheaper.
    fn finish(self, mut out: Outcome) -> Outcome {
        if out.best.is_none() {
            out.best = self.incumbent;
        }
        out
    }
}

/// Exact search below the shared bound. `on_improve` is called with each solution cheaper
/// than the bound when found; it is expected to lower the bound (the driver does, under its
/// own lock, so that improvements reach the sink in order).
pub fn exact_shared(
    sep: &Separation<'_>,
    bound: &SharedBound,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> Outcome {
    exact_shared_bounded(sep, bound, meter, &mut |_| {}, on_improve)
}

/// [`exact_shared`], calling `on_root_bound` once with a lower bound of every solution
/// cheaper than the shared bound (capped at that bound): the root bound of the last, largest
/// cluster plus what the others were found to cost. It is known before the tree of that
/// cluster is searched; a search that stops before it reports nothing.
pub fn exact_shared_bounded(
    sep: &Separation<'_>,
    bound: &SharedBound,
    meter: &mut Meter<'_>,
    on_root_bound: &mut dyn FnMut(i64),
    on_improve: &mut dyn FnMut(&Solution),
) -> Outcome {
    let mut stats = SearchStats::default();
    let n = sep.aircraft();
    if n == 0 || (0..n).any(|i| sep.set(i).is_empty()) {
        return Outcome {
            best: None,
            stopped: None,
            stats,
        };
    }
    let clusters = components(sep);
    let last = clusters.len() - 1;
    let mut solved = Solved::new(sep);
    for (ci, comp) in clusters.iter().enumerate() {
        // Only the last cluster completes a solution: the others are not all solved yet.
        let stream: Option<Stream<'_>> = if ci == last {
            Some((&mut *on_root_bound, &mut *on_improve))
        } else {
            None
        };
        let (result, part) = solve_cluster(sep, comp, bound, &solved, stream, meter);
        stats.nodes += part.nodes;
        stats.compat_checks += part.compat_checks;
        // One cluster after the other: each frees its memory before the next starts.
        stats.peak_bytes = stats.peak_bytes.max(part.peak_bytes);
        let (best, stopped) = match result {
            Ok(Some((local, _))) => {
                solved.fix(sep, comp, &local);
                continue;
            }
            // Nothing in this cluster beats the bound: nothing overall does.
            Ok(None) => (None, None),
            Err((reason, _)) => (None, Some(reason)),
        };
        return Outcome {
            best,
            stopped,
            stats,
        };
    }
    Outcome {
        best: Some(Solution::from_choice(sep, solved.choice)),
        stopped: None,
        stats,
    }
}

/// Where the last cluster reports: its root bound (of the whole conflict), and each full
/// solution.
type Stream<'f> = (&'f mut dyn FnMut(i64), &'f mut dyn FnMut(&Solution));

/// Searches the cluster `comp` below the shared bound, the other aircraft costing what
/// `solved` says; with `stream`, reports the root bound and each improvement as a full
/// solution (the other aircraft at their `solved` values).
fn solve_cluster(
    sep: &Separation<'_>,
    comp: &[usize],
    bound: &SharedBound,
    solved: &Solved,
    stream: Option<Stream<'_>>,
    meter: &mut Meter<'_>,
) -> (ComponentResult, SearchStats) {
    let limit = Limit {
        shared: bound,
        others: solved.others(comp),
        halt: None,
    };
    let mut search = Component::new(sep, comp.to_vec());
    let result = match stream {
        Some((on_root, on_improve)) => {
            search.run_with_root(&limit, meter, on_root, &mut |local: &[usize], cost: i64| {
                on_improve(&Solution {
                    choice: solved.with(comp, local),
                    cost_g: cost + limit.others,
                });
            })
        }
        None => search.run(&limit, meter, &mut |_, _| {}),
    };
    (result, search.stats())
}

/// Compatibility rows against held aircraft, kept across restricted searches: for aircraft
/// `f` at trajectory `v`, which trajectories of aircraft `x` keep the minimum with it. The
/// large-neighbourhood search holds most aircraft at the same trajectories from one
/// neighbourhood to the next, so a row is filled once per value, lazily (only the
/// trajectories asked for), and forgotten when `f` moves.
#[derive(Debug)]
pub struct HeldRows {
    n: usize,
    /// `rows[f * n + x]`.
    rows: Vec<HeldRow>,
    /// Calls of the compatibility predicate.
    pub compat_checks: u64,
}

#[derive(Debug, Clone, Default)]
struct HeldRow {
    value: usize,
    known: Vec<u64>,
    compat: Vec<u64>,
}

impl HeldRows {
    /// No row known, for the `sep.aircraft()` aircraft of `sep`.
    pub fn new(sep: &Separation<'_>) -> Self {
        let n = sep.aircraft();
        Self {
            n,
            rows: vec![HeldRow::default(); n * n],
            compat_checks: 0,
        }
    }

    /// Bytes held by the rows.
    pub fn heap_bytes(&self) -> usize {
        self.rows
            .iter()
            .map(|r| (r.known.capacity() + r.compat.capacity()) * 8)
            .sum()
    }

    /// ANDs into `mask` (a prefix of `x`'s trajectories) the row of `f` at `v`, filling what
    /// the mask asks and the row does not know yet.
    fn and_into(
        &mut self,
        sep: &Separation<'_>,
        (f, v): (usize, usize),
        x: usize,
        mask: &mut [u64],
        meter: &mut Meter<'_>,
    ) -> Result<(), StopReason> {
        let row = &mut self.rows[f * self.n + x];
        if row.value != v || row.known.is_empty() {
            let words = sep.set(x).len().div_ceil(64);
            row.value = v;
            row.known = vec![0; words];
            row.compat = vec![0; words];
        }
        let unknown: Vec<u64> = mask.iter().zip(&row.known).map(|(m, k)| m & !k).collect();
        let todo: u64 = unknown.iter().map(|u| u64::from(u.count_ones())).sum();
        if todo > 0 {
            // One step per 64 pairs decided, as for the search's own rows.
            for _ in 0..todo.div_ceil(64) {
                meter.step()?;
            }
            self.compat_checks += sep.fill_row(f, v, x, &unknown, &mut row.compat[..unknown.len()]);
            for (k, u) in row.known.iter_mut().zip(&unknown) {
                *k |= u;
            }
        }
        for (m, c) in mask.iter_mut().zip(&row.compat) {
            *m &= c;
        }
        Ok(())
    }
}

/// The exact search over the aircraft whose `fixed` entry is `None`, the others held at the
/// trajectory their entry gives (the fixed values must be compatible with each other): the
/// cheapest full solution strictly below `ub`, each improvement reported as found; when the
/// budget stops it, the outcome holds the best found so far. `rows` keeps the rows against
/// held aircraft from one call to the next. The bound is the unary term only: this is for a
/// few aircraft, whose tree costs less than the pair term's root scan.
pub fn exact_restricted(
    sep: &Separation<'_>,
    fixed: &[Option<usize>],
    ub: i64,
    rows: &mut HeldRows,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> Outcome {
    let held = Held {
        fixed,
        allowed: None,
        pair_term: false,
    };
    restricted(sep, &held, ub, rows, meter, on_improve)
}

/// The exact search with each aircraft's trajectories limited to `allowed[i]` (a bitset over
/// its set, trajectory `v` at bit `v % 64` of word `v / 64`): the cheapest solution strictly
/// below `ub` whose every value is allowed, the other costs of the same space (the
/// alternatives of [`crate::alternatives`]: one manoeuvre type, named movers). An aircraft
/// allowed one trajectory is held there, as in [`exact_restricted`]; the others are searched
/// with the pair term, since they may be all of them. No solution when some aircraft is
/// allowed nothing or two held ones lose separation.
pub fn exact_within(
    sep: &Separation<'_>,
    allowed: &[Vec<u64>],
    ub: Option<i64>,
    rows: &mut HeldRows,
    meter: &mut Meter<'_>,
) -> Outcome {
    let none = Outcome {
        best: None,
        stopped: None,
        stats: SearchStats::default(),
    };
    let fixed: Vec<Option<usize>> = allowed.iter().map(|m| only_bit(m)).collect();
    if allowed.iter().any(|m| m.iter().all(|&w| w == 0)) {
        return none;
    }
    let held: Vec<(usize, usize)> = fixed
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.map(|v| (i, v)))
        .collect();
    for (k, &(i, a)) in held.iter().enumerate() {
        if held[k + 1..]
            .iter()
            .any(|&(j, b)| !sep.compatible(i, a, j, b))
        {
            return none;
        }
    }
    let held = Held {
        fixed: &fixed,
        allowed: Some(allowed),
        pair_term: true,
    };
    restricted(sep, &held, ub.unwrap_or(i64::MAX), rows, meter, &mut |_| {})
}

/// The index of the one bit set in `mask`, when exactly one is.
fn only_bit(mask: &[u64]) -> Option<usize> {
    let ones: u32 = mask.iter().map(|w| w.count_ones()).sum();
    if ones != 1 {
        return None;
    }
    let w = mask.iter().position(|&w| w != 0)?;
    Some(w * 64 + mask[w].trailing_zeros() as usize)
}

/// What a restricted search holds: the aircraft at one trajectory, what the free ones may
/// take, and whether the bound adds the pair term.
struct Held<'h> {
    fixed: &'h [Option<usize>],
    allowed: Option<&'h [Vec<u64>]>,
    pair_term: bool,
}

/// [`exact_restricted`] and [`exact_within`]: the search over the free aircraft of `held`.
fn restricted(
    sep: &Separation<'_>,
    spec: &Held<'_>,
    ub: i64,
    rows: &mut HeldRows,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> Outcome {
    let fixed = spec.fixed;
    let free: Vec<usize> = (0..sep.aircraft())
        .filter(|&i| fixed[i].is_none())
        .collect();
    let held: Vec<(usize, usize)> = fixed
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.map(|v| (i, v)))
        .collect();
    let held_cost: i64 = held.iter().map(|&(i, v)| sep.set(i).cost_g[v]).sum();
    let full = |local: &[usize]| {
        let mut choice: Vec<usize> = fixed.iter().map(|v| v.unwrap_or(0)).collect();
        for (&i, &v) in free.iter().zip(local) {
            choice[i] = v;
        }
        choice
    };
    if free.is_empty() || free.iter().any(|&i| sep.set(i).is_empty()) {
        let best = (free.is_empty() && held_cost < ub).then(|| Solution {
            choice: full(&[]),
            cost_g: held_cost,
        });
        return Outcome {
            best,
            stopped: None,
            stats: SearchStats::default(),
        };
    }
    let mut masks = match held_masks(sep, &free, &held, ub - held_cost, rows, meter) {
        Ok(masks) => masks,
        Err(r) => return Outcome::stopped(r),
    };
    if let Some(allowed) = spec.allowed {
        for (mask, &x) in masks.iter_mut().zip(&free) {
            for (m, a) in mask.iter_mut().zip(&allowed[x]) {
                *m &= a;
            }
        }
    }
    let bound = SharedBound::new(Some(ub));
    let limit = Limit {
        shared: &bound,
        others: held_cost,
        halt: None,
    };
    let mut search = Component::new(sep, free.clone()).with_root_masks(masks);
    if !spec.pair_term {
        search = search.without_pair_term();
    }
    let result = search.run(&limit, meter, &mut |local, cost| {
        on_improve(&Solution {
            choice: full(local),
            cost_g: cost + held_cost,
        });
    });
    let (best, stopped) = match result {
        Ok(found) => (found, None),
        Err((reason, found)) => (found, Some(reason)),
    };
    Outcome {
        best: best.map(|(local, cost)| Solution {
            choice: full(&local),
            cost_g: cost + held_cost,
        }),
        stopped,
        stats: search.stats(),
    }
}

/// Per free aircraft, its trajectories that could still beat `ub_free` (what the free
/// aircraft must cost less than together) and are compatible with every held aircraft.
fn held_masks(
    sep: &Separation<'_>,
    free: &[usize],
    held: &[(usize, usize)],
    ub_free: i64,
    rows: &mut HeldRows,
    meter: &mut Meter<'_>,
) -> Result<Vec<Vec<u64>>, StopReason> {
    let lb_all: i64 = free.iter().map(|&x| sep.set(x).cost_g[0]).sum();
    let mut masks = Vec::with_capacity(free.len());
    for &x in free {
        let costs = &sep.set(x).cost_g;
        let len = domains::below(costs, ub_free.saturating_sub(lb_all - costs[0]));
        let mut mask = vec![u64::MAX; len.div_ceil(64)];
        if let Some(last) = mask.last_mut() {
            if !len.is_multiple_of(64) {
                *last = (1u64 << (len % 64)) - 1;
            }
        }
        for &(f, v) in held {
            if mask.iter().all(|&w| w == 0) {
                break;
            }
            if sep.interacts(f, x) {
                rows.and_into(sep, (f, v), x, &mut mask, meter)?;
            }
        }
        masks.push(mask);
    }
    Ok(masks)
}

/// The clusters solved so far: per aircraft, its value and the cost it contributes (its
/// optimum once its cluster is solved, its cheapest trajectory until then).
struct Solved {
    choice: Vec<usize>,
    floor: Vec<i64>,
}

impl Solved {
    fn new(sep: &Separation<'_>) -> Self {
        let n = sep.aircraft();
        Self {
            choice: vec![0; n],
            floor: (0..n).map(|i| sep.set(i).cost_g[0]).collect(),
        }
    }

    /// What the aircraft outside `comp` cost at least.
    fn others(&self, comp: &[usize]) -> i64 {
        let all: i64 = self.floor.iter().sum();
        all - comp.iter().map(|&i| self.floor[i]).sum::<i64>()
    }

    /// The full choice with `comp`'s aircraft at `local`.
    fn with(&self, comp: &[usize], local: &[usize]) -> Vec<usize> {
        let mut full = self.choice.clone();
        for (&v, &a) in comp.iter().zip(local) {
            full[v] = a;
        }
        full
    }

    /// Records `comp`'s optimum.
    fn fix(&mut self, sep: &Separation<'_>, comp: &[usize], local: &[usize]) {
        for (&v, &a) in comp.iter().zip(local) {
            self.choice[v] = a;
            self.floor[v] = sep.set(v).cost_g[a];
        }
    }
}

/// Connected components of the interaction graph, smallest first (the largest, solved last,
/// streams its improvements).
fn components(sep: &Separation<'_>) -> Vec<Vec<usize>> {
    let n = sep.aircraft();
    let mut seen = vec![false; n];
    let mut out = Vec::new();
    for s in 0..n {
        if seen[s] {
            continue;
        }
        let mut comp = vec![s];
        seen[s] = true;
        let mut k = 0;
        while k < comp.len() {
            let i = comp[k];
            for (j, seen_j) in seen.iter_mut().enumerate() {
                if !*seen_j && sep.interacts(i, j) {
                    *seen_j = true;
                    comp.push(j);
                }
            }
            k += 1;
        }
        comp.sort_unstable();
        out.push(comp);
    }
    out.sort_by_key(|c| c.len());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};
    use crate::scenario::{self, Noise};
    use crate::search::tests::sets_for;
    use crate::search::Budget;
    use crate::trajectory::Discretisation;

    /// Two Roundabouts of `n` aircraft, the second `offset_nm` east of the first (so that the
    /// two never interact): a conflict of two independent clusters.
    fn two_roundabouts(n: usize, seed: u64, offset_nm: f64) -> crate::model::ConflictSpec {
        use crate::geometry::VectorNm;
        use crate::model::Position;
        let mut spec = scenario::roundabout(n, seed, Noise::PAPER);
        let shift = |p: &Position| match p {
            Position::Plane(v) => Position::Plane(*v + VectorNm::new(offset_nm, 0.0)),
            other => *other,
        };
        let second: Vec<_> = scenario::roundabout(n, seed + 1, Noise::PAPER)
            .aircraft
            .into_iter()
            .map(|mut a| {
                a.callsign = format!("EAST{}", a.callsign);
                a.position = shift(&a.position);
                a.exit = shift(&a.exit);
                a
            })
            .collect();
        spec.aircraft.extend(second);
        spec
    }

    /// Figures, not a check: nodes and wall time of [`exact`] on independent clusters (two
    /// Roundabouts 200 NM apart) and, as a control, on single clusters. Run with
    /// `cargo test --release -p lumberjack-core clusters_figures -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn clusters_figures() {
        let cases: Vec<(&str, crate::model::ConflictSpec, Discretisation)> = vec![
            (
                "2 x Roundabout 5",
                two_roundabouts(5, 1, 200.0),
                Discretisation::new(3, 2, 1),
            ),
            (
                "2 x Roundabout 5",
                two_roundabouts(5, 1, 200.0),
                Discretisation::new(4, 2, 2),
            ),
            (
                "2 x Roundabout 6",
                two_roundabouts(6, 1, 200.0),
                Discretisation::new(3, 2, 1),
            ),
            (
                "2 x Roundabout 6",
                two_roundabouts(6, 1, 200.0),
                Discretisation::new(4, 2, 2),
            ),
            (
                "Roundabout 7",
                scenario::roundabout(7, 1, Noise::PAPER),
                Discretisation::new(4, 2, 2),
            ),
            (
                "Crossing Flows 8",
                scenario::crossing_flows(8, 1, Noise::PAPER),
                Discretisation::new(7, 2, 2),
            ),
        ];
        println!("| conflict | p m g | clusters | nodes | compat checks | solve s | optimum g | stopped |");
        println!("|---|---|---|---|---|---|---|---|");
        for (label, spec, d) in cases {
            let c = Conflict::new(&spec, &Limits::default()).expect("valid");
            let sets = sets_for(&c, d);
            let sep = Separation::new(&c, sets.iter().collect(), 5.001);
            let b = Budget::unlimited().with_timeout(std::time::Duration::from_secs(120));
            let t0 = std::time::Instant::now();
            let out = exact(&sep, None, &mut b.meter(), &mut |_| {});
            let solve_s = t0.elapsed().as_secs_f64();
            println!(
                "| {label} | {} {} {} | {} | {} | {} | {solve_s:.3} | {:?} | {:?} |",
                d.segments,
                d.max_orders,
                d.granularity,
                components(&sep).len(),
                out.stats.nodes,
                out.stats.compat_checks,
                out.best.as_ref().map(|s| s.cost_g),
                out.stopped,
            );
        }
    }

    /// Splitting the root between workers finds the same optimum as one worker, on
    /// instances big enough to take the parallel path.
    #[test]
    fn parallel_matches_sequential() {
        for (spec, d) in [
            (
                scenario::roundabout(5, 4, Noise::PAPER),
                Discretisation::new(3, 2, 1),
            ),
            (
                scenario::roundabout(6, 8, Noise::PAPER),
                Discretisation::new(2, 2, 1),
            ),
            (
                scenario::crossing_flows(6, 2, Noise::PAPER),
                Discretisation::new(3, 2, 2),
            ),
        ] {
            let c = Conflict::new(&spec, &Limits::default()).expect("valid");
            let sets = sets_for(&c, d);
            let sep = Separation::new(&c, sets.iter().collect(), 5.0);
            assert_eq!(
                components(&sep).len(),
                1,
                "one cluster, so the parallel path runs"
            );
            let b = Budget::unlimited();
            let one = exact(&sep, None, &mut b.meter(), &mut |_| {});
            let two = exact_parallel(&sep, None, &b, 2, &|_| {});
            assert!(one.is_complete() && two.is_complete());
            let cost = |o: &Outcome| o.best.as_ref().map(|s| s.cost_g);
            assert_eq!(cost(&one), cost(&two));
            if let Some(s) = &two.best {
                assert!(s.is_feasible(&sep));
            }
        }
    }

    /// The sub-conflict of `spec` made of the aircraft `range`.
    fn part(
        spec: &crate::model::ConflictSpec,
        range: std::ops::Range<usize>,
    ) -> crate::model::ConflictSpec {
        crate::model::ConflictSpec {
            aircraft: spec.aircraft[range].to_vec(),
            ..spec.clone()
        }
    }

    /// Solves `spec` with [`exact`] at `d`, checking that what it streams is feasible and
    /// strictly cheaper each time; the optimum and the nodes.
    fn solve(spec: &crate::model::ConflictSpec, d: Discretisation) -> (Option<i64>, u64) {
        let c = Conflict::new(spec, &Limits::default()).expect("valid");
        let sets = sets_for(&c, d);
        let sep = Separation::new(&c, sets.iter().collect(), 5.001);
        let mut streamed: Vec<i64> = Vec::new();
        let out = exact(&sep, None, &mut Budget::unlimited().meter(), &mut |s| {
            assert!(s.is_feasible(&sep), "streamed an infeasible solution");
            assert_eq!(
                Solution::from_choice(&sep, s.choice.clone()).cost_g,
                s.cost_g
            );
            streamed.push(s.cost_g);
        });
        assert!(out.is_complete());
        assert!(streamed.windows(2).all(|w| w[1] < w[0]), "{streamed:?}");
        let best = out.best.map(|s| s.cost_g);
        assert_eq!(
            best,
            streamed.last().copied(),
            "the last streamed is the optimum"
        );
        (best, out.stats.nodes)
    }

    /// Independent clusters: the optimum of the whole is the sum of the clusters' optima,
    /// and every cluster but the last prunes with its own incumbent, so the whole costs
    /// about as many nodes as its parts (before, the first cluster was enumerated below the
    /// global bound: 968,699 nodes against 45 for the two Roundabouts of 5 at `3 2 1`).
    #[test]
    fn independent_clusters_sum_their_optima() {
        for (n, seed, d) in [
            (3, 7, Discretisation::new(2, 2, 1)),
            (4, 2, Discretisation::new(2, 1, 2)),
            (5, 1, Discretisation::new(3, 2, 1)),
        ] {
            let spec = two_roundabouts(n, seed, 200.0);
            let (whole, whole_nodes) = solve(&spec, d);
            let (west, west_nodes) = solve(&part(&spec, 0..n), d);
            let (east, east_nodes) = solve(&part(&spec, n..2 * n), d);
            let sum = west.zip(east).map(|(w, e)| w + e);
            assert!(sum.is_some(), "n = {n}: both clusters solvable");
            assert_eq!(whole, sum, "n = {n}");
            assert!(
                whole_nodes <= 2 * (west_nodes + east_nodes),
                "n = {n}: {whole_nodes} nodes for the whole, {west_nodes} + {east_nodes} for \
                 its parts"
            );
        }
    }

    /// A panic in a worker is not a stop reason: [`exact_parallel`] panics with the
    /// worker's payload instead of returning an outcome (that the CLI would report as a
    /// time-out).
    #[test]
    fn a_worker_panic_propagates() {
        let spec = scenario::roundabout(5, 4, Noise::PAPER);
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let sets = sets_for(&c, Discretisation::new(3, 2, 1));
        let sep = Separation::new(&c, sets.iter().collect(), 5.001);
        assert!(splits(&sep, 2, 5), "the instance takes the parallel path");
        // The workers find something cheaper than the greedy: `on_improve` is called there.
        let mut improvements = 0;
        exact(&sep, None, &mut Budget::unlimited().meter(), &mut |_| {
            improvements += 1
        });
        assert!(improvements >= 2, "the search improves on the greedy");
        let caller = std::thread::current().id();
        let b = Budget::unlimited();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            exact_parallel(&sep, None, &b, 2, &|_| {
                if std::thread::current().id() != caller {
                    panic!("on_improve failed in a worker");
                }
            })
        }));
        let payload = result.expect_err("a worker panic makes exact_parallel panic");
        assert_eq!(
            payload.downcast_ref::<&str>(),
            Some(&"on_improve failed in a worker")
        );
    }
}
