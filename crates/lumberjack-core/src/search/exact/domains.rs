//! The depth store of the exact search: for every depth of the tree, the domain of every
//! aircraft of one cluster, as a bitset over its cost-sorted trajectories.
//!
//! Depth `d` holds the domains at the node currently open at depth `d`; a child writes
//! depth `d + 1` only, so backtracking costs nothing. Because trajectories are sorted by cost
//! and domains are cut by the bound, only a prefix of each bitset can be non-zero: `hi`
//! remembers how many words, and every loop stops there.
//!
//! Plain bit manipulation: this module may not touch the compatibility oracle or the budget.

/// Per depth, per aircraft, the bitset of the trajectories still in its domain.
pub(super) struct Domains<'s> {
    /// Per aircraft, its trajectories' costs in grams, ascending.
    costs: Vec<&'s [i64]>,
    /// Per aircraft, the words of a full bitset of its trajectories.
    words: Vec<usize>,
    /// Per aircraft, where its domain starts within a depth.
    offset: Vec<usize>,
    /// `by_depth[depth]`: every aircraft's domain at that depth, end to end.
    by_depth: Vec<Vec<u64>>,
    /// `hi[depth][x]`: the words of `x`'s domain at that depth that may be non-zero.
    hi: Vec<Vec<usize>>,
}

impl<'s> Domains<'s> {
    /// Empty domains for aircraft whose cost arrays (ascending) are `costs`, one depth per
    /// depth from the root to the leaves.
    pub(super) fn new(costs: Vec<&'s [i64]>) -> Self {
        let k = costs.len();
        let words: Vec<usize> = costs.iter().map(|c| c.len().div_ceil(64)).collect();
        let offset = words
            .iter()
            .scan(0, |acc, w| {
                let start = *acc;
                *acc += w;
                Some(start)
            })
            .collect();
        let depth_words = words.iter().sum();
        Self {
            costs,
            words,
            offset,
            by_depth: vec![vec![0; depth_words]; k + 1],
            hi: vec![vec![0; k]; k + 1],
        }
    }

    /// The aircraft's trajectories' costs, ascending.
    #[inline]
    pub(super) fn costs(&self, x: usize) -> &'s [i64] {
        self.costs[x]
    }

    #[inline]
    pub(super) fn cost(&self, x: usize, a: usize) -> i64 {
        self.costs[x][a]
    }

    /// Words of a full bitset of `x`'s trajectories.
    pub(super) fn words(&self, x: usize) -> usize {
        self.words[x]
    }

    /// Bytes held by the by_depth.
    pub(super) fn bytes(&self) -> usize {
        self.by_depth.len() * self.by_depth.first().map_or(0, Vec::len) * 8
    }

    /// Sets `x`'s root domain to its `len` cheapest trajectories.
    pub(super) fn set_root(&mut self, x: usize, len: usize) {
        let off = self.offset[x];
        let dom = &mut self.by_depth[0][off..off + self.words[x]];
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

    /// `x`'s domain at `depth`, up to its last possibly non-zero word.
    #[inline]
    pub(super) fn dom(&self, depth: usize, x: usize) -> &[u64] {
        let off = self.offset[x];
        &self.by_depth[depth][off..off + self.hi[depth][x]]
    }

    /// Word `w` of `x`'s domain at `depth`; `w` below [`Self::hi`].
    #[inline]
    pub(super) fn word(&self, depth: usize, x: usize, w: usize) -> u64 {
        self.by_depth[depth][self.offset[x] + w]
    }

    /// The words of `x`'s domain at `depth` that may be non-zero.
    #[inline]
    pub(super) fn hi(&self, depth: usize, x: usize) -> usize {
        self.hi[depth][x]
    }

    /// True when trajectory `v` is in `x`'s domain at `depth`.
    #[inline]
    pub(super) fn has(&self, depth: usize, x: usize, v: usize) -> bool {
        let w = v / 64;
        w < self.hi[depth][x] && self.word(depth, x, w) >> (v % 64) & 1 == 1
    }

    /// The cost of the cheapest trajectory in `x`'s domain at `depth`: its first set bit.
    #[inline]
    pub(super) fn min_cost(&self, depth: usize, x: usize) -> Option<i64> {
        let dom = self.dom(depth, x);
        dom.iter()
            .position(|&w| w != 0)
            .map(|w| self.costs[x][w * 64 + dom[w].trailing_zeros() as usize])
    }

    /// How many trajectories `x`'s domain at `depth` holds.
    #[inline]
    pub(super) fn count(&self, depth: usize, x: usize) -> u64 {
        self.dom(depth, x)
            .iter()
            .map(|w| u64::from(w.count_ones()))
            .sum()
    }

    /// Copies `y`'s domain from `depth` to `depth + 1`, cut to its `len` cheapest trajectories.
    #[inline]
    pub(super) fn cut_into_child(&mut self, depth: usize, y: usize, len: usize) {
        let off = self.offset[y];
        let nw = self.hi[depth][y].min(len.div_ceil(64));
        let (lo, hi) = self.by_depth.split_at_mut(depth + 1);
        let (src, dst) = (&lo[depth][off..off + nw], &mut hi[0][off..off + nw]);
        dst.copy_from_slice(src);
        if nw > 0 && len < nw * 64 {
            dst[nw - 1] &= (1u64 << (len % 64)) - 1;
        }
        self.hi[depth + 1][y] = nw;
    }

    /// `x`'s domain at `depth`, to be narrowed in place.
    #[inline]
    pub(super) fn dom_mut(&mut self, depth: usize, x: usize) -> &mut [u64] {
        let off = self.offset[x];
        &mut self.by_depth[depth][off..off + self.hi[depth][x]]
    }
}

/// Number of values of a cost-sorted domain that cost less than `slack`.
#[inline]
pub(super) fn below(costs: &[i64], slack: i64) -> usize {
    costs.partition_point(|&c| c < slack)
}
