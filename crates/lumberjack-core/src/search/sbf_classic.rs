//! The paper's "smart brute force" (Algorithm 1, `MinCostMaxClique`) as published: each
//! aircraft's trajectories sorted by cost; partial tuples in a binary min-heap by cost; the
//! cheapest is extracted, and if its newest element is compatible with the others
//! ("legal"), either it is complete (the optimum, since every tuple in the heap costs at
//! least as much) or it is extended by the next aircraft's cheapest trajectory; in any case
//! its newest element is replaced by the next one. Compatibility is checked only when a tuple
//! is extracted, and memoised.
//!
//! Costs are taken relative to each aircraft's cheapest trajectory, as the paper's are (its
//! costs are extra fuel, Table 2's last column): the order of solutions is the same, and only
//! then is a partial tuple's cost a lower bound of its completions, which is what makes the
//! first complete tuple extracted the optimum.
//!
//! Kept as the baseline the faster search is measured against. The only addition is an
//! optional strict upper bound (tuples that cost at least that much are never inserted), which
//! the paper's own anytime loop uses.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use super::{Meter, Outcome, SearchStats, Solution};
use crate::separation::Separation;

#[derive(Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Entry {
    /// Min-heap on cost, then first in, first out, so that runs are deterministic.
    key: Reverse<(i64, u64)>,
    tab: Box<[u32]>,
}

/// Bytes one heap entry holds, for the memory budget.
fn entry_bytes(n: usize) -> usize {
    std::mem::size_of::<Entry>() + 4 * n + 16
}

/// The open list: partial tuples by cost, first in first out, below the strict bound.
struct Open {
    heap: BinaryHeap<Entry>,
    seq: u64,
    bound: i64,
}

impl Open {
    fn push(&mut self, cost: i64, tab: Box<[u32]>) {
        if cost < self.bound {
            self.heap.push(Entry {
                key: Reverse((cost, self.seq)),
                tab,
            });
            self.seq += 1;
        }
    }
}

pub fn sbf_classic(sep: &Separation<'_>, ub: Option<i64>, meter: &mut Meter<'_>) -> Outcome {
    let n = sep.aircraft();
    let mut stats = SearchStats::default();
    let finished = |best, stats| Outcome {
        best,
        stopped: None,
        stats,
    };
    if n == 0 || (0..n).any(|i| sep.set(i).is_empty()) {
        return finished(None, stats);
    }
    let base: Vec<i64> = (0..n).map(|i| sep.set(i).cost_g[0]).collect();
    let offset: i64 = base.iter().sum();
    let cost_of = |i: usize, v: usize| sep.set(i).cost_g[v] - base[i];
    let mut memo: HashMap<u64, bool> = HashMap::new();
    let mut open = Open {
        heap: BinaryHeap::new(),
        seq: 0,
        bound: ub.map_or(i64::MAX, |u| u.saturating_sub(offset)),
    };
    // The tuple holds one trajectory of aircraft 0; `tab.len() - 1` is the paper's `index`.
    open.push(cost_of(0, 0), vec![0u32].into_boxed_slice());
    while let Some(Entry {
        key: Reverse((cost, _)),
        tab,
    }) = open.heap.pop()
    {
        stats.nodes += 1;
        let bytes = open.heap.len() * entry_bytes(n) + memo.len() * 32;
        stats.peak_bytes = stats.peak_bytes.max(bytes);
        if let Err(r) = meter.step().and_then(|_| meter.memory(bytes)) {
            return Outcome {
                best: None,
                stopped: Some(r),
                stats,
            };
        }
        let index = tab.len() - 1;
        let value = tab[index] as usize;
        if is_legal(sep, &tab, &mut memo, &mut stats) {
            if index + 1 == n {
                let sol = Solution {
                    choice: tab.iter().map(|&v| v as usize).collect(),
                    cost_g: cost + offset,
                };
                return finished(Some(sol), stats);
            }
            let mut ext = Vec::with_capacity(index + 2);
            ext.extend_from_slice(&tab);
            ext.push(0);
            open.push(cost + cost_of(index + 1, 0), ext.into_boxed_slice());
        }
        if value + 1 < sep.set(index).len() {
            let next_cost = cost - cost_of(index, value) + cost_of(index, value + 1);
            let mut next = tab;
            next[index] += 1;
            open.push(next_cost, next);
        }
    }
    finished(None, stats)
}

/// Whether the tuple's newest element is compatible with every other (memoised).
fn is_legal(
    sep: &Separation<'_>,
    tab: &[u32],
    memo: &mut HashMap<u64, bool>,
    stats: &mut SearchStats,
) -> bool {
    let index = tab.len() - 1;
    let value = tab[index] as usize;
    (0..index).all(|k| {
        if !sep.interacts(k, index) {
            return true;
        }
        // Trajectory indices fit in 24 bits (sets stay far below 16 million), aircraft
        // indices in 8.
        let key =
            ((k as u64) << 56) | ((tab[k] as u64) << 32) | ((index as u64) << 24) | value as u64;
        *memo.entry(key).or_insert_with(|| {
            stats.compat_checks += 1;
            sep.compatible(k, tab[k] as usize, index, value)
        })
    })
}
