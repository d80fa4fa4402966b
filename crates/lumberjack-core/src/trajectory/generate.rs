//! Enumerates every trajectory of one aircraft within a [`Discretisation`], keeps the legal
//! ones and costs them.
//!
//! A trajectory is a sequence of orders at the segment starts `t_k = k * T / p` (whole
//! seconds, `T` the aircraft's resolution period): at each, either a manoeuvre (at most `m`
//! in all), Do-Nothing, or Straight-to-end, which ends the order list; at `t_p`
//! Straight-to-end is forced. Straight-to-end is a direct order to a route point still ahead
//! (the next one, or after a manoeuvre any later one: rejoining further on may save fuel),
//! after which the navigation flies the rest of the route. Before its first order an aircraft
//! flies its route, or holds its heading if it is on one; after a manoeuvre it holds the
//! heading ordered. With no manoeuvre at all, only the direct order at `t_0` is kept (waiting
//! on the route before rejoining it is the same path), except for an aircraft on a heading,
//! which may be told to rejoin at any `t_k`; its nominal trajectory rejoins at `t_p`.
//!
//! Vertical orders (issue 13) join the manoeuvres when the aircraft may be cleared to other
//! levels ([`Aircraft::levels`]): at a segment start, `climb`/`descend` to one of the levels
//! [`Discretisation::vertical_manoeuvres`] reaches, or, after such a change, back to the
//! requested level; each counts as one of the `m` manoeuvres. The aircraft keeps flying its
//! route or its heading meanwhile, so a one-order vertical trajectory exists on every rung
//! with `m >= 1`, the first of the ladder included.
//!
//! Legality: every commanded speed within the envelope (and above the wind), no leg entering
//! a forbidden zone (within its vertical extent), exit reached by its due time; levels within
//! the type's ceiling and the request's band (they are [`Aircraft::levels`]). Straight-to-end aims for the exit speed,
//! and goes faster (up to the envelope) only when that is needed to arrive in time. A locked
//! aircraft has one trajectory, its nominal one, whatever its legality. How the legs are flown
//! (wind, climbs, route points) is [`super::flight`]'s.

use super::flight::{Clearance, Flight, Nav};
use super::flown;
use super::{Discretisation, Leg, Manoeuvre, Order, OrderKind, TrajectoryRef};
use crate::geometry::PointNm;
use crate::geometry::{self, normalise_heading_deg, VectorNm};
use crate::model::isa::{Rounding, SpokenSpeed};
use crate::model::{
    Aircraft, AircraftFuel, Corridor, Execution, ForbiddenZone, PlannedKind, PlannedOrder, Wind,
};

/// All legal trajectories of one aircraft, sorted by cost (then by generation order), as
/// plain arrays for the separation hot loop.
#[derive(Debug, Clone)]
pub struct TrajectorySet {
    /// Legs of all trajectories, back to back; trajectory `i` owns
    /// `legs[leg_offsets[i]..leg_offsets[i + 1]]`.
    pub legs: Vec<Leg>,
    pub leg_offsets: Vec<u32>,
    pub orders: Vec<Order>,
    pub order_offsets: Vec<u32>,
    pub t_exit_s: Vec<f64>,
    pub fuel_kg: Vec<f64>,
    /// Fuel in whole grams: the integer cost shared by every solver and by the `.wcsp` export.
    pub cost_g: Vec<i64>,
    /// Fuel of the direct flight at the requested speed (legal or not).
    pub direct_fuel_kg: f64,
    /// Index of the direct flight in this set, when it is legal.
    pub direct_index: Option<usize>,
    /// How many candidate trajectories were enumerated, legal or not.
    pub enumerated: usize,
}

impl TrajectorySet {
    pub fn len(&self) -> usize {
        self.t_exit_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_exit_s.is_empty()
    }

    pub fn legs_of(&self, i: usize) -> &[Leg] {
        &self.legs[self.leg_offsets[i] as usize..self.leg_offsets[i + 1] as usize]
    }

    pub fn orders_of(&self, i: usize) -> &[Order] {
        &self.orders[self.order_offsets[i] as usize..self.order_offsets[i + 1] as usize]
    }

    pub fn get(&self, i: usize) -> TrajectoryRef<'_> {
        TrajectoryRef {
            legs: self.legs_of(i),
            orders: self.orders_of(i),
            t_exit_s: self.t_exit_s[i],
            fuel_kg: self.fuel_kg[i],
        }
    }

    /// Extra fuel over the direct flight.
    pub fn extra_fuel_kg(&self, i: usize) -> f64 {
        self.fuel_kg[i] - self.direct_fuel_kg
    }

    /// Bytes held, for memory budgets.
    pub fn heap_bytes(&self) -> usize {
        self.legs.capacity() * std::mem::size_of::<Leg>()
            + self.orders.capacity() * std::mem::size_of::<Order>()
            + (self.leg_offsets.capacity() + self.order_offsets.capacity()) * 4
            + self.t_exit_s.capacity() * 24
    }
}

/// The outcome of generation for one aircraft.
#[derive(Debug, Clone)]
pub struct Generated {
    pub set: TrajectorySet,
    /// True when generation stopped early because the caller asked it to.
    pub interrupted: bool,
}

/// A point of the enumeration to come back to: the lengths of the leg and order lists and
/// the last leg as it was (a branch may rewrite it in place).
struct Mark {
    legs: usize,
    orders: usize,
    last_leg: Leg,
}

struct Builder<'a> {
    ac: &'a Aircraft,
    zones: &'a [ForbiddenZone],
    exec: &'a Execution,
    manoeuvres: Vec<Manoeuvre>,
    /// Level changes offered (empty when the aircraft has no other level).
    vertical: Vec<Manoeuvre>,
    slot_s: Vec<f64>,
    max_orders: u8,
    flight: Flight<'a>,
    orders: Vec<Order>,
    out: Candidates,
    enumerated: usize,
    stop: &'a dyn Fn() -> bool,
    interrupted: bool,
    /// The legs of the candidate being kept, with their buffers (reused).
    scratch: Vec<Leg>,
    /// The aircraft's corridor, when it has one ([`Aircraft::corridor`]).
    corridor: Option<CorridorCheck>,
}

/// The test of [`Corridor`]: the nominal positions on the corridor's grid.
#[derive(Debug, Clone)]
struct CorridorCheck {
    nominal: Vec<PointNm>,
    step_s: f64,
    width_nm: Vec<f64>,
}

impl CorridorCheck {
    /// `None` when the aircraft's nominal trajectory cannot be flown (then nothing is split
    /// on it and no corridor is needed).
    fn new(
        ac: &Aircraft,
        corridor: &Corridor,
        zones: &[ForbiddenZone],
        wind: &Wind,
        exec: &Execution,
    ) -> Option<Self> {
        let mut locked = ac.clone();
        locked.manoeuvrable = false;
        locked.corridor = None;
        let set = generate(
            &locked,
            zones,
            wind,
            exec,
            &Discretisation::new(1, 0, 1),
            &|| false,
        )
        .set;
        if set.len() != 1 {
            return None;
        }
        Some(Self {
            nominal: positions(set.legs_of(0), corridor.step_s, corridor.width_nm.len()),
            step_s: corridor.step_s,
            width_nm: corridor.width_nm.clone(),
        })
    }

    /// True when `legs` stay within the corridor at every time `t_k` of its grid, with the
    /// buffer they keep until `t_(k+1)` (buffers only grow along a trajectory: the buffer of
    /// the leg flown at `t_(k+1)` is the largest until then).
    fn holds(&self, legs: &[Leg]) -> bool {
        let mut k = 0;
        let mut next = 0;
        self.nominal
            .iter()
            .zip(&self.width_nm)
            .enumerate()
            .all(|(step, (&p, &width_nm))| {
                let t_s = step as f64 * self.step_s;
                while k + 1 < legs.len() && legs[k + 1].t0_s <= t_s {
                    k += 1;
                }
                let t_next_s = t_s + self.step_s;
                next = next.max(k);
                while next + 1 < legs.len() && legs[next + 1].t0_s <= t_next_s {
                    next += 1;
                }
                (legs[k].position_at(t_s) - p).norm() + legs[next].buffer_nm <= width_nm
            })
    }
}

/// Positions along `legs` at `0, step, ..` (`count` of them; the last leg goes on
/// straight).
fn positions(legs: &[Leg], step_s: f64, count: usize) -> Vec<PointNm> {
    let mut k = 0;
    (0..count)
        .map(|step| {
            let t_s = step as f64 * step_s;
            while k + 1 < legs.len() && legs[k + 1].t0_s <= t_s {
                k += 1;
            }
            legs[k].position_at(t_s)
        })
        .collect()
}

#[derive(Default)]
struct Candidates {
    legs: Vec<Leg>,
    leg_offsets: Vec<u32>,
    orders: Vec<Order>,
    order_offsets: Vec<u32>,
    t_exit_s: Vec<f64>,
    fuel_kg: Vec<f64>,
    /// The orders' weights, g ([`crate::model::OrderWeights`]).
    weight_g: Vec<i64>,
    direct: Option<usize>,
}

/// Generates the legal trajectories of `ac` in `wind`, flown under `exec` (no order before
/// its freeze horizon; each leg's buffer for the way it will be flown). `stop` is polled
/// every few hundred candidates; when it returns true the set so far is returned with
/// `interrupted` set. A locked aircraft gets its nominal trajectory only, legal or not: it
/// will fly it anyway; so does an aircraft that leaves before the freeze horizon.
pub fn generate(
    ac: &Aircraft,
    zones: &[ForbiddenZone],
    wind: &Wind,
    exec: &Execution,
    disc: &Discretisation,
    stop: &dyn Fn() -> bool,
) -> Generated {
    let slot_s = slots_s(ac, exec, disc);
    let (flight, mut state) = Flight::start(ac, wind, exec.execution_delay_s);
    let mut b = Builder {
        ac,
        zones,
        exec,
        manoeuvres: disc.manoeuvres(),
        vertical: if ac.levels.is_empty() {
            Vec::new()
        } else {
            disc.vertical_manoeuvres()
        },
        slot_s,
        max_orders: disc.max_orders,
        flight,
        orders: Vec::with_capacity(8),
        out: Candidates::default(),
        enumerated: 0,
        stop,
        interrupted: false,
        scratch: Vec::new(),
        corridor: ac
            .corridor
            .as_ref()
            .filter(|_| ac.manoeuvrable)
            .and_then(|c| CorridorCheck::new(ac, c, zones, wind, exec)),
    };
    b.out.leg_offsets.push(0);
    b.out.order_offsets.push(0);
    let start = state;
    // Until the freeze horizon the aircraft flies as it does now.
    let gone = b.flight.advance(&mut state, b.slot_s[0]).is_some();
    let direct_fuel_kg = b.direct_fuel_kg(state);
    if ac.manoeuvrable && !gone {
        b.visit(0, 0, state);
    } else {
        b.restore_to_start();
        b.nominal(start);
    }
    let interrupted = b.interrupted;
    let enumerated = b.enumerated;
    Generated {
        set: b.out.into_sorted(direct_fuel_kg, enumerated),
        interrupted,
    }
}

/// The one trajectory of `ac` flying its planned orders ([`Aircraft::planned`]) under `exec`,
/// when that is still legal: every order at or after the freeze horizon, speeds within the
/// envelope, no zone entered, the exit reached by its due time. `None` otherwise, or when the
/// aircraft has no plan.
pub fn fly_planned(
    ac: &Aircraft,
    zones: &[ForbiddenZone],
    wind: &Wind,
    exec: &Execution,
) -> Option<TrajectorySet> {
    let first = ac.planned.first()?;
    if first.t_s < exec.earliest_order_s.ceil() {
        return None;
    }
    let (flight, state) = Flight::start(ac, wind, exec.execution_delay_s);
    let mut b = Builder {
        ac,
        zones,
        exec,
        manoeuvres: Vec::new(),
        vertical: Vec::new(),
        slot_s: vec![first.t_s],
        max_orders: 0,
        flight,
        orders: Vec::with_capacity(ac.planned.len()),
        out: Candidates::default(),
        enumerated: 0,
        stop: &|| false,
        interrupted: false,
        scratch: Vec::new(),
        corridor: ac
            .corridor
            .as_ref()
            .filter(|_| ac.manoeuvrable)
            .and_then(|c| CorridorCheck::new(ac, c, zones, wind, exec)),
    };
    b.out.leg_offsets.push(0);
    b.out.order_offsets.push(0);
    let mut reference = state;
    b.flight.advance(&mut reference, first.t_s);
    let direct_fuel_kg = b.direct_fuel_kg(reference);
    b.restore_to_start();
    b.fly_plan(state, &ac.planned)?;
    Some(b.out.into_sorted(direct_fuel_kg, 1))
}

/// The segment starts: `p + 1` instants from the freeze horizon `t0` to the end of the
/// resolution period (at least a second per segment), in whole seconds.
fn slots_s(ac: &Aircraft, exec: &Execution, disc: &Discretisation) -> Vec<f64> {
    let t0 = exec.earliest_order_s.ceil();
    let p = f64::from(disc.segments);
    let end = ac.resolution_period_s().max(t0 + p);
    let seg_s = ((end - t0) / p).round().max(1.0);
    (0..=disc.segments)
        .map(|k| t0 + f64::from(k) * seg_s)
        .collect()
}

impl Candidates {
    fn into_sorted(self, direct_fuel_kg: f64, enumerated: usize) -> TrajectorySet {
        let n = self.t_exit_s.len();
        let cost_g: Vec<i64> = self
            .fuel_kg
            .iter()
            .zip(&self.weight_g)
            .map(|(f, w)| (f * 1000.0).round() as i64 + w)
            .collect();
        let mut order: Vec<usize> = (0..n).collect();
        // Stable sort: equal costs keep generation order, so results are deterministic.
        order.sort_by_key(|&i| cost_g[i]);
        let mut set = TrajectorySet {
            legs: Vec::with_capacity(self.legs.len()),
            leg_offsets: Vec::with_capacity(n + 1),
            orders: Vec::with_capacity(self.orders.len()),
            order_offsets: Vec::with_capacity(n + 1),
            t_exit_s: Vec::with_capacity(n),
            fuel_kg: Vec::with_capacity(n),
            cost_g: Vec::with_capacity(n),
            direct_fuel_kg,
            direct_index: None,
            enumerated,
        };
        set.leg_offsets.push(0);
        set.order_offsets.push(0);
        for (new, &old) in order.iter().enumerate() {
            let (l0, l1) = (
                self.leg_offsets[old] as usize,
                self.leg_offsets[old + 1] as usize,
            );
            set.legs.extend_from_slice(&self.legs[l0..l1]);
            set.leg_offsets.push(set.legs.len() as u32);
            let (o0, o1) = (
                self.order_offsets[old] as usize,
                self.order_offsets[old + 1] as usize,
            );
            set.orders.extend_from_slice(&self.orders[o0..o1]);
            set.order_offsets.push(set.orders.len() as u32);
            set.t_exit_s.push(self.t_exit_s[old]);
            set.fuel_kg.push(self.fuel_kg[old]);
            set.cost_g.push(cost_g[old]);
            if self.direct == Some(old) {
                set.direct_index = Some(new);
            }
        }
        set
    }
}

impl Builder<'_> {
    /// Where the enumeration stands before a branch: restoring it undoes the branch.
    fn mark(&self) -> Mark {
        Mark {
            legs: self.flight.legs.len(),
            orders: self.orders.len(),
            last_leg: self.flight.last_leg(),
        }
    }

    /// Back to the aircraft's first leg, as [`Flight::start`] left it.
    fn restore_to_start(&mut self) {
        self.flight.legs.truncate(1);
        self.orders.clear();
    }

    fn restore(&mut self, mark: &Mark) {
        let legs = &mut self.flight.legs;
        legs.truncate(mark.legs);
        let last = legs.len() - 1;
        legs[last] = mark.last_leg;
        self.orders.truncate(mark.orders);
    }

    /// True when even a dash to the exit at top speed with the strongest wind behind would
    /// arrive late: a lower bound of the remaining time, so no legal trajectory is cut.
    fn too_late(&self, t_s: f64) -> bool {
        let pos = self.flight.last_leg().position_at(t_s);
        let remaining_nm = (self.ac.exit - pos).norm();
        let fastest_kt = self.ac.perf.max_speed_kt + self.flight.strongest_wind_kt;
        t_s + remaining_nm * 3600.0 / fastest_kt > self.ac.due_s
    }

    /// The direct orders at slot `k` (time `t`): to each route point the aircraft may rejoin
    /// from `state`, each then flown to the exit.
    fn directs(&mut self, k: usize, used: u8, state: Clearance, t: f64, mark: &Mark) {
        // Without a manoeuvre, a direct order later than t_0 is the same path as the
        // navigation's, except for an aircraft on a heading, which holds it until told.
        if used > 0 || k == 0 || self.ac.on_heading {
            let last_point = (self.ac.route.len() - 1) as u8;
            // Rejoining further on is an order of its own: only after a manoeuvre.
            let farthest = if used == 0 {
                state.next_point
            } else {
                last_point
            };
            // A vertical order leaves the navigation flying the route: a direct order to the
            // point it flies to is then its own path, the same at every slot until the next
            // order, so it is given at the first slot after the order only.
            let waited = k > 0
                && self
                    .orders
                    .last()
                    .is_some_and(|o| o.t_s < self.slot_s[k - 1]);
            for to in state.next_point..=farthest {
                if waited && state.nav == (Nav::Route { to }) {
                    continue;
                }
                let mut s = state;
                self.straight_to_end(&mut s, t, to, used, k == 0);
                self.restore(mark);
            }
        }
    }

    /// Enumerates every choice at slot `k` (Straight-to-end to each route point it may rejoin,
    /// Do-Nothing, each manoeuvre) and recurses into the next slot.
    fn visit(&mut self, k: usize, used: u8, state: Clearance) {
        if self.interrupted {
            return;
        }
        let t = self.slot_s[k];
        let mark = self.mark();
        if self.too_late(t) {
            return;
        }
        self.directs(k, used, state, t, &mark);
        let last = self.slot_s.len() - 1;
        if k == last {
            return;
        }
        let t_next = self.slot_s[k + 1];
        {
            let mut s = state;
            self.flight.advance(&mut s, t_next);
            self.visit(k + 1, used, s);
            self.restore(&mark);
        }
        if used >= self.max_orders {
            return;
        }
        for mi in 0..self.manoeuvres.len() {
            let Some((heading, target, kind)) =
                self.manoeuvre_order(self.manoeuvres[mi], &state, t)
            else {
                self.enumerated += 1;
                continue;
            };
            let mut s = state;
            self.flight.order(&mut s, t, heading, target);
            self.orders.push(Order { t_s: t, kind });
            self.flight.advance(&mut s, t_next);
            self.visit(k + 1, used + 1, s);
            self.restore(&mark);
            if self.interrupted {
                return;
            }
        }
        for vi in 0..self.vertical.len() {
            let Some(kind) = self.level_order(self.vertical[vi], &state, t) else {
                continue;
            };
            let mut s = state;
            self.fly_level(&mut s, t, kind);
            self.flight.advance(&mut s, t_next);
            self.visit(k + 1, used + 1, s);
            self.restore(&mark);
            if self.interrupted {
                return;
            }
        }
    }

    /// The climb or descent order of level manoeuvre `m` at `t_s`: to a level of
    /// [`Aircraft::levels`] other than the one cleared, or back to the requested level once
    /// level after a change; at the type's rate at the level it starts from. `None` when `m` has no level
    /// here.
    fn level_order(&self, m: Manoeuvre, state: &Clearance, t_s: f64) -> Option<OrderKind> {
        let ac = self.ac;
        let level_ft = match m {
            Manoeuvre::Level { steps } => ac.levels.iter().find(|c| c.steps == steps)?.level_ft,
            Manoeuvre::Resume => ac.requested_level_ft,
            _ => return None,
        };
        if (level_ft - state.cleared_ft()).abs() < 1.0 {
            return None;
        }
        // Only one change away from the requested level: a second order may only resume it,
        // and only once level at the first one's (turning a descent back half-way is not an
        // order a controller gives: the level cleared would never be flown).
        let changed = (state.cleared_ft() - ac.requested_level_ft).abs() >= 1.0;
        let resume = matches!(m, Manoeuvre::Resume);
        if changed != resume || (resume && !state.is_level_at(t_s)) {
            return None;
        }
        Some(self.vertical_kind(level_ft, state.altitude_at_ft(t_s)))
    }

    /// A climb or a descent from `alt_ft` to `level_ft`, at the type's rate there.
    fn vertical_kind(&self, level_ft: f64, alt_ft: f64) -> OrderKind {
        let vp = &self.ac.vertical_perf;
        if level_ft > alt_ft {
            OrderKind::Climb {
                level_ft,
                rate_fpm: vp.climb_fpm_at(alt_ft).round(),
            }
        } else {
            OrderKind::Descend {
                level_ft,
                rate_fpm: vp.descent_fpm.round(),
            }
        }
    }

    /// Flies a vertical order of `kind` at `t_s` and adds it to the orders.
    fn fly_level(&mut self, state: &mut Clearance, t_s: f64, kind: OrderKind) {
        let (level_ft, signed_fpm) = match kind {
            OrderKind::Climb { level_ft, rate_fpm } => (level_ft, rate_fpm),
            OrderKind::Descend { level_ft, rate_fpm } => (level_ft, -rate_fpm),
            _ => return,
        };
        self.flight.level_order(state, t_s, level_ft, signed_fpm);
        self.orders.push(Order { t_s, kind });
    }

    /// The heading, the speed target and the order of manoeuvre `m` given at `t_s`; `None`
    /// when it asks for a speed outside the envelope (or too slow for the wind met).
    fn manoeuvre_order(
        &self,
        m: Manoeuvre,
        state: &Clearance,
        t_s: f64,
    ) -> Option<(f64, f64, OrderKind)> {
        let perf = &self.ac.perf;
        let v_now = self.flight.speed_now(state, t_s);
        let (turn, pct) = match m {
            Manoeuvre::Turn { turn_deg } => (turn_deg, 0),
            Manoeuvre::Speed { pct } => (0, pct),
            Manoeuvre::TurnAndSpeed { turn_deg, pct } => (turn_deg, pct),
            Manoeuvre::Level { .. } | Manoeuvre::Resume => return None,
        };
        let heading = normalise_heading_deg(state.heading_deg + f64::from(turn));
        // A speed is ordered as a controller gives it (Mach or IAS, see `SpokenSpeed`), and
        // flown as the true airspeed that makes at the level.
        let alt_ft = self.flight.last_leg().altitude_at(t_s);
        let target = if pct == 0 {
            state.target_kt
        } else {
            let asked = v_now * (1.0 + f64::from(pct) / 100.0);
            SpokenSpeed::of_tas(asked, alt_ft, Rounding::Nearest).tas_kt(alt_ft)
        };
        let slowest = perf
            .min_speed_kt
            .max(self.flight.strongest_wind_kt + MIN_WIND_MARGIN_KT);
        let out_of_envelope = target < slowest || target > perf.max_speed_kt;
        if pct != 0 && (out_of_envelope || (target - v_now).abs() < 0.5) {
            return None;
        }
        let kind = match m {
            Manoeuvre::Turn { turn_deg } => OrderKind::Turn {
                turn_deg,
                heading_deg: heading,
            },
            Manoeuvre::Speed { pct } => OrderKind::Speed {
                pct,
                speed_kt: target,
            },
            Manoeuvre::TurnAndSpeed { turn_deg, pct } => OrderKind::TurnAndSpeed {
                turn_deg,
                heading_deg: heading,
                pct,
                speed_kt: target,
            },
            Manoeuvre::Level { .. } | Manoeuvre::Resume => return None,
        };
        Some((heading, target, kind))
    }

    /// Fuel of the direct order at the first slot to the next route point, whatever its
    /// legality: the reference of extra fuel.
    fn direct_fuel_kg(&mut self, state: Clearance) -> f64 {
        let mark = self.mark();
        let mut s = state;
        let t0 = self.slot_s[0];
        let (t_exit, _) =
            self.flight
                .fly_direct(&mut s, t0, state.next_point, self.ac.exit_speed_kt);
        let fuel = if t_exit.is_finite() {
            self.fuel_until(t_exit)
        } else {
            f64::NAN
        };
        self.restore(&mark);
        fuel
    }

    /// Appends a direct order to route point `to` at `t_s` and the legs after it; returns the
    /// exit time, or `None` when the exit cannot be reached by its due time within the
    /// envelope. The order aims for the exit speed, faster only when that is needed to
    /// arrive in time.
    fn fly_direct(&mut self, state: &mut Clearance, t_s: f64, to: u8) -> Option<f64> {
        let (ac, perf) = (self.ac, self.ac.perf);
        let mark = self.mark();
        let before = *state;
        let mut arrive = |b: &mut Self, target_kt: f64| {
            b.restore(&mark);
            *state = before;
            b.flight.fly_direct(state, t_s, to, target_kt)
        };
        // The aircraft's own speed is resumed as it is ("resume normal speed"); any other
        // speed is spoken, so flown as spoken.
        let alt_ft = self.flight.last_leg().altitude_at(t_s);
        let spoken = |kt: f64, r: Rounding| SpokenSpeed::of_tas(kt, alt_ft, r).tas_kt(alt_ft);
        let mut target = if ac.exit_speed_kt == ac.speed_kt {
            ac.exit_speed_kt
        } else {
            spoken(ac.exit_speed_kt, Rounding::Nearest)
        };
        let (mut t_exit, mut heading) = arrive(self, target);
        if t_exit > ac.due_s {
            if arrive(self, perf.max_speed_kt).0 > ac.due_s {
                self.restore(&mark);
                return None;
            }
            let (mut lo, mut hi) = (target, perf.max_speed_kt);
            for _ in 0..DUE_BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if arrive(self, mid).0 > ac.due_s {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            target = spoken(hi, Rounding::Up);
            if target > perf.max_speed_kt {
                target = spoken(perf.max_speed_kt, Rounding::Down);
            }
            (t_exit, heading) = arrive(self, target);
            if t_exit > ac.due_s {
                self.restore(&mark);
                return None;
            }
        }
        self.orders.push(Order {
            t_s,
            kind: OrderKind::Direct {
                to,
                heading_deg: heading,
                speed_kt: target,
            },
        });
        Some(t_exit)
    }

    /// Fuel until `t_exit`: each leg's, at its speeds, levels and vertical rate; and, for a
    /// trajectory leaving at another altitude than the aircraft's own profile, the fuel of the
    /// way back to it (zero without vertical orders): with the tables, the climb back from
    /// below only (`model::fuel`'s module doc); with the paper's model, either way.
    fn fuel_until(&self, t_exit: f64) -> f64 {
        let (perf, vp) = (&self.ac.perf, &self.ac.vertical_perf);
        let requested_ft = self.ac.requested_level_ft;
        let legs = &self.flight.legs;
        let mut fuel = 0.0;
        for (k, l) in legs.iter().enumerate() {
            let t1 = legs.get(k + 1).map_or(t_exit, |n| n.t0_s).min(t_exit);
            if t1 > l.t0_s {
                let speeds = (l.v0_kt, l.speed_at(t1));
                let (alt0, rate, d) = (l.alt_ft, l.rate_fpm, t1 - l.t0_s);
                fuel += match &self.ac.fuel {
                    AircraftFuel::Table(t) => t.fuel_kg(speeds, alt0, rate, d),
                    AircraftFuel::Paper => vp.fuel_kg(perf, speeds, alt0, rate, d, requested_ft),
                };
            }
        }
        let exit_leg = legs[legs.partition_point(|l| l.t0_s <= t_exit).saturating_sub(1)];
        let alt_ft = exit_leg.altitude_at(t_exit);
        let own_ft = self.ac.vertical.altitude_at_ft(t_exit);
        if (alt_ft - own_ft).abs() > 1e-6 {
            let speed_kt = exit_leg.speed_at(t_exit);
            fuel += match &self.ac.fuel {
                AircraftFuel::Table(t) => {
                    t.climb_back_kg(speed_kt, alt_ft, own_ft, vp.climb_fpm_at(alt_ft))
                }
                AircraftFuel::Paper => vp.return_fuel_kg(perf, speed_kt, alt_ft, own_ft),
            };
        }
        fuel
    }

    /// What the orders given cost on top of their fuel ([`crate::model::OrderWeights`]), g.
    fn weights_g(&self) -> i64 {
        let w = &self.ac.order_weights;
        let kg: f64 = self
            .orders
            .iter()
            .map(|o| match o.kind {
                OrderKind::Turn { .. } => w.turn_kg,
                OrderKind::Speed { .. } => w.speed_kg,
                OrderKind::TurnAndSpeed { .. } => w.turn_and_speed_kg,
                OrderKind::Climb { .. } => w.climb_kg,
                OrderKind::Descend { .. } => w.descend_kg,
                OrderKind::Direct { .. } => 0.0,
            })
            .sum();
        (kg * 1000.0).round() as i64
    }

    /// True when a leg before `t_exit` enters a zone. A speed change in a crosswind bends the
    /// ground track: such legs are tested as four chords.
    fn enters_zone(&self, t_exit: f64) -> bool {
        if self.zones.is_empty() {
            return false;
        }
        let legs = &self.flight.legs;
        legs.windows(2).take_while(|w| w[0].t0_s < t_exit).any(|w| {
            let (l, t1) = (w[0], w[1].t0_s);
            let bends = l.a_kt_per_s != 0.0 && l.wind_kt != VectorNm::zeros();
            let cuts = if bends { 4 } else { 1 };
            let (h0, h1) = (l.altitude_at(l.t0_s), l.altitude_at(t1));
            // A level change may be anywhere in its band as flown.
            let (b0, b1) = l.band.range_ft().unwrap_or((h0, h0));
            let (lo, hi) = (h0.min(h1).min(b0), h0.max(h1).max(b1));
            (0..cuts).any(|c| {
                let at = |k: usize| l.t0_s + (t1 - l.t0_s) * k as f64 / cuts as f64;
                let (a, b) = (l.position_at(at(c)), l.position_at(at(c + 1)));
                // A zone with a vertical extent is entered only by a leg that flies within it
                // (conservatively: anywhere the leg's levels overlap it).
                self.zones.iter().any(|z| {
                    hi >= z.floor_ft
                        && lo <= z.ceiling_ft
                        && geometry::segment_enters_polygon(a, b, &z.polygon)
                })
            })
        })
    }

    /// Straight-to-end at slot `t_s` after `used` manoeuvres; `first_slot`: at the first slot.
    fn straight_to_end(
        &mut self,
        state: &mut Clearance,
        t_s: f64,
        to: u8,
        used: u8,
        first_slot: bool,
    ) {
        self.enumerated += 1;
        if self.enumerated.is_multiple_of(256) && (self.stop)() {
            self.interrupted = true;
            return;
        }
        let heading_before = state.heading_deg;
        let Some(t_exit) = self.fly_direct(state, t_s, to) else {
            return;
        };
        // No order turns an aircraft by more than 90 degrees; the rejoin of an aircraft that
        // is on a heading already is the one way back to its route, whatever its turn.
        let ordered_deg = match self.orders.last().map(|o| o.kind) {
            Some(OrderKind::Direct { heading_deg, .. }) => heading_deg,
            _ => heading_before,
        };
        if used > 0 && turn_deg(heading_before, ordered_deg) > MAX_ORDER_TURN_DEG {
            return;
        }
        let is_direct = used == 0 && first_slot;
        if self.enters_zone(t_exit) {
            return;
        }
        self.keep(t_exit, is_direct);
    }

    /// Keeps the trajectory built as a candidate.
    fn keep(&mut self, t_exit: f64, is_direct: bool) {
        let mut legs = std::mem::take(&mut self.scratch);
        legs.clear();
        legs.extend_from_slice(&self.flight.legs);
        flown::set_buffers(&mut legs, &self.orders, self.exec, self.flight.wind());
        let room_nm = legs.last().map_or(0.0, |l| l.buffer_nm);
        // Buffers only grow along a trajectory: the last leg's is the largest.
        let nominal = is_direct || !self.ac.manoeuvrable;
        let outside = |c: &CorridorCheck| !c.holds(&legs);
        if self.ac.manoeuvrable && self.corridor.as_ref().is_some_and(outside)
            || !nominal && room_nm > MAX_PLAN_BUFFER_NM
        {
            self.scratch = legs;
            return;
        }
        let fuel = self.fuel_until(t_exit);
        let out = &mut self.out;
        if is_direct {
            out.direct = Some(out.t_exit_s.len());
        }
        out.legs.extend_from_slice(&legs);
        self.scratch = legs;
        out.leg_offsets.push(out.legs.len() as u32);
        out.orders.extend_from_slice(&self.orders);
        out.order_offsets.push(out.orders.len() as u32);
        out.t_exit_s.push(t_exit);
        out.fuel_kg.push(fuel);
        let weight_g = self.weights_g();
        self.out.weight_g.push(weight_g);
    }

    /// Flies a planned climb (`up` 1) or descent (`up` -1) to `level_ft` at `t_s`; `None`
    /// when it is no longer legal.
    fn fly_planned_level(
        &mut self,
        state: &mut Clearance,
        t_s: f64,
        level_ft: f64,
        up: f64,
    ) -> Option<()> {
        // Still one of its levels (or its own): the band or the ceiling may differ now.
        let known = self.ac.levels.iter().any(|c| c.level_ft == level_ft)
            || (level_ft - self.ac.requested_level_ft).abs() < 1.0;
        let alt_ft = state.altitude_at_ft(t_s);
        // And the way the order says: a climb to a level below is not this plan.
        if !known || up * (level_ft - alt_ft) < 0.0 {
            return None;
        }
        let kind = self.vertical_kind(level_ft, alt_ft);
        self.fly_level(state, t_s, kind);
        Some(())
    }

    /// Flies `plan` from `state` and keeps it when it is legal; `None` when it is not.
    fn fly_plan(&mut self, mut state: Clearance, plan: &[PlannedOrder]) -> Option<()> {
        let perf = self.ac.perf;
        for o in plan {
            if self.flight.advance(&mut state, o.t_s).is_some() {
                return None;
            }
            let v_now = self.flight.speed_now(&state, o.t_s);
            let in_envelope = |kt: f64| (perf.min_speed_kt..=perf.max_speed_kt).contains(&kt);
            let pct = |kt: f64| ((kt / v_now - 1.0) * 100.0).round() as i16;
            // Turns are spoken in whole degrees, so flown in whole degrees.
            let turned = |deg: f64| normalise_heading_deg(state.heading_deg + deg.round());
            let level = match o.kind {
                PlannedKind::Climb { level_ft } => Some((level_ft, 1.0)),
                PlannedKind::Descend { level_ft } => Some((level_ft, -1.0)),
                _ => None,
            };
            if let Some((level_ft, up)) = level {
                self.fly_planned_level(&mut state, o.t_s, level_ft, up)?;
                continue;
            }
            let kind = match o.kind {
                PlannedKind::Direct { to, speed_kt } => {
                    if to < state.next_point {
                        return None;
                    }
                    let (t_exit, heading_deg) =
                        self.flight.fly_direct(&mut state, o.t_s, to, speed_kt);
                    self.orders.push(Order {
                        t_s: o.t_s,
                        kind: OrderKind::Direct {
                            to,
                            heading_deg,
                            speed_kt,
                        },
                    });
                    let legal = t_exit <= self.ac.due_s && !self.enters_zone(t_exit);
                    return legal.then(|| self.keep(t_exit, false));
                }
                PlannedKind::Turn { turn_deg } => OrderKind::Turn {
                    turn_deg: turn_deg.round() as i16,
                    heading_deg: turned(turn_deg),
                },
                PlannedKind::Speed { speed_kt } if in_envelope(speed_kt) => OrderKind::Speed {
                    pct: pct(speed_kt),
                    speed_kt,
                },
                PlannedKind::TurnAndSpeed { turn_deg, speed_kt } if in_envelope(speed_kt) => {
                    OrderKind::TurnAndSpeed {
                        turn_deg: turn_deg.round() as i16,
                        heading_deg: turned(turn_deg),
                        pct: pct(speed_kt),
                        speed_kt,
                    }
                }
                PlannedKind::Speed { .. }
                | PlannedKind::TurnAndSpeed { .. }
                | PlannedKind::Climb { .. }
                | PlannedKind::Descend { .. } => return None,
            };
            let (heading, target) = match kind {
                OrderKind::Turn { heading_deg, .. } => (heading_deg, state.target_kt),
                OrderKind::Speed { speed_kt, .. } => (state.heading_deg, speed_kt),
                OrderKind::TurnAndSpeed {
                    heading_deg,
                    speed_kt,
                    ..
                } => (heading_deg, speed_kt),
                OrderKind::Climb { .. } | OrderKind::Descend { .. } | OrderKind::Direct { .. } => {
                    return None
                }
            };
            self.flight.order(&mut state, o.t_s, heading, target);
            self.orders.push(Order { t_s: o.t_s, kind });
        }
        // A validated plan ends with its direct order.
        None
    }

    /// The one trajectory of a locked aircraft: its route to the exit, or its heading held
    /// through the look-ahead (until its due time) when it is on one.
    fn nominal(&mut self, state: Clearance) {
        let mut s = state;
        let t_exit = if self.ac.on_heading {
            self.flight.hold_to_end(&mut s);
            self.ac.due_s
        } else {
            let to = s.next_point;
            let speed_kt = self.ac.exit_speed_kt;
            let (t_exit, heading) = self.flight.fly_direct(&mut s, 0.0, to, speed_kt);
            self.orders.push(Order {
                t_s: 0.0,
                kind: OrderKind::Direct {
                    to,
                    heading_deg: heading,
                    speed_kt,
                },
            });
            t_exit
        };
        self.enumerated += 1;
        if t_exit.is_finite() {
            self.keep(t_exit, true);
        }
    }
}

/// The most room a plan may need around an aircraft for the way it will be flown (its
/// largest `Leg::buffer_nm`): a plan that needs more (a 40-degree turn and a 90-degree turn
/// back, fast, with late pilots) is not offered; the aircraft's nominal trajectory is kept
/// whatever it needs. The sector split counts on this cap.
pub const MAX_PLAN_BUFFER_NM: f64 = 6.0;

/// The largest heading change one order may ask for.
pub const MAX_ORDER_TURN_DEG: f64 = 90.0;

/// The smallest angle between two headings, degrees.
fn turn_deg(from_deg: f64, to_deg: f64) -> f64 {
    let d = (to_deg - from_deg).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// Bisection steps on the speed that arrives in time: 2^-20 of the speed range, well under
/// the knot the target is rounded up to.
const DUE_BISECTIONS: usize = 20;

/// An ordered true airspeed must exceed the strongest wind met by this much (kt), so that the
/// aircraft keeps moving forward over the ground whatever its heading.
const MIN_WIND_MARGIN_KT: f64 = 20.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PointNm;
    use crate::model::tests::crossing_spec;
    use crate::model::{Conflict, Limits, Wind};

    fn crossing() -> Conflict {
        Conflict::new(&crossing_spec(), &Limits::default()).expect("valid")
    }

    #[test]
    fn direct_is_cheapest_without_speed_gain() {
        let c = crossing();
        let g = generate(
            &c.aircraft[0],
            &[],
            &Wind::calm(),
            &Execution::default(),
            &Discretisation::new(4, 2, 2),
            &|| false,
        );
        let set = &g.set;
        assert!(!g.interrupted);
        assert!(set.len() > 100, "{}", set.len());
        assert_eq!(set.direct_index, Some(0));
        assert!((set.fuel_kg[0] - set.direct_fuel_kg).abs() < 1e-9);
        // 80 NM at 450 kt by the A320's table at FL350, reference mass (OpenAP: 0.711 kg/s).
        let t = crate::model::fuel::table("A320").expect("A320");
        let flow = t
            .at_mass(t.reference_mass_kg())
            .flow_kg_s(450.0, 35_000.0, 0.0);
        assert!((flow - 0.711).abs() < 0.01, "{flow}");
        assert!((set.direct_fuel_kg - 80.0 * flow * 3600.0 / 450.0).abs() < 1e-6);
        assert!(set.cost_g.windows(2).all(|w| w[0] <= w[1]));
        // The paper's model: 80 NM at 5.68 kg/NM.
        let paper = Limits {
            fuel_model: crate::model::FuelModel::Paper,
            ..Limits::default()
        };
        let c = Conflict::new(&crossing_spec(), &paper).expect("valid");
        let g = generate(
            &c.aircraft[0],
            &[],
            &Wind::calm(),
            &Execution::default(),
            &Discretisation::new(4, 2, 2),
            &|| false,
        );
        assert!((g.set.direct_fuel_kg - 80.0 * 0.71 * 3600.0 / 450.0).abs() < 1e-6);
    }

    /// Issue 26: the sign of the cost is OpenAP's. A slow-down at cruise costs more fuel than
    /// the nominal (slower costs more per NM, and it takes longer); a climb for the rest of
    /// the route is priced positive, as OpenAP prices it (the climb's fuel is not paid back
    /// within the sector). The paper's model had both cheaper.
    #[test]
    fn slowing_down_and_climbing_cost_fuel_as_openap_says() {
        let c = with_levels();
        let ac = &c.aircraft[0];
        let set = generate(
            ac,
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(4, 2, 2),
            &|| false,
        )
        .set;
        let direct = set.direct_fuel_kg;
        // Trajectories of one order and the final direct: its extra fuel.
        let one = |want: &dyn Fn(&OrderKind) -> bool| {
            (0..set.len())
                .filter(|&i| {
                    let o = set.orders_of(i);
                    o.len() == 2 && want(&o[0].kind)
                })
                .map(|i| set.fuel_kg[i] - direct)
                .collect::<Vec<f64>>()
        };
        let slower = one(&|k| matches!(k, OrderKind::Speed { pct, .. } if *pct < 0));
        assert!(!slower.is_empty());
        assert!(slower.iter().all(|&x| x > 0.0), "{slower:?}");
        let climbs = one(&|k| matches!(k, OrderKind::Climb { .. }));
        assert!(!climbs.is_empty());
        assert!(climbs.iter().all(|&x| x > 0.0), "{climbs:?}");
    }

    #[test]
    fn every_trajectory_ends_at_the_exit_in_time() {
        let c = crossing();
        let ac = &c.aircraft[0];
        let set = generate(
            ac,
            &[],
            &Wind::calm(),
            &Execution::default(),
            &Discretisation::new(3, 2, 2),
            &|| false,
        )
        .set;
        for i in 0..set.len() {
            let t = set.get(i);
            let exit_leg = t.legs.last().expect("legs");
            assert!((exit_leg.start - ac.exit).norm() < 1e-9);
            assert!(t.t_exit_s <= ac.due_s + 1e-9);
            // Continuity: each leg starts where the previous one is at that time.
            for w in t.legs.windows(2) {
                let p = w[0].position_at(w[1].t0_s);
                assert!((p - w[1].start).norm() < 1e-6, "{i}: {p:?} vs {:?}", w[1]);
                let v = w[0].speed_at(w[1].t0_s);
                assert!((v - w[1].v0_kt).abs() < 1e-6);
                assert!(v >= ac.perf.min_speed_kt - 1e-9 && v <= ac.perf.max_speed_kt + 1e-9);
            }
            assert!(matches!(
                t.orders.last().map(|o| o.kind),
                Some(OrderKind::Direct { .. })
            ));
            // Exactly one direct-to-exit, last; manoeuvres before it, in time order.
            let directs = t
                .orders
                .iter()
                .filter(|o| matches!(o.kind, OrderKind::Direct { .. }))
                .count();
            assert_eq!(directs, 1, "trajectory {i}: {:?}", t.orders);
            assert!(t.orders.windows(2).all(|w| w[0].t_s <= w[1].t_s));
            assert!(t.orders.len() <= 3);
        }
    }

    #[test]
    fn forbidden_zone_removes_crossing_trajectories() {
        let c = crossing();
        let zone = ForbiddenZone {
            name: "R1".into(),
            polygon: vec![
                PointNm::new(-5.0, -2.0),
                PointNm::new(5.0, -2.0),
                PointNm::new(5.0, 2.0),
                PointNm::new(-5.0, 2.0),
            ],
            floor_ft: f64::NEG_INFINITY,
            ceiling_ft: f64::INFINITY,
        };
        let d = Discretisation::new(3, 2, 2);
        let free = generate(
            &c.aircraft[0],
            &[],
            &Wind::calm(),
            &Execution::default(),
            &d,
            &|| false,
        )
        .set;
        let zoned = generate(
            &c.aircraft[0],
            std::slice::from_ref(&zone),
            &Wind::calm(),
            &Execution::default(),
            &d,
            &|| false,
        )
        .set;
        assert!(zoned.direct_index.is_none());
        assert!(zoned.len() < free.len() && !zoned.is_empty());
        assert!(zoned.direct_fuel_kg.is_finite());
    }

    /// The crossing's first aircraft with a route point north of its course, a wind from the
    /// north-west in two layers, and a climb through the upper layer's base.
    fn real_traffic() -> Conflict {
        use crate::model::{MotionSpec, Position, WaypointSpec, WindSpec, WindSpecs};
        let mut spec = crossing_spec();
        spec.aircraft[0].motion = MotionSpec {
            route: vec![WaypointSpec {
                name: Some("TOP".into()),
                position: Position::Plane(PointNm::new(0.0, 10.0)),
            }],
            vertical_rate_fpm: Some(1_500.0),
            cleared_level_ft: Some(37_000.0),
            ..MotionSpec::default()
        };
        let layer = |base_ft, speed_kt| WindSpec {
            base_ft: Some(base_ft),
            from_deg: 315.0,
            speed_kt,
        };
        spec.wind = Some(WindSpecs::Layers(vec![
            layer(0.0, 30.0),
            layer(36_000.0, 90.0),
        ]));
        Conflict::new(&spec, &Limits::default()).expect("valid")
    }

    /// Every leg starts where and as the previous one ends: position, speed, altitude.
    fn assert_continuous(legs: &[Leg]) {
        for w in legs.windows(2) {
            let (l, n) = (w[0], w[1]);
            assert!(
                (l.position_at(n.t0_s) - n.start).norm() < 1e-6,
                "{l:?} -> {n:?}"
            );
            assert!((l.speed_at(n.t0_s) - n.v0_kt).abs() < 1e-6);
            assert!((l.altitude_at(n.t0_s) - n.alt_ft).abs() < 1e-6);
        }
    }

    #[test]
    fn in_wind_along_a_route_every_trajectory_passes_its_points_and_reaches_the_exit() {
        let c = real_traffic();
        let ac = &c.aircraft[0];
        let set = generate(
            ac,
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(3, 2, 2),
            &|| false,
        )
        .set;
        assert!(set.len() > 50, "{}", set.len());
        assert!(set.direct_index.is_some());
        for i in 0..set.len() {
            let t = set.get(i);
            assert_continuous(t.legs);
            assert!(t.t_exit_s <= ac.due_s + 1e-9);
            let Some(OrderKind::Direct { to, .. }) = t.orders.last().map(|o| o.kind) else {
                panic!("trajectory {i} does not end with a direct order");
            };
            // Every route point from the one rejoined on is flown over, then the exit.
            for k in usize::from(to)..ac.route.len() {
                let p = ac.route[k].point;
                assert!(
                    t.legs.iter().any(|l| (l.start - p).norm() < 1e-9),
                    "{i}: misses point {k}"
                );
            }
            let exit_leg = t.leg_at(t.t_exit_s);
            assert!((exit_leg.start - ac.exit).norm() < 1e-9);
            // The climb: a leg at the layer base (36,000 ft) and one at the level-off.
            let last = t.legs[t.legs.len() - 1];
            assert_eq!(last.rate_fpm, 0.0);
            assert!((last.alt_ft - 37_000.0).abs() < 1e-6);
            assert!(t
                .legs
                .iter()
                .any(|l| (l.alt_ft - 36_000.0).abs() < 1e-6 && l.rate_fpm > 0.0));
            // The wind of each leg is that of the layer holding its middle.
            for l in t.legs {
                let upper = l.alt_ft >= 36_000.0 - 1e-6 && l.rate_fpm >= 0.0;
                let want = if upper { 90.0 } else { 30.0 };
                assert!((l.wind_kt.norm() - want).abs() < 1e-9, "{l:?}");
            }
        }
    }

    #[test]
    fn a_tailwind_shortens_the_flight_and_a_headwind_costs_fuel() {
        use crate::model::{WindSpec, WindSpecs};
        let flight = |from_deg: f64| {
            let mut spec = crossing_spec();
            spec.wind = Some(WindSpecs::Uniform(WindSpec {
                base_ft: None,
                from_deg,
                speed_kt: 60.0,
            }));
            let c = Conflict::new(&spec, &Limits::default()).expect("valid");
            let set = generate(
                &c.aircraft[0],
                &[],
                &c.wind,
                &c.execution,
                &Discretisation::new(2, 1, 1),
                &|| false,
            )
            .set;
            let d = set.direct_index.expect("direct");
            (set.t_exit_s[d], set.fuel_kg[d])
        };
        // Aircraft 0 flies east, 80 NM at 450 kt TAS.
        let (t_tail, f_tail) = flight(270.0);
        let (t_head, f_head) = flight(90.0);
        assert!((t_tail - 80.0 / 510.0 * 3600.0).abs() < 0.5, "{t_tail}");
        assert!((t_head - 80.0 / 390.0 * 3600.0).abs() < 0.5, "{t_head}");
        assert!(f_head > f_tail * 1.2);
    }

    #[test]
    fn a_locked_aircraft_keeps_its_nominal_trajectory() {
        let mut spec = crossing_spec();
        spec.aircraft[0].motion.locked = true;
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let set = generate(
            &c.aircraft[0],
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(4, 2, 2),
            &|| false,
        )
        .set;
        assert_eq!(set.len(), 1);
        assert_eq!(set.direct_index, Some(0));
        assert!(set.orders_of(0).iter().all(|o| !o.is_manoeuvre()));
    }

    #[test]
    fn an_aircraft_on_a_heading_holds_it_until_told_and_its_nominal_rejoins_late() {
        let mut spec = crossing_spec();
        // 30 degrees right of its course (east).
        spec.aircraft[0].motion.track_deg = Some(120.0);
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let ac = &c.aircraft[0];
        assert!(ac.on_heading);
        let d = Discretisation::new(3, 1, 1);
        let set = generate(ac, &[], &c.wind, &c.execution, &d, &|| false).set;
        // Without a manoeuvre: a direct order at each of the p + 1 slots.
        let rejoins: Vec<f64> = (0..set.len())
            .filter(|&i| set.orders_of(i).len() == 1)
            .map(|i| set.orders_of(i)[0].t_s)
            .collect();
        assert_eq!(rejoins.len(), 4, "{rejoins:?}");
        for i in 0..set.len() {
            let t = set.get(i);
            let first = t.orders.first().map_or(f64::INFINITY, |o| o.t_s);
            // Until the first order: the heading held, 120 degrees.
            for l in t.legs.iter().take_while(|l| l.t0_s < first) {
                assert!((geometry::heading_deg_of(&l.dir) - 120.0).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn manoeuvre_counts_match_table_1() {
        assert_eq!(Discretisation::new(4, 2, 2).choices_per_segment(), 17);
        assert_eq!(Discretisation::new(6, 2, 3).choices_per_segment(), 33);
        assert_eq!(Discretisation::new(4, 2, 1).choices_per_segment(), 9);
    }

    #[test]
    fn stop_interrupts() {
        let c = crossing();
        let g = generate(
            &c.aircraft[0],
            &[],
            &Wind::calm(),
            &Execution::default(),
            &Discretisation::new(6, 3, 3),
            &|| true,
        );
        assert!(g.interrupted);
    }

    /// The freeze horizon, the buffers and the 90-degree rule, on every trajectory of a rung.
    #[test]
    fn flown_assumptions_shape_every_trajectory() {
        let c = crossing();
        let ac = &c.aircraft[0];
        let exec = Execution {
            earliest_order_s: 31.4,
            execution_delay_s: 10.0,
            bank_deg: Some(25.0),
        };
        let d = Discretisation::new(4, 2, 2);
        let set = generate(ac, &[], &Wind::calm(), &exec, &d, &|| false).set;
        assert!(set.len() > 50, "{}", set.len());
        let mut turned = 0;
        for i in 0..set.len() {
            let (legs, orders) = (set.legs_of(i), set.orders_of(i));
            assert!(orders.iter().all(|o| o.t_s >= 32.0), "{orders:?}");
            let first_manoeuvre = orders.iter().find(|o| o.is_manoeuvre()).map(|o| o.t_s);
            for (k, l) in legs.iter().enumerate() {
                let end = legs.get(k + 1).map_or(f64::INFINITY, |n| n.t0_s);
                match first_manoeuvre {
                    // Nothing is flown differently before the first order.
                    Some(t) if end <= t => assert_eq!(l.buffer_nm, 0.0),
                    Some(_) if k + 1 == legs.len() => assert!(l.buffer_nm > 0.0),
                    _ => {}
                }
                assert!(k == 0 || l.buffer_nm >= legs[k - 1].buffer_nm);
            }
            for w in legs.windows(2) {
                let cos = w[0].dir.dot(&w[1].dir).clamp(-1.0, 1.0);
                assert!(cos.acos().to_degrees() <= 90.0 + 1e-9);
                turned += usize::from(cos < 0.99);
            }
        }
        assert!(turned > 0);
        // The idealised world keeps no room at all.
        let ideal = generate(ac, &[], &Wind::calm(), &Execution::default(), &d, &|| false).set;
        assert!(ideal.legs.iter().all(|l| l.buffer_nm == 0.0));
        assert_eq!(
            ideal.orders.iter().map(|o| o.t_s).fold(f64::MAX, f64::min),
            0.0
        );
    }

    /// The crossing with vertical orders allowed (the default band, semicircular).
    fn with_levels() -> Conflict {
        let mut spec = crossing_spec();
        spec.levels = Some(crate::model::LevelsSpec::default());
        Conflict::new(&spec, &Limits::default()).expect("valid")
    }

    /// Climbs and descents to the aircraft's levels, one manoeuvre each, the resumption only
    /// after a change; every trajectory continuous in altitude and level at the end.
    #[test]
    fn vertical_orders_go_to_the_aircrafts_levels() {
        let c = with_levels();
        let ac = &c.aircraft[0];
        // Eastbound A320 at FL350: FL370, FL390 above, FL330, FL310 below.
        let levels: Vec<f64> = ac.levels.iter().map(|l| l.level_ft).collect();
        assert_eq!(levels, [37_000.0, 39_000.0, 33_000.0, 31_000.0]);
        let one = generate(
            ac,
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(2, 1, 1),
            &|| false,
        )
        .set;
        let vertical_only: Vec<usize> = (0..one.len())
            .filter(|&i| {
                let o = one.orders_of(i);
                o.len() == 2 && o[0].is_vertical()
            })
            .collect();
        // At t_0 and t_1, one level up and one down (g = 1), each with its direct order.
        assert_eq!(vertical_only.len(), 4, "{vertical_only:?}");
        let g2 = generate(
            ac,
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(3, 2, 2),
            &|| false,
        )
        .set;
        let mut resumed = 0;
        for i in 0..g2.len() {
            let t = g2.get(i);
            assert_continuous(t.legs);
            let last = t.legs[t.legs.len() - 1];
            assert_eq!(last.rate_fpm, 0.0, "{i}: {:?}", t.orders);
            let levels_ordered: Vec<f64> = t
                .orders
                .iter()
                .filter_map(|o| match o.kind {
                    OrderKind::Climb { level_ft, .. } | OrderKind::Descend { level_ft, .. } => {
                        Some(level_ft)
                    }
                    _ => None,
                })
                .collect();
            let want_last = levels_ordered.last().copied().unwrap_or(35_000.0);
            assert!(
                (last.alt_ft - want_last).abs() < 1e-6,
                "{i}: {:?}",
                t.orders
            );
            for (k, &l) in levels_ordered.iter().enumerate() {
                if k == 0 {
                    assert!(levels.contains(&l), "{l}");
                } else {
                    assert_eq!(l, 35_000.0, "only a resumption follows a change");
                    resumed += 1;
                }
            }
            assert!(t.orders.iter().filter(|o| o.is_manoeuvre()).count() <= 2);
        }
        assert!(resumed > 0);
        // Without levels, no vertical order at all (the paper's method).
        let flat = crossing();
        let set = generate(
            &flat.aircraft[0],
            &[],
            &flat.wind,
            &flat.execution,
            &Discretisation::new(3, 2, 2),
            &|| false,
        )
        .set;
        assert!(set.orders.iter().all(|o| !o.is_vertical()));
        assert!(set.len() < g2.len());
    }

    /// The altitudes, every `dt_s` from 0 to `end_s`, as flown, of an aircraft level at
    /// `z0_ft` given level orders `(t_s, level_ft, rate_fpm)`: each one executed `delay_s`
    /// late at `factor` times its rate, the rate reached and shed at 300 ft/min per second
    /// (BlueSky's), levelling off without overshoot.
    fn flown_altitudes_ft(
        z0_ft: f64,
        orders: &[(f64, f64, f64)],
        delay_s: f64,
        factor: f64,
        end_s: f64,
        dt_s: f64,
    ) -> Vec<f64> {
        let accel_fps2 = 300.0 / 60.0;
        let (mut z, mut v_fps, mut target, mut rate_fps) = (z0_ft, 0.0f64, z0_ft, 0.0);
        let mut next = 0;
        let steps = (end_s / dt_s) as usize;
        let mut out = Vec::with_capacity(steps + 1);
        for n in 0..=steps {
            let t = n as f64 * dt_s;
            out.push(z);
            while next < orders.len() && orders[next].0 + delay_s <= t {
                (target, rate_fps) = (orders[next].1, orders[next].2 * factor / 60.0);
                next += 1;
            }
            // The fastest rate from which the aircraft can still level off at the target.
            let left_ft = target - z;
            let stop_fps = (2.0 * accel_fps2 * left_ft.abs()).sqrt();
            let want = left_ft.signum() * rate_fps.min(stop_fps);
            v_fps += (want - v_fps).clamp(-accel_fps2 * dt_s, accel_fps2 * dt_s);
            let step = v_fps * dt_s;
            z = if (target - z).abs() <= step.abs() {
                target
            } else {
                z + step
            };
        }
        out
    }

    /// A level change as flown: started up to the delay late and at the planned rate or
    /// faster, the aircraft never leaves what separation counts it at (its band while it is
    /// held, the planned altitude after), on every trajectory with a level order, resumption
    /// included; and the band is released once the level-off plus the delay has passed.
    #[test]
    fn a_level_change_flown_late_or_fast_stays_in_its_band() {
        let mut spec = crossing_spec();
        spec.levels = Some(crate::model::LevelsSpec::default());
        spec.execution = crate::model::ExecutionSpec {
            earliest_order_s: 0.0,
            execution_delay_s: 10.0,
            bank_deg: None,
        };
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let ac = &c.aircraft[0];
        let set = generate(
            ac,
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(3, 2, 2),
            &|| false,
        )
        .set;
        let mut checked = 0;
        for i in 0..set.len() {
            let t = set.get(i);
            let level_orders: Vec<(f64, f64, f64)> = t
                .orders
                .iter()
                .filter_map(|o| match o.kind {
                    OrderKind::Climb { level_ft, rate_fpm } => Some((o.t_s, level_ft, rate_fpm)),
                    OrderKind::Descend { level_ft, rate_fpm } => Some((o.t_s, level_ft, rate_fpm)),
                    _ => None,
                })
                .collect();
            if level_orders.is_empty() {
                assert!(t.legs.iter().all(|l| l.band.range_ft().is_none()));
                continue;
            }
            let end_s = t.legs[t.legs.len() - 1].t0_s + 60.0;
            let dt_s = 0.02;
            for delay_s in [0.0, 4.5, 10.0] {
                for factor in [1.0, 1.4, 50.0] {
                    let flown =
                        flown_altitudes_ft(35_000.0, &level_orders, delay_s, factor, end_s, dt_s);
                    for (n, z) in flown.iter().enumerate() {
                        let at = n as f64 * dt_s;
                        let leg = t.leg_at(at);
                        let (lo, hi) = leg.band.range_ft().unwrap_or_else(|| {
                            let p = leg.altitude_at(at);
                            (p, p)
                        });
                        // Within the band, and level at the plan's altitude once released
                        // (to the oracle's own step: a rate below 10 ft/s times 0.02 s).
                        assert!(
                            *z >= lo - 0.2 && *z <= hi + 0.2,
                            "{i} {:?}: delay {delay_s} x{factor} at {at}: {z} outside {lo}..{hi}",
                            t.orders
                        );
                    }
                }
            }
            // Released: the last leg is level, at the last level ordered, with no band.
            let last = t.legs[t.legs.len() - 1];
            assert!(last.band.range_ft().is_none(), "{i}: {:?}", t.orders);
            checked += 1;
        }
        assert!(checked > 20, "{checked}");
    }

    /// A lower level costs more per NM, a higher one no less than the requested one, and a
    /// climb costs its fuel; the climb runs at the type's rate.
    #[test]
    fn levels_cost_fuel() {
        let c = with_levels();
        let ac = &c.aircraft[0];
        let set = generate(
            ac,
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(2, 1, 1),
            &|| false,
        )
        .set;
        let direct = set.direct_index.expect("direct");
        let at_t0 = |want: fn(&OrderKind) -> bool| {
            (0..set.len())
                .find(|&i| {
                    let o = set.orders_of(i);
                    o.len() == 2 && o[0].t_s == 0.0 && want(&o[0].kind)
                })
                .expect("a one-order level change at t0")
        };
        let up = at_t0(|k| matches!(k, OrderKind::Climb { .. }));
        let down = at_t0(|k| matches!(k, OrderKind::Descend { .. }));
        assert!(set.fuel_kg[up] > set.fuel_kg[direct]);
        assert!(set.fuel_kg[down] > set.fuel_kg[direct]);
        let OrderKind::Climb { rate_fpm, .. } = set.orders_of(up)[0].kind else {
            panic!("a climb");
        };
        assert_eq!(rate_fpm, ac.vertical_perf.climb_fpm_at(35_000.0).round());
        assert_eq!(set.legs_of(up)[0].rate_fpm, rate_fpm);
    }

    /// Order weights add to the cost, not to the fuel.
    #[test]
    fn order_weights_add_to_the_cost() {
        let mut spec = crossing_spec();
        spec.levels = Some(crate::model::LevelsSpec::default());
        spec.order_weights.climb_kg = 100.0;
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let set = generate(
            &c.aircraft[0],
            &[],
            &c.wind,
            &c.execution,
            &Discretisation::new(2, 1, 1),
            &|| false,
        )
        .set;
        for i in 0..set.len() {
            let climbs = set
                .orders_of(i)
                .iter()
                .filter(|o| matches!(o.kind, OrderKind::Climb { .. }))
                .count() as i64;
            let fuel_g = (set.fuel_kg[i] * 1000.0).round() as i64;
            assert_eq!(set.cost_g[i], fuel_g + 100_000 * climbs);
        }
    }

    /// A zone with a vertical extent stops only the trajectories that fly within it.
    #[test]
    fn a_zone_above_is_flown_under() {
        let c = with_levels();
        let zone = ForbiddenZone {
            name: "R2".into(),
            polygon: vec![
                PointNm::new(-5.0, -2.0),
                PointNm::new(5.0, -2.0),
                PointNm::new(5.0, 2.0),
                PointNm::new(-5.0, 2.0),
            ],
            floor_ft: 34_000.0,
            ceiling_ft: 40_000.0,
        };
        let d = Discretisation::new(2, 1, 1);
        let set = generate(
            &c.aircraft[0],
            std::slice::from_ref(&zone),
            &c.wind,
            &c.execution,
            &d,
            &|| false,
        )
        .set;
        assert!(set.direct_index.is_none());
        // Descending to FL330 at t0 passes under the zone along the route.
        assert!((0..set.len()).any(|i| {
            let o = set.orders_of(i);
            o.len() == 2 && matches!(o[0].kind, OrderKind::Descend { .. })
        }));
        assert!((0..set.len()).all(|i| {
            !set.orders_of(i)
                .iter()
                .any(|o| matches!(o.kind, OrderKind::Climb { .. }))
                || set
                    .legs_of(i)
                    .iter()
                    .all(|l| l.start.y.abs() > 2.0 || l.alt_ft < 34_000.0)
        }));
    }

    /// A generated trajectory's orders, given back as a plan, fly the same legs and fuel.
    #[test]
    fn a_plan_flies_as_generated() {
        use crate::model::PlannedOrder;
        let mut c = crossing();
        let exec = Execution {
            earliest_order_s: 20.0,
            execution_delay_s: 10.0,
            bank_deg: Some(25.0),
        };
        let d = Discretisation::new(3, 2, 2);
        let set = generate(&c.aircraft[0], &[], &Wind::calm(), &exec, &d, &|| false).set;
        let mut flown = 0;
        for i in (0..set.len()).step_by(7) {
            let plan: Vec<PlannedOrder> = set.orders_of(i).iter().map(PlannedOrder::from).collect();
            c.aircraft[0].planned = plan;
            let Some(one) = fly_planned(&c.aircraft[0], &[], &Wind::calm(), &exec) else {
                panic!("trajectory {i} was legal");
            };
            assert_eq!(one.len(), 1);
            assert_eq!(one.legs_of(0), set.legs_of(i), "trajectory {i}");
            assert_eq!(one.cost_g[0], set.cost_g[i]);
            flown += 1;
        }
        assert!(flown > 5);
        // Before the freeze horizon a plan is not a plan any more.
        let late = Execution {
            earliest_order_s: 1000.0,
            ..exec
        };
        assert!(fly_planned(&c.aircraft[0], &[], &Wind::calm(), &late).is_none());
    }
}
