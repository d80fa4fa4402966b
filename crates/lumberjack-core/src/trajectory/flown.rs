//! What flying does to a plan (issue 12): how far an aircraft executing the orders within the
//! conflict's [`Execution`] assumptions may be from the planned legs (point turns, orders on
//! time). Each leg gets that bound as its `buffer_nm`; separation then keeps, for every pair,
//! plan distance >= minimum + both buffers, so that the separation promised holds for any
//! execution within the assumptions. Pure arithmetic over legs and orders: no search, no I/O.
//!
//! The bound, per change of the motion at `t` (heading change `theta`, true airspeed `v`,
//! turn radius `R = v^2 / (g tan(bank))`), all deviations adding up (triangle inequality):
//! - an order at `t`: flown as an arc from `t` instead of a point turn, the flown position
//!   trails the planned one by the vector `R (sin theta - theta, 1 - cos theta)` once the turn
//!   is done, and by less during it; executed late by up to `delay`, it is off by
//!   `delay * |v_before - v(s)|` at most, `<= delay * (2 v sin(theta / 2) + |v_target - v|)`.
//! - a heading change of the navigation (a route point, a re-steer): flown by, cutting the
//!   corner by `R (1 / cos(theta / 2) - 1)` and arriving `R (2 tan(theta / 2) - theta)` ahead,
//!   from the turn's anticipation on (`R tan(theta / 2)` before the point); no delay.
//! - the deviation is kept until the end (conservatively: a later direct order converges).

use super::{Leg, Order, OrderKind};
use crate::model::Execution;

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

/// The speed an order commands, when it commands one.
fn commanded_kt(kind: &OrderKind) -> Option<f64> {
    match *kind {
        OrderKind::Turn { .. } | OrderKind::Climb { .. } | OrderKind::Descend { .. } => None,
        OrderKind::Speed { speed_kt, .. }
        | OrderKind::TurnAndSpeed { speed_kt, .. }
        | OrderKind::Direct { speed_kt, .. } => Some(speed_kt),
    }
}

/// Sets `buffer_nm` on every leg of one trajectory: the deviations of every change that has
/// started before the leg ends.
pub fn set_buffers(legs: &mut [Leg], orders: &[Order], exec: &Execution) {
    let delay_h = exec.execution_delay_s / 3600.0;
    if delay_h == 0.0 && exec.bank_deg.is_none() {
        return;
    }
    // (from_s, dev_nm) of each change, in time order.
    let mut changes: Vec<(f64, f64)> = Vec::new();
    for k in 1..legs.len() {
        let (before, after) = (&legs[k - 1], &legs[k]);
        let t = after.t0_s;
        let v = after.v0_kt;
        let cos = before.dir.dot(&after.dir).clamp(-1.0, 1.0);
        let theta = cos.acos();
        let radius = exec.bank_deg.map_or(0.0, |b| turn_radius_nm(v, b));
        match orders.iter().find(|o| o.t_s == t) {
            Some(o) => {
                let dv = commanded_kt(&o.kind).map_or(0.0, |target| (target - v).abs());
                let late = delay_h * (2.0 * v * (0.5 * theta).sin() + dv);
                changes.push((t, arc_deviation_nm(radius, theta) + late));
            }
            None if theta > 0.0 && radius > 0.0 => {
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
    use proptest::prelude::*;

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
