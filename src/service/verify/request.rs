//! What the check takes from the request, and the checks of each aircraft against it (issue
//! 22): it starts where, how and as fast as the request says; its trajectory runs to its exit
//! by its due time; no point flies outside its speed envelope; no leg before the exit enters
//! a forbidden zone within the zone's vertical extent (a level change anywhere in its band);
//! no order turns it more than 90 degrees.
//!
//! Built from the validated request: positions, tracks, speeds, levels, exits, zones and
//! wind from the request document; from its validation (the model, never the search nor the
//! trajectory generator) only what the document does not hold itself: the plane of a
//! lat/lon request, the default due time (`exit_by_s` when given) and the speed envelope
//! (`performance` when given, else the type's table row at the aircraft's level, widened to
//! the speeds it reports, as `api/openapi.yaml` says). Every tolerance below is a rounding of
//! the wire, stated with its constant.

use lumberjack_core::geometry::{GeoPoint, LocalProjection, PointNm};
use lumberjack_core::model::Conflict;

use super::{Track, VerifyError};
use crate::wire::{
    AircraftAdvisoryDto, AircraftRequest, ConflictRequest, NamedPointRequest, OrderKindName,
    TrajectoryPointDto, ZoneRequest,
};

/// A start or an exit this close (NM) to the requested point is at it: the rounding of a
/// position carried through the projection and the breakpoints.
const POSITION_TOLERANCE_NM: f64 = 1e-3;
/// The first point's true airspeed (or ground speed, when only that is given) must be the
/// request's to this much (kt).
const START_SPEED_TOLERANCE_KT: f64 = 0.5;
/// A reported track within this of the course to the next route point is the aircraft's
/// navigation flying its route, so it starts on that course (`api/openapi.yaml`).
const ON_ROUTE_TOLERANCE_DEG: f64 = 3.0;
/// The rounding of a track on the wire (degrees).
const TRACK_ROUNDING_DEG: f64 = 0.5;
/// A route point this close to the aircraft is being passed: its course is to the next one.
const PASSING_NM: f64 = 0.5;
/// The exit time is the last point's, to this much (s); the due time is kept to it too.
const TIME_ROUNDING_S: f64 = 1e-6;
/// A point's true airspeed may be outside the envelope by this much (kt): a spoken speed
/// (Mach or IAS) flown as the true airspeed it makes at the level.
const ENVELOPE_TOLERANCE_KT: f64 = 0.5;
/// The largest turn one order may give, degrees, and the rounding of headings on the wire.
pub const MAX_ORDER_TURN_DEG: f64 = 90.0;
const TURN_ROUNDING_DEG: f64 = 1.0;
/// Each leg is tested against a zone as this many chords (a speed change in a crosswind bends
/// the ground track).
const ZONE_CHORDS: usize = 4;

/// A point as requested: in the plane, and in WGS84 for a lat/lon request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    pub plane: PointNm,
    pub geo: Option<GeoPoint>,
}

impl Place {
    /// A point of the request; NaN (which no check passes) when it is neither kind, which a
    /// validated request never is.
    fn of(
        (x, y, lat, lon): (Option<f64>, Option<f64>, Option<f64>, Option<f64>),
        projection: Option<LocalProjection>,
    ) -> Self {
        match (x, y, lat, lon, projection) {
            (Some(x), Some(y), None, None, _) => Place {
                plane: PointNm::new(x, y),
                geo: None,
            },
            (None, None, Some(lat_deg), Some(lon_deg), Some(proj)) => {
                let geo = GeoPoint { lat_deg, lon_deg };
                Place {
                    plane: proj.to_plane(geo),
                    geo: Some(geo),
                }
            }
            _ => Place {
                plane: PointNm::new(f64::NAN, f64::NAN),
                geo: None,
            },
        }
    }

    fn named(p: &NamedPointRequest, projection: Option<LocalProjection>) -> Self {
        Self::of((p.x_nm, p.y_nm, p.lat_deg, p.lon_deg), projection)
    }

    /// How far a wire point is from it, NM: in the plane, and in WGS84 too when both have
    /// coordinates there (the larger; NaN when unknown).
    fn miss_nm(&self, p: &TrajectoryPointDto) -> f64 {
        let plane = (p.x_nm - self.plane.x).hypot(p.y_nm - self.plane.y);
        let geo = match (self.geo, p.lat_deg, p.lon_deg) {
            (Some(g), Some(lat), Some(lon)) => {
                let dy = (lat - g.lat_deg) * 60.0;
                let dx = (lon - g.lon_deg) * 60.0 * g.lat_deg.to_radians().cos();
                dx.hypot(dy)
            }
            (Some(_), _, _) => f64::NAN,
            (None, _, _) => 0.0,
        };
        plane.max(geo)
    }
}

/// How fast the request says the aircraft is flying.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RequestedSpeed {
    /// `speed_kt`, the true airspeed (it wins when both are given).
    True(f64),
    /// `ground_speed_kt` only.
    Ground(f64),
}

/// Where the trajectory must go and what it may do on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct Requested {
    pub position: Place,
    /// `track_deg` as given (true for a lat/lon request); `None`: on course to `ahead`.
    pub track_deg: Option<f64>,
    /// The first route point (or the exit) not being passed: the course of an aircraft with
    /// no track.
    pub ahead: PointNm,
    pub speed: RequestedSpeed,
    pub exit: Place,
    /// Latest time at the exit, s.
    pub due_s: f64,
    /// The true airspeeds it may fly, kt.
    pub envelope_kt: (f64, f64),
}

/// A forbidden zone in the plane, with its vertical extent.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneVolume {
    pub name: String,
    pub polygon: Vec<PointNm>,
    pub floor_ft: f64,
    pub ceiling_ft: f64,
}

impl Requested {
    /// Aircraft `i` of a validated request (`conflict` is its validation).
    pub fn of(a: &AircraftRequest, i: usize, conflict: &Conflict) -> Self {
        let proj = conflict.projection;
        let position = Place::of(
            (
                a.position.x_nm,
                a.position.y_nm,
                a.position.lat_deg,
                a.position.lon_deg,
            ),
            proj,
        );
        let exit = Place::named(&a.exit, proj);
        let ahead = a
            .route
            .iter()
            .map(|w| Place::named(w, proj).plane)
            .find(|p| (p - position.plane).norm() >= PASSING_NM)
            .unwrap_or(exit.plane);
        let speed = match (a.speed_kt, a.ground_speed_kt) {
            (Some(v), _) => RequestedSpeed::True(v),
            (None, Some(g)) => RequestedSpeed::Ground(g),
            (None, None) => RequestedSpeed::True(f64::NAN),
        };
        let model = conflict.aircraft.get(i);
        Requested {
            position,
            track_deg: a.track_deg,
            ahead,
            speed,
            exit,
            due_s: a.exit_by_s.or(model.map(|m| m.due_s)).unwrap_or(f64::NAN),
            envelope_kt: model.map_or((f64::NAN, f64::NAN), |m| {
                (m.perf.min_speed_kt, m.perf.max_speed_kt)
            }),
        }
    }
}

impl ZoneVolume {
    /// The zones of a validated request, in the plane of its validation.
    pub fn of_request(req: &ConflictRequest, conflict: &Conflict) -> Vec<Self> {
        req.forbidden_zones
            .iter()
            .enumerate()
            .map(|(z, zone)| Self::of(z, zone, conflict.projection))
            .collect()
    }

    fn of(index: usize, z: &ZoneRequest, proj: Option<LocalProjection>) -> Self {
        ZoneVolume {
            name: z.name.clone().unwrap_or_else(|| format!("zone {index}")),
            polygon: z
                .polygon
                .iter()
                .map(|p| Place::of((p.x_nm, p.y_nm, p.lat_deg, p.lon_deg), proj).plane)
                .collect(),
            floor_ft: z.floor_ft.unwrap_or(f64::NEG_INFINITY),
            ceiling_ft: z.ceiling_ft.unwrap_or(f64::INFINITY),
        }
    }
}

/// `v <= limit`, false when either is NaN (a value the request or the advisory lacks):
/// every check below passes only what it can compare.
fn at_most(v: f64, limit: f64) -> bool {
    matches!(
        v.partial_cmp(&limit),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

/// The difference of two directions, degrees in `[0, 180]`.
fn angle_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The course from `a` to `b` in the plane, degrees.
fn course_deg(a: PointNm, b: PointNm) -> f64 {
    (b.x - a.x).atan2(b.y - a.y).to_degrees().rem_euclid(360.0)
}

/// The checks of one aircraft against the request; `wire` are its points as sent, `plane`
/// the same in the plane (headings and tracks of a lat/lon request turned into the plane's).
pub(super) struct Against<'a> {
    pub callsign: &'a str,
    pub requested: &'a Requested,
    pub manoeuvrable: bool,
}

impl Against<'_> {
    fn start_err(&self, reason: String) -> VerifyError {
        VerifyError::Start {
            callsign: self.callsign.to_string(),
            reason,
        }
    }

    /// The first point is at the requested position, on the requested track (or on course
    /// to the next route point), at the requested speed. An order at T+0 that sets a heading
    /// (the idealised world's) has turned the aircraft by the first point: its track is then
    /// the order's, whose turn [`Against::turns`] checks.
    pub fn start(
        &self,
        a: &AircraftAdvisoryDto,
        wire: &TrajectoryPointDto,
        plane: &TrajectoryPointDto,
    ) -> Result<(), VerifyError> {
        let r = self.requested;
        let miss = r.position.miss_nm(wire);
        if !at_most(miss, POSITION_TOLERANCE_NM) {
            return Err(self.start_err(format!(
                "its first point is {miss:.4} NM from the requested position"
            )));
        }
        let turned_at_once = a
            .orders
            .iter()
            .any(|o| o.t_s <= TIME_ROUNDING_S && o.heading_deg.is_some());
        let (off, limit) = match r.track_deg {
            _ if turned_at_once => (0.0, 0.0),
            Some(t) => (
                angle_deg(wire.track_deg, t),
                ON_ROUTE_TOLERANCE_DEG + TRACK_ROUNDING_DEG,
            ),
            None => (
                angle_deg(plane.track_deg, course_deg(r.position.plane, r.ahead)),
                TRACK_ROUNDING_DEG,
            ),
        };
        if !at_most(off, limit) {
            return Err(self.start_err(format!(
                "its first track is {off:.2} degrees off the requested one"
            )));
        }
        let (said, flown) = match r.speed {
            RequestedSpeed::True(v) => (v, wire.speed_kt),
            RequestedSpeed::Ground(g) => (g, wire.ground_speed_kt),
        };
        if !at_most((said - flown).abs(), START_SPEED_TOLERANCE_KT) {
            return Err(self.start_err(format!(
                "it starts at {flown} kt, the request says {said} kt"
            )));
        }
        Ok(())
    }

    fn exit_err(&self, reason: String) -> VerifyError {
        VerifyError::Exit {
            callsign: self.callsign.to_string(),
            reason,
        }
    }

    /// The trajectory ends at the exit, at `exit_t_s`, by the due time (a locked aircraft
    /// keeps its nominal trajectory whatever its time).
    pub fn exit(&self, a: &AircraftAdvisoryDto) -> Result<(), VerifyError> {
        let r = self.requested;
        let Some(last) = a.trajectory.last() else {
            return Err(self.exit_err("it has no points".into()));
        };
        let miss = r.exit.miss_nm(last);
        if !at_most(miss, POSITION_TOLERANCE_NM) {
            return Err(self.exit_err(format!(
                "its last point, at {:.1} s, is {miss:.4} NM from its exit",
                last.t_s
            )));
        }
        if !at_most((a.exit_t_s - last.t_s).abs(), TIME_ROUNDING_S) {
            return Err(self.exit_err(format!(
                "exit_t_s is {} s but its last point is at {} s",
                a.exit_t_s, last.t_s
            )));
        }
        if self.manoeuvrable && !at_most(last.t_s, r.due_s + TIME_ROUNDING_S) {
            return Err(self.exit_err(format!(
                "it reaches its exit at {:.1} s, after its due time {:.1} s",
                last.t_s, r.due_s
            )));
        }
        Ok(())
    }

    /// Every point's true airspeed within the envelope (linear between points, so enough).
    pub fn envelope(&self, traj: &[TrajectoryPointDto]) -> Result<(), VerifyError> {
        let (lo, hi) = self.requested.envelope_kt;
        for (k, p) in traj.iter().enumerate() {
            let inside = p.speed_kt >= lo - ENVELOPE_TOLERANCE_KT
                && p.speed_kt <= hi + ENVELOPE_TOLERANCE_KT;
            if !inside {
                return Err(VerifyError::Envelope {
                    callsign: self.callsign.to_string(),
                    point: k,
                    speed_kt: p.speed_kt,
                    min_kt: lo,
                    max_kt: hi,
                });
            }
        }
        Ok(())
    }

    /// No order turns the aircraft more than [`MAX_ORDER_TURN_DEG`]: neither what it says
    /// (`turn_deg`) nor from the heading flown just before it to the one it gives; the one
    /// exception is a `direct` order with none before it, the rejoin of an aircraft on a
    /// heading, the one way back to its route whatever its turn (as the generator allows).
    pub fn turns(&self, a: &AircraftAdvisoryDto) -> Result<(), VerifyError> {
        for (n, o) in a.orders.iter().enumerate() {
            let refuse = |turn_deg: f64| VerifyError::TurnTooLarge {
                callsign: self.callsign.to_string(),
                t_s: o.t_s,
                turn_deg,
            };
            if let Some(turn_deg) = o.turn_deg {
                if !at_most(turn_deg.abs(), MAX_ORDER_TURN_DEG) {
                    return Err(refuse(turn_deg));
                }
            }
            let rejoin = n == 0 && matches!(o.kind, OrderKindName::Direct);
            let (Some(to_deg), false) = (o.heading_deg, rejoin) else {
                continue;
            };
            // The heading flown just before the order: that of the last point before it. An
            // order at T+0 has none on the wire (the first point flies the order's heading):
            // its `turn_deg` is what says how far it turns.
            let Some(before) = a.trajectory.iter().take_while(|p| p.t_s < o.t_s).last() else {
                continue;
            };
            let turn_deg = angle_deg(before.heading_deg, to_deg);
            if !at_most(turn_deg, MAX_ORDER_TURN_DEG + TURN_ROUNDING_DEG) {
                return Err(refuse(turn_deg));
            }
        }
        Ok(())
    }

    /// No leg before the exit enters a zone while within its vertical extent (conservatively:
    /// anywhere the leg's altitudes, its band included, overlap it). Locked traffic keeps
    /// its nominal trajectory and is not held to the zones.
    pub fn zones(&self, track: &Track, zones: &[ZoneVolume]) -> Result<(), VerifyError> {
        if !self.manoeuvrable || zones.is_empty() {
            return Ok(());
        }
        let legs = track.segments.len().saturating_sub(1);
        for seg in &track.segments[..legs] {
            let (t0, t1) = (seg.t0, seg.t0 + seg.dur);
            let mid = 0.5 * (t0 + t1);
            let (z0, z1) = (seg.alt(t0), seg.alt(t1));
            let (b0, b1) = track.band_after(mid).unwrap_or((z0, z0));
            let (lo, hi) = (z0.min(z1).min(b0), z0.max(z1).max(b1));
            for zone in zones {
                if hi < zone.floor_ft || lo > zone.ceiling_ft {
                    continue;
                }
                for c in 0..ZONE_CHORDS {
                    let at = |k: usize| t0 + (t1 - t0) * k as f64 / ZONE_CHORDS as f64;
                    let (p, q) = (seg.motion(at(c)), seg.motion(at(c + 1)));
                    let (p, q) = (PointNm::new(p.x, p.y), PointNm::new(q.x, q.y));
                    if chord_enters(p, q, &zone.polygon) {
                        return Err(VerifyError::Zone {
                            callsign: self.callsign.to_string(),
                            zone: zone.name.clone(),
                            t_s: at(c),
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

/// True when the chord `p`-`q` has a point inside the polygon or crosses one of its edges
/// (its own test, not the generator's: ray casting and orientation signs).
fn chord_enters(p: PointNm, q: PointNm, polygon: &[PointNm]) -> bool {
    if inside(p, polygon) || inside(q, polygon) {
        return true;
    }
    let n = polygon.len();
    (0..n).any(|k| crosses(p, q, polygon[k], polygon[(k + 1) % n]))
}

/// Ray casting to +x.
fn inside(p: PointNm, polygon: &[PointNm]) -> bool {
    let n = polygon.len();
    let mut odd = false;
    for k in 0..n {
        let (a, b) = (polygon[k], polygon[(k + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                odd = !odd;
            }
        }
    }
    odd
}

/// The sign of the turn `a -> b -> c`.
fn orient(a: PointNm, b: PointNm, c: PointNm) -> f64 {
    (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
}

/// Segments `p`-`q` and `a`-`b` share a point (touching counts).
fn crosses(p: PointNm, q: PointNm, a: PointNm, b: PointNm) -> bool {
    let (d1, d2) = (orient(a, b, p), orient(a, b, q));
    let (d3, d4) = (orient(p, q, a), orient(p, q, b));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return true;
    }
    let on = |s: PointNm, e: PointNm, x: PointNm, d: f64| {
        d == 0.0
            && x.x >= s.x.min(e.x)
            && x.x <= s.x.max(e.x)
            && x.y >= s.y.min(e.y)
            && x.y <= s.y.max(e.y)
    };
    on(a, b, p, d1) || on(a, b, q, d2) || on(p, q, a, d3) || on(p, q, b, d4)
}
