//! What leaves the solver for a controller: per aircraft, the orders as an ATC would say
//! them, and the trajectory as breakpoints, one per leg (between two consecutive points: the
//! heading held, the true airspeed changing linearly, the wind added, the altitude linear;
//! the last point is level and the motion goes on from it unchanged); and whether the set is
//! separated, with its losses when it is not. Pure formatting: no search, no I/O.

use crate::geometry::{self, GeoPoint, PointNm};
use crate::model::isa::{Rounding, SpokenSpeed};
use crate::model::{Conflict, PerformanceModel, Waypoint};
use crate::separation;
use crate::trajectory::{Leg, Order, OrderKind, TrajectoryRef, TrajectorySet};

/// One point of an emitted trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breakpoint {
    pub t_s: f64,
    pub position: PointNm,
    /// Set when the conflict was given in WGS84.
    pub geo: Option<GeoPoint>,
    /// True airspeed.
    pub speed_kt: f64,
    /// Heading flown from this point on.
    pub heading_deg: f64,
    pub alt_ft: f64,
    /// Vertical rate from this point on, ft/min.
    pub vertical_rate_fpm: f64,
    /// Over the ground, from this point on (equal to the speed and heading in still air).
    pub ground_speed_kt: f64,
    pub track_deg: f64,
    /// The room kept around the aircraft from this point on for the way the plan will be
    /// flown (late orders, arc turns: [`crate::trajectory::flown`]), NM.
    pub buffer_nm: f64,
    /// The lowest and highest altitudes the aircraft may be at from this point on while a
    /// level change may be under way as flown ([`crate::trajectory::VerticalBand`]), ft;
    /// `None`: at the planned altitude.
    pub vertical_band_ft: Option<(f64, f64)>,
}

/// An order with its phrasing.
#[derive(Debug, Clone, PartialEq)]
pub struct SpokenOrder {
    pub order: Order,
    pub text: String,
    /// The name of the route point a direct order goes to (see [`waypoint_name`]).
    pub waypoint: Option<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct AircraftAdvisory {
    pub callsign: String,
    /// The performance model the trajectory was flown and costed with.
    pub performance_model: PerformanceModel,
    pub fuel_kg: f64,
    pub extra_fuel_kg: f64,
    /// Empty when the aircraft keeps its direct flight.
    pub orders: Vec<SpokenOrder>,
    pub trajectory: Vec<Breakpoint>,
    pub exit_t_s: f64,
    /// The legs the breakpoints describe, as the solver flew them (kept, so that a sector's
    /// advisory is checked on the very legs its clusters chose).
    pub legs: Vec<Leg>,
}

impl AircraftAdvisory {
    /// Its trajectory, for the separation checks.
    pub fn trajectory_ref(&self) -> TrajectoryRef<'_> {
        TrajectoryRef {
            legs: &self.legs,
            orders: &[],
            t_exit_s: self.exit_t_s,
            fuel_kg: self.fuel_kg,
        }
    }
}

/// A full resolution: one trajectory per aircraft.
#[derive(Debug, Clone, PartialEq)]
pub struct Advisory {
    pub aircraft: Vec<AircraftAdvisory>,
    pub total_fuel_kg: f64,
    pub extra_fuel_kg: f64,
    /// Smallest horizontal distance between two aircraft while they are closer than the
    /// vertical minimum; `None` when no pair ever is.
    pub min_separation_nm: Option<f64>,
    /// The separation guaranteed for any execution within the conflict's assumptions (late
    /// orders, turns flown as arcs): the planned distance less both aircraft's buffers.
    pub min_separation_flown_nm: Option<f64>,
    /// False for a best-effort advisory: some pair loses separation (see `losses`).
    pub separated: bool,
    /// The losses of separation of the trajectories chosen (empty when separated).
    pub losses: Vec<Loss>,
}

/// A loss of separation between two aircraft: closer than both minima at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loss {
    /// Indices of the two aircraft, lower first.
    pub pair: [usize; 2],
    pub from_s: f64,
    pub to_s: f64,
    /// Smallest horizontal distance during the loss.
    pub min_separation_nm: f64,
}

/// What phrasing an order needs to know of the aircraft and of the moment it is given.
#[derive(Debug, Clone, Copy)]
pub struct Voice<'a> {
    pub callsign: &'a str,
    /// The route points a direct order may go to (the last is the exit).
    pub route: &'a [Waypoint],
    /// The speed the aircraft was flying when the conflict was posted: "normal speed".
    pub own_speed_kt: f64,
    /// True airspeed just before the order.
    pub speed_before_kt: f64,
    /// Where the order is given: Mach at and above FL245, knots IAS below.
    pub alt_ft: f64,
}

/// Phrases an order as a controller gives it: turns in degrees, speeds as a Mach number or
/// knots IAS ([`SpokenSpeed`]), the direct order with its route point, and with the speed
/// change it carries ("RESUME NORMAL SPEED" for the aircraft's own), a level change with the
/// rate its vertical band assumes ([`spoken_rate_fpm`]).
pub fn phrase(v: &Voice<'_>, order: &Order) -> String {
    let callsign = v.callsign;
    let turn = |deg: i16| {
        let side = if deg < 0 { "LEFT" } else { "RIGHT" };
        format!("TURN {side} {} DEGREES", deg.unsigned_abs())
    };
    let speed = |kt: f64| {
        let verb = if kt < v.speed_before_kt {
            "REDUCE"
        } else {
            "INCREASE"
        };
        let spoken = SpokenSpeed::of_tas(kt, v.alt_ft, Rounding::Nearest);
        format!("{verb} SPEED TO {}", spoken.phrase())
    };
    match order.kind {
        OrderKind::Turn { turn_deg, .. } => format!("{callsign} {}", turn(turn_deg)),
        OrderKind::Speed { speed_kt, .. } => format!("{callsign} {}", speed(speed_kt)),
        OrderKind::TurnAndSpeed {
            turn_deg, speed_kt, ..
        } => format!("{callsign} {} AND {}", turn(turn_deg), speed(speed_kt)),
        OrderKind::Climb { level_ft, rate_fpm } => format!(
            "{callsign} CLIMB TO {}, AT {} FEET PER MINUTE OR GREATER",
            flight_level(level_ft),
            spoken_rate_fpm(rate_fpm)
        ),
        OrderKind::Descend { level_ft, rate_fpm } => format!(
            "{callsign} DESCEND TO {}, AT {} FEET PER MINUTE OR GREATER",
            flight_level(level_ft),
            spoken_rate_fpm(rate_fpm)
        ),
        OrderKind::Direct {
            to: k, speed_kt, ..
        } => {
            let name = waypoint_name(v.route, usize::from(k));
            if (speed_kt - v.speed_before_kt).abs() < 0.5 {
                format!("{callsign} PROCEED DIRECT {name}")
            } else if speed_kt == v.own_speed_kt {
                format!("{callsign} PROCEED DIRECT {name}, RESUME NORMAL SPEED")
            } else {
                format!("{callsign} PROCEED DIRECT {name}, {}", speed(speed_kt))
            }
        }
    }
}

/// A level change's rate as spoken (Doc 4444's "AT 1100 FEET PER MINUTE OR GREATER"): the
/// planned rate rounded up to a hundred ft/min. The vertical band counts every level between
/// the two from the order on, for a pilot at least at the planned rate
/// ([`crate::trajectory::VerticalBand`]); one told a rounded-down rate could climb slower and
/// leave the band late, one told this one is at or above it.
pub fn spoken_rate_fpm(rate_fpm: f64) -> i64 {
    // Less a hair, so that a plan's 1,100.0000001 ft/min (a rate computed in m/s) is spoken
    // 1100, not 1200.
    ((rate_fpm.abs() - 1e-6) / 100.0).ceil().max(1.0) as i64 * 100
}

/// A level as spoken: `FL340` (hundreds of feet, three digits).
pub fn flight_level(level_ft: f64) -> String {
    format!("FL{:03}", (level_ft / 100.0).round() as i64)
}

/// What a controller calls route point `k`: its name, `EXIT` for an unnamed exit, `WP<k+1>`
/// for an unnamed route point.
pub fn waypoint_name(route: &[Waypoint], k: usize) -> String {
    match route.get(k).and_then(|w| w.name.clone()) {
        Some(name) => name,
        None if k + 1 >= route.len() => "EXIT".to_string(),
        None => format!("WP{}", k + 1),
    }
}

/// Builds the advisory for trajectory `choice[i]` of each aircraft `i`.
pub fn build(conflict: &Conflict, sets: &[&TrajectorySet], choice: &[usize]) -> Advisory {
    let mut aircraft = Vec::with_capacity(choice.len());
    for (i, (&set, &c)) in sets.iter().zip(choice).enumerate() {
        let ac = &conflict.aircraft[i];
        let t = set.get(c);
        let mut trajectory: Vec<Breakpoint> = Vec::with_capacity(t.legs.len());
        for (k, leg) in t.legs.iter().enumerate() {
            // Orders at one instant may leave a zero-length leg; a point per instant is enough.
            if let Some(next) = t.legs.get(k + 1) {
                if next.t0_s <= leg.t0_s {
                    continue;
                }
            }
            let p = leg.start;
            let ground = leg.ground_velocity_kt(leg.t0_s);
            trajectory.push(Breakpoint {
                t_s: leg.t0_s,
                position: p,
                geo: conflict.projection.map(|proj| proj.to_geo(p)),
                speed_kt: leg.v0_kt,
                heading_deg: geometry::heading_deg_of(&leg.dir),
                alt_ft: leg.alt_ft,
                vertical_rate_fpm: leg.rate_fpm,
                ground_speed_kt: ground.norm(),
                track_deg: geometry::heading_deg_of(&ground),
                buffer_nm: leg.buffer_nm,
                vertical_band_ft: leg.band.range_ft(),
            });
        }
        // An aircraft on a heading must be told to rejoin its route, even with no manoeuvre.
        let manoeuvres = t.orders.iter().any(Order::is_manoeuvre) || ac.on_heading;
        let orders = if manoeuvres {
            t.orders
                .iter()
                .map(|o| SpokenOrder {
                    order: *o,
                    waypoint: match o.kind {
                        OrderKind::Direct { to, .. } => {
                            Some(waypoint_name(&ac.route, usize::from(to)))
                        }
                        _ => None,
                    },
                    text: phrase(
                        &Voice {
                            callsign: &ac.callsign,
                            route: &ac.route,
                            own_speed_kt: ac.speed_kt,
                            speed_before_kt: t.leg_at(o.t_s - 1e-9).speed_at(o.t_s),
                            alt_ft: t.leg_at(o.t_s).altitude_at(o.t_s),
                        },
                        o,
                    ),
                })
                .collect()
        } else {
            Vec::new()
        };
        aircraft.push(AircraftAdvisory {
            callsign: ac.callsign.clone(),
            performance_model: ac.performance_model.clone(),
            fuel_kg: t.fuel_kg,
            extra_fuel_kg: set.extra_fuel_kg(c),
            orders,
            trajectory,
            exit_t_s: t.t_exit_s,
            legs: t.legs.to_vec(),
        });
    }
    assemble(conflict, aircraft, &|_, _| true, (None, None))
}

/// The smallest distances, planned and as flown; `None` when no pair is ever vertically
/// close.
pub type MinNm = (Option<f64>, Option<f64>);

/// The advisory of `aircraft` (one per aircraft of `conflict`, in order): its totals and
/// its separation figures over the pairs `check` selects (a sector leaves out the pairs
/// that never move, whose smallest distances it gives as `known`).
pub fn assemble(
    conflict: &Conflict,
    aircraft: Vec<AircraftAdvisory>,
    check: &dyn Fn(usize, usize) -> bool,
    known: MinNm,
) -> Advisory {
    let ((min_separation_nm, min_separation_flown_nm), losses) =
        separation_of(conflict, &aircraft, check, known);
    Advisory {
        total_fuel_kg: aircraft.iter().map(|a| a.fuel_kg).sum(),
        extra_fuel_kg: aircraft.iter().map(|a| a.extra_fuel_kg).sum(),
        aircraft,
        min_separation_nm,
        min_separation_flown_nm,
        separated: losses.is_empty(),
        losses,
    }
}

/// The smallest horizontal distance of a pair while vertically too close, planned and as
/// flown (less the buffers), and every loss of separation as flown, at the conflict's own
/// minima, over the pairs `check` selects.
fn separation_of(
    conflict: &Conflict,
    aircraft: &[AircraftAdvisory],
    check: &dyn Fn(usize, usize) -> bool,
    (mut min_sep, mut min_flown): MinNm,
) -> (MinNm, Vec<Loss>) {
    let minima = conflict.separation;
    let mut losses = Vec::new();
    for i in 0..aircraft.len() {
        for j in (i + 1)..aircraft.len() {
            if !check(i, j) || conflict.vertically_separated(i, j) {
                continue;
            }
            let (a, b) = (aircraft[i].trajectory_ref(), aircraft[j].trajectory_ref());
            let d = separation::min_distance_nm(a, b, minima.vertical_ft);
            if d.is_finite() {
                min_sep = Some(min_sep.map_or(d, |m: f64| m.min(d)));
            }
            let flown = separation::min_flown_distance_nm(a, b, minima.vertical_ft);
            if flown.is_finite() {
                min_flown = Some(min_flown.map_or(flown, |m: f64| m.min(flown)));
            }
            if flown < minima.horizontal_nm {
                losses.extend(separation::losses(a, b, minima).into_iter().map(|w| Loss {
                    pair: [i, j],
                    from_s: w.from_s,
                    to_s: w.to_s,
                    min_separation_nm: w.min_nm,
                }));
            }
        }
    }
    ((min_sep, min_flown), losses)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::crossing_spec;
    use crate::model::{Conflict, Execution, Limits, Wind};
    use crate::trajectory::{generate, Discretisation};

    #[test]
    fn phrasing() {
        let o = |kind| Order { t_s: 60.0, kind };
        let fl350 = Voice {
            callsign: "AFR123",
            route: &[],
            own_speed_kt: 450.0,
            speed_before_kt: 450.0,
            alt_ft: 35_000.0,
        };
        let turn = o(OrderKind::Turn {
            turn_deg: -20,
            heading_deg: 70.0,
        });
        assert_eq!(phrase(&fl350, &turn), "AFR123 TURN LEFT 20 DEGREES");
        let m76 = crate::model::isa::tas_of_mach_kt(0.76, 35_000.0);
        let slower = o(OrderKind::Speed {
            pct: -5,
            speed_kt: m76,
        });
        assert_eq!(phrase(&fl350, &slower), "AFR123 REDUCE SPEED TO MACH .76");
        let fl200 = Voice {
            alt_ft: 20_000.0,
            speed_before_kt: 400.0,
            ..fl350
        };
        let ias = crate::model::isa::tas_of_cas_kt(280.0, 20_000.0);
        let faster = o(OrderKind::Speed {
            pct: 5,
            speed_kt: ias,
        });
        assert_eq!(phrase(&fl200, &faster), "AFR123 REDUCE SPEED TO 280 KNOTS");
        let direct = |speed_kt| {
            o(OrderKind::Direct {
                to: 0,
                heading_deg: 90.0,
                speed_kt,
            })
        };
        assert_eq!(phrase(&fl350, &direct(450.0)), "AFR123 PROCEED DIRECT EXIT");
        let after_slowing = Voice {
            speed_before_kt: m76,
            ..fl350
        };
        assert_eq!(
            phrase(&after_slowing, &direct(450.0)),
            "AFR123 PROCEED DIRECT EXIT, RESUME NORMAL SPEED"
        );
        let m80 = crate::model::isa::tas_of_mach_kt(0.80, 35_000.0);
        assert_eq!(
            phrase(&fl350, &direct(m80)),
            "AFR123 PROCEED DIRECT EXIT, INCREASE SPEED TO MACH .80"
        );
        let both = o(OrderKind::TurnAndSpeed {
            turn_deg: 10,
            heading_deg: 100.0,
            pct: 2,
            speed_kt: m80,
        });
        assert_eq!(
            phrase(&fl350, &both),
            "AFR123 TURN RIGHT 10 DEGREES AND INCREASE SPEED TO MACH .80"
        );
        let climb = o(OrderKind::Climb {
            level_ft: 36_000.0,
            rate_fpm: 1_039.2,
        });
        assert_eq!(
            phrase(&fl350, &climb),
            "AFR123 CLIMB TO FL360, AT 1100 FEET PER MINUTE OR GREATER"
        );
        let descend = o(OrderKind::Descend {
            level_ft: 34_000.0,
            rate_fpm: 1_500.0,
        });
        assert_eq!(
            phrase(&fl350, &descend),
            "AFR123 DESCEND TO FL340, AT 1500 FEET PER MINUTE OR GREATER"
        );
    }

    /// The spoken rate is never below the planned one (the band's assumption) and at most
    /// 100 ft/min above it.
    #[test]
    fn spoken_rates_are_at_or_above_the_plan() {
        for k in 0..=4000 {
            let rate = 400.0 + f64::from(k) * 0.7;
            let spoken = spoken_rate_fpm(rate) as f64;
            assert!(spoken >= rate - 1e-6, "{rate} spoken {spoken}");
            assert!(spoken < rate + 100.0, "{rate} spoken {spoken}");
            assert_eq!(spoken % 100.0, 0.0);
        }
        assert_eq!(spoken_rate_fpm(1_100.0), 1_100);
        assert_eq!(spoken_rate_fpm(-898.0), 900);
    }

    /// Replaying the orders from the start reproduces the breakpoints.
    #[test]
    fn orders_replay_to_breakpoints() {
        let c = Conflict::new(&crossing_spec(), &Limits::default()).expect("valid");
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
        for idx in 0..set.len() {
            let adv = build(&c, &[&set, &set], &[idx, idx]);
            let a = &adv.aircraft[0];
            let (mut heading, mut pos, mut t) = (ac.heading_deg, ac.start, 0.0);
            let mut speed = ac.speed_kt;
            let mut target = ac.speed_kt;
            let orders: Vec<Order> = set.orders_of(idx).to_vec();
            let mut next = 0;
            // Fly at 0.01 s steps, applying orders at their times; compare at each breakpoint.
            let dt: f64 = 0.01;
            for bp in &a.trajectory {
                while t + 1e-9 < bp.t_s {
                    while next < orders.len() && orders[next].t_s <= t + 1e-9 {
                        match orders[next].kind {
                            OrderKind::Turn { heading_deg, .. } => heading = heading_deg,
                            OrderKind::Speed { speed_kt, .. } => target = speed_kt,
                            OrderKind::TurnAndSpeed {
                                heading_deg,
                                speed_kt,
                                ..
                            } => {
                                heading = heading_deg;
                                target = speed_kt;
                            }
                            OrderKind::Direct {
                                heading_deg,
                                speed_kt,
                                ..
                            } => {
                                heading = heading_deg;
                                target = speed_kt;
                            }
                            // Level: the crossing conflict has no vertical orders.
                            OrderKind::Climb { .. } | OrderKind::Descend { .. } => {}
                        }
                        next += 1;
                    }
                    let step = dt.min(bp.t_s - t);
                    let rate = if target > speed {
                        ac.perf.accel_kt_per_s
                    } else {
                        ac.perf.decel_kt_per_s
                    };
                    let v1 = if target > speed {
                        (speed + rate * step).min(target)
                    } else {
                        (speed - rate * step).max(target)
                    };
                    pos += geometry::direction_of_heading(heading).into_inner()
                        * (0.5 * (speed + v1) * step / 3600.0);
                    speed = v1;
                    t += step;
                }
                assert!(
                    (pos - bp.position).norm() < 0.01,
                    "traj {idx} at {}: {pos:?} vs {:?}",
                    bp.t_s,
                    bp.position
                );
                assert!(
                    (speed - bp.speed_kt).abs() < 0.05,
                    "traj {idx} speed at {}",
                    bp.t_s
                );
            }
            assert!((pos - ac.exit).norm() < 0.01);
        }
    }
}
