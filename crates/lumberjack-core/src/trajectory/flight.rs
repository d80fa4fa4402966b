//! How an aircraft flies between orders, as legs: its navigation flying the route (steering
//! for the wind), a held heading, speed changes at the type's rates, the vertical profile
//! and the wind layers it meets. Generation decides which orders to give; this module only
//! flies them. Pure arithmetic: it may not know about separation, search or I/O.
//!
//! What breaks a leg: an order; the end of a speed change; a route point reached; a level-off
//! or a wind layer's base crossed. The vertical profile belongs to the trajectory: it starts
//! as the aircraft's own (level, or climbing to its cleared level) and a `climb`/`descend`
//! order replaces it from the order's time on (at the type's rate, to the new level), so its
//! breaks are computed from the clearance being flown. A level change also holds a
//! [`VerticalBand`] from its order until its planned level-off plus the execution delay: the
//! end of the band breaks a leg too. A navigated leg is steered, at its start, so that it
//! reaches its route point within the leg when it can, or else ends on the straight line to
//! it: an FMS keeps the aircraft on its course, and re-steering at every break keeps the
//! ground track on it to within the curvature of one leg.

use super::{Leg, VerticalBand};
use crate::geometry::{self, direction_of_heading, Direction, PointNm, VectorNm};
use crate::kinematics;
use crate::model::{Aircraft, Vertical, Wind};
use nalgebra::Unit;

/// How the aircraft is steered between orders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Nav {
    /// Holding the heading of the current leg.
    Heading,
    /// Its navigation flies to route point `to`, then on along the route.
    Route { to: u8 },
}

/// What the aircraft was last told to fly. The position and the speed are in the last leg.
#[derive(Debug, Clone, Copy)]
pub(super) struct Clearance {
    /// The heading flown on the current leg (held under [`Nav::Heading`]).
    pub heading_deg: f64,
    /// Target of the speed change in progress (equal to the speed when none).
    pub target_kt: f64,
    /// When the speed change in progress ends (the leg start when there is none).
    pub change_end_s: f64,
    pub nav: Nav,
    /// The first route point still ahead: where a direct order may rejoin at the earliest.
    pub next_point: u8,
    /// When the current leg reaches its route point (`INFINITY` when it does not).
    reach_s: f64,
    /// The vertical clearance flown: `vertical` started at `vertical_t0_s`.
    pub vertical: Vertical,
    pub vertical_t0_s: f64,
    /// The level change that may still be under way as flown, when there is one.
    band: Option<Band>,
}

/// How fast an aircraft changes its vertical rate, ft/min per second: BlueSky's 300, a gentle
/// pitch change (under 0.02 g). Reaching the rate and levelling off at it cost a level change
/// at most `rate / this` seconds against the plan's instant rate, which its band adds.
pub const LEVEL_CHANGE_RAMP_FPM_PER_S: f64 = 300.0;

/// A [`VerticalBand`] being held: from the lowest to the highest altitude, until a time.
#[derive(Debug, Clone, Copy)]
struct Band {
    lo_ft: f64,
    hi_ft: f64,
    until_s: f64,
}

impl Clearance {
    pub fn altitude_at_ft(&self, t_s: f64) -> f64 {
        self.vertical.altitude_at_ft(t_s - self.vertical_t0_s)
    }

    /// The level the aircraft is cleared to.
    pub fn cleared_ft(&self) -> f64 {
        self.vertical.cleared_ft
    }

    /// True when the aircraft flies level at `t_s` (on the plan).
    pub fn is_level_at(&self, t_s: f64) -> bool {
        self.vertical.rate_at_fpm(t_s - self.vertical_t0_s) == 0.0
    }

    /// The band held on a leg starting at `t_s`.
    fn band_at(&self, t_s: f64) -> VerticalBand {
        match self.band {
            Some(b) if b.until_s > t_s => VerticalBand::between(b.lo_ft, b.hi_ft),
            _ => VerticalBand::NONE,
        }
    }

    /// When the band held after `t_s` ends (`INFINITY`: none is held).
    fn band_end_after(&self, t_s: f64) -> f64 {
        match self.band {
            Some(b) if b.until_s > t_s => b.until_s,
            _ => f64::INFINITY,
        }
    }

    /// The next level-off or layer base crossed after `t_s` (`INFINITY`: none).
    fn next_break_after(&self, wind: &Wind, t_s: f64) -> f64 {
        self.vertical_t0_s
            + self
                .vertical
                .next_break_after_s(wind, t_s - self.vertical_t0_s)
    }

    /// Altitude and rate at `t_s`, and the wind of the vertical piece holding it (the layer of
    /// its mid-point, as the API's motion rule says: between two breaks the aircraft stays in
    /// one layer, so the mid-point of what is left of the piece is in the same one).
    fn air_at(&self, wind: &Wind, t_s: f64) -> (f64, f64, VectorNm) {
        let next = self.next_break_after(wind, t_s);
        let mid = if next.is_finite() {
            0.5 * (t_s + next)
        } else {
            t_s + 60.0
        };
        let dt = t_s - self.vertical_t0_s;
        (
            self.vertical.altitude_at_ft(dt),
            self.vertical.rate_at_fpm(dt),
            wind.at_kt(self.altitude_at_ft(mid)),
        )
    }
}

/// The strongest wind between two altitudes, kt.
fn strongest_between_kt(wind: &Wind, lo_ft: f64, hi_ft: f64) -> f64 {
    wind.bases_between(lo_ft, hi_ft)
        .chain([lo_ft, hi_ft])
        .map(|h| wind.at_kt(h).norm())
        .fold(0.0, f64::max)
}

/// The legs of one trajectory being built.
pub(super) struct Flight<'a> {
    ac: &'a Aircraft,
    wind: &'a Wind,
    /// How late an order may be executed, s: how long a level change's band outlasts its
    /// planned level-off.
    delay_s: f64,
    pub legs: Vec<Leg>,
    /// The strongest wind met at any level the aircraft may fly, kt: ordered speeds must stay
    /// above it.
    pub strongest_wind_kt: f64,
}

/// Most legs one flight may add before it is given up as not converging (a guard against
/// rounding loops; real flights have a few dozen).
const MAX_LEGS: usize = 4096;

impl<'a> Flight<'a> {
    /// The aircraft at `t = 0`: on its route or on its heading, at its speed; orders will be
    /// executed up to `delay_s` late.
    pub fn start(ac: &'a Aircraft, wind: &'a Wind, delay_s: f64) -> (Self, Clearance) {
        let (lo_ft, hi_ft) = ac.reachable_band_ft();
        let strongest_wind_kt = strongest_between_kt(wind, lo_ft, hi_ft);
        let mut f = Self {
            ac,
            wind,
            delay_s,
            legs: Vec::with_capacity(16),
            strongest_wind_kt,
        };
        let mut state = Clearance {
            heading_deg: ac.heading_deg,
            target_kt: ac.speed_kt,
            change_end_s: 0.0,
            nav: if ac.on_heading {
                Nav::Heading
            } else {
                Nav::Route { to: 0 }
            },
            next_point: 0,
            reach_s: f64::INFINITY,
            vertical: ac.vertical,
            vertical_t0_s: 0.0,
            band: None,
        };
        f.start_leg(&mut state, 0.0, ac.start, ac.speed_kt);
        (f, state)
    }

    pub fn wind(&self) -> &'a Wind {
        self.wind
    }

    pub fn last_leg(&self) -> Leg {
        // A flight always holds its first leg.
        self.legs[self.legs.len() - 1]
    }

    /// True airspeed at `t_s` on the current leg.
    pub fn speed_now(&self, state: &Clearance, t_s: f64) -> f64 {
        let leg = self.last_leg();
        if leg.a_kt_per_s != 0.0 && t_s >= state.change_end_s {
            state.target_kt
        } else {
            leg.speed_at(t_s)
        }
    }

    /// The next time the motion changes by itself after the current leg's start.
    fn next_event(&self, state: &Clearance) -> f64 {
        let leg = self.last_leg();
        let speed = if leg.a_kt_per_s != 0.0 {
            state.change_end_s
        } else {
            f64::INFINITY
        };
        speed
            .min(state.next_break_after(self.wind, leg.t0_s))
            .min(state.band_end_after(leg.t0_s))
            .min(state.reach_s)
    }

    /// Flies on until `t_s`, adding a leg at every change of the motion up to it. Returns the
    /// time of arrival at the exit when it comes on the way.
    pub fn advance(&mut self, state: &mut Clearance, t_s: f64) -> Option<f64> {
        // A guard on steps as well as on legs: a step that rewrites the last leg in place
        // adds none.
        for _ in 0..4 * MAX_LEGS {
            let t = self.next_event(state);
            if t == f64::INFINITY || t > t_s || self.legs.len() > MAX_LEGS {
                return None;
            }
            if self.continue_at(state, t) {
                return Some(t);
            }
        }
        None
    }

    /// Starts the leg that follows an event at `t_s`; true when the event is the arrival at
    /// the exit (the leg is then not started).
    fn continue_at(&mut self, state: &mut Clearance, t_s: f64) -> bool {
        let leg = self.last_leg();
        let mut p = leg.position_at(t_s);
        let v = self.speed_now(state, t_s);
        if let Nav::Route { to } = state.nav {
            if t_s >= state.reach_s {
                let k = usize::from(to);
                // Land exactly on the point: rounding must not carry over to the next leg.
                p = self.ac.route[k].point;
                state.reach_s = f64::INFINITY;
                if k + 1 == self.ac.route.len() {
                    return true;
                }
                state.nav = Nav::Route { to: to + 1 };
                state.next_point = to + 1;
            }
        }
        self.start_leg(state, t_s, p, v);
        false
    }

    /// Starts a leg at `t_s` from `p` at `v_kt`, steering by `state`.
    fn start_leg(&mut self, state: &mut Clearance, t_s: f64, p: PointNm, v_kt: f64) {
        let perf = &self.ac.perf;
        let a = if v_kt == state.target_kt || t_s >= state.change_end_s {
            0.0
        } else {
            kinematics::rate_towards(
                v_kt,
                state.target_kt,
                perf.accel_kt_per_s,
                perf.decel_kt_per_s,
            )
        };
        let (alt_ft, rate_fpm, wind_kt) = state.air_at(self.wind, t_s);
        let dir = match state.nav {
            Nav::Heading => direction_of_heading(state.heading_deg),
            Nav::Route { to } => {
                let piece_end = if a != 0.0 {
                    state.change_end_s
                } else {
                    f64::INFINITY
                }
                .min(state.next_break_after(self.wind, t_s))
                .min(state.band_end_after(t_s));
                let x = self.ac.route[usize::from(to)].point;
                let (dir, reach_s) = steer(p, x, v_kt, a, wind_kt, piece_end - t_s);
                state.reach_s = t_s + reach_s;
                state.heading_deg = geometry::heading_deg_of(&dir);
                dir
            }
        };
        let leg = Leg {
            t0_s: t_s,
            start: p,
            dir,
            v0_kt: v_kt,
            a_kt_per_s: a,
            wind_kt,
            alt_ft,
            rate_fpm,
            buffer_nm: 0.0,
            band: state.band_at(t_s),
        };
        let last = self.legs.len().wrapping_sub(1);
        match self.legs.last() {
            Some(l) if l.t0_s == t_s => self.legs[last] = leg,
            _ => self.legs.push(leg),
        }
    }

    /// An order at `t_s`: fly `heading_deg` (the navigation stops steering) and change speed
    /// towards `target_kt`.
    pub fn order(&mut self, state: &mut Clearance, t_s: f64, heading_deg: f64, target_kt: f64) {
        let p = self.last_leg().position_at(t_s);
        let v = self.speed_now(state, t_s);
        state.nav = Nav::Heading;
        state.reach_s = f64::INFINITY;
        state.heading_deg = heading_deg;
        self.set_target(state, t_s, v, target_kt);
        self.start_leg(state, t_s, p, v);
    }

    /// A level change at `t_s`: from the altitude there to `level_ft` at `rate_fpm` (signed),
    /// heading and speed as they were (a navigated aircraft goes on flying its route).
    ///
    /// It holds a band ([`VerticalBand`]) from the altitude there to `level_ft`, for as long as
    /// crossing it at `rate_fpm` takes, plus the delay, plus the time to reach the rate and
    /// level off ([`LEVEL_CHANGE_RAMP_FPM_PER_S`]). When the band of an earlier change is still
    /// held, the aircraft as flown may be anywhere in it: the new band covers both, and its
    /// crossing time is that of all of it.
    pub fn level_order(&mut self, state: &mut Clearance, t_s: f64, level_ft: f64, rate_fpm: f64) {
        let p = self.last_leg().position_at(t_s);
        let v = self.speed_now(state, t_s);
        let alt_ft = state.altitude_at_ft(t_s);
        let (mut lo_ft, mut hi_ft) = (alt_ft.min(level_ft), alt_ft.max(level_ft));
        let mut until_s = t_s;
        if let Some(b) = state.band.filter(|b| b.until_s > t_s) {
            lo_ft = lo_ft.min(b.lo_ft);
            hi_ft = hi_ft.max(b.hi_ft);
            until_s = b.until_s;
        }
        let crossing_s = (hi_ft - lo_ft) / rate_fpm.abs() * 60.0;
        let ramp_s = rate_fpm.abs() / LEVEL_CHANGE_RAMP_FPM_PER_S;
        state.band = Some(Band {
            lo_ft,
            hi_ft,
            until_s: until_s.max(t_s + crossing_s + ramp_s + self.delay_s),
        });
        state.vertical = Vertical {
            altitude_ft: alt_ft,
            rate_fpm,
            cleared_ft: level_ft,
        };
        state.vertical_t0_s = t_s;
        self.start_leg(state, t_s, p, v);
    }

    fn set_target(&self, state: &mut Clearance, t_s: f64, v_kt: f64, target_kt: f64) {
        let perf = &self.ac.perf;
        let a = kinematics::rate_towards(v_kt, target_kt, perf.accel_kt_per_s, perf.decel_kt_per_s);
        state.target_kt = target_kt;
        state.change_end_s = if a == 0.0 {
            t_s
        } else {
            t_s + (target_kt - v_kt) / a
        };
    }

    /// A direct order at `t_s` to route point `to` at `target_kt`, then the route to the exit
    /// and straight on past it. Returns the exit time (`INFINITY` if it is never reached) and
    /// the heading the order gives.
    pub fn fly_direct(
        &mut self,
        state: &mut Clearance,
        t_s: f64,
        to: u8,
        target_kt: f64,
    ) -> (f64, f64) {
        let p = self.last_leg().position_at(t_s);
        let v = self.speed_now(state, t_s);
        state.nav = Nav::Route { to };
        state.next_point = state.next_point.max(to);
        self.set_target(state, t_s, v, target_kt);
        self.start_leg(state, t_s, p, v);
        let heading_deg = state.heading_deg;
        let Some(t_exit) = self.advance(state, f64::INFINITY) else {
            return (f64::INFINITY, heading_deg);
        };
        self.past_exit(state, t_exit);
        (t_exit, heading_deg)
    }

    /// After the exit the aircraft goes on straight, at the speed it has there, through the
    /// rest of its vertical profile: the other aircraft of a pair may still be flying.
    fn past_exit(&mut self, state: &mut Clearance, t_exit: f64) {
        let leg = self.last_leg();
        let v = if leg.a_kt_per_s != 0.0 && t_exit >= state.change_end_s {
            state.target_kt
        } else {
            leg.speed_at(t_exit)
        };
        state.nav = Nav::Heading;
        state.heading_deg = geometry::heading_deg_of(&leg.dir);
        state.target_kt = v;
        state.change_end_s = t_exit;
        state.reach_s = f64::INFINITY;
        self.start_leg(state, t_exit, self.ac.exit, v);
        self.advance(state, f64::INFINITY);
    }

    /// Holds the current heading (no order) through the whole look-ahead: a locked aircraft
    /// on a heading.
    pub fn hold_to_end(&mut self, state: &mut Clearance) {
        self.advance(state, f64::INFINITY);
    }
}

/// The heading that takes an aircraft from `p` to `x` at `v_kt`, changing speed at `a_kt_per_s`,
/// in `wind_kt`, over a leg of at most `len_s` seconds; and the time it reaches `x`
/// (`INFINITY` when it does not within the leg: the heading then ends the leg on the straight
/// line from `p` to `x`).
fn steer(
    p: PointNm,
    x: PointNm,
    v_kt: f64,
    a_kt_per_s: f64,
    wind_kt: VectorNm,
    len_s: f64,
) -> (Direction, f64) {
    let d = x - p;
    let dist = d.norm();
    let w = wind_kt / 3600.0;
    if dist < 1e-9 {
        return (direction_of_heading(0.0), 0.0);
    }
    let air_nm = |dt: f64| kinematics::distance_nm(v_kt, a_kt_per_s, dt);
    // Reached within the leg when the air distance covered catches up with the distance to
    // the point in the moving air: f(dt) = air(dt) - |d - w dt| grows from -|d|.
    let f = |dt: f64| air_nm(dt) - (d - w * dt).norm();
    let reach_dt = if a_kt_per_s == 0.0 {
        // |d - w dt| = v dt: a quadratic with one positive root.
        let vs = v_kt / 3600.0;
        let qa = vs * vs - w.dot(&w);
        let qb = 2.0 * d.dot(&w);
        let qc = -dist * dist;
        let sq = (qb * qb - 4.0 * qa * qc).max(0.0).sqrt();
        let dt = if qb >= 0.0 {
            -2.0 * qc / (qb + sq)
        } else {
            (sq - qb) / (2.0 * qa)
        };
        (dt.is_finite() && dt >= 0.0 && dt <= len_s).then_some(dt)
    } else if len_s.is_finite() && f(len_s) >= 0.0 {
        let (mut lo, mut hi) = (0.0, len_s);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if f(mid) >= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi)
    } else {
        None
    };
    if let Some(dt) = reach_dt {
        let air = d - w * dt;
        return (Unit::new_normalize(air), dt);
    }
    // End on the line p -> x: the point at `q` along it with |u q - w len| = air(len).
    let u = d / dist;
    let wl = w * len_s;
    let s = air_nm(len_s);
    let uw = u.dot(&wl);
    let q = uw + (uw * uw - wl.dot(&wl) + s * s).max(0.0).sqrt();
    (Unit::new_normalize(u * q - wl), f64::INFINITY)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// A steered leg reaches its point when it says so, or ends on the line to it.
        #[test]
        fn steering_reaches_the_point_or_the_line(
            x in -60.0..60.0f64, y in -60.0..60.0f64,
            v in 200.0..500.0f64, a in prop::sample::select(vec![0.0, 1.0, -1.0]),
            wx in -150.0..150.0f64, wy in -150.0..150.0f64,
            len_s in 10.0..900.0f64,
        ) {
            let p = PointNm::new(0.0, 0.0);
            let target = PointNm::new(x, y);
            prop_assume!((target - p).norm() > 0.5);
            let wind = VectorNm::new(wx, wy);
            prop_assume!(v + a * len_s > wind.norm() + 20.0);
            let (dir, reach) = steer(p, target, v, a, wind, len_s);
            let leg = Leg {
                t0_s: 0.0, start: p, dir, v0_kt: v, a_kt_per_s: a, wind_kt: wind,
                alt_ft: 35_000.0, rate_fpm: 0.0, buffer_nm: 0.0, band: VerticalBand::NONE,
            };
            if reach.is_finite() {
                prop_assert!(reach <= len_s + 1e-9);
                prop_assert!((leg.position_at(reach) - target).norm() < 1e-6);
            } else {
                let end = leg.position_at(len_s) - p;
                let u = (target - p) / (target - p).norm();
                let off = end.x * u.y - end.y * u.x;
                prop_assert!(off.abs() < 1e-6, "off the line by {off}");
                prop_assert!(end.dot(&u) > 0.0 && end.norm() < (target - p).norm() + 1e-9);
            }
        }
    }
}
