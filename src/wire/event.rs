//! Event payloads (`advisory`, `progress`, `done`, `refused`) and the warnings of a request:
//! the core's results made into the documents of `api/openapi.yaml`, with their instants and
//! true headings from an [`AdvisoryContext`]. Reads a request only for its assumptions; parses
//! nothing.

use super::names::{
    AbandonReason, AlternativeLabel, ClusterStateName, DoneReason, FuelModelName, MassSourceName,
    ModelSourceName, OrderKindName, ProducerName, ProgressPhase, RefusedCheck, RefusedSource,
    TurnDirection,
};
use super::request::ConflictRequest;
use super::time::WireTime;
use lumberjack_core::advisory::{Advisory, AircraftAdvisory, Breakpoint, SpokenOrder};
use lumberjack_core::anytime::{
    ClusterState, ClusterView, Improvement, Phase, Progress, RungBound,
};

use lumberjack_core::geometry::{LocalProjection, PointNm};
use lumberjack_core::model::{Conflict, ModelWarning, PerformanceModel};
use lumberjack_core::trajectory::{Discretisation, OrderKind};

use serde::{Deserialize, Serialize};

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
    pub turn_direction: Option<TurnDirection>,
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
    pub solver: ProducerName,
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
    /// The latest alternative of each label shown so far (issue 24), against this
    /// advisory; stamped by the event log when it sends it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub alternatives: Vec<AlternativeSummaryDto>,
}

/// One label's latest alternative, as each advisory lists it (its plan is in the
/// `alternative` event of that `alternative_seq`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlternativeSummaryDto {
    pub label: AlternativeLabel,
    pub alternative_seq: u64,
    pub aircraft_moved: usize,
    pub orders: usize,
    pub cost_g: i64,
    /// Against the advisory that carries it, kg.
    pub extra_fuel_kg: f64,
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
    let side = |d: i16| Some(TurnDirection::of_turn_deg(f64::from(d)));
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

/// What found an advisory, for its wire form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Found {
    pub solver: ProducerName,
    pub discretisation: Discretisation,
    pub proven_optimal: bool,
    pub cost_g: i64,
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
        let found = Found {
            solver: imp.producer.into(),
            discretisation: imp.discretisation,
            proven_optimal: imp.proven_optimal,
            cost_g: imp.cost_g,
        };
        AdvisoryDto {
            sector: SectorDto::of(imp),
            ..Self::from_advisory(&imp.advisory, found, ctx)
        }
    }

    /// The wire form of an advisory found as `found` says (an improvement's, an
    /// alternative's, a probe's), not yet stamped, with no sector.
    pub fn from_advisory(a: &Advisory, found: Found, ctx: &AdvisoryContext) -> Self {
        AdvisoryDto {
            seq: 0,
            elapsed_ms: 0,
            emitted_at: ctx.assumptions.state_time,
            solver: found.solver,
            discretisation: found.discretisation.into(),
            proven_optimal: found.proven_optimal,
            cost_g: found.cost_g,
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
            sector: None,
            alternatives: Vec::new(),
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
    /// What found it; None when the stored copy does not read as an advisory.
    pub solver: Option<ProducerName>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{parse_conflict, validate_spec};
    use lumberjack_core::model::{Limits, Position};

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
}
