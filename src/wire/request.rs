//! Request documents: [`ConflictRequest`] and its parts (serde, the JSON pointer of its field
//! on every error), [`parse_request`] (the whole check of a POST body; the fuzz target runs
//! it), and the conversion to the core's `ConflictSpec`, whose validation gives the semantic
//! errors. [`ConflictRequest::from_spec`] turns a core spec back into a document (bench, CLI,
//! tests). Builds no event.

use super::names::SolverName;
use super::time::WireTime;
use lumberjack_core::anytime::RungSolver;

use lumberjack_core::geometry::{GeoPoint, PointNm};
use lumberjack_core::model::{carry_over, LevelsSpec, OrderWeights, Plan, MAX_RAW_NAME_CHARS};
use lumberjack_core::model::{
    AircraftSpec, Conflict, ConflictSpec, ExecutionSpec, Limits, MotionSpec, Performance, Position,
    WaypointSpec, WindSpec, WindSpecs, ZoneSpec,
};
use std::time::Duration;

use serde::de::value::{MapAccessDeserializer, SeqAccessDeserializer};
use serde::{Deserialize, Deserializer, Serialize};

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
    // The controller's choice (issue 24).
    /// `true` (the default): alternatives stream beside the least-fuel plan; `false`: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alternatives: Option<bool>,
    /// Callsigns the `preferred-movers` alternative may move (empty: any).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub prefer_moving: Vec<String>,
    /// Callsigns the `preferred-movers` alternative keeps on their direct flights.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub avoid_moving: Vec<String>,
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

/// One document from `de`: a syntax error (the line and column in its reason), or a shape
/// error at the pointer of its field. Deep nesting is refused by serde_json's recursion
/// limit (128) as a syntax error.
pub(super) fn document<'de, T, R>(de: &mut serde_json::Deserializer<R>) -> Result<T, RequestError>
where
    T: Deserialize<'de>,
    R: serde_json::de::Read<'de>,
{
    serde_path_to_error::deserialize(de).map_err(|e| {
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
    })
}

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
    let mut req: ConflictRequest = document(&mut de)?;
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
) -> Result<ParsedRequest, RequestError> {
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
) -> Result<ParsedRequest, RequestError> {
    let mut request = parse_conflict(bytes).map_err(|e| match e {
        RequestError::Shape(_) => not_json(bytes).unwrap_or(e),
        other => other,
    })?;
    let state_age_s = arrival.state_age_s(&request)?;
    let state_time = *request.state_time.get_or_insert(arrival.at);
    ParsedRequest::new(request, state_time, max_deadline_s, limits, state_age_s)
}

/// [`parse_request`] of a request accepted before (the event store's copy, its `state_time`
/// explicit) whose picture was `age_s` old when it first arrived: the same conflict as then,
/// whenever it is read again (a takeover resuming it, a mirror checking its advisories).
/// A copy without its `state_time` is refused: its orders' instants would not be the ones sent.
pub fn parse_stored_request(
    bytes: &[u8],
    max_deadline_s: f64,
    limits: &Limits,
    age_s: f64,
) -> Result<ParsedRequest, RequestError> {
    let request = parse_conflict(bytes)?;
    let state_time = request.state_time.ok_or_else(|| {
        RequestError::Semantic(FieldError {
            pointer: "/state_time".into(),
            reason: "a stored request carries the state time it was accepted with".into(),
        })
    })?;
    ParsedRequest::new(request, state_time, max_deadline_s, limits, age_s)
}

/// A request as accepted: the document (its `state_time` explicit) and what its fields mean
/// once checked. The service runs it as it is; nothing in it is checked or defaulted again.
#[derive(Debug, Clone)]
pub struct ParsedRequest {
    pub request: ConflictRequest,
    pub conflict: Conflict,
    pub deadline_s: f64,
    /// When a new advisory replaces the one streamed (the stability fields).
    pub stream: StreamPolicy,
    /// T+0 of its `t_s` and of its orders.
    pub state_time: WireTime,
    /// How old its picture was when it arrived, s (it moves the freeze horizon).
    pub state_age_s: f64,
}

impl ParsedRequest {
    fn new(
        request: ConflictRequest,
        state_time: WireTime,
        max_deadline_s: f64,
        limits: &Limits,
        state_age_s: f64,
    ) -> Result<Self, RequestError> {
        let deadline_s = request.deadline_s(max_deadline_s)?;
        let stream = StreamPolicy {
            min_improvement_kg: request.min_improvement_kg()?,
            min_improvement_pct: request.min_improvement_pct()?,
            min_interval: Duration::from_secs_f64(request.min_interval_s()?),
        };
        let conflict = request.to_conflict_at(limits, state_age_s)?;
        request.check_movers()?;
        Ok(Self {
            request,
            conflict,
            deadline_s,
            stream,
            state_time,
            state_age_s,
        })
    }

    /// Carries over `plan`, solved for the picture of `planned_at` (a superseded solve's last
    /// advisory): each aircraft the orders it is still to fly ([`carry_over`]), and the
    /// conflict validated again with them. On an error (the plan no longer fits: its point
    /// passed, or the model refuses it) the request is left as it was.
    pub fn carry_over(
        &mut self,
        plan: &Plan,
        planned_at: WireTime,
        limits: &Limits,
    ) -> Result<(), RequestError> {
        let mut spec = self.request.to_spec_at(self.state_age_s)?;
        carry_over(&mut spec, plan, self.state_time.seconds_since(planned_at));
        self.conflict = validate_spec(&spec, limits)?;
        Ok(())
    }
}

/// When a new advisory replaces the one streamed: a request's stability fields, checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamPolicy {
    /// Smallest saving, kg.
    pub min_improvement_kg: f64,
    /// Smallest saving, percent of the streamed advisory's extra fuel.
    pub min_improvement_pct: f64,
    /// Shortest time between two streamed advisories.
    pub min_interval: Duration,
}

impl StreamPolicy {
    /// Every improvement streamed at once (a log's policy until set).
    pub const EVERY: Self = Self {
        min_improvement_kg: 0.0,
        min_improvement_pct: 0.0,
        min_interval: Duration::ZERO,
    };

    /// Smallest saving over an advisory of `shown_kg` extra fuel worth streaming.
    pub fn threshold_kg(&self, shown_kg: f64) -> f64 {
        self.min_improvement_kg
            .max(self.min_improvement_pct / 100.0 * shown_kg.max(0.0))
    }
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
        self.solver.map_or(RungSolver::Exact, RungSolver::from)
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
            alternatives: None,
            prefer_moving: Vec::new(),
            avoid_moving: Vec::new(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{warnings_of, FuelModelName, MassSourceName, PerformanceModelDto};
    use lumberjack_core::model::FuelModel;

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
    fn solver_is_exact_unless_sbf_classic_is_asked_for() {
        let with = |solver: &str| CROSSING.replacen('{', &format!("{{\"solver\": {solver}, "), 1);
        let default = parse_conflict(CROSSING.as_bytes()).expect("parses");
        assert_eq!(default.solver, None);
        assert_eq!(default.rung_solver(), RungSolver::Exact);
        let exact = parse_conflict(with("\"exact\"").as_bytes()).expect("parses");
        assert_eq!(exact.rung_solver(), RungSolver::Exact);
        let sbf = parse_conflict(with("\"sbf-classic\"").as_bytes()).expect("parses");
        assert_eq!(sbf.solver, Some(SolverName::SbfClassic));
        assert_eq!(sbf.rung_solver(), RungSolver::SbfClassic);
        // The field goes back out as it came in (the shared event store keeps requests).
        let text = serde_json::to_string(&sbf).expect("serialises");
        assert!(text.contains("\"solver\":\"sbf-classic\""), "{text}");
        // One spelling: the advisory's `sbf-classic`, not the old `sbf`.
        for bad in ["\"sbf\"", "\"toulbar2\"", "\"SBF\"", "[\"sbf\"]", "1"] {
            let e = parse_conflict(with(bad).as_bytes()).expect_err(bad);
            assert!(matches!(e, RequestError::Shape(_)), "{bad}: {e:?}");
            assert_eq!(e.field().pointer, "/solver", "{bad}");
        }
        let e = parse_conflict(with("\"greedy\"").as_bytes()).expect_err("greedy");
        assert!(
            e.field().reason.contains("`exact` or `sbf-classic`"),
            "{e:?}"
        );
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
    fn state_time_is_checked_against_the_arrival() {
        let with = |extra: &str| CROSSING.replacen('{', &format!("{{{extra}, "), 1);
        let now = WireTime::parse("2026-12-15T12:00:00Z").expect("a time");
        let arrival = Arrival::checked(now, 30.0);
        let parse =
            |body: &str| parse_request_at(body.as_bytes(), 20.0, &Limits::default(), &arrival);
        // Left out: the arrival, made explicit; the real world by default.
        let ParsedRequest {
            request: req,
            conflict: c,
            ..
        } = parse(CROSSING).expect("valid");
        assert_eq!(req.state_time, Some(now));
        assert_eq!(c.execution.earliest_order_s, 31.0);
        assert_eq!(c.execution.execution_delay_s, 10.0);
        assert_eq!(c.execution.bank_deg, Some(25.0));
        // 20 s old: the orders move 20 s later, as T+0 is 20 s earlier.
        let ParsedRequest {
            request: req,
            conflict: c,
            ..
        } = parse(&with(r#""state_time": "2026-12-15T11:59:40Z""#)).expect("ok");
        assert_eq!(req.state_time, Some(now.plus_s(-20.0)));
        assert_eq!(c.execution.earliest_order_s, 51.0);
        let ParsedRequest { conflict: c, .. } =
            parse(&with(r#""state_time": "2026-12-15T12:00:00.5Z""#)).expect("ok");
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
        let c = parse_request(old.as_bytes(), 20.0, &Limits::default())
            .expect("ok")
            .conflict;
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
