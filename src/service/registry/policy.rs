//! Stability (the service's stream policy, [`StreamPolicy`], the request's fields as parsed; the core pushes every
//! improvement and knows nothing of it): a controller cannot re-read a plan every half
//! second, so a new advisory replaces the last one streamed only when
//! - it is the first, or follows a best effort (safety first: a controller facing a
//!   conflict needs a separated plan now), or is proven optimal: streamed at once;
//! - or else it saves at least the *threshold*, the larger of the request's
//!   `min_improvement_kg` (default 1 kg) and `min_improvement_pct` (default 5 %) of the last
//!   streamed advisory's extra fuel, and at least `min_interval_s` (default 1 s) has passed
//!   since the last one streamed; found sooner, it is *held* and the best held is streamed
//!   when the interval is over ([`Solve::release_due`], called by a timer of the pool).
//!
//! Any other improvement is held, not sent; the held one (the best found) is sent just
//! before `done`, whatever ends the solve, so that the best found is always the last advisory
//! a client reads. Ties go to the plan shown: a candidate that saves less than the
//! threshold never replaces it while the solve runs (so an equal cost never does).
//!
//! Why these defaults (measured): `docs/benchmarks.md`, "The stream's defaults".

use std::time::Instant;

use crate::wire::{AdvisoryDto, StreamPolicy};

/// What to do with an advisory that may replace the last one sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Verdict {
    Send,
    HoldUntil(Instant),
    HoldToEnd,
}

/// The numbers that rank advisories in the stream.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rank {
    pub(super) separated: bool,
    pub(super) extra_fuel_kg: f64,
    pub(super) cost_g: i64,
    pub(super) proven_optimal: bool,
}

impl Rank {
    pub(super) fn of_dto(a: &AdvisoryDto) -> Self {
        Self {
            separated: a.separated,
            extra_fuel_kg: a.extra_fuel_kg,
            cost_g: a.cost_g,
            proven_optimal: a.proven_optimal,
        }
    }
}

/// Whether `new` may replace `prev` in the stream. A separated advisory always replaces a
/// best effort, never the other way round; best efforts follow each other in the driver's
/// order (a larger separation kept first, then less fuel). Among separated advisories: the
/// driver's cost in grams never rises, but the kilograms are a float sum of other roundings,
/// so the promise is held on the number the client sees; and after a takeover the driver
/// starts again from the top of its ladder with the best stored advisory as incumbent, so
/// only a strictly cheaper one (or the same cost newly proven optimal) is news.
pub(super) fn replaces(prev: Rank, new: Rank) -> bool {
    match (prev.separated, new.separated) {
        (true, true) => {
            let not_better = new.cost_g > prev.cost_g
                || (new.cost_g == prev.cost_g && (prev.proven_optimal || !new.proven_optimal));
            new.extra_fuel_kg <= prev.extra_fuel_kg && !not_better
        }
        (true, false) => false,
        (false, _) => true,
    }
}

/// What to do with `new`, which [`replaces`] `prev` (the last sent, at `sent_at`): send it
/// now if it follows a best effort (the first separated advisory, or a best effort that
/// loses less: safety, not fuel) or is proven optimal; else, if it saves at least the
/// policy's threshold, send it once the policy's interval since `prev` is over; else hold it
/// to the end (a tie, or nearly: the plan shown stays).
pub(super) fn verdict(
    policy: &StreamPolicy,
    prev: Rank,
    new: Rank,
    sent_at: Option<Instant>,
) -> Verdict {
    if !prev.separated || new.proven_optimal {
        return Verdict::Send;
    }
    if prev.extra_fuel_kg - new.extra_fuel_kg < policy.threshold_kg(prev.extra_fuel_kg) {
        return Verdict::HoldToEnd;
    }
    match sent_at.map(|at| at + policy.min_interval) {
        Some(due) if due > Instant::now() => Verdict::HoldUntil(due),
        _ => Verdict::Send,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::metrics::Metrics;
    use crate::service::registry::fixtures::{adv, adv_proven, ordered, KG_ONLY};
    use crate::service::registry::*;
    use crate::wire::DoneReason;
    use crate::wire::WireTime;
    use lumberjack_core::model::AircraftPlan;

    /// An advisory is stamped with its emission, and one whose order would be due sooner
    /// than `reaction_s` after it is not sent (nor when held and released by `done`).
    #[test]
    fn no_advisory_is_sent_with_an_order_due_within_the_reaction_time() {
        let m = Metrics::new();
        let s = Solve::new("r".into(), Instant::now(), 1.0);
        let before = WireTime::now();
        assert_eq!(s.push_advisory(ordered(10.0, 60.0), &m), Pushed::Sent(1));
        let emitted = s.read(|log| {
            let json = &log.latest.as_ref().expect("sent").json;
            let v: serde_json::Value = serde_json::from_str(json).expect("json");
            WireTime::parse(v["emitted_at"].as_str().expect("stamped")).expect("a time")
        });
        // Written to the millisecond, truncated.
        assert!(
            emitted >= before.plus_s(-0.001) && emitted <= WireTime::now(),
            "{emitted}"
        );
        assert_ne!(s.push_advisory(ordered(5.0, 5.0), &m), Pushed::Sent(2));
        s.set_policy(StreamPolicy {
            min_improvement_kg: 100.0,
            ..StreamPolicy::EVERY
        });
        assert_eq!(s.push_advisory(ordered(4.0, 60.0), &m), Pushed::Held);
        let late = Solve::new("l".into(), Instant::now(), 1.0);
        late.set_policy(StreamPolicy {
            min_improvement_kg: 100.0,
            ..StreamPolicy::EVERY
        });
        assert_eq!(late.push_advisory(ordered(10.0, 60.0), &m), Pushed::Sent(1));
        assert_eq!(late.push_advisory(ordered(4.0, 9.0), &m), Pushed::Held);
        let done = late.finish(DoneReason::Deadline, &m).expect("done");
        assert_eq!(done.advisories, 1, "the held one is too late by now");
        // Idealised requests (`reaction_s: null`) promise nothing of the kind.
        let idealised = Solve::new("i".into(), Instant::now(), 1.0);
        let mut now_due = ordered(10.0, 0.0);
        now_due.assumptions.reaction_s = None;
        assert_eq!(idealised.push_advisory(now_due, &m), Pushed::Sent(1));
    }

    #[test]
    fn numbers_advisories_and_never_lets_fuel_rise() {
        let m = Metrics::new();
        let s = Solve::new("a".into(), Instant::now(), 1.0);
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Sent(1));
        assert_eq!(s.push_advisory(adv(10.5), &m), Pushed::Suppressed);
        // A best effort never replaces a separated advisory, and is replaced by any.
        let effort = |kg| AdvisoryDto {
            separated: false,
            ..adv(kg)
        };
        assert_eq!(s.push_advisory(effort(1.0), &m), Pushed::Suppressed);
        let under_way = Solve::new("b".into(), Instant::now(), 1.0);
        assert_eq!(under_way.push_advisory(effort(1.0), &m), Pushed::Sent(1));
        assert_eq!(under_way.push_advisory(adv(30.0), &m), Pushed::Sent(2));
        // The same cost again is no news (a resumed driver finding the incumbent again)...
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Suppressed);
        // ... unless it is now proven optimal.
        assert_eq!(s.push_advisory(adv_proven(10.0, true), &m), Pushed::Sent(2));
        assert_eq!(s.push_advisory(adv(4.0), &m), Pushed::Sent(3));
        let done = s.finish(DoneReason::Exhausted, &m).expect("first finish");
        assert_eq!(done.advisories, 3);
        assert!(
            s.finish(DoneReason::Deadline, &m).is_none(),
            "done only once"
        );
        assert_eq!(s.push_advisory(adv(1.0), &m), Pushed::Closed);
        assert!(!s.push_event(Event::Progress("{}".into())));
        s.read(|log| {
            let seqs: Vec<u64> = log.advisories_after(1).map(|a| a.seq).collect();
            assert_eq!(seqs, vec![2, 3]);
            assert_eq!(
                log.done.as_ref().map(|d| d.dto.reason),
                Some(DoneReason::Exhausted)
            );
        });
        assert!(m
            .render()
            .expect("renders")
            .contains("lumberjack_solves_total{reason=\"exhausted\"} 1"));
    }

    /// Small improvements are held, not streamed; a large one, a proven optimum or the
    /// first separated one after best efforts is streamed; the latest held one (the best) is
    /// streamed just before `done`, whatever ends the solve.
    #[test]
    fn small_improvements_are_held_and_the_best_is_sent_before_done() {
        let m = Metrics::new();
        let sent_kg = |s: &Solve| -> Vec<f64> {
            s.read(|log| log.advisories_after(0).map(|a| a.extra_fuel_kg).collect())
        };
        for reason in [
            DoneReason::Deadline,
            DoneReason::Cancelled,
            DoneReason::Superseded,
        ] {
            let s = Solve::new("s".into(), Instant::now(), 1.0);
            s.set_policy(KG_ONLY);
            let effort = AdvisoryDto {
                separated: false,
                ..adv(3.0)
            };
            assert_eq!(s.push_advisory(effort, &m), Pushed::Sent(1));
            assert_eq!(
                s.push_advisory(adv(20.0), &m),
                Pushed::Sent(2),
                "first separated"
            );
            assert_eq!(s.push_advisory(adv(19.5), &m), Pushed::Held);
            // Worse than the held one: not even held.
            assert_eq!(s.push_advisory(adv(19.8), &m), Pushed::Suppressed);
            assert_eq!(
                s.push_advisory(adv(18.0), &m),
                Pushed::Sent(3),
                "2 kg saved"
            );
            assert_eq!(s.push_advisory(adv(17.6), &m), Pushed::Held);
            assert_eq!(s.push_advisory(adv(17.2), &m), Pushed::Held);
            assert_eq!(sent_kg(&s), vec![3.0, 20.0, 18.0]);
            let done = s.finish(reason, &m).expect("ends");
            assert_eq!(
                sent_kg(&s),
                vec![3.0, 20.0, 18.0, 17.2],
                "the best before done"
            );
            assert_eq!(done.advisories, 4);
        }
        // A proven optimum is sent however little it saves; nothing is held after it.
        let s = Solve::new("p".into(), Instant::now(), 1.0);
        s.set_policy(KG_ONLY);
        s.push_advisory(adv(5.0), &m);
        assert_eq!(s.push_advisory(adv(4.9), &m), Pushed::Held);
        assert_eq!(s.push_advisory(adv_proven(4.8, true), &m), Pushed::Sent(2));
        assert_eq!(
            s.finish(DoneReason::Exhausted, &m).map(|d| d.advisories),
            Some(2)
        );
    }

    /// The relative threshold: a saving under `min_improvement_pct` of the streamed extra
    /// fuel is held to the end however many kg it is; the larger threshold wins.
    #[test]
    fn a_saving_below_the_percentage_is_held_to_the_end() {
        let m = Metrics::new();
        let s = Solve::new("r".into(), Instant::now(), 1.0);
        s.set_policy(StreamPolicy {
            min_improvement_kg: 1.0,
            min_improvement_pct: 5.0,
            min_interval: Duration::ZERO,
        });
        assert_eq!(s.push_advisory(adv(100.0), &m), Pushed::Sent(1));
        assert_eq!(s.push_advisory(adv(95.5), &m), Pushed::Held, "4.5 kg < 5 %");
        assert!(s.release_at().is_none(), "held to the end, not to a time");
        assert_eq!(
            s.push_advisory(adv(95.0), &m),
            Pushed::Sent(2),
            "5 kg = 5 %"
        );
        // Near zero the kilograms rule: 5 % of 10 kg is less than 1 kg.
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Sent(3));
        assert_eq!(s.push_advisory(adv(9.2), &m), Pushed::Held);
        assert_eq!(s.push_advisory(adv(9.0), &m), Pushed::Sent(4));
        s.finish(DoneReason::Deadline, &m);
        assert_eq!(s.read(|log| log.advisories), 4, "nothing held at the end");
    }

    /// The interval: an improvement worth sending that comes too soon is held until the
    /// interval since the last one sent is over, then the best held is sent (by the pool's
    /// timer); a proven optimum goes out at once; the plan kept is the one sent.
    #[test]
    fn an_improvement_too_soon_is_sent_when_the_interval_is_over() {
        let m = Metrics::new();
        let s = Solve::new("i".into(), Instant::now(), 1.0);
        s.set_policy(StreamPolicy {
            min_interval: Duration::from_secs(60),
            ..KG_ONLY
        });
        let plan = |callsign: &str| {
            Some(Arc::new(vec![AircraftPlan {
                callsign: callsign.into(),
                route_len: 0,
                orders: Vec::new(),
            }]))
        };
        let push = |kg, p| s.push_planned(adv(kg), p, &m);
        assert_eq!(push(50.0, plan("A")), Pushed::Sent(1), "the first at once");
        assert_eq!(push(40.0, plan("B")), Pushed::Held);
        let due = s.release_at().expect("a time to send it");
        assert!(due > Instant::now() + Duration::from_secs(50));
        assert_eq!(
            push(39.5, plan("C")),
            Pushed::Held,
            "the best held, same time"
        );
        assert_eq!(s.release_at(), Some(due));
        assert_eq!(s.release_due(Instant::now(), &m), None, "not yet");
        assert_eq!(s.release_due(due, &m), Some(2));
        assert_eq!(s.release_due(due, &m), None, "sent once");
        assert_eq!(s.best_plan(), plan("C"), "the plan of the one sent");
        assert_eq!(
            s.read(|log| log.latest.as_ref().map(|a| a.extra_fuel_kg)),
            Some(39.5)
        );
        // A new interval from there; a proven optimum does not wait for it.
        assert_eq!(push(30.0, plan("D")), Pushed::Held);
        assert_eq!(
            s.push_planned(adv_proven(29.0, true), plan("E"), &m),
            Pushed::Sent(3)
        );
        assert!(s.release_at().is_none(), "nothing held after it");
        assert_eq!(s.best_plan(), plan("E"));
    }
}
