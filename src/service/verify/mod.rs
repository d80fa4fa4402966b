//! The independent re-check of every advisory before it leaves the process.
//!
//! It reads only what is about to be sent, the [`AdvisoryDto`]'s breakpoints, and the request
//! it answers ([`VerifySpec::new`]: the document, and of its validation only what
//! [`request`]'s doc lists), checks each aircraft against the request (its start state, its
//! exit by its due time, its envelope, the forbidden zones, the 90-degree turn limit, the
//! freeze horizon: [`request`]) and proves that every pair of aircraft keeps the minima from
//! `t = 0` until the later of the two exits: at every instant the pair is at least
//! `separation_nm` apart horizontally or at least `vertical_separation_ft` apart vertically.
//! It shares no code with `lumberjack_core::separation` on purpose: the solver finds minima
//! of a quartic exactly; this module bounds the distance by sampling, a different method, so
//! that one bug cannot hide in both. It may not call into the core's search, separation or
//! trajectory modules (of the core it names only `geometry` and `model`;
//! `tests/it/module_graph.rs` holds it to that).
//!
//! The motion it checks is the one the wire promises (`api/openapi.yaml`, "the motion
//! rule"): between two consecutive points the heading of the first is held, the true
//! airspeed changes linearly in time from the first's `speed_kt` to the second's, the wind of
//! the layer holding the segment's mid-point altitude is added, and the altitude is linear
//! between the two; after the last point straight on, same heading, speed and wind, level.
//! Each breakpoint must be reachable from the previous one under that rule, its heading must
//! point where the air carried it, and its `ground_speed_kt`/`track_deg` must be its heading
//! and speed plus the wind; the first point must be at the request's level (and rate), and
//! a locked aircraft (`manoeuvrable: false`) may be given no orders, and no order may come
//! before the request's freeze horizon (`earliest_order_s`). A `climb`/`descend` order
//! (issue 13) must be allowed by the request (`vertical_orders`), go to a level within its
//! `levels` band, and be flown: after the last one the trajectory ends level at its
//! `level_ft`. A level change is checked as controllers separate one, whatever the plan's
//! profile: from its order at `t` (altitude `z` there, cleared to `L` at `vertical_rate_fpm`
//! `r`) the aircraft may be at any altitude between `z` and `L` until
//! `t + |L - z| / r + r / 300 + execution_delay_s` (`r / 300` s: reaching the rate and
//! levelling off at 300 ft/min per second; the delay is the request's, and the advisory's
//! `assumptions` must say the same); a
//! second order while the first's band is held widens the band to cover both and lasts until
//! the later of the first's end and `t2 + width / r2 + r2 / 300 + delay`. The motion is checked in the plane of the request: for a lat/lon request the
//! wire's headings and tracks are true at their point, and are turned back into the plane's
//! at the point's `x_nm`/`y_nm` first.
//!
//! The method. The time line of a pair is cut at every breakpoint of either aircraft. On each
//! piece both altitudes are linear, so their difference is too, and the times at which the
//! pair is vertically closer than the minimum form one interval, computed exactly; outside
//! it there is nothing to check. Inside it both ground velocities are linear in time (the
//! heading and the wind are constant, the airspeed linear), so the relative speed is at most
//! its larger value at the interval's ends, `V`. The horizontal distance `d` is then
//! `V`-Lipschitz: after a sample at `s` with `d(s) >= sep`, no time before
//! `s + (d(s) - sep) / V` can be closer than `sep`. The check marches from sample to sample by
//! that step (large far apart, small near a close approach), so it never skips a violation,
//! whatever its size or duration. A step below [`MIN_STEP_S`] means the pair is within about
//! `V * MIN_STEP_S` (at most ~1e-4 NM) of the minimum: the advisory is refused as unproven
//! rather than accepted. The solver keeps a margin of 0.001 NM, ten times that, so a correct
//! advisory passes.
//!
//! A best-effort advisory (`separated: false`, for conflicts already under way) lists its
//! losses of separation: every pair not listed must keep the minima as above, every listed
//! loss must be real (the march finds the pair within both minima inside the listed
//! interval, or cannot prove it is not), and `separated` is false exactly when `losses` is
//! not empty.

mod request;

use lumberjack_core::geometry::{LocalProjection, PointNm};
use lumberjack_core::model::Conflict;

use crate::wire::{
    AdvisoryDto, AircraftAdvisoryDto, ConflictRequest, LossDto, RefusedCheck, TrajectoryPointDto,
    WindRequest,
};
use request::Against;
pub use request::{Place, Requested, RequestedSpeed, ZoneVolume, MAX_ORDER_TURN_DEG};

/// The smallest step of the march, seconds. At a closing speed of 1800 kt (0.5 NM/s) it
/// refuses pairs whose minimum is within 1e-4 NM of the limit.
pub const MIN_STEP_S: f64 = 2e-4;

/// Most samples for one advisory: bounds the time spent on adversarial input.
pub const MAX_SAMPLES: u64 = 20_000_000;

/// A breakpoint's position must be reachable from the previous one under the motion rule,
/// to this much (NM, plus a relative part): otherwise the points describe no single motion.
const CONSISTENCY_NM: f64 = 0.01;
const CONSISTENCY_REL: f64 = 1e-4;
/// The heading of a point must be that of the air's displacement to the next one (the
/// ground displacement less the wind's), to this much (degrees), when it is long enough to
/// have a direction.
const HEADING_TOLERANCE_DEG: f64 = 0.5;
/// A point's altitude must be the previous one's plus its rate, to this much (ft).
const ALTITUDE_TOLERANCE_FT: f64 = 1.0;
/// A point's `ground_speed_kt` and `track_deg` must be its heading and airspeed plus the
/// wind, to this much.
const GROUND_SPEED_TOLERANCE_KT: f64 = 0.5;
const TRACK_TOLERANCE_DEG: f64 = 0.5;
/// The first point's rate must be the request's, to this much (ft/min), when the request
/// gives one beyond [`LEVEL_RATE_FPM`].
const RATE_TOLERANCE_FPM: f64 = 1.0;
/// Rates below this are level flight (ADS-B noise), as `api/openapi.yaml` says.
const LEVEL_RATE_FPM: f64 = 300.0;
/// Distances are kept this far above the minimum by the proof, to absorb float rounding.
const ROUNDING_NM: f64 = 1e-9;
/// Two levels this close to the vertical minimum apart count as separated: the rounding of
/// an altitude computed along a climb (a level-off 1000 ft from the other aircraft).
const ROUNDING_FT: f64 = 1e-6;
/// A level change's band is taken to end this much before its computed end: the rounding of
/// the same sum in the plan (s).
const BAND_ROUNDING_S: f64 = 1e-6;
/// How fast the motion rule has an aircraft change its vertical rate, ft/min per second
/// (`api/openapi.yaml`; the core's own constant is not read, on purpose).
const RAMP_FPM_PER_S: f64 = 300.0;

/// Where each aircraft starts, as requested.
#[derive(Debug, Clone, PartialEq)]
pub struct StartState {
    pub callsign: String,
    pub altitude_ft: f64,
    pub vertical_rate_fpm: Option<f64>,
    /// False for locked traffic, which may be given no orders.
    pub manoeuvrable: bool,
    /// Its position, track and speed, its exit, due time and envelope.
    pub requested: Requested,
}

/// The request's wind: layers `(base_ft, east, north)` in NM/s, sorted by base. A layer
/// applies from its base up to the next base; below the lowest base the lowest applies.
/// Empty: still air.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WindLayers(Vec<(f64, f64, f64)>);

impl WindLayers {
    pub fn from_request(wind: Option<&WindRequest>) -> Self {
        // The air mass moves towards `from_deg + 180`.
        let layer = |base_ft: f64, from_deg: f64, speed_kt: f64| {
            let f = from_deg.to_radians();
            (
                base_ft,
                -f.sin() * speed_kt / 3600.0,
                -f.cos() * speed_kt / 3600.0,
            )
        };
        let mut layers: Vec<(f64, f64, f64)> = match wind {
            None => Vec::new(),
            Some(WindRequest::Uniform(w)) => vec![layer(f64::NEG_INFINITY, w.from_deg, w.speed_kt)],
            Some(WindRequest::Layers(list)) => list
                .iter()
                .map(|w| {
                    layer(
                        w.base_ft.unwrap_or(f64::NEG_INFINITY),
                        w.from_deg,
                        w.speed_kt,
                    )
                })
                .collect(),
        };
        layers.sort_by(|a, b| a.0.total_cmp(&b.0));
        Self(layers)
    }

    /// The air's motion at `alt_ft`, NM/s (east, north).
    fn at(&self, alt_ft: f64) -> (f64, f64) {
        let above = self.0.iter().take_while(|l| l.0 <= alt_ft).count();
        self.0
            .get(above.saturating_sub(1))
            .map_or((0.0, 0.0), |l| (l.1, l.2))
    }

    /// A layer base strictly between two altitudes, by more than the altitude tolerance.
    fn base_between(&self, a_ft: f64, b_ft: f64) -> Option<f64> {
        let (lo, hi) = (a_ft.min(b_ft), a_ft.max(b_ft));
        // The lowest layer also applies below its base: its base changes nothing.
        self.0
            .iter()
            .skip(1)
            .map(|l| l.0)
            .find(|&b| b > lo + ALTITUDE_TOLERANCE_FT && b < hi - ALTITUDE_TOLERANCE_FT)
    }
}

/// What the check needs from the request.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifySpec {
    pub separation_nm: f64,
    pub vertical_separation_ft: f64,
    /// Each aircraft, in request order.
    pub aircraft: Vec<StartState>,
    pub wind: WindLayers,
    /// The plane of a lat/lon request, whose headings on the wire are true.
    pub projection: Option<LocalProjection>,
    /// No order may be given before this, s from the state time (0: from T+0).
    pub earliest_order_s: f64,
    /// The band `climb`/`descend` orders may go to, ft; `None`: no vertical order allowed.
    pub levels_ft: Option<(f64, f64)>,
    /// How late each order may be flown, s, and the reaction time (`None`: the idealised
    /// world), as the request asks: the advisory's `assumptions` must say the same.
    pub execution_delay_s: f64,
    pub reaction_s: Option<f64>,
    pub zones: Vec<ZoneVolume>,
}

impl VerifySpec {
    /// A point with its heading and track in the plane; `None` when its `plane_heading_deg`
    /// is not its true heading's there (or is missing, or given for a plane request).
    fn in_plane(&self, p: &TrajectoryPointDto) -> Option<TrajectoryPointDto> {
        let Some(proj) = self.projection else {
            return p.plane_heading_deg.is_none().then(|| p.clone());
        };
        let at = PointNm::new(p.x_nm, p.y_nm);
        let heading_deg = proj.plane_from_true_deg(at, p.heading_deg);
        let stated = p.plane_heading_deg?;
        let off = (stated - heading_deg).rem_euclid(360.0);
        (off.min(360.0 - off) <= HEADING_TOLERANCE_DEG).then(|| TrajectoryPointDto {
            heading_deg,
            track_deg: proj.plane_from_true_deg(at, p.track_deg),
            ..p.clone()
        })
    }

    /// The spec of a validated request: `conflict` is its validation, from which only the
    /// plane of a lat/lon request, the freeze horizon (the reaction time at the picture's
    /// age), the default due times and the speed envelopes are read ([`request`]'s module
    /// doc); everything else is the document's, with the defaults `api/openapi.yaml` writes
    /// (5 NM, 1000 ft, still air, FL290 to FL410, 10 s of execution delay).
    pub fn new(req: &ConflictRequest, conflict: &Conflict) -> Self {
        Self {
            separation_nm: req.separation_nm.unwrap_or(5.0),
            vertical_separation_ft: req.vertical_separation_ft.unwrap_or(1000.0),
            aircraft: req
                .aircraft
                .iter()
                .enumerate()
                .map(|(i, a)| StartState {
                    callsign: a.callsign.clone(),
                    altitude_ft: a.altitude_ft,
                    vertical_rate_fpm: a.vertical_rate_fpm,
                    manoeuvrable: a.manoeuvrable,
                    requested: Requested::of(a, i, conflict),
                })
                .collect(),
            wind: WindLayers::from_request(req.wind.as_ref()),
            projection: conflict.projection,
            earliest_order_s: conflict.execution.earliest_order_s,
            levels_ft: req.vertical_orders_on().then(|| {
                let l = req.levels.unwrap_or_default();
                (l.min_ft.unwrap_or(29_000.0), l.max_ft.unwrap_or(41_000.0))
            }),
            execution_delay_s: req.execution_delay_s(),
            reaction_s: req.reaction_s(),
            zones: ZoneVolume::of_request(req, conflict),
        }
    }

    fn index_of(&self, callsign: &str) -> Option<usize> {
        self.aircraft.iter().position(|a| a.callsign == callsign)
    }
}

/// Why an advisory was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VerifyError {
    #[error("the advisory has {got} aircraft, the request {want}")]
    AircraftCount { got: usize, want: usize },
    #[error("aircraft {index} of the advisory is {got:?}, the request's is {want:?}")]
    Callsign {
        index: usize,
        got: String,
        want: String,
    },
    #[error("the trajectory of {callsign} is malformed: {reason}")]
    Malformed { callsign: String, reason: String },
    #[error("{a} and {b} are {dist_nm:.6} NM apart at t = {t_s:.3} s, below {sep_nm} NM")]
    TooClose {
        a: String,
        b: String,
        t_s: f64,
        dist_nm: f64,
        sep_nm: f64,
    },
    #[error(
        "{a} and {b} come within {dist_nm:.6} NM of the {sep_nm} NM minimum at t = {t_s:.3} s: \
         too close to the limit to prove"
    )]
    Unproven {
        a: String,
        b: String,
        t_s: f64,
        dist_nm: f64,
        sep_nm: f64,
    },
    #[error("{callsign} is given an order at {t_s} s, before the freeze horizon {earliest_s} s")]
    OrderTooEarly {
        callsign: String,
        t_s: f64,
        earliest_s: f64,
    },
    #[error("{callsign} is locked (manoeuvrable: false) but is given {orders} orders")]
    LockedOrdered { callsign: String, orders: usize },
    #[error("{callsign} is given a level order to {level_ft} ft: {reason}")]
    LevelOrder {
        callsign: String,
        level_ft: f64,
        reason: &'static str,
    },
    #[error("separated is {separated} but the advisory lists {losses} losses of separation")]
    Flag { separated: bool, losses: usize },
    #[error("loss {index} is malformed: {reason}")]
    MalformedLoss { index: usize, reason: String },
    #[error("loss {index}: {a} and {b} keep the minima from {from_s:.3} s to {to_s:.3} s")]
    LossNotReal {
        index: usize,
        a: String,
        b: String,
        from_s: f64,
        to_s: f64,
    },
    #[error("the check needed more than {MAX_SAMPLES} samples")]
    TooCostly,
    #[error("{callsign} does not start as requested: {reason}")]
    Start { callsign: String, reason: String },
    #[error("{callsign} does not fly to its exit as requested: {reason}")]
    Exit { callsign: String, reason: String },
    #[error(
        "{callsign} flies {speed_kt} kt at point {point}, outside its envelope \
         [{min_kt}, {max_kt}] kt"
    )]
    Envelope {
        callsign: String,
        point: usize,
        speed_kt: f64,
        min_kt: f64,
        max_kt: f64,
    },
    #[error("{callsign} enters the forbidden zone {zone:?} at about t = {t_s:.1} s")]
    Zone {
        callsign: String,
        zone: String,
        t_s: f64,
    },
    #[error("{callsign} is given an order at {t_s} s that turns it {turn_deg:.1} degrees")]
    TurnTooLarge {
        callsign: String,
        t_s: f64,
        turn_deg: f64,
    },
    #[error("the advisory's assumptions are not the request's: {0}")]
    Assumptions(String),
}

impl VerifyError {
    /// The promise the advisory broke, as the `warning` event names it.
    pub fn check(&self) -> RefusedCheck {
        match self {
            Self::AircraftCount { .. } | Self::Callsign { .. } => RefusedCheck::Aircraft,
            Self::Malformed { .. } => RefusedCheck::Malformed,
            Self::TooClose { .. } | Self::Unproven { .. } => RefusedCheck::Separation,
            Self::OrderTooEarly { .. } | Self::LockedOrdered { .. } => RefusedCheck::Orders,
            Self::LevelOrder { .. } => RefusedCheck::Level,
            Self::Flag { .. } | Self::MalformedLoss { .. } | Self::LossNotReal { .. } => {
                RefusedCheck::Losses
            }
            Self::TooCostly => RefusedCheck::Unchecked,
            Self::Start { .. } => RefusedCheck::Start,
            Self::Exit { .. } => RefusedCheck::Exit,
            Self::Envelope { .. } => RefusedCheck::Envelope,
            Self::Zone { .. } => RefusedCheck::Zone,
            Self::TurnTooLarge { .. } => RefusedCheck::Turn,
            Self::Assumptions(_) => RefusedCheck::Assumptions,
        }
    }
}

/// What a successful check saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verified {
    /// Pairs that are at some time vertically closer than the minimum.
    pub pairs: usize,
    /// The smallest horizontal distance sampled while vertically close, over the pairs that
    /// keep the minima (an upper bound of their true minimum, and at least the separation);
    /// `None` without such pairs.
    pub min_sampled_nm: Option<f64>,
    /// Losses of separation checked real.
    pub losses: usize,
    pub samples: u64,
}

/// The motion from one breakpoint to the next (or on, after the last one), in NM, NM/s,
/// ft and ft/s.
#[derive(Debug, Clone, Copy)]
struct Segment {
    t0: f64,
    /// Infinite after the last point.
    dur: f64,
    x0: f64,
    y0: f64,
    /// Unit vector of the heading (east, north).
    hx: f64,
    hy: f64,
    /// True airspeed at `t0`, and its rate of change.
    v0: f64,
    acc: f64,
    /// The wind plus the constant drift that makes the motion end exactly at the next point
    /// (the points are the truth; the rule agrees with them to [`CONSISTENCY_NM`]).
    wx: f64,
    wy: f64,
    z0: f64,
    climb: f64,
    /// The room the plan keeps around the aircraft on this segment (its point's `buffer_nm`,
    /// checked finite and non-negative): the pair must keep the minimum plus both.
    room_nm: f64,
}

/// Position and velocity at a time.
#[derive(Debug, Clone, Copy)]
struct Motion {
    x: f64,
    y: f64,
    vx: f64,
    vy: f64,
}

impl Segment {
    fn tau(&self, t: f64) -> f64 {
        // Times outside the segment only happen by rounding at its ends.
        (t - self.t0).clamp(0.0, self.dur)
    }

    fn motion(&self, t: f64) -> Motion {
        let tau = self.tau(t);
        let air = self.v0 * tau + 0.5 * self.acc * tau * tau;
        let v = self.v0 + self.acc * tau;
        Motion {
            x: self.x0 + self.hx * air + self.wx * tau,
            y: self.y0 + self.hy * air + self.wy * tau,
            vx: self.hx * v + self.wx,
            vy: self.hy * v + self.wy,
        }
    }

    fn alt(&self, t: f64) -> f64 {
        self.z0 + self.climb * self.tau(t)
    }
}

/// An aircraft's motion as the breakpoints describe it.
#[derive(Debug)]
struct Track {
    /// One per breakpoint: segment `k` starts at point `k`; the last goes on forever.
    segments: Vec<Segment>,
    /// The later of the last point and the stated exit time.
    end_s: f64,
    /// Its level changes' bands, in time order, not overlapping (module docs).
    bands: Vec<Band>,
}

/// From `from_s` to `until_s` the aircraft may be at any altitude in `[lo_ft, hi_ft]`.
#[derive(Debug, Clone, Copy)]
struct Band {
    from_s: f64,
    until_s: f64,
    lo_ft: f64,
    hi_ft: f64,
}

/// The checks of a trajectory's points, one aircraft at a time.
struct Reader<'a> {
    callsign: &'a str,
    wind: &'a WindLayers,
}

impl Reader<'_> {
    fn bad(&self, reason: String) -> VerifyError {
        VerifyError::Malformed {
            callsign: self.callsign.to_string(),
            reason,
        }
    }

    /// Every value finite, every speed plausible, times increasing.
    fn values(&self, traj: &[TrajectoryPointDto]) -> Result<(), VerifyError> {
        for (k, p) in traj.iter().enumerate() {
            let values = [
                p.t_s,
                p.x_nm,
                p.y_nm,
                p.speed_kt,
                p.heading_deg,
                p.alt_ft,
                p.vertical_rate_fpm,
                p.ground_speed_kt,
                p.track_deg,
                p.buffer_nm,
            ];
            if !values.iter().all(|v| v.is_finite()) {
                return Err(self.bad(format!("point {k} has a value that is not a finite number")));
            }
            if p.buffer_nm < 0.0 {
                return Err(self.bad(format!("point {k} keeps a negative room around it")));
            }
            if p.speed_kt <= 0.0 || p.speed_kt >= 3000.0 {
                return Err(self.bad(format!("point {k} has speed {} kt", p.speed_kt)));
            }
        }
        if let Some(first) = traj.first() {
            if first.t_s.abs() > 1e-6 {
                return Err(self.bad(format!("starts at t = {} s, not 0", first.t_s)));
            }
        }
        for (k, w) in traj.windows(2).enumerate() {
            if w[1].t_s - w[0].t_s <= 1e-9 {
                return Err(self.bad(format!("point {} is not after point {k}", k + 1)));
            }
        }
        Ok(())
    }

    /// The first point is the aircraft as requested: at its level, at its rate if it climbs
    /// or descends.
    fn start(&self, first: &TrajectoryPointDto, start: &StartState) -> Result<(), VerifyError> {
        if (first.alt_ft - start.altitude_ft).abs() > ALTITUDE_TOLERANCE_FT {
            return Err(self.bad(format!(
                "starts at {} ft, but the aircraft is at {} ft",
                first.alt_ft, start.altitude_ft
            )));
        }
        if let Some(rate) = start.vertical_rate_fpm {
            if rate.abs() >= LEVEL_RATE_FPM
                && (first.vertical_rate_fpm - rate).abs() > RATE_TOLERANCE_FPM
            {
                return Err(self.bad(format!(
                    "starts at {} ft/min, but the aircraft climbs at {rate} ft/min",
                    first.vertical_rate_fpm
                )));
            }
        }
        Ok(())
    }

    /// The segment from point `k` to point `k + 1` under the motion rule, checked against
    /// the second point.
    fn segment(
        &self,
        k: usize,
        a: &TrajectoryPointDto,
        b: &TrajectoryPointDto,
    ) -> Result<Segment, VerifyError> {
        let dur = b.t_s - a.t_s;
        let (hx, hy) = unit(a.heading_deg);
        let (v0, v1) = (a.speed_kt / 3600.0, b.speed_kt / 3600.0);
        if let Some(base) = self.wind.base_between(a.alt_ft, b.alt_ft) {
            return Err(self.bad(format!(
                "points {k} and {} lie in different wind layers (base {base} ft between them): \
                 a point belongs at the base",
                k + 1
            )));
        }
        let (wx, wy) = self.wind.at(0.5 * (a.alt_ft + b.alt_ft));
        let air = 0.5 * (v0 + v1) * dur;
        let (ex, ey) = (a.x_nm + hx * air + wx * dur, a.y_nm + hy * air + wy * dur);
        let (gx, gy) = (b.x_nm - a.x_nm, b.y_nm - a.y_nm);
        let miss = (b.x_nm - ex).hypot(b.y_nm - ey);
        let scale = gx.hypot(gy).max(air);
        if miss > CONSISTENCY_NM + CONSISTENCY_REL * scale {
            return Err(self.bad(format!(
                "point {} is {miss:.4} NM from where the heading, speeds and wind of point {k} \
                 take it",
                k + 1
            )));
        }
        let (ax, ay) = (gx - wx * dur, gy - wy * dur);
        let air_len = ax.hypot(ay);
        if air_len > 0.1 {
            let off_deg = off_deg(ax, ay, hx, hy);
            if off_deg > HEADING_TOLERANCE_DEG {
                return Err(self.bad(format!(
                    "point {k} heads {off_deg:.2} degrees off the air's way to point {}",
                    k + 1
                )));
            }
        }
        let climbed_ft = a.vertical_rate_fpm * dur / 60.0;
        if (b.alt_ft - a.alt_ft - climbed_ft).abs()
            > ALTITUDE_TOLERANCE_FT + 1e-6 * climbed_ft.abs()
        {
            return Err(self.bad(format!(
                "point {} is at {} ft, but point {k} climbs at {} ft/min from {} ft",
                k + 1,
                b.alt_ft,
                a.vertical_rate_fpm,
                a.alt_ft
            )));
        }
        Ok(Segment {
            t0: a.t_s,
            dur,
            x0: a.x_nm,
            y0: a.y_nm,
            hx,
            hy,
            v0,
            acc: (v1 - v0) / dur,
            wx: wx + (b.x_nm - ex) / dur,
            wy: wy + (b.y_nm - ey) / dur,
            z0: a.alt_ft,
            climb: (b.alt_ft - a.alt_ft) / dur,
            room_nm: a.buffer_nm,
        })
    }

    /// A point's ground speed and track are its heading and airspeed plus the wind of the
    /// segment it starts.
    fn ground(
        &self,
        k: usize,
        p: &TrajectoryPointDto,
        wind_alt_ft: f64,
    ) -> Result<(), VerifyError> {
        let (hx, hy) = unit(p.heading_deg);
        let (wx, wy) = self.wind.at(wind_alt_ft);
        let (gx, gy) = (hx * p.speed_kt + wx * 3600.0, hy * p.speed_kt + wy * 3600.0);
        let gs_kt = gx.hypot(gy);
        if (gs_kt - p.ground_speed_kt).abs() > GROUND_SPEED_TOLERANCE_KT {
            return Err(self.bad(format!(
                "point {k} says {} kt over the ground; its heading, speed and wind give {gs_kt:.2} kt",
                p.ground_speed_kt
            )));
        }
        if gs_kt > 1.0 {
            let (tx, ty) = unit(p.track_deg);
            let off = off_deg(gx, gy, tx, ty);
            if off > TRACK_TOLERANCE_DEG {
                return Err(self.bad(format!(
                    "point {k} says track {} degrees, {off:.2} degrees off its heading plus the wind",
                    p.track_deg
                )));
            }
        }
        Ok(())
    }

    fn track(
        &self,
        traj: &[TrajectoryPointDto],
        start: &StartState,
        exit_t_s: f64,
    ) -> Result<Track, VerifyError> {
        let first = traj.first().ok_or_else(|| self.bad("no points".into()))?;
        self.values(traj)?;
        self.start(first, start)?;
        if !exit_t_s.is_finite() {
            return Err(self.bad("the exit time is not a finite number".into()));
        }
        let mut segments = Vec::with_capacity(traj.len());
        for (k, w) in traj.windows(2).enumerate() {
            self.ground(k, &w[0], 0.5 * (w[0].alt_ft + w[1].alt_ft))?;
            segments.push(self.segment(k, &w[0], &w[1])?);
        }
        // After the last point: straight on, level, in the wind of its level.
        let k = traj.len() - 1;
        let last = &traj[k];
        self.ground(k, last, last.alt_ft)?;
        let (hx, hy) = unit(last.heading_deg);
        let (wx, wy) = self.wind.at(last.alt_ft);
        segments.push(Segment {
            t0: last.t_s,
            dur: f64::INFINITY,
            x0: last.x_nm,
            y0: last.y_nm,
            hx,
            hy,
            v0: last.speed_kt / 3600.0,
            acc: 0.0,
            wx,
            wy,
            z0: last.alt_ft,
            climb: 0.0,
            room_nm: last.buffer_nm,
        });
        Ok(Track {
            segments,
            end_s: last.t_s.max(exit_t_s),
            bands: Vec::new(),
        })
    }
}

/// The unit vector of a heading (0 = north, +y; 90 = east, +x).
fn unit(heading_deg: f64) -> (f64, f64) {
    let h = heading_deg.to_radians();
    (h.sin(), h.cos())
}

/// The angle between vector `(x, y)` and unit vector `(ux, uy)`, degrees.
fn off_deg(x: f64, y: f64, ux: f64, uy: f64) -> f64 {
    let len = x.hypot(y);
    let cos = (x * ux + y * uy) / len;
    let cross = (ux * y - uy * x) / len;
    cross.atan2(cos).to_degrees().abs()
}

impl Track {
    /// The band held at times just after `t`, when one is.
    fn band_after(&self, t: f64) -> Option<(f64, f64)> {
        self.bands
            .iter()
            .find(|b| b.from_s <= t && t < b.until_s)
            .map(|b| (b.lo_ft, b.hi_ft))
    }

    /// Sets the bands of the aircraft's `climb`/`descend` orders (module docs), flown after
    /// up to `delay_s`.
    fn set_bands(
        &mut self,
        a: &crate::wire::AircraftAdvisoryDto,
        delay_s: f64,
    ) -> Result<(), VerifyError> {
        use crate::wire::OrderKindName;
        let mut bands: Vec<Band> = Vec::new();
        for o in &a.orders {
            if !matches!(o.kind, OrderKindName::Climb | OrderKindName::Descend) {
                continue;
            }
            let (Some(level_ft), Some(rate_fpm)) = (o.level_ft, o.vertical_rate_fpm) else {
                return Err(VerifyError::Malformed {
                    callsign: a.callsign.clone(),
                    reason: "a climb or descend order lacks its level_ft or vertical_rate_fpm"
                        .into(),
                });
            };
            if !(rate_fpm.is_finite() && rate_fpm > 0.0 && level_ft.is_finite()) {
                return Err(VerifyError::Malformed {
                    callsign: a.callsign.clone(),
                    reason: format!("a level order at {rate_fpm} ft/min to {level_ft} ft"),
                });
            }
            let t = o.t_s;
            let z = self.segment_after(t).alt(t);
            let (mut lo_ft, mut hi_ft, mut until_s) = (z.min(level_ft), z.max(level_ft), t);
            if let Some(held) = bands.last_mut().filter(|b| b.until_s > t) {
                lo_ft = lo_ft.min(held.lo_ft);
                hi_ft = hi_ft.max(held.hi_ft);
                until_s = held.until_s;
                held.until_s = t;
            }
            let ramp_s = rate_fpm / RAMP_FPM_PER_S;
            let end_s = t + (hi_ft - lo_ft) / rate_fpm * 60.0 + ramp_s + delay_s - BAND_ROUNDING_S;
            bands.push(Band {
                from_s: t,
                until_s: until_s.max(end_s),
                lo_ft,
                hi_ft,
            });
        }
        self.bands = bands;
        Ok(())
    }

    /// The segment flown at times just after `t`.
    fn segment_after(&self, t: f64) -> &Segment {
        let k = self
            .segments
            .partition_point(|s| s.t0 <= t)
            .saturating_sub(1);
        &self.segments[k]
    }
}

/// The minima a pair must keep.
#[derive(Debug, Clone, Copy)]
struct Minima {
    horizontal_nm: f64,
    vertical_ft: f64,
}

/// The `climb`/`descend` orders of one aircraft: allowed, within the band, and the last one
/// flown to its level (the trajectory's last point, level by the motion rule, at it).
fn level_orders_flown(
    spec: &VerifySpec,
    a: &crate::wire::AircraftAdvisoryDto,
) -> Result<(), VerifyError> {
    use crate::wire::OrderKindName;
    let mut last_level = None;
    for o in &a.orders {
        if !matches!(o.kind, OrderKindName::Climb | OrderKindName::Descend) {
            continue;
        }
        let level_ft = o.level_ft.unwrap_or(f64::NAN);
        let refuse = |reason| VerifyError::LevelOrder {
            callsign: a.callsign.clone(),
            level_ft,
            reason,
        };
        let Some((lo, hi)) = spec.levels_ft else {
            return Err(refuse("the request allows no vertical order"));
        };
        if !(lo..=hi).contains(&level_ft) {
            return Err(refuse("outside the request's levels"));
        }
        last_level = Some(level_ft);
    }
    let (Some(level_ft), Some(end)) = (last_level, a.trajectory.last()) else {
        return Ok(());
    };
    if (end.alt_ft - level_ft).abs() > ALTITUDE_TOLERANCE_FT {
        return Err(VerifyError::LevelOrder {
            callsign: a.callsign.clone(),
            level_ft,
            reason: "the trajectory does not end at it",
        });
    }
    Ok(())
}

/// The advisory says it was planned for the request's execution delay, reaction time and
/// freeze horizon.
fn assumptions(spec: &VerifySpec, adv: &AdvisoryDto) -> Result<(), VerifyError> {
    let a = &adv.assumptions;
    let refuse = |what: &str, got: String, want: String| {
        Err(VerifyError::Assumptions(format!(
            "{what} is {got}, the request's {want}"
        )))
    };
    if a.execution_delay_s != spec.execution_delay_s {
        return refuse(
            "execution_delay_s",
            a.execution_delay_s.to_string(),
            spec.execution_delay_s.to_string(),
        );
    }
    if a.reaction_s != spec.reaction_s {
        return refuse(
            "reaction_s",
            format!("{:?}", a.reaction_s),
            format!("{:?}", spec.reaction_s),
        );
    }
    if a.earliest_order_s != spec.earliest_order_s {
        return refuse(
            "earliest_order_s",
            a.earliest_order_s.to_string(),
            spec.earliest_order_s.to_string(),
        );
    }
    Ok(())
}

/// Checks an advisory against the request it answers.
pub fn verify(spec: &VerifySpec, adv: &AdvisoryDto) -> Result<Verified, VerifyError> {
    assumptions(spec, adv)?;
    if adv.aircraft.len() != spec.aircraft.len() {
        return Err(VerifyError::AircraftCount {
            got: adv.aircraft.len(),
            want: spec.aircraft.len(),
        });
    }
    let tracks = adv
        .aircraft
        .iter()
        .zip(&spec.aircraft)
        .enumerate()
        .map(|(index, (a, start))| aircraft_track(spec, index, a, start))
        .collect::<Result<Vec<_>, _>>()?;
    separation(spec, adv, &tracks)
}

/// The track aircraft `index` of an advisory flies, once every check of its own is passed:
/// the request's aircraft and state, its orders (none for a locked one, none before the
/// freeze horizon, levels allowed), a trajectory that reads and follows the motion rule, its
/// exit, its envelope, its turns and the forbidden zones.
fn aircraft_track(
    spec: &VerifySpec,
    index: usize,
    a: &AircraftAdvisoryDto,
    start: &StartState,
) -> Result<Track, VerifyError> {
    if a.callsign != start.callsign {
        return Err(VerifyError::Callsign {
            index,
            got: a.callsign.clone(),
            want: start.callsign.clone(),
        });
    }
    if !start.manoeuvrable && !a.orders.is_empty() {
        return Err(VerifyError::LockedOrdered {
            callsign: a.callsign.clone(),
            orders: a.orders.len(),
        });
    }
    if let Some(o) = a
        .orders
        .iter()
        .find(|o| o.t_s.is_nan() || o.t_s < spec.earliest_order_s)
    {
        return Err(VerifyError::OrderTooEarly {
            callsign: a.callsign.clone(),
            t_s: o.t_s,
            earliest_s: spec.earliest_order_s,
        });
    }
    level_orders_flown(spec, a)?;
    let reader = Reader {
        callsign: &a.callsign,
        wind: &spec.wind,
    };
    let plane = a
        .trajectory
        .iter()
        .enumerate()
        .map(|(k, p)| {
            spec.in_plane(p).ok_or_else(|| VerifyError::Malformed {
                callsign: a.callsign.clone(),
                reason: format!("point {k}'s plane_heading_deg is not its heading_deg's"),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut track = reader.track(&plane, start, a.exit_t_s)?;
    track.set_bands(a, spec.execution_delay_s)?;
    let against = Against {
        callsign: &a.callsign,
        requested: &start.requested,
        manoeuvrable: start.manoeuvrable,
    };
    if let (Some(wire), Some(first)) = (a.trajectory.first(), plane.first()) {
        against.start(a, wire, first)?;
    }
    against.exit(a)?;
    against.envelope(&a.trajectory)?;
    against.turns(a)?;
    against.zones(&track, &spec.zones)?;
    Ok(track)
}

/// Every pair of `tracks` separated over the whole horizon, except the losses the advisory
/// declares (a best effort), each of which must be real.
fn separation(
    spec: &VerifySpec,
    adv: &AdvisoryDto,
    tracks: &[Track],
) -> Result<Verified, VerifyError> {
    let losses = loss_pairs(spec, adv)?;
    let minima = Minima {
        horizontal_nm: spec.separation_nm,
        vertical_ft: spec.vertical_separation_ft,
    };
    let mut out = Verified {
        pairs: 0,
        min_sampled_nm: None,
        losses: 0,
        samples: 0,
    };
    for i in 0..tracks.len() {
        for j in (i + 1)..tracks.len() {
            if losses.iter().any(|&(_, p)| p == [i, j]) {
                continue;
            }
            let (a, b) = (&tracks[i], &tracks[j]);
            let window = (0.0, a.end_s.max(b.end_s));
            let min = check_pair(a, b, minima, window, &mut out.samples)
                .map_err(|f| failure(spec, [i, j], f))?;
            if let Some(min) = min {
                out.pairs += 1;
                out.min_sampled_nm = Some(out.min_sampled_nm.map_or(min, |m| m.min(min)));
            }
        }
    }
    for &(index, [i, j]) in &losses {
        let loss = &adv.losses[index];
        let (a, b) = (&tracks[i], &tracks[j]);
        let window = (loss.from_s.max(0.0), loss.to_s.min(a.end_s.max(b.end_s)));
        match check_pair(a, b, minima, window, &mut out.samples) {
            Err(Failure::TooCostly) => return Err(VerifyError::TooCostly),
            // Within both minima, or too close to the limit to say otherwise: real.
            Err(Failure::Below { .. } | Failure::Unproven { .. }) => out.losses += 1,
            Ok(_) => {
                return Err(VerifyError::LossNotReal {
                    index,
                    a: spec.aircraft[i].callsign.clone(),
                    b: spec.aircraft[j].callsign.clone(),
                    from_s: loss.from_s,
                    to_s: loss.to_s,
                })
            }
        }
    }
    Ok(out)
}
/// The losses of an advisory as `(index in losses, [i, j])` with `i < j` aircraft indices,
/// checked well formed and consistent with `separated`.
fn loss_pairs(
    spec: &VerifySpec,
    adv: &AdvisoryDto,
) -> Result<Vec<(usize, [usize; 2])>, VerifyError> {
    if adv.separated != adv.losses.is_empty() {
        return Err(VerifyError::Flag {
            separated: adv.separated,
            losses: adv.losses.len(),
        });
    }
    adv.losses
        .iter()
        .enumerate()
        .map(|(index, loss)| loss_pair(spec, index, loss).map(|p| (index, p)))
        .collect()
}

fn loss_pair(spec: &VerifySpec, index: usize, loss: &LossDto) -> Result<[usize; 2], VerifyError> {
    let bad = |reason: String| VerifyError::MalformedLoss { index, reason };
    let [i, j] = [&loss.pair[0], &loss.pair[1]].map(|cs| spec.index_of(cs));
    let (Some(i), Some(j)) = (i, j) else {
        return Err(bad(format!(
            "{:?} is not a pair of the request's callsigns",
            loss.pair
        )));
    };
    if i == j {
        return Err(bad(format!("pairs {} with itself", loss.pair[0])));
    }
    let times_ok = loss.from_s.is_finite() && loss.to_s.is_finite() && loss.from_s <= loss.to_s;
    if !times_ok || loss.to_s < 0.0 {
        return Err(bad(format!(
            "runs from {} s to {} s",
            loss.from_s, loss.to_s
        )));
    }
    let d = loss.min_separation_nm;
    if !d.is_finite() || d < 0.0 || d >= spec.separation_nm {
        return Err(bad(format!(
            "has a smallest distance of {d} NM, not below the {} NM minimum",
            spec.separation_nm
        )));
    }
    Ok([i.min(j), i.max(j)])
}

fn failure(spec: &VerifySpec, [i, j]: [usize; 2], f: Failure) -> VerifyError {
    let (a, b) = (
        spec.aircraft[i].callsign.clone(),
        spec.aircraft[j].callsign.clone(),
    );
    let sep_nm = spec.separation_nm;
    match f {
        Failure::Below { t_s, dist_nm } => VerifyError::TooClose {
            a,
            b,
            t_s,
            dist_nm,
            sep_nm,
        },
        Failure::Unproven { t_s, dist_nm } => VerifyError::Unproven {
            a,
            b,
            t_s,
            dist_nm,
            sep_nm,
        },
        Failure::TooCostly => VerifyError::TooCostly,
    }
}

enum Failure {
    Below { t_s: f64, dist_nm: f64 },
    Unproven { t_s: f64, dist_nm: f64 },
    TooCostly,
}

/// One piece of a pair's time line: both aircraft on one segment each, and in the band of
/// a level change or not.
struct Piece<'a> {
    a: &'a Segment,
    b: &'a Segment,
    band_a: Option<(f64, f64)>,
    band_b: Option<(f64, f64)>,
}

/// The closed part of `[t0, t1]` where `f`, linear from `f0` at `t0` to `f1` at `t1`, is
/// below `limit`.
fn below(f0: f64, f1: f64, t0: f64, t1: f64, limit: f64) -> Option<(f64, f64)> {
    if f0 < limit && f1 < limit {
        return Some((t0, t1));
    }
    let slope = (f1 - f0) / (t1 - t0);
    if slope == 0.0 || !slope.is_finite() {
        // Constant (or a single instant): below throughout or never.
        return (f0 < limit).then_some((t0, t1));
    }
    let cross = t0 + (limit - f0) / slope;
    let (lo, hi) = if slope > 0.0 {
        (t0, cross.min(t1))
    } else {
        (cross.max(t0), t1)
    };
    (lo <= hi).then_some((lo, hi))
}

impl Piece<'_> {
    fn distance_nm(&self, t: f64) -> f64 {
        let (sa, sb) = (self.a.motion(t), self.b.motion(t));
        (sa.x - sb.x).hypot(sa.y - sb.y)
    }

    fn relative_speed(&self, t: f64) -> f64 {
        let (sa, sb) = (self.a.motion(t), self.b.motion(t));
        (sa.vx - sb.vx).hypot(sa.vy - sb.vy)
    }

    /// The lowest and highest altitudes of one aircraft at `t`: its segment's, or its band.
    fn extent(seg: &Segment, band: Option<(f64, f64)>, t: f64) -> (f64, f64) {
        band.unwrap_or_else(|| {
            let z = seg.alt(t);
            (z, z)
        })
    }

    /// The times of `[t0, t1]` at which the pair is vertically closer than `vertical_ft`
    /// (all of them for a zero minimum, which separates nobody), as a closed interval; `None`
    /// when there are none. Exact: with `[lo, hi]` each aircraft's altitudes (one, or its
    /// band), the pair is close while `lo_a - hi_b` and `lo_b - hi_a` are both below the
    /// minimum, and both are linear in time.
    fn vertically_close(&self, t0: f64, t1: f64, vertical_ft: f64) -> Option<(f64, f64)> {
        if vertical_ft <= 0.0 {
            return Some((t0, t1));
        }
        let limit = vertical_ft - ROUNDING_FT;
        let (lo_a0, hi_a0) = Self::extent(self.a, self.band_a, t0);
        let (lo_b0, hi_b0) = Self::extent(self.b, self.band_b, t0);
        let (lo_a1, hi_a1) = Self::extent(self.a, self.band_a, t1);
        let (lo_b1, hi_b1) = Self::extent(self.b, self.band_b, t1);
        let (u0, u1) = below(lo_a0 - hi_b0, lo_a1 - hi_b1, t0, t1, limit)?;
        let (v0, v1) = below(lo_b0 - hi_a0, lo_b1 - hi_a1, t0, t1, limit)?;
        let (lo, hi) = (u0.max(v0), u1.min(v1));
        (lo <= hi).then_some((lo, hi))
    }
}

/// Proves that the pair keeps the minima on `window`; returns the smallest horizontal
/// distance sampled while it is vertically close (`None` when it never is).
fn check_pair(
    a: &Track,
    b: &Track,
    minima: Minima,
    window: (f64, f64),
    samples: &mut u64,
) -> Result<Option<f64>, Failure> {
    let (from, to) = window;
    // Cut the time line at every breakpoint of either aircraft.
    let mut cuts: Vec<f64> = [from, to]
        .into_iter()
        .chain(a.segments.iter().map(|s| s.t0))
        .chain(b.segments.iter().map(|s| s.t0))
        .chain(
            [a, b]
                .iter()
                .flat_map(|t| t.bands.iter())
                .flat_map(|b| [b.from_s, b.until_s]),
        )
        .filter(|t| (from..=to).contains(t))
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    if cuts.len() == 1 {
        // A single instant still needs a sample.
        cuts.push(cuts[0]);
    }
    let mut min_seen: Option<f64> = None;
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mid = 0.5 * (t0 + t1);
        let piece = Piece {
            a: a.segment_after(mid),
            b: b.segment_after(mid),
            band_a: a.band_after(mid),
            band_b: b.band_after(mid),
        };
        let Some((lo, hi)) = piece.vertically_close(t0, t1, minima.vertical_ft) else {
            continue;
        };
        // As flown: the minimum holds beyond both aircraft's room.
        let room = piece.a.room_nm + piece.b.room_nm;
        let min = march(&piece, lo, hi, minima.horizontal_nm + room, samples)? - room;
        min_seen = Some(min_seen.map_or(min, |m| m.min(min)));
    }
    Ok(min_seen)
}

/// The Lipschitz march over `[t0, t1]` of one piece; returns the smallest distance sampled.
fn march(piece: &Piece, t0: f64, t1: f64, sep: f64, samples: &mut u64) -> Result<f64, Failure> {
    // Both velocities are linear on the piece, so their difference is too: its norm is
    // largest at an end. Inflated a little against rounding.
    let v_max = piece.relative_speed(t0).max(piece.relative_speed(t1)) * (1.0 + 1e-9) + 1e-12;
    let mut min_seen = f64::INFINITY;
    let mut t = t0;
    loop {
        *samples += 1;
        if *samples > MAX_SAMPLES {
            return Err(Failure::TooCostly);
        }
        let d = piece.distance_nm(t);
        min_seen = min_seen.min(d);
        if d < sep {
            return Err(Failure::Below { t_s: t, dist_nm: d });
        }
        if t >= t1 {
            return Ok(min_seen);
        }
        let step = (d - sep - ROUNDING_NM) / v_max;
        if step >= t1 - t {
            // The end of the piece is reached unseen; sample it too.
            t = t1;
            continue;
        }
        // NaN when both the margin and the relative speed are zero.
        if step.is_nan() || step < MIN_STEP_S {
            // Refused either way; look a little ahead to say whether it is a plain
            // violation (the march only creeps towards the crossing point).
            return Err(probe_ahead(piece, t, t1, sep, samples)
                .unwrap_or(Failure::Unproven { t_s: t, dist_nm: d }));
        }
        t += step;
    }
}

/// The first sample below `sep` in the next second of the piece, at [`MIN_STEP_S`] steps.
fn probe_ahead(piece: &Piece, from: f64, to: f64, sep: f64, samples: &mut u64) -> Option<Failure> {
    let end = to.min(from + 1.0);
    let mut k = 1.0;
    loop {
        let t = (from + k * MIN_STEP_S).min(end);
        *samples += 1;
        let d = piece.distance_nm(t);
        if d < sep {
            return Some(Failure::Below { t_s: t, dist_nm: d });
        }
        if t >= end {
            return None;
        }
        k += 1.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{
        AdvisoryContext, AircraftAdvisoryDto, AssumptionsDto, DiscretisationDto, ModelSourceName,
        PerformanceModelDto, WindLayerRequest, WireTime,
    };
    use proptest::prelude::*;

    /// A leg of a hand-built trajectory: heading, start speed, acceleration, duration, rate.
    #[derive(Debug, Clone, Copy)]
    struct Leg {
        heading_deg: f64,
        v0_kt: f64,
        accel_kt_per_s: f64,
        dur_s: f64,
        rate_fpm: f64,
    }

    /// Wind layers as `(base_ft, from_deg, speed_kt)`.
    type Layers = Vec<(f64, f64, f64)>;

    /// The oracle's own wind: the layer with the highest base at or below `alt_ft`, else the
    /// lowest; kt (east, north).
    fn oracle_wind(layers: &Layers, alt_ft: f64) -> (f64, f64) {
        let below = layers
            .iter()
            .filter(|l| l.0 <= alt_ft)
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let lowest = layers.iter().min_by(|a, b| a.0.total_cmp(&b.0));
        below.or(lowest).map_or((0.0, 0.0), |&(_, from, kt)| {
            let f = from.to_radians();
            (-f.sin() * kt, -f.cos() * kt)
        })
    }

    /// Splits the legs where their climb crosses a layer base (the rule puts a point there).
    fn split_at_bases(legs: &[Leg], z0: f64, layers: &Layers) -> Vec<Leg> {
        let mut out = Vec::new();
        let mut z = z0;
        for l in legs {
            let mut rest = *l;
            loop {
                let z_end = z + rest.rate_fpm * rest.dur_s / 60.0;
                let crossed = layers
                    .iter()
                    .map(|b| b.0)
                    .filter(|&b| (b - z) * (b - z_end) < 0.0)
                    .map(|b| (b - z) / rest.rate_fpm * 60.0)
                    .filter(|&t| t > 1e-3 && t < rest.dur_s - 1e-3)
                    .fold(f64::INFINITY, f64::min);
                if !crossed.is_finite() {
                    out.push(rest);
                    z = z_end;
                    break;
                }
                out.push(Leg {
                    dur_s: crossed,
                    ..rest
                });
                z += rest.rate_fpm * crossed / 60.0;
                rest = Leg {
                    v0_kt: rest.v0_kt + rest.accel_kt_per_s * crossed,
                    dur_s: rest.dur_s - crossed,
                    ..rest
                };
            }
        }
        out
    }

    /// Flies the legs from `start` by direct kinematics (the oracle's own code): position and
    /// altitude at `t_s`; after the last leg, straight on, level, at its final speed.
    fn fly(start: (f64, f64, f64), legs: &[Leg], layers: &Layers, t_s: f64) -> (f64, f64, f64) {
        let (mut x, mut y, mut z, mut t0) = (start.0, start.1, start.2, 0.0);
        for (k, l) in legs.iter().enumerate() {
            let h = l.heading_deg.to_radians();
            let tau = (t_s - t0).min(l.dur_s).max(0.0);
            let w = oracle_wind(layers, z + l.rate_fpm * l.dur_s / 120.0);
            let air_nm = (l.v0_kt * tau + 0.5 * l.accel_kt_per_s * tau * tau) / 3600.0;
            x += h.sin() * air_nm + w.0 * tau / 3600.0;
            y += h.cos() * air_nm + w.1 * tau / 3600.0;
            z += l.rate_fpm * tau / 60.0;
            if t_s - t0 <= l.dur_s {
                return (x, y, z);
            }
            t0 += l.dur_s;
            if k + 1 == legs.len() {
                let w = oracle_wind(layers, z);
                let v1 = l.v0_kt + l.accel_kt_per_s * l.dur_s;
                let after = t_s - t0;
                x += (h.sin() * v1 + w.0) * after / 3600.0;
                y += (h.cos() * v1 + w.1) * after / 3600.0;
            }
        }
        (x, y, z)
    }

    fn point(
        t_s: f64,
        (x, y, z): (f64, f64, f64),
        l: &Leg,
        speed_kt: f64,
        rate_fpm: f64,
        wind: (f64, f64),
    ) -> TrajectoryPointDto {
        let h = l.heading_deg.to_radians();
        let (gx, gy) = (h.sin() * speed_kt + wind.0, h.cos() * speed_kt + wind.1);
        TrajectoryPointDto {
            t_s,
            x_nm: x,
            y_nm: y,
            speed_kt,
            heading_deg: l.heading_deg,
            alt_ft: z,
            vertical_rate_fpm: rate_fpm,
            ground_speed_kt: gx.hypot(gy),
            track_deg: gx.atan2(gy).to_degrees().rem_euclid(360.0),
            buffer_nm: 0.0,
            vertical_band: None,
            plane_heading_deg: None,
            lat_deg: None,
            lon_deg: None,
        }
    }

    /// Breakpoints of the legs: one per leg start and one at the end of the last leg (the
    /// exit), which keeps the last heading, reaches the last speed and is level.
    fn breakpoints(
        start: (f64, f64, f64),
        legs: &[Leg],
        layers: &Layers,
    ) -> Vec<TrajectoryPointDto> {
        let mut out = Vec::new();
        let mut t = 0.0;
        for l in legs {
            let p = fly(start, legs, layers, t);
            let w = oracle_wind(layers, p.2 + l.rate_fpm * l.dur_s / 120.0);
            out.push(point(t, p, l, l.v0_kt, l.rate_fpm, w));
            t += l.dur_s;
        }
        if let Some(l) = legs.last() {
            let p = fly(start, legs, layers, t);
            let v1 = l.v0_kt + l.accel_kt_per_s * l.dur_s;
            out.push(point(t, p, l, v1, 0.0, oracle_wind(layers, p.2)));
        }
        out
    }

    fn advisory(tracks: &[(&str, Vec<TrajectoryPointDto>)]) -> AdvisoryDto {
        let state_time = WireTime::parse("2026-12-15T12:00:00Z").expect("a time");
        AdvisoryDto {
            seq: 1,
            elapsed_ms: 0,
            emitted_at: state_time,
            assumptions: AssumptionsDto {
                reaction_s: None,
                execution_delay_s: 0.0,
                bank_deg: None,
                earliest_order_s: 0.0,
                state_time,
            },
            solver: crate::wire::ProducerName::Exact,
            discretisation: DiscretisationDto {
                segments: 1,
                max_orders: 0,
                granularity: 1,
            },
            proven_optimal: false,
            cost_g: 0,
            total_fuel_kg: 0.0,
            extra_fuel_kg: 0.0,
            min_separation_nm: None,
            min_separation_flown_nm: None,
            separated: true,
            losses: Vec::new(),
            aircraft: tracks
                .iter()
                .map(|(c, traj)| AircraftAdvisoryDto {
                    callsign: (*c).to_string(),
                    performance_model: PerformanceModelDto {
                        source: ModelSourceName::Type,
                        model: "A320".into(),
                        fuel_model: crate::wire::FuelModelName::Tables,
                        fuel_source: "openap".into(),
                        mass_kg: Some(60_300.0),
                        mass_source: Some(crate::wire::MassSourceName::Reference),
                    },
                    fuel_kg: 0.0,
                    extra_fuel_kg: 0.0,
                    exit_t_s: traj.last().map_or(0.0, |p| p.t_s),
                    orders: Vec::new(),
                    trajectory: traj.clone(),
                })
                .collect(),
            sector: None,
            alternatives: Vec::new(),
        }
    }

    /// What the hand-built tests leave to the advisory: each aircraft starts where, how and
    /// as fast as its first point, exits at its last point whenever, at any speed (the
    /// request-side checks have tests of their own).
    fn unknown() -> Requested {
        let nowhere = Place {
            plane: PointNm::new(f64::NAN, f64::NAN),
            geo: None,
        };
        Requested {
            position: nowhere,
            track_deg: None,
            ahead: nowhere.plane,
            speed: RequestedSpeed::True(f64::NAN),
            exit: nowhere,
            due_s: f64::INFINITY,
            envelope_kt: (0.0, f64::INFINITY),
        }
    }

    /// `spec` with every aircraft's request as its trajectory in `adv` flies it.
    fn as_flown(spec: &VerifySpec, adv: &AdvisoryDto) -> VerifySpec {
        let mut out = spec.clone();
        for (s, a) in out.aircraft.iter_mut().zip(&adv.aircraft) {
            let (Some(first), Some(last)) = (a.trajectory.first(), a.trajectory.last()) else {
                continue;
            };
            let at = |p: &TrajectoryPointDto| Place {
                plane: PointNm::new(p.x_nm, p.y_nm),
                geo: None,
            };
            s.requested = Requested {
                position: at(first),
                track_deg: Some(first.track_deg),
                speed: RequestedSpeed::True(first.speed_kt),
                exit: at(last),
                ahead: at(last).plane,
                ..s.requested.clone()
            };
        }
        out
    }

    /// [`verify`] of a hand-built advisory against a request it meets (see [`as_flown`]).
    fn check(spec: &VerifySpec, adv: &AdvisoryDto) -> Result<Verified, VerifyError> {
        verify(&as_flown(spec, adv), adv)
    }

    fn spec_in(sep: f64, alts: &[f64], layers: &Layers) -> VerifySpec {
        let wind = (!layers.is_empty()).then(|| {
            WindRequest::Layers(
                layers
                    .iter()
                    .map(|&(base, from, kt)| WindLayerRequest {
                        base_ft: Some(base),
                        from_deg: from,
                        speed_kt: kt,
                    })
                    .collect(),
            )
        });
        VerifySpec {
            separation_nm: sep,
            vertical_separation_ft: 1000.0,
            aircraft: alts
                .iter()
                .enumerate()
                .map(|(i, &a)| StartState {
                    callsign: format!("AC{i}"),
                    altitude_ft: a,
                    vertical_rate_fpm: None,
                    manoeuvrable: true,
                    requested: unknown(),
                })
                .collect(),
            wind: WindLayers::from_request(wind.as_ref()),
            projection: None,
            earliest_order_s: 0.0,
            levels_ft: None,
            execution_delay_s: 0.0,
            reaction_s: None,
            zones: Vec::new(),
        }
    }

    fn spec(sep: f64, alts: &[f64]) -> VerifySpec {
        spec_in(sep, alts, &Vec::new())
    }

    fn leg(heading_deg: f64, v0_kt: f64, dur_s: f64, rate_fpm: f64) -> Leg {
        Leg {
            heading_deg,
            v0_kt,
            accel_kt_per_s: 0.0,
            dur_s,
            rate_fpm,
        }
    }

    fn straight(heading_deg: f64, speed_kt: f64, dur_s: f64) -> Vec<Leg> {
        vec![leg(heading_deg, speed_kt, dur_s, 0.0)]
    }

    /// Level breakpoints at FL350 in still air.
    fn level(start: (f64, f64), legs: &[Leg]) -> Vec<TrajectoryPointDto> {
        breakpoints((start.0, start.1, 35_000.0), legs, &Vec::new())
    }

    /// Closest approach of two constant-velocity motions on [0, horizon], in closed form.
    fn linear_min(
        p: (f64, f64),
        wa: (f64, f64),
        q: (f64, f64),
        wb: (f64, f64),
        horizon: f64,
    ) -> f64 {
        let (rx, ry) = (p.0 - q.0, p.1 - q.1);
        let (wx, wy) = (wa.0 - wb.0, wa.1 - wb.1);
        let ww = wx * wx + wy * wy;
        let t = if ww > 0.0 {
            (-(rx * wx + ry * wy) / ww).clamp(0.0, horizon)
        } else {
            0.0
        };
        (rx + wx * t).hypot(ry + wy * t)
    }

    /// Ground velocity, NM/s.
    fn velocity(heading_deg: f64, speed_kt: f64, wind_kt: (f64, f64)) -> (f64, f64) {
        let h = heading_deg.to_radians();
        (
            (h.sin() * speed_kt + wind_kt.0) / 3600.0,
            (h.cos() * speed_kt + wind_kt.1) / 3600.0,
        )
    }

    #[test]
    fn crossing_at_the_same_point_is_refused() {
        // Both reach (0, 0) at t = 320 s.
        let a = level((-40.0, 0.0), &straight(90.0, 450.0, 640.0));
        let b = level((0.0, -40.0), &straight(0.0, 450.0, 640.0));
        let e = check(
            &spec(5.0, &[35000.0, 35000.0]),
            &advisory(&[("AC0", a.clone()), ("AC1", b.clone())]),
        )
        .expect_err("violation");
        match e {
            VerifyError::TooClose { t_s, dist_nm, .. } => {
                assert!(dist_nm < 5.0);
                assert!((250.0..400.0).contains(&t_s), "{t_s}");
            }
            other => panic!("{other}"),
        }
        // 1000 ft apart: vertically separated, nothing to check.
        let b_high = breakpoints(
            (0.0, -40.0, 36_000.0),
            &straight(0.0, 450.0, 640.0),
            &vec![],
        );
        let ok = check(
            &spec(5.0, &[35000.0, 36000.0]),
            &advisory(&[("AC0", a), ("AC1", b_high)]),
        )
        .expect("separated");
        assert_eq!(ok.pairs, 0);
    }

    #[test]
    fn a_short_dip_between_samples_is_caught() {
        // Head-on at 1000 kt closure, passing 4.99 NM abeam: below 5 NM for well under 1 s.
        let a = level((-50.0, 0.0), &straight(90.0, 500.0, 720.0));
        let b = level((50.0, 4.99), &straight(270.0, 500.0, 720.0));
        let e = check(
            &spec(5.0, &[35000.0, 35000.0]),
            &advisory(&[("AC0", a), ("AC1", b)]),
        );
        assert!(matches!(e, Err(VerifyError::TooClose { .. })), "{e:?}");
    }

    #[test]
    fn an_aircraft_that_has_left_still_counts() {
        // AC0 exits at t = 100 s and goes on straight; AC1 crosses its extension at t = 300 s.
        let a = level((0.0, 0.0), &straight(90.0, 360.0, 100.0));
        let b = level((30.0, -30.0), &straight(0.0, 360.0, 600.0));
        let e = check(
            &spec(5.0, &[35000.0, 35000.0]),
            &advisory(&[("AC0", a), ("AC1", b)]),
        );
        assert!(matches!(e, Err(VerifyError::TooClose { .. })), "{e:?}");
    }

    /// The crossing of `crossing_at_the_same_point_is_refused`, with AC1 starting 3000 ft
    /// below and climbing at `rate_fpm` through AC0's level: refused when it is within 1000 ft
    /// of it as they cross, accepted when it is through in time.
    #[test]
    fn a_climb_through_the_level_counts_only_while_vertically_close() {
        let a = level((-40.0, 0.0), &straight(90.0, 450.0, 640.0));
        let climb = |rate_fpm: f64| {
            // From 32,000 ft up to 38,000 ft, then level.
            let up_s = 6000.0 / rate_fpm * 60.0;
            let legs = [
                leg(0.0, 450.0, up_s, rate_fpm),
                leg(0.0, 450.0, 640.0 - up_s, 0.0),
            ];
            breakpoints((0.0, -40.0, 32_000.0), &legs, &vec![])
        };
        let s = spec(5.0, &[35_000.0, 32_000.0]);
        // At 600 ft/min AC1 is at 35,200 ft at t = 320 s: a loss.
        let slow = check(&s, &advisory(&[("AC0", a.clone()), ("AC1", climb(600.0))]));
        assert!(
            matches!(slow, Err(VerifyError::TooClose { .. })),
            "{slow:?}"
        );
        // At 4000 ft/min it passes FL360 at t = 60 s, long before the crossing.
        let fast = check(&s, &advisory(&[("AC0", a), ("AC1", climb(4000.0))])).expect("through");
        assert_eq!(fast.pairs, 1);
        assert!(fast.min_sampled_nm.is_some_and(|d| d > 5.0));
    }

    #[test]
    fn the_wind_moves_both_and_the_check_follows() {
        // A 100 kt wind from the west carries both eastward; the points say so.
        let layers = vec![(0.0, 270.0, 100.0)];
        let a = breakpoints(
            (-40.0, 0.0, 35_000.0),
            &straight(90.0, 450.0, 600.0),
            &layers,
        );
        let b = breakpoints(
            (10.0, -40.0, 35_000.0),
            &straight(0.0, 450.0, 600.0),
            &layers,
        );
        let s = spec_in(5.0, &[35_000.0, 35_000.0], &layers);
        // Both drift alike, so they pass 7.1 NM apart as in still air.
        let ok = check(&s, &advisory(&[("AC0", a.clone()), ("AC1", b.clone())]));
        assert!(ok.is_ok(), "{ok:?}");
        // The same points read in still air do not follow the rule.
        let still = check(
            &spec(5.0, &[35_000.0, 35_000.0]),
            &advisory(&[("AC0", a), ("AC1", b)]),
        );
        assert!(
            matches!(still, Err(VerifyError::Malformed { .. })),
            "{still:?}"
        );
    }

    #[test]
    fn malformed_trajectories_are_refused() {
        let layers = vec![(0.0, 200.0, 60.0), (36_000.0, 300.0, 90.0)];
        let legs = [
            leg(90.0, 400.0, 100.0, 1200.0),
            leg(90.0, 400.0, 100.0, 0.0),
        ];
        let legs = split_at_bases(&legs, 35_000.0, &layers);
        let mut a = breakpoints((0.0, 0.0, 35_000.0), &legs, &layers);
        let b = breakpoints(
            (0.0, 50.0, 35_000.0),
            &straight(90.0, 400.0, 100.0),
            &layers,
        );
        let s = spec_in(5.0, &[35000.0, 35000.0], &layers);
        let refused = |a: &[TrajectoryPointDto], what: &str| {
            let r = check(&s, &advisory(&[("AC0", a.to_vec()), ("AC1", b.clone())]));
            assert!(
                matches!(r, Err(VerifyError::Malformed { .. })),
                "{what}: {r:?}"
            );
        };
        // The climb crosses the base at 36,000 ft at t = 50 s: the oracle put a point there.
        assert_eq!(a.len(), 4);
        assert!(check(&s, &advisory(&[("AC0", a.clone()), ("AC1", b.clone())])).is_ok());
        let mut no_base = a.clone();
        no_base.remove(1);
        refused(&no_base, "a segment across a layer base");
        a[1].x_nm += 1.0;
        refused(&a, "not where the speed and wind take it");
        a[1].x_nm -= 1.0;
        a[0].heading_deg = 80.0;
        refused(&a, "not the heading of the air's way");
        a[0].heading_deg = 90.0;
        a[2].alt_ft += 50.0;
        refused(&a, "not the altitude the rate gives");
        a[2].alt_ft -= 50.0;
        a[0].ground_speed_kt += 20.0;
        refused(&a, "a ground speed that is not the wind triangle's");
        a[0].ground_speed_kt -= 20.0;
        a[3].track_deg += 5.0;
        refused(&a, "a track that is not the wind triangle's");
        a[3].track_deg -= 5.0;
        a[1].t_s = 0.0;
        refused(&a, "time not increasing");
        a[1].t_s = 50.0;
        a[0].speed_kt = f64::NAN;
        refused(&a, "not a number");
        a[0].speed_kt = 400.0;
        let mut low = a.clone();
        for p in &mut low {
            p.alt_ft -= 2000.0;
        }
        refused(&low, "not at the request's level");
        assert!(check(&s, &advisory(&[("AC0", a.clone()), ("AC1", b.clone())])).is_ok());
        let mut climbing = s.clone();
        climbing.aircraft[0].vertical_rate_fpm = Some(2500.0);
        let r = check(
            &climbing,
            &advisory(&[("AC0", a.clone()), ("AC1", b.clone())]),
        );
        assert!(
            matches!(r, Err(VerifyError::Malformed { .. })),
            "not at the request's rate: {r:?}"
        );
        let mut locked = s.clone();
        locked.aircraft[1].manoeuvrable = false;
        let mut ordered = advisory(&[("AC0", a), ("AC1", b.clone())]);
        assert!(check(&locked, &ordered).is_ok());
        ordered.aircraft[1].orders.push(crate::wire::OrderDto {
            t_s: 10.0,
            at: ordered.assumptions.state_time.plus_s(10.0),
            kind: crate::wire::OrderKindName::Direct,
            turn_direction: None,
            turn_deg: None,
            heading_deg: Some(90.0),
            speed_kt: Some(400.0),
            speed_change_pct: None,
            waypoint: Some("EXIT".into()),
            level_ft: None,
            vertical_rate_fpm: None,
            text: "AC1 PROCEED DIRECT EXIT".into(),
        });
        assert!(matches!(
            check(&locked, &ordered),
            Err(VerifyError::LockedOrdered { .. })
        ));
        // An order before the request's freeze horizon is refused; at or after it, fine.
        let at_horizon = |earliest_order_s: f64| {
            let mut adv = ordered.clone();
            adv.assumptions.earliest_order_s = earliest_order_s;
            let spec = VerifySpec {
                earliest_order_s,
                ..s.clone()
            };
            check(&spec, &adv)
        };
        assert!(at_horizon(10.0).is_ok());
        assert!(matches!(
            at_horizon(31.0),
            Err(VerifyError::OrderTooEarly { .. })
        ));
        assert!(matches!(
            check(&s, &advisory(&[("AC0", b.clone())])),
            Err(VerifyError::AircraftCount { .. })
        ));
        assert!(matches!(
            check(&s, &advisory(&[("AC1", b.clone()), ("AC0", b)])),
            Err(VerifyError::Callsign { .. })
        ));
    }

    /// AC0's order at T+0 to climb to `level_ft` at 1,200 ft/min.
    fn climb_at_t0(level_ft: f64, at: WireTime) -> crate::wire::OrderDto {
        crate::wire::OrderDto {
            t_s: 0.0,
            at,
            kind: crate::wire::OrderKindName::Climb,
            turn_direction: None,
            turn_deg: None,
            heading_deg: None,
            speed_kt: None,
            speed_change_pct: None,
            waypoint: None,
            level_ft: Some(level_ft),
            vertical_rate_fpm: Some(1200.0),
            text: format!("AC0 CLIMB TO FL{:03.0}", level_ft / 100.0),
        }
    }

    /// A climb order (issue 13) is checked against the request's levels and its trajectory.
    #[test]
    fn level_orders_are_allowed_within_the_band_and_flown() {
        let none = Vec::new();
        // AC0 climbs 2,000 ft at 1,200 ft/min for 100 s, then flies level at 37,000 ft.
        let legs = [
            leg(90.0, 400.0, 100.0, 1200.0),
            leg(90.0, 400.0, 100.0, 0.0),
        ];
        let a = breakpoints((0.0, 0.0, 35_000.0), &legs, &none);
        let b = breakpoints((0.0, 50.0, 35_000.0), &straight(90.0, 400.0, 200.0), &none);
        let with = |level_ft: f64| {
            let mut adv = advisory(&[("AC0", a.clone()), ("AC1", b.clone())]);
            let at = adv.assumptions.state_time;
            adv.aircraft[0].orders.push(climb_at_t0(level_ft, at));
            adv
        };
        let mut s = spec(5.0, &[35_000.0, 35_000.0]);
        let reason = |s: &VerifySpec, level_ft: f64| match check(s, &with(level_ft)) {
            Err(VerifyError::LevelOrder { reason, .. }) => Some(reason),
            Ok(_) => None,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(
            reason(&s, 37_000.0),
            Some("the request allows no vertical order")
        );
        s.levels_ft = Some((29_000.0, 41_000.0));
        assert_eq!(reason(&s, 37_000.0), None);
        assert_eq!(
            reason(&s, 39_000.0),
            Some("the trajectory does not end at it")
        );
        s.levels_ft = Some((29_000.0, 36_000.0));
        assert_eq!(reason(&s, 37_000.0), Some("outside the request's levels"));
    }

    /// A climb through another aircraft's level: the plan is level 1,000 ft above it when
    /// the two pass 4.9 NM apart (t = 105.5-114.5 s), but flown 10 s late the climb may still
    /// be under way then, and the band held until the level-off plus the ramp (4 s) and the
    /// delay (114 s) says so. On time, the band ends at 104 s: separated.
    #[test]
    fn a_level_change_holds_every_level_it_crosses_until_level_plus_the_delay() {
        let none = Vec::new();
        let legs = [
            leg(90.0, 400.0, 100.0, 1200.0),
            leg(90.0, 400.0, 150.0, 0.0),
        ];
        let a = breakpoints((0.0, 0.0, 35_000.0), &legs, &none);
        let x_meet = 400.0 * 110.0 / 3600.0;
        let b = breakpoints(
            (2.0 * x_meet, 4.9, 36_000.0),
            &straight(270.0, 400.0, 250.0),
            &none,
        );
        let mut adv = advisory(&[("AC0", a), ("AC1", b)]);
        let at = adv.assumptions.state_time;
        adv.aircraft[0].orders.push(climb_at_t0(37_000.0, at));
        let mut s = spec(5.0, &[35_000.0, 36_000.0]);
        s.levels_ft = Some((29_000.0, 41_000.0));
        assert!(check(&s, &adv).is_ok(), "{:?}", check(&s, &adv));
        adv.assumptions.execution_delay_s = 10.0;
        s.execution_delay_s = 10.0;
        match check(&s, &adv) {
            Err(VerifyError::TooClose { t_s, .. }) => {
                assert!((105.0..114.0).contains(&t_s), "{t_s}")
            }
            other => panic!("{other:?}"),
        }
        // A level order must say how fast: without a rate there is no band.
        adv.aircraft[0].orders[0].vertical_rate_fpm = None;
        assert!(matches!(
            check(&s, &adv),
            Err(VerifyError::Malformed { .. })
        ));
    }

    fn loss(a: &str, b: &str, from_s: f64, to_s: f64, min_nm: f64) -> LossDto {
        LossDto {
            pair: [a.to_string(), b.to_string()],
            from_s,
            to_s,
            min_separation_nm: min_nm,
        }
    }

    #[test]
    fn a_best_effort_advisory_names_its_losses() {
        // AC0 and AC1 side by side 3 NM apart at the same level: in loss from the start.
        // AC2 crosses far ahead of both.
        let a = level((-40.0, 0.0), &straight(90.0, 450.0, 600.0));
        let b = level((-40.0, 3.0), &straight(90.0, 450.0, 600.0));
        let c = level((60.0, -60.0), &straight(0.0, 450.0, 600.0));
        let s = spec(5.0, &[35_000.0; 3]);
        let tracks = [("AC0", a), ("AC1", b), ("AC2", c.clone())];
        let mut adv = advisory(&tracks);
        let r = check(&s, &adv);
        assert!(
            matches!(r, Err(VerifyError::TooClose { .. })),
            "presented as separated: {r:?}"
        );
        adv.separated = false;
        assert!(matches!(check(&s, &adv), Err(VerifyError::Flag { .. })));
        adv.losses = vec![loss("AC0", "AC1", 0.0, 600.0, 3.0)];
        let ok = check(&s, &adv).expect("the loss is listed");
        assert_eq!(ok.losses, 1);
        adv.separated = true;
        assert!(matches!(check(&s, &adv), Err(VerifyError::Flag { .. })));
        adv.separated = false;
        // A listed loss that is no loss.
        adv.losses.push(loss("AC2", "AC0", 0.0, 600.0, 4.0));
        assert!(
            matches!(
                check(&s, &adv),
                Err(VerifyError::LossNotReal { index: 1, .. })
            ),
            "{:?}",
            check(&s, &adv)
        );
        // Malformed losses.
        for bad in [
            loss("AC0", "AC9", 0.0, 600.0, 3.0),
            loss("AC0", "AC0", 0.0, 600.0, 3.0),
            loss("AC0", "AC1", 600.0, 0.0, 3.0),
            loss("AC0", "AC1", 0.0, f64::NAN, 3.0),
            loss("AC0", "AC1", 0.0, 600.0, 6.0),
        ] {
            adv.losses = vec![bad.clone()];
            assert!(
                matches!(check(&s, &adv), Err(VerifyError::MalformedLoss { .. })),
                "{bad:?}"
            );
        }
        // A pair not listed must keep the minima: AC2 now flies into AC0.
        let c_bad = level((0.0, -40.0), &straight(0.0, 450.0, 600.0));
        let mut adv = advisory(&[tracks[0].clone(), tracks[1].clone(), ("AC2", c_bad)]);
        adv.separated = false;
        adv.losses = vec![loss("AC1", "AC0", 0.0, 600.0, 3.0)];
        let r = check(&s, &adv);
        assert!(
            matches!(r, Err(VerifyError::TooClose { ref a, .. }) if a == "AC0"),
            "{r:?}"
        );
    }

    /// The shipped examples, and two more: the crossing with a forbidden zone beside the
    /// eastbound aircraft's way, and with a callsign padded by blanks (issue 22: trimmed at
    /// the edge, its advisories pass).
    fn requests() -> Vec<(String, String)> {
        let mut out: Vec<(String, String)> = crate::examples::EXAMPLES
            .iter()
            .map(|e| (e.name.to_string(), e.json.to_string()))
            .collect();
        let crossing = crate::examples::EXAMPLES
            .iter()
            .find(|e| e.name == "crossing")
            .map_or(String::new(), |e| e.json.to_string());
        let zone = r#""forbidden_zones": [{"name": "LF-R 45 A", "floor_ft": 30000,
            "polygon": [{"x_nm": 2, "y_nm": 3}, {"x_nm": 16, "y_nm": 3}, {"x_nm": 9, "y_nm": 9}]}],
            "aircraft""#;
        out.push((
            "crossing with a zone".into(),
            crossing.replacen("\"aircraft\"", zone, 1),
        ));
        out.push((
            "crossing in the idealised world".into(),
            crossing.replacen(
                "\"aircraft\"",
                "\"reaction_s\": null, \"execution_delay_s\": 0, \"bank_deg\": null, \"aircraft\"",
                1,
            ),
        ));
        out.push((
            "crossing with a padded callsign".into(),
            crossing.replace("\"AFR123\"", "\" AFR123 \""),
        ));
        out
    }

    /// Every advisory the real driver emits on [`requests`], each with its request's spec,
    /// solved once for the tests that read them.
    fn real_advisories() -> &'static [(String, VerifySpec, AdvisoryDto)] {
        use lumberjack_core::anytime::{solve_anytime, AnytimeConfig, Improvement, Sink};
        use lumberjack_core::model::Limits;
        use lumberjack_core::search::Budget;
        use std::sync::{Mutex, OnceLock};

        struct Collect(Mutex<Vec<AdvisoryDto>>, AdvisoryContext);
        impl Sink for Collect {
            fn improvement(&self, i: &Improvement) {
                let mut got = self.0.lock().expect("lock");
                let seq = got.len() as u64 + 1;
                got.push(AdvisoryDto {
                    seq,
                    ..AdvisoryDto::from_improvement(i, &self.1)
                });
            }
        }
        static ALL: OnceLock<Vec<(String, VerifySpec, AdvisoryDto)>> = OnceLock::new();
        ALL.get_or_init(|| {
            let mut all = Vec::new();
            for (name, json) in requests() {
                let req = crate::wire::parse_conflict(json.as_bytes()).expect("request");
                let conflict = req.to_conflict(&Limits::default()).expect("valid");
                let context = AdvisoryContext::new(&req, &conflict, WireTime::now());
                let sink = Collect(Mutex::new(Vec::new()), context);
                let cfg = AnytimeConfig {
                    ladder: lumberjack_core::anytime::default_ladder()
                        .into_iter()
                        .take(6)
                        .collect(),
                    ..AnytimeConfig::default()
                };
                solve_anytime(
                    &conflict,
                    &cfg,
                    &Budget::unlimited().with_step_limit(200_000),
                    &sink,
                );
                let spec = VerifySpec::new(&req, &conflict);
                let advisories = sink.0.into_inner().expect("lock");
                assert!(!advisories.is_empty(), "{name}");
                all.extend(
                    advisories
                        .into_iter()
                        .map(|a| (name.clone(), spec.clone(), a)),
                );
            }
            all
        })
    }

    /// Every advisory the real driver emits passes, with the solver's margin to spare.
    #[test]
    fn real_advisories_of_every_example_pass() {
        let all = real_advisories();
        for (name, spec, adv) in all {
            let v = verify(spec, adv).unwrap_or_else(|err| panic!("{name} seq {}: {err}", adv.seq));
            // Sampled distances (less both aircraft's room, as flown) are distances of the
            // same motion: never below the solver's exact minimum as flown (up to the
            // rounding of the breakpoints).
            if let (Some(sampled), Some(exact)) = (v.min_sampled_nm, adv.min_separation_flown_nm) {
                assert!(sampled >= exact - 1e-6, "{name}: {sampled} vs {exact}");
            }
        }
        // Every mutation of `every_mutation_of_a_good_advisory_is_refused` has advisories to
        // spoil: turn orders, orders at all, separated pairs that come close.
        let orders = || {
            all.iter()
                .flat_map(|(_, _, a)| &a.aircraft)
                .flat_map(|a| &a.orders)
        };
        assert!(orders().any(|o| o.turn_deg.is_some()));
        assert!(orders().any(|o| matches!(o.kind, crate::wire::OrderKindName::Direct)));
        // The idealised world turns at T+0, where no point flies the heading before.
        assert!(orders().any(|o| o.t_s == 0.0 && o.turn_deg.is_some()));
        assert!(all.iter().any(|(_, spec, adv)| adv.separated
            && verify(spec, adv).is_ok_and(|v| v.min_sampled_nm.is_some())));
        // The padded callsign is the trimmed one everywhere.
        assert!(all
            .iter()
            .filter(|(name, ..)| name == "crossing with a padded callsign")
            .all(|(_, spec, adv)| spec.aircraft[0].callsign == "AFR123"
                && adv.aircraft[0].callsign == "AFR123"));
        // The zone is met by the check: the crossing's eastbound aircraft turns away from it.
        assert!(all
            .iter()
            .any(|(name, spec, _)| name == "crossing with a zone"
                && spec.zones.len() == 1
                && spec.zones[0].floor_ft == 30_000.0));
    }

    /// One way of spoiling a good advisory (or of asking more of it than it gives), one per
    /// promise of the check (issue 22).
    #[derive(Debug, Clone)]
    enum Mutation {
        /// Every point of one aircraft moved: it starts elsewhere.
        Shift {
            dx_nm: f64,
            dy_nm: f64,
        },
        /// One aircraft's trajectory turned about its first point: another track.
        Rotate {
            deg: f64,
        },
        /// Every true airspeed of one aircraft scaled.
        Speed {
            factor: f64,
        },
        /// Every altitude of one aircraft moved.
        Altitude {
            ft: f64,
        },
        /// The last points dropped: the trajectory stops short of its exit.
        Truncate {
            drop: usize,
        },
        /// The exit due this much before the advisory reaches it.
        Late {
            by_s: f64,
        },
        /// The points after one shifted in time: a gap in the motion.
        Gap {
            after: usize,
            by_s: f64,
        },
        /// The advisory claims another execution delay, or reaction time, than the request's.
        Delay {
            by_s: f64,
        },
        Reaction {
            by_s: f64,
        },
        /// The minimum raised just above the closest approach.
        Closer,
        /// A forbidden zone on the way, at this fraction of the time to the exit.
        Zone {
            at: f64,
        },
        /// The envelope cut below the fastest speed flown (or above the slowest).
        Envelope {
            lower: bool,
        },
        /// An order said to turn this much.
        Turn {
            deg: f64,
        },
        /// An order moved before the freeze horizon.
        Early {
            by_s: f64,
        },
    }

    /// The refusal each mutation must meet: the check that holds that promise (a spoilt
    /// motion may be met first by the consistency of its points).
    fn refused_as_expected(m: &Mutation, r: &Result<Verified, VerifyError>) -> bool {
        use VerifyError as E;
        let Err(e) = r else { return false };
        match m {
            Mutation::Shift { .. } => matches!(e, E::Start { .. } | E::Malformed { .. }),
            Mutation::Altitude { .. } => matches!(e, E::Malformed { .. } | E::LevelOrder { .. }),
            // Cut short of a level-off, the level order is not flown either.
            Mutation::Truncate { .. } => matches!(e, E::Exit { .. } | E::LevelOrder { .. }),
            Mutation::Late { .. } => matches!(e, E::Exit { .. }),
            Mutation::Delay { .. } | Mutation::Reaction { .. } => {
                matches!(e, E::Assumptions(_))
            }
            Mutation::Closer => matches!(e, E::TooClose { .. } | E::Unproven { .. }),
            Mutation::Zone { .. } => matches!(e, E::Zone { .. }),
            Mutation::Envelope { .. } => matches!(e, E::Envelope { .. }),
            Mutation::Turn { .. } => matches!(e, E::TurnTooLarge { .. }),
            Mutation::Early { .. } => matches!(e, E::OrderTooEarly { .. }),
            Mutation::Rotate { .. } | Mutation::Speed { .. } | Mutation::Gap { .. } => true,
        }
    }

    fn any_mutation() -> impl Strategy<Value = Mutation> {
        let sign = prop_oneof![Just(-1.0), Just(1.0)];
        prop_oneof![
            (0.002..5.0f64, 0.0..360.0f64).prop_map(|(d, a): (f64, f64)| Mutation::Shift {
                dx_nm: d * a.to_radians().sin(),
                dy_nm: d * a.to_radians().cos(),
            }),
            (1.0..60.0f64, sign.clone()).prop_map(|(d, s)| Mutation::Rotate { deg: d * s }),
            (0.005..0.2f64, sign.clone()).prop_map(|(f, s)| Mutation::Speed {
                factor: 1.0 + f * s
            }),
            (2.0..3000.0f64, sign.clone()).prop_map(|(ft, s)| Mutation::Altitude { ft: ft * s }),
            (1usize..4).prop_map(|drop| Mutation::Truncate { drop }),
            (0.01..300.0f64).prop_map(|by_s| Mutation::Late { by_s }),
            (0usize..8, 1.0..60.0f64).prop_map(|(after, by_s)| Mutation::Gap { after, by_s }),
            (0.5..20.0f64, sign.clone()).prop_map(|(d, s)| Mutation::Delay { by_s: d * s }),
            (0.5..20.0f64, sign).prop_map(|(d, s)| Mutation::Reaction { by_s: d * s }),
            Just(Mutation::Closer),
            (0.05..0.95f64).prop_map(|at| Mutation::Zone { at }),
            any::<bool>().prop_map(|lower| Mutation::Envelope { lower }),
            (90.5..180.0f64).prop_map(|deg| Mutation::Turn { deg }),
            (0.01..30.0f64).prop_map(|by_s| Mutation::Early { by_s }),
        ]
    }

    /// Where aircraft `a` is at `t_s`, between its points (linearly: within a hair of the
    /// motion, far inside the 1 NM zone put there).
    fn position_at(a: &AircraftAdvisoryDto, t_s: f64) -> (f64, f64, f64) {
        let k = a.trajectory.partition_point(|p| p.t_s <= t_s).max(1);
        let (p, q) = (
            &a.trajectory[k - 1],
            &a.trajectory[k.min(a.trajectory.len() - 1)],
        );
        let f = if q.t_s > p.t_s {
            (t_s - p.t_s) / (q.t_s - p.t_s)
        } else {
            0.0
        };
        (
            p.x_nm + (q.x_nm - p.x_nm) * f,
            p.y_nm + (q.y_nm - p.y_nm) * f,
            p.alt_ft + (q.alt_ft - p.alt_ft) * f,
        )
    }

    /// The mutated request and advisory, with aircraft `i` the one spoiled; `None` when the
    /// mutation does not apply to it (no orders to turn, no pair to bring closer).
    fn mutate(
        spec: &VerifySpec,
        adv: &AdvisoryDto,
        i: usize,
        m: &Mutation,
    ) -> Option<(VerifySpec, AdvisoryDto)> {
        let (mut spec, mut adv) = (spec.clone(), adv.clone());
        let a = &mut adv.aircraft[i];
        let n = a.trajectory.len();
        match *m {
            Mutation::Shift { dx_nm, dy_nm } => {
                for p in &mut a.trajectory {
                    p.x_nm += dx_nm;
                    p.y_nm += dy_nm;
                }
            }
            Mutation::Rotate { deg } => {
                let (x0, y0) = (a.trajectory[0].x_nm, a.trajectory[0].y_nm);
                let (sin, cos) = deg.to_radians().sin_cos();
                for p in &mut a.trajectory {
                    let (dx, dy) = (p.x_nm - x0, p.y_nm - y0);
                    // Clockwise by `deg`, as headings turn.
                    p.x_nm = x0 + dx * cos + dy * sin;
                    p.y_nm = y0 - dx * sin + dy * cos;
                    p.heading_deg = (p.heading_deg + deg).rem_euclid(360.0);
                    p.track_deg = (p.track_deg + deg).rem_euclid(360.0);
                    p.plane_heading_deg = p.plane_heading_deg.map(|h| (h + deg).rem_euclid(360.0));
                }
            }
            Mutation::Speed { factor } => a.trajectory.iter_mut().for_each(|p| {
                p.speed_kt *= factor;
                p.ground_speed_kt *= factor;
            }),
            Mutation::Altitude { ft } => a.trajectory.iter_mut().for_each(|p| p.alt_ft += ft),
            Mutation::Truncate { drop } => {
                if n < 2 {
                    return None;
                }
                a.trajectory.truncate(n.saturating_sub(drop).max(1));
                a.exit_t_s = a.trajectory.last().map_or(0.0, |p| p.t_s);
            }
            Mutation::Late { by_s } => {
                if !spec.aircraft[i].manoeuvrable {
                    return None;
                }
                spec.aircraft[i].requested.due_s = a.exit_t_s - by_s;
            }
            Mutation::Gap { after, by_s } => {
                if n < 2 {
                    return None;
                }
                let from = after % (n - 1) + 1;
                for p in &mut a.trajectory[from..] {
                    p.t_s += by_s;
                }
                a.exit_t_s += by_s;
            }
            Mutation::Delay { by_s } => {
                adv.assumptions.execution_delay_s =
                    (adv.assumptions.execution_delay_s + by_s).max(0.0);
                if adv.assumptions.execution_delay_s == spec.execution_delay_s {
                    adv.assumptions.execution_delay_s += 1.0;
                }
            }
            Mutation::Reaction { by_s } => {
                adv.assumptions.reaction_s = Some(adv.assumptions.reaction_s.unwrap_or(0.0) + by_s);
            }
            Mutation::Closer => {
                if !adv.separated {
                    return None;
                }
                let v = verify(&spec, &adv).ok()?;
                spec.separation_nm = v.min_sampled_nm? + 0.01;
            }
            Mutation::Zone { at } => {
                if !spec.aircraft[i].manoeuvrable {
                    return None;
                }
                let (x, y, alt_ft) = position_at(a, at * a.exit_t_s);
                spec.zones.push(ZoneVolume {
                    name: "mutation".into(),
                    polygon: vec![
                        PointNm::new(x - 1.0, y - 1.0),
                        PointNm::new(x + 1.0, y - 1.0),
                        PointNm::new(x, y + 1.0),
                    ],
                    floor_ft: alt_ft - 500.0,
                    ceiling_ft: alt_ft + 500.0,
                });
            }
            Mutation::Envelope { lower } => {
                let speeds = a.trajectory.iter().map(|p| p.speed_kt);
                let env = &mut spec.aircraft[i].requested.envelope_kt;
                if lower {
                    env.1 = speeds.fold(f64::NEG_INFINITY, f64::max) - 1.0;
                } else {
                    env.0 = speeds.fold(f64::INFINITY, f64::min) + 1.0;
                }
            }
            Mutation::Turn { deg } => {
                let o = a.orders.iter_mut().find(|o| o.turn_deg.is_some())?;
                o.turn_deg = Some(deg);
            }
            Mutation::Early { by_s } => {
                let o = a.orders.first_mut()?;
                o.t_s = spec.earliest_order_s - by_s;
            }
        }
        Some((spec, adv))
    }

    fn any_leg() -> impl Strategy<Value = Leg> {
        (
            0.0..360.0f64,
            250.0..520.0f64,
            -1.0..1.0f64,
            5.0..200.0f64,
            prop_oneof![Just(0.0), -3000.0..3000.0f64],
        )
            .prop_map(|(h, v, a, d, r)| Leg {
                heading_deg: h,
                v0_kt: v,
                // Keep the speed positive over the leg.
                accel_kt_per_s: if v + a * d < 150.0 { 0.0 } else { a },
                dur_s: d,
                rate_fpm: r,
            })
    }

    /// Legs chained so that each starts at the previous one's final speed.
    fn chained(legs: Vec<Leg>) -> Vec<Leg> {
        let mut out: Vec<Leg> = Vec::with_capacity(legs.len());
        for mut l in legs {
            if let Some(p) = out.last() {
                l.v0_kt = p.v0_kt + p.accel_kt_per_s * p.dur_s;
                if l.v0_kt + l.accel_kt_per_s * l.dur_s < 150.0 {
                    l.accel_kt_per_s = 0.0;
                }
            }
            out.push(l);
        }
        out
    }

    fn any_layers() -> impl Strategy<Value = Layers> {
        prop::collection::vec((30_000.0..40_000.0f64, 0.0..360.0f64, 0.0..150.0f64), 0..4)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Straight, constant-speed, level pairs in a uniform wind against the closed-form
        /// closest approach: a pair 0.001 NM above the minimum passes, one 1e-6 NM below it
        /// is refused.
        #[test]
        fn straight_pairs_match_the_closed_form(
            pa in (-60.0..60.0f64, -60.0..60.0f64), ha in 0.0..360.0f64, va in 200.0..520.0f64,
            pb in (-60.0..60.0f64, -60.0..60.0f64), hb in 0.0..360.0f64, vb in 200.0..520.0f64,
            da in 60.0..900.0f64, db in 60.0..900.0f64,
            wind_from in 0.0..360.0f64, wind_kt in 0.0..200.0f64,
        ) {
            let layers = vec![(0.0, wind_from, wind_kt)];
            let a = breakpoints((pa.0, pa.1, 35_000.0), &straight(ha, va, da), &layers);
            let b = breakpoints((pb.0, pb.1, 35_000.0), &straight(hb, vb, db), &layers);
            let w = oracle_wind(&layers, 35_000.0);
            let min = linear_min(pa, velocity(ha, va, w), pb, velocity(hb, vb, w), da.max(db));
            prop_assume!(min > 0.01);
            let adv = advisory(&[("AC0", a), ("AC1", b)]);
            let alts = [35000.0, 35000.0];
            prop_assert!(check(&spec_in(min - 0.001, &alts, &layers), &adv).is_ok());
            prop_assert!(check(&spec_in(min + 1e-6, &alts, &layers), &adv).is_err());
        }

        /// Turning, accelerating, climbing pairs in layered winds against a dense sampling of
        /// the oracle's own kinematics, in 3-D: whatever the check accepts keeps the minima
        /// at every sample, and what keeps them with 0.01 NM to spare is accepted.
        #[test]
        fn never_accepts_a_violation(
            pa in (-40.0..40.0f64, -40.0..40.0f64, 33_000.0..37_000.0f64),
            la in prop::collection::vec(any_leg(), 1..4),
            pb in (-40.0..40.0f64, -40.0..40.0f64, 33_000.0..37_000.0f64),
            lb in prop::collection::vec(any_leg(), 1..4),
            layers in any_layers(),
            offset in -0.05..0.05f64,
        ) {
            let la = split_at_bases(&chained(la), pa.2, &layers);
            let lb = split_at_bases(&chained(lb), pb.2, &layers);
            let end = |legs: &[Leg]| legs.iter().map(|l| l.dur_s).sum::<f64>();
            let horizon = end(&la).max(end(&lb));
            let steps = (horizon / 0.005).ceil() as usize;
            let oracle_min = (0..=steps)
                .filter_map(|k| {
                    let t = (k as f64 * 0.005).min(horizon);
                    let (p, q) = (fly(pa, &la, &layers, t), fly(pb, &lb, &layers, t));
                    ((p.2 - q.2).abs() < 1000.0).then(|| (p.0 - q.0).hypot(p.1 - q.1))
                })
                .fold(f64::INFINITY, f64::min);
            prop_assume!(oracle_min.is_finite() && oracle_min > 0.1);
            let sep = oracle_min + offset;
            let adv = advisory(&[
                ("AC0", breakpoints(pa, &la, &layers)),
                ("AC1", breakpoints(pb, &lb, &layers)),
            ]);
            let r = check(&spec_in(sep, &[pa.2, pb.2], &layers), &adv);
            if r.is_ok() {
                prop_assert!(oracle_min >= sep - 1e-9, "accepted {sep}, sampled {oracle_min}");
            }
            // 5 ms sampling can miss a dip of at most 0.5 NM/s * 2.5 ms, and the instant the
            // pair comes within the vertical minimum by a whole step.
            if oracle_min - 0.003 >= sep + 0.01 {
                prop_assert!(r.is_ok(), "{r:?}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// Every way of spoiling a real advisory is refused (issue 22): wrong start (position,
        /// track, speed, level), short of the exit, late at it, a gap, assumptions that are
        /// not the request's, closer than the minimum, into a forbidden zone, outside the
        /// envelope, an order turning more than 90 degrees or before the freeze horizon.
        #[test]
        fn every_mutation_of_a_good_advisory_is_refused(
            pick in any::<prop::sample::Index>(),
            who in any::<prop::sample::Index>(),
            m in any_mutation(),
        ) {
            let all = real_advisories();
            let start = pick.index(all.len());
            // From the advisory and aircraft picked on, the first the mutation applies to.
            let found = (0..all.len()).find_map(|k| {
                let (name, spec, adv) = &all[(start + k) % all.len()];
                let n = adv.aircraft.len();
                let first = who.index(n);
                (0..n).find_map(|j| {
                    let i = (first + j) % n;
                    mutate(spec, adv, i, &m).map(|x| (name, i, x))
                })
            });
            let Some((name, i, (bad_spec, bad))) = found else {
                return Err(TestCaseError::reject("no advisory the mutation applies to"));
            };
            let r = verify(&bad_spec, &bad);
            prop_assert!(refused_as_expected(&m, &r), "{name}: {m:?} of aircraft {i}: {r:?}");
        }
    }
}
