//! Best effort for a conflict that no separated set of trajectories resolves: a pair already
//! closer than the minima at the state time, or locked traffic that leaves no way out. The
//! answer then keeps the smallest separation of the pairs that cannot be separated as large
//! as possible, keeps every other pair at the full minima, and spends the least fuel doing
//! so; it is flagged as not separated (its advisory lists the losses) and never presented as
//! a resolution.
//!
//! How: the pairs that cannot be separated are those with no compatible pair of
//! trajectories at all; the largest minimum `s` they can all keep is found by bisection on
//! `s`, each step an exact search with their horizontal minimum relaxed to `s`; then, keeping
//! `s`, the earliest time `T` after which they keep the full minima again, by bisection on
//! `T`. Fuel decides among what is left. When even no horizontal minimum for them leaves no
//! solution (the impossibility involves three aircraft or more), every pair is relaxed.
//!
//! That second case is usually a search space too small for the traffic (24 aircraft
//! through one point on the ladder's first rung), which the next rung resolves; its
//! bisection, an exact search per step over every pair relaxed, took 4.6 s there and held
//! back the first separated plan behind it. So it runs for at most a slice (the anytime
//! driver starts at [`EVERYONE_SLICE`] and doubles it each time one gives way, so traffic
//! no rung separates still gets its best effort) and answers with the widest minimum found
//! by then. Pairs that cannot be separated on their
//! own (a real loss the state imposes) get the whole budget.
//!
//! This module reads an [`Instance`] and runs the exact search; it may not touch I/O.

use std::time::Duration;

use crate::instance::{Instance, SOLVER_MARGIN_NM};
use crate::search::{exact, Budget, Solution, StopReason};
use crate::separation::Separation;

/// Steps of the bisection on the minimum kept: 5 NM / 2^7, about 0.04 NM.
const BISECTIONS: usize = 7;
/// Steps of the bisection on the time the minima are restored: a 15-minute look-ahead / 2^8,
/// about 4 s.
const RESTORE_BISECTIONS: usize = 8;

/// The first slice of the best effort with every pair relaxed (see the module doc); the
/// anytime driver doubles it each time one gives way.
pub const EVERYONE_SLICE: Duration = Duration::from_millis(250);

/// What [`best_effort`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum Effort {
    Found(BestEffort),
    /// The slice with every pair relaxed ran out before any minimum was kept.
    GaveWay,
    /// No set of trajectories at all (an aircraft with no legal trajectory), or none even
    /// with no horizontal minimum.
    None,
}

/// The best-effort solution of an instance with no separated one.
#[derive(Debug, Clone, PartialEq)]
pub struct BestEffort {
    pub solution: Solution,
    /// The horizontal minimum the relaxed pairs keep (at least), NM.
    pub kept_nm: f64,
    /// From when on they keep the full minima again (the end of the look-ahead when never).
    pub restored_s: f64,
    /// The pairs whose minimum was relaxed, lower index first.
    pub relaxed: Vec<(usize, usize)>,
}

/// The best-effort solution; the search with every pair relaxed runs for at most `slice`.
pub fn best_effort(
    instance: &Instance<'_>,
    budget: &Budget,
    slice: Duration,
) -> Result<Effort, StopReason> {
    let base = instance.separation();
    let n = base.aircraft();
    if (0..n).any(|i| base.set(i).is_empty()) {
        return Ok(Effort::None);
    }
    let stuck = inseparable_pairs(&base, budget)?;
    let everyone: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| ((i + 1)..n).map(move |j| (i, j)))
        .filter(|&(i, j)| base.interacts(i, j))
        .collect();
    if !stuck.is_empty() {
        if let found @ Effort::Found(_) = widest(instance, &stuck, budget, budget)? {
            return Ok(found);
        }
    }
    if everyone.is_empty() {
        return Ok(Effort::None);
    }
    match budget.sliced(slice) {
        Some(part) => widest(instance, &everyone, budget, &part),
        None => widest(instance, &everyone, budget, budget),
    }
}

/// The pairs of aircraft that no two of their trajectories keep separated.
fn inseparable_pairs(
    sep: &Separation<'_>,
    budget: &Budget,
) -> Result<Vec<(usize, usize)>, StopReason> {
    let n = sep.aircraft();
    let mut out = Vec::new();
    for i in 0..n {
        for j in (i + 1)..n {
            if !sep.interacts(i, j) {
                continue;
            }
            let len = sep.set(j).len();
            // Every trajectory of j: whole words, then the bits of the last one.
            let mut mask = vec![u64::MAX; len / 64];
            if !len.is_multiple_of(64) {
                mask.push((1u64 << (len % 64)) - 1);
            }
            let mut row = vec![0u64; mask.len()];
            let mut any = false;
            for a in 0..sep.set(i).len() {
                budget.check()?;
                sep.fill_row(i, a, j, &mask, &mut row);
                if row.iter().any(|w| *w != 0) {
                    any = true;
                    break;
                }
            }
            if !any {
                out.push((i, j));
            }
        }
    }
    Ok(out)
}

/// The exact search's optimum with the horizontal minimum of `relaxed` lowered to `kept_nm`
/// until `until_s` (zero: no horizontal minimum at all, even a pair at one point passes).
fn solve_relaxed(
    instance: &Instance<'_>,
    relaxed: &[(usize, usize)],
    budget: &Budget,
    kept_nm: f64,
    until_s: f64,
) -> Result<Option<Solution>, StopReason> {
    let mut sep = instance.separation();
    let check_nm = if kept_nm > 0.0 {
        kept_nm + SOLVER_MARGIN_NM
    } else {
        0.0
    };
    sep.relax(relaxed, check_nm, until_s);
    let out = exact(&sep, None, &mut budget.meter(), &mut |_| {});
    match out.stopped {
        Some(r) => Err(r),
        None => Ok(out.best),
    }
}

/// The cheapest solution keeping the largest relaxed minimum for `relaxed` and the full
/// minima again as early as possible, the full minima elsewhere; `None` when even no
/// horizontal minimum for them leaves no solution. Searches on `part` (the solve's
/// `budget` or a slice of it): when the slice alone runs out, the bisections stop and the
/// best found so far is the answer ([`Effort::GaveWay`] while it keeps no minimum at all).
fn widest(
    instance: &Instance<'_>,
    relaxed: &[(usize, usize)],
    budget: &Budget,
    part: &Budget,
) -> Result<Effort, StopReason> {
    let full_nm = instance.separation().separation_nm();
    let horizon_s = instance
        .sets()
        .iter()
        .flat_map(|s| s.t_exit_s.iter().copied())
        .fold(0.0, f64::max);
    let solve_at = |kept_nm, until_s| solve_relaxed(instance, relaxed, part, kept_nm, until_s);
    // Only the slice ran out: the solve goes on.
    let sliced_out = |r: StopReason| r == StopReason::Deadline && budget.check().is_ok();
    let always = f64::INFINITY;
    let mut best = match solve_at(0.0, always) {
        Ok(Some(sol)) => sol,
        Ok(None) => return Ok(Effort::None),
        Err(r) if sliced_out(r) => return Ok(Effort::GaveWay),
        Err(r) => return Err(r),
    };
    // The largest minimum they can keep...
    let (mut lo, mut hi) = (0.0, full_nm - SOLVER_MARGIN_NM);
    let mut cut = false;
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        match solve_at(mid, always) {
            Ok(Some(sol)) => {
                lo = mid;
                best = sol;
            }
            Ok(None) => hi = mid,
            Err(r) if sliced_out(r) => {
                cut = true;
                break;
            }
            Err(r) => return Err(r),
        }
    }
    // ...and the earliest time from which they keep the full one again.
    let (mut early, mut late) = (0.0, horizon_s);
    for _ in 0..RESTORE_BISECTIONS {
        if cut {
            break;
        }
        let mid = 0.5 * (early + late);
        match solve_at(lo, mid) {
            Ok(Some(sol)) => {
                late = mid;
                best = sol;
            }
            Ok(None) => early = mid,
            Err(r) if sliced_out(r) => cut = true,
            Err(r) => return Err(r),
        }
    }
    if cut && lo == 0.0 {
        // Cut before any minimum was kept: nothing better than flying on is known yet.
        return Ok(Effort::GaveWay);
    }
    Ok(Effort::Found(BestEffort {
        solution: best,
        kept_nm: lo,
        restored_s: late,
        relaxed: relaxed.to_vec(),
    }))
}

#[cfg(test)]
mod tests {
    use super::{inseparable_pairs, widest, Effort};
    use crate::instance::Instance;
    use crate::search::StopReason;
    use std::time::Duration;

    use crate::anytime::{
        default_ladder, solve_anytime, AnytimeConfig, Collect, Improvement, Producer,
    };
    use crate::model::tests::{crossing_spec, spec_aircraft};
    use crate::model::{Conflict, Limits};
    use crate::search::Budget;

    fn solve(c: &Conflict) -> Vec<Improvement> {
        let cfg = AnytimeConfig {
            ladder: default_ladder().into_iter().take(3).collect(),
            workers: 1,
            ..AnytimeConfig::default()
        };
        let sink = Collect::default();
        solve_anytime(c, &cfg, &Budget::unlimited(), &sink);
        sink.improvements()
    }

    /// 24 aircraft through one point on the ladder's first rung: no separated set, yet no
    /// pair inseparable on its own, so the best effort relaxes every pair. When its slice
    /// runs out it gives way (`None`, the solve goes on to the next rung) instead of holding
    /// the worker for the seconds its bisection takes; a stop of the solve itself is still
    /// a stop.
    #[test]
    fn the_everyone_relaxed_best_effort_gives_way_when_its_slice_ends() {
        let spec = crate::scenario::roundabout(24, 1, crate::scenario::Noise::PAPER);
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let disc = crate::trajectory::Discretisation::new(2, 1, 1);
        let instance = Instance::generate(&c, disc, &Budget::unlimited()).expect("generated");
        let sep = instance.separation();
        let solve = |b: &Budget| crate::search::exact(&sep, None, &mut b.meter(), &mut |_| {});
        assert!(
            solve(&Budget::unlimited()).best.is_none(),
            "no separated set"
        );
        assert!(inseparable_pairs(&sep, &Budget::unlimited())
            .expect("ok")
            .is_empty());
        let everyone: Vec<(usize, usize)> = (0..24)
            .flat_map(|i| ((i + 1)..24).map(move |j| (i, j)))
            .filter(|&(i, j)| sep.interacts(i, j))
            .collect();
        let solve_budget = Budget::unlimited().with_timeout(Duration::from_secs(3600));
        let spent = solve_budget.sliced(Duration::ZERO).expect("a slice");
        assert_eq!(
            widest(&instance, &everyone, &solve_budget, &spent),
            Ok(Effort::GaveWay)
        );
        let over = Budget::unlimited().with_timeout(Duration::ZERO);
        assert_eq!(
            widest(&instance, &everyone, &over, &over),
            Err(StopReason::Deadline)
        );
    }

    #[test]
    fn a_pair_already_too_close_gets_a_flagged_best_effort_that_keeps_what_it_has() {
        let mut spec = crossing_spec();
        // Side by side, 3 NM apart, same level, same way.
        spec.aircraft = vec![
            spec_aircraft("AFR123", (-40.0, 0.0), (40.0, 0.0)),
            spec_aircraft("BAW456", (-40.0, 3.0), (40.0, 3.0)),
        ];
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let imps = solve(&c);
        let last = imps.last().expect("a best effort is streamed");
        assert!(imps.iter().all(|i| i.producer == Producer::BestEffort));
        let adv = &last.advisory;
        assert!(!adv.separated);
        let loss = adv.losses.first().expect("the loss is reported");
        assert_eq!(loss.pair, [0, 1]);
        assert_eq!(loss.from_s, 0.0);
        assert!(loss.to_s > 0.0 && loss.to_s < 600.0, "{loss:?}");
        // Nothing is lost beyond what the state imposes: the pair never gets closer.
        assert!(loss.min_separation_nm > 2.95, "{loss:?}");
        assert!(adv.min_separation_nm.is_some_and(|d| d > 2.95));
    }

    #[test]
    fn two_locked_aircraft_in_conflict_are_reported_and_the_others_kept_separated() {
        let mut spec = crossing_spec();
        spec.aircraft[0].motion.locked = true;
        spec.aircraft[1].motion.locked = true;
        spec.aircraft
            .push(spec_aircraft("EZY789", (-40.0, 20.0), (40.0, -20.0)));
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let imps = solve(&c);
        let adv = &imps.last().expect("a best effort").advisory;
        assert!(!adv.separated);
        assert!(
            adv.losses.iter().all(|l| l.pair == [0, 1]),
            "{:?}",
            adv.losses
        );
        assert!(!adv.losses.is_empty());
    }
}
