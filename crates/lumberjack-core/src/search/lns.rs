//! A large-neighbourhood search (in the spirit of ToulBar2's VNS): improves a solution of one
//! discretisation when the exact search cannot close it. It frees `k` aircraft, holds the
//! others at their trajectories in the incumbent, and searches the `k` exactly below the
//! incumbent's cost with the exact search restricted to them
//! ([`exact_restricted`](super::exact::exact_restricted)); an improvement becomes the
//! incumbent, and `k` starts over from its smallest size; when no neighbourhood of size `k`
//! improves, `k` grows.
//!
//! - **Which aircraft.** A neighbourhood grows from a *seed*, an aircraft that pays more than
//!   its cheapest trajectory (the dearest first), by the aircraft that *block* it: those
//!   whose trajectory in the incumbent is incompatible with the most of the cheaper
//!   trajectories of the aircraft already freed. Freeing an aircraft with its blockers is
//!   what lets it take a cheaper trajectory. A seeded draw sometimes takes a random
//!   interacting aircraft instead, so that the search does not repeat itself.
//! - **How far.** Every sub-search has a step cap of its own (nodes and compatibility checks,
//!   counted as the budget counts them, and charged to it after); when every size up to all
//!   the aircraft has failed, the round starts over with the cap doubled. A sub-search over
//!   all the aircraft that completes proves the incumbent optimal. Under a step budget a
//!   sub-search may run past the budget's end by at most its cap.
//! - **Deterministic.** The draws come from a seeded ChaCha8; under a step budget the same
//!   input gives the same answer.
//!
//! Like all of `search`, this module does no I/O and reads the clock only through the meter.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::exact::{exact_restricted, HeldRows};
use super::{Budget, Meter, Solution, StopReason};
use crate::separation::Separation;

/// Settings of one large-neighbourhood search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LnsConfig {
    /// Seeds the draws.
    pub seed: u64,
    /// The size a neighbourhood starts from, and comes back to after an improvement.
    pub k_min: usize,
    /// Steps per sub-search in the first round (doubled every round); `None`: no cap.
    pub step_limit: Option<u64>,
}

/// The smallest neighbourhood: a seed and its worst blocker. On the 20-aircraft Roundabout's
/// largest rung (15 s, `lns_figures`) 2 went furthest: 1 makes moves too small, 3 and 4 spend
/// their time in fewer, bigger sub-searches.
pub const DEFAULT_K_MIN: usize = 2;

/// Steps of a sub-search in the first round (a node, or 64 compatibility checks, each): tens
/// of milliseconds here. Measured as [`DEFAULT_K_MIN`]: 5,000 capped a third of the
/// sub-searches, 10,000 to 50,000 about 1 %, and 10,000 did the most neighbourhoods.
pub const DEFAULT_STEP_LIMIT: u64 = 10_000;

impl Default for LnsConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            k_min: DEFAULT_K_MIN,
            step_limit: Some(DEFAULT_STEP_LIMIT),
        }
    }
}

/// Counters of one large-neighbourhood search.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LnsStats {
    /// Neighbourhoods searched.
    pub neighbourhoods: u64,
    /// Of which searched to the end (not stopped by the node cap).
    pub closed: u64,
    pub improvements: u64,
    /// The largest neighbourhood searched.
    pub largest_k: usize,
    /// Nodes of every sub-search.
    pub nodes: u64,
    /// Compatibility checks of every sub-search and of the rows against held aircraft.
    pub compat_checks: u64,
}

/// How a large-neighbourhood search ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LnsOutcome {
    /// The best solution: the start or cheaper.
    pub best: Solution,
    /// A sub-search over every aircraft completed: `best` is optimal in this discretisation.
    pub proven_optimal: bool,
    /// Why it stopped; `None` only when `proven_optimal`.
    pub stopped: Option<StopReason>,
    pub stats: LnsStats,
}

/// The cheaper trajectories of an aircraft looked at to find its blockers.
const CHEAPER_SCAN: usize = 32;

/// How often (one in) the next aircraft of a neighbourhood is drawn at random.
const RANDOM_PICK_ONE_IN: u32 = 5;

/// Improves `start` (a feasible solution of `sep`) until the budget stops it or a search over
/// every aircraft proves it optimal. `on_improve` is called with each strictly cheaper
/// solution, in order.
pub fn lns(
    sep: &Separation<'_>,
    start: Solution,
    cfg: &LnsConfig,
    meter: &mut Meter<'_>,
    on_improve: &mut dyn FnMut(&Solution),
) -> LnsOutcome {
    let mut search = Search::new(sep, start, cfg);
    let stopped = search.run(meter, on_improve).err();
    LnsOutcome {
        proven_optimal: stopped.is_none(),
        best: search.best,
        stopped,
        stats: search.stats,
    }
}

/// The state of one large-neighbourhood search.
struct Search<'s, 'a> {
    sep: &'s Separation<'a>,
    best: Solution,
    rng: ChaCha8Rng,
    k_min: usize,
    step_limit: Option<u64>,
    /// `block[m][j]`: how many of `m`'s cheaper trajectories `j`'s incumbent blocks.
    block: Vec<Vec<u32>>,
    /// Rows against the held aircraft, kept from one neighbourhood to the next.
    rows: HeldRows,
    stats: LnsStats,
}

impl<'s, 'a> Search<'s, 'a> {
    fn new(sep: &'s Separation<'a>, start: Solution, cfg: &LnsConfig) -> Self {
        let n = sep.aircraft();
        let mut search = Self {
            sep,
            best: start,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            k_min: cfg.k_min.clamp(1, n.max(1)),
            step_limit: cfg.step_limit,
            block: vec![vec![0; n]; n],
            rows: HeldRows::new(sep),
            stats: LnsStats::default(),
        };
        search.blockers();
        search
    }

    /// Rounds of growing neighbourhoods; `Ok` when a search over every aircraft completed
    /// without finding better (the incumbent is optimal).
    fn run(
        &mut self,
        meter: &mut Meter<'_>,
        on_improve: &mut dyn FnMut(&Solution),
    ) -> Result<(), StopReason> {
        let n = self.sep.aircraft();
        let mut k = self.k_min;
        let mut tried: Vec<bool> = vec![false; n];
        loop {
            meter.flush()?;
            if k >= n {
                if self.search(&vec![true; n], meter, on_improve)?.closed {
                    return Ok(());
                }
                // A new round: every size again, each sub-search allowed twice the nodes.
                self.step_limit = self.step_limit.map(|l| l.saturating_mul(2));
                k = self.k_min;
                tried.fill(false);
                continue;
            }
            let Some(seed) = self.seed(&tried) else {
                if self.seeds().next().is_none() {
                    // Every aircraft is at its cheapest trajectory: nothing is cheaper.
                    return Ok(());
                }
                k += 1;
                tried.fill(false);
                continue;
            };
            tried[seed] = true;
            let free = self.neighbourhood(seed, k);
            if self.search(&free, meter, on_improve)?.improved {
                k = self.k_min;
                tried.fill(false);
            }
        }
    }

    /// The aircraft that pay more than their cheapest trajectory.
    fn seeds(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.sep.aircraft()).filter(|&i| self.extra(i) > 0)
    }

    /// What aircraft `i` pays above its cheapest trajectory in the incumbent.
    fn extra(&self, i: usize) -> i64 {
        let costs = &self.sep.set(i).cost_g;
        costs[self.best.choice[i]] - costs[0]
    }

    /// The next seed at this size: the dearest untried aircraft, ties drawn at random.
    fn seed(&mut self, tried: &[bool]) -> Option<usize> {
        let candidates: Vec<usize> = self.seeds().filter(|&i| !tried[i]).collect();
        let dearest = candidates.iter().map(|&i| self.extra(i)).max()?;
        let top: Vec<usize> = candidates
            .into_iter()
            .filter(|&i| self.extra(i) == dearest)
            .collect();
        Some(top[self.rng.random_range(0..top.len())])
    }

    /// `k` aircraft around `seed`: each next one the aircraft that blocks the most cheaper
    /// trajectories of those already in, or now and then one drawn at random among those
    /// that interact with them.
    fn neighbourhood(&mut self, seed: usize, k: usize) -> Vec<bool> {
        let n = self.sep.aircraft();
        let mut free = vec![false; n];
        free[seed] = true;
        for _ in 1..k {
            let out: Vec<usize> = (0..n)
                .filter(|&j| !free[j] && (0..n).any(|m| free[m] && self.sep.interacts(m, j)))
                .collect();
            let out = if out.is_empty() {
                (0..n).filter(|&j| !free[j]).collect()
            } else {
                out
            };
            if out.is_empty() {
                break;
            }
            let score =
                |j: usize| -> u32 { (0..n).filter(|&m| free[m]).map(|m| self.block[m][j]).sum() };
            let best_score = out.iter().map(|&j| score(j)).max().unwrap_or(0);
            let pool: Vec<usize> =
                if best_score == 0 || self.rng.random_ratio(1, RANDOM_PICK_ONE_IN) {
                    out
                } else {
                    out.into_iter()
                        .filter(|&j| score(j) == best_score)
                        .collect()
                };
            free[pool[self.rng.random_range(0..pool.len())]] = true;
        }
        free
    }

    /// Searches the aircraft of `free` exactly below the incumbent, the others held.
    fn search(
        &mut self,
        free: &[bool],
        meter: &mut Meter<'_>,
        on_improve: &mut dyn FnMut(&Solution),
    ) -> Result<Step, StopReason> {
        // What the sub-search says: searched to the end, or stopped by its own cap (or a
        // neighbourhood too big for memory: another is tried); the budget's limits end the
        // whole search.
        let fixed: Vec<Option<usize>> = free
            .iter()
            .zip(&self.best.choice)
            .map(|(&f, &v)| (!f).then_some(v))
            .collect();
        let k = free.iter().filter(|&&f| f).count();
        self.stats.neighbourhoods += 1;
        self.stats.largest_k = self.stats.largest_k.max(k);
        let parent = meter.budget();
        let mut own = Budget::unlimited()
            .with_cancel(parent.cancel_flag())
            .with_memory_limit(parent.memory_limit_bytes);
        if let Some(halt) = parent.halt_flag() {
            own = own.with_halt(halt);
        }
        if let Some(deadline) = parent.deadline() {
            own = own.with_deadline(deadline);
        }
        if let Some(limit) = self.step_limit {
            own = own.with_step_limit(limit);
        }
        let checks_before = self.rows.compat_checks;
        let out = exact_restricted(
            self.sep,
            &fixed,
            self.best.cost_g,
            &mut self.rows,
            &mut own.meter(),
            on_improve,
        );
        self.stats.nodes += out.stats.nodes;
        self.stats.compat_checks +=
            out.stats.compat_checks + (self.rows.compat_checks - checks_before);
        // The sub-search's steps count against the budget, as if it had used its meter.
        let spent = own.steps_used();
        for _ in 0..spent {
            meter.step()?;
        }
        let closed = match out.stopped {
            None => true,
            Some(StopReason::Steps | StopReason::Memory) => {
                meter.flush()?;
                false
            }
            Some(reason) => return Err(reason),
        };
        self.stats.closed += u64::from(closed);
        let improved = match out.best {
            Some(sol) if sol.cost_g < self.best.cost_g => {
                self.best = sol;
                self.stats.improvements += 1;
                self.blockers();
                true
            }
            _ => false,
        };
        Ok(Step { improved, closed })
    }

    /// Recounts, for the incumbent, which aircraft block which aircraft's cheaper
    /// trajectories.
    fn blockers(&mut self) {
        let n = self.sep.aircraft();
        let choice = &self.best.choice;
        for m in 0..n {
            let row = &mut self.block[m];
            row.fill(0);
            for a in 0..choice[m].min(CHEAPER_SCAN) {
                for (j, count) in row.iter_mut().enumerate() {
                    if j != m && !self.sep.compatible(m, a, j, choice[j]) {
                        *count += 1;
                    }
                }
            }
        }
    }
}

/// What one sub-search gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Step {
    /// A cheaper incumbent.
    improved: bool,
    /// Searched to the end (not stopped by its node cap or its memory): the incumbent is
    /// the cheapest in this neighbourhood.
    closed: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};
    use crate::scenario::{self, Noise};
    use crate::search::greedy::greedy_best;
    use crate::search::tests::{brute_force, sets_for};
    use crate::search::Budget;
    use crate::trajectory::{Discretisation, TrajectorySet};

    fn sets(
        spec: &crate::model::ConflictSpec,
        d: Discretisation,
    ) -> (Conflict, Vec<TrajectorySet>) {
        let c = Conflict::new(spec, &Limits::default()).expect("valid");
        let sets = sets_for(&c, d);
        (c, sets)
    }

    /// Runs the search from the greedy under `budget`; the costs it streamed and its outcome,
    /// checking that every streamed solution is feasible, costed right and strictly cheaper
    /// than the one before.
    fn run_from_greedy(
        sep: &Separation<'_>,
        cfg: &LnsConfig,
        budget: &Budget,
    ) -> Option<(Vec<i64>, LnsOutcome)> {
        let start = greedy_best(sep, &mut Budget::unlimited().meter()).expect("unlimited")?;
        let start_cost = start.cost_g;
        let mut streamed = Vec::new();
        let out = lns(sep, start, cfg, &mut budget.meter(), &mut |s| {
            assert!(s.is_feasible(sep), "streamed an infeasible solution");
            assert_eq!(
                Solution::from_choice(sep, s.choice.clone()).cost_g,
                s.cost_g
            );
            assert!(s.cost_g < streamed.last().copied().unwrap_or(start_cost));
            streamed.push(s.cost_g);
        });
        assert!(out.best.is_feasible(sep));
        assert!(out.best.cost_g <= start_cost, "the cost never rises");
        assert_eq!(
            out.best.cost_g,
            streamed.last().copied().unwrap_or(start_cost)
        );
        Some((streamed, out))
    }

    /// Never above the start, feasible, within the step budget, and the same answer twice.
    #[test]
    fn improves_the_greedy_within_a_step_budget_and_deterministically() {
        let (c, sets) = sets(
            &scenario::roundabout(16, 3, Noise::PAPER),
            Discretisation::new(3, 2, 1),
        );
        let sep = Separation::new(&c, sets.iter().collect(), 5.001);
        let limit = 400_000;
        let run = || {
            let b = Budget::unlimited().with_step_limit(limit);
            let r = run_from_greedy(&sep, &LnsConfig::default(), &b).expect("a greedy solution");
            // Bounded by the budget: past it by one sub-search's cap and a flush at most.
            let cap = DEFAULT_STEP_LIMIT + crate::search::budget::FLUSH_STEPS;
            assert!(b.steps_used() <= limit + cap, "{}", b.steps_used());
            r
        };
        let (first, out) = run();
        assert_eq!(out.stopped, Some(StopReason::Steps));
        assert!(!first.is_empty(), "improves on the greedy");
        // A sub-search may stream several improvements before the incumbent changes.
        assert!(out.stats.neighbourhoods > 1 && out.stats.improvements >= 1);
        assert!(out.stats.improvements as usize <= first.len());
        let (second, again) = run();
        assert_eq!(first, second);
        assert_eq!(out, again);
    }

    /// A cancelled budget stops it at once, with the start as its answer.
    #[test]
    fn a_cancelled_budget_stops_it() {
        let (c, sets) = sets(
            &scenario::roundabout(8, 5, Noise::PAPER),
            Discretisation::new(3, 2, 1),
        );
        let sep = Separation::new(&c, sets.iter().collect(), 5.001);
        let b = Budget::unlimited();
        b.cancel();
        let (streamed, out) =
            run_from_greedy(&sep, &LnsConfig::default(), &b).expect("a greedy solution");
        assert_eq!(out.stopped, Some(StopReason::Cancelled));
        assert!(streamed.is_empty());
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// With every aircraft free and no node cap, the first sub-search is the whole exact
        /// search: it finds the optimum (brute force's) and proves it.
        #[test]
        fn all_aircraft_free_finds_the_optimum(
            seed in 0u64..10_000,
            kind in 0usize..2,
            n in 2usize..5,
            segments in 1u8..4,
        ) {
            let spec = scenario::Benchmark::ALL[kind].spec(n, seed);
            let (c, sets) = sets(&spec, Discretisation::new(segments, 1, 1));
            let sep = Separation::new(&c, sets.iter().collect(), 5.0);
            let cfg = LnsConfig { seed, k_min: n, step_limit: None };
            let Some((_, out)) = run_from_greedy(&sep, &cfg, &Budget::unlimited()) else {
                return Ok(());
            };
            let oracle = brute_force(&sep, None).map(|s| s.cost_g);
            proptest::prop_assert_eq!(Some(out.best.cost_g), oracle);
            proptest::prop_assert!(out.proven_optimal && out.stopped.is_none());
        }

        /// From small neighbourhoods with a small cap, it never ends above the start and
        /// never below the optimum; when it says optimal, it is.
        #[test]
        fn small_neighbourhoods_stay_between_the_greedy_and_the_optimum(
            seed in 0u64..10_000,
            n in 3usize..5,
            segments in 1u8..4,
        ) {
            let (c, sets) = sets(
                &scenario::roundabout(n, seed, Noise::PAPER),
                Discretisation::new(segments, 1, 1),
            );
            let sep = Separation::new(&c, sets.iter().collect(), 5.0);
            let cfg = LnsConfig { seed, k_min: 1, step_limit: Some(50) };
            let b = Budget::unlimited().with_step_limit(200_000);
            let Some((_, out)) = run_from_greedy(&sep, &cfg, &b) else {
                return Ok(());
            };
            let oracle = brute_force(&sep, None).map(|s| s.cost_g).expect("greedy found one");
            proptest::prop_assert!(out.best.cost_g >= oracle);
            if out.proven_optimal {
                proptest::prop_assert_eq!(out.best.cost_g, oracle);
            }
        }
    }
}

#[cfg(test)]
mod figures {
    use super::*;
    use crate::instance::Instance;
    use crate::model::{Conflict, Limits};
    use crate::scenario::{self, Noise};
    use crate::search::greedy::greedy_best;
    use crate::search::Budget;
    use crate::trajectory::Discretisation;
    use std::time::{Duration, Instant};

    /// Figures, not a check: the search on the 20-aircraft Roundabout's largest rung. Run with
    /// `cargo test --release -p lumberjack-core lns_figures -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn lns_figures() {
        let c = Conflict::new(
            &scenario::roundabout(20, 1, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let t0 = Instant::now();
        let inst = Instance::generate(&c, Discretisation::new(7, 2, 3), &Budget::unlimited())
            .expect("generates");
        let sep = inst.separation();
        println!("generated in {:.2} s", t0.elapsed().as_secs_f64());
        let b = Budget::unlimited().with_timeout(Duration::from_secs(15));
        let t1 = Instant::now();
        let start = greedy_best(&sep, &mut b.meter())
            .expect("in time")
            .expect("found");
        println!(
            "greedy {} in {:.2} s",
            start.cost_g,
            t1.elapsed().as_secs_f64()
        );
        let t3 = Instant::now();
        let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
        let cfg = LnsConfig {
            k_min: env("LNS_K_MIN").map_or(DEFAULT_K_MIN, |k| k as usize),
            step_limit: env("LNS_STEPS").or(Some(DEFAULT_STEP_LIMIT)),
            ..LnsConfig::default()
        };
        let mut last = (0.0, 0);
        let out = lns(&sep, start, &cfg, &mut b.meter(), &mut |s| {
            last = (t3.elapsed().as_secs_f64(), s.cost_g);
        });
        println!("{cfg:?}: last {last:?}");
        println!("{:?} {:?}", out.stopped, out.stats);
    }
}
