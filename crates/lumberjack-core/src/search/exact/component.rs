//! The branch and bound over one cluster of aircraft (a connected component of the
//! interaction graph).
//!
//! Depth-first: at each node the aircraft to branch on is chosen by dom/wdeg, its values are
//! tried cheapest first, and the loop stops at the first value that cannot beat the bound.
//! Assigning a value forward-checks: each neighbour's domain is first cut to the values that
//! could still beat the bound given everyone else's cheapest, then ANDed with the memoised
//! compatibility row. The bound a cluster must beat is the lower of the shared bound (less
//! what the other clusters cost at least) and the cluster's own best so far, so that a
//! cluster that does not stream full solutions still prunes with what it has found.
//!
//! This module owns the tree; the domains, rows and the bound's terms are its parts
//! ([`Domains`], [`RowMemo`], [`PairBound`]).

use std::sync::atomic::{AtomicBool, Ordering};

use super::domains::{below, Domains};
use super::pairs::PairBound;
use super::rows::RowMemo;
use super::SharedBound;
use crate::search::{Meter, SearchStats, StopReason};
use crate::separation::Separation;

/// A cluster's solution: one value per aircraft of the cluster, and its cost.
pub(super) type Found = (Vec<usize>, i64);

/// How a cluster's search ended: its best below the bound (none when nothing beats it), or
/// why it stopped, with the best found until then.
pub(super) type ComponentResult = Result<Option<Found>, (StopReason, Option<Found>)>;

/// What a cluster's search answers to from outside.
pub(super) struct Limit<'b> {
    /// The bound shared with the other searches: full solutions must be strictly cheaper.
    pub(super) shared: &'b SharedBound,
    /// What the other clusters cost at least, subtracted from the shared bound.
    pub(super) others: i64,
    /// Raised when a sibling worker panicked: stop, the panic is the answer.
    pub(super) halt: Option<&'b AtomicBool>,
}

/// How often (in nodes) the search looks at [`Limit::halt`].
const HALT_POLL_NODES: u64 = 1024;

/// dom/wdeg weights: how often the constraint between two aircraft wiped a domain out.
struct Weights {
    k: usize,
    weight: Vec<u64>,
}

impl Weights {
    fn new(k: usize) -> Self {
        Self {
            k,
            weight: vec![1; k * k],
        }
    }

    /// The constraint between `x` and `y` just wiped a domain out.
    #[inline]
    fn bump(&mut self, x: usize, y: usize) {
        self.weight[x * self.k + y] += 1;
        self.weight[y * self.k + x] += 1;
    }

    /// `y`'s weighted degree among the unassigned aircraft (plus one, so never zero).
    #[inline]
    fn wdeg(&self, y: usize, assigned: &[bool]) -> u64 {
        let row = &self.weight[y * self.k..(y + 1) * self.k];
        row.iter()
            .zip(assigned)
            .enumerate()
            .filter(|&(z, (_, &done))| z != y && !done)
            .map(|(_, (&w, _))| w)
            .sum::<u64>()
            + 1
    }
}

/// A parallel worker's share of the root's values.
#[derive(Clone, Copy)]
pub(super) struct Share {
    /// The worker explores the root values whose rank modulo `count` is `index`.
    pub(super) index: usize,
    pub(super) count: usize,
    /// The bound the root's domains are cut with, the same for every worker (the shared
    /// bound before they start): then all of them branch on the same aircraft at the root
    /// and rank the same values, however far the shared bound has dropped when each starts.
    pub(super) root_ub: i64,
}

/// The aircraft a node branches on, and what the bound says about its values.
#[derive(Clone, Copy)]
struct Branch {
    x: usize,
    /// The unary term of the bound over the other unassigned aircraft.
    others_lb: i64,
    /// The pair term of the bound without the pairs that contain `x`.
    bonus: i64,
}

/// The search over one cluster.
pub(super) struct Component<'s, 'a> {
    /// Per aircraft, the trajectories its root domain may keep at most (the others being
    /// incompatible with aircraft held outside the cluster); `None`: all.
    root_masks: Option<Vec<Vec<u64>>>,
    /// Whether the bound has its pair term (the restricted searches of a few aircraft go
    /// without: its root scan over large domains costs more than their whole tree).
    pair_term: bool,
    /// The bound at the root once computed, `None` when the root cannot beat the limit: no
    /// solution below the limit costs less.
    root_lb: Option<i64>,
    dom: Domains<'s>,
    rows: RowMemo<'s, 'a>,
    bound: PairBound,
    weights: Weights,
    adjacent: Vec<Vec<bool>>,
    assigned: Vec<bool>,
    /// The value of each assigned aircraft.
    values: Vec<usize>,
    /// The cluster's best solution so far, and its cost (`i64::MAX` until there is one).
    best: Option<Found>,
    best_cost: i64,
    /// A parallel worker's share of the root; `None` explores the whole root.
    share: Option<Share>,
    nodes: u64,
}

impl<'s, 'a> Component<'s, 'a> {
    /// The search over the aircraft `vars` (as `sep` numbers them).
    pub(super) fn new(sep: &'s Separation<'a>, vars: Vec<usize>) -> Self {
        let k = vars.len();
        let dom = Domains::new(vars.iter().map(|&v| sep.set(v).cost_g.as_slice()).collect());
        let adjacent: Vec<Vec<bool>> = (0..k)
            .map(|x| {
                (0..k)
                    .map(|y| x != y && sep.interacts(vars[x], vars[y]))
                    .collect()
            })
            .collect();
        let words: Vec<usize> = (0..k).map(|x| dom.words(x)).collect();
        let rows = RowMemo::new(sep, vars, &adjacent, &words, dom.bytes());
        Self {
            root_masks: None,
            pair_term: true,
            root_lb: None,
            dom,
            rows,
            bound: PairBound::new(k),
            weights: Weights::new(k),
            adjacent,
            assigned: vec![false; k],
            values: vec![0; k],
            best: None,
            best_cost: i64::MAX,
            share: None,
            nodes: 0,
        }
    }

    /// Explores only `share` of the root's values.
    pub(super) fn with_share(mut self, share: Share) -> Self {
        self.share = Some(share);
        self
    }

    /// Keeps in each aircraft's root domain only the trajectories set in its mask (words of
    /// its cost-sorted set; past the mask, none).
    pub(super) fn with_root_masks(mut self, masks: Vec<Vec<u64>>) -> Self {
        self.root_masks = Some(masks);
        self
    }

    /// Bounds with the unary term only.
    pub(super) fn without_pair_term(mut self) -> Self {
        self.pair_term = false;
        self
    }

    /// Searches the cluster's cheapest solution below the limit, calling `report` with each
    /// improvement (values in the order of `vars`, and the cluster's cost).
    pub(super) fn run(
        &mut self,
        limit: &Limit<'_>,
        meter: &mut Meter<'_>,
        report: &mut dyn FnMut(&[usize], i64),
    ) -> ComponentResult {
        self.run_with_root(limit, meter, &mut |_| {}, report)
    }

    /// [`Self::run`], calling `on_root` with the root's lower bound (plus `limit.others`) as
    /// soon as it is known, before the tree is searched.
    pub(super) fn run_with_root(
        &mut self,
        limit: &Limit<'_>,
        meter: &mut Meter<'_>,
        on_root: &mut dyn FnMut(i64),
        report: &mut dyn FnMut(&[usize], i64),
    ) -> ComponentResult {
        let lb = self.root_bound(limit, meter).map_err(|r| (r, None))?;
        on_root(lb.saturating_add(limit.others));
        if self.root_lb.is_none() {
            // The root cannot beat the bound: nothing to search.
            return Ok(None);
        }
        self.dfs(0, 0, limit, meter, report)
            .map_err(|r| (r, self.best.clone()))?;
        Ok(self.best.take())
    }

    /// The lower bound at the root (the unary term and the pair term over disjoint pairs),
    /// capped at the bound: every solution of the cluster below the limit costs at least
    /// this. It leaves the root ready for the search; [`Self::root_lb`] stays `None` when
    /// the root cannot beat the bound.
    pub(super) fn root_bound(
        &mut self,
        limit: &Limit<'_>,
        meter: &mut Meter<'_>,
    ) -> Result<i64, StopReason> {
        let ub = self.ub(limit);
        if !self.root(limit, meter)? {
            return Ok(ub);
        }
        // A stamp of its own, so that the search's first node computes its terms afresh.
        self.nodes += 1;
        let lb = match self.choose(0) {
            None => None,
            Some((_, rest_lb)) => {
                self.bound.enter(0, self.nodes);
                let term = self.bound.term(
                    0,
                    ub - rest_lb,
                    &self.assigned,
                    &self.dom,
                    &mut self.rows,
                    meter,
                )?;
                term.map(|bonus| rest_lb + bonus)
            }
        };
        self.root_lb = lb.filter(|&lb| lb < ub);
        Ok(self.root_lb.unwrap_or(ub))
    }

    /// What the search has counted so far.
    pub(super) fn stats(&self) -> SearchStats {
        SearchStats {
            nodes: self.nodes,
            compat_checks: self.rows.compat_checks,
            peak_bytes: self.rows.peak_bytes,
        }
    }

    /// Level 0 (every trajectory that could still beat the bound on its own) and the pair
    /// term's order; false when even the cheapest values cannot beat the bound. A parallel
    /// worker cuts with its share's `root_ub`, so that all workers have the same root.
    fn root(&mut self, limit: &Limit<'_>, meter: &mut Meter<'_>) -> Result<bool, StopReason> {
        let k = self.assigned.len();
        // Parallel workers cut the root alike, whatever the shared bound is by now.
        let ub = self.share.map_or_else(|| self.ub(limit), |s| s.root_ub);
        let lb_all: i64 = (0..k).map(|x| self.dom.cost(x, 0)).sum();
        if lb_all >= ub {
            return Ok(false);
        }
        for x in 0..k {
            let costs = self.dom.costs(x);
            self.dom.set_root(x, below(costs, ub - (lb_all - costs[0])));
        }
        self.restrict_root();
        if self.pair_term {
            self.bound
                .root(&self.adjacent, ub, &self.dom, &mut self.rows, meter)?;
        }
        Ok(true)
    }

    /// ANDs the root masks into the root domains.
    fn restrict_root(&mut self) {
        let Some(masks) = &self.root_masks else {
            return;
        };
        for (x, mask) in masks.iter().enumerate() {
            let dom = self.dom.dom_mut(0, x);
            for (w, d) in dom.iter_mut().enumerate() {
                *d &= mask.get(w).copied().unwrap_or(0);
            }
        }
    }

    /// What a solution of this cluster must cost less than.
    #[inline]
    fn ub(&self, limit: &Limit<'_>) -> i64 {
        limit
            .shared
            .get()
            .saturating_sub(limit.others)
            .min(self.best_cost)
    }

    /// One node at `depth`, the assigned aircraft costing `g`: a leaf records and reports a
    /// solution that beats the bound; an inner node branches on one aircraft.
    fn dfs(
        &mut self,
        depth: usize,
        g: i64,
        limit: &Limit<'_>,
        meter: &mut Meter<'_>,
        report: &mut dyn FnMut(&[usize], i64),
    ) -> Result<(), StopReason> {
        self.nodes += 1;
        meter.step()?;
        if self.nodes.is_multiple_of(HALT_POLL_NODES)
            && limit.halt.is_some_and(|h| h.load(Ordering::Relaxed))
        {
            return Err(StopReason::Cancelled);
        }
        if depth == self.assigned.len() {
            if g < self.ub(limit) {
                self.best = Some((self.values.clone(), g));
                self.best_cost = g;
                report(&self.values, g);
            }
            return Ok(());
        }
        let Some(branch) = self.branch_at(depth, g, limit, meter)? else {
            return Ok(());
        };
        self.assigned[branch.x] = true;
        let result = self.try_values(depth, g, branch, limit, meter, report);
        self.assigned[branch.x] = false;
        result
    }

    /// Chooses the aircraft to branch on at `depth` and computes the bound's terms for its
    /// values; `None` when the node cannot beat the bound (a domain is empty, or the bound
    /// reaches the limit).
    fn branch_at(
        &mut self,
        depth: usize,
        g: i64,
        limit: &Limit<'_>,
        meter: &mut Meter<'_>,
    ) -> Result<Option<Branch>, StopReason> {
        let Some((x, rest_lb)) = self.choose(depth) else {
            return Ok(None);
        };
        let ub = self.ub(limit);
        self.bound.enter(depth, self.nodes);
        let term = self.bound.term(
            depth,
            ub - g - rest_lb,
            &self.assigned,
            &self.dom,
            &mut self.rows,
            meter,
        )?;
        Ok(term.map(|bonus_all| Branch {
            x,
            others_lb: rest_lb - self.bound.mins[x],
            bonus: bonus_all - self.bound.extra_of(depth, x),
        }))
    }

    /// dom/wdeg: the unassigned aircraft with the fewest values left per unit of recent
    /// trouble with the other unassigned ones, and the unary term of the bound (the sum of
    /// every unassigned aircraft's cheapest value, which it records in the bound's `mins`).
    /// `None` when a domain is empty.
    fn choose(&mut self, depth: usize) -> Option<(usize, i64)> {
        let mut x = usize::MAX;
        let mut best_score = u64::MAX;
        let mut rest_lb = 0i64;
        for y in 0..self.assigned.len() {
            if self.assigned[y] {
                continue;
            }
            let min_y = self.dom.min_cost(depth, y)?;
            self.bound.mins[y] = min_y;
            rest_lb += min_y;
            let score = (self.dom.count(depth, y) << 20) / self.weights.wdeg(y, &self.assigned);
            if score < best_score {
                best_score = score;
                x = y;
            }
        }
        Some((x, rest_lb))
    }

    /// Tries the values of `branch.x` at `depth`, cheapest first, until one cannot beat the
    /// bound.
    fn try_values(
        &mut self,
        depth: usize,
        g: i64,
        branch: Branch,
        limit: &Limit<'_>,
        meter: &mut Meter<'_>,
        report: &mut dyn FnMut(&[usize], i64),
    ) -> Result<(), StopReason> {
        let x = branch.x;
        let hi = self.dom.hi(depth, x);
        let mut rank = 0usize;
        for w in 0..hi {
            // Read word by word: the recursion rewrites deeper depths only.
            let mut word = self.dom.word(depth, x, w);
            while word != 0 {
                let a = w * 64 + word.trailing_zeros() as usize;
                word &= word - 1;
                rank += 1;
                let ub = self.ub(limit);
                let ga = g + self.dom.cost(x, a);
                if ga + branch.others_lb + branch.bonus >= ub {
                    return Ok(());
                }
                // Another worker's share: the bound check above still applies to it, so
                // every worker's loop stops at the same place.
                if depth == 0 && self.share.is_some_and(|s| (rank - 1) % s.count != s.index) {
                    continue;
                }
                self.values[x] = a;
                if self.forward(depth, branch, a, ga, ub, meter)? {
                    self.dfs(depth + 1, ga, limit, meter, report)?;
                }
            }
        }
        Ok(())
    }

    /// Builds depth `depth + 1` from depth `depth` with `x = a` (`ga` the cost so far with
    /// it); false when a domain empties or the bound cannot be beaten any more.
    fn forward(
        &mut self,
        depth: usize,
        branch: Branch,
        a: usize,
        ga: i64,
        ub: i64,
        meter: &mut Meter<'_>,
    ) -> Result<bool, StopReason> {
        let x = branch.x;
        let mut lb = ga;
        for y in 0..self.assigned.len() {
            if self.assigned[y] {
                continue;
            }
            let Some(y_min) = self.dom.min_cost(depth, y) else {
                return Ok(false);
            };
            // Only the values that could still beat the bound given everyone else's cheapest.
            let slack = ub - ga - (branch.others_lb - y_min);
            self.dom
                .cut_into_child(depth, y, below(self.dom.costs(y), slack));
            if self.adjacent[x][y] && !self.and_row(depth + 1, x, a, y, meter)? {
                self.weights.bump(x, y);
                return Ok(false);
            }
            let dom = self.dom.dom(depth + 1, y);
            match dom.iter().position(|&w| w != 0) {
                None => return Ok(false),
                Some(w) => lb += self.dom.cost(y, w * 64 + dom[w].trailing_zeros() as usize),
            }
            if lb >= ub {
                return Ok(false);
            }
        }
        Ok(lb < ub)
    }

    /// ANDs the row of `x = a` into `y`'s domain at `depth`, filling the row's unknown bits
    /// that the domain still holds; false when the domain empties.
    #[inline]
    fn and_row(
        &mut self,
        depth: usize,
        x: usize,
        a: usize,
        y: usize,
        meter: &mut Meter<'_>,
    ) -> Result<bool, StopReason> {
        let base = self.rows.ensure(x, a, y, self.dom.dom(depth, y), meter)?;
        let dst = self.dom.dom_mut(depth, y);
        let compat = self.rows.compat(x, base, dst.len());
        let mut any = false;
        for (d, c) in dst.iter_mut().zip(compat) {
            *d &= c;
            any |= *d != 0;
        }
        Ok(any)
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

    /// The shares of the root between parallel workers cover every root value, however far
    /// the shared bound has dropped when a worker starts: here the second worker starts
    /// only after the first has finished (and lowered the bound), and together they still
    /// find the sequential optimum. (Each worker used to cut its root domains with the
    /// bound it saw, so a late worker could branch on another aircraft at the root and
    /// leave values of the first one's aircraft unexplored: a worse cost reported as
    /// optimal; `crossing_flows(6, 7536)` at `2 1 1` was found by the parallel proptest.)
    #[test]
    fn root_shares_cover_the_root_whatever_the_bound_when_they_start() {
        let spec = scenario::crossing_flows(6, 7536, Noise::PAPER);
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let sets = sets_for(&c, Discretisation::new(2, 1, 1));
        let sep = Separation::new(&c, sets.iter().collect(), 5.0);
        let b = Budget::unlimited();
        let one = crate::search::exact(&sep, None, &mut b.meter(), &mut |_| {});
        let greedy = greedy_cost(&sep, &b);
        let shared = SharedBound::new(greedy);
        let root_ub = shared.get();
        let limit = Limit {
            shared: &shared,
            others: 0,
            halt: None,
        };
        let mut best = None;
        for index in 0..2 {
            let share = Share {
                index,
                count: 2,
                root_ub,
            };
            let mut search = Component::new(&sep, (0..sep.aircraft()).collect()).with_share(share);
            let found = search
                .run(&limit, &mut b.meter(), &mut |_, cost| {
                    shared.offer(cost);
                })
                .expect("unlimited");
            if let Some((_, cost)) = found {
                best = Some(best.map_or(cost, |b: i64| b.min(cost)));
            }
        }
        let best = best.or(greedy);
        assert_eq!(best, one.best.map(|s| s.cost_g));
    }

    fn greedy_cost(sep: &Separation<'_>, b: &Budget) -> Option<i64> {
        crate::search::greedy::greedy_best(sep, &mut b.meter())
            .expect("unlimited")
            .map(|g| g.cost_g)
    }

    /// In a cluster of more than 64 aircraft the pair term still takes each aircraft in one
    /// matched pair at most, and misses no pair it could take: at the root, the matched
    /// pairs are exactly the greedy matching over the pair order. (With one `u64` for the
    /// aircraft used, aircraft `i` and `i + 64` shared a bit: a shift overflow in debug
    /// builds, and in release pairs skipped for an aircraft that was not used.)
    #[test]
    fn pair_term_matches_disjoint_pairs_beyond_64_aircraft() {
        let spec = scenario::roundabout(70, 1, Noise::NONE);
        let c = Conflict::new(
            &spec,
            &Limits {
                max_aircraft: 200,
                ..Limits::default()
            },
        )
        .expect("valid");
        let sets = sets_for(&c, Discretisation::new(1, 1, 1));
        let sep = Separation::new(&c, sets.iter().collect(), 5.001);
        let k = sep.aircraft();
        // Dearer than any solution: the bound does not cut anything.
        let ub = 1
            + (0..k)
                .map(|i| sep.set(i).cost_g.last().copied().unwrap_or(0))
                .sum::<i64>();
        let shared = SharedBound::new(Some(ub));
        let limit = Limit {
            shared: &shared,
            others: 0,
            halt: None,
        };
        let b = Budget::unlimited();
        let mut meter = b.meter();
        let mut search = Component::new(&sep, (0..k).collect());
        assert_eq!(search.root(&limit, &mut meter), Ok(true));
        search.nodes = 1;
        let branch = search
            .branch_at(0, 0, &limit, &mut meter)
            .expect("unlimited");
        let matched = search.bound.matched_pairs(0);
        let mut in_pair = vec![0; k];
        for &(y, z) in &matched {
            in_pair[y] += 1;
            in_pair[z] += 1;
        }
        assert!(in_pair.iter().all(|&n| n <= 1), "an aircraft in two pairs");
        let mut used = vec![false; k];
        let mut greedy = Vec::new();
        for &(y, z) in search.bound.order() {
            if !used[y] && !used[z] {
                used[y] = true;
                used[z] = true;
                greedy.push((y, z));
            }
        }
        assert!(
            greedy.iter().any(|&(y, z)| y >= 64 || z >= 64),
            "the instance must have pairs beyond aircraft 64 to match"
        );
        // Every pair in the order costs more than its minima at the root; the term stops
        // early only when it alone reaches the bound.
        let expected = if branch.is_some() {
            &greedy[..]
        } else {
            &greedy[..matched.len()]
        };
        assert_eq!(matched, expected);
    }
}
