//! Step 3 of the method (paper, Sections 3 and 4): choose one trajectory per aircraft, all
//! pairwise compatible, at least total cost. The variables are the aircraft, the domains
//! their trajectory sets (sorted by cost), the unary costs fuel in grams, the binary hard
//! constraints [`Separation::compatible`], checked lazily.
//!
//! - [`greedy`]: the paper's sequential method (Section 3.4), an upper bound in milliseconds.
//! - [`sbf_classic`]: Algorithm 1 as published, the baseline.
//! - [`exact`]: the default, a depth-first branch and bound with bitset forward checking.
//! - [`lns`]: a large-neighbourhood search that improves a solution when the exact search
//!   cannot close a discretisation, with the exact search over a few freed aircraft.
//! - [`wcsp`]: ToulBar2's `.wcsp` text, and the parsing of its answers.
//!
//! Every search takes a [`Meter`] and returns when its budget says so. This module and its
//! children may not do I/O.

pub mod budget;
pub mod exact;
pub mod greedy;
pub mod lns;
pub mod sbf_classic;
pub mod wcsp;

pub use budget::{Budget, Meter, StopReason};

use crate::separation::Separation;

/// One trajectory index per aircraft, and the total cost in grams.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Solution {
    pub choice: Vec<usize>,
    pub cost_g: i64,
}

impl Solution {
    pub fn from_choice(sep: &Separation<'_>, choice: Vec<usize>) -> Self {
        let cost_g = choice
            .iter()
            .enumerate()
            .map(|(i, &c)| sep.set(i).cost_g[c])
            .sum();
        Self { choice, cost_g }
    }

    /// Re-checks every pair with the oracle.
    pub fn is_feasible(&self, sep: &Separation<'_>) -> bool {
        let n = self.choice.len();
        (0..n).all(|i| ((i + 1)..n).all(|j| sep.compatible(i, self.choice[i], j, self.choice[j])))
    }
}

/// Counters of one search.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SearchStats {
    /// Nodes expanded (partial tuples for SBF, assignments for the exact search).
    pub nodes: u64,
    /// Calls of the compatibility predicate (memo misses).
    pub compat_checks: u64,
    /// Bytes held at the peak by memoised compatibility and open lists.
    pub peak_bytes: usize,
}

/// How a search ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outcome {
    /// The best solution this search found (better than the bound it was given).
    pub best: Option<Solution>,
    /// `None` when the search finished: then `best` is optimal below the bound, or there is
    /// no solution below it.
    pub stopped: Option<StopReason>,
    pub stats: SearchStats,
}

impl Outcome {
    /// A search that stopped before finding anything.
    pub fn stopped(reason: StopReason) -> Self {
        Self {
            best: None,
            stopped: Some(reason),
            stats: SearchStats::default(),
        }
    }

    pub fn is_complete(&self) -> bool {
        self.stopped.is_none()
    }
}

/// The searches of Step 3 that can be asked for by name (the CLI's `--solver`, the
/// benchmark's `--methods`), and that label the advisories they produce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Solver {
    Exact,
    SbfClassic,
    Greedy,
    Toulbar2,
}

impl Solver {
    pub const ALL: [Solver; 4] = [
        Solver::Exact,
        Solver::SbfClassic,
        Solver::Greedy,
        Solver::Toulbar2,
    ];

    /// The name on the command line, in results and on the wire.
    pub fn name(self) -> &'static str {
        match self {
            Solver::Exact => "exact",
            Solver::SbfClassic => "sbf-classic",
            Solver::Greedy => "greedy",
            Solver::Toulbar2 => "toulbar2",
        }
    }
}

impl std::str::FromStr for Solver {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Solver::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!("unknown solver '{s}': expected exact, sbf-classic, greedy or toulbar2")
            })
    }
}

pub use exact::exact;
pub use greedy::greedy;
pub use sbf_classic::sbf_classic;

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};
    use crate::scenario;
    use crate::search::exact::{exact_shared, SharedBound};
    use crate::trajectory::{generate, Discretisation, TrajectorySet};

    pub fn sets_for(conflict: &Conflict, d: Discretisation) -> Vec<TrajectorySet> {
        conflict
            .aircraft
            .iter()
            .map(|a| {
                generate(
                    a,
                    &conflict.zones,
                    &conflict.wind,
                    &conflict.execution,
                    &d,
                    &|| false,
                )
                .set
            })
            .collect()
    }

    /// Exhaustive enumeration: the oracle for small instances.
    pub fn brute_force(sep: &Separation<'_>, ub: Option<i64>) -> Option<Solution> {
        let n = sep.aircraft();
        let mut best: Option<Solution> = None;
        let mut choice = vec![0usize; n];
        fn rec(
            sep: &Separation<'_>,
            k: usize,
            choice: &mut Vec<usize>,
            cost: i64,
            best: &mut Option<Solution>,
            ub: Option<i64>,
        ) {
            let n = sep.aircraft();
            if k == n {
                let better = best.as_ref().is_none_or(|b| cost < b.cost_g);
                if better && ub.is_none_or(|u| cost < u) {
                    *best = Some(Solution {
                        choice: choice.clone(),
                        cost_g: cost,
                    });
                }
                return;
            }
            for a in 0..sep.set(k).len() {
                if (0..k).all(|i| sep.compatible(i, choice[i], k, a)) {
                    choice[k] = a;
                    rec(sep, k + 1, choice, cost + sep.set(k).cost_g[a], best, ub);
                }
            }
        }
        rec(sep, 0, &mut choice, 0, &mut best, ub);
        best
    }

    fn check_agreement(spec: &crate::model::ConflictSpec, d: Discretisation) {
        let c = Conflict::new(spec, &Limits::default()).expect("valid");
        let n = c.aircraft.len();
        let sets = sets_for(&c, d);
        let sep = Separation::new(&c, sets.iter().collect(), 5.0);
        let oracle = brute_force(&sep, None);
        let b = Budget::unlimited();
        let e = exact(&sep, None, &mut b.meter(), &mut |_| {});
        let s = sbf_classic(&sep, None, &mut b.meter());
        assert!(e.is_complete() && s.is_complete());
        let cost = |o: &Option<Solution>| o.as_ref().map(|s| s.cost_g);
        assert_eq!(cost(&e.best), cost(&oracle), "exact");
        assert_eq!(cost(&s.best), cost(&oracle), "sbf-classic");
        if let Some(sol) = &e.best {
            assert!(sol.is_feasible(&sep));
            assert_eq!(
                Solution::from_choice(&sep, sol.choice.clone()).cost_g,
                sol.cost_g
            );
        }
        // With no threshold, so that these small instances split the root between the two
        // workers whenever they form one cluster.
        let par = exact::split_root(&sep, None, &b, 2, 1, &|_| {});
        assert!(par.is_complete());
        assert_eq!(cost(&par.best), cost(&oracle), "exact on 2 workers");
        // A strict bound at the optimum leaves nothing to find.
        if let Some(o) = &oracle {
            let bounded = exact_shared(
                &sep,
                &SharedBound::new(Some(o.cost_g)),
                &mut b.meter(),
                &mut |_| {},
            );
            assert!(bounded.is_complete() && bounded.best.is_none());
        }
        let g = greedy(&sep, &(0..n).collect::<Vec<_>>(), &mut b.meter());
        if let (Ok(Some(g)), Some(o)) = (g, &oracle) {
            assert!(g.cost_g >= o.cost_g && g.is_feasible(&sep));
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// On random small instances, the exact search, sbf-classic and exhaustive
        /// enumeration find the same optimum.
        #[test]
        fn exact_and_sbf_agree_with_brute_force(
            seed in 0u64..10_000,
            kind in 0usize..3,
            n in 2usize..4,
            segments in 1u8..5,
        ) {
            let spec = scenario::Benchmark::ALL[kind].spec(n, seed);
            check_agreement(&spec, Discretisation::new(segments, 1, 1));
        }
    }

    /// Brute force only below this many complete assignments (tens of milliseconds).
    const BRUTE_FORCE_MAX_TUPLES: u64 = 2_000_000;

    /// [`exact::exact_parallel`] on two workers, on instances big enough for its own
    /// threshold (one cluster of 5 or 6 aircraft): the same optimum as [`exact`], and as
    /// exhaustive enumeration where that is small enough.
    fn check_parallel(sep: &Separation<'_>) {
        assert!(exact::splits(sep, 2, 5), "takes the parallel path");
        let b = Budget::unlimited();
        let one = exact(sep, None, &mut b.meter(), &mut |_| {});
        let streamed = std::sync::Mutex::new(Vec::new());
        let two = exact::exact_parallel(sep, None, &b, 2, &|s| {
            assert!(s.is_feasible(sep), "streamed an infeasible solution");
            streamed.lock().expect("no panic").push(s.cost_g);
        });
        assert!(one.is_complete() && two.is_complete());
        let cost = |o: &Option<Solution>| o.as_ref().map(|s| s.cost_g);
        assert_eq!(cost(&two.best), cost(&one.best), "2 workers against 1");
        let streamed = streamed.into_inner().expect("no panic");
        assert!(streamed.windows(2).all(|w| w[1] < w[0]), "{streamed:?}");
        if let Some(s) = &two.best {
            assert!(s.is_feasible(sep));
            assert_eq!(
                streamed.last(),
                Some(&s.cost_g),
                "the last streamed is the best"
            );
        }
        let tuples =
            (0..sep.aircraft()).try_fold(1u64, |acc, i| acc.checked_mul(sep.set(i).len() as u64));
        if tuples.is_some_and(|t| t <= BRUTE_FORCE_MAX_TUPLES) {
            assert_eq!(
                cost(&two.best),
                cost(&brute_force(sep, None)),
                "brute force"
            );
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// On random instances of one cluster of 5 or 6 aircraft, the parallel exact search
        /// agrees with the sequential one (and with brute force when small).
        #[test]
        fn parallel_exact_agrees_with_sequential(
            seed in 0u64..10_000,
            kind in 0usize..2,
            n in 5usize..7,
            segments in 1u8..3,
        ) {
            let spec = scenario::Benchmark::ALL[kind].spec(n, seed);
            let c = Conflict::new(&spec, &Limits::default()).expect("valid");
            let sets = sets_for(&c, Discretisation::new(segments, 1, 1));
            let sep = Separation::new(&c, sets.iter().collect(), 5.0);
            // Crossing Flows may split into clusters; the parallel path needs one.
            proptest::prop_assume!(exact::splits(&sep, 2, 5));
            check_parallel(&sep);
        }
    }
}
