//! How the advice will be flown (issue 12): when the first order may come at the earliest,
//! how late a pilot may execute an order, and the bank angle turns are flown at. The plan keeps
//! point turns and orders on time (the API's motion rule); these assumptions set how much
//! room the plan must leave around each aircraft so that the separation it promises holds for
//! any execution within them (`trajectory::flown`). Data and its checks only.

use super::{Checker, ModelError};

/// The assumptions as requested. The default is the paper's idealised world: orders from
/// t = 0, executed on time, point turns.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExecutionSpec {
    /// No order before this, seconds from the state time: the freeze horizon (the shell sets
    /// it from the state's age, the deadline and the controller's reaction time).
    pub earliest_order_s: f64,
    /// Every order may be executed up to this late (pilot response), seconds.
    pub execution_delay_s: f64,
    /// Turns are flown as arcs at this bank angle; `None`: point turns.
    pub bank_deg: Option<f64>,
}

/// The validated assumptions.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Execution {
    pub earliest_order_s: f64,
    pub execution_delay_s: f64,
    pub bank_deg: Option<f64>,
}

/// The latest freeze horizon accepted: an hour, beyond any look-ahead.
pub const MAX_EARLIEST_ORDER_S: f64 = 3600.0;
/// The longest execution delay accepted: two minutes, far beyond a pilot's 5-15 s.
pub const MAX_EXECUTION_DELAY_S: f64 = 120.0;
/// Bank angles accepted: airliners fly 15-30 degrees en route.
pub const BANK_RANGE_DEG: (f64, f64) = (5.0, 45.0);

impl ExecutionSpec {
    pub(super) fn validate(&self, c: &Checker) -> Result<Execution, ModelError> {
        let (lo, hi) = BANK_RANGE_DEG;
        Ok(Execution {
            earliest_order_s: c.range(
                "earliest_order_s",
                self.earliest_order_s,
                0.0,
                MAX_EARLIEST_ORDER_S,
                "s",
            )?,
            execution_delay_s: c.range(
                "execution_delay_s",
                self.execution_delay_s,
                0.0,
                MAX_EXECUTION_DELAY_S,
                "s",
            )?,
            bank_deg: match self.bank_deg {
                Some(b) => Some(c.range("bank_deg", b, lo, hi, "degrees")?),
                None => None,
            },
        })
    }
}

/// An order an aircraft is already planned to fly, seconds from the state time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedOrder {
    pub t_s: f64,
    pub kind: PlannedKind,
}

/// What a planned order asks: the same orders as the solver's (`trajectory::OrderKind`),
/// given by their effect. Turns are signed (right positive), speeds are true airspeeds, and a
/// direct order names its route point by index (the last is the exit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlannedKind {
    Turn {
        turn_deg: f64,
    },
    Speed {
        speed_kt: f64,
    },
    TurnAndSpeed {
        turn_deg: f64,
        speed_kt: f64,
    },
    Direct {
        to: u8,
        speed_kt: f64,
    },
    /// Climb to `level_ft` (issue 13): refused if the aircraft would have to descend.
    Climb {
        level_ft: f64,
    },
    /// Descend to `level_ft`: refused if the aircraft would have to climb.
    Descend {
        level_ft: f64,
    },
}

/// An advisory's orders as core data, for one aircraft: what a superseding request carries
/// over.
#[derive(Debug, Clone, PartialEq)]
pub struct AircraftPlan {
    pub callsign: String,
    /// Length of the aircraft's route (points before the exit) in the request it was solved
    /// for: `Direct` orders index it.
    pub route_len: usize,
    /// Seconds from the state time of the request it was solved for.
    pub orders: Vec<PlannedOrder>,
}

/// The plan of an advisory: every aircraft's orders.
pub type Plan = Vec<AircraftPlan>;

/// Gives each aircraft of `spec` matched by callsign in `plan` (solved for a picture taken
/// `shift_s` earlier) the orders it is still to fly: re-timed to the new picture, those
/// already given dropped (the new state reflects them), direct orders re-indexed on the
/// route points still ahead. An aircraft whose old direct point has been passed keeps no
/// plan. The spec is then validated as any other: a plan that no longer fits is refused
/// there, and the caller decides what to do without it.
pub fn carry_over(spec: &mut super::ConflictSpec, plan: &[AircraftPlan], shift_s: f64) {
    for ac in &mut spec.aircraft {
        let Some(old) = plan.iter().find(|p| p.callsign == ac.callsign) else {
            continue;
        };
        // Routes list the points still ahead: passed ones leave from the front.
        let Some(passed) = old.route_len.checked_sub(ac.motion.route.len()) else {
            continue;
        };
        ac.motion.planned = reindex(retime(&old.orders, shift_s), passed);
    }
}

/// The orders of an old plan as seen `shift_s` later: times moved back by it, and those
/// already given (now in the past) dropped.
fn retime(old_orders: &[PlannedOrder], shift_s: f64) -> Vec<PlannedOrder> {
    old_orders
        .iter()
        .map(|o| PlannedOrder {
            t_s: o.t_s - shift_s,
            kind: o.kind,
        })
        .filter(|o| o.t_s >= 0.0)
        .collect()
}

/// `orders` with their `Direct` route points re-indexed after `passed` points were passed;
/// none when a direct order's point is among them.
fn reindex(orders: Vec<PlannedOrder>, passed: usize) -> Vec<PlannedOrder> {
    let mut out = Vec::with_capacity(orders.len());
    for mut o in orders {
        if let PlannedKind::Direct { to, speed_kt } = o.kind {
            let Some(to) = usize::from(to)
                .checked_sub(passed)
                .and_then(|t| u8::try_from(t).ok())
            else {
                return Vec::new();
            };
            o.kind = PlannedKind::Direct { to, speed_kt };
        }
        out.push(o);
    }
    out
}

/// The largest turn a planned order may give, as for the solver's own orders.
pub const MAX_PLANNED_TURN_DEG: f64 = 90.0;

/// Checks a plan: times ascending from 0, turns of at most 90 degrees, speeds positive and
/// subsonic, route points that exist, and a direct order last (the way back to the route).
pub(super) fn validate_planned(
    c: &Checker,
    planned: &[PlannedOrder],
    route_points: usize,
) -> Result<Vec<PlannedOrder>, ModelError> {
    let mut last_t = 0.0;
    for (k, o) in planned.iter().enumerate() {
        let at = |field: &str| format!("planned/{k}/{field}");
        c.range(&at("t_s"), o.t_s, last_t, MAX_EARLIEST_ORDER_S, "s")?;
        last_t = o.t_s;
        let (turn, speed) = match o.kind {
            PlannedKind::Turn { turn_deg } => (Some(turn_deg), None),
            PlannedKind::Speed { speed_kt } => (None, Some(speed_kt)),
            PlannedKind::TurnAndSpeed { turn_deg, speed_kt } => (Some(turn_deg), Some(speed_kt)),
            PlannedKind::Climb { level_ft } | PlannedKind::Descend { level_ft } => {
                c.range(
                    &at("level_ft"),
                    level_ft,
                    super::MIN_ALTITUDE_FT,
                    super::MAX_ALTITUDE_FT,
                    "ft",
                )?;
                (None, None)
            }
            PlannedKind::Direct { to, speed_kt } => {
                if usize::from(to) >= route_points {
                    return Err(c.err(at("to"), "is not a route point of this aircraft"));
                }
                (None, Some(speed_kt))
            }
        };
        if let Some(t) = turn {
            let m = MAX_PLANNED_TURN_DEG;
            c.range(&at("turn_deg"), t, -m, m, "degrees")?;
        }
        if let Some(v) = speed {
            c.range(&at("speed_kt"), v, 1.0, super::MAX_TAS_KT, "kt")?;
        }
    }
    match planned.last() {
        None
        | Some(PlannedOrder {
            kind: PlannedKind::Direct { .. },
            ..
        }) => Ok(planned.to_vec()),
        Some(_) => Err(c.err(
            format!("planned/{}", planned.len() - 1),
            "the last planned order must be a direct order back to the route",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Re-timing drops the orders already given and moves the rest back; a direct order
    /// follows its route point as points are passed, and a plan whose point was passed goes.
    #[test]
    fn an_old_plan_is_retimed_and_reindexed() {
        let order = |t_s, kind| PlannedOrder { t_s, kind };
        let turn = PlannedKind::Turn { turn_deg: 10.0 };
        let direct = |to| PlannedKind::Direct {
            to,
            speed_kt: 450.0,
        };
        let old = [order(0.0, turn), order(60.0, turn), order(120.0, direct(2))];
        let shifted = retime(&old, 30.0);
        assert_eq!(shifted, vec![order(30.0, turn), order(90.0, direct(2))]);
        assert_eq!(
            reindex(shifted.clone(), 1),
            vec![order(30.0, turn), order(90.0, direct(1))]
        );
        assert!(reindex(shifted, 3).is_empty());
        assert!(retime(&old, 121.0).is_empty());
    }
}
