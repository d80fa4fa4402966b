//! ToulBar2 interop: on exported instances, the optimum ToulBar2 reports equals the exact
//! search's. A local run without the `toulbar2` binary skips, with a message; under `CI=true`
//! a missing binary fails the tests, since CI installs it (`scripts/install-deps.sh`) and a
//! skip there would pass without testing anything.

use std::time::Duration;

use crate::common::toulbar2_installed;
use lumberjack::toulbar2;
use lumberjack_core::model::{Conflict, Limits};
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::wcsp::{self, Toulbar2Answer};
use lumberjack_core::search::{exact, greedy, Budget, Solution};
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation, TrajectorySet};

#[test]
fn toulbar2_optimum_equals_ours() {
    if !toulbar2_installed() {
        return;
    }
    let cases = [
        (
            scenario::roundabout(3, 1, Noise::PAPER),
            Discretisation::new(2, 2, 1),
        ),
        (
            scenario::roundabout(4, 2, Noise::PAPER),
            Discretisation::new(3, 2, 1),
        ),
        (
            scenario::crossing_flows(4, 3, Noise::PAPER),
            Discretisation::new(2, 2, 2),
        ),
        (
            scenario::overtake(4, Noise::PAPER),
            Discretisation::new(3, 2, 2),
        ),
        // Vertical orders (issue 13): the same optimum on instances with level changes.
        (
            scenario::vertical(scenario::crossing_flows(4, 5, Noise::PAPER), 3),
            Discretisation::new(2, 2, 1),
        ),
        (
            scenario::vertical(scenario::roundabout(4, 6, Noise::PAPER), 4),
            Discretisation::new(2, 1, 2),
        ),
    ];
    for (k, (spec, disc)) in cases.iter().enumerate() {
        let c = Conflict::new(spec, &Limits::default()).unwrap();
        let sets: Vec<TrajectorySet> = c
            .aircraft
            .iter()
            .map(|a| generate(a, &c.zones, &c.wind, &c.execution, disc, &|| false).set)
            .collect();
        if c.levels.is_some() {
            assert!(sets
                .iter()
                .any(|s| s.orders.iter().any(|o| o.is_vertical())));
        }
        let sep = Separation::new(&c, sets.iter().collect(), 5.0);
        let budget = Budget::unlimited();
        let ours = exact(&sep, None, &mut budget.meter(), &mut |_| {});
        assert!(ours.is_complete());
        let ours = ours.best.expect("solvable");
        for with_ub in [false, true] {
            let ub = with_ub
                .then(|| {
                    let order: Vec<usize> = (0..sets.len()).collect();
                    greedy(&sep, &order, &mut budget.meter())
                        .unwrap()
                        .map(|g| g.cost_g + 1)
                })
                .flatten();
            let (text, _, _) = wcsp::export("t", &sep, ub, &mut budget.meter()).unwrap();
            match toulbar2::solve(&text, ub, Duration::from_secs(60)).unwrap() {
                Toulbar2Answer::Optimum { cost, values } => {
                    assert_eq!(cost, ours.cost_g, "case {k}, ub {ub:?}");
                    // The values map back to trajectories that are compatible and cost as much.
                    let values = values.expect("toulbar2 -s prints the solution");
                    let back = Solution::from_choice(&sep, values);
                    assert_eq!(back.cost_g, cost, "case {k}");
                    assert!(back.is_feasible(&sep), "case {k}");
                }
                other => panic!("case {k}: unexpected answer {other:?}"),
            }
        }
    }
}

#[test]
fn toulbar2_reports_no_solution_below_the_optimum() {
    if !toulbar2_installed() {
        return;
    }
    let c = Conflict::new(
        &scenario::roundabout(3, 5, Noise::PAPER),
        &Limits::default(),
    )
    .unwrap();
    let disc = Discretisation::new(2, 1, 1);
    let sets: Vec<TrajectorySet> = c
        .aircraft
        .iter()
        .map(|a| generate(a, &c.zones, &c.wind, &c.execution, &disc, &|| false).set)
        .collect();
    let sep = Separation::new(&c, sets.iter().collect(), 5.0);
    let budget = Budget::unlimited();
    let ours = exact(&sep, None, &mut budget.meter(), &mut |_| {})
        .best
        .unwrap();
    // With the top at our optimum, nothing is strictly cheaper.
    let (text, _, _) = wcsp::export("t", &sep, Some(ours.cost_g), &mut budget.meter()).unwrap();
    let answer = toulbar2::solve(&text, Some(ours.cost_g), Duration::from_secs(60)).unwrap();
    assert_eq!(answer, Toulbar2Answer::NoSolution);
}
