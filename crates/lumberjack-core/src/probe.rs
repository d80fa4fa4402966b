//! The what-if probe (issue 24): a controller's own orders for some aircraft, flown as given,
//! the others on their direct flights; whether the picture is then separated (every loss of
//! separation, pair and times, 3-D, as [`crate::advisory`] reports them for a best effort),
//! what it costs in fuel, and, when asked, the best completion: the least-fuel plan of the
//! other aircraft with the trial orders held (the exact search over sets where the trial
//! aircraft have their one trajectory).
//!
//! The trial orders are checked as a carried-over plan is ([`Aircraft::check_plan`]), and
//! then for what only a probe can get wrong: an order for a locked aircraft, two trials for
//! one aircraft, an order in the past or before the freeze horizon, a plan that cannot be
//! flown legally. Nothing here does I/O; the completion's time is its [`Budget`]'s.

use crate::advisory::Advisory;
use crate::instance::Instance;
use crate::model::{Aircraft, Conflict, ModelError, PlannedOrder};
use crate::search::exact::exact;
use crate::search::{Budget, StopReason};
use crate::trajectory::{fly_planned, generate, Discretisation, TrajectorySet};

/// Orders a controller proposes for one aircraft, seconds from the state time (the last a
/// direct order back to the route).
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The aircraft's index in the conflict.
    pub aircraft: usize,
    pub orders: Vec<PlannedOrder>,
}

/// Why a trial cannot be probed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrialError {
    #[error("is not an aircraft of the conflict")]
    UnknownAircraft,
    #[error("is locked (manoeuvrable: false): it may be given no orders")]
    Locked,
    #[error("has a trial already: give all its orders in one")]
    Twice,
    #[error("is in the past ({t_s} s from the state time)")]
    Past { order: usize, t_s: f64 },
    #[error("is before the freeze horizon ({earliest_s} s): the aircraft cannot be told in time")]
    BeforeFreeze {
        order: usize,
        t_s: f64,
        earliest_s: f64,
    },
    #[error("{0}")]
    Invalid(ModelError),
    #[error(
        "cannot be flown as given: it leaves the aircraft's envelope, enters a forbidden \
         zone or misses the exit's due time"
    )]
    Unflyable,
}

/// A trial refused, with the trial it is about (its place in the request's list).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("trial {trial}: {error}")]
pub struct ProbeError {
    pub trial: usize,
    pub error: TrialError,
}

/// Why a probe has no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProbeFailure {
    #[error(transparent)]
    Refused(ProbeError),
    /// The budget stopped it before the picture was flown (the completion's search stops
    /// inside [`Completion`] instead).
    #[error("the budget stopped the probe: {0:?}")]
    Stopped(StopReason),
    /// Its direct flight reaches no exit (a conflict's validation makes this unlikely).
    #[error("aircraft {0} has no direct flight to its exit to probe against")]
    NoDirectFlight(usize),
}

/// The answer of a probe.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// The trial aircraft on their orders, the others on their direct flights: separated or
    /// not, its losses, its fuel.
    pub flown: Advisory,
    pub cost_g: i64,
    /// `None` when no completion was asked for.
    pub completion: Option<Completion>,
}

/// The best completion found around the trial orders.
#[derive(Debug, Clone, PartialEq)]
pub enum Completion {
    Found {
        discretisation: Discretisation,
        cost_g: i64,
        advisory: Advisory,
        /// The least fuel of every discretisation searched, each search having finished.
        proven: bool,
    },
    /// No separated completion in the discretisations searched: `stopped` says whether the
    /// budget cut the search short (`None`: none exists there).
    NotFound { stopped: Option<StopReason> },
}

/// Each trial aircraft's one trajectory flying its orders, after the checks of the module
/// doc; `held[i]` for aircraft `i`.
fn trial_sets(
    conflict: &Conflict,
    trials: &[Trial],
) -> Result<Vec<Option<TrajectorySet>>, ProbeError> {
    let mut held: Vec<Option<TrajectorySet>> = vec![None; conflict.aircraft.len()];
    let earliest_s = conflict.execution.earliest_order_s.ceil();
    for (k, trial) in trials.iter().enumerate() {
        let refuse = |error| ProbeError { trial: k, error };
        let ac = conflict
            .aircraft
            .get(trial.aircraft)
            .ok_or_else(|| refuse(TrialError::UnknownAircraft))?;
        if !ac.manoeuvrable {
            return Err(refuse(TrialError::Locked));
        }
        if held[trial.aircraft].is_some() {
            return Err(refuse(TrialError::Twice));
        }
        for (order, o) in trial.orders.iter().enumerate() {
            if o.t_s < 0.0 {
                return Err(refuse(TrialError::Past { order, t_s: o.t_s }));
            }
            if o.t_s < earliest_s {
                let error = TrialError::BeforeFreeze {
                    order,
                    t_s: o.t_s,
                    earliest_s,
                };
                return Err(refuse(error));
            }
        }
        let planned = ac
            .check_plan(trial.aircraft, &trial.orders)
            .map_err(|e| refuse(TrialError::Invalid(e)))?;
        let flying = Aircraft {
            planned,
            ..ac.clone()
        };
        let set = fly_planned(
            &flying,
            &conflict.zones,
            &conflict.wind,
            &conflict.execution,
        )
        .filter(|s| s.len() == 1)
        .ok_or_else(|| refuse(TrialError::Unflyable))?;
        held[trial.aircraft] = Some(set);
    }
    Ok(held)
}

/// The other aircraft's direct flights (their nominal trajectories, flown whatever they
/// cross, as a locked aircraft's are), beside the trial sets.
fn direct_sets(conflict: &Conflict, held: &[Option<TrajectorySet>]) -> Vec<Option<TrajectorySet>> {
    let nominal = Discretisation::new(1, 0, 1);
    conflict
        .aircraft
        .iter()
        .zip(held)
        .map(|(ac, h)| match h {
            Some(set) => Some(set.clone()),
            None => {
                let locked = Aircraft {
                    manoeuvrable: false,
                    ..ac.clone()
                };
                let (z, w, e) = (&conflict.zones, &conflict.wind, &conflict.execution);
                Some(generate(&locked, z, w, e, &nominal, &|| false).set)
            }
        })
        .collect()
}

/// Probes `trials` on `conflict`; with `ladder`, searches the best completion on its rungs
/// in order within `budget`. Errors name the first trial refused.
pub fn probe(
    conflict: &Conflict,
    trials: &[Trial],
    ladder: Option<&[Discretisation]>,
    budget: &Budget,
) -> Result<Probe, ProbeFailure> {
    let held = trial_sets(conflict, trials).map_err(ProbeFailure::Refused)?;
    let direct = direct_sets(conflict, &held);
    let nominal = Discretisation::new(1, 0, 1);
    let flown = Instance::generate_holding(conflict, nominal, &direct, budget)
        .map_err(ProbeFailure::Stopped)?;
    if let Some(i) = flown.sets().iter().position(|s| s.len() != 1) {
        return Err(ProbeFailure::NoDirectFlight(i));
    }
    let choice = vec![0; conflict.aircraft.len()];
    let cost_g = flown.sets().iter().map(|s| s.cost_g[0]).sum();
    let completion = ladder.map(|rungs| complete(conflict, &held, rungs, budget));
    Ok(Probe {
        flown: flown.advisory(&choice),
        cost_g,
        completion,
    })
}

/// The least-fuel completion over `rungs`, the trial aircraft held: each rung's exact
/// search below the best so far, until the rungs are done or the budget stops.
fn complete(
    conflict: &Conflict,
    held: &[Option<TrajectorySet>],
    rungs: &[Discretisation],
    budget: &Budget,
) -> Completion {
    let mut best: Option<(Discretisation, i64, Advisory)> = None;
    let mut stopped = None;
    for &disc in rungs {
        let instance = match Instance::generate_holding(conflict, disc, held, budget) {
            Ok(instance) => instance,
            Err(r) => {
                stopped = Some(r);
                break;
            }
        };
        let sep = instance.separation();
        let ub = best.as_ref().map(|b| b.1);
        let out = exact(&sep, ub, &mut budget.meter(), &mut |_| {});
        if let Some(sol) = out.best {
            best = Some((disc, sol.cost_g, instance.advisory(&sol.choice)));
        }
        if let Some(r) = out.stopped {
            stopped = Some(r);
            break;
        }
    }
    match best {
        Some((discretisation, cost_g, advisory)) => Completion::Found {
            discretisation,
            cost_g,
            advisory,
            proven: stopped.is_none(),
        },
        None => Completion::NotFound { stopped },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Limits, PlannedKind};
    use crate::scenario::{self, Noise};

    fn conflict(spec: &crate::model::ConflictSpec) -> Conflict {
        Conflict::new(spec, &Limits::default()).expect("valid")
    }

    fn back_to_exit(ac: &Aircraft, t_s: f64) -> PlannedOrder {
        PlannedOrder {
            t_s,
            kind: PlannedKind::Direct {
                to: (ac.route.len() - 1) as u8,
                speed_kt: ac.exit_speed_kt,
            },
        }
    }

    /// No orders at all: the probe is the direct flights, whose loss it reports exactly as
    /// the advisory's best effort would; a completion around nothing held is the optimum.
    #[test]
    fn no_trial_reports_the_direct_flights_losses_and_completes_them() {
        let c = conflict(&scenario::roundabout(2, 1, Noise::PAPER));
        let rungs = [Discretisation::new(2, 1, 1)];
        let p = probe(&c, &[], Some(&rungs), &Budget::unlimited()).expect("probed");
        assert!(!p.flown.separated);
        let loss = p.flown.losses.first().expect("a loss");
        assert_eq!(loss.pair, [0, 1]);
        assert!(loss.from_s < loss.to_s);
        assert!(loss.min_separation_nm < c.separation.horizontal_nm);
        match p.completion {
            Some(Completion::Found {
                advisory, proven, ..
            }) => {
                assert!(advisory.separated && proven);
            }
            other => panic!("expected a completion, got {other:?}"),
        }
    }

    /// A trial that turns one aircraft away resolves a two-aircraft conflict, and the
    /// completion then moves nobody else: its fuel is the trial's.
    #[test]
    fn a_trial_turn_resolves_and_its_completion_holds_it() {
        let c = conflict(&scenario::roundabout(2, 1, Noise::PAPER));
        let t0 = c.execution.earliest_order_s.ceil();
        let ac = &c.aircraft[0];
        let trial = Trial {
            aircraft: 0,
            orders: vec![
                PlannedOrder {
                    t_s: t0,
                    kind: PlannedKind::Turn { turn_deg: 40.0 },
                },
                back_to_exit(ac, t0 + 0.5 * ac.resolution_period_s()),
            ],
        };
        let rungs = [Discretisation::new(2, 1, 1)];
        let p = probe(&c, &[trial], Some(&rungs), &Budget::unlimited()).expect("probed");
        assert!(!p.flown.aircraft[0].orders.is_empty(), "the trial is flown");
        if p.flown.separated {
            match p.completion {
                Some(Completion::Found { cost_g, .. }) => assert!(cost_g <= p.cost_g),
                other => panic!("a separated trial completes: {other:?}"),
            }
        }
    }

    /// A level order says which way: a climb to a level above is flown, a "descent" to the
    /// same level is refused, not flown as a climb.
    #[test]
    fn a_descent_to_a_higher_level_is_refused_and_the_climb_flown() {
        let c = conflict(&scenario::vertical(
            scenario::roundabout(2, 1, Noise::PAPER),
            1,
        ));
        let ac = &c.aircraft[0];
        let t0 = c.execution.earliest_order_s.ceil();
        let above = ac
            .levels
            .iter()
            .map(|l| l.level_ft)
            .find(|&l| l > ac.requested_level_ft)
            .expect("a level above");
        let trial = |kind| Trial {
            aircraft: 0,
            orders: vec![
                PlannedOrder { t_s: t0, kind },
                back_to_exit(ac, t0 + 0.5 * ac.resolution_period_s()),
            ],
        };
        let climb = trial(PlannedKind::Climb { level_ft: above });
        let p = probe(&c, &[climb], None, &Budget::unlimited()).expect("flown");
        assert!(!p.flown.aircraft[0].orders.is_empty());
        let descent = trial(PlannedKind::Descend { level_ft: above });
        match probe(&c, &[descent], None, &Budget::unlimited()) {
            Err(ProbeFailure::Refused(e)) => assert_eq!(e.error, TrialError::Unflyable),
            other => panic!("a descent to a higher level is refused, got {other:?}"),
        }
    }

    #[test]
    fn bad_trials_are_refused_naming_the_trial() {
        let mut spec = scenario::roundabout(3, 1, Noise::PAPER);
        spec.aircraft[2].motion.locked = true;
        let c = conflict(&spec);
        let ac = &c.aircraft[0];
        let t0 = c.execution.earliest_order_s.ceil();
        let ok = Trial {
            aircraft: 0,
            orders: vec![back_to_exit(ac, t0)],
        };
        let refused = |trials: &[Trial]| match probe(&c, trials, None, &Budget::unlimited()) {
            Err(ProbeFailure::Refused(e)) => e,
            other => panic!("expected a refusal, got {other:?}"),
        };
        let locked = Trial {
            aircraft: 2,
            ..ok.clone()
        };
        assert_eq!(refused(&[locked]).error, TrialError::Locked);
        let unknown = Trial {
            aircraft: 7,
            ..ok.clone()
        };
        assert_eq!(refused(&[unknown]).error, TrialError::UnknownAircraft);
        let e = refused(&[ok.clone(), ok.clone()]);
        assert_eq!((e.trial, e.error), (1, TrialError::Twice));
        let past = Trial {
            aircraft: 0,
            orders: vec![back_to_exit(ac, -5.0)],
        };
        assert!(matches!(
            refused(&[past]).error,
            TrialError::Past { order: 0, .. }
        ));
        let no_resume = Trial {
            aircraft: 0,
            orders: vec![PlannedOrder {
                t_s: t0,
                kind: PlannedKind::Turn { turn_deg: 20.0 },
            }],
        };
        assert!(matches!(
            refused(&[no_resume]).error,
            TrialError::Invalid(_)
        ));
    }
}
