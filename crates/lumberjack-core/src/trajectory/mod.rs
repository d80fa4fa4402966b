//! Step 1 of the method (paper, Section 2, "Step 1 - trajectory generation"): the orders a
//! controller can give, the discretisation that enumerates them, and the trajectories they
//! produce, each legal and costed in fuel.
//!
//! A trajectory is a list of [`Leg`]s: straight lines flown at constant acceleration (turns
//! are points, speed changes run at the type's constant rate). The last leg starts at the
//! exit and goes on along the final heading, so that separation can still be checked while
//! the other aircraft of a pair has not left yet. This module may not know about search,
//! HTTP or files.

mod flight;
pub mod flown;
pub mod generate;

use crate::geometry::{Direction, PointNm, VectorNm};
use crate::kinematics;

pub use generate::{fly_planned, generate, Generated, TrajectorySet};

/// How finely the manoeuvre space is cut (paper, Section 2 and Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Discretisation {
    /// `p`: the resolution period is split into this many equal segments; an order may start
    /// at the start of each, and the final direct-to-exit at the end of the last one.
    pub segments: u8,
    /// `m`: at most this many manoeuvre orders (turn, speed, turn-and-speed, climb, descend).
    pub max_orders: u8,
    /// `g` in 1..=4: steps of 20/10/5/2 degrees and 20/10/5/2 %.
    pub granularity: u8,
}

/// A discretisation that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DiscretisationError {
    #[error("segments must be in 1..=12, got {0}")]
    Segments(u8),
    #[error("max_orders must be in 0..=4 and at most segments, got {0}")]
    MaxOrders(u8),
    #[error("granularity must be in 1..=4, got {0}")]
    Granularity(u8),
}

/// The largest turn and speed change one order may give.
pub const MAX_TURN_DEG: i16 = 40;
pub const MAX_SPEED_CHANGE_PCT: i16 = 40;

/// Turn-and-speed orders are offered only when the period has at most this many segments:
/// controllers avoid compound orders, and with few segments they are the only way to combine
/// both (paper, Section 2).
pub const COMBINED_MAX_SEGMENTS: u8 = 1;

pub use crate::model::RESOLUTION_FRACTION;

impl Discretisation {
    pub const fn new(segments: u8, max_orders: u8, granularity: u8) -> Self {
        Self {
            segments,
            max_orders,
            granularity,
        }
    }

    pub fn validate(&self) -> Result<(), DiscretisationError> {
        if !(1..=12).contains(&self.segments) {
            return Err(DiscretisationError::Segments(self.segments));
        }
        if self.max_orders > 4 || self.max_orders > self.segments {
            return Err(DiscretisationError::MaxOrders(self.max_orders));
        }
        if !(1..=4).contains(&self.granularity) {
            return Err(DiscretisationError::Granularity(self.granularity));
        }
        Ok(())
    }

    /// Step of turns in degrees and of speed changes in percent.
    pub fn step(&self) -> i16 {
        match self.granularity {
            1 => 20,
            2 => 10,
            3 => 5,
            _ => 2,
        }
    }

    /// The manoeuvre orders available at the start of a segment.
    pub fn manoeuvres(&self) -> Vec<Manoeuvre> {
        let step = self.step();
        let turns: Vec<i16> = (1..)
            .map(|k| k * step)
            .take_while(|d| *d <= MAX_TURN_DEG)
            .flat_map(|d| [-d, d])
            .collect();
        let speeds: Vec<i16> = (1..)
            .map(|k| k * step)
            .take_while(|d| *d <= MAX_SPEED_CHANGE_PCT)
            .flat_map(|d| [-d, d])
            .collect();
        let mut out: Vec<Manoeuvre> = turns
            .iter()
            .map(|&turn_deg| Manoeuvre::Turn { turn_deg })
            .collect();
        out.extend(speeds.iter().map(|&pct| Manoeuvre::Speed { pct }));
        if self.segments <= COMBINED_MAX_SEGMENTS {
            for &turn_deg in &turns {
                for &pct in &speeds {
                    out.push(Manoeuvre::TurnAndSpeed { turn_deg, pct });
                }
            }
        }
        out
    }

    /// The level changes available at the start of a segment to an aircraft that may be
    /// cleared to other levels: `granularity` levels of its rule up and down (at most
    /// [`crate::model::levels::MAX_LEVEL_STEPS`]: one level on the coarsest rung, then two),
    /// and the resumption of its requested level after a change.
    pub fn vertical_manoeuvres(&self) -> Vec<Manoeuvre> {
        let most = (self.granularity as i8).min(crate::model::levels::MAX_LEVEL_STEPS);
        let mut out: Vec<Manoeuvre> = (1..=most)
            .flat_map(|k| {
                [
                    Manoeuvre::Level { steps: k },
                    Manoeuvre::Level { steps: -k },
                ]
            })
            .collect();
        out.push(Manoeuvre::Resume);
        out
    }

    /// The paper's `n`: manoeuvres plus Do-Nothing (Table 1 gives 17 for granularity 2),
    /// horizontal only (the paper's).
    pub fn choices_per_segment(&self) -> usize {
        self.manoeuvres().len() + 1
    }
}

impl std::fmt::Display for Discretisation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "p={} m={} g={}",
            self.segments, self.max_orders, self.granularity
        )
    }
}

/// A manoeuvre order before it is placed in time. Turns are signed: positive is right.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Manoeuvre {
    Turn {
        turn_deg: i16,
    },
    Speed {
        pct: i16,
    },
    TurnAndSpeed {
        turn_deg: i16,
        pct: i16,
    },
    /// To the level `steps` levels of the aircraft's rule above (positive) or below its
    /// requested one.
    Level {
        steps: i8,
    },
    /// Back to the requested level, after a level change.
    Resume,
}

/// What an order tells the pilot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OrderKind {
    /// Turn by `turn_deg` (positive right) onto `heading_deg`.
    Turn { turn_deg: i16, heading_deg: f64 },
    /// Change speed by `pct` of the current speed, to `speed_kt`.
    Speed { pct: i16, speed_kt: f64 },
    TurnAndSpeed {
        turn_deg: i16,
        heading_deg: f64,
        pct: i16,
        speed_kt: f64,
    },
    /// Climb to `level_ft` at `rate_fpm` (the type's at the level it starts from).
    Climb { level_ft: f64, rate_fpm: f64 },
    /// Descend to `level_ft` at `rate_fpm` (positive).
    Descend { level_ft: f64, rate_fpm: f64 },
    /// Proceed direct to route point `to` (an index into the aircraft's `route`, whose last
    /// point is the exit) on `heading_deg`, at `speed_kt`; the navigation then flies the rest
    /// of the route. The final order of every trajectory.
    Direct {
        to: u8,
        heading_deg: f64,
        speed_kt: f64,
    },
}

/// An order at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Order {
    pub t_s: f64,
    pub kind: OrderKind,
}

impl Order {
    pub fn is_manoeuvre(&self) -> bool {
        !matches!(self.kind, OrderKind::Direct { .. })
    }

    /// True for a climb or a descent.
    pub fn is_vertical(&self) -> bool {
        matches!(
            self.kind,
            OrderKind::Climb { .. } | OrderKind::Descend { .. }
        )
    }
}

/// An order as a plan to carry over ([`crate::model::PlannedOrder`]: by its effect).
impl From<&Order> for crate::model::PlannedOrder {
    fn from(o: &Order) -> Self {
        use crate::model::PlannedKind;
        let kind = match o.kind {
            OrderKind::Turn { turn_deg, .. } => PlannedKind::Turn {
                turn_deg: f64::from(turn_deg),
            },
            OrderKind::Speed { speed_kt, .. } => PlannedKind::Speed { speed_kt },
            OrderKind::TurnAndSpeed {
                turn_deg, speed_kt, ..
            } => PlannedKind::TurnAndSpeed {
                turn_deg: f64::from(turn_deg),
                speed_kt,
            },
            OrderKind::Direct { to, speed_kt, .. } => PlannedKind::Direct { to, speed_kt },
            OrderKind::Climb { level_ft, .. } => PlannedKind::Climb { level_ft },
            OrderKind::Descend { level_ft, .. } => PlannedKind::Descend { level_ft },
        };
        Self { t_s: o.t_s, kind }
    }
}

/// A leg flown from `t0_s` until the next leg starts: a held heading, the true airspeed
/// changing at a constant rate, a constant wind added, and a constant vertical rate. Over the
/// ground it is a straight line when the speed is constant (a parabola's arc when it changes
/// in a crosswind); legs break wherever one of these changes (an order, the end of a speed
/// change, a route point, a level-off, a wind layer's base).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub t0_s: f64,
    /// Position at `t0_s`.
    pub start: PointNm,
    /// Heading, in the air mass.
    pub dir: Direction,
    /// True airspeed at `t0_s`.
    pub v0_kt: f64,
    /// Signed, kt per second.
    pub a_kt_per_s: f64,
    /// The air mass's motion, kt (east, north).
    pub wind_kt: VectorNm,
    /// Altitude at `t0_s`.
    pub alt_ft: f64,
    pub rate_fpm: f64,
    /// How far the aircraft as flown may be from this leg (arcs for point turns, late orders),
    /// NM: separation keeps both buffers on top of the minimum ([`flown`]).
    pub buffer_nm: f64,
    /// While a level change may still be under way as flown: every altitude the aircraft may
    /// be at on this leg, whatever the plan's ([`VerticalBand`]).
    pub band: VerticalBand,
}

/// The altitudes an aircraft may occupy during a level change as flown: from a
/// `climb`/`descend` order until its planned level-off plus the execution delay (and the
/// time to reach the rate and level off, `flight::LEVEL_CHANGE_RAMP_FPM_PER_S`), anywhere
/// between the level it leaves and the level it is cleared to: it may start late and climb
/// faster than planned; climbing at least at the planned rate, it is level by then. This is
/// how controllers separate a level change:
/// the aircraft holds every level it crosses until it reports level. Kept in `f32` (legs stay
/// small), rounded outwards; [`VerticalBand::NONE`] on legs flown as planned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalBand {
    lo_ft: f32,
    hi_ft: f32,
}

impl VerticalBand {
    /// No band: the leg's altitude is the plan's.
    pub const NONE: Self = Self {
        lo_ft: f32::INFINITY,
        hi_ft: f32::NEG_INFINITY,
    };

    /// Every altitude from `lo_ft` to `hi_ft` (in any order), rounded outwards.
    pub fn between(a_ft: f64, b_ft: f64) -> Self {
        let (lo, hi) = (a_ft.min(b_ft), a_ft.max(b_ft));
        let (mut lo_ft, mut hi_ft) = (lo as f32, hi as f32);
        if f64::from(lo_ft) > lo {
            lo_ft = lo_ft.next_down();
        }
        if f64::from(hi_ft) < hi {
            hi_ft = hi_ft.next_up();
        }
        Self { lo_ft, hi_ft }
    }

    /// The lowest and highest altitudes, ft; `None` for [`VerticalBand::NONE`].
    pub fn range_ft(&self) -> Option<(f64, f64)> {
        (self.lo_ft <= self.hi_ft).then(|| (f64::from(self.lo_ft), f64::from(self.hi_ft)))
    }
}

impl Leg {
    pub fn position_at(&self, t_s: f64) -> PointNm {
        let dt = t_s - self.t0_s;
        let s = kinematics::distance_nm(self.v0_kt, self.a_kt_per_s, dt);
        self.start + self.dir.into_inner() * s + self.wind_kt * (dt / 3600.0)
    }

    /// True airspeed.
    pub fn speed_at(&self, t_s: f64) -> f64 {
        self.v0_kt + self.a_kt_per_s * (t_s - self.t0_s)
    }

    pub fn ground_velocity_kt(&self, t_s: f64) -> VectorNm {
        self.dir.into_inner() * self.speed_at(t_s) + self.wind_kt
    }

    pub fn altitude_at(&self, t_s: f64) -> f64 {
        self.alt_ft + self.rate_fpm * (t_s - self.t0_s) / 60.0
    }
}

/// A borrowed view of one generated trajectory.
#[derive(Debug, Clone, Copy)]
pub struct TrajectoryRef<'a> {
    pub legs: &'a [Leg],
    pub orders: &'a [Order],
    pub t_exit_s: f64,
    pub fuel_kg: f64,
}

impl TrajectoryRef<'_> {
    /// Position at any time from 0 on (after the exit: straight on along the last leg).
    pub fn position_at(&self, t_s: f64) -> PointNm {
        self.leg_at(t_s).position_at(t_s)
    }

    pub fn leg_at(&self, t_s: f64) -> &Leg {
        let k = self.legs.partition_point(|l| l.t0_s <= t_s);
        &self.legs[k.saturating_sub(1)]
    }
}
