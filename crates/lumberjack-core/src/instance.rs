//! One conflict at one fixed discretisation: the WCSP instance of the method's Steps 1-3, and
//! the one entry that solves it ("this conflict, this discretisation, this solver, this budget
//! -> outcome"). The anytime driver builds its rungs here, and the CLI and the benchmarks
//! solve single discretisations here, so that generation, the memory check, the solver
//! margin and the solver dispatch exist once.
//!
//! ToulBar2 is one of the solvers, but running a process is the shell's business: the core
//! writes the `.wcsp` text and reads the answer, and a [`WcspRunner`] (implemented by the
//! shell's `toulbar2` module) runs the binary in between.
//!
//! This module does no I/O and reads no clock: time limits are the [`Budget`]'s.

use crate::advisory::{self, Advisory};
use crate::model::{Conflict, SeparationMinima};
use crate::search::budget::Charge;
use crate::search::exact::exact_parallel;
use crate::search::greedy::greedy;
use crate::search::wcsp::{self, Toulbar2Answer};
use crate::search::{sbf_classic, Budget, SearchStats, Solution, Solver, StopReason};
use crate::separation::{Separation, CHUNKS};
use crate::trajectory::{fly_planned, generate, Discretisation, TrajectorySet};

/// Added to the requested horizontal separation inside the solver (about 6 ft), so that an
/// emitted advisory keeps a margin over the minimum when the independent verify re-checks it
/// from its rounded breakpoints.
pub const SOLVER_MARGIN_NM: f64 = 0.001;

/// The vertical counterpart, ft: the solver counts a pair vertically too close while it is
/// closer than the minimum less 5e-7 ft, the service's verify while closer than the minimum
/// less 1e-6 ft. So the solver's test is the stricter one, and a pair exactly at the
/// minimum (two adjacent RVSM levels, a level-off 1,000 ft from another aircraft, with the
/// rounding of an altitude computed along a climb) is separated for both. A positive margin
/// would forbid every level change to a level 1,000 ft from other traffic (issue 13).
pub const SOLVER_MARGIN_FT: f64 = -5e-7;

/// What [`Separation::new`] holds per trajectory: its window boxes, twice (window-major for
/// rows, trajectory-major for single checks), `[f32; 4]` each. As much as the trajectory
/// itself on the large rungs, so it is charged with the sets.
pub const SEPARATION_BYTES_PER_TRAJECTORY: usize = 2 * CHUNKS * std::mem::size_of::<[f32; 4]>();

/// The trajectory sets of every aircraft of a conflict at one discretisation.
#[derive(Debug)]
pub struct Instance<'c> {
    conflict: &'c Conflict,
    discretisation: Discretisation,
    sets: Vec<TrajectorySet>,
    /// [`Instance::heap_bytes`], charged to the budget's shared account while the instance
    /// lives.
    _charge: Charge,
}

impl<'c> Instance<'c> {
    /// Step 1 for every aircraft, within the budget: stops at its deadline or cancel flag,
    /// and with [`StopReason::Memory`] as soon as the sets so far, with the oracle that will
    /// be built on them, exceed its memory limit or what is left of its shared account
    /// (checked after each aircraft, so that a rung too big for memory is given up early and
    /// what it held is given back at once).
    pub fn generate(
        conflict: &'c Conflict,
        discretisation: Discretisation,
        budget: &Budget,
    ) -> Result<Self, StopReason> {
        Self::generate_holding(conflict, discretisation, &[], budget)
    }

    /// [`Instance::generate`] with some aircraft held: `held[i]`, when given, is aircraft
    /// `i`'s set as it stands (a probe's trial orders, flown: [`crate::probe`]), the others
    /// generated. The held sets are charged with the rest.
    pub fn generate_holding(
        conflict: &'c Conflict,
        discretisation: Discretisation,
        held: &[Option<TrajectorySet>],
        budget: &Budget,
    ) -> Result<Self, StopReason> {
        let stop = || budget.check().is_err();
        let mut sets = Vec::with_capacity(conflict.aircraft.len());
        let mut charge = budget.no_charge();
        let mut bytes = 0;
        for (i, aircraft) in conflict.aircraft.iter().enumerate() {
            let set = match held.get(i).and_then(Option::as_ref) {
                Some(set) => set.clone(),
                None => {
                    let generated = generate(
                        aircraft,
                        &conflict.zones,
                        &conflict.wind,
                        &conflict.execution,
                        &discretisation,
                        &stop,
                    );
                    if generated.interrupted {
                        budget.check()?;
                    }
                    generated.set
                }
            };
            bytes += set_bytes(&set);
            budget.recharge(&mut charge, bytes)?;
            sets.push(set);
        }
        Ok(Self {
            conflict,
            discretisation,
            sets,
            _charge: charge,
        })
    }

    /// The plan the aircraft already have (a superseded advisory's): each aircraft with
    /// planned orders flies them, each other one its direct flight (trajectory 0 of its
    /// set). `None` when no aircraft has a plan, or when a plan is no longer legal.
    pub fn carried_over(
        conflict: &'c Conflict,
        budget: &Budget,
    ) -> Result<Option<Self>, StopReason> {
        if conflict.aircraft.iter().all(|a| a.planned.is_empty()) {
            return Ok(None);
        }
        let discretisation = Discretisation::new(1, 0, 1);
        let mut sets = Vec::with_capacity(conflict.aircraft.len());
        let (mut charge, mut bytes) = (budget.no_charge(), 0);
        let (zones, wind, exec) = (&conflict.zones, &conflict.wind, &conflict.execution);
        for aircraft in &conflict.aircraft {
            let set = if aircraft.planned.is_empty() {
                generate(aircraft, zones, wind, exec, &discretisation, &|| false).set
            } else {
                match fly_planned(aircraft, zones, wind, exec) {
                    Some(set) => set,
                    None => return Ok(None),
                }
            };
            if set.is_empty() {
                return Ok(None);
            }
            bytes += set_bytes(&set);
            budget.recharge(&mut charge, bytes)?;
            sets.push(set);
        }
        Ok(Some(Self {
            conflict,
            discretisation,
            sets,
            _charge: charge,
        }))
    }

    pub fn discretisation(&self) -> Discretisation {
        self.discretisation
    }

    pub fn sets(&self) -> Vec<&TrajectorySet> {
        self.sets.iter().collect()
    }

    /// Legal trajectories per aircraft.
    pub fn trajectory_counts(&self) -> Vec<usize> {
        self.sets.iter().map(TrajectorySet::len).collect()
    }

    /// Fuel of every aircraft flying direct, kg: costs above it are the paper's "extra fuel".
    pub fn direct_fuel_kg(&self) -> f64 {
        self.sets.iter().map(|s| s.direct_fuel_kg).sum()
    }

    /// Bytes held by the sets and by the [`Separation`] built on them: what the instance
    /// charges to the memory budget.
    pub fn heap_bytes(&self) -> usize {
        self.sets.iter().map(set_bytes).sum()
    }

    /// Step 2 on this instance, at the conflict's own separation plus [`SOLVER_MARGIN_NM`].
    pub fn separation(&self) -> Separation<'_> {
        let minima = self.conflict.separation;
        let check = SeparationMinima {
            horizontal_nm: minima.horizontal_nm + SOLVER_MARGIN_NM,
            // A zero vertical minimum separates nobody, with or without the margin.
            vertical_ft: if minima.vertical_ft > 0.0 {
                minima.vertical_ft + SOLVER_MARGIN_FT
            } else {
                0.0
            },
        };
        Separation::with_minima(self.conflict, self.sets(), check)
    }

    /// The advisory of one trajectory per aircraft (`choice[i]` of aircraft `i`).
    pub fn advisory(&self, choice: &[usize]) -> Advisory {
        advisory::build(self.conflict, &self.sets(), choice)
    }

    /// Step 3 with `solver`, within `budget`. `threads` is used by the exact search only;
    /// `runner` only by [`Solver::Toulbar2`].
    pub fn solve(
        &self,
        solver: Solver,
        budget: &Budget,
        threads: usize,
        runner: &dyn WcspRunner,
    ) -> FixedOutcome {
        let sep = self.separation();
        if let Err(reason) = budget.check() {
            return FixedOutcome::nothing(FixedStatus::Stopped(reason));
        }
        match solver {
            Solver::Greedy => {
                let order: Vec<usize> = (0..sep.aircraft()).collect();
                match greedy(&sep, &order, &mut budget.meter()) {
                    Ok(Some(s)) => FixedOutcome::found(FixedStatus::Feasible, s),
                    Ok(None) => FixedOutcome::nothing(FixedStatus::NotFound),
                    Err(reason) => FixedOutcome::nothing(FixedStatus::Stopped(reason)),
                }
            }
            Solver::Exact => complete(exact_parallel(&sep, None, budget, threads, &|_| {})),
            Solver::SbfClassic => complete(sbf_classic(&sep, None, &mut budget.meter())),
            Solver::Toulbar2 => toulbar2(&sep, budget, runner),
        }
    }
}

/// What one aircraft's set costs the memory budget: the set and its part of the oracle.
fn set_bytes(set: &TrajectorySet) -> usize {
    set.heap_bytes() + set.len() * SEPARATION_BYTES_PER_TRAJECTORY
}

/// How a solve of one fixed discretisation ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FixedStatus {
    /// The search finished: the solution is optimal within this discretisation.
    Optimal,
    /// A solution, not proven optimal (the greedy).
    Feasible,
    /// The search finished and proved there is no solution within this discretisation.
    NoSolution,
    /// The greedy found no solution, which proves nothing.
    NotFound,
    /// The budget stopped the search; the outcome may still hold the best solution so far.
    Stopped(StopReason),
    /// The external solver could not be used or gave an answer that cannot be read.
    Failed(RunnerError),
}

/// The result of [`Instance::solve`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FixedOutcome {
    pub status: FixedStatus,
    /// The best solution found; always one trajectory per aircraft.
    pub solution: Option<Solution>,
    pub stats: SearchStats,
}

impl FixedOutcome {
    fn nothing(status: FixedStatus) -> Self {
        Self {
            status,
            solution: None,
            stats: SearchStats::default(),
        }
    }

    fn found(status: FixedStatus, solution: Solution) -> Self {
        Self {
            status,
            solution: Some(solution),
            stats: SearchStats::default(),
        }
    }
}

/// A complete search's outcome (exact, sbf-classic) in fixed terms.
fn complete(out: crate::search::Outcome) -> FixedOutcome {
    let status = match (out.stopped, &out.best) {
        (None, Some(_)) => FixedStatus::Optimal,
        (None, None) => FixedStatus::NoSolution,
        (Some(reason), _) => FixedStatus::Stopped(reason),
    };
    FixedOutcome {
        status,
        solution: out.best,
        stats: out.stats,
    }
}

/// Why an external WCSP solver gave no usable answer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunnerError {
    #[error("the solver is not installed")]
    NotInstalled,
    #[error("the solver gave an answer that cannot be read: {0}")]
    Unreadable(String),
    #[error("the solver could not be run: {0}")]
    Io(String),
}

/// Runs an external WCSP solver on a `.wcsp` text and returns its parsed answer; the shell
/// implements it (running a process is I/O). A wall-clock limit is the runner's to enforce
/// from `budget.deadline()`: on hitting it, it answers [`Toulbar2Answer::TimeLimit`].
pub trait WcspRunner {
    fn run(
        &self,
        wcsp: &str,
        ub: Option<i64>,
        budget: &Budget,
    ) -> Result<Toulbar2Answer, RunnerError>;
}

/// For callers that never ask for ToulBar2: every run fails as not installed.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoRunner;

impl WcspRunner for NoRunner {
    fn run(&self, _: &str, _: Option<i64>, _: &Budget) -> Result<Toulbar2Answer, RunnerError> {
        Err(RunnerError::NotInstalled)
    }
}

/// ToulBar2 as the paper runs it: the greedy's cost + 1 as `-ub`, the full `.wcsp` export.
fn toulbar2(sep: &Separation<'_>, budget: &Budget, runner: &dyn WcspRunner) -> FixedOutcome {
    let order: Vec<usize> = (0..sep.aircraft()).collect();
    let ub = match greedy(sep, &order, &mut budget.meter()) {
        Ok(found) => found.map(|s| s.cost_g + 1),
        Err(reason) => return FixedOutcome::nothing(FixedStatus::Stopped(reason)),
    };
    let text = match wcsp::export("lumberjack", sep, ub, &mut budget.meter()) {
        Ok((text, _, _)) => text,
        Err(reason) => return FixedOutcome::nothing(FixedStatus::Stopped(reason)),
    };
    let answer = match runner.run(&text, ub, budget) {
        Ok(answer) => answer,
        Err(e) => return FixedOutcome::nothing(FixedStatus::Failed(e)),
    };
    let solution = |cost: i64, values: Option<Vec<usize>>| -> Result<Solution, RunnerError> {
        let values = values
            .filter(|v| v.len() == sep.aircraft())
            .filter(|v| v.iter().enumerate().all(|(i, &k)| k < sep.set(i).len()))
            .ok_or_else(|| RunnerError::Unreadable("no valid solution values".into()))?;
        let s = Solution::from_choice(sep, values);
        if s.cost_g != cost {
            return Err(RunnerError::Unreadable(format!(
                "its cost {cost} is not the cost {} of its values",
                s.cost_g
            )));
        }
        Ok(s)
    };
    let (status, values) = match answer {
        Toulbar2Answer::Optimum { cost, values } => (FixedStatus::Optimal, solution(cost, values)),
        Toulbar2Answer::Feasible { cost, values } => (
            FixedStatus::Stopped(StopReason::Deadline),
            solution(cost, values),
        ),
        Toulbar2Answer::NoSolution => return FixedOutcome::nothing(FixedStatus::NoSolution),
        Toulbar2Answer::TimeLimit => {
            return FixedOutcome::nothing(FixedStatus::Stopped(StopReason::Deadline))
        }
        Toulbar2Answer::Unknown(out) => {
            return FixedOutcome::nothing(FixedStatus::Failed(RunnerError::Unreadable(out)))
        }
    };
    match values {
        Ok(s) => FixedOutcome::found(status, s),
        Err(e) => FixedOutcome::nothing(FixedStatus::Failed(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Limits;
    use crate::scenario::{self, Noise};

    fn crossing(n: usize) -> Conflict {
        Conflict::new(
            &scenario::crossing_flows(n, 3, Noise::PAPER),
            &Limits::default(),
        )
        .expect("valid")
    }

    #[test]
    fn the_margin_is_applied_to_the_conflicts_own_separation() {
        let mut spec = scenario::crossing_flows(2, 3, Noise::PAPER);
        spec.separation_nm = 7.0;
        let c = Conflict::new(&spec, &Limits::default()).expect("valid");
        let inst = Instance::generate(&c, Discretisation::new(2, 1, 1), &Budget::unlimited())
            .expect("generates");
        assert_eq!(inst.separation().separation_nm(), 7.0 + SOLVER_MARGIN_NM);
    }

    #[test]
    fn every_solver_agrees_and_labels_its_outcome() {
        let c = crossing(3);
        let b = Budget::unlimited();
        let inst = Instance::generate(&c, Discretisation::new(2, 2, 1), &b).expect("generates");
        let exact = inst.solve(Solver::Exact, &b, 2, &NoRunner);
        let sbf = inst.solve(Solver::SbfClassic, &b, 1, &NoRunner);
        assert_eq!(exact.status, FixedStatus::Optimal);
        assert_eq!(sbf.status, FixedStatus::Optimal);
        let cost = |o: &FixedOutcome| o.solution.as_ref().map(|s| s.cost_g);
        assert_eq!(cost(&exact), cost(&sbf));
        let greedy = inst.solve(Solver::Greedy, &b, 1, &NoRunner);
        if let (Some(g), Some(e)) = (cost(&greedy), cost(&exact)) {
            assert_eq!(greedy.status, FixedStatus::Feasible);
            assert!(g >= e);
        }
        let tb2 = inst.solve(Solver::Toulbar2, &b, 1, &NoRunner);
        assert_eq!(tb2.status, FixedStatus::Failed(RunnerError::NotInstalled));
        assert!(tb2.solution.is_none());
    }

    /// A runner that answers with a fixed text, to test the mapping of ToulBar2's answers.
    struct Canned(Toulbar2Answer);

    impl WcspRunner for Canned {
        fn run(&self, _: &str, _: Option<i64>, _: &Budget) -> Result<Toulbar2Answer, RunnerError> {
            Ok(self.0.clone())
        }
    }

    #[test]
    fn toulbar2_answers_without_usable_values_are_failures_not_solutions() {
        let c = crossing(2);
        let b = Budget::unlimited();
        let inst = Instance::generate(&c, Discretisation::new(2, 1, 1), &b).expect("generates");
        let exact = inst.solve(Solver::Exact, &b, 1, &NoRunner);
        let best = exact.solution.expect("solvable");
        let right = Canned(Toulbar2Answer::Optimum {
            cost: best.cost_g,
            values: Some(best.choice.clone()),
        });
        let out = inst.solve(Solver::Toulbar2, &b, 1, &right);
        assert_eq!(out.status, FixedStatus::Optimal);
        assert_eq!(out.solution, Some(best.clone()));
        for values in [None, Some(vec![0]), Some(vec![usize::MAX, 0])] {
            let out = inst.solve(
                Solver::Toulbar2,
                &b,
                1,
                &Canned(Toulbar2Answer::Optimum {
                    cost: best.cost_g,
                    values,
                }),
            );
            assert!(matches!(out.status, FixedStatus::Failed(_)), "{out:?}");
            assert!(out.solution.is_none());
        }
    }

    #[test]
    fn generation_over_the_memory_budget_stops_with_memory() {
        let c = crossing(4);
        let b = Budget::unlimited().with_memory_limit(10_000);
        let r = Instance::generate(&c, Discretisation::new(4, 2, 2), &b);
        assert_eq!(r.err(), Some(StopReason::Memory));
    }

    /// An instance holds its bytes on the shared account while it lives, and a rung the
    /// account cannot cover is refused with `Memory` without keeping anything charged.
    #[test]
    fn an_instance_charges_the_shared_account_while_it_lives() {
        use crate::search::budget::MemoryAccount;
        use std::sync::Arc;
        let c = crossing(4);
        let d = Discretisation::new(4, 2, 2);
        let free = Instance::generate(&c, d, &Budget::unlimited()).expect("generates");
        let need_bytes = free.heap_bytes();
        assert!(need_bytes > free.sets.iter().map(TrajectorySet::heap_bytes).sum());

        let account = Arc::new(MemoryAccount::new(need_bytes));
        let b = Budget::unlimited().with_memory_account(Arc::clone(&account));
        let inst = Instance::generate(&c, d, &b).expect("fits exactly");
        assert_eq!(account.used_bytes(), need_bytes);
        assert_eq!(
            Instance::generate(&c, d, &b).err(),
            Some(StopReason::Memory),
            "a second copy does not fit"
        );
        assert_eq!(
            account.used_bytes(),
            need_bytes,
            "the refused one gave all back"
        );
        drop(inst);
        assert_eq!(account.used_bytes(), 0);
    }
}
