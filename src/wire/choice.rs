//! The controller's choice on the wire (issue 24): the request's movers (`alternatives`,
//! `prefer_moving`, `avoid_moving`), the `alternative` event and the summary of each label
//! every advisory carries, and the what-if probe's document ([`parse_probe`]) and answer.
//! Builds no search and checks nothing the independent verify checks: it parses, converts,
//! and names the field of every refusal.

use super::event::{AdvisoryContext, AdvisoryDto, AlternativeSummaryDto, Found, LossDto};
use super::names::{AbandonReason, AlternativeLabel, OrderKindName, TurnDirection};
use super::request::{document, Arrival, ConflictRequest, FieldError, RequestError};
use lumberjack_core::advisory::waypoint_name;
use lumberjack_core::alternatives::Choice;
use lumberjack_core::anytime::Alternative;
use lumberjack_core::model::{Aircraft, Conflict, Limits, PlannedKind, PlannedOrder};
use lumberjack_core::probe::{ProbeError, Trial, TrialError};

use serde::{Deserialize, Serialize};

fn semantic(pointer: String, reason: impl Into<String>) -> RequestError {
    RequestError::Semantic(FieldError {
        pointer,
        reason: reason.into(),
    })
}

impl ConflictRequest {
    /// The alternatives the request asks for: every label unless `alternatives: false`.
    pub fn choice(&self) -> Choice {
        if self.alternatives == Some(false) {
            return Choice::none();
        }
        Choice::all(self.prefer_moving.clone(), self.avoid_moving.clone())
    }

    /// Every callsign of `prefer_moving` and `avoid_moving` names an aircraft of the request
    /// (trimmed, as the aircraft's are), once; a preferred mover may move (not locked) and
    /// is not also avoided.
    pub fn check_movers(&self) -> Result<(), RequestError> {
        let lists = [
            ("prefer_moving", &self.prefer_moving),
            ("avoid_moving", &self.avoid_moving),
        ];
        for (field, list) in lists {
            for (k, name) in list.iter().enumerate() {
                let pointer = format!("/{field}/{k}");
                let name = name.trim();
                let Some(ac) = self.aircraft.iter().find(|a| a.callsign == name) else {
                    return Err(semantic(
                        pointer,
                        format!("'{name}' is not a callsign of the request"),
                    ));
                };
                if list[..k].iter().any(|n| n.trim() == name) {
                    return Err(semantic(pointer, format!("'{name}' is listed twice")));
                }
                if field == "prefer_moving" && !ac.manoeuvrable {
                    return Err(semantic(
                        pointer,
                        format!("'{name}' is locked (manoeuvrable: false)"),
                    ));
                }
                if field == "prefer_moving" && self.avoid_moving.iter().any(|n| n.trim() == name) {
                    return Err(semantic(
                        pointer,
                        format!("'{name}' is also in avoid_moving"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Data of the `alternative` event: a better plan of one label, checked like an advisory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlternativeDto {
    pub label: AlternativeLabel,
    /// The alternatives sent in this stream so far, this one included (stamped by the log).
    pub alternative_seq: u64,
    /// The seq of the advisory shown when this was sent, which `extra_fuel_kg` is against
    /// (`null` before the first: then so is `extra_fuel_kg`).
    pub against_seq: Option<u64>,
    /// This plan's fuel less that advisory's, kg (negative only while a cheaper least-fuel
    /// plan is held back by the stream's `min_improvement_*` rules).
    pub extra_fuel_kg: Option<f64>,
    /// Aircraft given at least one order.
    pub aircraft_moved: usize,
    /// Orders over every aircraft: the manoeuvres and the direct orders back to the route.
    pub orders: usize,
    pub advisory: AdvisoryDto,
}

impl AlternativeDto {
    /// The wire form of an alternative, not yet stamped.
    pub fn from_alternative(a: &Alternative, ctx: &AdvisoryContext) -> Self {
        let found = Found {
            solver: a.producer.into(),
            discretisation: a.discretisation,
            proven_optimal: a.proven_optimal,
            cost_g: a.cost_g,
        };
        Self {
            label: a.label.into(),
            alternative_seq: 0,
            against_seq: None,
            extra_fuel_kg: None,
            aircraft_moved: a.aircraft_moved,
            orders: a.orders,
            advisory: AdvisoryDto::from_advisory(&a.advisory, found, ctx),
        }
    }

    /// What the log compares for "never worse than the last of its label": fewest aircraft,
    /// then orders, then grams for `fewest-clearances`; grams for every other label.
    pub fn rank(&self) -> (usize, usize, i64) {
        match self.label {
            AlternativeLabel::FewestClearances => {
                (self.aircraft_moved, self.orders, self.advisory.cost_g)
            }
            _ => (0, 0, self.advisory.cost_g),
        }
    }

    /// Its summary against an advisory of `extra_fuel_kg` (over the direct flights, as
    /// this plan's own `advisory.extra_fuel_kg`).
    pub fn summary(&self, extra_fuel_kg: f64) -> AlternativeSummaryDto {
        AlternativeSummaryDto {
            label: self.label,
            alternative_seq: self.alternative_seq,
            aircraft_moved: self.aircraft_moved,
            orders: self.orders,
            cost_g: self.advisory.cost_g,
            extra_fuel_kg: self.advisory.extra_fuel_kg - extra_fuel_kg,
        }
    }
}

/// `POST /v1/probe` body: a conflict as `POST /v1/conflicts` takes it, and the orders a
/// controller wants to try.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeRequest {
    pub conflict: ConflictRequest,
    pub orders: Vec<TrialRequest>,
    /// Also search the least-fuel plan of the other aircraft around these orders.
    #[serde(default)]
    pub complete: bool,
}

/// The orders tried for one aircraft, the last a `direct` back to the route.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrialRequest {
    pub callsign: String,
    pub orders: Vec<TrialOrderRequest>,
}

/// One order as an advisory's orders give it, by its effect.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrialOrderRequest {
    /// Seconds from the conflict's state time.
    pub t_s: f64,
    pub kind: OrderKindName,
    /// `left` or `right`, for a turn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_direction: Option<TurnDirection>,
    /// Degrees, positive, for a turn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_deg: Option<f64>,
    /// True airspeed to fly, for a speed change; for a `direct`, the speed to resume (left
    /// out: the aircraft's exit speed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_kt: Option<f64>,
    /// The route point of a `direct`, by name (left out: the exit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoint: Option<String>,
    /// The level of a `climb` or `descend`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level_ft: Option<f64>,
}

/// Parses a probe body: its conflict checked exactly as `POST /v1/conflicts` checks one
/// (pointers under `/conflict`), its trials converted to the core's (pointers under
/// `/orders`). The core's own checks of the trials come after ([`probe_error`]).
pub fn parse_probe(
    bytes: &[u8],
    max_deadline_s: f64,
    limits: &Limits,
    arrival: &Arrival,
) -> Result<(ConflictRequest, Conflict, Vec<Trial>, bool), RequestError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let probe: ProbeRequest = document(&mut de)?;
    de.end().map_err(|e| {
        RequestError::Syntax(FieldError {
            pointer: String::new(),
            reason: e.to_string(),
        })
    })?;
    let under = |e: RequestError| {
        let prefix = |f: FieldError| FieldError {
            pointer: format!("/conflict{}", f.pointer),
            reason: f.reason,
        };
        match e {
            RequestError::Syntax(f) => RequestError::Syntax(prefix(f)),
            RequestError::Shape(f) => RequestError::Shape(prefix(f)),
            RequestError::Semantic(f) => RequestError::Semantic(prefix(f)),
        }
    };
    // Through the conflict's own parse, so that it is checked (and trimmed) the same way.
    let body = serde_json::to_vec(&probe.conflict)
        .map_err(|e| semantic("/conflict".into(), format!("cannot be read back: {e}")))?;
    let parsed =
        super::request::parse_request_at(&body, max_deadline_s, limits, arrival).map_err(under)?;
    let (req, conflict) = (parsed.request, parsed.conflict);
    let trials = probe
        .orders
        .iter()
        .enumerate()
        .map(|(k, t)| trial(&conflict, k, t))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((req, conflict, trials, probe.complete))
}

/// One trial in the core's terms: its aircraft by callsign, its orders by effect.
fn trial(conflict: &Conflict, k: usize, t: &TrialRequest) -> Result<Trial, RequestError> {
    let name = t.callsign.trim();
    let Some(aircraft) = conflict.aircraft.iter().position(|a| a.callsign == name) else {
        return Err(semantic(
            format!("/orders/{k}/callsign"),
            format!("'{name}' is not a callsign of the conflict"),
        ));
    };
    if t.orders.is_empty() {
        return Err(semantic(
            format!("/orders/{k}/orders"),
            "has no orders: leave the aircraft out to keep it on its direct flight",
        ));
    }
    let ac = &conflict.aircraft[aircraft];
    let orders = t
        .orders
        .iter()
        .enumerate()
        .map(|(j, o)| planned(ac, o, &format!("/orders/{k}/orders/{j}")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Trial { aircraft, orders })
}

/// A trial order as a planned one; `at` is its pointer.
fn planned(ac: &Aircraft, o: &TrialOrderRequest, at: &str) -> Result<PlannedOrder, RequestError> {
    let need = |v: Option<f64>, field: &str| {
        v.ok_or_else(|| {
            semantic(
                format!("{at}/{field}"),
                format!("is required for a {:?} order", o.kind.as_str()),
            )
        })
    };
    let turn = || -> Result<f64, RequestError> {
        let deg = need(o.turn_deg, "turn_deg")?;
        match o.turn_direction {
            Some(TurnDirection::Left) => Ok(-deg),
            Some(TurnDirection::Right) => Ok(deg),
            None => Err(semantic(
                format!("{at}/turn_direction"),
                "is required for a turn",
            )),
        }
    };
    let kind = match o.kind {
        OrderKindName::Turn => PlannedKind::Turn { turn_deg: turn()? },
        OrderKindName::Speed => PlannedKind::Speed {
            speed_kt: need(o.speed_kt, "speed_kt")?,
        },
        OrderKindName::TurnAndSpeed => PlannedKind::TurnAndSpeed {
            turn_deg: turn()?,
            speed_kt: need(o.speed_kt, "speed_kt")?,
        },
        OrderKindName::Climb => PlannedKind::Climb {
            level_ft: need(o.level_ft, "level_ft")?,
        },
        OrderKindName::Descend => PlannedKind::Descend {
            level_ft: need(o.level_ft, "level_ft")?,
        },
        OrderKindName::Direct => {
            let last = ac.route.len().saturating_sub(1);
            let to = match &o.waypoint {
                None => last,
                Some(w) => (0..ac.route.len())
                    .find(|&p| waypoint_name(&ac.route, p) == w.trim())
                    .ok_or_else(|| {
                        semantic(
                            format!("{at}/waypoint"),
                            format!("'{w}' is not a point of this aircraft's route"),
                        )
                    })?,
            };
            PlannedKind::Direct {
                to: u8::try_from(to)
                    .map_err(|_| semantic(format!("{at}/waypoint"), "is too far down the route"))?,
                speed_kt: o.speed_kt.unwrap_or(ac.exit_speed_kt),
            }
        }
    };
    Ok(PlannedOrder { t_s: o.t_s, kind })
}

/// A trial the core refused, as a 422 naming its field.
pub fn probe_error(e: &ProbeError) -> RequestError {
    let at = format!("/orders/{}", e.trial);
    let pointer = match &e.error {
        TrialError::UnknownAircraft | TrialError::Locked | TrialError::Twice => {
            format!("{at}/callsign")
        }
        TrialError::Past { order, .. } | TrialError::BeforeFreeze { order, .. } => {
            format!("{at}/orders/{order}/t_s")
        }
        // The model names `planned/{order}/{field}`, its field `to` the wire's `waypoint`.
        TrialError::Invalid(m) => {
            let field = m.field.strip_prefix("planned").unwrap_or(&m.field);
            let field = field
                .strip_suffix("/to")
                .map_or(field.to_string(), |f| format!("{f}/waypoint"));
            format!("{at}/orders{field}")
        }
        TrialError::Unflyable => format!("{at}/orders"),
    };
    let reason = match &e.error {
        TrialError::Invalid(m) => m.reason.clone(),
        other => other.to_string(),
    };
    semantic(pointer, reason)
}

/// The answer of `POST /v1/probe`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeDto {
    /// Every pair keeps the minima over the horizon, the trial orders flown and the others
    /// on their direct flights.
    pub separated: bool,
    /// Every loss of separation, pair and times (3-D, as flown), empty when separated.
    pub losses: Vec<LossDto>,
    pub total_fuel_kg: f64,
    /// Over every aircraft's direct flight, kg.
    pub extra_fuel_kg: f64,
    pub min_separation_nm: Option<f64>,
    /// The picture flown, as an advisory (`solver: probe`), checked by the independent
    /// verify like every advisory.
    pub flown: AdvisoryDto,
    /// Only when the probe asked for it (`complete: true`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub completion: Option<CompletionDto>,
}

/// The best completion around the trial orders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompletionDto {
    /// A separated plan of the others was found (then `advisory` holds it, checked).
    pub found: bool,
    /// Why the search stopped short, when it did (`null`: it searched every discretisation
    /// it was given).
    pub stopped: Option<AbandonReason>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub advisory: Option<AdvisoryDto>,
    /// Its fuel less the trial picture's, kg (what completing costs beyond the trial).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extra_fuel_kg: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use lumberjack_core::scenario::{self, Noise};

    fn request() -> ConflictRequest {
        ConflictRequest::from_spec(&scenario::roundabout(3, 1, Noise::PAPER))
    }

    #[test]
    fn movers_must_be_callsigns_of_the_request() {
        let mut req = request();
        req.prefer_moving = vec!["NOPE".into()];
        let e = req.check_movers().expect_err("unknown");
        assert_eq!(e.field().pointer, "/prefer_moving/0");
        let first = req.aircraft[0].callsign.clone();
        req.prefer_moving = vec![first.clone()];
        req.avoid_moving = vec![first.clone()];
        assert_eq!(
            req.check_movers().expect_err("both").field().pointer,
            "/prefer_moving/0"
        );
        req.avoid_moving.clear();
        req.check_movers().expect("fine");
        assert_eq!(req.choice().prefer_moving, vec![first]);
        req.alternatives = Some(false);
        assert!(req.choice().labels().is_empty());
    }

    fn probe_body(orders: serde_json::Value) -> Vec<u8> {
        serde_json::to_vec(&serde_json::json!({"conflict": request(), "orders": orders}))
            .expect("json")
    }

    fn refused(orders: serde_json::Value) -> String {
        let arrival = Arrival::unchecked(super::super::time::WireTime::now());
        match parse_probe(&probe_body(orders), 20.0, &Limits::default(), &arrival) {
            Err(e) => e.field().pointer.clone(),
            Ok(_) => panic!("accepted"),
        }
    }

    #[test]
    fn probe_documents_name_the_field_they_get_wrong() {
        let cs = request().aircraft[0].callsign.clone();
        assert_eq!(
            refused(serde_json::json!([{"callsign": "NOPE", "orders": []}])),
            "/orders/0/callsign"
        );
        assert_eq!(
            refused(
                serde_json::json!([{"callsign": cs, "orders": [{"t_s": 60, "kind": "turn", "turn_deg": 20}]}])
            ),
            "/orders/0/orders/0/turn_direction"
        );
        assert_eq!(
            refused(
                serde_json::json!([{"callsign": cs, "orders": [{"t_s": 60, "kind": "direct", "waypoint": "ZZZ"}]}])
            ),
            "/orders/0/orders/0/waypoint"
        );
        assert_eq!(
            refused(
                serde_json::json!([{"callsign": cs, "orders": [{"t_s": 60, "kind": "hover"}]}])
            ),
            "/orders/0/orders/0/kind"
        );
        assert_eq!(
            refused(serde_json::json!([{"callsign": cs, "orders": []}])),
            "/orders/0/orders"
        );
    }
}
