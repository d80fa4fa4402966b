//! The default exact search: provably optimal within the same search space as
//! [`super::sbf_classic`], and far faster on many aircraft.
//!
//! Depth-first branch and bound:
//! - **Independent clusters.** Aircraft that can never interact ([`Separation::interacts`])
//!   are split into connected components, solved one after the other; each component's bound
//!   is the global bound minus what the others cost at least (their optimum once solved).
//! - **Bitset domains, forward checking.** Each unassigned aircraft keeps a bitset of its
//!   trajectories still compatible with the partial assignment. Assigning a value ANDs its
//!   compatibility rows into the neighbours' domains.
//! - **Lazy, memoised rows.** A row (value `a` of aircraft `i` against aircraft `j`) is filled
//!   only for the trajectories of `j` that are in the domain when it is needed, and
//!   remembered (a `known` and a `compatible` bitset), so the predicate runs once per pair at
//!   most and only where the search looks: the paper's laziness, kept.
//! - **Admissible bound.** Cost so far plus, for every unassigned aircraft, its cheapest
//!   trajectory still in its domain. Trajectories are sorted by cost, so that is the first
//!   set bit. Values are tried cheapest first and the loop stops at the first that cannot
//!   beat the bound.
//! - **Pair term.** The bound also adds, over disjoint pairs of unassigned aircraft, what
//!   their cheapest *compatible* pair of values costs beyond their two minima (each pair's
//!   answer is reused down the tree while its witness survives): in a dense conflict the
//!   cheapest values clash, and this is what makes the bound bite.
//! - **Greedy incumbent.** [`exact`] starts from the greedy's cost, so that only strictly
//!   better solutions are searched for.
//! - **dom/wdeg.** The next aircraft is the one with the fewest values left per unit of
//!   recent trouble (how often its constraints wiped a domain out).
//! - **Shared bound.** The bound is re-read from a [`SharedBound`] at every node, so that
//!   workers on other discretisations prune this one too.

// Index-parallel arrays in the hot loops read clearer with indices.
#![allow(clippy::needless_range_loop)]

use std::sync::atomic::{AtomicI64, Ordering};

use super::{Meter, Outcome, SearchStats, Solution, StopReason};
use crate::separation::Separation;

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
    let bound = SharedBound::new(ub);
    let incumbent = match incumbent(sep, &bound, meter, &mut |s| on_improve(s)) {
        Ok(found) => found,
        Err(r) => return Outcome::stopped(r),
    };
    let mut out = exact_shared(sep, &bound, meter, &mut |s| {
        bound.offer(s.cost_g);
        on_improve(s);
    });
    if out.best.is_none() {
        out.best = incumbent;
    }
    out
}

/// The greedy's best over its orders, when it beats the bound: lowers the bound and is
/// reported, so that the exact search only looks for strictly cheaper solutions.
fn incumbent(
    sep: &Separation<'_>,
    bound: &SharedBound,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> Result<Option<Solution>, StopReason> {
    match super::greedy::greedy_best(sep, meter)? {
        Some(sol) if sol.cost_g < bound.get() => {
            bound.offer(sol.cost_g);
            on_improve(&sol);
            Ok(Some(sol))
        }
        _ => Ok(None),
    }
}

/// [`exact`] on `threads` workers: each explores its share of the root values of the (single)
/// cluster, all sharing the bound, so that one worker's solution prunes the others. Falls back
/// to one worker when the conflict splits into several clusters. `on_improve` may be called
/// from any worker, one call at a time.
pub fn exact_parallel(
    sep: &Separation<'_>,
    ub: Option<i64>,
    budget: &super::Budget,
    threads: usize,
    on_improve: &(dyn Fn(&Solution) + Sync),
) -> Outcome {
    let n = sep.aircraft();
    // Below this many aircraft the search takes milliseconds: starting workers and filling
    // their rows twice would cost more than it saves.
    const MIN_AIRCRAFT: usize = 5;
    if threads <= 1
        || n < MIN_AIRCRAFT
        || n == 0
        || components(sep).len() != 1
        || (0..n).any(|i| sep.set(i).is_empty())
    {
        return exact(sep, ub, &mut budget.meter(), &mut |s| on_improve(s));
    }
    let bound = SharedBound::new(ub);
    let incumbent = match incumbent(sep, &bound, &mut budget.meter(), &mut |s| on_improve(s)) {
        Ok(found) => found,
        Err(r) => return Outcome::stopped(r),
    };
    let report = std::sync::Mutex::new(());
    let vars: Vec<usize> = (0..n).collect();
    let results: Vec<(ComponentResult, SearchStats)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let (bound, report, vars) = (&bound, &report, vars.clone());
                scope.spawn(move || {
                    let mut stats = SearchStats::default();
                    let mut meter = budget.meter();
                    let result = {
                        let mut search = Component::new(sep, vars, &mut stats);
                        search.split = (t, threads);
                        search.run(bound, 0, &mut meter, &mut |local: &[usize], cost: i64| {
                            if let Ok(_guard) = report.lock() {
                                if bound.offer(cost) {
                                    on_improve(&Solution {
                                        choice: local.to_vec(),
                                        cost_g: cost,
                                    });
                                }
                            }
                        })
                    };
                    (result, stats)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    (Err((StopReason::Cancelled, None)), SearchStats::default())
                })
            })
            .collect()
    });
    let mut stats = SearchStats::default();
    let mut best: Option<Solution> = None;
    let mut stopped = None;
    for (result, s) in results {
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
        if let Some((choice, cost)) = found {
            if best.as_ref().is_none_or(|b| cost < b.cost_g) {
                best = Some(Solution {
                    choice,
                    cost_g: cost,
                });
            }
        }
    }
    if best.is_none() {
        best = incumbent;
    }
    Outcome {
        best,
        stopped,
        stats,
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
    let n = sep.aircraft();
    let mut stats = SearchStats::default();
    if n == 0 || (0..n).any(|i| sep.set(i).is_empty()) {
        return Outcome {
            best: None,
            stopped: None,
            stats,
        };
    }
    let components = components(sep);
    // Per aircraft, the cost it contributes: its optimum once its component is solved, its
    // cheapest trajectory until then.
    let mut floor: Vec<i64> = (0..n).map(|i| sep.set(i).cost_g[0]).collect();
    let mut choice: Vec<usize> = vec![0; n];
    let last = components.len() - 1;
    for (ci, comp) in components.iter().enumerate() {
        let others: i64 = (0..n).filter(|i| !comp.contains(i)).map(|i| floor[i]).sum();
        let fixed = choice.clone();
        let is_last = ci == last;
        let mut search = Component::new(sep, comp.clone(), &mut stats);
        let result = search.run(bound, others, meter, &mut |local: &[usize], cost: i64| {
            // Only the last component completes a solution: the others are solved already.
            if is_last {
                let mut full = fixed.clone();
                for (k, &v) in comp.iter().enumerate() {
                    full[v] = local[k];
                }
                on_improve(&Solution {
                    choice: full,
                    cost_g: cost + others,
                });
            }
        });
        let local = match result {
            Ok(Some((local, _))) => local,
            // Nothing in this component beats the bound: nothing overall does.
            Ok(None) => {
                return Outcome {
                    best: None,
                    stopped: None,
                    stats,
                }
            }
            Err((reason, _)) => {
                return Outcome {
                    best: None,
                    stopped: Some(reason),
                    stats,
                }
            }
        };
        for (k, &v) in comp.iter().enumerate() {
            choice[v] = local[k];
            floor[v] = sep.set(v).cost_g[local[k]];
        }
    }
    let sol = Solution::from_choice(sep, choice);
    Outcome {
        best: Some(sol),
        stopped: None,
        stats,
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
            for j in 0..n {
                if !seen[j] && sep.interacts(i, j) {
                    seen[j] = true;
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

/// Memoised rows of one aircraft's values against its neighbours.
struct Rows {
    /// Slot of value `a`, allocated on first use.
    /// Slot of each value, `u32::MAX` until first used (a dense index: hashing cost more).
    slot: Vec<u32>,
    slots: usize,
    /// Words per slot, and the offset of each neighbour's part (`usize::MAX` when not a
    /// neighbour).
    words: usize,
    offset: Vec<usize>,
    known: Vec<u64>,
    compat: Vec<u64>,
}

struct Component<'s, 'a> {
    sep: &'s Separation<'a>,
    vars: Vec<usize>,
    /// Cost arrays, sorted ascending.
    costs: Vec<&'s [i64]>,
    words: Vec<usize>,
    /// Offset of each variable's domain within a level's buffer.
    dom_offset: Vec<usize>,
    level_words: usize,
    adjacent: Vec<Vec<bool>>,
    rows: Vec<Rows>,
    levels: Vec<Vec<u64>>,
    /// `hi[depth][x]`: words of `x`'s domain at that depth that may be non-zero. Domains are
    /// cost-sorted and truncated by the bound, so this shrinks fast.
    hi: Vec<Vec<usize>>,
    assigned: Vec<bool>,
    values: Vec<usize>,
    best: Option<(Vec<usize>, i64)>,
    stats: &'s mut SearchStats,
    /// `(index, count)`: this search explores only the root values whose rank modulo
    /// `count` is `index` (parallel workers split the root this way).
    split: (usize, usize),
    memo_bytes: usize,
    scratch: Vec<u64>,
    /// dom/wdeg weights: how often the constraint between two aircraft wiped a domain out.
    weight: Vec<u64>,
    /// Per unassigned aircraft, its cheapest value at the current node.
    mins: Vec<i64>,
    /// Pairs `(y, z, cost)`: the cheapest compatible pair of values of `y` and `z` in the root
    /// domains, dearest extra first. Disjoint pairs add their extra to the bound.
    pairs: Vec<(usize, usize, i64)>,
    /// `pair_cache[depth][p]`: the cheapest compatible pair of `pairs[p]` in that depth's
    /// domains (a lower bound when capped), with its witness, valid for the node whose
    /// stamp it carries.
    pair_cache: Vec<Vec<PairValue>>,
    node_stamp: Vec<u64>,
    /// Matched pairs at the current node of each depth, with their extra cost.
    matched: Vec<Vec<(usize, i64)>>,
}

#[derive(Debug, Clone, Copy, Default)]
struct PairValue {
    stamp: u64,
    value: i64,
    /// The pair of values achieving `value`, when exact (not capped).
    witness: Option<(u32, u32)>,
}

type Stop = (StopReason, Option<(Vec<usize>, i64)>);
type ComponentResult = Result<Option<(Vec<usize>, i64)>, Stop>;

/// Number of values of a cost-sorted domain that cost less than `slack`.
#[inline]
fn below(costs: &[i64], slack: i64) -> usize {
    costs.partition_point(|&c| c < slack)
}

impl<'s, 'a> Component<'s, 'a> {
    fn new(sep: &'s Separation<'a>, vars: Vec<usize>, stats: &'s mut SearchStats) -> Self {
        let k = vars.len();
        let costs: Vec<&[i64]> = vars.iter().map(|&v| sep.set(v).cost_g.as_slice()).collect();
        let words: Vec<usize> = costs.iter().map(|c| c.len().div_ceil(64)).collect();
        let mut dom_offset = Vec::with_capacity(k);
        let mut acc = 0;
        for w in &words {
            dom_offset.push(acc);
            acc += w;
        }
        let scratch = vec![0; words.iter().copied().max().unwrap_or(0)];
        let adjacent: Vec<Vec<bool>> = (0..k)
            .map(|x| {
                (0..k)
                    .map(|y| x != y && sep.interacts(vars[x], vars[y]))
                    .collect()
            })
            .collect();
        let rows = (0..k)
            .map(|x| {
                let mut offset = vec![usize::MAX; k];
                let mut w = 0;
                for y in 0..k {
                    if adjacent[x][y] {
                        offset[y] = w;
                        w += words[y];
                    }
                }
                Rows {
                    slot: vec![u32::MAX; costs[x].len()],
                    slots: 0,
                    words: w,
                    offset,
                    known: Vec::new(),
                    compat: Vec::new(),
                }
            })
            .collect();
        Self {
            sep,
            vars,
            costs,
            words,
            dom_offset,
            level_words: acc,
            adjacent,
            rows,
            levels: vec![vec![0; acc]; k + 1],
            hi: vec![vec![0; k]; k + 1],
            assigned: vec![false; k],
            values: vec![0; k],
            best: None,
            stats,
            split: (0, 1),
            memo_bytes: 0,
            scratch,
            weight: vec![1; k * k],
            mins: vec![0; k],
            pairs: Vec::new(),
            pair_cache: Vec::new(),
            node_stamp: vec![u64::MAX; k + 1],
            matched: vec![Vec::new(); k + 1],
        }
    }

    fn run(
        &mut self,
        bound: &SharedBound,
        others: i64,
        meter: &mut Meter<'_>,
        report: &mut dyn FnMut(&[usize], i64),
    ) -> ComponentResult {
        let k = self.vars.len();
        // Level 0: every trajectory that could still beat the bound on its own.
        let ub = bound.get().saturating_sub(others);
        let lb_all: i64 = (0..k).map(|x| self.costs[x][0]).sum();
        if lb_all >= ub {
            return Ok(None);
        }
        for x in 0..k {
            let len = below(self.costs[x], ub - (lb_all - self.costs[x][0]));
            let off = self.dom_offset[x];
            let dom = &mut self.levels[0][off..off + self.words[x]];
            for (w, word) in dom.iter_mut().enumerate() {
                let lo = w * 64;
                *word = if len >= lo + 64 {
                    u64::MAX
                } else if len > lo {
                    (1u64 << (len - lo)) - 1
                } else {
                    0
                };
            }
            self.hi[0][x] = len.div_ceil(64);
        }
        self.root_pairs(ub, meter).map_err(|r| (r, None))?;
        self.dfs(0, 0, bound, others, meter, report)
            .map_err(|r| (r, self.best.clone()))?;
        Ok(self.best.take())
    }

    #[inline]
    fn dom(&self, level: usize, x: usize) -> &[u64] {
        let off = self.dom_offset[x];
        &self.levels[level][off..off + self.hi[level][x]]
    }

    #[inline]
    fn min_cost(&self, level: usize, x: usize) -> Option<i64> {
        let dom = self.dom(level, x);
        dom.iter()
            .position(|&w| w != 0)
            .map(|w| self.costs[x][w * 64 + dom[w].trailing_zeros() as usize])
    }

    fn dfs(
        &mut self,
        depth: usize,
        g: i64,
        bound: &SharedBound,
        others: i64,
        meter: &mut Meter<'_>,
        report: &mut dyn FnMut(&[usize], i64),
    ) -> Result<(), StopReason> {
        let k = self.vars.len();
        self.stats.nodes += 1;
        meter.step()?;
        if depth == k {
            let ub = bound.get().saturating_sub(others);
            if g < ub && self.best.as_ref().is_none_or(|(_, c)| g < *c) {
                self.best = Some((self.values.clone(), g));
                report(&self.values, g);
            }
            return Ok(());
        }
        // dom/wdeg: the unassigned aircraft with the fewest values left per unit of recent
        // trouble with the other unassigned ones.
        let mut x = usize::MAX;
        let mut best_score = u64::MAX;
        let mut rest_lb = 0i64;
        for y in 0..k {
            if self.assigned[y] {
                continue;
            }
            let Some(min_y) = self.min_cost(depth, y) else {
                return Ok(());
            };
            self.mins[y] = min_y;
            rest_lb += min_y;
            let count = u64::from(
                self.dom(depth, y)
                    .iter()
                    .map(|w| w.count_ones())
                    .sum::<u32>(),
            );
            let wdeg: u64 = (0..k)
                .filter(|&z| z != y && !self.assigned[z])
                .map(|z| self.weight[y * k + z])
                .sum::<u64>()
                + 1;
            let score = (count << 20) / wdeg;
            if score < best_score {
                best_score = score;
                x = y;
            }
        }
        let ub = bound.get().saturating_sub(others);
        self.node_stamp[depth] = self.stats.nodes;
        let Some(bonus_all) = self.node_pairs(depth, ub - g - rest_lb, meter)? else {
            return Ok(());
        };
        let others_lb = rest_lb - self.mins[x];
        let bonus = bonus_all
            - self.matched[depth]
                .iter()
                .filter(|&&(p, _)| self.pairs[p].0 == x || self.pairs[p].1 == x)
                .map(|&(_, e)| e)
                .sum::<i64>();
        self.assigned[x] = true;
        let off = self.dom_offset[x];
        let hi = self.hi[depth][x];
        let mut w = 0;
        let mut rank = 0usize;
        let mut word = if hi > 0 { self.levels[depth][off] } else { 0 };
        loop {
            while word == 0 {
                w += 1;
                if w >= hi {
                    self.assigned[x] = false;
                    return Ok(());
                }
                word = self.levels[depth][off + w];
            }
            let a = w * 64 + word.trailing_zeros() as usize;
            word &= word - 1;
            rank += 1;
            if depth == 0 && (rank - 1) % self.split.1 != self.split.0 {
                // Another worker's share; the bound check below still applies to it, so
                // the loop stops at the same place.
                if g + self.costs[x][a] + others_lb + bonus >= bound.get().saturating_sub(others) {
                    break;
                }
                continue;
            }
            let ub = bound.get().saturating_sub(others);
            let ga = g + self.costs[x][a];
            if ga + others_lb + bonus >= ub {
                break;
            }
            self.values[x] = a;
            match self.forward(depth, x, a, ga, others_lb, ub, meter) {
                Ok(true) => {
                    if let Err(r) = self.dfs(depth + 1, ga, bound, others, meter, report) {
                        self.assigned[x] = false;
                        return Err(r);
                    }
                }
                Ok(false) => {}
                Err(r) => {
                    self.assigned[x] = false;
                    return Err(r);
                }
            }
        }
        self.assigned[x] = false;
        Ok(())
    }

    /// Builds level `depth + 1` from level `depth` with `x = a`; false when a domain empties
    /// or the bound cannot be beaten any more. Each neighbour's domain is first cut to the
    /// values that could still beat the bound given everyone else's cheapest, then ANDed with
    /// the memoised row, filling only the unknown bits that survive the cut.
    #[allow(clippy::too_many_arguments)]
    fn forward(
        &mut self,
        depth: usize,
        x: usize,
        a: usize,
        ga: i64,
        others_lb: i64,
        ub: i64,
        meter: &mut Meter<'_>,
    ) -> Result<bool, StopReason> {
        let k = self.vars.len();
        let mut lb = ga;
        // Per unassigned y, the cheapest value at this depth, for the cut.
        for y in 0..k {
            if self.assigned[y] {
                continue;
            }
            let y_min = match self.min_cost(depth, y) {
                Some(c) => c,
                None => return Ok(false),
            };
            let slack = ub - ga - (others_lb - y_min);
            let len = below(self.costs[y], slack);
            let off = self.dom_offset[y];
            let nw = self.hi[depth][y].min(len.div_ceil(64));
            let (src, dst) = {
                let (lo, hi) = self.levels.split_at_mut(depth + 1);
                (&lo[depth], &mut hi[0])
            };
            dst[off..off + nw].copy_from_slice(&src[off..off + nw]);
            if nw > 0 && len < nw * 64 {
                dst[off + nw - 1] &= (1u64 << (len % 64)) - 1;
            }
            self.hi[depth + 1][y] = nw;
            if self.adjacent[x][y] {
                let base = self.ensure_row(depth + 1, x, a, y, nw, meter)?;
                let compat = &self.rows[x].compat[base..base + nw];
                let dst = &mut self.levels[depth + 1][off..off + nw];
                let mut any = false;
                for (d, c) in dst.iter_mut().zip(compat) {
                    *d &= c;
                    any |= *d != 0;
                }
                if !any {
                    self.weight[x * k + y] += 1;
                    self.weight[y * k + x] += 1;
                    return Ok(false);
                }
            }
            let dom = &self.levels[depth + 1][off..off + nw];
            match dom.iter().position(|&w| w != 0) {
                None => return Ok(false),
                Some(w) => lb += self.costs[y][w * 64 + dom[w].trailing_zeros() as usize],
            }
            if lb >= ub {
                return Ok(false);
            }
        }
        Ok(lb < ub)
    }

    /// Orders the pairs of neighbours for the bound's pair term: by how much their cheapest
    /// compatible pair of values in the root domains costs beyond their two minima.
    fn root_pairs(&mut self, ub: i64, meter: &mut Meter<'_>) -> Result<(), StopReason> {
        let k = self.vars.len();
        for y in 0..k {
            self.mins[y] = self.min_cost(0, y).unwrap_or(i64::MAX / 4);
        }
        self.pairs = (0..k)
            .flat_map(|y| ((y + 1)..k).map(move |z| (y, z, 0)))
            .filter(|&(y, z, _)| self.adjacent[y][z])
            .collect();
        self.pair_cache = vec![
            vec![
                PairValue {
                    stamp: u64::MAX,
                    ..PairValue::default()
                };
                self.pairs.len()
            ];
            k + 1
        ];
        self.node_stamp[0] = u64::MAX - 1;
        for p in 0..self.pairs.len() {
            let (y, z, _) = self.pairs[p];
            // Capped at the bound: a pair that cannot fit below it prunes the root.
            let value = self.pair_value(0, p, ub, meter)?;
            self.pairs[p].2 = value - self.mins[y] - self.mins[z];
        }
        self.pairs.retain(|&(_, _, extra)| extra > 0);
        self.pairs
            .sort_by_key(|&(y, z, extra)| (std::cmp::Reverse(extra), y, z));
        for (_, _, extra) in self.pairs.iter_mut() {
            *extra = 0;
        }
        let np = self.pairs.len();
        self.pair_cache = vec![
            vec![
                PairValue {
                    stamp: u64::MAX,
                    ..PairValue::default()
                };
                np
            ];
            k + 1
        ];
        self.node_stamp[0] = u64::MAX;
        Ok(())
    }

    /// The bound's pair term at the current node: over disjoint pairs of unassigned aircraft
    /// (greedily, in the root's dearest-first order), what their cheapest compatible pair in
    /// the current domains costs beyond their two current minima. `None` when the term alone
    /// reaches `room` (the node cannot beat the bound).
    fn node_pairs(
        &mut self,
        depth: usize,
        room: i64,
        meter: &mut Meter<'_>,
    ) -> Result<Option<i64>, StopReason> {
        if room <= 0 {
            return Ok(None);
        }
        let mut used: u64 = 0;
        let mut bonus = 0;
        let mut matched = std::mem::take(&mut self.matched[depth]);
        matched.clear();
        for p in 0..self.pairs.len() {
            let (y, z, _) = self.pairs[p];
            if self.assigned[y] || self.assigned[z] || used >> y & 1 == 1 || used >> z & 1 == 1 {
                continue;
            }
            let base = self.mins[y] + self.mins[z];
            let value = self.pair_value(depth, p, base + room - bonus, meter)?;
            let extra = value - base;
            if extra > 0 {
                bonus += extra;
                used |= 1 << y | 1 << z;
                matched.push((p, extra));
                if bonus >= room {
                    self.matched[depth] = matched;
                    return Ok(None);
                }
            }
        }
        self.matched[depth] = matched;
        Ok(Some(bonus))
    }

    /// The cheapest compatible pair of values of `pairs[p]` in the domains at `depth`, or
    /// `cap` if it is at least that. Reuses the parent's answer when its witness survives.
    fn pair_value(
        &mut self,
        depth: usize,
        p: usize,
        cap: i64,
        meter: &mut Meter<'_>,
    ) -> Result<i64, StopReason> {
        let (y, z, _) = self.pairs[p];
        let stamp = self.node_stamp[depth];
        let here = self.pair_cache[depth][p];
        if here.stamp == stamp {
            return Ok(here.value.min(cap));
        }
        let has = |me: &Self, x: usize, v: u32| {
            let v = v as usize;
            let w = v / 64;
            w < me.hi[depth][x] && me.levels[depth][me.dom_offset[x] + w] >> (v % 64) & 1 == 1
        };
        if depth > 0 {
            let parent = self.pair_cache[depth - 1][p];
            if parent.stamp == self.node_stamp[depth - 1] {
                if let Some((b, c)) = parent.witness {
                    if has(self, y, b) && has(self, z, c) {
                        self.pair_cache[depth][p] = PairValue { stamp, ..parent };
                        return Ok(parent.value.min(cap));
                    }
                }
            }
        }
        let min_z = self.mins[z];
        let mut best = cap;
        let mut witness = None;
        let off_y = self.dom_offset[y];
        let off_z = self.dom_offset[z];
        let nw_z = self.hi[depth][z];
        'values: for w in 0..self.hi[depth][y] {
            let mut word = self.levels[depth][off_y + w];
            while word != 0 {
                let b = w * 64 + word.trailing_zeros() as usize;
                word &= word - 1;
                let cy = self.costs[y][b];
                if cy + min_z >= best {
                    break 'values;
                }
                let base = self.ensure_row(depth, y, b, z, nw_z, meter)?;
                let rows = &self.rows[y];
                for v in 0..nw_z {
                    let both = self.levels[depth][off_z + v] & rows.compat[base + v];
                    if both != 0 {
                        let c = v * 64 + both.trailing_zeros() as usize;
                        let total = cy + self.costs[z][c];
                        if total < best {
                            best = total;
                            witness = Some((b as u32, c as u32));
                        }
                        break;
                    }
                }
            }
        }
        self.pair_cache[depth][p] = PairValue {
            stamp,
            value: best,
            witness,
        };
        Ok(best)
    }

    /// Makes sure the row of `x = a` into `y` is known for every value in `y`'s domain at
    /// `level` (its first `nw` words); returns the offset of that part of the row.
    fn ensure_row(
        &mut self,
        level: usize,
        x: usize,
        a: usize,
        y: usize,
        nw: usize,
        meter: &mut Meter<'_>,
    ) -> Result<usize, StopReason> {
        let slot = self.row_slot(x, a, meter)?;
        let off = self.dom_offset[y];
        let rows = &mut self.rows[x];
        let base = slot * rows.words + rows.offset[y];
        let dom = &self.levels[level][off..off + nw];
        let known = &mut rows.known[base..base + nw];
        let unknown = &mut self.scratch[..nw];
        let mut todo = 0u64;
        for ((u, d), k) in unknown.iter_mut().zip(dom).zip(known.iter()) {
            *u = d & !k;
            todo += u64::from(u.count_ones());
        }
        if todo > 0 {
            // One step per 64 pairs decided, so cancellation stays prompt on big rows.
            for _ in 0..todo.div_ceil(64) {
                meter.step()?;
            }
            self.stats.compat_checks += self.sep.fill_row(
                self.vars[x],
                a,
                self.vars[y],
                unknown,
                &mut rows.compat[base..base + nw],
            );
            for (k, u) in known.iter_mut().zip(unknown.iter()) {
                *k |= u;
            }
        }
        Ok(base)
    }

    fn row_slot(&mut self, x: usize, a: usize, meter: &mut Meter<'_>) -> Result<usize, StopReason> {
        let rows = &mut self.rows[x];
        if rows.slot[a] != u32::MAX {
            return Ok(rows.slot[a] as usize);
        }
        let s = rows.slots;
        rows.slots += 1;
        rows.slot[a] = s as u32;
        rows.known.resize(rows.known.len() + rows.words, 0);
        rows.compat.resize(rows.compat.len() + rows.words, 0);
        self.memo_bytes += rows.words * 16 + 16;
        let levels = self.levels.len() * self.level_words * 8;
        self.stats.peak_bytes = self.stats.peak_bytes.max(self.memo_bytes + levels);
        meter.memory(self.memo_bytes + levels)?;
        Ok(s)
    }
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
        use crate::geometry::Vec2;
        use crate::model::Position;
        let mut spec = scenario::roundabout(n, seed, Noise::PAPER);
        let shift = |p: &Position| match p {
            Position::Plane(v) => Position::Plane(*v + Vec2::new(offset_nm, 0.0)),
            other => other.clone(),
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
}
