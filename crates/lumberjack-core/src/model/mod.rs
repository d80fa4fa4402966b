//! The conflict as the core sees it: aircraft, separation minima, forbidden zones, all
//! validated on construction. A [`Conflict`] cannot be invalid; every rejection is a
//! [`ModelError`] that names the aircraft (or zone) and the field, so that the edge can turn
//! it into a JSON pointer. No I/O, no serde: the wire types live in the service.

pub mod air;
mod execution;
pub mod fuel;
pub mod isa;
pub mod levels;
mod motion;
pub mod performance;

use crate::geometry::{self, GeoPoint, LocalProjection, PointNm};
pub use air::{Vertical, Waypoint, Wind, WindLayer};
pub use execution::{
    carry_over, AircraftPlan, Execution, ExecutionSpec, Plan, PlannedKind, PlannedOrder,
};
pub use fuel::{AircraftFuel, FuelModel};
pub use levels::{LevelChoice, LevelsSpec, OrderWeights};
pub use performance::{ModelSource, Performance, PerformanceModel, MAX_TAS_KT};

/// A position as given: in the local plane, or WGS84.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Position {
    Plane(PointNm),
    Geo(GeoPoint),
}

/// One aircraft as requested, before validation.
#[derive(Debug, Clone, PartialEq)]
pub struct AircraftSpec {
    pub callsign: String,
    pub type_code: String,
    pub position: Position,
    pub altitude_ft: f64,
    /// True airspeed; may be left out when `motion.ground_speed_kt` is given.
    pub speed_kt: Option<f64>,
    pub exit: Position,
    pub exit_speed_kt: Option<f64>,
    pub exit_by_s: Option<f64>,
    pub performance: Option<Performance>,
    /// Mass, kg, within the type's table (OEW to MTOW); `None`: the table's reference mass.
    pub mass_kg: Option<f64>,
    pub motion: MotionSpec,
}

/// How an aircraft is moving and where it is going, beyond its position and level: all
/// optional, and the default is the paper's aircraft (level, on course to its exit, free to
/// manoeuvre).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MotionSpec {
    pub ground_speed_kt: Option<f64>,
    /// Current ground track, degrees true.
    pub track_deg: Option<f64>,
    /// Points still ahead before the exit.
    pub route: Vec<WaypointSpec>,
    pub exit_name: Option<String>,
    pub vertical_rate_fpm: Option<f64>,
    pub cleared_level_ft: Option<f64>,
    /// `manoeuvrable: false` on the wire: the aircraft keeps its nominal trajectory.
    pub locked: bool,
    /// Orders it is already planned to fly (a superseded advisory's); empty: none.
    pub planned: Vec<PlannedOrder>,
}

/// A route point as requested.
#[derive(Debug, Clone, PartialEq)]
pub struct WaypointSpec {
    pub name: Option<String>,
    pub position: Position,
}

/// A wind layer as requested; `base_ft` may be left out only in a single, uniform layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindSpec {
    pub base_ft: Option<f64>,
    pub from_deg: f64,
    pub speed_kt: f64,
}

/// A forbidden zone as requested.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneSpec {
    pub name: String,
    pub polygon: Vec<Position>,
    /// The zone's vertical extent; `None`: from the ground, or without top.
    pub floor_ft: Option<f64>,
    pub ceiling_ft: Option<f64>,
}

/// A conflict as requested, before validation.
#[derive(Debug, Clone, PartialEq)]
pub struct ConflictSpec {
    pub aircraft: Vec<AircraftSpec>,
    pub separation_nm: f64,
    pub vertical_separation_ft: f64,
    pub forbidden_zones: Vec<ZoneSpec>,
    /// `None`: still air.
    pub wind: Option<WindSpecs>,
    /// How the advice will be flown; the default is the paper's idealised world.
    pub execution: ExecutionSpec,
    /// The levels `climb`/`descend` orders may go to; `None`: no vertical orders (the
    /// paper's method, horizontal only).
    pub levels: Option<LevelsSpec>,
    /// What each kind of order costs on top of its fuel (default: nothing, fuel alone).
    pub order_weights: OrderWeights,
}

/// The wind as requested: one uniform wind, or layers each applying from its base up.
#[derive(Debug, Clone, PartialEq)]
pub enum WindSpecs {
    Uniform(WindSpec),
    Layers(Vec<WindSpec>),
}

impl ConflictSpec {
    pub const DEFAULT_SEPARATION_NM: f64 = 5.0;
    pub const DEFAULT_VERTICAL_SEPARATION_FT: f64 = 1000.0;
}

/// Limits and choices set by configuration, not by physics or the request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub max_aircraft: usize,
    /// How fuel is costed (`--profile paper`: the paper's model).
    pub fuel_model: FuelModel,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_aircraft: 24,
            fuel_model: FuelModel::default(),
        }
    }
}

/// Where in the request a problem lies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    Conflict,
    Aircraft { index: usize, callsign: String },
    Zone { index: usize },
}

/// A conflict that cannot be solved as requested.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}{field}: {reason}", location_prefix(.location))]
pub struct ModelError {
    pub location: Location,
    /// The field, with `/` between levels (`position/x_nm`, `polygon/2/lat_deg`).
    pub field: String,
    pub reason: String,
}

fn location_prefix(location: &Location) -> String {
    match location {
        Location::Conflict => String::new(),
        Location::Aircraft { index, callsign } if callsign.is_empty() => {
            format!("aircraft {index}: ")
        }
        Location::Aircraft { index, callsign } => format!("aircraft {index} ({callsign}): "),
        Location::Zone { index } => format!("forbidden zone {index}: "),
    }
}

impl Location {
    /// The RFC 6901 pointer of `field` here in the request document.
    pub fn pointer(&self, field: &str) -> String {
        match self {
            Location::Conflict => format!("/{field}"),
            Location::Aircraft { index, .. } => format!("/aircraft/{index}/{field}"),
            Location::Zone { index } => format!("/forbidden_zones/{index}/{field}"),
        }
    }
}

impl ModelError {
    /// The RFC 6901 pointer of the offending field in the request document.
    pub fn pointer(&self) -> String {
        self.location.pointer(&self.field)
    }
}

/// Something accepted that the response should mention, at a field of the request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelWarning {
    pub location: Location,
    pub field: String,
    pub message: String,
}

impl ModelWarning {
    pub fn pointer(&self) -> String {
        self.location.pointer(&self.field)
    }
}

/// Separation minima: the distances two aircraft must keep, horizontally or vertically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparationMinima {
    pub horizontal_nm: f64,
    pub vertical_ft: f64,
}

/// A validated aircraft, in the local plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Aircraft {
    pub callsign: String,
    pub type_code: String,
    /// The figures flown: the model's, with the envelope widened to include the speeds the
    /// request gives (see [`Performance::widened_to`]).
    pub perf: Performance,
    /// Which model the figures come from.
    pub performance_model: PerformanceModel,
    pub start: PointNm,
    /// True airspeed at `t = 0`.
    pub speed_kt: f64,
    /// Heading flown at `t = 0`, degrees true: the one that keeps the reported (or the route's)
    /// ground track in the wind at the aircraft's level.
    pub heading_deg: f64,
    /// True when the aircraft is on a heading (its reported track is not towards its next
    /// route point): it holds that heading until an order changes it. Otherwise its
    /// navigation flies the route.
    pub on_heading: bool,
    /// The points its navigation flies to, in order; the last one is the exit.
    pub route: Vec<Waypoint>,
    pub exit: PointNm,
    pub exit_speed_kt: f64,
    pub vertical: Vertical,
    /// The level the aircraft asks for (its cleared level): `resume` orders go back to it.
    pub requested_level_ft: f64,
    /// The levels `climb`/`descend` orders may clear it to (empty: none), nearest first on
    /// each side ([`LevelsSpec::choices`]).
    pub levels: Vec<LevelChoice>,
    /// Ceiling, climb and descent rates, fuel away from FL350 (the paper's model).
    pub vertical_perf: performance::VerticalPerformance,
    /// How its trajectories' fuel is costed (see `performance_model` for the why).
    pub fuel: AircraftFuel,
    /// What each kind of order costs on top of its fuel (the conflict's).
    pub order_weights: OrderWeights,
    /// False for locked traffic: it keeps its nominal trajectory, the others avoid it.
    pub manoeuvrable: bool,
    /// Orders it is already planned to fly, validated (see [`PlannedOrder`]); empty: none.
    pub planned: Vec<PlannedOrder>,
    /// Time along the route to the exit at the current speed in the wind at the current level
    /// (an estimate: it sets the resolution period and the default due time).
    pub route_time_s: f64,
    /// Latest time at the exit: the requested one, or [`DEFAULT_DUE_FACTOR`] times the
    /// nominal flight time.
    pub due_s: f64,
    pub due_requested: bool,
    /// How far a resolution may take it from where its nominal trajectory is at the same
    /// time ([`Corridor`]); `None` in a request: only a sector's clusters set one.
    pub corridor: Option<Corridor>,
}

/// A bound on any trajectory of a manoeuvrable aircraft (a corridor, as controllers keep
/// one): at every time `k * step_s` of its grid, its planned position plus the largest room
/// the trajectory keeps for the way it is flown ([`crate::trajectory::Leg::buffer_nm`]) is
/// within `width_nm[k]` of where its nominal trajectory is then; after the grid, no bound.
/// The generator drops the trajectories that leave it; [`crate::sector`] sets it so that
/// clusters solved apart cannot meet.
#[derive(Debug, Clone, PartialEq)]
pub struct Corridor {
    pub step_s: f64,
    pub width_nm: Vec<f64>,
}

/// Without a requested exit time, an aircraft may take this much longer than its direct
/// flight to reach its exit.
pub const DEFAULT_DUE_FACTOR: f64 = 1.25;

/// A reported track within this many degrees of the course to the next route point is the
/// aircraft's own navigation flying its route (ADS-B tracks wander by a degree or two);
/// beyond it, the aircraft is on a heading.
pub const ON_ROUTE_TOLERANCE_DEG: f64 = 3.0;

/// A ground speed given beside the true airspeed may differ from the one the wind triangle
/// derives by this much before the response warns (kt): the reported wind is an estimate.
pub const GROUND_SPEED_TOLERANCE_KT: f64 = 5.0;

/// The strongest wind accepted, kt: above the strongest jet streams measured (about 230 kt).
pub const MAX_WIND_KT: f64 = 250.0;

/// The fastest climb or descent accepted, ft/min.
pub const MAX_VERTICAL_RATE_FPM: f64 = 8_000.0;

/// The longest callsign (ICAO flight plan item 7: 7 characters; 10 leaves room for others).
pub const MAX_CALLSIGN_LEN: usize = 10;

/// The longest callsign or fix name accepted with the blanks around it (trimmed off).
pub const MAX_RAW_NAME_CHARS: usize = 64;

/// The longest fix name (route points, exits): ICAO's are 5 letters, navaids' 3.
pub const MAX_FIX_NAME_LEN: usize = 12;

/// The longest forbidden zone name, characters (an AIP's "LF-R 45 A" and the like).
pub const MAX_ZONE_NAME_CHARS: usize = 32;

/// Most points in a route, and most wind layers.
pub const MAX_ROUTE_POINTS: usize = 20;
pub const MAX_WIND_LAYERS: usize = 20;

/// A route point closer than this to the aircraft is being passed: it is dropped, with a
/// warning.
pub const PASSING_NM: f64 = 0.5;

/// The resolution period is this fraction of each aircraft's flight time to its exit: orders
/// after it would come when the aircraft is near its exit, too late to help.
pub const RESOLUTION_FRACTION: f64 = 0.6;

impl Aircraft {
    /// Checks orders proposed for this aircraft, aircraft `index` of its conflict (a what-if
    /// probe's), as a carried-over plan is checked: times ascending from 0, turns of at most
    /// 90 degrees, speeds positive and subsonic, route points that exist, a direct order
    /// last. The error's field is `planned/{order}/{field}`.
    pub fn check_plan(
        &self,
        index: usize,
        planned: &[PlannedOrder],
    ) -> Result<Vec<PlannedOrder>, ModelError> {
        let c = Checker {
            location: Location::Aircraft {
                index,
                callsign: self.callsign.clone(),
            },
        };
        execution::validate_planned(&c, planned, self.route.len())
    }

    pub fn altitude_ft(&self) -> f64 {
        self.vertical.altitude_ft
    }

    /// The resolution period: orders are given within it.
    pub fn resolution_period_s(&self) -> f64 {
        RESOLUTION_FRACTION * self.route_time_s
    }

    /// The lowest and highest levels any of its trajectories may fly: its own profile's and,
    /// when it may manoeuvre, the levels it may be cleared to.
    pub fn reachable_band_ft(&self) -> (f64, f64) {
        let (mut lo, mut hi) = self.vertical.band_ft();
        if self.manoeuvrable {
            for c in &self.levels {
                lo = lo.min(c.level_ft);
                hi = hi.max(c.level_ft);
            }
        }
        (lo, hi)
    }
}

/// A forbidden zone in the local plane.
#[derive(Debug, Clone, PartialEq)]
pub struct ForbiddenZone {
    pub name: String,
    pub polygon: Vec<PointNm>,
    /// Its vertical extent, ft (`-INFINITY`, `INFINITY` when not given).
    pub floor_ft: f64,
    pub ceiling_ft: f64,
}

/// A validated conflict.
#[derive(Debug, Clone, PartialEq)]
pub struct Conflict {
    pub aircraft: Vec<Aircraft>,
    pub separation: SeparationMinima,
    pub zones: Vec<ForbiddenZone>,
    pub wind: Wind,
    pub execution: Execution,
    /// The levels vertical orders may go to (`None`: horizontal orders only).
    pub levels: Option<LevelsSpec>,
    pub order_weights: OrderWeights,
    /// What was accepted but deserves a word (a ground speed that disagrees with the wind
    /// triangle, a route point being passed): the response carries them.
    pub warnings: Vec<ModelWarning>,
    /// Set when the request was in WGS84: converts the outputs back.
    pub projection: Option<LocalProjection>,
}

const MAX_COORD_NM: f64 = 1000.0;
const MAX_DUE_S: f64 = 4.0 * 3600.0;

/// The highest level accepted: above every airliner's and business jet's ceiling (51,000 ft).
pub const MAX_ALTITUDE_FT: f64 = 60_000.0;
/// The lowest level accepted: a pressure altitude, so below sea level on a high-pressure day;
/// the lowest airfield (Bar Yehuda, -1,266 ft) under a QNH of 1040 hPa reads about -2,000 ft,
/// and ADS-B's altitude code starts at -1,000 ft.
pub const MIN_ALTITUDE_FT: f64 = -2_000.0;

struct Checker {
    location: Location,
}

impl Checker {
    fn err(&self, field: impl Into<String>, reason: impl Into<String>) -> ModelError {
        ModelError {
            location: self.location.clone(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    fn finite(&self, field: &str, v: f64) -> Result<f64, ModelError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, "must be a finite number"))
        }
    }

    fn range(&self, field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, ModelError> {
        self.finite(field, v)?;
        if v < lo || v > hi {
            return Err(self.err(field, format!("{v} is outside [{lo}, {hi}] {unit}")));
        }
        Ok(v)
    }
}

impl Conflict {
    /// Validates a request. The checks run in request order (the conflict's own fields, then
    /// each aircraft, then each zone), so the first error reported is the first in the
    /// document.
    pub fn new(spec: &ConflictSpec, limits: &Limits) -> Result<Conflict, ModelError> {
        let top = Checker {
            location: Location::Conflict,
        };
        top.aircraft_count(spec.aircraft.len(), limits)?;
        let separation = top.minima(spec)?;
        let wind = top.wind(spec.wind.as_ref())?;
        let execution = spec.execution.validate(&top)?;
        let levels = spec.levels.map(|l| l.validate(&top)).transpose()?;
        let order_weights = spec.order_weights.validate(&top)?;
        let plane = ToPlane {
            projection: Self::projection(spec),
        };
        let mut aircraft: Vec<Aircraft> = Vec::with_capacity(spec.aircraft.len());
        let mut warnings = Vec::new();
        for (index, a) in spec.aircraft.iter().enumerate() {
            let mut ac = validate_aircraft(index, a, &aircraft, &plane, &wind, &mut warnings)?;
            ac.fuel = Checker {
                location: Location::Aircraft {
                    index,
                    callsign: ac.callsign.clone(),
                },
            }
            .fuel(a, limits.fuel_model, &mut ac.performance_model)?;
            ac.order_weights = order_weights;
            if let Some(band) = &levels {
                let course_deg = geometry::heading_deg_of(&(ac.exit - ac.start));
                ac.levels = band.choices(
                    ac.requested_level_ft,
                    course_deg,
                    ac.vertical_perf.highest_level_ft(),
                );
            }
            aircraft.push(ac);
        }
        let zones = spec
            .forbidden_zones
            .iter()
            .enumerate()
            .map(|(index, z)| validate_zone(index, z, &aircraft, &plane))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Conflict {
            aircraft,
            separation,
            zones,
            wind,
            execution,
            levels,
            order_weights,
            warnings,
            projection: plane.projection,
        })
    }

    /// The projection of a WGS84 request (decided by its first position), `None` for a
    /// plane one. Non-finite coordinates are left out here and rejected by the field checks.
    fn projection(spec: &ConflictSpec) -> Option<LocalProjection> {
        let first = spec.aircraft.first().map(|a| a.position);
        let Some(Position::Geo(_)) = first else {
            return None;
        };
        let mut points = Vec::new();
        for a in &spec.aircraft {
            let route = a.motion.route.iter().map(|w| w.position);
            for p in [a.position, a.exit].into_iter().chain(route) {
                if let Position::Geo(g) = p {
                    if g.lat_deg.is_finite() && g.lon_deg.is_finite() {
                        points.push(g);
                    }
                }
            }
        }
        LocalProjection::around(&points)
    }

    /// Aircraft whose level bands (current to cleared level, and the levels they may be
    /// cleared to) stay the vertical minimum apart never conflict.
    pub fn vertically_separated(&self, i: usize, j: usize) -> bool {
        self.vertical_gap_ft(i, j) >= self.separation.vertical_ft
            && self.separation.vertical_ft > 0.0
    }

    /// The vertical distance between the level bands ([`Aircraft::reachable_band_ft`]) of
    /// two aircraft; negative when the bands overlap.
    pub fn vertical_gap_ft(&self, i: usize, j: usize) -> f64 {
        let (lo_i, hi_i) = self.aircraft[i].reachable_band_ft();
        let (lo_j, hi_j) = self.aircraft[j].reachable_band_ft();
        (lo_j - hi_i).max(lo_i - hi_j)
    }
}

/// The conflict-level checks.
impl Checker {
    fn aircraft_count(&self, n: usize, limits: &Limits) -> Result<(), ModelError> {
        if n == 0 {
            return Err(self.err("aircraft", "must hold at least one aircraft"));
        }
        if n > limits.max_aircraft {
            return Err(self.err(
                "aircraft",
                format!(
                    "holds {n} aircraft; at most {} are accepted",
                    limits.max_aircraft
                ),
            ));
        }
        Ok(())
    }

    fn minima(&self, spec: &ConflictSpec) -> Result<SeparationMinima, ModelError> {
        let horizontal_nm = self.range("separation_nm", spec.separation_nm, 0.5, 50.0, "NM")?;
        let vertical_ft = self.range(
            "vertical_separation_ft",
            spec.vertical_separation_ft,
            0.0,
            10_000.0,
            "ft",
        )?;
        Ok(SeparationMinima {
            horizontal_nm,
            vertical_ft,
        })
    }
}

/// Brings the request's positions into the local plane, checking their ranges; one kind of
/// position per request.
struct ToPlane {
    projection: Option<LocalProjection>,
}

impl ToPlane {
    fn point(&self, p: Position, c: &Checker, field: &str) -> Result<PointNm, ModelError> {
        match (p, self.projection) {
            (Position::Plane(v), None) => {
                c.range(&format!("{field}/x_nm"), v.x, -MAX_COORD_NM, MAX_COORD_NM, "NM")?;
                c.range(&format!("{field}/y_nm"), v.y, -MAX_COORD_NM, MAX_COORD_NM, "NM")?;
                Ok(v)
            }
            (Position::Geo(g), Some(proj)) => Self::projected(proj, g, c, field),
            (Position::Plane(_), Some(_)) => Err(c.err(
                field,
                "is x_nm/y_nm but the request's first position is lat_deg/lon_deg; use one kind per request",
            )),
            (Position::Geo(_), None) => Err(c.err(
                field,
                "is lat_deg/lon_deg but the request's first position is x_nm/y_nm; use one kind per request",
            )),
        }
    }

    fn projected(
        proj: LocalProjection,
        g: GeoPoint,
        c: &Checker,
        field: &str,
    ) -> Result<PointNm, ModelError> {
        c.range(
            &format!("{field}/lat_deg"),
            g.lat_deg,
            -85.0,
            85.0,
            "degrees",
        )?;
        c.range(
            &format!("{field}/lon_deg"),
            g.lon_deg,
            -180.0,
            180.0,
            "degrees",
        )?;
        let v = proj.to_plane(g);
        let dist_nm = v.coords.norm();
        if dist_nm > MAX_COORD_NM {
            return Err(c.err(
                field,
                format!("is {dist_nm:.0} NM from the conflict's centre; at most {MAX_COORD_NM} NM"),
            ));
        }
        Ok(v)
    }
}

/// Validates aircraft `index`; `earlier` are the aircraft before it, already valid. What is
/// accepted with a remark goes to `warnings`.
fn validate_aircraft(
    index: usize,
    a: &AircraftSpec,
    earlier: &[Aircraft],
    plane: &ToPlane,
    wind: &Wind,
    warnings: &mut Vec<ModelWarning>,
) -> Result<Aircraft, ModelError> {
    let c = Checker {
        location: Location::Aircraft {
            index,
            callsign: a.callsign.clone(),
        },
    };
    let callsign = c.callsign(&a.callsign, earlier)?;
    let type_code = c.type_designator(&a.type_code)?;
    let altitude_ft = c.range(
        "altitude_ft",
        a.altitude_ft,
        MIN_ALTITUDE_FT,
        MAX_ALTITUDE_FT,
        "ft",
    )?;
    let (table_perf, performance_model) = c.performance(a, altitude_ft)?;
    let start = plane.point(a.position, &c, "position")?;
    let route = c.route(a, start, plane, warnings)?;
    let vertical = c.vertical(&a.motion, altitude_ft)?;
    let air = c.air_state(a, route[0].point - start, wind.at_kt(altitude_ft), warnings)?;
    let exit_speed_kt = c.airspeed("exit_speed_kt", a.exit_speed_kt.unwrap_or(air.speed_kt))?;
    // The state is admissible whatever the table says: the envelope only bounds the orders.
    let perf = table_perf
        .widened_to(air.speed_kt)
        .widened_to(exit_speed_kt);
    let exit = route[route.len() - 1].point;
    let route_time_s = motion::route_time_s(
        start,
        &route,
        air.speed_kt,
        exit_speed_kt,
        &perf,
        wind.at_kt(altitude_ft),
    );
    let planned = execution::validate_planned(&c, &a.motion.planned, route.len())?;
    // The type's row (or its family's, its wake category's), whatever figures are given.
    let (_, row) = performance::resolve(type_code);
    let vertical_perf = performance::vertical_of(row.icao);
    let mut ac = Aircraft {
        callsign: callsign.to_string(),
        type_code: type_code.to_string(),
        perf,
        performance_model,
        start,
        speed_kt: air.speed_kt,
        heading_deg: air.heading_deg,
        on_heading: air.on_heading,
        route,
        exit,
        exit_speed_kt,
        vertical,
        requested_level_ft: vertical.cleared_ft,
        levels: Vec::new(),
        vertical_perf,
        fuel: AircraftFuel::Paper,
        order_weights: OrderWeights::default(),
        manoeuvrable: !a.motion.locked,
        planned,
        route_time_s,
        due_s: 0.0,
        due_requested: a.exit_by_s.is_some(),
        corridor: None,
    };
    let nominal_s = motion::nominal_time_s(&ac, wind.at_kt(altitude_ft));
    ac.due_s = c.due_s(a.exit_by_s, route_time_s, nominal_s)?;
    Ok(ac)
}

/// The paper's fuel model, as reported (source and model are the caller's).
fn paper_model() -> PerformanceModel {
    PerformanceModel {
        source: ModelSource::Type,
        model: String::new(),
        fuel_model: FuelModel::Paper,
        fuel_source: performance::PAPER_FUEL_SOURCE.to_string(),
        mass_kg: None,
        mass_given: false,
    }
}

/// The aircraft-level checks.
impl Checker {
    /// The callsign, when it is well formed and not taken by an earlier aircraft. The edge
    /// trims it (once, so that every later use sees the same one): here a blank is an error.
    fn callsign<'s>(&self, callsign: &'s str, earlier: &[Aircraft]) -> Result<&'s str, ModelError> {
        if callsign.is_empty() {
            return Err(self.err("callsign", "must not be empty"));
        }
        if callsign.len() > MAX_CALLSIGN_LEN
            || !callsign.chars().all(|ch| ch.is_ascii_alphanumeric())
        {
            return Err(self.err(
                "callsign",
                format!("must be 1 to {MAX_CALLSIGN_LEN} letters or digits"),
            ));
        }
        if let Some(other) = earlier.iter().position(|o| o.callsign == callsign) {
            return Err(self.err(
                "callsign",
                format!("duplicates the callsign of aircraft {other}"),
            ));
        }
        Ok(callsign)
    }

    /// An ICAO Doc 8643 type designator: 2 to 4 capital letters or digits (`ZZZZ` for a
    /// type that has none is one).
    fn type_designator<'s>(&self, raw: &'s str) -> Result<&'s str, ModelError> {
        let well_formed = (2..=4).contains(&raw.len())
            && raw
                .chars()
                .all(|ch| ch.is_ascii_uppercase() || ch.is_ascii_digit());
        if !well_formed {
            return Err(self.err(
                "type",
                "must be an ICAO Doc 8643 type designator: 2 to 4 capital letters or digits \
                 (A320, B738, ZZZZ for a type without one)",
            ));
        }
        Ok(raw)
    }

    /// The performance given explicitly, or else the model the type resolves to (its row,
    /// its family's or its wake category's: never an error), with the speed envelope of the
    /// aircraft's level.
    fn performance(
        &self,
        a: &AircraftSpec,
        altitude_ft: f64,
    ) -> Result<(Performance, PerformanceModel), ModelError> {
        let type_code = a.type_code.clone();
        if let Some(p) = &a.performance {
            if let Some((field, reason)) = p.invalid_field() {
                return Err(self.err(format!("performance/{field}"), reason));
            }
            let model = PerformanceModel {
                source: ModelSource::Request,
                model: type_code,
                ..paper_model()
            };
            return Ok((*p, model));
        }
        let (source, rec) = performance::resolve(&type_code);
        let model = PerformanceModel {
            source,
            model: rec.icao.to_string(),
            ..paper_model()
        };
        Ok((rec.performance_at(altitude_ft), model))
    }

    /// How the fuel is costed: the type's table at its mass (`mass_kg`, checked against the
    /// table's OEW to MTOW, or the reference mass), unless the configuration asks for the
    /// paper's model. Figures given in the request set the envelope and the accelerations
    /// either way; their `cruise_fuel_kg_per_s` is the paper's model's only. Records the
    /// choice in `model`.
    fn fuel(
        &self,
        a: &AircraftSpec,
        fuel_model: FuelModel,
        model: &mut PerformanceModel,
    ) -> Result<AircraftFuel, ModelError> {
        let (_, row) = performance::resolve(&a.type_code);
        let table = fuel::table(row.icao);
        if let (Some(mass_kg), Some(t)) = (a.mass_kg, table) {
            self.finite("mass_kg", mass_kg)?;
            if mass_kg < t.oew_kg || mass_kg > t.mtow_kg {
                return Err(self.err(
                    "mass_kg",
                    format!(
                        "{mass_kg} kg is outside the {} table's empty to maximum take-off mass, \
                         [{}, {}] kg",
                        t.row, t.oew_kg, t.mtow_kg
                    ),
                ));
            }
        }
        let table = table.filter(|_| fuel_model == FuelModel::Tables);
        let Some(t) = table else {
            *model = PerformanceModel {
                source: model.source,
                model: std::mem::take(&mut model.model),
                ..paper_model()
            };
            return Ok(AircraftFuel::Paper);
        };
        let mass_kg = a.mass_kg.unwrap_or_else(|| t.reference_mass_kg());
        model.fuel_model = FuelModel::Tables;
        model.fuel_source = t.note.clone();
        model.mass_kg = Some(mass_kg);
        model.mass_given = a.mass_kg.is_some();
        Ok(AircraftFuel::Table(std::sync::Arc::new(t.at_mass(mass_kg))))
    }

    /// A true airspeed an aircraft can physically have: positive, subsonic.
    fn airspeed(&self, field: &str, v_kt: f64) -> Result<f64, ModelError> {
        self.finite(field, v_kt)?;
        if v_kt <= 0.0 {
            return Err(self.err(
                field,
                format!("{v_kt} kt: a true airspeed must be positive"),
            ));
        }
        if v_kt > MAX_TAS_KT {
            return Err(self.err(
                field,
                format!("{v_kt} kt is above {MAX_TAS_KT} kt, faster than any subsonic aircraft flies (is it in km/h?)"),
            ));
        }
        Ok(v_kt)
    }

    /// The latest time at the exit: the requested one when it leaves time for the flight
    /// along the route, else the default share of slack over the nominal flight (which, for
    /// an aircraft on a heading, holds it through the resolution period first).
    fn due_s(
        &self,
        exit_by_s: Option<f64>,
        route_s: f64,
        nominal_s: f64,
    ) -> Result<f64, ModelError> {
        match exit_by_s {
            Some(due) => {
                self.range("exit_by_s", due, 1.0, MAX_DUE_S, "s")?;
                if due < route_s {
                    return Err(self.err(
                        "exit_by_s",
                        format!("{due} s is earlier than the flight along the route, which arrives at {route_s:.0} s"),
                    ));
                }
                Ok(due)
            }
            None => {
                if route_s > MAX_DUE_S {
                    return Err(self.err(
                        "exit",
                        format!("is {route_s:.0} s away; at most {MAX_DUE_S} s"),
                    ));
                }
                Ok(route_s.max(nominal_s) * DEFAULT_DUE_FACTOR)
            }
        }
    }
}

/// Validates forbidden zone `index` against the (valid) aircraft.
fn validate_zone(
    index: usize,
    z: &ZoneSpec,
    aircraft: &[Aircraft],
    plane: &ToPlane,
) -> Result<ForbiddenZone, ModelError> {
    let c = Checker {
        location: Location::Zone { index },
    };
    if z.name.trim().is_empty() {
        return Err(c.err("name", "must not be empty"));
    }
    if z.name.chars().count() > MAX_ZONE_NAME_CHARS {
        return Err(c.err(
            "name",
            format!("must be at most {MAX_ZONE_NAME_CHARS} characters"),
        ));
    }
    if z.polygon.len() < 3 {
        return Err(c.err("polygon", "needs at least 3 vertices"));
    }
    if z.polygon.len() > 256 {
        return Err(c.err("polygon", "has more than 256 vertices"));
    }
    let polygon = z
        .polygon
        .iter()
        .enumerate()
        .map(|(k, p)| plane.point(*p, &c, &format!("polygon/{k}")))
        .collect::<Result<Vec<_>, _>>()?;
    c.polygon_shape(&polygon)?;
    let floor_ft = match z.floor_ft {
        Some(f) => c.range("floor_ft", f, MIN_ALTITUDE_FT, MAX_ALTITUDE_FT, "ft")?,
        None => f64::NEG_INFINITY,
    };
    let ceiling_ft = match z.ceiling_ft {
        Some(f) => c.range("ceiling_ft", f, MIN_ALTITUDE_FT, MAX_ALTITUDE_FT, "ft")?,
        None => f64::INFINITY,
    };
    if floor_ft >= ceiling_ft {
        return Err(c.err("ceiling_ft", "must be above floor_ft"));
    }
    c.clear_of_aircraft(&polygon, (floor_ft, ceiling_ft), aircraft)?;
    Ok(ForbiddenZone {
        name: z.name.trim().to_string(),
        polygon,
        floor_ft,
        ceiling_ft,
    })
}

/// The zone-level checks.
impl Checker {
    /// A simple polygon with an area.
    fn polygon_shape(&self, polygon: &[PointNm]) -> Result<(), ModelError> {
        if geometry::polygon_self_intersects(polygon) {
            return Err(self.err("polygon", "intersects itself"));
        }
        // Twice the signed area (shoelace formula).
        let area2: f64 = (0..polygon.len())
            .map(|k| {
                polygon[k]
                    .coords
                    .perp(&polygon[(k + 1) % polygon.len()].coords)
            })
            .sum();
        if area2.abs() < 1e-9 {
            return Err(self.err("polygon", "has no area"));
        }
        Ok(())
    }

    /// No aircraft may start inside a zone, or end inside it at every level it may fly: no
    /// trajectory could be legal. A zone with a vertical extent (`floor_ft`..`ceiling_ft`)
    /// holds only the aircraft within it.
    fn clear_of_aircraft(
        &self,
        polygon: &[PointNm],
        (floor_ft, ceiling_ft): (f64, f64),
        aircraft: &[Aircraft],
    ) -> Result<(), ModelError> {
        let inside = |(lo, hi): (f64, f64)| lo >= floor_ft && hi <= ceiling_ft;
        for (ai, a) in aircraft.iter().enumerate() {
            let start_ft = a.vertical.altitude_ft;
            for (what, p, band) in [
                ("start", a.start, (start_ft, start_ft)),
                ("exit", a.exit, a.reachable_band_ft()),
            ] {
                if inside(band) && geometry::point_in_polygon(p, polygon) {
                    return Err(self.err(
                        "polygon",
                        format!("contains the {what} of aircraft {ai} ({})", a.callsign),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::instance::{FixedStatus, Instance, NoRunner};
    use crate::search::{Budget, Solver};
    use crate::trajectory::{Discretisation, OrderKind};

    pub fn plane(x: f64, y: f64) -> Position {
        Position::Plane(PointNm::new(x, y))
    }

    pub fn spec_aircraft(callsign: &str, from: (f64, f64), to: (f64, f64)) -> AircraftSpec {
        AircraftSpec {
            callsign: callsign.into(),
            type_code: "A320".into(),
            position: plane(from.0, from.1),
            altitude_ft: 35_000.0,
            speed_kt: Some(450.0),
            exit: plane(to.0, to.1),
            exit_speed_kt: None,
            exit_by_s: None,
            performance: None,
            mass_kg: None,
            motion: MotionSpec::default(),
        }
    }

    pub fn crossing_spec() -> ConflictSpec {
        ConflictSpec {
            aircraft: vec![
                spec_aircraft("AFR123", (-40.0, 0.0), (40.0, 0.0)),
                spec_aircraft("BAW456", (0.0, -40.0), (0.0, 40.0)),
            ],
            separation_nm: 5.0,
            vertical_separation_ft: 1000.0,
            forbidden_zones: vec![],
            wind: None,
            execution: ExecutionSpec::default(),
            levels: None,
            order_weights: OrderWeights::default(),
        }
    }

    fn pointer_of(spec: &ConflictSpec) -> String {
        Conflict::new(spec, &Limits::default())
            .expect_err("invalid")
            .pointer()
    }

    #[test]
    fn valid_crossing() {
        let c = Conflict::new(&crossing_spec(), &Limits::default()).expect("valid");
        assert_eq!(c.aircraft.len(), 2);
        assert!((c.aircraft[0].route_time_s - 640.0).abs() < 1e-6);
        assert!((c.aircraft[0].due_s - 800.0).abs() < 1e-6);
    }

    #[test]
    fn errors_name_the_field() {
        let mut s = crossing_spec();
        s.aircraft[1].speed_kt = Some(f64::NAN);
        assert_eq!(pointer_of(&s), "/aircraft/1/speed_kt");

        let mut s = crossing_spec();
        s.aircraft[1].callsign = "AFR123".into();
        assert_eq!(pointer_of(&s), "/aircraft/1/callsign");

        let mut s = crossing_spec();
        s.aircraft[0].exit = plane(-40.0, 0.5);
        assert_eq!(pointer_of(&s), "/aircraft/0/exit");

        let mut s = crossing_spec();
        s.aircraft[0].exit_by_s = Some(100.0);
        assert_eq!(pointer_of(&s), "/aircraft/0/exit_by_s");

        let mut s = crossing_spec();
        s.aircraft[0].position = Position::Geo(GeoPoint {
            lat_deg: 45.0,
            lon_deg: 1.0,
        });
        assert_eq!(pointer_of(&s), "/aircraft/0/exit");

        let mut s = crossing_spec();
        s.separation_nm = -1.0;
        assert_eq!(pointer_of(&s), "/separation_nm");

        let s = ConflictSpec {
            aircraft: (0..30)
                .map(|i| spec_aircraft(&format!("A{i}"), (-40.0, i as f64), (40.0, i as f64)))
                .collect(),
            ..crossing_spec()
        };
        assert_eq!(pointer_of(&s), "/aircraft");

        let mut s = crossing_spec();
        s.forbidden_zones.push(ZoneSpec {
            name: "R1".into(),
            polygon: vec![
                plane(0.0, 0.0),
                plane(5.0, 5.0),
                plane(5.0, 0.0),
                plane(0.0, 5.0),
            ],
            floor_ft: None,
            ceiling_ft: None,
        });
        assert_eq!(pointer_of(&s), "/forbidden_zones/0/polygon");
    }

    /// A zone over an aircraft's start is refused only when the aircraft is within its
    /// vertical extent: an airway above or below a restricted area is flown every day.
    #[test]
    fn a_zone_holds_only_the_aircraft_within_its_levels() {
        let with_zone = |floor_ft: Option<f64>, ceiling_ft: Option<f64>| {
            let mut s = crossing_spec();
            let Position::Plane(start) = s.aircraft[0].position else {
                panic!("a plane position");
            };
            s.forbidden_zones.push(ZoneSpec {
                name: "R1".into(),
                polygon: [(-2.0, -2.0), (2.0, -2.0), (2.0, 2.0), (-2.0, 2.0)]
                    .map(|(dx, dy)| plane(start.x + dx, start.y + dy))
                    .to_vec(),
                floor_ft,
                ceiling_ft,
            });
            s
        };
        // The crossing's aircraft 0 starts at FL350.
        assert_eq!(
            pointer_of(&with_zone(None, None)),
            "/forbidden_zones/0/polygon"
        );
        assert_eq!(
            pointer_of(&with_zone(Some(30_000.0), Some(36_000.0))),
            "/forbidden_zones/0/polygon"
        );
        for (floor, ceiling) in [(None, Some(30_000.0)), (Some(36_000.0), None)] {
            let c = Conflict::new(&with_zone(floor, ceiling), &Limits::default());
            assert!(c.is_ok(), "{floor:?}..{ceiling:?}: {c:?}");
        }
    }

    /// The crossing with aircraft 0 an A320 at `a320_kt` and aircraft 1 an E190 at `e190_kt`.
    fn fast_crossing(a320_kt: f64, e190_kt: f64) -> ConflictSpec {
        let mut s = crossing_spec();
        s.aircraft[0].speed_kt = Some(a320_kt);
        s.aircraft[1].type_code = "E190".into();
        s.aircraft[1].speed_kt = Some(e190_kt);
        s
    }

    #[test]
    fn the_motion_fields_are_checked_with_their_pointers() {
        let with = |f: &dyn Fn(&mut ConflictSpec)| {
            let mut s = crossing_spec();
            f(&mut s);
            pointer_of(&s)
        };
        type Edit<'a> = &'a dyn Fn(&mut ConflictSpec);
        let cases: [(Edit, &str); 9] = [
            (
                &|s| s.aircraft[0].motion.vertical_rate_fpm = Some(1_500.0),
                "/aircraft/0/cleared_level_ft",
            ),
            (
                &|s| {
                    s.aircraft[0].motion.vertical_rate_fpm = Some(-1_500.0);
                    s.aircraft[0].motion.cleared_level_ft = Some(37_000.0);
                },
                "/aircraft/0/vertical_rate_fpm",
            ),
            (
                &|s| s.aircraft[1].motion.vertical_rate_fpm = Some(9_000.0),
                "/aircraft/1/vertical_rate_fpm",
            ),
            (
                &|s| s.aircraft[1].motion.track_deg = Some(400.0),
                "/aircraft/1/track_deg",
            ),
            (
                &|s| {
                    s.aircraft[1].speed_kt = None;
                },
                "/aircraft/1/speed_kt",
            ),
            (
                &|s| s.aircraft[0].motion.exit_name = Some("TOO LONG NAME".into()),
                "/aircraft/0/exit/name",
            ),
            (
                &|s| {
                    s.wind = Some(WindSpecs::Uniform(WindSpec {
                        base_ft: None,
                        from_deg: 90.0,
                        speed_kt: 300.0,
                    }))
                },
                "/wind/speed_kt",
            ),
            (
                &|s| {
                    s.wind = Some(WindSpecs::Layers(vec![
                        WindSpec {
                            base_ft: Some(0.0),
                            from_deg: 90.0,
                            speed_kt: 30.0,
                        },
                        WindSpec {
                            base_ft: None,
                            from_deg: 90.0,
                            speed_kt: 30.0,
                        },
                    ]))
                },
                "/wind/1/base_ft",
            ),
            (
                &|s| {
                    s.aircraft[0].motion.route = vec![WaypointSpec {
                        name: Some("ABC".into()),
                        position: plane(2000.0, 0.0),
                    }]
                },
                "/aircraft/0/route/0/x_nm",
            ),
        ];
        for (f, want) in cases {
            assert_eq!(with(f), want);
        }
    }

    #[test]
    fn a_real_state_is_taken_as_it_is() {
        let mut s = crossing_spec();
        // ADS-B noise on the rate of a level aircraft, a track a degree off its course, and a
        // ground speed with a 60 kt tailwind.
        s.aircraft[0].motion.vertical_rate_fpm = Some(64.0);
        s.aircraft[0].motion.track_deg = Some(91.0);
        s.aircraft[0].speed_kt = None;
        s.aircraft[0].motion.ground_speed_kt = Some(510.0);
        s.aircraft[1].motion.ground_speed_kt = Some(300.0);
        s.wind = Some(WindSpecs::Uniform(WindSpec {
            base_ft: None,
            from_deg: 270.0,
            speed_kt: 60.0,
        }));
        let c = Conflict::new(&s, &Limits::default()).expect("valid");
        let a = &c.aircraft[0];
        assert!(a.vertical.is_level() && !a.on_heading);
        assert!((a.speed_kt - 450.0).abs() < 1.0, "{}", a.speed_kt);
        // Aircraft 1 flies north at 450 kt TAS in a west wind: about 446 kt over the ground,
        // not the 300 given, which is warned about.
        assert_eq!(c.warnings.len(), 1);
        assert_eq!(c.warnings[0].pointer(), "/aircraft/1/ground_speed_kt");
    }

    #[test]
    fn speeds_above_the_envelope_are_accepted_and_resolved() {
        // Real en-route traffic: both above 1.07 x cruise (A320 482 kt, E190 475 kt).
        let c = Conflict::new(&fast_crossing(491.0, 476.0), &Limits::default()).expect("valid");
        assert_eq!(c.aircraft[0].perf.max_speed_kt, 491.0);
        assert_eq!(c.aircraft[1].perf.max_speed_kt, 476.0);
        let b = Budget::unlimited();
        let inst = Instance::generate(&c, Discretisation::new(2, 1, 1), &b).expect("generates");
        let out = inst.solve(Solver::Exact, &b, 1, &NoRunner);
        assert_eq!(out.status, FixedStatus::Optimal);
        assert!(out.solution.is_some());
        // Speed reductions from the current speed are offered; no speed above it is.
        let sets = inst.sets();
        let speeds: Vec<(i16, f64)> = (0..sets[0].len())
            .flat_map(|k| sets[0].orders_of(k).to_vec())
            .filter_map(|o| match o.kind {
                OrderKind::Speed { pct, speed_kt } => Some((pct, speed_kt)),
                _ => None,
            })
            .collect();
        assert!(speeds.iter().any(|&(pct, _)| pct < 0), "{speeds:?}");
        assert!(speeds.iter().all(|&(_, v)| v <= 491.0), "{speeds:?}");
    }

    #[test]
    fn a_fast_exit_speed_is_accepted() {
        let mut s = crossing_spec();
        s.aircraft[0].exit_speed_kt = Some(495.0);
        let c = Conflict::new(&s, &Limits::default()).expect("valid");
        assert_eq!(c.aircraft[0].exit_speed_kt, 495.0);
        assert_eq!(c.aircraft[0].perf.max_speed_kt, 495.0);
    }

    #[test]
    fn only_the_physically_impossible_is_refused() {
        for (speed_kt, exit_speed_kt) in [(0.0, None), (-5.0, None), (800.0, None)] {
            let mut s = crossing_spec();
            s.aircraft[1].speed_kt = Some(speed_kt);
            s.aircraft[1].exit_speed_kt = exit_speed_kt;
            assert_eq!(pointer_of(&s), "/aircraft/1/speed_kt", "{speed_kt}");
        }
        for exit_speed_kt in [0.0, 701.0] {
            let mut s = crossing_spec();
            s.aircraft[0].exit_speed_kt = Some(exit_speed_kt);
            assert_eq!(
                pointer_of(&s),
                "/aircraft/0/exit_speed_kt",
                "{exit_speed_kt}"
            );
        }
        for altitude_ft in [70_000.0, -2_500.0] {
            let mut s = crossing_spec();
            s.aircraft[0].altitude_ft = altitude_ft;
            assert_eq!(pointer_of(&s), "/aircraft/0/altitude_ft", "{altitude_ft}");
        }
        let mut s = crossing_spec();
        s.aircraft[0].speed_kt = Some(700.0);
        s.aircraft[1].altitude_ft = -1_000.0;
        assert!(Conflict::new(&s, &Limits::default()).is_ok());
        let mut s = fast_crossing(450.0, 800.0);
        let e = Conflict::new(&s, &Limits::default()).expect_err("800 kt");
        assert!(e.reason.contains("700 kt"), "{e}");
        s.aircraft[1].speed_kt = Some(0.0);
        let e = Conflict::new(&s, &Limits::default()).expect_err("0 kt");
        assert!(e.reason.contains("positive"), "{e}");
    }

    /// Names and designators at their limits pass, one past them is refused at the field
    /// (issue 22): nothing is trimmed or cut here, the edge trims callsigns once.
    #[test]
    fn names_and_designators_have_limits() {
        type Edit<'a> = &'a dyn Fn(&mut ConflictSpec, &str);
        let cases: [(Edit, &str, &str, &str); 4] = [
            (
                &|s, v| s.aircraft[0].callsign = v.into(),
                "AFR1234567",
                "AFR12345678",
                "/aircraft/0/callsign",
            ),
            (
                &|s, v| s.aircraft[0].type_code = v.into(),
                "C172",
                "A3200",
                "/aircraft/0/type",
            ),
            (
                &|s, v| s.aircraft[1].motion.exit_name = Some(v.into()),
                "ABCDEFGHIJKL",
                "ABCDEFGHIJKLM",
                "/aircraft/1/exit/name",
            ),
            (
                &|s, v| {
                    s.forbidden_zones = vec![ZoneSpec {
                        name: v.into(),
                        polygon: vec![plane(50.0, 50.0), plane(60.0, 50.0), plane(55.0, 60.0)],
                        floor_ft: None,
                        ceiling_ft: None,
                    }]
                },
                &"R".repeat(MAX_ZONE_NAME_CHARS),
                &"R".repeat(MAX_ZONE_NAME_CHARS + 1),
                "/forbidden_zones/0/name",
            ),
        ];
        for (edit, good, bad, pointer) in cases {
            let mut s = crossing_spec();
            edit(&mut s, good);
            assert!(Conflict::new(&s, &Limits::default()).is_ok(), "{good}");
            edit(&mut s, bad);
            assert_eq!(pointer_of(&s), pointer, "{bad}");
        }
        for bad in ["", "A", "a320", " A320", "A32-", "ÀB"] {
            let mut s = crossing_spec();
            s.aircraft[0].type_code = bad.into();
            assert_eq!(pointer_of(&s), "/aircraft/0/type", "{bad:?}");
        }
        for bad in [" AFR1", "AFR1 ", "AF R1", ""] {
            let mut s = crossing_spec();
            s.aircraft[0].callsign = bad.into();
            assert_eq!(pointer_of(&s), "/aircraft/0/callsign", "{bad:?}");
        }
    }

    #[test]
    fn every_type_gets_a_model_and_says_which() {
        let mut s = crossing_spec();
        s.aircraft
            .push(spec_aircraft("C3", (-40.0, 10.0), (40.0, 10.0)));
        s.aircraft
            .push(spec_aircraft("C4", (-40.0, 20.0), (40.0, 20.0)));
        s.aircraft[1].type_code = "E75L".into();
        s.aircraft[2].type_code = "XXXX".into();
        s.aircraft[3].performance = performance::lookup("A320").map(|r| r.performance());
        let c = Conflict::new(&s, &Limits::default()).expect("valid");
        let got: Vec<(ModelSource, &str)> = c
            .aircraft
            .iter()
            .map(|a| {
                (
                    a.performance_model.source,
                    a.performance_model.model.as_str(),
                )
            })
            .collect();
        assert_eq!(
            got,
            [
                (ModelSource::Type, "A320"),
                (ModelSource::Family, "E170"),
                (ModelSource::Fallback, "A320"),
                (ModelSource::Request, "A320"),
            ]
        );
    }

    #[test]
    fn geo_positions_are_projected() {
        let mut s = crossing_spec();
        for a in &mut s.aircraft {
            a.position = Position::Geo(GeoPoint {
                lat_deg: 45.0,
                lon_deg: 0.0,
            });
            a.exit = Position::Geo(GeoPoint {
                lat_deg: 45.0,
                lon_deg: 2.0,
            });
        }
        s.aircraft[1].position = Position::Geo(GeoPoint {
            lat_deg: 44.5,
            lon_deg: 1.0,
        });
        s.aircraft[1].exit = Position::Geo(GeoPoint {
            lat_deg: 45.5,
            lon_deg: 1.0,
        });
        let c = Conflict::new(&s, &Limits::default()).expect("valid");
        assert!(c.projection.is_some());
        assert!(((c.aircraft[1].exit - c.aircraft[1].start).norm() - 60.0).abs() < 0.5);
    }

    #[test]
    fn vertical_separation() {
        let mut s = crossing_spec();
        s.aircraft[1].altitude_ft = 36_000.0;
        let c = Conflict::new(&s, &Limits::default()).expect("valid");
        assert!(c.vertically_separated(0, 1));
    }
}
