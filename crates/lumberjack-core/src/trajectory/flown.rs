//! What flying does to a plan (issue 12): how far an aircraft executing the orders within the
//! conflict's [`Execution`] assumptions may be from the planned legs (point turns, orders on
//! time, speed changes at the type's rate). Each leg gets that bound as its `buffer_nm`;
//! separation then keeps, for every pair, plan distance >= minimum + both buffers, so that the
//! separation promised holds for any execution within the assumptions. Pure arithmetic over
//! legs and orders: no search, no I/O.
//!
//! The bound, per change of the motion at `t` (heading change `theta`, true airspeed `v`, the
//! fastest speed the aircraft may have around it `v_hi` (the plan's, the command before and
//! the command after), turn radius `R = v_hi^2 / (g tan(bank))`), all deviations adding up
//! (triangle inequality):
//! - an order at `t`: flown as an arc from `t` instead of a point turn, the flown position
//!   trails the planned one by the vector `R (sin theta - theta, 1 - cos theta)` once the turn
//!   is done, and by less during it; executed late by up to `delay`, the old heading is held
//!   for up to `delay` longer, `delay * 2 v_hi sin(theta / 2)` off at most. A `DIRECT`,
//!   flown as BlueSky and a pilot do (a turn towards the point from where the aircraft is,
//!   no anticipation), is such an order.
//! - a heading change of the navigation (a route point, a re-steer): flown by, cutting the
//!   corner by `R (1 / cos(theta / 2) - 1)` and arriving `R (2 tan(theta / 2) - theta)` ahead,
//!   from the turn's anticipation on (`R tan(theta / 2)` before the point); no delay.
//! - speed orders (below): the along-track distance between the flown and the planned speed
//!   profiles.
//! - a level change (`climb`/`descend`): vertically, the aircraft holds its band
//!   ([`super::VerticalBand`]) until the planned level-off plus `delay`; horizontally, at an
//!   altitude other than the plan's it meets another wind: at most the largest difference
//!   `w_spread` between two winds of the band, for as long as the band lasts (`T`), so
//!   `w_spread * T` off.
//! - the deviation is kept until the end (conservatively: a later direct order converges).
//!
//! # Speed changes
//! The plan changes speed at the type's rate `a` (kt/s, [`crate::model::Performance`]'s
//! acceleration or deceleration); an aircraft may change speed faster (BlueSky flies every
//! type at 0.97 kt/s at cruise, a pilot may push the throttles), anything from `a` up to an
//! instantaneous change, and start up to `delay` late. What the speeds do to the position is
//! the along-track distance `X_f(t) - X_p(t)`, `X(t) = integral of (v(s) - v_0) ds`.
//!
//! *One change* of the commanded speed by `dv` at `t = 0` from a speed both held (up, say;
//! down is the mirror): `X_f - X_p` lies in `[-delay dv, dv^2 / (2 a)]`, so it is at most
//! `max(delay dv, dv^2 / (2 a))` off. Proof. The flight starts at `d <= delay` and its rate is
//! at least `a`, so `v_f(s + d) >= v_p(s)`: `X_f(t) >= X_p(t - d)`, and
//! `X_p(t) - X_p(t - d) <= d dv` (the excess speed is at most `dv`). The other way, `v_f <=
//! v_0 + dv` gives `X_f(t) <= dv t`, and `X_p(t) >= dv t - dv^2 / (2 a)` (equality once the
//! plan is at the new speed, before that `dv t - a t^2 / 2 <= dv^2 / (2 a)` as
//! `(dv - a t)^2 >= 0`).
//!
//! *Changes that overlap* (an order while the plan or the flight has not settled at the
//! last commanded speed, with commanded steps `dv_k`, `S = sum |dv_k|`, `a` their slowest
//! rate): `|X_f - X_p| <= delay S + S^2 / a`. Proof. Let `c(t)` be the commanded speed on
//! time, `c_d(t)` as flown (each step up to `delay` late). `X_f - X_p` is the integral of
//! `(c_d - c) + (c - v_p) - (c_d - v_f)`. The first is at most `delay S`. For the others, the
//! lag `e = c - v` of a follower at rate at least `a` jumps by at most `|dv_k|` at each step
//! and otherwise shrinks towards 0 at `a` or faster: a queue served at rate `a`, whose total
//! wait is at most `sum_k |dv_k| (sum_{j<k} |dv_j| + |dv_k| / 2) / a <= S^2 / (2 a)`; both
//! followers' lags together give `S^2 / a`. Both are settled at the last command (`|c - v|
//! <= S`) by `delay + S / a` after the last step: a later change starts a new group, and the
//! groups' deviations add up.
//!
//! The plan's speed never leaves the envelope ([`crate::model::Performance`]: the type's Mach
//! and CAS limits at its level), so an aircraft can fly every commanded speed.

use super::{Leg, Order, OrderKind};
use crate::geometry::VectorNm;
use crate::model::{Execution, Wind};

const G_MPS2: f64 = 9.80665;
const MPS_PER_KT: f64 = 1852.0 / 3600.0;

/// Radius of a turn at `v_kt` and `bank_deg`, NM.
pub fn turn_radius_nm(v_kt: f64, bank_deg: f64) -> f64 {
    let v = v_kt * MPS_PER_KT;
    v * v / (G_MPS2 * bank_deg.to_radians().tan()) / 1852.0
}

/// How far an arc turn of `theta_rad` started at the order is from the point turn, at most.
pub fn arc_deviation_nm(radius_nm: f64, theta_rad: f64) -> f64 {
    let lateral = 1.0 - theta_rad.cos();
    let along = theta_rad - theta_rad.sin();
    radius_nm * lateral.hypot(along)
}

/// How far a fly-by turn of `theta_rad` is from the corner it cuts, at most, and how long
/// before the corner it starts (s).
pub fn fly_by_deviation(radius_nm: f64, theta_rad: f64, v_kt: f64) -> (f64, f64) {
    if theta_rad > std::f64::consts::FRAC_PI_2 {
        // Beyond 90 degrees an FMS flies over the point: an arc from it.
        return (arc_deviation_nm(radius_nm, theta_rad), 0.0);
    }
    let half = 0.5 * theta_rad;
    let cut = 1.0 / half.cos() - 1.0;
    let ahead = 2.0 * half.tan() - theta_rad;
    let anticipation_s = 3600.0 * radius_nm * half.tan() / v_kt.max(1.0);
    (radius_nm * (cut + ahead), anticipation_s)
}

/// How far (NM) one change of the commanded speed by `dv_kt`, planned at `rate_kt_per_s`,
/// may put the aircraft along its track when flown up to `delay_s` late at that rate or
/// faster (module docs, "One change").
pub fn speed_change_deviation_nm(dv_kt: f64, rate_kt_per_s: f64, delay_s: f64) -> f64 {
    (delay_s * dv_kt).max(dv_kt * dv_kt / (2.0 * rate_kt_per_s)) / 3600.0
}

/// The speed orders since the plan and the flight last both held the commanded speed.
#[derive(Debug, Clone, Copy)]
struct SpeedGroup {
    changes: u32,
    /// `S`: the commanded steps, summed as magnitudes (kt).
    sum_kt: f64,
    /// The deviation of the group's first change alone (NM).
    first_nm: f64,
    slowest_kt_per_s: f64,
    /// From this time on both have settled at the last command.
    settled_s: f64,
}

impl SpeedGroup {
    const EMPTY: Self = Self {
        changes: 0,
        sum_kt: 0.0,
        first_nm: 0.0,
        slowest_kt_per_s: f64::INFINITY,
        settled_s: f64::NEG_INFINITY,
    };

    /// The bound on the along-track deviation of the group (module docs).
    fn deviation_nm(&self, delay_s: f64) -> f64 {
        match self.changes {
            0 => 0.0,
            1 => self.first_nm,
            _ => {
                (delay_s * self.sum_kt + self.sum_kt * self.sum_kt / self.slowest_kt_per_s) / 3600.0
            }
        }
    }

    /// Adds a commanded step of `dv_kt` at `t_s`, planned at `rate_kt_per_s` (0 when the plan
    /// is already at the new command); returns how much the group's deviation grew.
    fn add(&mut self, t_s: f64, dv_kt: f64, rate_kt_per_s: f64, delay_s: f64) -> f64 {
        let before = self.deviation_nm(delay_s);
        if rate_kt_per_s > 0.0 {
            self.slowest_kt_per_s = self.slowest_kt_per_s.min(rate_kt_per_s);
        }
        // A group starts from a settled speed, so its first step always has a rate; should
        // one not, the bound is infinite and the trajectory is refused by its buffer.
        let rate = if self.slowest_kt_per_s.is_finite() {
            self.slowest_kt_per_s
        } else {
            0.0
        };
        if self.changes == 0 {
            self.first_nm = speed_change_deviation_nm(dv_kt, rate, delay_s);
        }
        self.changes += 1;
        self.sum_kt += dv_kt;
        self.settled_s = t_s + delay_s + self.sum_kt / rate;
        self.deviation_nm(delay_s) - before
    }
}

/// The speed an order commands, when it commands one.
fn commanded_kt(kind: &OrderKind) -> Option<f64> {
    match *kind {
        OrderKind::Turn { .. } | OrderKind::Climb { .. } | OrderKind::Descend { .. } => None,
        OrderKind::Speed { speed_kt, .. }
        | OrderKind::TurnAndSpeed { speed_kt, .. }
        | OrderKind::Direct { speed_kt, .. } => Some(speed_kt),
    }
}

/// The largest difference between two winds met between `lo_ft` and `hi_ft`, kt: the layers
/// are constant, so those at both ends and above each base between.
pub fn wind_spread_kt(wind: &Wind, lo_ft: f64, hi_ft: f64) -> f64 {
    // One wind everywhere (or none): nothing to differ, and no allocation on this path, which
    // runs for every trajectory kept with a level change.
    if wind.layers().len() <= 1 {
        return 0.0;
    }
    let winds: Vec<VectorNm> = wind
        .bases_between(lo_ft, hi_ft)
        .chain([lo_ft, hi_ft])
        .map(|h| wind.at_kt(h))
        .collect();
    let mut spread: f64 = 0.0;
    for (k, a) in winds.iter().enumerate() {
        for b in &winds[k + 1..] {
            spread = spread.max((a - b).norm());
        }
    }
    spread
}

/// How far (NM) a level change ordered at leg `k` may carry the aircraft off its planned
/// track through other winds: the wind spread of its band for as long as it is held.
fn level_change_deviation_nm(legs: &[Leg], k: usize, wind: &Wind) -> f64 {
    let band = legs[k].band;
    let Some((lo_ft, hi_ft)) = band.range_ft() else {
        return 0.0;
    };
    let until_s = legs[k + 1..]
        .iter()
        .find(|l| l.band != band)
        .map_or(f64::INFINITY, |l| l.t0_s);
    let spread_kt = wind_spread_kt(wind, lo_ft, hi_ft);
    if spread_kt == 0.0 {
        return 0.0;
    }
    spread_kt * (until_s - legs[k].t0_s) / 3600.0
}

/// Sets `buffer_nm` on every leg of one trajectory, flown in `wind`: the deviations of every
/// change that has started before the leg ends.
pub fn set_buffers(legs: &mut [Leg], orders: &[Order], exec: &Execution, wind: &Wind) {
    let delay_s = exec.execution_delay_s;
    if delay_s == 0.0 && exec.bank_deg.is_none() {
        return;
    }
    // (from_s, dev_nm) of each change, in time order.
    let mut changes: Vec<(f64, f64)> = Vec::new();
    let mut commanded = legs.first().map_or(0.0, |l| l.v0_kt);
    let mut group = SpeedGroup::EMPTY;
    for k in 1..legs.len() {
        let (before, after) = (&legs[k - 1], &legs[k]);
        let t = after.t0_s;
        let v = after.v0_kt;
        let cos = before.dir.dot(&after.dir).clamp(-1.0, 1.0);
        let theta = cos.acos();
        match orders.iter().find(|o| o.t_s == t) {
            Some(o) => {
                let target = commanded_kt(&o.kind).unwrap_or(commanded);
                let v_hi = v.max(commanded).max(target);
                let radius = exec.bank_deg.map_or(0.0, |b| turn_radius_nm(v_hi, b));
                let late = delay_s / 3600.0 * 2.0 * v_hi * (0.5 * theta).sin();
                let dv = (target - commanded).abs();
                let mut speed_nm = 0.0;
                if dv > 0.0 {
                    // The last group's deviation is already counted, by its orders.
                    if t >= group.settled_s {
                        group = SpeedGroup::EMPTY;
                    }
                    speed_nm = group.add(t, dv, after.a_kt_per_s.abs(), delay_s);
                }
                commanded = target;
                let level_nm = if o.is_vertical() {
                    level_change_deviation_nm(legs, k, wind)
                } else {
                    0.0
                };
                changes.push((
                    t,
                    arc_deviation_nm(radius, theta) + late + speed_nm + level_nm,
                ));
            }
            None if theta > 0.0 && exec.bank_deg.is_some() => {
                let v_hi = v.max(commanded);
                let radius = exec.bank_deg.map_or(0.0, |b| turn_radius_nm(v_hi, b));
                let (dev, anticipation_s) = fly_by_deviation(radius, theta, v);
                changes.push((t - anticipation_s, dev));
            }
            None => {}
        }
    }
    for k in 0..legs.len() {
        let end = legs.get(k + 1).map_or(f64::INFINITY, |l| l.t0_s);
        legs[k].buffer_nm = changes
            .iter()
            .filter(|(from, _)| *from < end)
            .map(|(_, dev)| dev)
            .sum();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{direction_of_heading, PointNm, VectorNm};
    use crate::kinematics;
    use proptest::prelude::*;

    const DT_S: f64 = 0.01;

    /// A flight due east at `v0_kt` given speed orders `(t_s, target_kt)` (whole seconds,
    /// ascending), planned at `up`/`down` kt/s: its legs (breaking at each order and at the
    /// end of each change) and orders.
    fn speed_plan(v0_kt: f64, steps: &[(f64, f64)], up: f64, down: f64) -> (Vec<Leg>, Vec<Order>) {
        let leg = |t0_s: f64, x: f64, v0_kt: f64, a_kt_per_s: f64| Leg {
            t0_s,
            start: PointNm::new(x, 0.0),
            dir: direction_of_heading(90.0),
            v0_kt,
            a_kt_per_s,
            wind_kt: VectorNm::zeros(),
            alt_ft: 35_000.0,
            rate_fpm: 0.0,
            buffer_nm: 0.0,
            band: crate::trajectory::VerticalBand::NONE,
        };
        let mut legs = vec![leg(0.0, 0.0, v0_kt, 0.0)];
        let mut ramp_end = f64::INFINITY;
        let mut target = v0_kt;
        let events: Vec<(f64, Option<f64>)> = steps.iter().map(|&(t, v)| (t, Some(v))).collect();
        let mut k = 0;
        loop {
            let next_order = events.get(k).map_or(f64::INFINITY, |e| e.0);
            let t = next_order.min(ramp_end);
            if t == f64::INFINITY {
                break;
            }
            let last = *legs.last().unwrap_or(&legs[0]);
            let x =
                last.start.x + kinematics::distance_nm(last.v0_kt, last.a_kt_per_s, t - last.t0_s);
            let v = last.speed_at(t);
            if t == next_order {
                target = steps[k].1;
                k += 1;
            }
            let v = if t == ramp_end { target } else { v };
            let a = kinematics::rate_towards(v, target, up, down);
            ramp_end = if a == 0.0 {
                f64::INFINITY
            } else {
                t + (target - v) / a
            };
            legs.push(leg(t, x, v, a));
        }
        let orders = steps
            .iter()
            .map(|&(t_s, speed_kt)| Order {
                t_s,
                kind: OrderKind::Speed { pct: 0, speed_kt },
            })
            .collect();
        (legs, orders)
    }

    /// The same flight as flown: each command `delays_s[k]` late (a multiple of [`DT_S`]),
    /// followed at `rate` kt/s both ways (infinite: at once); the largest excess, over
    /// time, of its distance to the plan over the plan's buffer at that time.
    fn worst_speed_excess(legs: &[Leg], steps: &[(f64, f64)], delays_s: &[f64], rate: f64) -> f64 {
        let (mut x, mut v, mut c) = (0.0, legs[0].v0_kt, legs[0].v0_kt);
        let mut worst = f64::NEG_INFINITY;
        for n in 0..80_000 {
            let t = f64::from(n) * DT_S;
            for (k, &(t_k, target)) in steps.iter().enumerate() {
                if ((t_k + delays_s[k]) / DT_S).round() as i64 == i64::from(n) {
                    c = target;
                }
            }
            let k = legs.partition_point(|l| l.t0_s <= t).saturating_sub(1);
            let gap = (legs[k].position_at(t).x - x).abs();
            worst = worst.max(gap - legs[k].buffer_nm);
            // One exact step of the follower (linear speed, a kink where it reaches `c`).
            let reach_s = (c - v).abs() / rate;
            let dist = if reach_s <= DT_S {
                0.5 * (v + c) * reach_s + c * (DT_S - reach_s)
            } else {
                let a = rate * (c - v).signum();
                v * DT_S + 0.5 * a * DT_S * DT_S
            };
            x += dist / 3600.0;
            v = if reach_s <= DT_S {
                c
            } else {
                v + rate * (c - v).signum() * DT_S
            };
        }
        worst
    }

    fn with_delay(delay_s: f64) -> Execution {
        Execution {
            earliest_order_s: 0.0,
            execution_delay_s: delay_s,
            bank_deg: None,
        }
    }

    #[test]
    fn a_faster_acceleration_than_planned_is_covered() {
        // An A320 told +45 kt, planned at 0.7 kt/s, done at once and on time: 0.40 NM ahead
        // of the plan once it is at the new speed, three times the 10 s delay's 0.125 NM.
        let steps = [(60.0, 495.0)];
        let (mut legs, orders) = speed_plan(450.0, &steps, 0.7, 0.9);
        set_buffers(&mut legs, &orders, &with_delay(10.0), &Wind::calm());
        let last = legs.last().map_or(0.0, |l| l.buffer_nm);
        let expected = 45.0 * 45.0 / (2.0 * 0.7) / 3600.0;
        assert!((last - expected).abs() < 1e-9, "{last} vs {expected}");
        let excess = worst_speed_excess(&legs, &steps, &[0.0], f64::INFINITY);
        assert!(
            (-1e-3..=1e-6).contains(&excess),
            "the bound is reached: {excess}"
        );
    }

    /// Positions (NM) of a flight along x that turns left by `theta` at `t_turn_s`: as planned
    /// (a point turn), and as flown with an arc of `radius_nm` started `late_s` after it,
    /// sampled every 0.05 s; returns the largest distance between the two at the same time.
    fn worst_gap_after_order(v_kt: f64, theta: f64, radius_nm: f64, late_s: f64) -> f64 {
        let (t_turn, v) = (60.0, v_kt / 3600.0);
        let plan = |t: f64| {
            if t <= t_turn {
                (v * t, 0.0)
            } else {
                let s = v * (t - t_turn);
                (v * t_turn + s * theta.cos(), s * theta.sin())
            }
        };
        let start = t_turn + late_s;
        let arc_s = theta * radius_nm / v;
        let flown = |t: f64| {
            if t <= start {
                (v * t, 0.0)
            } else if t <= start + arc_s {
                let a = v * (t - start) / radius_nm;
                (v * start + radius_nm * a.sin(), radius_nm * (1.0 - a.cos()))
            } else {
                let s = v * (t - start - arc_s);
                let (x, y) = (
                    v * start + radius_nm * theta.sin(),
                    radius_nm * (1.0 - theta.cos()),
                );
                (x + s * theta.cos(), y + s * theta.sin())
            }
        };
        (0..30_000)
            .map(|k| {
                let t = f64::from(k) * 0.05;
                let (p, q) = (plan(t), flown(t));
                (p.0 - q.0).hypot(p.1 - q.1)
            })
            .fold(0.0, f64::max)
    }

    /// The same for a fly-by of a route corner reached at `t_corner_s`: the largest distance
    /// at the same time between the corner path and the arc that cuts it.
    fn worst_gap_fly_by(v_kt: f64, theta: f64, radius_nm: f64) -> (f64, f64) {
        let (t_corner, v) = (200.0, v_kt / 3600.0);
        let plan = |t: f64| {
            if t <= t_corner {
                (v * t, 0.0)
            } else {
                let s = v * (t - t_corner);
                (v * t_corner + s * theta.cos(), s * theta.sin())
            }
        };
        let lead_nm = radius_nm * (0.5 * theta).tan();
        let start = t_corner - lead_nm / v;
        let arc_s = theta * radius_nm / v;
        let flown = |t: f64| {
            if t <= start {
                (v * t, 0.0)
            } else if t <= start + arc_s {
                let a = v * (t - start) / radius_nm;
                (v * start + radius_nm * a.sin(), radius_nm * (1.0 - a.cos()))
            } else {
                let s = v * (t - start - arc_s);
                let (x, y) = (
                    v * start + radius_nm * theta.sin(),
                    radius_nm * (1.0 - theta.cos()),
                );
                (x + s * theta.cos(), y + s * theta.sin())
            }
        };
        let mut worst = 0.0f64;
        let mut first_off = f64::INFINITY;
        for k in 0..30_000 {
            let t = f64::from(k) * 0.05;
            let (p, q) = (plan(t), flown(t));
            let gap = (p.0 - q.0).hypot(p.1 - q.1);
            if gap > 1e-9 {
                first_off = first_off.min(t);
            }
            worst = worst.max(gap);
        }
        (worst, t_corner - first_off)
    }

    /// A `DIRECT` flown as BlueSky flies it: from the order on, the heading turns at the
    /// rate of `radius_nm` towards the bearing of the point (`dist_nm` ahead, `theta` off the
    /// old heading), no anticipation; the plan flies the straight line to the point and on.
    /// Returns the largest distance between the two at the same time, until the flight is
    /// within 0.2 NM of the point.
    fn worst_gap_homing(v_kt: f64, theta: f64, radius_nm: f64, dist_nm: f64) -> f64 {
        let v = v_kt / 3600.0;
        let dt = 0.05;
        let (wx, wy) = (dist_nm * theta.cos(), dist_nm * theta.sin());
        let (mut x, mut y, mut h) = (0.0f64, 0.0f64, 0.0f64);
        let mut worst = 0.0f64;
        for k in 1..200_000 {
            if (wx - x).hypot(wy - y) < 0.2 {
                break;
            }
            let off = ((wy - y).atan2(wx - x) - h + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            let step = v / radius_nm * dt;
            h += off.clamp(-step, step);
            x += v * dt * h.cos();
            y += v * dt * h.sin();
            let s = v * dt * f64::from(k);
            worst = worst.max((s * theta.cos() - x).hypot(s * theta.sin() - y));
        }
        worst
    }

    #[test]
    fn a_40_degree_turn_at_fl350_is_wide() {
        // 450 kt at 25 degrees of bank: a 6.3 NM radius, 35 s for 40 degrees.
        let r = turn_radius_nm(450.0, 25.0);
        assert!((r - 6.33).abs() < 0.02, "{r}");
        let dev = arc_deviation_nm(r, 40f64.to_radians());
        assert!((1.5..1.6).contains(&dev), "{dev}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Against dense sampling: speed orders, alone or overlapping, flown up to `delay`
        /// late at the planned rate or faster (up to at once), stay within the buffers.
        #[test]
        fn speed_changes_stay_within_the_bound(
            v0 in 300.0f64..500.0,
            raw in proptest::collection::vec((5u32..120, -0.2f64..0.2, 0.0f64..1.0), 1..4),
            up in 0.4f64..0.8,
            faster in prop_oneof![Just(1.0), 1.0f64..3.0, Just(f64::INFINITY)],
        ) {
            let delay_s = 10.0;
            let mut t = 20.0;
            let (mut steps, mut delays) = (Vec::new(), Vec::new());
            // A pilot flies the orders in the order given: one is never flown before the one
            // given earlier, however late that one is (still at most `delay_s` late, since
            // the earlier order was given earlier).
            let mut flown_at = f64::NEG_INFINITY;
            for &(gap_s, pct, late) in &raw {
                t += f64::from(gap_s);
                steps.push((t, (v0 * (1.0 + pct)).round()));
                let delay = ((late * delay_s / DT_S).round() * DT_S).max(flown_at - t);
                flown_at = t + delay;
                delays.push(delay);
            }
            let down = up + 0.2;
            let (mut legs, orders) = speed_plan(v0, &steps, up, down);
            set_buffers(&mut legs, &orders, &with_delay(delay_s), &Wind::calm());
            let excess = worst_speed_excess(&legs, &steps, &delays, down * faster);
            prop_assert!(excess <= 1e-6, "flown {excess} NM beyond the buffer");
        }

        /// Against dense sampling: an order flown as an arc, up to `delay` late, stays within
        /// the bound of the plan's point turn.
        #[test]
        fn late_arcs_stay_within_the_bound(
            v in 250.0f64..520.0,
            theta_deg in 1.0f64..90.0,
            bank in 15.0f64..30.0,
            late_frac in 0.0f64..1.0,
        ) {
            let (theta, delay_s) = (theta_deg.to_radians(), 10.0);
            let r = turn_radius_nm(v, bank);
            let gap = worst_gap_after_order(v, theta, r, late_frac * delay_s);
            let bound = arc_deviation_nm(r, theta)
                + delay_s / 3600.0 * 2.0 * v * (0.5 * theta).sin();
            prop_assert!(gap <= bound + 1e-6, "gap {gap} bound {bound}");
        }

        /// Against dense sampling: a `DIRECT` to a point beyond the turn (at least three
        /// radii away), flown as a homing turn with no anticipation, stays within the
        /// order's arc bound.
        #[test]
        fn directs_homing_on_their_point_stay_within_the_bound(
            v in 250.0f64..520.0,
            theta_deg in 1.0f64..90.0,
            bank in 15.0f64..30.0,
            radii in 3.0f64..10.0,
        ) {
            let theta = theta_deg.to_radians();
            let r = turn_radius_nm(v, bank);
            let gap = worst_gap_homing(v, theta, r, radii * r);
            let bound = arc_deviation_nm(r, theta);
            prop_assert!(gap <= bound + 1e-3, "gap {gap} bound {bound}");
        }

        /// Against dense sampling: a fly-by stays within its bound, and leaves the plan no
        /// earlier than its anticipation says.
        #[test]
        fn fly_bys_stay_within_the_bound(
            v in 250.0f64..520.0,
            theta_deg in 1.0f64..90.0,
            bank in 15.0f64..30.0,
        ) {
            let theta = theta_deg.to_radians();
            let r = turn_radius_nm(v, bank);
            let (gap, left_before_s) = worst_gap_fly_by(v, theta, r);
            let (bound, anticipation_s) = fly_by_deviation(r, theta, v);
            prop_assert!(gap <= bound + 1e-6, "gap {gap} bound {bound}");
            prop_assert!(left_before_s <= anticipation_s + 0.05 + 1e-9);
        }
    }
}
