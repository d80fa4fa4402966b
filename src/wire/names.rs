//! The names values take on the wire. Each core enum is mapped once to its wire enum, through
//! `wire_names!` (one spelling, the same for serde and `as_str`); `wire_names_are_the_serde_names`
//! and the contract test (`tests/it/openapi_contract.rs`) hold them to `api/openapi.yaml`.
//! Depends on nothing else of the wire.

use lumberjack_core::alternatives::Label;
use lumberjack_core::anytime::{ClusterState, DriverStop, RungSolver};

use lumberjack_core::model::{FuelModel, ModelSource};
use lumberjack_core::search::StopReason;

use serde::{Deserialize, Serialize};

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

wire_names! {
    /// What an alternative optimises (issue 24): the `label` of an `alternative` event.
    pub enum AlternativeLabel {
        /// Fewest aircraft manoeuvred, then fewest orders, then the least fuel.
        FewestClearances => "fewest-clearances",
        /// The least fuel with turns only (and the direct orders back to the route).
        HorizontalOnly => "horizontal-only",
        /// The least fuel with level changes only.
        VerticalOnly => "vertical-only",
        /// The least fuel with speed changes only.
        SpeedOnly => "speed-only",
        /// The least fuel moving only the request's `prefer_moving`, never `avoid_moving`.
        PreferredMovers => "preferred-movers",
    }
}

impl From<Label> for AlternativeLabel {
    fn from(l: Label) -> Self {
        match l {
            Label::FewestClearances => AlternativeLabel::FewestClearances,
            Label::HorizontalOnly => AlternativeLabel::HorizontalOnly,
            Label::VerticalOnly => AlternativeLabel::VerticalOnly,
            Label::SpeedOnly => AlternativeLabel::SpeedOnly,
            Label::PreferredMovers => AlternativeLabel::PreferredMovers,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        check(AlternativeLabel::ALL, |k| k.as_str());
        for l in Label::ALL {
            assert_eq!(
                AlternativeLabel::from(l).as_str(),
                l.name(),
                "the core's name"
            );
        }
        assert_eq!(DoneReason::from(DriverStop::Steps), DoneReason::Deadline);
        assert_eq!(AbandonReason::from(StopReason::Steps), AbandonReason::Steps);
    }
}
