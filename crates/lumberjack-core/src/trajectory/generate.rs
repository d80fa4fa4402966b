//! Enumerates every trajectory of one aircraft within a [`Discretisation`], keeps the legal
//! ones and costs them.
//!
//! A trajectory is a sequence of orders at the segment starts `t_k = k * T / p` (whole
//! seconds): at each, either a manoeuvre (at most `m` in all), Do-Nothing, or Straight-to-end,
//! which ends the order list; at `t_p` Straight-to-end is forced. With no manoeuvre at all,
//! only the direct flight (Straight-to-end at `t_0`) is kept: waiting on the direct course
//! before going direct is the same path.
//!
//! Legality: every commanded speed within the envelope, no leg entering a forbidden zone,
//! exit reached by its due time. Straight-to-end aims for the exit speed, and goes faster
//! (up to the envelope) only when that is needed to arrive in time.

use super::{Discretisation, Leg, Manoeuvre, Order, OrderKind, TrajectoryRef, RESOLUTION_FRACTION};
use crate::geometry::{self, direction_of_heading, normalise_heading_deg};
use crate::kinematics;
use crate::model::{Aircraft, ForbiddenZone};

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

/// What the aircraft was last told to fly: the heading and the speed target, and when the
/// speed change towards that target ends. The position and speed themselves are in the
/// builder's last leg.
#[derive(Debug, Clone, Copy)]
struct Clearance {
    heading_deg: f64,
    /// Target of the speed change in progress (equal to the speed when none).
    target_kt: f64,
    /// When the speed change in progress ends (`f64::INFINITY`-free: equal to the leg start
    /// when there is none).
    change_end_s: f64,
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
    manoeuvres: Vec<Manoeuvre>,
    slot_s: Vec<f64>,
    max_orders: u8,
    legs: Vec<Leg>,
    orders: Vec<Order>,
    out: Candidates,
    enumerated: usize,
    stop: &'a dyn Fn() -> bool,
    interrupted: bool,
}

#[derive(Default)]
struct Candidates {
    legs: Vec<Leg>,
    leg_offsets: Vec<u32>,
    orders: Vec<Order>,
    order_offsets: Vec<u32>,
    t_exit_s: Vec<f64>,
    fuel_kg: Vec<f64>,
    direct: Option<usize>,
}

/// Generates the legal trajectories of `ac`. `stop` is polled every few hundred candidates;
/// when it returns true the set so far is returned with `interrupted` set.
pub fn generate(
    ac: &Aircraft,
    zones: &[ForbiddenZone],
    disc: &Discretisation,
    stop: &dyn Fn() -> bool,
) -> Generated {
    let period_s = RESOLUTION_FRACTION * ac.route_time_s;
    let seg_s = (period_s / f64::from(disc.segments)).round().max(1.0);
    let slot_s = (0..=disc.segments).map(|k| f64::from(k) * seg_s).collect();
    let mut b = Builder {
        ac,
        zones,
        manoeuvres: disc.manoeuvres(),
        slot_s,
        max_orders: disc.max_orders,
        legs: Vec::with_capacity(16),
        orders: Vec::with_capacity(8),
        out: Candidates::default(),
        enumerated: 0,
        stop,
        interrupted: false,
    };
    b.out.leg_offsets.push(0);
    b.out.order_offsets.push(0);
    let heading = ac.heading_deg;
    b.legs.push(Leg {
        t0_s: 0.0,
        start: ac.start,
        dir: direction_of_heading(heading),
        v0_kt: ac.speed_kt,
        a_kt_per_s: 0.0,
        wind_kt: crate::geometry::VectorNm::zeros(),
        alt_ft: ac.altitude_ft(),
        rate_fpm: 0.0,
    });
    let state = Clearance {
        heading_deg: heading,
        target_kt: ac.speed_kt,
        change_end_s: 0.0,
    };
    let direct_fuel_kg = b.direct_fuel_kg(state);
    b.visit(0, 0, state);
    let interrupted = b.interrupted;
    let enumerated = b.enumerated;
    Generated {
        set: b.out.into_sorted(direct_fuel_kg, enumerated),
        interrupted,
    }
}

impl Candidates {
    fn into_sorted(self, direct_fuel_kg: f64, enumerated: usize) -> TrajectorySet {
        let n = self.t_exit_s.len();
        let cost_g: Vec<i64> = self
            .fuel_kg
            .iter()
            .map(|f| (f * 1000.0).round() as i64)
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
    fn last_leg(&self) -> Leg {
        // The builder always holds the initial leg.
        self.legs[self.legs.len() - 1]
    }

    /// Flies on to `t_s`, closing a speed change that ends before it.
    fn advance(&mut self, state: &mut Clearance, t_s: f64) {
        let leg = self.last_leg();
        if leg.a_kt_per_s != 0.0 && state.change_end_s <= t_s {
            let p = leg.position_at(state.change_end_s);
            self.legs.push(Leg {
                t0_s: state.change_end_s,
                start: p,
                v0_kt: state.target_kt,
                a_kt_per_s: 0.0,
                ..leg
            });
        }
    }

    /// Starts a new leg at `t_s` with a new heading and/or speed target.
    fn order(&mut self, state: &mut Clearance, t_s: f64, heading_deg: f64, target_kt: f64) {
        let leg = self.last_leg();
        let p = leg.position_at(t_s);
        let v = if leg.a_kt_per_s != 0.0 && t_s >= state.change_end_s {
            state.target_kt
        } else {
            leg.speed_at(t_s)
        };
        let perf = &self.ac.perf;
        let a = kinematics::rate_towards(v, target_kt, perf.accel_kt_per_s, perf.decel_kt_per_s);
        let new = Leg {
            t0_s: t_s,
            start: p,
            dir: direction_of_heading(heading_deg),
            v0_kt: v,
            a_kt_per_s: a,
            ..leg
        };
        if leg.t0_s == t_s {
            let k = self.legs.len() - 1;
            self.legs[k] = new;
        } else {
            self.legs.push(new);
        }
        state.heading_deg = heading_deg;
        state.target_kt = target_kt;
        state.change_end_s = if a == 0.0 {
            t_s
        } else {
            t_s + (target_kt - v) / a
        };
    }

    fn speed_now(&self, state: &Clearance, t_s: f64) -> f64 {
        let leg = self.last_leg();
        if leg.a_kt_per_s != 0.0 && t_s >= state.change_end_s {
            state.target_kt
        } else {
            leg.speed_at(t_s)
        }
    }

    /// Where the enumeration stands before a branch: restoring it undoes the branch.
    fn mark(&self) -> Mark {
        Mark {
            legs: self.legs.len(),
            orders: self.orders.len(),
            last_leg: self.last_leg(),
        }
    }

    fn restore(&mut self, mark: &Mark) {
        self.legs.truncate(mark.legs);
        let last = self.legs.len() - 1;
        self.legs[last] = mark.last_leg;
        self.orders.truncate(mark.orders);
    }

    /// True when even a dash to the exit at top speed from `t_s` would arrive late.
    fn too_late(&self, t_s: f64) -> bool {
        let pos = self.last_leg().position_at(t_s);
        let remaining_nm = (self.ac.exit - pos).norm();
        t_s + remaining_nm * 3600.0 / self.ac.perf.max_speed_kt > self.ac.due_s
    }

    /// Enumerates every choice at slot `k` (Straight-to-end, Do-Nothing, each manoeuvre) and
    /// recurses into the next slot.
    fn visit(&mut self, k: usize, used: u8, state: Clearance) {
        if self.interrupted {
            return;
        }
        let t = self.slot_s[k];
        let mark = self.mark();
        if self.too_late(t) {
            return;
        }
        if used > 0 || k == 0 {
            let mut s = state;
            self.straight_to_end(&mut s, t, used == 0);
            self.restore(&mark);
        }
        let last = self.slot_s.len() - 1;
        if k == last {
            return;
        }
        let t_next = self.slot_s[k + 1];
        {
            let mut s = state;
            self.advance(&mut s, t_next);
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
            self.order(&mut s, t, heading, target);
            self.orders.push(Order { t_s: t, kind });
            self.advance(&mut s, t_next);
            self.visit(k + 1, used + 1, s);
            self.restore(&mark);
            if self.interrupted {
                return;
            }
        }
    }

    /// The heading, the speed target and the order of manoeuvre `m` given at `t_s`; `None`
    /// when it asks for a speed outside the envelope.
    fn manoeuvre_order(
        &self,
        m: Manoeuvre,
        state: &Clearance,
        t_s: f64,
    ) -> Option<(f64, f64, OrderKind)> {
        let perf = &self.ac.perf;
        let v_now = self.speed_now(state, t_s);
        let (turn, pct) = match m {
            Manoeuvre::Turn { turn_deg } => (turn_deg, 0),
            Manoeuvre::Speed { pct } => (0, pct),
            Manoeuvre::TurnAndSpeed { turn_deg, pct } => (turn_deg, pct),
        };
        let heading = normalise_heading_deg(state.heading_deg + f64::from(turn));
        let target = if pct == 0 {
            state.target_kt
        } else {
            (v_now * (1.0 + f64::from(pct) / 100.0)).round()
        };
        if pct != 0 && (target < perf.min_speed_kt || target > perf.max_speed_kt) {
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
        };
        Some((heading, target, kind))
    }

    /// Fuel of the direct flight, computed whatever its legality.
    fn direct_fuel_kg(&mut self, state: Clearance) -> f64 {
        let mut s = state;
        let saved_legs = self.legs.clone();
        let saved_orders = self.orders.len();
        let fuel = match self.fly_direct(&mut s, 0.0) {
            Some(t_exit) => self.fuel_until(t_exit),
            None => f64::NAN,
        };
        self.legs = saved_legs;
        self.orders.truncate(saved_orders);
        fuel
    }

    /// Appends the direct-to-exit legs from `t_s`; returns the exit time, or `None` when the
    /// exit cannot be reached by its due time within the envelope.
    fn fly_direct(&mut self, state: &mut Clearance, t_s: f64) -> Option<f64> {
        let ac = self.ac;
        let perf = ac.perf;
        let pos = self.last_leg().position_at(t_s);
        let v_now = self.speed_now(state, t_s);
        let to_exit = ac.exit - pos;
        let dist = to_exit.norm();
        let heading = if dist > 1e-9 {
            geometry::heading_deg_of(&to_exit)
        } else {
            state.heading_deg
        };
        let arrival = |v_target: f64| {
            t_s + kinematics::time_to_cover_s(
                dist,
                v_now,
                v_target,
                perf.accel_kt_per_s,
                perf.decel_kt_per_s,
            )
        };
        let mut target = ac.exit_speed_kt;
        if arrival(target) > ac.due_s {
            if arrival(perf.max_speed_kt) > ac.due_s {
                return None;
            }
            let (mut lo, mut hi) = (target, perf.max_speed_kt);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if arrival(mid) > ac.due_s {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            target = hi.ceil().min(perf.max_speed_kt);
        }
        self.order(state, t_s, heading, target);
        self.orders.push(Order {
            t_s,
            kind: OrderKind::Direct {
                to: (ac.route.len() - 1) as u8,
                heading_deg: heading,
                speed_kt: target,
            },
        });
        let t_exit = arrival(target);
        self.advance(state, t_exit);
        let leg = self.last_leg();
        let v_exit = if leg.a_kt_per_s != 0.0 {
            leg.speed_at(t_exit)
        } else {
            leg.v0_kt
        };
        self.legs.push(Leg {
            t0_s: t_exit,
            start: ac.exit,
            v0_kt: v_exit,
            a_kt_per_s: 0.0,
            ..leg
        });
        Some(t_exit)
    }

    fn fuel_until(&self, t_exit: f64) -> f64 {
        let perf = &self.ac.perf;
        let mut fuel = 0.0;
        for w in self.legs.windows(2) {
            let (l, next) = (w[0], w[1]);
            let t1 = next.t0_s.min(t_exit);
            if t1 > l.t0_s {
                fuel += perf.fuel_kg_linear(l.v0_kt, l.speed_at(t1), t1 - l.t0_s);
            }
        }
        fuel
    }

    fn enters_zone(&self) -> bool {
        if self.zones.is_empty() {
            return false;
        }
        self.legs.windows(2).any(|w| {
            let (a, b) = (w[0].start, w[1].start);
            self.zones
                .iter()
                .any(|z| geometry::segment_enters_polygon(a, b, &z.polygon))
        })
    }

    fn straight_to_end(&mut self, state: &mut Clearance, t_s: f64, is_direct: bool) {
        self.enumerated += 1;
        if self.enumerated.is_multiple_of(256) && (self.stop)() {
            self.interrupted = true;
            return;
        }
        let Some(t_exit) = self.fly_direct(state, t_s) else {
            return;
        };
        if self.enters_zone() {
            return;
        }
        let fuel = self.fuel_until(t_exit);
        let out = &mut self.out;
        if is_direct {
            out.direct = Some(out.t_exit_s.len());
        }
        out.legs.extend_from_slice(&self.legs);
        out.leg_offsets.push(out.legs.len() as u32);
        out.orders.extend_from_slice(&self.orders);
        out.order_offsets.push(out.orders.len() as u32);
        out.t_exit_s.push(t_exit);
        out.fuel_kg.push(fuel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PointNm;
    use crate::model::tests::crossing_spec;
    use crate::model::{Conflict, Limits};

    fn crossing() -> Conflict {
        Conflict::new(&crossing_spec(), &Limits::default()).expect("valid")
    }

    #[test]
    fn direct_is_cheapest_without_speed_gain() {
        let c = crossing();
        let g = generate(&c.aircraft[0], &[], &Discretisation::new(4, 2, 2), &|| {
            false
        });
        let set = &g.set;
        assert!(!g.interrupted);
        assert!(set.len() > 100, "{}", set.len());
        assert_eq!(set.direct_index, Some(0));
        assert!((set.fuel_kg[0] - set.direct_fuel_kg).abs() < 1e-9);
        // 80 NM at 5.68 kg/NM.
        assert!((set.direct_fuel_kg - 80.0 * 0.71 * 3600.0 / 450.0).abs() < 1e-6);
        assert!(set.cost_g.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn every_trajectory_ends_at_the_exit_in_time() {
        let c = crossing();
        let ac = &c.aircraft[0];
        let set = generate(ac, &[], &Discretisation::new(3, 2, 2), &|| false).set;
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
        };
        let d = Discretisation::new(3, 2, 2);
        let free = generate(&c.aircraft[0], &[], &d, &|| false).set;
        let zoned = generate(&c.aircraft[0], std::slice::from_ref(&zone), &d, &|| false).set;
        assert!(zoned.direct_index.is_none());
        assert!(zoned.len() < free.len() && !zoned.is_empty());
        assert!(zoned.direct_fuel_kg.is_finite());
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
        let g = generate(&c.aircraft[0], &[], &Discretisation::new(6, 3, 3), &|| true);
        assert!(g.interrupted);
    }
}
