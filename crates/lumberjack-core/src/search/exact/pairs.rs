//! The lower bound of the exact search at a node: what the unassigned aircraft cost at least.
//!
//! - **Unary term.** Every unassigned aircraft costs at least its cheapest trajectory still in
//!   its domain (`mins`).
//! - **Pair term.** Over *disjoint* pairs of unassigned neighbours, taken greedily in the
//!   root's dearest-first order, the bound adds what the pair's cheapest *compatible* pair of
//!   values costs beyond their two minima. In a dense conflict the cheapest values clash, and
//!   this is what makes the bound bite. Each aircraft may be in one matched pair at most,
//!   whatever the cluster's size (the aircraft used so far are a bitset over the cluster):
//!   counting one twice would make the bound inadmissible.
//! - **Reuse.** A pair's answer is cached per depth, with the pair of values achieving it (its
//!   witness); a child reuses its parent's answer while both witness values survive.
//!
//! This module reads the domains and fills rows through [`RowMemo`]; it does not branch.

use super::domains::Domains;
use super::rows::RowMemo;
use crate::search::{Meter, StopReason};

/// A pair's cheapest compatible pair of values at one node.
#[derive(Debug, Clone, Copy)]
struct PairValue {
    /// The node it was computed for (see [`PairBound::enter`]).
    stamp: u64,
    value: i64,
    /// The pair of values achieving `value`, when exact (not capped).
    witness: Option<(u32, u32)>,
}

/// A cache entry that no node matches.
const STALE: PairValue = PairValue {
    stamp: u64::MAX,
    value: 0,
    witness: None,
};

/// The stamp of a depth no node has entered yet; never a node's.
const NO_NODE: u64 = u64::MAX - 1;

/// The unary and pair terms of the bound, with the pair term's cache.
pub(super) struct PairBound {
    /// Per unassigned aircraft, its cheapest value at the current node; the search sets it
    /// before it asks for the pair term.
    pub(super) mins: Vec<i64>,
    /// Neighbours whose cheapest compatible pair of values in the root domains costs more
    /// than their two minima, dearest extra first: the order in which pairs are matched.
    pairs: Vec<(usize, usize)>,
    /// `cache[depth][p]`: `pairs[p]`'s value in that depth's domains, for the node stamped.
    cache: Vec<Vec<PairValue>>,
    /// `stamp[depth]`: the node currently open at that depth.
    stamp: Vec<u64>,
    /// `matched[depth]`: the pairs matched at the node open at that depth, with their extra.
    matched: Vec<Vec<(usize, i64)>>,
    /// The aircraft of the pairs matched so far at the current node: one bit per aircraft of
    /// the cluster.
    used: Vec<u64>,
}

impl PairBound {
    /// No pair yet, for a cluster of `k` aircraft: see [`Self::root`].
    pub(super) fn new(k: usize) -> Self {
        Self {
            mins: vec![0; k],
            pairs: Vec::new(),
            cache: Vec::new(),
            stamp: vec![NO_NODE; k + 1],
            matched: vec![Vec::new(); k + 1],
            used: vec![0; k.div_ceil(64)],
        }
    }

    /// Orders the pairs of neighbours by how much their cheapest compatible pair of values in
    /// the root domains costs beyond their two minima, and keeps those where it costs more.
    /// Values are capped at `ub`: a pair that cannot fit below it prunes the root.
    pub(super) fn root(
        &mut self,
        adjacent: &[Vec<bool>],
        ub: i64,
        dom: &Domains<'_>,
        rows: &mut RowMemo<'_, '_>,
        meter: &mut Meter<'_>,
    ) -> Result<(), StopReason> {
        let k = self.mins.len();
        for y in 0..k {
            self.mins[y] = dom.min_cost(0, y).unwrap_or(i64::MAX / 4);
        }
        self.pairs = (0..k)
            .flat_map(|y| ((y + 1)..k).map(move |z| (y, z)))
            .filter(|&(y, z)| adjacent[y][z])
            .collect();
        self.clear_cache();
        let mut ranked = Vec::with_capacity(self.pairs.len());
        for p in 0..self.pairs.len() {
            let (y, z) = self.pairs[p];
            let extra = self.value(0, p, ub, dom, rows, meter)? - self.mins[y] - self.mins[z];
            if extra > 0 {
                ranked.push((y, z, extra));
            }
        }
        ranked.sort_by_key(|&(y, z, extra)| (std::cmp::Reverse(extra), y, z));
        self.pairs = ranked.into_iter().map(|(y, z, _)| (y, z)).collect();
        self.clear_cache();
        Ok(())
    }

    /// Forgets every cached value (the pair list changed).
    fn clear_cache(&mut self) {
        self.cache = vec![vec![STALE; self.pairs.len()]; self.stamp.len()];
        self.stamp.fill(NO_NODE);
    }

    /// A new node opens at `depth`, uniquely numbered `stamp`: its cached values start over.
    #[inline]
    pub(super) fn enter(&mut self, depth: usize, stamp: u64) {
        self.stamp[depth] = stamp;
    }

    /// The pair term at the node open at `depth`: over disjoint pairs of unassigned aircraft,
    /// what their cheapest compatible pair in the current domains costs beyond their two
    /// current minima. `None` when the term alone reaches `room` (the node cannot beat the
    /// bound).
    pub(super) fn term(
        &mut self,
        depth: usize,
        room: i64,
        assigned: &[bool],
        dom: &Domains<'_>,
        rows: &mut RowMemo<'_, '_>,
        meter: &mut Meter<'_>,
    ) -> Result<Option<i64>, StopReason> {
        if room <= 0 {
            return Ok(None);
        }
        self.used.fill(0);
        let mut bonus = 0;
        let mut matched = std::mem::take(&mut self.matched[depth]);
        matched.clear();
        for p in 0..self.pairs.len() {
            let (y, z) = self.pairs[p];
            if assigned[y] || assigned[z] || self.is_used(y) || self.is_used(z) {
                continue;
            }
            let base = self.mins[y] + self.mins[z];
            let extra = self.value(depth, p, base + room - bonus, dom, rows, meter)? - base;
            if extra > 0 {
                bonus += extra;
                self.mark_used(y);
                self.mark_used(z);
                matched.push((p, extra));
                if bonus >= room {
                    break;
                }
            }
        }
        self.matched[depth] = matched;
        Ok((bonus < room).then_some(bonus))
    }

    #[inline]
    fn is_used(&self, y: usize) -> bool {
        self.used[y / 64] >> (y % 64) & 1 == 1
    }

    #[inline]
    fn mark_used(&mut self, y: usize) {
        self.used[y / 64] |= 1 << (y % 64);
    }

    /// The pairs in the order they are matched in.
    #[cfg(test)]
    pub(super) fn order(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// The pairs matched at the node open at `depth`.
    #[cfg(test)]
    pub(super) fn matched_pairs(&self, depth: usize) -> Vec<(usize, usize)> {
        self.matched[depth]
            .iter()
            .map(|&(p, _)| self.pairs[p])
            .collect()
    }

    /// What the pairs matched at `depth` that contain `x` add to the bound: the part of the
    /// term that no longer holds once `x` is assigned.
    #[inline]
    pub(super) fn extra_of(&self, depth: usize, x: usize) -> i64 {
        self.matched[depth]
            .iter()
            .filter(|&&(p, _)| self.pairs[p].0 == x || self.pairs[p].1 == x)
            .map(|&(_, e)| e)
            .sum()
    }

    /// The cheapest compatible pair of values of `pairs[p]` in the domains at `depth`, or
    /// `cap` if it is at least that. Reuses this node's answer, or the parent's when its
    /// witness survives.
    fn value(
        &mut self,
        depth: usize,
        p: usize,
        cap: i64,
        dom: &Domains<'_>,
        rows: &mut RowMemo<'_, '_>,
        meter: &mut Meter<'_>,
    ) -> Result<i64, StopReason> {
        let stamp = self.stamp[depth];
        let here = self.cache[depth][p];
        if here.stamp == stamp {
            return Ok(here.value.min(cap));
        }
        if depth > 0 {
            let parent = self.cache[depth - 1][p];
            let (y, z) = self.pairs[p];
            if parent.stamp == self.stamp[depth - 1] {
                if let Some((b, c)) = parent.witness {
                    if dom.has(depth, y, b as usize) && dom.has(depth, z, c as usize) {
                        self.cache[depth][p] = PairValue { stamp, ..parent };
                        return Ok(parent.value.min(cap));
                    }
                }
            }
        }
        let (value, witness) = self.scan(depth, p, cap, dom, rows, meter)?;
        self.cache[depth][p] = PairValue {
            stamp,
            value,
            witness,
        };
        Ok(value)
    }

    /// Searches `pairs[p]`'s cheapest compatible pair of values at `depth` below `cap`: the
    /// values of `y` cheapest first, each against the first compatible value of `z`.
    fn scan(
        &self,
        depth: usize,
        p: usize,
        cap: i64,
        dom: &Domains<'_>,
        rows: &mut RowMemo<'_, '_>,
        meter: &mut Meter<'_>,
    ) -> Result<(i64, Option<(u32, u32)>), StopReason> {
        let (y, z) = self.pairs[p];
        let min_z = self.mins[z];
        let mut best = cap;
        let mut witness = None;
        let dom_z = dom.dom(depth, z);
        'values: for w in 0..dom.hi(depth, y) {
            let mut word = dom.word(depth, y, w);
            while word != 0 {
                let b = w * 64 + word.trailing_zeros() as usize;
                word &= word - 1;
                let cy = dom.cost(y, b);
                if cy + min_z >= best {
                    break 'values;
                }
                let base = rows.ensure(y, b, z, dom_z, meter)?;
                let compat = rows.compat(y, base, dom_z.len());
                let first = dom_z
                    .iter()
                    .zip(compat)
                    .enumerate()
                    .find_map(|(v, (d, c))| {
                        let both = d & c;
                        (both != 0).then(|| v * 64 + both.trailing_zeros() as usize)
                    });
                if let Some(c) = first {
                    let total = cy + dom.cost(z, c);
                    if total < best {
                        best = total;
                        witness = Some((b as u32, c as u32));
                    }
                }
            }
        }
        Ok((best, witness))
    }
}
