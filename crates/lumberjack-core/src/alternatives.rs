//! The controller's choice (issue 24): beside the least-fuel plan, the best plans by other
//! measures over the same search space. Operational tools show a controller the best
//! resolution of each kind (EUROCONTROL's CORA ranks one per manoeuvre type), and field
//! studies find controllers prefer few, single-instruction clearances; the least-fuel plan
//! gives each aircraft it moves two or three orders.
//!
//! Each [`Label`] is a search over one rung's trajectory sets and compatibility oracle, the
//! ones the least-fuel search built (nothing is generated again):
//! - [`Label::FewestClearances`]: fewest aircraft manoeuvred, then fewest orders, then fuel.
//!   By growing sets of movers that cover every pair in loss on the direct flights (the
//!   others held at them), and for each set by growing order counts, the exact search
//!   ([`exact_within`]) for the least fuel at each count.
//! - [`Label::HorizontalOnly`], [`Label::VerticalOnly`], [`Label::SpeedOnly`]: the least fuel
//!   with every manoeuvre of that one kind (the direct order back to the route, which ends
//!   every manoeuvred trajectory, counts as the resumption, not as a manoeuvre).
//! - [`Label::PreferredMovers`]: the least fuel moving only the aircraft the controller
//!   named (`prefer_moving`; all when none are named), never those in `avoid_moving`.
//!
//! An aircraft is *moved* when its trajectory is not its direct flight; its orders are then
//! every order of its trajectory (the manoeuvres and the resumption). Nothing here does I/O
//! or reads a clock but through the [`Meter`].

use crate::model::Conflict;
use crate::search::exact::{exact_within, HeldRows};
use crate::search::{Meter, Solution, StopReason};
use crate::separation::Separation;
use crate::trajectory::{OrderKind, TrajectorySet};

/// What an alternative optimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Label {
    FewestClearances,
    HorizontalOnly,
    VerticalOnly,
    SpeedOnly,
    PreferredMovers,
}

impl Label {
    pub const ALL: [Label; 5] = [
        Label::FewestClearances,
        Label::HorizontalOnly,
        Label::VerticalOnly,
        Label::SpeedOnly,
        Label::PreferredMovers,
    ];

    /// The name in results, on the wire and on the client's command line.
    pub fn name(self) -> &'static str {
        match self {
            Label::FewestClearances => "fewest-clearances",
            Label::HorizontalOnly => "horizontal-only",
            Label::VerticalOnly => "vertical-only",
            Label::SpeedOnly => "speed-only",
            Label::PreferredMovers => "preferred-movers",
        }
    }

    /// The one manoeuvre kind a type-only label allows.
    fn kind(self) -> Option<Kind> {
        match self {
            Label::HorizontalOnly => Some(Kind::Horizontal),
            Label::VerticalOnly => Some(Kind::Vertical),
            Label::SpeedOnly => Some(Kind::Speed),
            Label::FewestClearances | Label::PreferredMovers => None,
        }
    }
}

impl std::str::FromStr for Label {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Label::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| format!("unknown alternative '{s}'"))
    }
}

/// The manoeuvre kinds of the type-only labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Horizontal,
    Vertical,
    Speed,
}

/// Which alternatives a solve searches for, and the controller's movers by callsign.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Choice {
    /// Search the alternatives at all (off: the least-fuel stream alone, as before).
    pub alternatives: bool,
    /// Only these aircraft may move in the preferred-movers plan (empty: any).
    pub prefer_moving: Vec<String>,
    /// These aircraft keep their direct flights in the preferred-movers plan.
    pub avoid_moving: Vec<String>,
}

impl Choice {
    /// No alternatives.
    pub fn none() -> Self {
        Self::default()
    }

    /// Every label, the preferred movers only when the controller named some.
    pub fn all(prefer_moving: Vec<String>, avoid_moving: Vec<String>) -> Self {
        Self {
            alternatives: true,
            prefer_moving,
            avoid_moving,
        }
    }

    /// The labels to search, in the order they are searched (the cheapest first).
    pub fn labels(&self) -> Vec<Label> {
        if !self.alternatives {
            return Vec::new();
        }
        let named = !self.prefer_moving.is_empty() || !self.avoid_moving.is_empty();
        Label::ALL
            .into_iter()
            .filter(|&l| l != Label::PreferredMovers || named)
            .collect()
    }

    /// The movers as aircraft indices of `conflict` (callsigns it does not hold are left
    /// out: the shell refuses them before a solve starts).
    pub fn movers(&self, conflict: &Conflict) -> Movers {
        let index = |names: &[String]| -> Vec<usize> {
            names
                .iter()
                .filter_map(|n| conflict.aircraft.iter().position(|a| &a.callsign == n))
                .collect()
        };
        Movers {
            prefer: index(&self.prefer_moving),
            avoid: index(&self.avoid_moving),
        }
    }
}

/// The controller's movers, as aircraft indices.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Movers {
    /// Empty: any aircraft may move.
    pub prefer: Vec<usize>,
    pub avoid: Vec<usize>,
}

impl Movers {
    fn may_move(&self, i: usize) -> bool {
        (self.prefer.is_empty() || self.prefer.contains(&i)) && !self.avoid.contains(&i)
    }
}

/// An alternative: a separated solution of the rung, and what the controller compares.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    pub label: Label,
    pub solution: Solution,
    /// Aircraft given at least one order.
    pub aircraft_moved: usize,
    /// Orders over every aircraft (manoeuvres and resumptions).
    pub orders: usize,
}

impl Plan {
    fn new(sep: &Separation<'_>, label: Label, solution: Solution) -> Self {
        let sets: Vec<&TrajectorySet> = (0..sep.aircraft()).map(|i| sep.set(i)).collect();
        Self::of(&sets, label, solution)
    }

    /// The plan `solution` over `sets`, counted for `label`.
    pub fn of(sets: &[&TrajectorySet], label: Label, solution: Solution) -> Self {
        let (mut aircraft_moved, mut orders) = (0, 0);
        for (&set, &v) in sets.iter().zip(&solution.choice) {
            let o = orders_of(set, v);
            aircraft_moved += usize::from(o > 0);
            orders += o;
        }
        Self {
            label,
            solution,
            aircraft_moved,
            orders,
        }
    }

    /// What the label minimises, lexicographically: smaller is better.
    pub fn rank(&self) -> (usize, usize, i64) {
        match self.label {
            Label::FewestClearances => (self.aircraft_moved, self.orders, self.solution.cost_g),
            _ => (0, 0, self.solution.cost_g),
        }
    }

    /// True when this plan is strictly better than `other` by its label's measure.
    pub fn beats(&self, other: &Plan) -> bool {
        self.rank() < other.rank()
    }
}

/// How a label's search ended: its best plan, and why it stopped before proving it best
/// (`None`: the plan is the label's optimum in this rung, or the rung has none).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Searched {
    pub plan: Option<Plan>,
    pub stopped: Option<StopReason>,
}

/// The orders of trajectory `v`: none on the direct flight, all of them otherwise.
fn orders_of(set: &TrajectorySet, v: usize) -> usize {
    if set.direct_index == Some(v) {
        0
    } else {
        set.orders_of(v).len()
    }
}

/// True when every manoeuvre of trajectory `v` is of `kind` (the direct flight has none).
fn all_of_kind(set: &TrajectorySet, v: usize, kind: Kind) -> bool {
    set.orders_of(v).iter().all(|o| match o.kind {
        OrderKind::Direct { .. } => true,
        OrderKind::Turn { .. } => kind == Kind::Horizontal,
        OrderKind::Speed { .. } => kind == Kind::Speed,
        OrderKind::Climb { .. } | OrderKind::Descend { .. } => kind == Kind::Vertical,
        OrderKind::TurnAndSpeed { .. } => false,
    })
}

/// True when `choice` over `sets` is a plan `label` allows (every plan is one of the fewest
/// clearances' candidates): the least-fuel plan then stands for the label when it beats the
/// label's own, so that no alternative shown is worse by its measure than the plan beside it.
pub fn qualifies(sets: &[&TrajectorySet], label: Label, movers: &Movers, choice: &[usize]) -> bool {
    sets.iter()
        .zip(choice)
        .enumerate()
        .all(|(i, (&set, &v))| match label {
            Label::FewestClearances => true,
            Label::PreferredMovers => movers.may_move(i) || set.direct_index == Some(v),
            Label::HorizontalOnly | Label::VerticalOnly | Label::SpeedOnly => {
                label.kind().is_some_and(|k| all_of_kind(set, v, k))
            }
        })
}

/// The bitset of the trajectories of `set` that `keep` accepts.
fn bitset(set: &TrajectorySet, keep: impl Fn(usize) -> bool) -> Vec<u64> {
    let mut mask = vec![0u64; set.len().div_ceil(64)];
    for v in (0..set.len()).filter(|&v| keep(v)) {
        mask[v / 64] |= 1 << (v % 64);
    }
    mask
}

/// The best plan of `label` over the rung `sep` (its sets sorted by cost, as generated).
pub fn search(
    sep: &Separation<'_>,
    label: Label,
    movers: &Movers,
    meter: &mut Meter<'_>,
) -> Searched {
    let n = sep.aircraft();
    let allowed: Vec<Vec<u64>> = match label {
        Label::FewestClearances => return fewest_clearances(sep, meter),
        Label::PreferredMovers => (0..n)
            .map(|i| {
                let set = sep.set(i);
                let free = movers.may_move(i);
                bitset(set, |v| free || set.direct_index == Some(v))
            })
            .collect(),
        Label::HorizontalOnly | Label::VerticalOnly | Label::SpeedOnly => {
            let kind = label.kind().unwrap_or(Kind::Horizontal);
            (0..n)
                .map(|i| bitset(sep.set(i), |v| all_of_kind(sep.set(i), v, kind)))
                .collect()
        }
    };
    let out = exact_within(sep, &allowed, None, &mut HeldRows::new(sep), meter);
    Searched {
        plan: out.best.map(|s| Plan::new(sep, label, s)),
        stopped: out.stopped,
    }
}

/// The most orders a trajectory can carry: four manoeuvres and the resumption.
const MAX_ORDERS_PER_AIRCRAFT: usize = 5;

/// Fewest aircraft moved, then fewest orders, then the least fuel. A set of movers can
/// resolve the conflict only if it touches every pair that loses separation on the direct
/// flights (the others fly them), so sets are enumerated by size, those that miss a pair
/// skipped; the first size with a plan is the fewest.
fn fewest_clearances(sep: &Separation<'_>, meter: &mut Meter<'_>) -> Searched {
    let n = sep.aircraft();
    let direct: Vec<Option<usize>> = (0..n).map(|i| sep.set(i).direct_index).collect();
    let forced: Vec<usize> = (0..n).filter(|&i| direct[i].is_none()).collect();
    let mut losses: Vec<(usize, usize)> = Vec::new();
    for i in 0..n {
        for j in (i + 1)..n {
            if let (Some(a), Some(b)) = (direct[i], direct[j]) {
                if !sep.compatible(i, a, j, b) {
                    losses.push((i, j));
                }
            }
        }
    }
    let optional: Vec<usize> = (0..n).filter(|&i| direct[i].is_some()).collect();
    let mut best: Option<Plan> = None;
    for k in 0..=optional.len() {
        for extra in combinations(&optional, k) {
            // A clock check per set of movers: their searches may each be a few steps.
            if let Err(r) = meter.flush() {
                return Searched {
                    plan: best,
                    stopped: Some(r),
                };
            }
            let mut movers = forced.clone();
            movers.extend(extra);
            if !losses
                .iter()
                .all(|(i, j)| movers.contains(i) || movers.contains(j))
            {
                continue;
            }
            match least_orders(sep, &movers, &direct, meter) {
                Ok(Some(plan)) if best.as_ref().is_none_or(|b| plan.beats(b)) => best = Some(plan),
                Ok(_) => {}
                Err(r) => {
                    return Searched {
                        plan: best,
                        stopped: Some(r),
                    }
                }
            }
        }
        if best.is_some() {
            break;
        }
    }
    Searched {
        plan: best,
        stopped: None,
    }
}

/// The subsets of `items` of size `k`, in lexicographic order.
fn combinations(items: &[usize], k: usize) -> Vec<Vec<usize>> {
    if k == 0 {
        return vec![Vec::new()];
    }
    let mut out = Vec::new();
    for (p, &first) in items.iter().enumerate() {
        for mut rest in combinations(&items[p + 1..], k - 1) {
            rest.insert(0, first);
            out.push(rest);
        }
    }
    out
}

/// Every aircraft of `movers` manoeuvred, the others on their direct flights: the plan with
/// the fewest orders, then the least fuel. Order counts are tried by growing total, each
/// split of a total over the movers an exact search of the least fuel with each mover held
/// to trajectories of exactly its count.
fn least_orders(
    sep: &Separation<'_>,
    movers: &[usize],
    direct: &[Option<usize>],
    meter: &mut Meter<'_>,
) -> Result<Option<Plan>, StopReason> {
    let n = sep.aircraft();
    let k = movers.len();
    let mut rows = HeldRows::new(sep);
    for total in k..=k * MAX_ORDERS_PER_AIRCRAFT {
        let mut best: Option<Solution> = None;
        for counts in splits(total, k, MAX_ORDERS_PER_AIRCRAFT) {
            let allowed: Vec<Vec<u64>> = (0..n)
                .map(|i| {
                    let set = sep.set(i);
                    match movers.iter().position(|&m| m == i) {
                        Some(p) => bitset(set, |v| {
                            direct[i] != Some(v) && set.orders_of(v).len() == counts[p]
                        }),
                        None => bitset(set, |v| direct[i] == Some(v)),
                    }
                })
                .collect();
            let ub = best.as_ref().map(|b| b.cost_g);
            let out = exact_within(sep, &allowed, ub, &mut rows, meter);
            if let Some(r) = out.stopped {
                return Err(r);
            }
            if let Some(s) = out.best {
                best = Some(s);
            }
        }
        if let Some(s) = best {
            return Ok(Some(Plan::new(sep, Label::FewestClearances, s)));
        }
    }
    Ok(None)
}

/// The ways to write `total` as `k` counts in `1..=most`, in lexicographic order.
fn splits(total: usize, k: usize, most: usize) -> Vec<Vec<usize>> {
    if k == 0 {
        return if total == 0 {
            vec![Vec::new()]
        } else {
            Vec::new()
        };
    }
    let mut out = Vec::new();
    for first in 1..=most.min(total) {
        for mut rest in splits(total - first, k - 1, most) {
            rest.insert(0, first);
            out.push(rest);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};
    use crate::scenario::{self, Noise};
    use crate::search::tests::sets_for;
    use crate::search::Budget;
    use crate::trajectory::Discretisation;

    /// Every complete assignment, the best of `label` by its rank: the oracle.
    fn brute_force(sep: &Separation<'_>, label: Label, movers: &Movers) -> Option<Plan> {
        let n = sep.aircraft();
        let mut best: Option<Plan> = None;
        let mut choice = vec![0usize; n];
        fn rec(
            sep: &Separation<'_>,
            k: usize,
            choice: &mut Vec<usize>,
            label: Label,
            movers: &Movers,
            best: &mut Option<Plan>,
        ) {
            let n = sep.aircraft();
            if k == n {
                let plan = Plan::new(sep, label, Solution::from_choice(sep, choice.clone()));
                if best.as_ref().is_none_or(|b| plan.beats(b)) {
                    *best = Some(plan);
                }
                return;
            }
            let set = sep.set(k);
            for v in 0..set.len() {
                let ok = match label {
                    Label::PreferredMovers => movers.may_move(k) || set.direct_index == Some(v),
                    Label::FewestClearances => true,
                    _ => all_of_kind(set, v, label.kind().expect("a type label")),
                };
                if ok && (0..k).all(|i| sep.compatible(i, choice[i], k, v)) {
                    choice[k] = v;
                    rec(sep, k + 1, choice, label, movers, best);
                }
            }
        }
        rec(sep, 0, &mut choice, label, movers, &mut best);
        best
    }

    fn check(spec: &crate::model::ConflictSpec, d: Discretisation, movers: &Movers) {
        let c = Conflict::new(spec, &Limits::default()).expect("valid");
        let sets = sets_for(&c, d);
        let sep = Separation::new(&c, sets.iter().collect(), 5.0);
        for label in Label::ALL {
            let got = search(&sep, label, movers, &mut Budget::unlimited().meter());
            assert_eq!(got.stopped, None, "{label:?}");
            let want = brute_force(&sep, label, movers);
            let rank = |p: &Option<Plan>| p.as_ref().map(Plan::rank);
            assert_eq!(rank(&got.plan), rank(&want), "{label:?} at {d}");
            if let Some(p) = &got.plan {
                assert!(p.solution.is_feasible(&sep), "{label:?}");
                let sets: Vec<&TrajectorySet> = (0..sep.aircraft()).map(|i| sep.set(i)).collect();
                assert!(
                    qualifies(&sets, label, movers, &p.solution.choice),
                    "{label:?}"
                );
                let again = Plan::new(&sep, label, p.solution.clone());
                assert_eq!(again.rank(), p.rank(), "{label:?}: its figures add up");
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
        /// On random small instances, every label's search finds the oracle's best by the
        /// label's own measure.
        #[test]
        fn every_label_agrees_with_brute_force(
            seed in 0u64..10_000,
            kind in 0usize..3,
            n in 2usize..4,
            segments in 1u8..3,
            named in 0usize..3,
        ) {
            let spec = scenario::Benchmark::ALL[kind].spec(n, seed);
            let movers = match named {
                0 => Movers { prefer: vec![0], avoid: Vec::new() },
                1 => Movers { prefer: Vec::new(), avoid: vec![1] },
                _ => Movers::default(),
            };
            // Two orders where the brute force stays small (two aircraft at two segments).
            let orders = if n == 2 { segments } else { 1 };
            check(&spec, Discretisation::new(segments, orders, 1), &movers);
        }
    }

    /// Two aircraft head on: one of them turning alone is enough, so the fewest-clearances
    /// plan moves one aircraft, and never more than the least-fuel plan does.
    #[test]
    fn fewest_clearances_moves_one_aircraft_on_a_two_aircraft_conflict() {
        let c = Conflict::new(
            &scenario::roundabout(2, 1, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let sets = sets_for(&c, Discretisation::new(2, 1, 1));
        let sep = Separation::new(&c, sets.iter().collect(), 5.0);
        let got = search(
            &sep,
            Label::FewestClearances,
            &Movers::default(),
            &mut Budget::unlimited().meter(),
        );
        let plan = got.plan.expect("a plan");
        assert_eq!(plan.aircraft_moved, 1);
        assert_eq!(plan.orders, 2, "one manoeuvre and its resumption");
    }

    /// Avoiding every aircraft leaves no plan for a conflict on the direct flights; a
    /// cancelled budget stops the search instead of answering.
    #[test]
    fn preferred_movers_honours_the_names_and_the_budget() {
        let c = Conflict::new(
            &scenario::roundabout(3, 2, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid");
        let sets = sets_for(&c, Discretisation::new(2, 1, 1));
        let sep = Separation::new(&c, sets.iter().collect(), 5.0);
        let everyone = Movers {
            prefer: Vec::new(),
            avoid: vec![0, 1, 2],
        };
        let got = search(
            &sep,
            Label::PreferredMovers,
            &everyone,
            &mut Budget::unlimited().meter(),
        );
        assert_eq!(got.plan, None);
        assert_eq!(got.stopped, None);
        let cancelled = Budget::unlimited();
        cancelled.cancel();
        let got = search(
            &sep,
            Label::FewestClearances,
            &Movers::default(),
            &mut cancelled.meter(),
        );
        assert_eq!(got.stopped, Some(StopReason::Cancelled));
    }

    #[test]
    fn names_round_trip_and_the_choice_lists_its_labels() {
        for l in Label::ALL {
            assert_eq!(l.name().parse::<Label>(), Ok(l));
        }
        assert!("cheapest".parse::<Label>().is_err());
        assert!(Choice::none().labels().is_empty());
        assert_eq!(Choice::all(Vec::new(), Vec::new()).labels().len(), 4);
        let named = Choice::all(vec!["A".into()], Vec::new());
        assert_eq!(named.labels().last(), Some(&Label::PreferredMovers));
        assert_eq!(splits(4, 2, 5), vec![vec![1, 3], vec![2, 2], vec![3, 1]]);
        assert_eq!(combinations(&[1, 2, 3], 2).len(), 3);
    }
}
