//! The memoised compatibility rows of the exact search: for a value `a` of aircraft `x`, one
//! bitset per neighbour `y` saying which of `y`'s trajectories keep the minimum with it.
//!
//! A row is filled lazily, only for the trajectories of `y` that are in the domain when it is
//! needed, and remembered (a `known` and a `compatible` bitset), so the predicate runs once
//! per pair at most and only where the search looks: the paper's laziness, kept. Rows are
//! the search's memory: each new one is charged to the budget, which may refuse it.
//!
//! This module calls the oracle ([`Separation::fill_row`]) and the meter; it knows nothing of
//! the tree.

use crate::search::{Meter, StopReason};
use crate::separation::Separation;

/// The rows of one aircraft's values against its neighbours.
struct Rows {
    /// Slot of each value, `u32::MAX` until first used (a dense index: hashing cost more).
    slot: Vec<u32>,
    slots: usize,
    /// Words per slot.
    words: usize,
    /// Per aircraft, the offset of its part of a slot (`usize::MAX` when not a neighbour).
    offset: Vec<usize>,
    known: Vec<u64>,
    compat: Vec<u64>,
}

/// Every row of one cluster, with what they cost in checks and bytes.
pub(super) struct RowMemo<'s, 'a> {
    sep: &'s Separation<'a>,
    /// The cluster's aircraft, as the oracle numbers them.
    vars: Vec<usize>,
    rows: Vec<Rows>,
    /// The unknown bits of the row being filled.
    scratch: Vec<u64>,
    /// Bytes held besides the rows (the domains by depth), for the memory budget.
    fixed_bytes: usize,
    memo_bytes: usize,
    /// Calls of the compatibility predicate.
    pub(super) compat_checks: u64,
    /// The most bytes held at once, rows and domains by depth.
    pub(super) peak_bytes: usize,
}

impl<'s, 'a> RowMemo<'s, 'a> {
    /// No row known yet. `vars` are the cluster's aircraft, `adjacent[x][y]` says whether
    /// `x` and `y` may conflict, `words[y]` is the size of a full bitset of `y`'s
    /// trajectories, and `fixed_bytes` what the search holds besides the rows.
    pub(super) fn new(
        sep: &'s Separation<'a>,
        vars: Vec<usize>,
        adjacent: &[Vec<bool>],
        words: &[usize],
        fixed_bytes: usize,
    ) -> Self {
        let k = vars.len();
        let rows = (0..k)
            .map(|x| {
                let mut offset = vec![usize::MAX; k];
                let mut w = 0;
                for y in (0..k).filter(|&y| adjacent[x][y]) {
                    offset[y] = w;
                    w += words[y];
                }
                Rows {
                    slot: vec![u32::MAX; sep.set(vars[x]).len()],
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
            rows,
            scratch: vec![0; words.iter().copied().max().unwrap_or(0)],
            fixed_bytes,
            memo_bytes: 0,
            compat_checks: 0,
            peak_bytes: 0,
        }
    }

    /// Makes sure the row of `x = a` into `y` is known for every value set in `mask` (a
    /// prefix of `y`'s domain); returns where that part of the row starts, for
    /// [`Self::compat`].
    pub(super) fn ensure(
        &mut self,
        x: usize,
        a: usize,
        y: usize,
        mask: &[u64],
        meter: &mut Meter<'_>,
    ) -> Result<usize, StopReason> {
        let slot = self.slot(x, a, meter)?;
        let nw = mask.len();
        let rows = &mut self.rows[x];
        let base = slot * rows.words + rows.offset[y];
        let known = &mut rows.known[base..base + nw];
        let unknown = &mut self.scratch[..nw];
        let mut todo = 0u64;
        for ((u, d), k) in unknown.iter_mut().zip(mask).zip(known.iter()) {
            *u = d & !k;
            todo += u64::from(u.count_ones());
        }
        if todo > 0 {
            // One step per 64 pairs decided, so cancellation stays prompt on big rows.
            for _ in 0..todo.div_ceil(64) {
                meter.step()?;
            }
            self.compat_checks += self.sep.fill_row(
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

    /// The first `nw` words of a row part that [`Self::ensure`] made known, from `base`.
    #[inline]
    pub(super) fn compat(&self, x: usize, base: usize, nw: usize) -> &[u64] {
        &self.rows[x].compat[base..base + nw]
    }

    /// The slot of `x = a`, allocated (and charged to the memory budget) on first use.
    fn slot(&mut self, x: usize, a: usize, meter: &mut Meter<'_>) -> Result<usize, StopReason> {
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
        let held = self.memo_bytes + self.fixed_bytes;
        self.peak_bytes = self.peak_bytes.max(held);
        meter.memory(held)?;
        Ok(s)
    }
}
