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
//! - **Fail first.** The next aircraft is the one with the smallest domain.
//! - **Shared bound.** The bound is re-read from a [`SharedBound`] at every node, so that
//!   workers on other discretisations prune this one too.

use std::collections::HashMap;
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
pub fn exact(
    sep: &Separation<'_>,
    ub: Option<i64>,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> Outcome {
    let bound = SharedBound::new(ub);
    exact_shared(sep, &bound, meter, &mut |s| {
        bound.offer(s.cost_g);
        on_improve(s);
    })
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
        return Outcome { best: None, stopped: None, stats };
    }
    let components = components(sep);
    let lb: Vec<i64> = (0..n).map(|i| sep.set(i).cost_g[0]).collect();
    // Per aircraft, the cost it contributes: its optimum once its component is solved, its
    // cheapest trajectory until then.
    let mut floor = lb.clone();
    let mut choice: Vec<usize> = vec![0; n];
    let mut solved_any_improvement = false;
    let last = components.len() - 1;
    for (ci, comp) in components.iter().enumerate() {
        let others: i64 = (0..n).filter(|i| !comp.contains(i)).map(|i| floor[i]).sum();
        let fixed: Vec<usize> = choice.clone();
        let mut search = Component::new(sep, comp.clone(), &mut stats);
        let is_last = ci == last;
        let result = search.run(bound, others, meter, &mut |local: &[usize], cost: i64| {
            if is_last {
                let mut full = fixed.clone();
                for (k, &v) in comp.iter().enumerate() {
                    full[v] = local[k];
                }
                on_improve(&Solution { choice: full, cost_g: cost + others });
            }
        });
        let best_local = match result {
            Ok(best) => best,
            Err((reason, _)) => {
                return Outcome { best: None, stopped: Some(reason), stats };
            }
        };
        let Some((local, cost)) = best_local else {
            // Nothing in this component beats the bound: nothing overall does.
            return Outcome { best: None, stopped: None, stats };
        };
        let _ = cost;
        for (k, &v) in comp.iter().enumerate() {
            choice[v] = local[k];
            floor[v] = sep.set(v).cost_g[local[k]];
        }
        solved_any_improvement = true;
    }
    if !solved_any_improvement {
        return Outcome { best: None, stopped: None, stats };
    }
    let sol = Solution::from_choice(sep, choice);
    Outcome { best: Some(sol), stopped: None, stats }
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
    slot: HashMap<u32, u32>,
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
    lens: Vec<usize>,
    words: Vec<usize>,
    /// Offset of each variable's domain within a level's buffer.
    dom_offset: Vec<usize>,
    level_words: usize,
    adjacent: Vec<Vec<bool>>,
    rows: Vec<Rows>,
    levels: Vec<Vec<u64>>,
    assigned: Vec<bool>,
    values: Vec<usize>,
    best: Option<(Vec<usize>, i64)>,
    stats: &'s mut SearchStats,
    memo_bytes: usize,
    scratch: Vec<u64>,
}

type Stop = (StopReason, Option<(Vec<usize>, i64)>);

impl<'s, 'a> Component<'s, 'a> {
    fn new(sep: &'s Separation<'a>, vars: Vec<usize>, stats: &'s mut SearchStats) -> Self {
        let k = vars.len();
        let lens: Vec<usize> = vars.iter().map(|&v| sep.set(v).len()).collect();
        let words: Vec<usize> = lens.iter().map(|l| l.div_ceil(64)).collect();
        let mut dom_offset = Vec::with_capacity(k);
        let mut acc = 0;
        for w in &words {
            dom_offset.push(acc);
            acc += w;
        }
        let scratch = vec![0; words.iter().copied().max().unwrap_or(0)];
        let adjacent: Vec<Vec<bool>> = (0..k)
            .map(|x| (0..k).map(|y| x != y && sep.interacts(vars[x], vars[y])).collect())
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
                Rows { slot: HashMap::new(), words: w, offset, known: Vec::new(), compat: Vec::new() }
            })
            .collect();
        Self {
            sep,
            vars,
            lens,
            words,
            dom_offset,
            level_words: acc,
            adjacent,
            rows,
            levels: vec![vec![0; acc]; k + 1],
            assigned: vec![false; k],
            values: vec![0; k],
            best: None,
            stats,
            memo_bytes: 0,
            scratch,
        }
    }

    fn cost(&self, x: usize, a: usize) -> i64 {
        self.sep.set(self.vars[x]).cost_g[a]
    }

    fn run(
        &mut self,
        bound: &SharedBound,
        others: i64,
        meter: &mut Meter<'_>,
        report: &mut dyn FnMut(&[usize], i64),
    ) -> Result<Option<(Vec<usize>, i64)>, Stop> {
        let k = self.vars.len();
        // Level 0: every trajectory that could still beat the bound on its own.
        let ub = bound.get().saturating_sub(others);
        let lb_all: i64 = (0..k).map(|x| self.cost(x, 0)).sum();
        if lb_all >= ub {
            return Ok(None);
        }
        for x in 0..k {
            let slack = ub - (lb_all - self.cost(x, 0));
            let costs = &self.sep.set(self.vars[x]).cost_g;
            let len = costs.partition_point(|&c| c < slack);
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
        }
        self.dfs(0, 0, bound, others, meter, report)
            .map_err(|r| (r, self.best.clone()))?;
        Ok(self.best.take())
    }

    fn min_cost(&self, level: usize, x: usize) -> Option<i64> {
        let off = self.dom_offset[x];
        let dom = &self.levels[level][off..off + self.words[x]];
        dom.iter()
            .position(|&w| w != 0)
            .map(|w| self.cost(x, w * 64 + dom[w].trailing_zeros() as usize))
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
        // Fail first: the unassigned aircraft with the fewest values left.
        let mut x = usize::MAX;
        let mut best_count = u32::MAX;
        let mut rest_lb = 0i64;
        for y in 0..k {
            if self.assigned[y] {
                continue;
            }
            let off = self.dom_offset[y];
            let dom = &self.levels[depth][off..off + self.words[y]];
            let count: u32 = dom.iter().map(|w| w.count_ones()).sum();
            if count < best_count {
                best_count = count;
                x = y;
            }
            rest_lb += self.min_cost(depth, y).unwrap_or(i64::MAX / 4);
        }
        let x_min = self.min_cost(depth, x).unwrap_or(i64::MAX / 4);
        let others_lb = rest_lb - x_min;
        self.assigned[x] = true;
        let off = self.dom_offset[x];
        let mut w = 0;
        let mut word = self.levels[depth][off];
        loop {
            while word == 0 {
                w += 1;
                if w >= self.words[x] {
                    self.assigned[x] = false;
                    return Ok(());
                }
                word = self.levels[depth][off + w];
            }
            let a = w * 64 + word.trailing_zeros() as usize;
            word &= word - 1;
            let ub = bound.get().saturating_sub(others);
            let ga = g + self.cost(x, a);
            if ga + others_lb >= ub {
                break;
            }
            self.values[x] = a;
            match self.forward(depth, x, a, ga, ub, meter) {
                Ok(true) => self.dfs(depth + 1, ga, bound, others, meter, report)?,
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
    /// or the bound cannot be beaten any more.
    fn forward(
        &mut self,
        depth: usize,
        x: usize,
        a: usize,
        ga: i64,
        ub: i64,
        meter: &mut Meter<'_>,
    ) -> Result<bool, StopReason> {
        let k = self.vars.len();
        let slot = self.row_slot(x, a, meter)?;
        let mut lb = ga;
        let (src, dst) = {
            let (lo, hi) = self.levels.split_at_mut(depth + 1);
            (&lo[depth], &mut hi[0])
        };
        for y in 0..k {
            let (off, nw) = (self.dom_offset[y], self.words[y]);
            if self.assigned[y] {
                continue;
            }
            if !self.adjacent[x][y] {
                dst[off..off + nw].copy_from_slice(&src[off..off + nw]);
            } else {
                let rows = &mut self.rows[x];
                let base = slot * rows.words + rows.offset[y];
                let known = &mut rows.known[base..base + nw];
                let compat = &mut rows.compat[base..base + nw];
                let unknown = &mut self.scratch[..nw];
                let mut todo = 0u64;
                for w in 0..nw {
                    unknown[w] = src[off + w] & !known[w];
                    todo += u64::from(unknown[w].count_ones());
                }
                if todo > 0 {
                    // One step per pair decided, so cancellation stays prompt on huge rows.
                    for _ in 0..todo.div_ceil(64) {
                        meter.step()?;
                    }
                    self.stats.compat_checks +=
                        self.sep.fill_row(self.vars[x], a, self.vars[y], unknown, compat);
                    for w in 0..nw {
                        known[w] |= unknown[w];
                    }
                }
                let mut any = false;
                for w in 0..nw {
                    let out = src[off + w] & compat[w];
                    dst[off + w] = out;
                    any |= out != 0;
                }
                if !any {
                    return Ok(false);
                }
            }
            let dom = &dst[off..off + nw];
            let first = dom.iter().position(|&w| w != 0);
            match first {
                None => return Ok(false),
                Some(w) => {
                    let b = w * 64 + dom[w].trailing_zeros() as usize;
                    lb += self.sep.set(self.vars[y]).cost_g[b];
                }
            }
            if lb >= ub {
                return Ok(false);
            }
        }
        Ok(lb < ub)
    }

    fn row_slot(&mut self, x: usize, a: usize, meter: &mut Meter<'_>) -> Result<usize, StopReason> {
        let rows = &mut self.rows[x];
        if let Some(&s) = rows.slot.get(&(a as u32)) {
            return Ok(s as usize);
        }
        let s = rows.slot.len();
        rows.slot.insert(a as u32, s as u32);
        rows.known.resize(rows.known.len() + rows.words, 0);
        rows.compat.resize(rows.compat.len() + rows.words, 0);
        self.memo_bytes += rows.words * 16 + 16;
        let levels = self.levels.len() * self.level_words * 8;
        self.stats.peak_bytes = self.stats.peak_bytes.max(self.memo_bytes + levels);
        meter.memory(self.memo_bytes + levels)?;
        let _ = self.lens[x];
        Ok(s)
    }
}
