//! The wire format of `api/openapi.yaml`: request documents and event payloads, shared by the
//! service and the offline `solve` command. The wire is not the model: requests are parsed
//! here (every error with the JSON pointer of its field) and converted into the core's
//! [`ConflictSpec`], whose validation gives the semantic errors; core results are turned into
//! event payloads here.
//!
//! Time and directions on the wire. The picture a request describes was taken at its
//! `state_time` ([`WireTime`], RFC 3339; the arrival when left out), and every `t_s` counts
//! from it; each order also carries `at`, its UTC instant. The core keeps `t_s` only and reads
//! no clock: the instants are added here, from an [`AdvisoryContext`]. With a lat/lon request
//! the headings and tracks that go out are true at their point, and a `track_deg` that comes
//! in is taken as true at its aircraft: the core works in the plane of its projection, whose
//! north is true only at the centre ([`LocalProjection::true_from_plane_deg`]). Winds are
//! taken as true at the projection's centre, where plane and true directions agree: one wind
//! for the whole conflict, as the core flies it.

use lumberjack_core::advisory::{AircraftAdvisory, Breakpoint, SpokenOrder};
use lumberjack_core::anytime::{
    ClusterState, ClusterView, DriverStop, Improvement, Phase, Progress, RungBound, RungSolver,
};
use std::time::SystemTime;

use lumberjack_core::geometry::{GeoPoint, LocalProjection, PointNm};
use lumberjack_core::model::{
    AircraftSpec, Conflict, ConflictSpec, ExecutionSpec, FuelModel, Limits, ModelSource,
    ModelWarning, MotionSpec, Performance, PerformanceModel, Position, WaypointSpec, WindSpec,
    WindSpecs, ZoneSpec,
};
use lumberjack_core::model::{LevelsSpec, OrderWeights, MAX_RAW_NAME_CHARS};
use lumberjack_core::search::StopReason;
use lumberjack_core::trajectory::{Discretisation, OrderKind};
use std::borrow::Cow;

use serde::de::value::{MapAccessDeserializer, SeqAccessDeserializer};
use serde::{Deserialize, Deserializer, Serialize};
use time::format_description::well_known::Rfc3339;
use time::OffsetDateTime;

/// An instant on the wire (`state_time`, an order's `at`, an advisory's `emitted_at`): read
/// as RFC 3339 with any offset, written as RFC 3339 UTC to the millisecond, truncated
/// (`2026-12-15T11:46:48.123Z`), so that a written instant is never later than the true one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize, Serialize)]
#[serde(try_from = "String", into = "String")]
pub struct WireTime(OffsetDateTime);

impl WireTime {
    pub fn from_system(t: SystemTime) -> Self {
        Self(OffsetDateTime::from(t))
    }

    pub fn now() -> Self {
        Self::from_system(SystemTime::now())
    }

    pub fn to_system(self) -> SystemTime {
        SystemTime::from(self.0)
    }

    /// `s` seconds later (earlier when negative), saturating at the ends of the calendar.
    pub fn plus_s(self, s: f64) -> Self {
        Self(
            self.0
                .saturating_add(time::Duration::saturating_seconds_f64(s)),
        )
    }

    /// Seconds from `earlier` to `self` (negative when `earlier` is later).
    pub fn seconds_since(self, earlier: WireTime) -> f64 {
        (self.0 - earlier.0).as_seconds_f64()
    }

    /// Parses RFC 3339 (`2026-12-15T11:46:48Z`, `...48.250+01:00`).
    pub fn parse(text: &str) -> Result<Self, String> {
        OffsetDateTime::parse(text, &Rfc3339)
            .map(|t| Self(t.to_offset(time::UtcOffset::UTC)))
            .map_err(|e| format!("{text:?} is not an RFC 3339 date-time ({e})"))
    }
}

impl TryFrom<String> for WireTime {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        Self::parse(&s)
    }
}

impl std::fmt::Display for WireTime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self.0;
        write!(
            f,
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
            t.year(),
            u8::from(t.month()),
            t.day(),
            t.hour(),
            t.minute(),
            t.second(),
            t.millisecond()
        )
    }
}

impl From<WireTime> for String {
    fn from(t: WireTime) -> String {
        t.to_string()
    }
}

/// Reads a field that may be left out, given, or set to `null`, as three different things:
/// `None` (left out: the default), `Some(None)` (null: switched off), `Some(Some(v))`.
fn explicit<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<Option<T>>, D::Error> {
    Option::<T>::deserialize(d).map(Some)
}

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

/// A point an aircraft flies to: a route point or its exit, with an optional fix name.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NamedPointRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_nm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_nm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
}

impl NamedPointRequest {
    fn position(&self) -> PositionRequest {
        PositionRequest {
            x_nm: self.x_nm,
            y_nm: self.y_nm,
            lat_deg: self.lat_deg,
            lon_deg: self.lon_deg,
        }
    }

    fn named(name: Option<String>, p: PositionRequest) -> Self {
        Self {
            name,
            x_nm: p.x_nm,
            y_nm: p.y_nm,
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
        }
    }
}

fn manoeuvrable_by_default() -> bool {
    true
}

fn is_true(v: &bool) -> bool {
    *v
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AircraftRequest {
    pub callsign: String,
    #[serde(rename = "type")]
    pub type_code: String,
    pub position: PositionRequest,
    pub altitude_ft: f64,
    /// True airspeed; may be left out when `ground_speed_kt` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_kt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_speed_kt: Option<f64>,
    /// Current ground track, degrees true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track_deg: Option<f64>,
    /// Points still ahead before the exit.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub route: Vec<NamedPointRequest>,
    pub exit: NamedPointRequest,
    /// True airspeed at the exit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_speed_kt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_by_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertical_rate_fpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cleared_level_ft: Option<f64>,
    /// False for locked traffic, which keeps its nominal trajectory.
    #[serde(default = "manoeuvrable_by_default", skip_serializing_if = "is_true")]
    pub manoeuvrable: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub performance: Option<PerformanceRequest>,
    /// Mass, kg, within the type's fuel table (its OEW to MTOW); absent: the table's
    /// reference mass, halfway.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
}

/// One wind layer; `base_ft` may be left out when it is the only one.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WindLayerRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_ft: Option<f64>,
    pub from_deg: f64,
    pub speed_kt: f64,
}

/// The conflict's wind: one object (uniform) or a list of layers.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum WindRequest {
    Uniform(WindLayerRequest),
    Layers(Vec<WindLayerRequest>),
}

/// By hand rather than `#[serde(untagged)]`, whose one error for every mistake inside
/// ("did not match any variant") would lose the field's pointer: the shape of the value
/// (object or array) picks the variant, and the inner errors keep their paths.
impl<'de> Deserialize<'de> for WindRequest {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Shape;
        impl<'de> serde::de::Visitor<'de> for Shape {
            type Value = WindRequest;

            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(
                    "a wind {\"from_deg\", \"speed_kt\"} or a list of layers, each with its base_ft",
                )
            }

            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<WindRequest, A::Error> {
                WindLayerRequest::deserialize(MapAccessDeserializer::new(map))
                    .map(WindRequest::Uniform)
            }

            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                seq: A,
            ) -> Result<WindRequest, A::Error> {
                Vec::<WindLayerRequest>::deserialize(SeqAccessDeserializer::new(seq))
                    .map(WindRequest::Layers)
            }
        }
        d.deserialize_any(Shape)
    }
}

fn wind_spec(w: &WindLayerRequest) -> WindSpec {
    WindSpec {
        base_ft: w.base_ft,
        from_deg: w.from_deg,
        speed_kt: w.speed_kt,
    }
}

fn wind_request(w: &WindSpec) -> WindLayerRequest {
    WindLayerRequest {
        base_ft: w.base_ft,
        from_deg: w.from_deg,
        speed_kt: w.speed_kt,
    }
}

impl From<&WindRequest> for WindSpecs {
    fn from(w: &WindRequest) -> Self {
        match w {
            WindRequest::Uniform(l) => WindSpecs::Uniform(wind_spec(l)),
            WindRequest::Layers(list) => WindSpecs::Layers(list.iter().map(wind_spec).collect()),
        }
    }
}

impl From<&WindSpecs> for WindRequest {
    fn from(w: &WindSpecs) -> Self {
        match w {
            WindSpecs::Uniform(l) => WindRequest::Uniform(wind_request(l)),
            WindSpecs::Layers(list) => WindRequest::Layers(list.iter().map(wind_request).collect()),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneRequest {
    #[serde(default)]
    pub name: Option<String>,
    pub polygon: Vec<PositionRequest>,
    /// The zone's vertical extent (issue 13); left out: from the ground, or without top.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor_ft: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling_ft: Option<f64>,
}

/// `levels` (issue 13): the band and rule of the levels `climb`/`descend` orders may go to.
/// Each field left out takes the default (FL290 to FL410, the semicircular rule).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LevelsRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_ft: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_ft: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub semicircular: Option<bool>,
}

impl From<LevelsRequest> for LevelsSpec {
    fn from(l: LevelsRequest) -> Self {
        let d = LevelsSpec::default();
        LevelsSpec {
            min_ft: l.min_ft.unwrap_or(d.min_ft),
            max_ft: l.max_ft.unwrap_or(d.max_ft),
            semicircular: l.semicircular.unwrap_or(d.semicircular),
        }
    }
}

/// `order_weights` (issue 13): kg of fuel each kind of order costs on top of its fuel; each
/// left out is 0 (fuel alone).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OrderWeightsRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_and_speed: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub climb: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub descend: Option<f64>,
}

impl From<OrderWeightsRequest> for OrderWeights {
    fn from(w: OrderWeightsRequest) -> Self {
        OrderWeights {
            turn_kg: w.turn.unwrap_or(0.0),
            speed_kg: w.speed.unwrap_or(0.0),
            turn_and_speed_kg: w.turn_and_speed.unwrap_or(0.0),
            climb_kg: w.climb.unwrap_or(0.0),
            descend_kg: w.descend.unwrap_or(0.0),
        }
    }
}

impl OrderWeightsRequest {
    fn from_weights(w: &OrderWeights) -> Option<Self> {
        let some = |kg: f64| (kg != 0.0).then_some(kg);
        (*w != OrderWeights::default()).then(|| OrderWeightsRequest {
            turn: some(w.turn_kg),
            speed: some(w.speed_kg),
            turn_and_speed: some(w.turn_and_speed_kg),
            climb: some(w.climb_kg),
            descend: some(w.descend_kg),
        })
    }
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
    /// `None`: still air.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<WindRequest>,
    /// When the picture (positions, speeds, levels) was taken: every `t_s` counts from it.
    /// Left out: the request's arrival.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_time: Option<WireTime>,
    /// How the advice will be flown (issue 12), each left out (`None`: the default, see
    /// [`ConflictRequest::DEFAULT_REACTION_S`] and the others), or null (`Some(None)`: off).
    /// `reaction_s`: no order of any advisory of the stream comes earlier than its emission
    /// plus this (null: orders from T+0, the paper's idealised world); `execution_delay_s`:
    /// each order may be executed up to this late (null: 0); `bank_deg`: turns are flown as
    /// arcs at this bank (null or 0: point turns).
    #[serde(
        default,
        deserialize_with = "explicit",
        skip_serializing_if = "Option::is_none"
    )]
    pub reaction_s: Option<Option<f64>>,
    #[serde(
        default,
        deserialize_with = "explicit",
        skip_serializing_if = "Option::is_none"
    )]
    pub execution_delay_s: Option<Option<f64>>,
    #[serde(
        default,
        deserialize_with = "explicit",
        skip_serializing_if = "Option::is_none"
    )]
    pub bank_deg: Option<Option<f64>>,
    /// `None`: the fastest exact search.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverName>,
    // Stability and re-planning (issue 12).
    /// Smallest saving for which a new advisory replaces the last one streamed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_improvement_kg: Option<f64>,
    /// Smallest saving, in percent of the last streamed advisory's extra fuel, for which a
    /// new advisory replaces it (on top of `min_improvement_kg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_improvement_pct: Option<f64>,
    /// Shortest time between two streamed advisories; an improvement found sooner is held
    /// and the best of them streamed when the interval is over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_interval_s: Option<f64>,
    /// The conflict id this request replaces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supersedes: Option<String>,
    // Vertical resolution (issue 13).
    /// `true` (the default): `climb`/`descend` orders are offered, to the levels of `levels`.
    /// `false`: horizontal orders only (the paper's method).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertical_orders: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub levels: Option<LevelsRequest>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order_weights: Option<OrderWeightsRequest>,
}

/// The search a request asks each rung of the anytime ladder to run (`solver`).
/// Read from a string first, so that anything else is a shape error of the field (a 422),
/// whatever its JSON type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum SolverName {
    /// The fastest exact search (the default).
    Exact,
    /// The paper's SBF (Algorithm 1): the design's "anytime iterative SBF".
    Sbf,
}

impl TryFrom<String> for SolverName {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        SolverName::ALL
            .iter()
            .copied()
            .find(|n| n.name() == s)
            .ok_or_else(|| format!("unknown solver '{s}': expected `exact` or `sbf`"))
    }
}

impl SolverName {
    pub const ALL: &'static [SolverName] = &[SolverName::Exact, SolverName::Sbf];

    pub fn name(self) -> &'static str {
        match self {
            SolverName::Exact => "exact",
            SolverName::Sbf => "sbf",
        }
    }

    pub fn rung_solver(self) -> RungSolver {
        match self {
            SolverName::Exact => RungSolver::Exact,
            SolverName::Sbf => RungSolver::SbfClassic,
        }
    }
}

/// The longest reaction time accepted, s.
pub const MAX_REACTION_S: f64 = 120.0;

/// How far ahead of the service's clock a `state_time` may be (clocks a little apart), s.
pub const MAX_STATE_LEAD_S: f64 = 1.0;

/// The service's clock at a request's arrival, and how old the request's picture may be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    pub at: WireTime,
    /// `None`: any `state_time` is taken, as if just taken (offline solves; a solve resumed
    /// from the shared event store, whose picture was checked when it first arrived).
    pub max_state_age_s: Option<f64>,
}

impl Arrival {
    /// An arrival whose picture must be at most `max_state_age_s` old and at most
    /// [`MAX_STATE_LEAD_S`] ahead.
    pub fn checked(at: WireTime, max_state_age_s: f64) -> Self {
        Self {
            at,
            max_state_age_s: Some(max_state_age_s),
        }
    }

    pub fn unchecked(at: WireTime) -> Self {
        Self {
            at,
            max_state_age_s: None,
        }
    }

    /// How old the request's picture is at this arrival, s (negative: a little ahead), once
    /// checked; 0 when the request gives no `state_time` or nothing is checked.
    pub fn state_age_s(&self, req: &ConflictRequest) -> Result<f64, RequestError> {
        let (Some(state), Some(max_s)) = (req.state_time, self.max_state_age_s) else {
            return Ok(0.0);
        };
        let age_s = self.at.seconds_since(state);
        let refuse = |reason: String| {
            Err(RequestError::Semantic(FieldError {
                pointer: "/state_time".into(),
                reason,
            }))
        };
        if age_s > max_s {
            return refuse(format!(
                "{state} is {age_s:.1} s before the request's arrival ({}): a picture older \
                 than {max_s} s is refused (--max-state-age-s)",
                self.at
            ));
        }
        if age_s < -MAX_STATE_LEAD_S {
            return refuse(format!(
                "{state} is {:.1} s after the request's arrival ({}): at most \
                 {MAX_STATE_LEAD_S} s ahead is accepted",
                -age_s, self.at
            ));
        }
        Ok(age_s)
    }
}

/// Default and largest deadline of a solve.
pub const DEFAULT_DEADLINE_S: f64 = 20.0;

/// Parses a request body. Syntax errors point at the line and column; shape errors at the
/// field. Callsigns come out trimmed.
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
    let mut req = parsed.map_err(|e| {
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
    // Trimmed once, here: the document kept, the solve, its advisories and their check
    // all name an aircraft the same way (issue 22). The core refuses a blank in one.
    for (i, a) in req.aircraft.iter_mut().enumerate() {
        let chars = a.callsign.chars().count();
        if chars > MAX_RAW_NAME_CHARS {
            return Err(RequestError::Semantic(FieldError {
                pointer: format!("/aircraft/{i}/callsign"),
                reason: format!(
                    "is {chars} characters long: at most 10 letters or digits, and \
                     {MAX_RAW_NAME_CHARS} characters with the blanks around them"
                ),
            }));
        }
        a.callsign = a.callsign.trim().to_string();
    }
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
///
/// Nothing is checked against the clock: the picture is taken as current (see
/// [`parse_request_at`], which the service runs on a new request).
pub fn parse_request(
    bytes: &[u8],
    max_deadline_s: f64,
    limits: &Limits,
) -> Result<(ConflictRequest, f64, Conflict), RequestError> {
    parse_request_at(
        bytes,
        max_deadline_s,
        limits,
        &Arrival::unchecked(WireTime::now()),
    )
}

/// [`parse_request`] at `arrival`: the request's `state_time` is checked against it (stale
/// or ahead: 422 on `/state_time`), its age moves the freeze horizon, and the document
/// returned has its `state_time` made explicit (the arrival when it had none), so that it
/// means the same whenever it is read again.
pub fn parse_request_at(
    bytes: &[u8],
    max_deadline_s: f64,
    limits: &Limits,
    arrival: &Arrival,
) -> Result<(ConflictRequest, f64, Conflict), RequestError> {
    let mut req = parse_conflict(bytes).map_err(|e| match e {
        RequestError::Shape(_) => not_json(bytes).unwrap_or(e),
        other => other,
    })?;
    let deadline_s = req.deadline_s(max_deadline_s)?;
    req.min_improvement_kg()?;
    req.min_improvement_pct()?;
    req.min_interval_s()?;
    let age_s = arrival.state_age_s(&req)?;
    let conflict = req.to_conflict_at(limits, age_s)?;
    req.state_time.get_or_insert(arrival.at);
    Ok((req, deadline_s, conflict))
}

/// [`parse_request`] of a request accepted before (the event store's copy, its `state_time`
/// explicit) whose picture was `age_s` old when it first arrived: the same conflict as then,
/// whenever it is read again (a takeover resuming it, a mirror checking its advisories).
pub fn parse_stored_request(
    bytes: &[u8],
    max_deadline_s: f64,
    limits: &Limits,
    age_s: f64,
) -> Result<(ConflictRequest, f64, Conflict), RequestError> {
    let req = parse_conflict(bytes)?;
    let deadline_s = req.deadline_s(max_deadline_s)?;
    req.min_improvement_kg()?;
    req.min_improvement_pct()?;
    req.min_interval_s()?;
    let conflict = req.to_conflict_at(limits, age_s)?;
    Ok((req, deadline_s, conflict))
}

/// Validates a spec made from a request: the core's errors as the request's, and, for a
/// lat/lon request, each aircraft's `track_deg` (true at the aircraft) turned into a heading
/// of the core's plane first. The plane is the one the core picks for the spec's positions,
/// so the spec is validated once to learn it, then again with the plane tracks.
pub fn validate_spec(spec: &ConflictSpec, limits: &Limits) -> Result<Conflict, RequestError> {
    let semantic = |e: lumberjack_core::model::ModelError| {
        RequestError::Semantic(FieldError {
            pointer: e.pointer(),
            reason: e.reason.clone(),
        })
    };
    let conflict = Conflict::new(spec, limits).map_err(semantic)?;
    let Some(proj) = conflict.projection else {
        return Ok(conflict);
    };
    if spec.aircraft.iter().all(|a| a.motion.track_deg.is_none()) {
        return Ok(conflict);
    }
    let mut plane = spec.clone();
    for a in &mut plane.aircraft {
        if let (Some(track_deg), Position::Geo(g)) = (a.motion.track_deg, a.position) {
            a.motion.track_deg = Some(proj.plane_from_true_deg(proj.to_plane(g), track_deg));
        }
    }
    Conflict::new(&plane, limits).map_err(semantic)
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
    /// The search each rung runs: the request's `solver`, else the exact search.
    pub fn rung_solver(&self) -> RungSolver {
        self.solver
            .map_or(RungSolver::Exact, SolverName::rung_solver)
    }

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

    /// Default of `reaction_s`, s: a controller reads, decides and speaks.
    pub const DEFAULT_REACTION_S: f64 = 10.0;
    /// Default of `execution_delay_s`, s: a pilot answers 5-15 s after the instruction.
    pub const DEFAULT_EXECUTION_DELAY_S: f64 = 10.0;
    /// Default of `bank_deg`: the standard en-route bank angle.
    pub const DEFAULT_BANK_DEG: f64 = 25.0;

    /// The execution delay asked for, s (`"execution_delay_s": null`: 0).
    pub fn execution_delay_s(&self) -> f64 {
        self.execution_delay_s
            .unwrap_or(Some(Self::DEFAULT_EXECUTION_DELAY_S))
            .unwrap_or(0.0)
    }

    /// The reaction time asked for, s; `None` for the idealised world (`"reaction_s": null`).
    pub fn reaction_s(&self) -> Option<f64> {
        self.reaction_s.unwrap_or(Some(Self::DEFAULT_REACTION_S))
    }

    /// The freeze horizon that keeps every order of the stream `reaction_s` after the
    /// advisory carrying it, counted from the state time, whose picture was `age_s` old when
    /// the request arrived: advisories are streamed until the deadline (the last one at most
    /// the supervisor's second later), so no order may come before the age plus the deadline
    /// plus the reaction time plus that second.
    /// Whether `climb`/`descend` orders are offered: `vertical_orders`, or its default.
    pub fn vertical_orders_on(&self) -> bool {
        self.vertical_orders
            .unwrap_or(Self::DEFAULT_VERTICAL_ORDERS)
    }

    /// The levels vertical orders may go to; `None` without vertical orders. A `levels`
    /// given with vertical orders off is refused: nothing would use it, and the client
    /// believes otherwise.
    fn levels_spec(&self) -> Result<Option<LevelsSpec>, RequestError> {
        match (self.vertical_orders_on(), self.levels) {
            (true, levels) => Ok(Some(LevelsSpec::from(levels.unwrap_or_default()))),
            (false, None) => Ok(None),
            (false, Some(_)) => Err(RequestError::Semantic(FieldError {
                pointer: "/levels".into(),
                reason: "is given but vertical_orders is false: no order would go to a level"
                    .into(),
            })),
        }
    }

    fn execution(&self, age_s: f64) -> Result<ExecutionSpec, RequestError> {
        let earliest_order_s = match self.reaction_s() {
            None => 0.0,
            Some(r) if r.is_finite() && (0.0..=MAX_REACTION_S).contains(&r) => {
                let deadline_s = self.deadline_s.unwrap_or(DEFAULT_DEADLINE_S);
                (age_s + deadline_s + r + 1.0).ceil().max(0.0)
            }
            Some(_) => {
                return Err(RequestError::Semantic(FieldError {
                    pointer: "/reaction_s".into(),
                    reason: format!("must be in [0, {MAX_REACTION_S}] s, or null"),
                }))
            }
        };
        Ok(ExecutionSpec {
            earliest_order_s,
            execution_delay_s: self.execution_delay_s(),
            // A bank of 0 asks for point turns, as null does.
            bank_deg: self
                .bank_deg
                .unwrap_or(Some(Self::DEFAULT_BANK_DEG))
                .filter(|&b| b != 0.0),
        })
    }

    /// Default of `vertical_orders`.
    pub const DEFAULT_VERTICAL_ORDERS: bool = true;

    /// Default of `min_improvement_kg`.
    pub const DEFAULT_MIN_IMPROVEMENT_KG: f64 = 1.0;

    /// The smallest saving for which an advisory replaces the last one streamed, checked.
    pub fn min_improvement_kg(&self) -> Result<f64, RequestError> {
        let kg = self
            .min_improvement_kg
            .unwrap_or(Self::DEFAULT_MIN_IMPROVEMENT_KG);
        if !kg.is_finite() || kg < 0.0 {
            return Err(RequestError::Semantic(FieldError {
                pointer: "/min_improvement_kg".into(),
                reason: "must be a finite number of kg, at least 0".into(),
            }));
        }
        Ok(kg)
    }

    /// Default of `min_improvement_pct`: see the registry's module doc for why.
    pub const DEFAULT_MIN_IMPROVEMENT_PCT: f64 = 5.0;
    /// Largest `min_improvement_pct`.
    pub const MAX_MIN_IMPROVEMENT_PCT: f64 = 100.0;

    /// The smallest relative saving for which an advisory replaces the last one streamed,
    /// checked.
    pub fn min_improvement_pct(&self) -> Result<f64, RequestError> {
        let pct = self
            .min_improvement_pct
            .unwrap_or(Self::DEFAULT_MIN_IMPROVEMENT_PCT);
        if !(0.0..=Self::MAX_MIN_IMPROVEMENT_PCT).contains(&pct) {
            return Err(RequestError::Semantic(FieldError {
                pointer: "/min_improvement_pct".into(),
                reason: format!(
                    "must be a percentage from 0 to {}",
                    Self::MAX_MIN_IMPROVEMENT_PCT
                ),
            }));
        }
        Ok(pct)
    }

    /// Default of `min_interval_s`: see the registry's module doc for why.
    pub const DEFAULT_MIN_INTERVAL_S: f64 = 1.0;
    /// Largest `min_interval_s`.
    pub const MAX_MIN_INTERVAL_S: f64 = 60.0;

    /// The shortest time between two streamed advisories, checked.
    pub fn min_interval_s(&self) -> Result<f64, RequestError> {
        let s = self.min_interval_s.unwrap_or(Self::DEFAULT_MIN_INTERVAL_S);
        if !(0.0..=Self::MAX_MIN_INTERVAL_S).contains(&s) {
            return Err(RequestError::Semantic(FieldError {
                pointer: "/min_interval_s".into(),
                reason: format!("must be from 0 to {} s", Self::MAX_MIN_INTERVAL_S),
            }));
        }
        Ok(s)
    }

    /// The core's spec, the picture taken as current (see [`ConflictRequest::to_spec_at`]).
    pub fn to_spec(&self) -> Result<ConflictSpec, RequestError> {
        self.to_spec_at(0.0)
    }

    /// The core's spec of a request whose picture was `age_s` old when it arrived.
    pub fn to_spec_at(&self, age_s: f64) -> Result<ConflictSpec, RequestError> {
        let mut aircraft = Vec::with_capacity(self.aircraft.len());
        for (i, a) in self.aircraft.iter().enumerate() {
            aircraft.push(a.to_spec(i)?);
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
                floor_ft: zone.floor_ft,
                ceiling_ft: zone.ceiling_ft,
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
            wind: self.wind.as_ref().map(WindSpecs::from),
            execution: self.execution(age_s)?,
            levels: self.levels_spec()?,
            order_weights: self
                .order_weights
                .map(OrderWeights::from)
                .unwrap_or_default(),
        })
    }

    /// Converts and validates, the picture taken as current.
    pub fn to_conflict(&self, limits: &Limits) -> Result<Conflict, RequestError> {
        self.to_conflict_at(limits, 0.0)
    }

    /// Converts and validates a request whose picture was `age_s` old when it arrived.
    pub fn to_conflict_at(&self, limits: &Limits, age_s: f64) -> Result<Conflict, RequestError> {
        validate_spec(&self.to_spec_at(age_s)?, limits)
    }

    /// The request document of a core conflict spec (for examples and benchmarks): every
    /// field of the spec, so that the document converts back to the same spec.
    pub fn from_spec(spec: &ConflictSpec) -> Self {
        ConflictRequest {
            separation_nm: Some(spec.separation_nm),
            vertical_separation_ft: Some(spec.vertical_separation_ft),
            deadline_s: None,
            aircraft: spec
                .aircraft
                .iter()
                .map(AircraftRequest::from_spec)
                .collect(),
            forbidden_zones: spec
                .forbidden_zones
                .iter()
                .map(|z| ZoneRequest {
                    name: Some(z.name.clone()),
                    polygon: z.polygon.iter().map(|p| position_request(*p)).collect(),
                    floor_ft: z.floor_ft,
                    ceiling_ft: z.ceiling_ft,
                })
                .collect(),
            wind: spec.wind.as_ref().map(WindRequest::from),
            // The freeze horizon is derived from a reaction time and a deadline: a spec's
            // own is not a request's field. The benchmarks' have none: the idealised world,
            // said explicitly, as the request's defaults are the real one.
            state_time: None,
            reaction_s: (spec.execution.earliest_order_s == 0.0).then_some(None),
            execution_delay_s: Some(Some(spec.execution.execution_delay_s)),
            bank_deg: Some(spec.execution.bank_deg),
            solver: None,
            min_improvement_kg: None,
            min_improvement_pct: None,
            min_interval_s: None,
            supersedes: None,
            vertical_orders: Some(spec.levels.is_some()),
            levels: spec.levels.map(|l| LevelsRequest {
                min_ft: Some(l.min_ft),
                max_ft: Some(l.max_ft),
                semicircular: Some(l.semicircular),
            }),
            order_weights: OrderWeightsRequest::from_weights(&spec.order_weights),
        }
    }
}

fn position_request(p: Position) -> PositionRequest {
    match p {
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
    }
}

impl AircraftRequest {
    /// The core's spec of aircraft `i`; shape errors point into `/aircraft/{i}`.
    fn to_spec(&self, i: usize) -> Result<AircraftSpec, RequestError> {
        let at = |field: &str| format!("/aircraft/{i}/{field}");
        let route = self
            .route
            .iter()
            .enumerate()
            .map(|(k, w)| {
                Ok(WaypointSpec {
                    name: w.name.clone(),
                    position: position(&w.position(), at(&format!("route/{k}")))?,
                })
            })
            .collect::<Result<Vec<_>, RequestError>>()?;
        Ok(AircraftSpec {
            callsign: self.callsign.clone(),
            type_code: self.type_code.clone(),
            position: position(&self.position, at("position"))?,
            altitude_ft: self.altitude_ft,
            speed_kt: self.speed_kt,
            exit: position(&self.exit.position(), at("exit"))?,
            exit_speed_kt: self.exit_speed_kt,
            exit_by_s: self.exit_by_s,
            performance: self.performance.map(Performance::from),
            mass_kg: self.mass_kg,
            motion: MotionSpec {
                ground_speed_kt: self.ground_speed_kt,
                track_deg: self.track_deg,
                route,
                exit_name: self.exit.name.clone(),
                vertical_rate_fpm: self.vertical_rate_fpm,
                cleared_level_ft: self.cleared_level_ft,
                locked: !self.manoeuvrable,
                // Set by the service from a superseded solve, never by the request itself.
                planned: Vec::new(),
            },
        })
    }

    fn from_spec(a: &AircraftSpec) -> Self {
        let m = &a.motion;
        AircraftRequest {
            callsign: a.callsign.clone(),
            type_code: a.type_code.clone(),
            position: position_request(a.position),
            altitude_ft: a.altitude_ft,
            speed_kt: a.speed_kt,
            ground_speed_kt: m.ground_speed_kt,
            track_deg: m.track_deg,
            route: m
                .route
                .iter()
                .map(|w| NamedPointRequest::named(w.name.clone(), position_request(w.position)))
                .collect(),
            exit: NamedPointRequest::named(m.exit_name.clone(), position_request(a.exit)),
            exit_speed_kt: a.exit_speed_kt,
            exit_by_s: a.exit_by_s,
            vertical_rate_fpm: m.vertical_rate_fpm,
            cleared_level_ft: m.cleared_level_ft,
            manoeuvrable: !m.locked,
            performance: a.performance.map(PerformanceRequest::from),
            mass_kg: a.mass_kg,
        }
    }
}

/// Something the service accepted but wants the client to know, at a field of its request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct WarningDto {
    /// RFC 6901 pointer into the request document.
    pub pointer: String,
    pub message: String,
}

impl From<&ModelWarning> for WarningDto {
    fn from(w: &ModelWarning) -> Self {
        Self {
            pointer: w.pointer(),
            message: w.message.clone(),
        }
    }
}

/// The warnings of a validated conflict, in request order.
pub fn warnings_of(conflict: &Conflict) -> Vec<WarningDto> {
    conflict.warnings.iter().map(WarningDto::from).collect()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrderDto {
    /// Seconds from the state time.
    pub t_s: f64,
    /// The state time plus `t_s`, UTC.
    pub at: WireTime,
    pub kind: OrderKindName,
    pub turn_direction: Option<Cow<'static, str>>,
    pub turn_deg: Option<f64>,
    /// True at the aircraft when the request was in lat/lon, else in the request's plane.
    pub heading_deg: Option<f64>,
    pub speed_kt: Option<f64>,
    pub speed_change_pct: Option<f64>,
    /// The route point of a `direct` order, by name.
    pub waypoint: Option<String>,
    /// The level a `climb`/`descend` order clears the aircraft to, and its rate (ft/min,
    /// positive) (issue 13).
    pub level_ft: Option<f64>,
    pub vertical_rate_fpm: Option<f64>,
    pub text: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPointDto {
    pub t_s: f64,
    pub x_nm: f64,
    pub y_nm: f64,
    /// True airspeed.
    pub speed_kt: f64,
    /// Heading flown from this point on: true at the point when the request was in lat/lon,
    /// else in the request's plane (as `track_deg`).
    pub heading_deg: f64,
    pub alt_ft: f64,
    /// From this point on, ft/min (positive up).
    pub vertical_rate_fpm: f64,
    /// Over the ground, from this point on.
    pub ground_speed_kt: f64,
    pub track_deg: f64,
    /// The room kept around the aircraft from this point on for the way the plan will be
    /// flown (late orders, arc turns), NM: 0 in the idealised world.
    pub buffer_nm: f64,
    /// While a level change may be under way as flown: every altitude the aircraft may be
    /// at from this point on; `None`: at the planned altitude.
    pub vertical_band: Option<VerticalBandDto>,
    /// With a lat/lon request, the heading held in the plane of `x_nm`/`y_nm` (the motion
    /// rule's), where `heading_deg` is the true one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane_heading_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
}

/// The altitudes held during a level change, ft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerticalBandDto {
    pub min_ft: f64,
    pub max_ft: f64,
}

/// A loss of separation of a best-effort advisory: a pair closer than both minima at once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LossDto {
    /// The two callsigns, in request order.
    pub pair: [String; 2],
    pub from_s: f64,
    pub to_s: f64,
    /// Smallest horizontal distance during the loss.
    pub min_separation_nm: f64,
}

/// Which performance model an aircraft was flown with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerformanceModelDto {
    pub source: ModelSourceName,
    /// The table row's designator, or the requested type when the request gave the figures.
    pub model: String,
    /// How its fuel was costed: the row's fuel table, or the paper's model.
    pub fuel_model: FuelModelName,
    /// Where the fuel figures come from (OpenAP's version, function and type; an estimate's
    /// published figures; or the paper's model).
    pub fuel_source: String,
    /// The mass the table was read at, kg; null with the paper's model, which has none.
    pub mass_kg: Option<f64>,
    /// `request` when the request gave `mass_kg`, else `reference` (halfway from OEW to
    /// MTOW); null with the paper's model.
    pub mass_source: Option<MassSourceName>,
}

impl From<&PerformanceModel> for PerformanceModelDto {
    fn from(m: &PerformanceModel) -> Self {
        Self {
            source: m.source.into(),
            model: m.model.clone(),
            fuel_model: m.fuel_model.into(),
            fuel_source: m.fuel_source.clone(),
            mass_kg: m.mass_kg,
            mass_source: m.mass_kg.map(|_| {
                if m.mass_given {
                    MassSourceName::Request
                } else {
                    MassSourceName::Reference
                }
            }),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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

/// What an advisory was planned for: how it will be flown, and from when.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AssumptionsDto {
    /// No order is earlier than the advisory's `emitted_at` plus this; null: the idealised
    /// world, orders from T+0.
    pub reaction_s: Option<f64>,
    pub execution_delay_s: f64,
    /// Null: point turns.
    pub bank_deg: Option<f64>,
    /// No order of the stream is earlier (from the state time), s.
    pub earliest_order_s: f64,
    /// T+0 of every `t_s`.
    pub state_time: WireTime,
}

/// What the wire form of an advisory adds to the core's improvement: the instants of its
/// orders and what it was planned for (the core keeps seconds only and reads no clock), and
/// the projection that turns the core's plane headings into true ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdvisoryContext {
    pub assumptions: AssumptionsDto,
    pub projection: Option<LocalProjection>,
}

impl AdvisoryContext {
    /// The context of `conflict`, validated from `request`, whose state time is its own or
    /// else `default_state_time` (the arrival).
    pub fn new(
        request: &ConflictRequest,
        conflict: &Conflict,
        default_state_time: WireTime,
    ) -> Self {
        let e = &conflict.execution;
        Self {
            assumptions: AssumptionsDto {
                reaction_s: request.reaction_s(),
                execution_delay_s: e.execution_delay_s,
                bank_deg: e.bank_deg,
                earliest_order_s: e.earliest_order_s,
                state_time: request.state_time.unwrap_or(default_state_time),
            },
            projection: conflict.projection,
        }
    }

    /// A heading of the core's plane at `p` as the wire gives it.
    fn heading_deg(&self, p: PointNm, plane_deg: f64) -> f64 {
        self.projection
            .map_or(plane_deg, |proj| proj.true_from_plane_deg(p, plane_deg))
    }
}

/// Data of the `advisory` event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdvisoryDto {
    pub seq: u64,
    pub elapsed_ms: u64,
    /// When the event log sent it, UTC.
    pub emitted_at: WireTime,
    pub solver: Cow<'static, str>,
    pub discretisation: DiscretisationDto,
    pub proven_optimal: bool,
    /// Integer cost in grams, as used by every solver and the `.wcsp` export.
    pub cost_g: i64,
    pub total_fuel_kg: f64,
    pub extra_fuel_kg: f64,
    pub min_separation_nm: Option<f64>,
    /// The separation guaranteed for any execution within the request's assumptions
    /// (`reaction_s`, `execution_delay_s`, `bank_deg`): the planned distance less both
    /// aircraft's buffers.
    pub min_separation_flown_nm: Option<f64>,
    /// False for a best-effort advisory: the pairs of `losses` lose separation.
    pub separated: bool,
    pub losses: Vec<LossDto>,
    pub aircraft: Vec<AircraftAdvisoryDto>,
    pub assumptions: AssumptionsDto,
    /// A sector solved cluster by cluster: where each cluster stands; absent for a conflict
    /// solved as one instance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sector: Option<SectorDto>,
}

/// The `sector` of an advisory: a partial one (`complete: false`) carries the orders of the
/// `resolved` clusters only; the others fly their nominal trajectories in it, and their
/// conflicts are its `losses`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectorDto {
    /// Every cluster has a plan (resolved, or a flagged best effort).
    pub complete: bool,
    /// How many clusters are resolved.
    pub resolved: usize,
    /// In order of urgency.
    pub clusters: Vec<SectorClusterDto>,
}

/// One cluster of an advisory's `sector`: the cluster and its aircraft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectorClusterDto {
    #[serde(flatten)]
    pub cluster: ClusterDto,
    /// Its aircraft in conflict.
    pub callsigns: Vec<String>,
}

/// A cluster of a sector, as advisories and progress events name it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClusterDto {
    /// Its place in the order of urgency (0: the earliest loss of separation).
    pub id: usize,
    /// Its aircraft in conflict.
    pub aircraft: usize,
    /// How many of them may manoeuvre.
    pub moving: usize,
    /// Aircraft its instance holds on their nominal trajectories.
    pub locked: usize,
    pub state: ClusterStateName,
    /// When its first loss of separation begins on the nominal trajectories, s after T+0.
    pub first_loss_s: f64,
}

impl From<&ClusterView> for ClusterDto {
    fn from(v: &ClusterView) -> Self {
        ClusterDto {
            id: v.id,
            aircraft: v.members.len(),
            moving: v.moving,
            locked: v.locked,
            state: v.state.into(),
            first_loss_s: v.first_loss_s,
        }
    }
}

impl SectorDto {
    /// `None` for an improvement of a conflict solved as one instance.
    fn of(imp: &Improvement) -> Option<Self> {
        if imp.clusters.is_empty() {
            return None;
        }
        let aircraft = &imp.advisory.aircraft;
        let resolved = imp
            .clusters
            .iter()
            .filter(|c| c.state == ClusterState::Resolved)
            .count();
        Some(SectorDto {
            complete: imp
                .clusters
                .iter()
                .all(|c| c.state != ClusterState::Pending),
            resolved,
            clusters: imp
                .clusters
                .iter()
                .map(|c| SectorClusterDto {
                    cluster: c.into(),
                    callsigns: c
                        .members
                        .iter()
                        .map(|&i| callsign_of(aircraft, i))
                        .collect(),
                })
                .collect(),
        })
    }
}

/// Where a trajectory is at `t_s` (between its breakpoints, linearly: close enough to tell
/// which way north is).
fn position_at(trajectory: &[Breakpoint], t_s: f64) -> PointNm {
    let k = trajectory.partition_point(|b| b.t_s <= t_s);
    match (
        k.checked_sub(1).and_then(|i| trajectory.get(i)),
        trajectory.get(k),
    ) {
        (Some(a), Some(b)) if b.t_s > a.t_s => {
            let f = (t_s - a.t_s) / (b.t_s - a.t_s);
            a.position + (b.position - a.position) * f
        }
        (Some(a), _) => a.position,
        (None, Some(b)) => b.position,
        (None, None) => PointNm::origin(),
    }
}

fn order_dto(o: &SpokenOrder, ctx: &AdvisoryContext, trajectory: &[Breakpoint]) -> OrderDto {
    let side = |d: i16| Some(Cow::Borrowed(if d < 0 { "left" } else { "right" }));
    let heading =
        |plane_deg: f64| Some(ctx.heading_deg(position_at(trajectory, o.order.t_s), plane_deg));
    let base = OrderDto {
        t_s: o.order.t_s,
        at: ctx.assumptions.state_time.plus_s(o.order.t_s),
        kind: OrderKindName::Direct,
        turn_direction: None,
        turn_deg: None,
        heading_deg: None,
        speed_kt: None,
        speed_change_pct: None,
        waypoint: None,
        level_ft: None,
        vertical_rate_fpm: None,
        text: o.text.clone(),
    };
    match o.order.kind {
        OrderKind::Turn {
            turn_deg,
            heading_deg,
        } => OrderDto {
            kind: OrderKindName::Turn,
            turn_direction: side(turn_deg),
            turn_deg: Some(f64::from(turn_deg.unsigned_abs())),
            heading_deg: heading(heading_deg),
            ..base
        },
        OrderKind::Speed { pct, speed_kt } => OrderDto {
            kind: OrderKindName::Speed,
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
            kind: OrderKindName::TurnAndSpeed,
            turn_direction: side(turn_deg),
            turn_deg: Some(f64::from(turn_deg.unsigned_abs())),
            heading_deg: heading(heading_deg),
            speed_kt: Some(speed_kt),
            speed_change_pct: Some(f64::from(pct)),
            ..base
        },
        OrderKind::Climb { level_ft, rate_fpm } => OrderDto {
            kind: OrderKindName::Climb,
            level_ft: Some(level_ft),
            vertical_rate_fpm: Some(rate_fpm),
            ..base
        },
        OrderKind::Descend { level_ft, rate_fpm } => OrderDto {
            kind: OrderKindName::Descend,
            level_ft: Some(level_ft),
            vertical_rate_fpm: Some(rate_fpm),
            ..base
        },
        OrderKind::Direct {
            heading_deg,
            speed_kt,
            ..
        } => OrderDto {
            kind: OrderKindName::Direct,
            heading_deg: heading(heading_deg),
            speed_kt: Some(speed_kt),
            waypoint: o.waypoint.clone(),
            ..base
        },
    }
}

impl AdvisoryDto {
    /// An advisory as sent, read back from its JSON (the event store's copy, checked again
    /// before a mirror or a takeover sends it).
    pub fn from_json(json: &str) -> Result<Self, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    /// The wire form of an improvement, not yet stamped: `seq` and `elapsed_ms` are 0 and
    /// `emitted_at` the state time until the event log sends it (the core stamps none of
    /// them; the log is the one place that does).
    pub fn from_improvement(imp: &Improvement, ctx: &AdvisoryContext) -> Self {
        let a = &imp.advisory;
        AdvisoryDto {
            seq: 0,
            elapsed_ms: 0,
            emitted_at: ctx.assumptions.state_time,
            solver: imp.producer.name().into(),
            discretisation: imp.discretisation.into(),
            proven_optimal: imp.proven_optimal,
            cost_g: imp.cost_g,
            total_fuel_kg: a.total_fuel_kg,
            extra_fuel_kg: a.extra_fuel_kg,
            min_separation_nm: a.min_separation_nm,
            min_separation_flown_nm: a.min_separation_flown_nm,
            separated: a.separated,
            losses: a
                .losses
                .iter()
                .map(|l| LossDto {
                    pair: l.pair.map(|i| callsign_of(&a.aircraft, i)),
                    from_s: l.from_s,
                    to_s: l.to_s,
                    min_separation_nm: l.min_separation_nm,
                })
                .collect(),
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
                        .map(|o| order_dto(o, ctx, &ac.trajectory))
                        .collect(),
                    trajectory: ac
                        .trajectory
                        .iter()
                        .map(|b| TrajectoryPointDto {
                            t_s: b.t_s,
                            x_nm: b.position.x,
                            y_nm: b.position.y,
                            speed_kt: b.speed_kt,
                            heading_deg: ctx.heading_deg(b.position, b.heading_deg),
                            alt_ft: b.alt_ft,
                            vertical_rate_fpm: b.vertical_rate_fpm,
                            ground_speed_kt: b.ground_speed_kt,
                            track_deg: ctx.heading_deg(b.position, b.track_deg),
                            buffer_nm: b.buffer_nm,
                            vertical_band: b
                                .vertical_band_ft
                                .map(|(min_ft, max_ft)| VerticalBandDto { min_ft, max_ft }),
                            plane_heading_deg: ctx.projection.map(|_| b.heading_deg),
                            lat_deg: b.geo.map(|g| g.lat_deg),
                            lon_deg: b.geo.map(|g| g.lon_deg),
                        })
                        .collect(),
                })
                .collect(),
            assumptions: ctx.assumptions,
            sector: SectorDto::of(imp),
        }
    }

    /// True when an order would be given earlier than `reaction_s` after `now`: the advisory
    /// may not be sent at `now` (never with the idealised world's `reaction_s: null`).
    pub fn too_late_to_send_at(&self, now: WireTime) -> bool {
        let Some(reaction_s) = self.assumptions.reaction_s else {
            return false;
        };
        let due = now.plus_s(reaction_s);
        self.aircraft
            .iter()
            .flat_map(|a| &a.orders)
            .any(|o| o.at < due)
    }
}

/// The callsign of aircraft `i` of an advisory (an index out of range, a core defect, reads
/// as an empty callsign, which the independent check then refuses).
fn callsign_of(aircraft: &[AircraftAdvisory], i: usize) -> String {
    aircraft
        .get(i)
        .map(|a| a.callsign.clone())
        .unwrap_or_default()
}

/// A closed set of names on the wire: the enum, its [`ALL`](DoneReason::ALL) list and the
/// name of each variant (its serde name and its `as_str`) are written once, here, so that
/// they cannot drift apart; `tests/it/openapi_contract.rs` holds each `ALL` against the `enum:`
/// of `api/openapi.yaml`.
macro_rules! wire_names {
    (
        $(#[$meta:meta])*
        pub enum $name:ident { $($(#[$vmeta:meta])* $variant:ident => $wire:literal,)+ }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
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
    /// What an order asks: the `kind` of an order.
    pub enum OrderKindName {
        Turn => "turn",
        Speed => "speed",
        TurnAndSpeed => "turn_and_speed",
        /// Proceed direct to a point of the route (`waypoint`), then fly the route on.
        Direct => "direct",
        /// Climb to `level_ft` (issue 13).
        Climb => "climb",
        /// Descend to `level_ft` (issue 13).
        Descend => "descend",
    }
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
        /// A new request superseded this one (`superseded_by` names it).
        Superseded => "superseded",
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

wire_names! {
    /// Where a cluster of a sector stands: the `state` of a cluster.
    pub enum ClusterStateName {
        /// No plan yet: its aircraft fly their nominal trajectories.
        Pending => "pending",
        /// Only a best effort (flagged); in a partial advisory its aircraft fly their
        /// nominal trajectories.
        BestEffort => "best_effort",
        /// A separated plan: its orders are in the advisory.
        Resolved => "resolved",
    }
}

/// The one mapping from the core's cluster states.
impl From<ClusterState> for ClusterStateName {
    fn from(s: ClusterState) -> Self {
        match s {
            ClusterState::Pending => ClusterStateName::Pending,
            ClusterState::BestEffort => ClusterStateName::BestEffort,
            ClusterState::Resolved => ClusterStateName::Resolved,
        }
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

wire_names! {
    /// How an aircraft's fuel was costed: the `fuel_model` of its `performance_model`.
    pub enum FuelModelName {
        /// The type's fuel table (OpenAP 2.6.2; turboprops: published estimates), at its mass.
        Tables => "tables",
        /// The paper's parabola around one cruise speed (`--profile paper`).
        Paper => "paper",
    }
}

impl From<FuelModel> for FuelModelName {
    fn from(m: FuelModel) -> Self {
        match m {
            FuelModel::Tables => FuelModelName::Tables,
            FuelModel::Paper => FuelModelName::Paper,
        }
    }
}

wire_names! {
    /// Where the mass a fuel table was read at comes from: the `mass_source` of a
    /// `performance_model`.
    pub enum MassSourceName {
        /// The request's `mass_kg`.
        Request => "request",
        /// The table's reference mass, halfway from OEW to MTOW.
        Reference => "reference",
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
    /// The cluster the discretisation belongs to, in a sector solved cluster by cluster.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cluster: Option<ClusterDto>,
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
            cluster: p.cluster.as_ref().map(ClusterDto::from),
        }
    }
}

/// Data of the `done` event.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct DoneDto {
    pub reason: DoneReason,
    pub elapsed_ms: u64,
    pub advisories: u64,
    /// The superseding conflict's id (reason `superseded`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub superseded_by: Option<String>,
}

/// Data of the `warning` event: an advisory the independent check refused, so not sent (what
/// it was and why, without its trajectories).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefusedDto {
    /// Where the advisory came from: this replica's search, or the event store (a solve run
    /// or begun on another replica).
    pub source: RefusedSource,
    /// The seq it was stored with (`source: store`); null for one of the search's own.
    pub seq: Option<u64>,
    pub solver: String,
    pub cost_g: i64,
    pub extra_fuel_kg: f64,
    pub separated: bool,
    /// Which promise it broke.
    pub check: RefusedCheck,
    /// Why, in words (callsigns, times, distances).
    pub message: String,
    /// Since the request's arrival.
    pub elapsed_ms: u64,
}

wire_names! {
    /// Where a refused advisory came from: the `source` of a `warning` event.
    pub enum RefusedSource {
        Search => "search",
        Store => "store",
    }
}

wire_names! {
    /// The promise a refused advisory broke: the `check` of a `warning` event.
    pub enum RefusedCheck {
        /// Not the request's aircraft, in its order.
        Aircraft => "aircraft",
        /// A trajectory that does not follow the motion rule, or one unreadable.
        Malformed => "malformed",
        /// Two aircraft closer than the minima, or too close to them to prove.
        Separation => "separation",
        /// An order before the freeze horizon, or for a locked aircraft.
        Orders => "orders",
        /// A level order the request does not allow.
        Level => "level",
        /// A best effort's losses or `separated` flag not as flown.
        Losses => "losses",
        /// Not the requested start state.
        Start => "start",
        /// Not at its exit by its due time.
        Exit => "exit",
        /// A speed outside the aircraft's envelope.
        Envelope => "envelope",
        /// Into a forbidden zone.
        Zone => "zone",
        /// An order turning more than 90 degrees.
        Turn => "turn",
        /// Planned for other assumptions (delay, reaction time, freeze horizon).
        Assumptions => "assumptions",
        /// The check could not be run (too costly, or the request cannot be read here).
        Unchecked => "unchecked",
    }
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

    /// Issue 26: `mass_kg` is checked against the table's OEW..MTOW (422 naming the field),
    /// and `performance_model` says which table, mass and source the fuel came from.
    #[test]
    fn mass_is_checked_against_the_table_and_reported() {
        let with_mass = |kg: &str| {
            CROSSING.replacen(
                "\"speed_kt\": 450",
                &format!("\"speed_kt\": 450, \"mass_kg\": {kg}"),
                1,
            )
        };
        for bad in ["30000", "90000", "-1"] {
            let e = err(&with_mass(bad));
            assert!(matches!(e, RequestError::Semantic(_)), "{bad}: {e:?}");
            assert_eq!(e.field().pointer, "/aircraft/0/mass_kg", "{bad}");
            assert!(e.field().reason.contains("42600"), "{}", e.field().reason);
        }
        let req = parse_conflict(with_mass("70000").as_bytes()).expect("parses");
        let c = req.to_conflict(&Limits::default()).expect("valid");
        let given: PerformanceModelDto = (&c.aircraft[0].performance_model).into();
        assert_eq!(given.fuel_model, FuelModelName::Tables);
        assert_eq!(given.mass_kg, Some(70_000.0));
        assert_eq!(given.mass_source, Some(MassSourceName::Request));
        assert!(
            given.fuel_source.contains("openap 2.6.2"),
            "{}",
            given.fuel_source
        );
        let reference: PerformanceModelDto = (&c.aircraft[1].performance_model).into();
        assert_eq!(reference.mass_kg, Some(0.5 * (41_400.0 + 79_000.0)));
        assert_eq!(reference.mass_source, Some(MassSourceName::Reference));
        let paper = Limits {
            fuel_model: FuelModel::Paper,
            ..Limits::default()
        };
        let c = req.to_conflict(&paper).expect("valid");
        let old: PerformanceModelDto = (&c.aircraft[0].performance_model).into();
        assert_eq!((old.fuel_model, old.mass_kg), (FuelModelName::Paper, None));
    }

    #[test]
    fn parses_and_validates() {
        let req = parse_conflict(CROSSING.as_bytes()).expect("parses");
        let c = req.to_conflict(&Limits::default()).expect("valid");
        assert_eq!(c.aircraft.len(), 2);
        assert_eq!(req.deadline_s(20.0), Ok(20.0));
    }

    #[test]
    fn solver_is_exact_unless_sbf_is_asked_for() {
        let with = |solver: &str| CROSSING.replacen('{', &format!("{{\"solver\": {solver}, "), 1);
        let default = parse_conflict(CROSSING.as_bytes()).expect("parses");
        assert_eq!(default.solver, None);
        assert_eq!(default.rung_solver(), RungSolver::Exact);
        let exact = parse_conflict(with("\"exact\"").as_bytes()).expect("parses");
        assert_eq!(exact.rung_solver(), RungSolver::Exact);
        let sbf = parse_conflict(with("\"sbf\"").as_bytes()).expect("parses");
        assert_eq!(sbf.solver, Some(SolverName::Sbf));
        assert_eq!(sbf.rung_solver(), RungSolver::SbfClassic);
        // The field goes back out as it came in (the shared event store keeps requests).
        let text = serde_json::to_string(&sbf).expect("serialises");
        assert!(text.contains("\"solver\":\"sbf\""), "{text}");
        for bad in ["\"toulbar2\"", "\"SBF\"", "[\"sbf\"]", "1"] {
            let e = parse_conflict(with(bad).as_bytes()).expect_err(bad);
            assert!(matches!(e, RequestError::Shape(_)), "{bad}: {e:?}");
            assert_eq!(e.field().pointer, "/solver", "{bad}");
        }
        let e = parse_conflict(with("\"greedy\"").as_bytes()).expect_err("greedy");
        assert!(e.field().reason.contains("`exact` or `sbf`"), "{e:?}");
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
        check(OrderKindName::ALL, |k| k.as_str());
        assert_eq!(DoneReason::from(DriverStop::Steps), DoneReason::Deadline);
        assert_eq!(AbandonReason::from(StopReason::Steps), AbandonReason::Steps);
    }

    /// The crossing with every new field: wind layers, a route with a named point, a named
    /// exit, ground speed and track, a climb, and a locked aircraft.
    const TRAFFIC: &str = r#"{"wind": [{"base_ft": 0, "from_deg": 270, "speed_kt": 40},
                                  {"base_ft": 36000, "from_deg": 250, "speed_kt": 90}],
        "aircraft": [
        {"callsign": "AFR123", "type": "A320", "position": {"x_nm": -40, "y_nm": 0},
         "altitude_ft": 35000, "ground_speed_kt": 500, "track_deg": 92,
         "route": [{"name": "TOP", "x_nm": 0, "y_nm": 1}],
         "exit": {"name": "ABC", "x_nm": 40, "y_nm": 0},
         "vertical_rate_fpm": 1500, "cleared_level_ft": 37000},
        {"callsign": "BAW456", "type": "B738", "position": {"x_nm": 0, "y_nm": -40},
         "altitude_ft": 35000, "speed_kt": 440, "exit": {"x_nm": 0, "y_nm": 40},
         "manoeuvrable": false}]}"#;

    #[test]
    fn every_new_field_reaches_the_spec() {
        let req = parse_conflict(TRAFFIC.as_bytes()).expect("parses");
        let spec = req.to_spec().expect("converts");
        let m = &spec.aircraft[0].motion;
        assert_eq!(m.ground_speed_kt, Some(500.0));
        assert_eq!(m.track_deg, Some(92.0));
        assert_eq!(m.route.len(), 1);
        assert_eq!(m.route[0].name.as_deref(), Some("TOP"));
        assert_eq!(m.exit_name.as_deref(), Some("ABC"));
        assert_eq!(m.vertical_rate_fpm, Some(1500.0));
        assert_eq!(m.cleared_level_ft, Some(37000.0));
        assert!(!m.locked);
        assert!(spec.aircraft[1].motion.locked);
        assert_eq!(spec.aircraft[0].speed_kt, None);
        assert!(matches!(&spec.wind, Some(WindSpecs::Layers(l)) if l.len() == 2));
        req.to_conflict(&Limits::default()).expect("valid");
        // A single object is a uniform wind.
        let uniform = TRAFFIC.replace(
            r#"[{"base_ft": 0, "from_deg": 270, "speed_kt": 40},
                                  {"base_ft": 36000, "from_deg": 250, "speed_kt": 90}]"#,
            r#"{"from_deg": 270, "speed_kt": 40}"#,
        );
        let spec = parse_conflict(uniform.as_bytes())
            .and_then(|r| r.to_spec())
            .expect("uniform");
        assert!(matches!(spec.wind, Some(WindSpecs::Uniform(w)) if w.speed_kt == 40.0));
    }

    #[test]
    fn from_spec_is_complete() {
        let spec = parse_conflict(TRAFFIC.as_bytes())
            .and_then(|r| r.to_spec())
            .expect("converts");
        let back = ConflictRequest::from_spec(&spec)
            .to_spec()
            .expect("converts");
        assert_eq!(back, spec);
        // And through JSON: an absent `manoeuvrable` is true, a false one is written.
        let json = serde_json::to_string(&ConflictRequest::from_spec(&spec)).expect("json");
        assert!(json.contains("\"manoeuvrable\":false"), "{json}");
        let again = parse_conflict(json.as_bytes()).and_then(|r| r.to_spec());
        assert_eq!(again, Ok(spec));
    }

    #[test]
    fn new_fields_point_at_their_errors() {
        let cases = [
            // Shapes.
            (
                r#""speed_kt": 40}"#,
                r#""speed_kt": "fast"}"#,
                "/wind/0/speed_kt",
            ),
            (
                r#""base_ft": 36000,"#,
                r#""base_ft": 36000, "gust_kt": 3,"#,
                "/wind/1/gust_kt",
            ),
            (
                r#""name": "TOP""#,
                r#""name": 7"#,
                "/aircraft/0/route/0/name",
            ),
            (
                r#""x_nm": 0, "y_nm": 1}"#,
                r#""x_nm": 0}"#,
                "/aircraft/0/route/0",
            ),
            (
                r#""name": "ABC""#,
                r#""name": ["ABC"]"#,
                "/aircraft/0/exit/name",
            ),
            (
                r#""manoeuvrable": false"#,
                r#""manoeuvrable": "no""#,
                "/aircraft/1/manoeuvrable",
            ),
            (
                r#""track_deg": 92"#,
                r#""track_deg": null, "heading": 3"#,
                "/aircraft/0/heading",
            ),
            // Semantics (the core's pointers).
            (
                r#""speed_kt": 90}"#,
                r#""speed_kt": 300}"#,
                "/wind/1/speed_kt",
            ),
            (r#"{"base_ft": 36000, "#, "{", "/wind/1/base_ft"),
            (
                r#""name": "TOP""#,
                r#""name": "T-P""#,
                "/aircraft/0/route/0/name",
            ),
            (r#""name": "ABC""#, r#""name": """#, "/aircraft/0/exit/name"),
            (
                r#""track_deg": 92"#,
                r#""track_deg": 361"#,
                "/aircraft/0/track_deg",
            ),
            (
                r#""ground_speed_kt": 500"#,
                r#""ground_speed_kt": -1"#,
                "/aircraft/0/ground_speed_kt",
            ),
            (
                r#", "cleared_level_ft": 37000"#,
                "",
                "/aircraft/0/cleared_level_ft",
            ),
            (
                r#""cleared_level_ft": 37000"#,
                r#""cleared_level_ft": 33000"#,
                "/aircraft/0/vertical_rate_fpm",
            ),
            (
                r#""vertical_rate_fpm": 1500"#,
                r#""vertical_rate_fpm": 9000"#,
                "/aircraft/0/vertical_rate_fpm",
            ),
        ];
        for (from, to, pointer) in cases {
            assert!(TRAFFIC.contains(from), "{from}");
            let e = err(&TRAFFIC.replacen(from, to, 1));
            assert_eq!(e.field().pointer, pointer, "{from} -> {to}: {e}");
        }
        // Both a wind object and a list get a pointer for a wrong kind of value.
        let e = err(&TRAFFIC.replacen(r#""wind": ["#, r#""wind": 3, "w": ["#, 1));
        assert_eq!(e.field().pointer, "/wind", "{e}");
    }

    #[test]
    fn warnings_carry_their_pointer() {
        // TAS and ground speed given, disagreeing by far more than the wind explains.
        let body = CROSSING.replace(
            "\"speed_kt\": 440",
            "\"speed_kt\": 440, \"ground_speed_kt\": 500",
        );
        let c = parse_conflict(body.as_bytes())
            .and_then(|r| r.to_conflict(&Limits::default()))
            .expect("valid");
        let w = warnings_of(&c);
        assert_eq!(w.len(), 1, "{w:?}");
        assert_eq!(w[0].pointer, "/aircraft/1/ground_speed_kt");
        assert!(w[0].message.contains("speed_kt"), "{w:?}");
    }

    #[test]
    fn wire_times_read_rfc_3339_and_write_utc_milliseconds() {
        let t = WireTime::parse("2026-12-15T12:30:00.250+01:00").expect("an offset");
        assert_eq!(t.to_string(), "2026-12-15T11:30:00.250Z");
        assert_eq!(WireTime::parse("2026-12-15T11:30:00.25Z"), Ok(t));
        // Truncated, never rounded up: a written instant is never later than the true one.
        assert_eq!(t.plus_s(0.0009).to_string(), "2026-12-15T11:30:00.250Z");
        assert_eq!(t.plus_s(31.5).seconds_since(t), 31.5);
        for bad in ["2026-12-15T11:30:00", "2026-12-15", "yesterday", ""] {
            assert!(WireTime::parse(bad).is_err(), "{bad}");
        }
        let json = serde_json::to_string(&t).expect("serialises");
        assert_eq!(json, "\"2026-12-15T11:30:00.250Z\"");
    }

    #[test]
    fn state_time_is_checked_against_the_arrival() {
        let with = |extra: &str| CROSSING.replacen('{', &format!("{{{extra}, "), 1);
        let now = WireTime::parse("2026-12-15T12:00:00Z").expect("a time");
        let arrival = Arrival::checked(now, 30.0);
        let parse =
            |body: &str| parse_request_at(body.as_bytes(), 20.0, &Limits::default(), &arrival);
        // Left out: the arrival, made explicit; the real world by default.
        let (req, _, c) = parse(CROSSING).expect("valid");
        assert_eq!(req.state_time, Some(now));
        assert_eq!(c.execution.earliest_order_s, 31.0);
        assert_eq!(c.execution.execution_delay_s, 10.0);
        assert_eq!(c.execution.bank_deg, Some(25.0));
        // 20 s old: the orders move 20 s later, as T+0 is 20 s earlier.
        let (req, _, c) = parse(&with(r#""state_time": "2026-12-15T11:59:40Z""#)).expect("ok");
        assert_eq!(req.state_time, Some(now.plus_s(-20.0)));
        assert_eq!(c.execution.earliest_order_s, 51.0);
        let (_, _, c) = parse(&with(r#""state_time": "2026-12-15T12:00:00.5Z""#)).expect("ok");
        assert_eq!(c.execution.earliest_order_s, 31.0);
        let refused = [
            (r#""state_time": "2026-12-15T11:59:29Z""#, "older than 30 s"),
            (r#""state_time": "2026-12-15T12:00:01.5Z""#, "ahead"),
            (r#""state_time": "noon""#, "RFC 3339"),
            (r#""state_time": 1765800000"#, "string"),
        ];
        for (field, why) in refused {
            let e = parse(&with(field)).expect_err(field);
            assert_eq!(e.field().pointer, "/state_time", "{field}");
            assert!(e.field().reason.contains(why), "{field}: {e}");
        }
        // Offline nothing is checked, and the picture is taken as current.
        let old = with(r#""state_time": "2020-01-01T00:00:00Z""#);
        let (_, _, c) = parse_request(old.as_bytes(), 20.0, &Limits::default()).expect("ok");
        assert_eq!(c.execution.earliest_order_s, 31.0);
    }

    #[test]
    fn the_idealised_world_is_asked_for_with_nulls() {
        let with = |extra: &str| CROSSING.replacen('{', &format!("{{{extra}, "), 1);
        let c = |body: &str| {
            parse_conflict(body.as_bytes())
                .and_then(|r| r.to_conflict(&Limits::default()))
                .map(|c| c.execution)
        };
        let idealised = c(&with(
            r#""reaction_s": null, "execution_delay_s": 0, "bank_deg": null"#,
        ))
        .expect("valid");
        assert_eq!(idealised, lumberjack_core::model::Execution::default());
        let zero = c(&with(
            r#""reaction_s": 0, "execution_delay_s": null, "bank_deg": 0"#,
        ))
        .expect("valid");
        assert_eq!(
            zero.earliest_order_s, 21.0,
            "orders never before their emission"
        );
        assert_eq!((zero.execution_delay_s, zero.bank_deg), (0.0, None));
        let e = c(&with(r#""reaction_s": 121"#)).expect_err("too long");
        assert!(matches!(e, RequestError::Semantic(ref f) if f.pointer == "/reaction_s"));
        let e = c(&with(r#""bank_deg": 60"#)).expect_err("too steep");
        assert_eq!(e.field().pointer, "/bank_deg");
        // A null goes back out as null (the event store keeps requests).
        let req = parse_conflict(with(r#""bank_deg": null"#).as_bytes()).expect("parses");
        let json = serde_json::to_string(&req).expect("serialises");
        assert!(json.contains("\"bank_deg\":null"), "{json}");
        assert!(!json.contains("reaction_s"), "{json}");
    }

    /// What the event store keeps of an advisory is read back as it was sent (a mirror or a
    /// takeover checks and sends that copy): every advisory of a sector solve, partial ones
    /// with their `sector` and clusters, and their performance models, round-trips.
    #[test]
    fn sector_advisories_read_back_as_sent() {
        use lumberjack_core::anytime::{AnytimeConfig, Collect};
        use lumberjack_core::scenario::{self, Noise};
        use lumberjack_core::search::Budget;
        let mut spec = scenario::airway_grid(200, 240.0, 1, Noise::PAPER);
        spec.levels = Some(lumberjack_core::model::LevelsSpec::default());
        let req = ConflictRequest::from_spec(&spec);
        let limits = Limits {
            max_aircraft: 200,
            ..Limits::default()
        };
        let conflict = req.to_conflict(&limits).expect("valid");
        let sink = Collect::default();
        let cfg = AnytimeConfig {
            workers: 1,
            ..AnytimeConfig::default()
        };
        let budget = Budget::unlimited().with_step_limit(50_000);
        lumberjack_core::sector::solve_sector(&conflict, &cfg, &budget, &sink);
        let imps = sink.improvements();
        assert!(
            imps.iter().any(|i| i.clusters.len() >= 2),
            "a sector: {:?}",
            imps.iter().map(|i| i.clusters.len()).collect::<Vec<_>>()
        );
        let ctx = AdvisoryContext::new(&req, &conflict, WireTime::now());
        for imp in &imps {
            let dto = AdvisoryDto::from_improvement(imp, &ctx);
            let json = serde_json::to_string(&dto).expect("serialises");
            let back = AdvisoryDto::from_json(&json).expect("reads back");
            let again = serde_json::to_string(&back).expect("serialises");
            let at = json
                .bytes()
                .zip(again.bytes())
                .position(|(a, b)| a != b)
                .unwrap_or(json.len().min(again.len()));
            assert!(
                again == json,
                "differs at {at}: {:?} against {:?}",
                &json[at.saturating_sub(80)..(at + 40).min(json.len())],
                &again[at.saturating_sub(80)..(at + 40).min(again.len())]
            );
            assert_eq!(back.sector.is_some(), !imp.clusters.is_empty());
        }
    }

    /// With a lat/lon request, headings go out true and tracks come in true: a track due east
    /// at an aircraft well east of the centre is not the plane's east.
    #[test]
    fn lat_lon_requests_speak_true_headings() {
        use lumberjack_core::anytime::{solve_anytime, AnytimeConfig, Sink};
        use lumberjack_core::search::Budget;
        use std::sync::Mutex;
        let e = crate::examples::find("crossing-geo").expect("example");
        let req = parse_conflict(e.json.as_bytes()).expect("parses");
        let conflict = req.to_conflict(&Limits::default()).expect("valid");
        let proj = conflict.projection.expect("lat/lon");
        struct First(Mutex<Option<Improvement>>);
        impl Sink for First {
            fn improvement(&self, i: &Improvement) {
                let mut first = self.0.lock().expect("lock");
                first.get_or_insert_with(|| i.clone());
            }
        }
        let sink = First(Mutex::new(None));
        solve_anytime(
            &conflict,
            &AnytimeConfig::default(),
            &Budget::unlimited().with_step_limit(100_000),
            &sink,
        );
        let imp = sink.0.into_inner().expect("lock").expect("an advisory");
        let ctx = AdvisoryContext::new(&req, &conflict, WireTime::now());
        let dto = AdvisoryDto::from_improvement(&imp, &ctx);
        let mut converted = 0;
        for (a, core) in dto.aircraft.iter().zip(&imp.advisory.aircraft) {
            for (p, b) in a.trajectory.iter().zip(&core.trajectory) {
                let want = proj.true_from_plane_deg(b.position, b.heading_deg);
                assert!((p.heading_deg - want).abs() < 1e-9);
                converted += usize::from((p.heading_deg - b.heading_deg).abs() > 1e-3);
            }
            for o in &a.orders {
                assert_eq!(o.at, ctx.assumptions.state_time.plus_s(o.t_s));
            }
        }
        assert!(
            converted > 0,
            "no heading changed: is the example at the centre?"
        );
        // A track in: true at the aircraft, the plane's heading there in the core.
        let mut spec = req.to_spec().expect("spec");
        spec.aircraft[0].motion.track_deg = Some(90.0);
        let c = validate_spec(&spec, &Limits::default()).expect("valid");
        let Position::Geo(g) = spec.aircraft[0].position else {
            panic!("lat/lon")
        };
        let plane_deg = proj.plane_from_true_deg(proj.to_plane(g), 90.0);
        assert!((plane_deg - 90.0).abs() > 1e-3, "{plane_deg}");
        let heading = c.aircraft[0].heading_deg;
        assert!(
            (heading - plane_deg).abs() < 1.0,
            "{heading} vs {plane_deg}"
        );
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
