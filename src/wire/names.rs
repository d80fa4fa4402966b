//! The names values take on the wire. Each core enum is mapped once to its wire enum, through
//! `wire_names!` (one spelling, the same for serde and `as_str`); `wire_names_are_the_serde_names`
//! and the contract test (`tests/it/openapi_contract.rs`) hold them to `api/openapi.yaml`.
//! Depends on nothing else of the wire.

use lumberjack_core::alternatives::Label;
use lumberjack_core::anytime::{ClusterState, DriverStop, Producer, RungSolver};

use lumberjack_core::model::{FuelModel, ModelSource};
use lumberjack_core::search::{Solver, StopReason};

use serde::{Deserialize, Serialize};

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
        // Read from a string first, so that a value of any other JSON type is a shape
        // error of its field (a 422 with its pointer), as an unknown word is.
        #[serde(try_from = "String")]
        pub enum $name {
            $($(#[$vmeta])* #[serde(rename = $wire)] $variant,)+
        }

        impl TryFrom<String> for $name {
            type Error = String;
            fn try_from(s: String) -> Result<Self, String> {
                $name::ALL
                    .iter()
                    .copied()
                    .find(|v| v.as_str() == s)
                    .ok_or_else(|| unknown_word(&s, $name::ALL.iter().map(|v| v.as_str())))
            }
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

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

/// The refusal of a word outside a closed set, in serde's words for an unknown variant.
fn unknown_word<'a>(got: &str, words: impl Iterator<Item = &'a str>) -> String {
    let quoted: Vec<String> = words.map(|w| format!("`{w}`")).collect();
    match quoted.as_slice() {
        [one] => format!("unknown variant `{got}`, expected {one}"),
        [a, b] => format!("unknown variant `{got}`, expected {a} or {b}"),
        _ => format!(
            "unknown variant `{got}`, expected one of {}",
            quoted.join(", ")
        ),
    }
}

wire_names! {
    /// The search a request asks each rung of the anytime ladder to run (`solver`): the
    /// same words an advisory's `solver` ([`ProducerName`]) answers with.
    pub enum SolverName {
        /// The fastest exact search (the default).
        Exact => "exact",
        /// The paper's SBF (Algorithm 1): the design's "anytime iterative SBF".
        SbfClassic => "sbf-classic",
    }
}

/// The one mapping to the core's rung search.
impl From<SolverName> for RungSolver {
    fn from(name: SolverName) -> Self {
        match name {
            SolverName::Exact => RungSolver::Exact,
            SolverName::SbfClassic => RungSolver::SbfClassic,
        }
    }
}

wire_names! {
    /// What found an advisory: its `solver`.
    pub enum ProducerName {
        Greedy => "greedy",
        Exact => "exact",
        SbfClassic => "sbf-classic",
        /// Only from `lumberjack solve --solver toulbar2` (one discretisation, offline).
        Toulbar2 => "toulbar2",
        /// The direct flights are already separated.
        Direct => "direct",
        Lns => "lns",
        BestEffort => "best_effort",
        CarriedOver => "carried_over",
        /// The trial orders of `POST /v1/probe`, flown as given.
        Probe => "probe",
    }
}

/// The one mapping from the core's producers.
impl From<Producer> for ProducerName {
    fn from(p: Producer) -> Self {
        match p {
            Producer::Solver(Solver::Greedy) => ProducerName::Greedy,
            Producer::Solver(Solver::Exact) => ProducerName::Exact,
            Producer::Solver(Solver::SbfClassic) => ProducerName::SbfClassic,
            Producer::Solver(Solver::Toulbar2) => ProducerName::Toulbar2,
            Producer::Direct => ProducerName::Direct,
            Producer::Lns => ProducerName::Lns,
            Producer::BestEffort => ProducerName::BestEffort,
            Producer::CarriedOver => ProducerName::CarriedOver,
        }
    }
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
    /// Which way a turn goes: the `turn_direction` of an order (its `turn_deg` is unsigned).
    pub enum TurnDirection {
        Left => "left",
        Right => "right",
    }
}

impl TurnDirection {
    /// The side of a signed turn (positive right, as the core signs them).
    pub fn of_turn_deg(turn_deg: f64) -> Self {
        if turn_deg < 0.0 {
            TurnDirection::Left
        } else {
            TurnDirection::Right
        }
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
        /// The step budget ran out: only offline (`lumberjack solve`, `bench`), as the
        /// service never sets a step budget. The same word as a rung's `progress` reason.
        Steps => "steps",
    }
}

/// The one mapping from the driver's stop.
impl From<DriverStop> for DoneReason {
    fn from(stop: DriverStop) -> Self {
        match stop {
            DriverStop::Deadline => DoneReason::Deadline,
            DriverStop::Steps => DoneReason::Steps,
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
        check(SolverName::ALL, |k| k.as_str());
        check(TurnDirection::ALL, |k| k.as_str());
        check(ProducerName::ALL, |k| k.as_str());
        // One spelling: the core's name of a solver (the CLI's `--solver`, results) is the
        // wire's, for a request and for the advisory it produces.
        for s in Solver::ALL {
            assert_eq!(ProducerName::from(Producer::Solver(s)).as_str(), s.name());
        }
        for n in SolverName::ALL {
            let searched = Producer::Solver(RungSolver::from(*n).solver());
            assert_eq!(ProducerName::from(searched).as_str(), n.as_str());
        }
        for p in [
            Producer::Direct,
            Producer::Lns,
            Producer::BestEffort,
            Producer::CarriedOver,
        ] {
            assert_eq!(ProducerName::from(p).as_str(), p.name());
        }
        assert_eq!(DoneReason::from(DriverStop::Steps), DoneReason::Steps);
        assert_eq!(AbandonReason::from(StopReason::Steps), AbandonReason::Steps);
    }
}
