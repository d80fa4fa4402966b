//! The wire format of `api/openapi.yaml`: request documents and event payloads, shared by the
//! service and the offline `solve` command. The wire is not the model: requests are parsed
//! here (every error with the JSON pointer of its field) and converted into the core's
//! [`ConflictSpec`], whose validation gives the semantic errors; core results are turned into
//! event payloads here.

use lumberjack_core::anytime::{DriverStop, Improvement, Phase, Progress, RungBound};
use lumberjack_core::geometry::{GeoPoint, PointNm};
use lumberjack_core::model::{
    AircraftSpec, Conflict, ConflictSpec, Limits, ModelSource, Performance, PerformanceModel,
    Position, ZoneSpec,
};
use lumberjack_core::search::StopReason;
use lumberjack_core::trajectory::{Discretisation, OrderKind};
use serde::{Deserialize, Serialize};

/// A request problem: where, and why.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FieldError {
    /// RFC 6901 pointer into the request document.
    pub pointer: String,
    pub reason: String,
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.pointer, self.reason)
    }
}

/// Why a request document was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    /// Not JSON at all, or not UTF-8 (HTTP 400).
    #[error("malformed JSON: {0}")]
    Syntax(FieldError),
    /// JSON, but not a conflict document: wrong type, missing or unknown field (HTTP 422).
    #[error("invalid conflict: {0}")]
    Shape(FieldError),
    /// A conflict document that cannot be flown (HTTP 422).
    #[error("invalid conflict: {0}")]
    Semantic(FieldError),
}

impl RequestError {
    pub fn field(&self) -> &FieldError {
        match self {
            RequestError::Syntax(f) | RequestError::Shape(f) | RequestError::Semantic(f) => f,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PositionRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_nm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_nm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PerformanceRequest {
    pub min_speed_kt: f64,
    pub max_speed_kt: f64,
    pub cruise_speed_kt: f64,
    pub accel_kt_per_s: f64,
    pub decel_kt_per_s: f64,
    pub cruise_fuel_kg_per_s: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AircraftRequest {
    pub callsign: String,
    #[serde(rename = "type")]
    pub type_code: String,
    pub position: PositionRequest,
    pub altitude_ft: f64,
    pub speed_kt: f64,
    pub exit: PositionRequest,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_speed_kt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_by_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub performance: Option<PerformanceRequest>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneRequest {
    #[serde(default)]
    pub name: Option<String>,
    pub polygon: Vec<PositionRequest>,
}

impl From<PerformanceRequest> for Performance {
    fn from(p: PerformanceRequest) -> Self {
        Performance {
            min_speed_kt: p.min_speed_kt,
            max_speed_kt: p.max_speed_kt,
            cruise_speed_kt: p.cruise_speed_kt,
            accel_kt_per_s: p.accel_kt_per_s,
            decel_kt_per_s: p.decel_kt_per_s,
            cruise_fuel_kg_per_s: p.cruise_fuel_kg_per_s,
        }
    }
}

impl From<Performance> for PerformanceRequest {
    fn from(p: Performance) -> Self {
        PerformanceRequest {
            min_speed_kt: p.min_speed_kt,
            max_speed_kt: p.max_speed_kt,
            cruise_speed_kt: p.cruise_speed_kt,
            accel_kt_per_s: p.accel_kt_per_s,
            decel_kt_per_s: p.decel_kt_per_s,
            cruise_fuel_kg_per_s: p.cruise_fuel_kg_per_s,
        }
    }
}

/// `POST /v1/conflicts` body.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ConflictRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub separation_nm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertical_separation_ft: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deadline_s: Option<f64>,
    pub aircraft: Vec<AircraftRequest>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub forbidden_zones: Vec<ZoneRequest>,
}

/// Default and largest deadline of a solve.
pub const DEFAULT_DEADLINE_S: f64 = 20.0;

/// Parses a request body. Syntax errors point at the line and column; shape errors at the
/// field.
pub fn parse_conflict(body: &[u8]) -> Result<ConflictRequest, RequestError> {
    let text = std::str::from_utf8(body).map_err(|e| {
        RequestError::Syntax(FieldError {
            pointer: String::new(),
            reason: format!(
                "body is not UTF-8 (invalid byte at offset {})",
                e.valid_up_to()
            ),
        })
    })?;
    let mut de = serde_json::Deserializer::from_str(text);
    // Deep nesting is refused by serde_json's recursion limit (128) as a syntax error.
    let parsed: Result<ConflictRequest, _> = serde_path_to_error::deserialize(&mut de);
    let req = parsed.map_err(|e| {
        let pointer = pointer_of(e.path());
        let inner = e.into_inner();
        let field = FieldError {
            pointer,
            reason: inner.to_string(),
        };
        if inner.is_syntax() || inner.is_eof() {
            RequestError::Syntax(field)
        } else {
            RequestError::Shape(field)
        }
    })?;
    de.end().map_err(|e| {
        RequestError::Syntax(FieldError {
            pointer: String::new(),
            reason: e.to_string(),
        })
    })?;
    Ok(req)
}

/// A request body to its document, its deadline and its validated conflict: the whole check
/// of `POST /v1/conflicts` short of admission, and what the fuzz target (`fuzz/`) runs.
///
/// A body is refused as not being JSON (400) whenever it is not, even when the parser met a
/// shape error first: a streaming parser reports the first problem it meets, so an unknown
/// field followed by garbage would otherwise be called JSON that is not a conflict (422).
/// The second look skips values without building them, iteratively (serde_json's
/// `IgnoredAny`), so deep nesting costs no stack.
pub fn parse_request(
    bytes: &[u8],
    max_deadline_s: f64,
    limits: &Limits,
) -> Result<(ConflictRequest, f64, Conflict), RequestError> {
    let req = parse_conflict(bytes).map_err(|e| match e {
        RequestError::Shape(_) => not_json(bytes).unwrap_or(e),
        other => other,
    })?;
    let deadline_s = req.deadline_s(max_deadline_s)?;
    let conflict = req.to_conflict(limits)?;
    Ok((req, deadline_s, conflict))
}

/// The syntax error of a body that is not one JSON document, if it is not.
fn not_json(bytes: &[u8]) -> Option<RequestError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let checked = serde::de::IgnoredAny::deserialize(&mut de).and_then(|_| de.end());
    checked.err().map(|e| {
        RequestError::Syntax(FieldError {
            pointer: String::new(),
            reason: e.to_string(),
        })
    })
}

fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("/{index}")),
            Segment::Map { key } => out.push_str(&format!("/{}", escape(key))),
            Segment::Enum { variant } => out.push_str(&format!("/{}", escape(variant))),
            Segment::Unknown => {}
        }
    }
    out
}

fn escape(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

fn position(p: &PositionRequest, pointer: String) -> Result<Position, RequestError> {
    match (p.x_nm, p.y_nm, p.lat_deg, p.lon_deg) {
        (Some(x), Some(y), None, None) => Ok(Position::Plane(PointNm::new(x, y))),
        (None, None, Some(lat), Some(lon)) => Ok(Position::Geo(GeoPoint {
            lat_deg: lat,
            lon_deg: lon,
        })),
        _ => Err(RequestError::Shape(FieldError {
            pointer,
            reason: "a position is either {x_nm, y_nm} or {lat_deg, lon_deg}".into(),
        })),
    }
}

impl ConflictRequest {
    /// The deadline this request asks for, checked against the configured maximum.
    pub fn deadline_s(&self, max_s: f64) -> Result<f64, RequestError> {
        let d = self.deadline_s.unwrap_or(DEFAULT_DEADLINE_S.min(max_s));
        if !d.is_finite() || d <= 0.0 || d > max_s {
            return Err(RequestError::Semantic(FieldError {
                pointer: "/deadline_s".into(),
                reason: format!("must be in (0, {max_s}] s"),
            }));
        }
        Ok(d)
    }

    pub fn to_spec(&self) -> Result<ConflictSpec, RequestError> {
        let mut aircraft = Vec::with_capacity(self.aircraft.len());
        for (i, a) in self.aircraft.iter().enumerate() {
            aircraft.push(AircraftSpec {
                callsign: a.callsign.clone(),
                type_code: a.type_code.clone(),
                position: position(&a.position, format!("/aircraft/{i}/position"))?,
                altitude_ft: a.altitude_ft,
                speed_kt: a.speed_kt,
                exit: position(&a.exit, format!("/aircraft/{i}/exit"))?,
                exit_speed_kt: a.exit_speed_kt,
                exit_by_s: a.exit_by_s,
                performance: a.performance.map(Performance::from),
            });
        }
        let mut zones = Vec::with_capacity(self.forbidden_zones.len());
        for (z, zone) in self.forbidden_zones.iter().enumerate() {
            let polygon = zone
                .polygon
                .iter()
                .enumerate()
                .map(|(k, p)| position(p, format!("/forbidden_zones/{z}/polygon/{k}")))
                .collect::<Result<Vec<_>, _>>()?;
            zones.push(ZoneSpec {
                name: zone.name.clone().unwrap_or_else(|| format!("zone {z}")),
                polygon,
            });
        }
        Ok(ConflictSpec {
            aircraft,
            separation_nm: self
                .separation_nm
                .unwrap_or(ConflictSpec::DEFAULT_SEPARATION_NM),
            vertical_separation_ft: self
                .vertical_separation_ft
                .unwrap_or(ConflictSpec::DEFAULT_VERTICAL_SEPARATION_FT),
            forbidden_zones: zones,
        })
    }

    /// Converts and validates.
    pub fn to_conflict(&self, limits: &Limits) -> Result<Conflict, RequestError> {
        let spec = self.to_spec()?;
        Conflict::new(&spec, limits).map_err(|e| {
            RequestError::Semantic(FieldError {
                pointer: e.pointer(),
                reason: e.reason.clone(),
            })
        })
    }

    /// The request document of a core conflict spec (for examples and benchmarks).
    pub fn from_spec(spec: &ConflictSpec) -> Self {
        let pos = |p: Position| match p {
            Position::Plane(v) => PositionRequest {
                x_nm: Some(v.x),
                y_nm: Some(v.y),
                lat_deg: None,
                lon_deg: None,
            },
            Position::Geo(g) => PositionRequest {
                x_nm: None,
                y_nm: None,
                lat_deg: Some(g.lat_deg),
                lon_deg: Some(g.lon_deg),
            },
        };
        ConflictRequest {
            separation_nm: Some(spec.separation_nm),
            vertical_separation_ft: Some(spec.vertical_separation_ft),
            deadline_s: None,
            aircraft: spec
                .aircraft
                .iter()
                .map(|a| AircraftRequest {
                    callsign: a.callsign.clone(),
                    type_code: a.type_code.clone(),
                    position: pos(a.position),
                    altitude_ft: a.altitude_ft,
                    speed_kt: a.speed_kt,
                    exit: pos(a.exit),
                    exit_speed_kt: a.exit_speed_kt,
                    exit_by_s: a.exit_by_s,
                    performance: a.performance.map(PerformanceRequest::from),
                })
                .collect(),
            forbidden_zones: spec
                .forbidden_zones
                .iter()
                .map(|z| ZoneRequest {
                    name: Some(z.name.clone()),
                    polygon: z.polygon.iter().map(|p| pos(*p)).collect(),
                })
                .collect(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct DiscretisationDto {
    pub segments: u8,
    pub max_orders: u8,
    pub granularity: u8,
}

impl From<Discretisation> for DiscretisationDto {
    fn from(d: Discretisation) -> Self {
        Self {
            segments: d.segments,
            max_orders: d.max_orders,
            granularity: d.granularity,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OrderDto {
    pub t_s: f64,
    pub kind: &'static str,
    pub turn_direction: Option<&'static str>,
    pub turn_deg: Option<f64>,
    pub heading_deg: Option<f64>,
    pub speed_kt: Option<f64>,
    pub speed_change_pct: Option<f64>,
    pub text: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajectoryPointDto {
    pub t_s: f64,
    pub x_nm: f64,
    pub y_nm: f64,
    pub speed_kt: f64,
    pub heading_deg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
}

/// Which performance model an aircraft was flown with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerformanceModelDto {
    pub source: ModelSourceName,
    /// The table row's designator, or the requested type when the request gave the figures.
    pub model: String,
}

impl From<&PerformanceModel> for PerformanceModelDto {
    fn from(m: &PerformanceModel) -> Self {
        Self {
            source: m.source.into(),
            model: m.model.clone(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AircraftAdvisoryDto {
    pub callsign: String,
    pub performance_model: PerformanceModelDto,
    pub fuel_kg: f64,
    pub extra_fuel_kg: f64,
    /// Time at the exit; the last trajectory point is there.
    pub exit_t_s: f64,
    pub orders: Vec<OrderDto>,
    pub trajectory: Vec<TrajectoryPointDto>,
}

/// Data of the `advisory` event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdvisoryDto {
    pub seq: u64,
    pub elapsed_ms: u64,
    pub solver: &'static str,
    pub discretisation: DiscretisationDto,
    pub proven_optimal: bool,
    /// Integer cost in grams, as used by every solver and the `.wcsp` export.
    pub cost_g: i64,
    pub total_fuel_kg: f64,
    pub extra_fuel_kg: f64,
    pub min_separation_nm: Option<f64>,
    pub aircraft: Vec<AircraftAdvisoryDto>,
}

fn order_dto(kind: &OrderKind, t_s: f64, text: String) -> OrderDto {
    let side = |d: i16| Some(if d < 0 { "left" } else { "right" });
    let base = OrderDto {
        t_s,
        kind: "",
        turn_direction: None,
        turn_deg: None,
        heading_deg: None,
        speed_kt: None,
        speed_change_pct: None,
        text,
    };
    match *kind {
        OrderKind::Turn {
            turn_deg,
            heading_deg,
        } => OrderDto {
            kind: "turn",
            turn_direction: side(turn_deg),
            turn_deg: Some(f64::from(turn_deg.unsigned_abs())),
            heading_deg: Some(heading_deg),
            ..base
        },
        OrderKind::Speed { pct, speed_kt } => OrderDto {
            kind: "speed",
            speed_kt: Some(speed_kt),
            speed_change_pct: Some(f64::from(pct)),
            ..base
        },
        OrderKind::TurnAndSpeed {
            turn_deg,
            heading_deg,
            pct,
            speed_kt,
        } => OrderDto {
            kind: "turn_and_speed",
            turn_direction: side(turn_deg),
            turn_deg: Some(f64::from(turn_deg.unsigned_abs())),
            heading_deg: Some(heading_deg),
            speed_kt: Some(speed_kt),
            speed_change_pct: Some(f64::from(pct)),
            ..base
        },
        OrderKind::DirectToExit {
            heading_deg,
            speed_kt,
        } => OrderDto {
            kind: "direct_to_exit",
            heading_deg: Some(heading_deg),
            speed_kt: Some(speed_kt),
            ..base
        },
    }
}

impl AdvisoryDto {
    /// The wire form of an improvement, not yet stamped: `seq` and `elapsed_ms` are 0 until
    /// the event log sends it (the core stamps neither; the log is the one place that does).
    pub fn from_improvement(imp: &Improvement) -> Self {
        let a = &imp.advisory;
        AdvisoryDto {
            seq: 0,
            elapsed_ms: 0,
            solver: imp.producer.name(),
            discretisation: imp.discretisation.into(),
            proven_optimal: imp.proven_optimal,
            cost_g: imp.cost_g,
            total_fuel_kg: a.total_fuel_kg,
            extra_fuel_kg: a.extra_fuel_kg,
            min_separation_nm: a.min_separation_nm,
            aircraft: a
                .aircraft
                .iter()
                .map(|ac| AircraftAdvisoryDto {
                    callsign: ac.callsign.clone(),
                    performance_model: (&ac.performance_model).into(),
                    fuel_kg: ac.fuel_kg,
                    extra_fuel_kg: ac.extra_fuel_kg,
                    exit_t_s: ac.exit_t_s,
                    orders: ac
                        .orders
                        .iter()
                        .map(|o| order_dto(&o.order.kind, o.order.t_s, o.text.clone()))
                        .collect(),
                    trajectory: ac
                        .trajectory
                        .iter()
                        .map(|b| TrajectoryPointDto {
                            t_s: b.t_s,
                            x_nm: b.position.x,
                            y_nm: b.position.y,
                            speed_kt: b.speed_kt,
                            heading_deg: b.heading_deg,
                            lat_deg: b.geo.map(|g| g.lat_deg),
                            lon_deg: b.geo.map(|g| g.lon_deg),
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

/// A closed set of names on the wire: the enum, its [`ALL`](DoneReason::ALL) list and the
/// name of each variant (its serde name and its `as_str`) are written once, here, so that
/// they cannot drift apart; `tests/openapi_contract.rs` holds each `ALL` against the `enum:`
/// of `api/openapi.yaml`.
macro_rules! wire_names {
    (
        $(#[$meta:meta])*
        pub enum $name:ident { $($(#[$vmeta:meta])* $variant:ident => $wire:literal,)+ }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
        pub enum $name {
            $($(#[$vmeta])* #[serde(rename = $wire)] $variant,)+
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant,)+];

            /// The wire name (the same as serde's).
            pub fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $wire,)+
                }
            }
        }
    };
}

wire_names! {
    /// How a solve ended: the `reason` of the `done` event, and the `reason` label of
    /// `lumberjack_solves_total`.
    pub enum DoneReason {
        /// The deadline was reached (or, offline, the step budget ran out).
        Deadline => "deadline",
        /// Every discretisation of the ladder was searched.
        Exhausted => "exhausted",
        /// DELETE, or the client of a POST stream went away.
        Cancelled => "cancelled",
        /// No discretisation has a solution.
        NoSolution => "no_solution",
        /// The service was stopping and cut the search short.
        Shutdown => "shutdown",
        /// The search failed (panicked); an `error` event came first.
        Error => "error",
    }
}

/// The one mapping from the driver's stop. A step budget exists only offline (`lumberjack
/// solve`, `bench`; the service never sets one): running out of it is running out of the
/// time the caller gave, so it reads as a deadline.
impl From<DriverStop> for DoneReason {
    fn from(stop: DriverStop) -> Self {
        match stop {
            DriverStop::Deadline | DriverStop::Steps => DoneReason::Deadline,
            DriverStop::Exhausted => DoneReason::Exhausted,
            DriverStop::Cancelled => DoneReason::Cancelled,
            DriverStop::NoSolution => DoneReason::NoSolution,
        }
    }
}

wire_names! {
    /// What happened to a discretisation: the `phase` of the `progress` event.
    pub enum ProgressPhase {
        Started => "started",
        /// The discretisation's lower bound is known (`bound`); its search goes on.
        Bounded => "bounded",
        Finished => "finished",
        /// Given up before it was searched through; `reason` says why.
        Abandoned => "abandoned",
    }
}

wire_names! {
    /// Why a discretisation was abandoned: the `reason` of an `abandoned` progress event.
    pub enum AbandonReason {
        Deadline => "deadline",
        Cancelled => "cancelled",
        /// Its rows or heap would have exceeded the memory budget.
        Memory => "memory",
        /// The step budget ran out: only offline (`lumberjack solve`, `bench`), as the
        /// service never sets a step budget.
        Steps => "steps",
    }
}

/// The one mapping from the search's stop.
impl From<StopReason> for AbandonReason {
    fn from(stop: StopReason) -> Self {
        match stop {
            StopReason::Deadline => AbandonReason::Deadline,
            StopReason::Cancelled => AbandonReason::Cancelled,
            StopReason::Memory => AbandonReason::Memory,
            StopReason::Steps => AbandonReason::Steps,
        }
    }
}

wire_names! {
    /// Where an aircraft's performance figures come from: the `source` of its
    /// `performance_model`.
    pub enum ModelSourceName {
        /// The designator's own row of the type table.
        Type => "type",
        /// The row of the designator's family (a B39M flies as the B739).
        Family => "family",
        /// The row of the designator's wake category (medium when unknown).
        Fallback => "fallback",
        /// The request gave the figures.
        Request => "request",
    }
}

/// The one mapping from the core's model source.
impl From<ModelSource> for ModelSourceName {
    fn from(source: ModelSource) -> Self {
        match source {
            ModelSource::Type => ModelSourceName::Type,
            ModelSource::Family => ModelSourceName::Family,
            ModelSource::Fallback => ModelSourceName::Fallback,
            ModelSource::Request => ModelSourceName::Request,
        }
    }
}

/// Data of the `progress` event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProgressDto {
    pub phase: ProgressPhase,
    pub discretisation: DiscretisationDto,
    /// Since the request's arrival; stamped by the service's event log, which is the one
    /// clock of the wire (the core reads none), 0 until then.
    pub elapsed_ms: u64,
    pub trajectories: Vec<usize>,
    pub nodes: u64,
    pub compat_checks: u64,
    pub improved: bool,
    /// Set exactly when `phase` is `abandoned`.
    pub reason: Option<AbandonReason>,
    /// On `bounded` and `finished`: how good the best answer is against this discretisation.
    pub bound: Option<RungBoundDto>,
}

/// A lower bound of one discretisation's optimum against the best answer: the `bound` of a
/// `progress` event and of `GET /v1/conflicts/{id}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RungBoundDto {
    pub discretisation: DiscretisationDto,
    /// No answer within the discretisation costs less (grams, as `cost_g`); at most
    /// `best_cost_g`.
    pub lower_bound_g: i64,
    /// Every aircraft's cheapest trajectory in the discretisation, summed.
    pub floor_g: i64,
    /// The best answer's `cost_g` the gap is measured against; null before any answer.
    pub best_cost_g: Option<i64>,
    /// `best_cost_g - lower_bound_g`, never negative.
    pub gap_g: Option<i64>,
    /// `gap_g` as a fraction of `best_cost_g - floor_g`, in [0, 1]: 0 is proven optimal
    /// within the discretisation.
    pub gap: Option<f64>,
}

impl RungBoundDto {
    fn new(discretisation: DiscretisationDto, b: RungBound) -> Self {
        RungBoundDto {
            discretisation,
            lower_bound_g: b.lower_bound_g,
            floor_g: b.floor_g,
            best_cost_g: b.best_cost_g,
            gap_g: b.gap_g(),
            gap: b.gap(),
        }
    }

    /// The same bound against a newer best answer (`GET` shows the gap of the latest).
    pub fn with_best(&self, best_cost_g: i64) -> Self {
        let b = RungBound::new(self.lower_bound_g, self.floor_g, self.best_cost_g)
            .with_best(best_cost_g);
        Self::new(self.discretisation, b)
    }
}

impl From<&Progress> for ProgressDto {
    fn from(p: &Progress) -> Self {
        let (phase, reason) = match p.phase {
            Phase::Started => (ProgressPhase::Started, None),
            Phase::Bounded => (ProgressPhase::Bounded, None),
            Phase::Finished => (ProgressPhase::Finished, None),
            Phase::Abandoned(r) => (ProgressPhase::Abandoned, Some(r.into())),
        };
        ProgressDto {
            phase,
            discretisation: p.discretisation.into(),
            // Stamped by the event log, the one place that reads the time.
            elapsed_ms: 0,
            trajectories: p.trajectories.clone(),
            nodes: p.stats.nodes,
            compat_checks: p.stats.compat_checks,
            improved: p.improved,
            reason,
            bound: p
                .bound
                .map(|b| RungBoundDto::new(p.discretisation.into(), b)),
        }
    }
}

/// Data of the `done` event.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct DoneDto {
    pub reason: DoneReason,
    pub elapsed_ms: u64,
    pub advisories: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    const CROSSING: &str = r#"{"aircraft": [
        {"callsign": "AFR123", "type": "A320", "position": {"x_nm": -40, "y_nm": 0},
         "altitude_ft": 35000, "speed_kt": 450, "exit": {"x_nm": 40, "y_nm": 0}},
        {"callsign": "BAW456", "type": "B738", "position": {"x_nm": 0, "y_nm": -40},
         "altitude_ft": 35000, "speed_kt": 440, "exit": {"x_nm": 0, "y_nm": 40}}]}"#;

    fn err(body: &str) -> RequestError {
        parse_conflict(body.as_bytes())
            .and_then(|r| r.to_conflict(&Limits::default()))
            .expect_err("invalid")
    }

    #[test]
    fn parses_and_validates() {
        let req = parse_conflict(CROSSING.as_bytes()).expect("parses");
        let c = req.to_conflict(&Limits::default()).expect("valid");
        assert_eq!(c.aircraft.len(), 2);
        assert_eq!(req.deadline_s(20.0), Ok(20.0));
    }

    #[test]
    fn errors_point_at_fields() {
        let e = err(&CROSSING.replace("\"speed_kt\": 440", "\"speed_kt\": \"NaN\""));
        assert!(matches!(e, RequestError::Shape(_)));
        assert_eq!(e.field().pointer, "/aircraft/1/speed_kt");

        let e = err(&CROSSING.replace("\"speed_kt\": 440", "\"speed_kt\": -5"));
        assert!(matches!(e, RequestError::Semantic(_)));
        assert_eq!(e.field().pointer, "/aircraft/1/speed_kt");

        let e = err(&CROSSING.replace("\"exit_speed\"", "x").replace(
            "\"altitude_ft\": 35000, \"speed_kt\": 450",
            "\"altitude_ft\": 35000, \"speed_kt\": 450, \"exit_speed\": 3",
        ));
        assert_eq!(e.field().pointer, "/aircraft/0/exit_speed");

        let e = err(&CROSSING.replace("{\"x_nm\": 0, \"y_nm\": 40}", "{\"x_nm\": 0}"));
        assert_eq!(e.field().pointer, "/aircraft/1/exit");

        assert!(matches!(err("{\"aircraft\": ["), RequestError::Syntax(_)));
        assert!(matches!(
            parse_conflict(b"\xff\xfe"),
            Err(RequestError::Syntax(_))
        ));
        let deep = "[".repeat(10_000);
        assert!(matches!(
            parse_conflict(deep.as_bytes()),
            Err(RequestError::Syntax(_)) | Err(RequestError::Shape(_))
        ));

        let e = err(r#"{"aircraft": [], "aircraft": []}"#);
        assert!(e.field().reason.contains("duplicate"), "{e}");
    }

    #[test]
    fn a_body_that_is_not_json_is_a_syntax_error_whatever_comes_first() {
        let limits = Limits::default();
        // An unknown field, then garbage: the parser meets the field first.
        let e = parse_request(br#"{"wingspan_m": 3, ]"#, 20.0, &limits).expect_err("bad");
        assert!(matches!(e, RequestError::Syntax(_)), "{e:?}");
        // JSON but not a conflict stays a shape error, with its pointer.
        let e = parse_request(br#"{"wingspan_m": 3}"#, 20.0, &limits).expect_err("bad");
        assert!(
            matches!(&e, RequestError::Shape(f) if f.pointer == "/wingspan_m"),
            "{e:?}"
        );
        // Deeply nested JSON costs no stack on the second look.
        let deep = format!("{}{}", "[".repeat(200_000), "]".repeat(200_000));
        let e = parse_request(deep.as_bytes(), 20.0, &limits).expect_err("bad");
        assert!(matches!(e, RequestError::Shape(_)), "{e:?}");
    }

    #[test]
    fn wire_names_are_the_serde_names() {
        fn check<T: Serialize>(all: &[T], name: fn(&T) -> &'static str) {
            for v in all {
                assert_eq!(serde_json::to_value(v).ok(), Some(name(v).into()));
            }
        }
        check(DoneReason::ALL, |r| r.as_str());
        check(ProgressPhase::ALL, |p| p.as_str());
        check(AbandonReason::ALL, |r| r.as_str());
        assert_eq!(DoneReason::from(DriverStop::Steps), DoneReason::Deadline);
        assert_eq!(AbandonReason::from(StopReason::Steps), AbandonReason::Steps);
    }

    #[test]
    fn deadline_is_checked_not_clamped() {
        let mut req = parse_conflict(CROSSING.as_bytes()).expect("parses");
        req.deadline_s = Some(60.0);
        assert_eq!(
            req.deadline_s(20.0).expect_err("too long").field().pointer,
            "/deadline_s"
        );
        req.deadline_s = Some(3.0);
        assert_eq!(req.deadline_s(20.0), Ok(3.0));
    }
}
