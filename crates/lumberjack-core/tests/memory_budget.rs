//! The memory budget, through the public API: a rung whose trajectory sets, or whose exact
//! search, would hold more than [`Budget::with_memory_limit`] allows, or more than is left of
//! the process-wide [`MemoryAccount`] it shares with other solves, is abandoned and reported
//! as `Phase::Abandoned(StopReason::Memory)`, and the anytime solve goes on with the other
//! rungs; the exact search on its own stops with `StopReason::Memory`.
//!
//! The limits are computed from the sizes the core reports (`Instance::heap_bytes`,
//! `SearchStats::peak_bytes`), and each test first checks that the rungs it relies on are on
//! the intended side of the limit, so that a change in sizes fails loudly instead of passing
//! without testing anything.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;

use lumberjack_core::anytime::{
    solve_anytime, AnytimeConfig, Collect, DriverStop, Phase, Progress,
};
use lumberjack_core::instance::{Instance, SEPARATION_BYTES_PER_TRAJECTORY};
use lumberjack_core::model::{Conflict, FuelModel, Limits};
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::budget::{MemoryAccount, CHARGE_GRANULE_BYTES};
use lumberjack_core::search::{exact, Budget, StopReason};
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation, TrajectorySet};

/// Costed with the paper's fuel model: the rungs' memory was calibrated on its costs (the
/// cost order decides how much the root bound memoises before the first node).
fn roundabout(aircraft: usize) -> Conflict {
    let paper = Limits {
        fuel_model: FuelModel::Paper,
        ..Limits::default()
    };
    Conflict::new(&scenario::roundabout(aircraft, 2, Noise::PAPER), &paper).expect("valid scenario")
}

fn sets_at(c: &Conflict, d: Discretisation) -> Vec<TrajectorySet> {
    c.aircraft
        .iter()
        .map(|a| generate(a, &c.zones, &c.wind, &c.execution, &d, &|| false).set)
        .collect()
}

/// What the anytime driver counts against the budget before searching a rung: the sets and
/// the oracle built on them.
fn sets_bytes(c: &Conflict, d: Discretisation) -> usize {
    Instance::generate(c, d, &Budget::unlimited())
        .expect("generates")
        .heap_bytes()
}

/// The most bytes the exact search holds on `d`, with no limit.
fn exact_peak_bytes(c: &Conflict, d: Discretisation) -> usize {
    let sets = sets_at(c, d);
    let check_nm = c.separation.horizontal_nm + lumberjack_core::instance::SOLVER_MARGIN_NM;
    let sep = Separation::new(c, sets.iter().collect(), check_nm);
    let out = exact(&sep, None, &mut Budget::unlimited().meter(), &mut |_| {});
    assert_eq!(out.stopped, None);
    out.stats.peak_bytes
}

/// One worker takes the rungs in ladder order, so the progress reads in that order.
fn one_worker(ladder: &[Discretisation]) -> AnytimeConfig {
    AnytimeConfig {
        ladder: ladder.to_vec(),
        workers: 1,
        ..AnytimeConfig::default()
    }
}

/// The last phase the sink saw for each rung, in ladder order.
fn last_phases(sink: &Collect, ladder: &[Discretisation]) -> Vec<Option<Progress>> {
    let progress = sink.progress();
    ladder
        .iter()
        .map(|d| {
            progress
                .iter()
                .rev()
                .find(|p| p.discretisation == *d)
                .cloned()
        })
        .collect()
}

/// A rung whose trajectory sets alone exceed the budget, between two that fit: it is
/// abandoned before any search, the rungs on either side finish, the best advisory comes
/// from them.
#[test]
fn a_rung_over_the_memory_budget_is_abandoned_and_the_solve_goes_on() {
    let c = roundabout(3);
    let small = Discretisation::new(2, 1, 1);
    let big = Discretisation::new(4, 2, 2);
    let after = Discretisation::new(2, 2, 1);
    let ladder = [small, big, after];
    let limit_bytes = sets_bytes(&c, big) / 2;
    for d in [small, after] {
        assert!(sets_bytes(&c, d) < limit_bytes / 4, "{d:?} no longer small");
    }

    let sink = Collect::default();
    let budget = Budget::unlimited().with_memory_limit(limit_bytes);
    let r = solve_anytime(&c, &one_worker(&ladder), &budget, &sink);

    // The ladder ran to its end: the abandoned rung did not stop the solve.
    assert_eq!(r.stop, DriverStop::Exhausted);
    let phases = last_phases(&sink, &ladder);
    let [Some(first), Some(abandoned), Some(last)] = &phases[..] else {
        panic!("a rung was never reported: {phases:?}");
    };
    assert_eq!(first.phase, Phase::Finished);
    assert_eq!(abandoned.phase, Phase::Abandoned(StopReason::Memory));
    assert_eq!(last.phase, Phase::Finished);
    // Given up during generation (as soon as the sets so far exceed the budget, so no
    // complete counts), before any search.
    assert!(abandoned.trajectories.is_empty());
    assert_eq!(abandoned.stats.nodes, 0);
    assert!(!abandoned.improved);
    // Every rung that fits stayed within the budget.
    assert!(first.stats.peak_bytes <= limit_bytes);
    assert!(last.stats.peak_bytes <= limit_bytes);

    let best = r.best.expect("the small rungs give an advisory");
    assert_ne!(best.discretisation, big);
    let improvements = sink.improvements();
    assert!(!improvements.is_empty());
    assert!(improvements.iter().all(|i| i.discretisation != big));
    assert_eq!(improvements.last().map(|i| i.cost_g), Some(best.cost_g));
}

/// A rung whose sets fit but whose exact search would memoise more than the budget: the
/// search stops, the rung is reported abandoned with the search's counters, and the next
/// rung still runs. First in the ladder, so that its search starts from its own greedy bound,
/// as in the calibration run of `exact`. The sets and the memo both draw on the shared
/// account (on these small instances the memo never outgrows the sets, so a per-search limit
/// cannot let one in and keep the other out).
#[test]
fn a_search_over_the_memory_budget_abandons_its_rung_and_the_solve_goes_on() {
    let c = roundabout(4);
    let heavy = Discretisation::new(6, 2, 3);
    let after = Discretisation::new(2, 1, 1);
    let ladder = [heavy, after];
    let heavy_sets = sets_bytes(&c, heavy);
    let memo_peak = exact_peak_bytes(&c, heavy);
    let memo_room = memo_peak / 2;
    assert!(sets_bytes(&c, after) < memo_room / 100);
    let account = Arc::new(MemoryAccount::new(heavy_sets + memo_room));

    let sink = Collect::default();
    let budget = Budget::unlimited().with_memory_account(Arc::clone(&account));
    let r = solve_anytime(&c, &one_worker(&ladder), &budget, &sink);

    assert_eq!(r.stop, DriverStop::Exhausted);
    let phases = last_phases(&sink, &ladder);
    let [Some(abandoned), Some(last)] = &phases[..] else {
        panic!("a rung was never reported: {phases:?}");
    };
    assert_eq!(abandoned.phase, Phase::Abandoned(StopReason::Memory));
    // The search ran and its memo went over what was left (the sets fitted).
    assert!(abandoned.stats.nodes > 0, "{abandoned:?}");
    assert!(
        abandoned.stats.peak_bytes + CHARGE_GRANULE_BYTES > memo_room,
        "{} <= {memo_room}",
        abandoned.stats.peak_bytes
    );
    assert_eq!(last.phase, Phase::Finished);
    assert!(r.best.is_some());
    assert!(account.peak_bytes() <= account.limit_bytes());
    assert_eq!(account.used_bytes(), 0);
}

/// The exact search alone: over a budget below its peak it stops with `Memory`; at its peak
/// it completes, with the same optimum as without a limit.
#[test]
fn exact_stops_at_its_memory_budget() {
    let c = roundabout(4);
    let sets = sets_at(&c, Discretisation::new(4, 2, 2));
    let check_nm = c.separation.horizontal_nm + lumberjack_core::instance::SOLVER_MARGIN_NM;
    let sep = Separation::new(&c, sets.iter().collect(), check_nm);

    let free = Budget::unlimited();
    let full = exact(&sep, None, &mut free.meter(), &mut |_| {});
    assert_eq!(full.stopped, None);
    let optimum = full.best.as_ref().expect("solvable").cost_g;
    let peak_bytes = full.stats.peak_bytes;
    assert!(peak_bytes > 1024, "too small to test: {peak_bytes}");

    for limit_bytes in [0, 1024, peak_bytes / 2, peak_bytes - 1] {
        let tight = Budget::unlimited().with_memory_limit(limit_bytes);
        let out = exact(&sep, None, &mut tight.meter(), &mut |_| {});
        assert_eq!(out.stopped, Some(StopReason::Memory), "limit {limit_bytes}");
        assert!(!out.is_complete());
        assert!(out.stats.peak_bytes > limit_bytes, "limit {limit_bytes}");
    }

    let at_peak = Budget::unlimited().with_memory_limit(peak_bytes);
    let out = exact(&sep, None, &mut at_peak.meter(), &mut |_| {});
    assert_eq!(out.stopped, None);
    assert_eq!(out.best.map(|b| b.cost_g), Some(optimum));
}

/// Another solve holds most of the shared account: this solve's big rung no longer fits what
/// is left and is abandoned with `Memory` (by the rung worker, and skipped by the greedy
/// sweep that a second worker runs from 6 aircraft), its small rungs still answer, and when
/// it returns it has given back everything it charged. What is left is less than any one
/// aircraft's set of the big rung, so that the big rung never holds a byte of it and the
/// small rung fits whatever the two workers' timing.
#[test]
fn a_rung_over_what_is_left_of_the_shared_account_is_abandoned() {
    let c = roundabout(8);
    let small = Discretisation::new(2, 1, 1);
    let big = Discretisation::new(4, 2, 2);
    let ladder = [small, big];
    let big_bytes = sets_bytes(&c, big);
    let big_instance = Instance::generate(&c, big, &Budget::unlimited()).expect("generates");
    let smallest_big_set = big_instance
        .sets()
        .iter()
        .map(|s| s.heap_bytes() + s.len() * SEPARATION_BYTES_PER_TRAJECTORY)
        .min()
        .expect("aircraft");
    drop(big_instance);
    let left_bytes = smallest_big_set - 1;
    // Two workers may hold the small rung at once, each with a meter's granule and a memo.
    let small_need =
        2 * (sets_bytes(&c, small) + exact_peak_bytes(&c, small)) + 4 * CHARGE_GRANULE_BYTES;
    assert!(small_need < left_bytes, "{small_need} {left_bytes}");
    let account = Arc::new(MemoryAccount::new(4 * big_bytes));
    let other_solve = account
        .try_charge(4 * big_bytes - left_bytes)
        .expect("fits");

    let sink = Collect::default();
    let budget = Budget::unlimited().with_memory_account(Arc::clone(&account));
    let cfg = AnytimeConfig {
        ladder: ladder.to_vec(),
        workers: 2,
        ..AnytimeConfig::default()
    };
    let r = solve_anytime(&c, &cfg, &budget, &sink);

    assert_eq!(r.stop, DriverStop::Exhausted);
    let phases = last_phases(&sink, &ladder);
    let [Some(first), Some(abandoned)] = &phases[..] else {
        panic!("a rung was never reported: {phases:?}");
    };
    assert_eq!(first.phase, Phase::Finished);
    assert_eq!(abandoned.phase, Phase::Abandoned(StopReason::Memory));
    let improvements = sink.improvements();
    assert!(!improvements.is_empty());
    assert!(improvements.iter().all(|i| i.discretisation == small));
    assert!(account.peak_bytes() <= account.limit_bytes());
    assert_eq!(account.used_bytes(), other_solve.bytes(), "all given back");

    // The same solve with the other one gone: the big rung fits and finishes.
    drop(other_solve);
    let sink = Collect::default();
    solve_anytime(&c, &cfg, &budget, &sink);
    let phases = last_phases(&sink, &ladder);
    assert_eq!(
        phases[1].as_ref().map(|p| p.phase),
        Some(Phase::Finished),
        "{phases:?}"
    );
    assert_eq!(account.used_bytes(), 0);
}

/// The exact search's memo is charged to the shared account too: with the sets in and too
/// little left for the memo, the search stops with `Memory`, not the process.
#[test]
fn the_search_memo_is_charged_to_the_shared_account() {
    let c = roundabout(4);
    let d = Discretisation::new(4, 2, 3);
    let sets = sets_at(&c, d);
    let check_nm = c.separation.horizontal_nm + lumberjack_core::instance::SOLVER_MARGIN_NM;
    let sep = Separation::new(&c, sets.iter().collect(), check_nm);
    let full = exact(&sep, None, &mut Budget::unlimited().meter(), &mut |_| {});
    let peak_bytes = full.stats.peak_bytes;
    assert!(peak_bytes > 4 * CHARGE_GRANULE_BYTES);

    let account = Arc::new(MemoryAccount::new(peak_bytes / 2));
    let b = Budget::unlimited().with_memory_account(Arc::clone(&account));
    let out = exact(&sep, None, &mut b.meter(), &mut |_| {});
    assert_eq!(out.stopped, Some(StopReason::Memory));
    assert_eq!(account.used_bytes(), 0, "the meter gave its charge back");

    let roomy = Arc::new(MemoryAccount::new(2 * peak_bytes));
    let b = Budget::unlimited().with_memory_account(Arc::clone(&roomy));
    let out = exact(&sep, None, &mut b.meter(), &mut |_| {});
    assert_eq!(out.stopped, None);
    assert_eq!(out.best.map(|s| s.cost_g), full.best.map(|s| s.cost_g));
    assert!(roomy.peak_bytes() >= peak_bytes);
}
