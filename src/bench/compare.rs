//! Methods side by side on the same instances: a [`Cell`] per method and row (times,
//! costs, time-outs, orders), the runs behind it, and the Markdown tables the paper's
//! experiments and `bench vertical` print.

use super::{conflict, threads, BenchArgs};
use std::time::{Duration, Instant};

use lumberjack_core::advisory::Advisory;
use lumberjack_core::instance::{FixedStatus, Instance, RunnerError};
use lumberjack_core::model::{Conflict, ConflictSpec};
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::trajectory::Discretisation;

use crate::toulbar2::Toulbar2;

/// One method's results over the runs of a row.
#[derive(Default)]
pub(super) struct Cell {
    pub(super) ok: usize,
    pub(super) tried: usize,
    pub(super) skipped: usize,
    pub(super) gen_s: f64,
    pub(super) solve_s: f64,
    pub(super) cost_kg: f64,
    pub(super) costs: Vec<Option<i64>>,
    /// Generation plus solve of each run, `None` when it did not finish.
    pub(super) times: Vec<Option<f64>>,
    /// The orders of each run's solution, `None` when it did not finish.
    pub(super) orders: Vec<Option<OrderCount>>,
    pub(super) consecutive_timeouts: usize,
}

impl Cell {
    pub(super) fn show(&self) -> String {
        if self.ok == 0 {
            return if self.skipped > 0 {
                "t-o".into()
            } else {
                "-".into()
            };
        }
        let rate = 100.0 * self.ok as f64 / (self.tried + self.skipped) as f64;
        let rate = if rate < 100.0 {
            format!(" ({rate:.0} %)")
        } else {
            String::new()
        };
        format!(
            "{:.3} + {:.3} s{rate}",
            self.gen_s / self.ok as f64,
            self.solve_s / self.ok as f64
        )
    }

    fn not_run(&mut self) {
        self.costs.push(None);
        self.times.push(None);
        self.orders.push(None);
    }

    /// Records one run; an error when the method cannot be run at all.
    fn record(&mut self, solver: Solver, run: &Run) -> anyhow::Result<()> {
        self.tried += 1;
        let finished = match &run.status {
            FixedStatus::Optimal | FixedStatus::NoSolution => true,
            FixedStatus::Feasible => solver == Solver::Greedy,
            FixedStatus::Failed(RunnerError::NotInstalled) => anyhow::bail!(
                "toulbar2 is not installed: apt-get install toulbar2, or drop it from --methods"
            ),
            FixedStatus::NotFound | FixedStatus::Stopped(_) | FixedStatus::Failed(_) => false,
        };
        if !finished {
            self.consecutive_timeouts += 1;
            self.not_run();
            return Ok(());
        }
        self.ok += 1;
        self.consecutive_timeouts = 0;
        self.gen_s += run.generation.as_secs_f64();
        self.solve_s += run.solve.as_secs_f64();
        self.cost_kg += run
            .cost_g
            .map_or(0.0, |c| c as f64 / 1000.0 - run.direct_fuel_kg);
        self.costs.push(run.cost_g);
        self.times
            .push(Some((run.generation + run.solve).as_secs_f64()));
        self.orders.push(run.orders);
        Ok(())
    }
}

/// One method on one instance.
struct Run {
    pub(super) status: FixedStatus,
    pub(super) cost_g: Option<i64>,
    /// The solution's orders, when there is one.
    pub(super) orders: Option<OrderCount>,
    pub(super) generation: Duration,
    pub(super) solve: Duration,
    pub(super) direct_fuel_kg: f64,
}

/// An advisory's manoeuvre orders (a direct to a route point is not one), and how many of
/// them are level changes.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct OrderCount {
    pub(super) manoeuvres: usize,
    pub(super) vertical: usize,
}

impl OrderCount {
    pub(super) fn of(advisory: &Advisory) -> Self {
        let orders = advisory.aircraft.iter().flat_map(|a| &a.orders);
        orders.fold(Self::default(), |n, o| Self {
            manoeuvres: n.manoeuvres + usize::from(o.order.is_manoeuvre()),
            vertical: n.vertical + usize::from(o.order.is_vertical()),
        })
    }
}

/// Generates once and runs every method on the same sets, each within `timeout` including
/// the generation time; `None` for a method already skipped.
fn run_methods(
    c: &Conflict,
    disc: Discretisation,
    methods: &[Solver],
    skip: &[bool],
    timeout: Duration,
    threads: usize,
) -> (Vec<Option<Run>>, f64) {
    let t0 = Instant::now();
    let generated = Instance::generate(c, disc, &Budget::unlimited().with_timeout(timeout));
    let generation = t0.elapsed();
    let instance = match generated {
        Ok(instance) => instance,
        Err(reason) => {
            let stopped = || Run {
                status: FixedStatus::Stopped(reason),
                cost_g: None,
                orders: None,
                generation,
                solve: Duration::ZERO,
                direct_fuel_kg: 0.0,
            };
            return (methods.iter().map(|_| Some(stopped())).collect(), 0.0);
        }
    };
    let counts = instance.trajectory_counts();
    let mean = counts.iter().sum::<usize>() as f64 / counts.len().max(1) as f64;
    let direct_fuel_kg = instance.direct_fuel_kg();
    let runs = methods
        .iter()
        .zip(skip)
        .map(|(&m, &skipped)| {
            if skipped {
                return None;
            }
            let budget = Budget::unlimited().with_timeout(timeout.saturating_sub(generation));
            let t1 = Instant::now();
            let out = instance.solve(m, &budget, threads, &Toulbar2);
            let solve = t1.elapsed();
            Some(Run {
                status: out.status,
                cost_g: out.solution.as_ref().map(|s| s.cost_g),
                orders: out
                    .solution
                    .map(|s| OrderCount::of(&instance.advisory(&s.choice))),
                generation,
                solve,
                direct_fuel_kg,
            })
        })
        .collect();
    (runs, mean)
}

/// Runs every method on `runs` instances of one row and prints a table line.
pub(super) fn row(
    label: &str,
    args: &BenchArgs,
    methods: &[Solver],
    disc: Discretisation,
    make: &dyn Fn(u64) -> ConflictSpec,
) -> anyhow::Result<()> {
    let (cells, trajectories) = run_row(args, methods, disc, make)?;
    let mut line = format!("| {label} | {disc} | {trajectories:.0} |");
    for cell in &cells {
        line.push_str(&format!(" {} |", cell.show()));
    }
    let base = methods.iter().position(|&m| m == Solver::Exact);
    let cost = base
        .and_then(|b| (cells[b].ok > 0).then(|| cells[b].cost_kg / cells[b].ok as f64))
        .map_or("-".into(), |c| format!("{c:.2}"));
    line.push_str(&format!(" {cost} |"));
    for (mi, &m) in methods.iter().enumerate() {
        if m != Solver::Exact {
            line.push_str(&format!(" {} |", ratio(&cells, base, mi, args.runs)));
        }
    }
    let disagreements = disagreements(&cells, methods, args.runs);
    if disagreements > 0 {
        line.push_str(&format!(" **{disagreements} DISAGREE** |"));
    }
    println!("{line}");
    Ok(())
}

/// Every method on the `--runs` instances of one row (seeds `--seed` on): one cell per
/// method, and the mean trajectories per aircraft.
pub(super) fn run_row(
    args: &BenchArgs,
    methods: &[Solver],
    disc: Discretisation,
    make: &dyn Fn(u64) -> ConflictSpec,
) -> anyhow::Result<(Vec<Cell>, f64)> {
    let timeout = Duration::from_secs_f64(args.timeout_s);
    let mut cells: Vec<Cell> = methods.iter().map(|_| Cell::default()).collect();
    let mut trajectories = 0.0;
    for k in 0..args.runs {
        let c = conflict(&make(args.seed + k as u64), args)?;
        // A method that timed out twice in a row on this row is not run again.
        let skip: Vec<bool> = cells.iter().map(|c| c.consecutive_timeouts >= 2).collect();
        let (runs, mean) = run_methods(&c, disc, methods, &skip, timeout, threads(args));
        trajectories += mean;
        for ((cell, &m), run) in cells.iter_mut().zip(methods).zip(runs) {
            match run {
                Some(run) => cell.record(m, &run)?,
                None => {
                    cell.skipped += 1;
                    cell.not_run();
                }
            }
        }
    }
    Ok((cells, trajectories / args.runs as f64))
}

/// Runs where two exact methods (all but the greedy) both finished with different optima.
pub(super) fn disagreements(cells: &[Cell], methods: &[Solver], runs: usize) -> usize {
    let exact: Vec<usize> = (0..methods.len())
        .filter(|&i| methods[i] != Solver::Greedy)
        .collect();
    (0..runs)
        .filter(|&k| {
            let finished: Vec<i64> = exact.iter().filter_map(|&i| cells[i].costs[k]).collect();
            finished.windows(2).any(|w| w[0] != w[1])
        })
        .count()
}

/// Method `mi`'s total time over ours, paired over the runs that both finished.
fn ratio(cells: &[Cell], base: Option<usize>, mi: usize, runs: usize) -> String {
    let Some(b) = base else {
        return "-".into();
    };
    let pairs: Vec<(f64, f64)> = (0..runs)
        .filter_map(|k| Some((cells[b].times[k]?, cells[mi].times[k]?)))
        .collect();
    if pairs.is_empty() {
        return if cells[mi].tried > 0 {
            "they t-o".into()
        } else {
            "-".into()
        };
    }
    let (ours, theirs) = pairs
        .iter()
        .fold((0.0, 0.0), |(o, t), &(a, b)| (o + a, t + b));
    format!("{:.1}x", theirs / ours.max(1e-6))
}

pub(super) fn header(first: &str, methods: &[Solver], args: &BenchArgs) {
    let mut columns = vec![
        first.to_string(),
        "discretisation".into(),
        "trajectories/aircraft".into(),
    ];
    columns.extend(
        methods
            .iter()
            .map(|&m| format!("{} gen + solve", method_label(m, args))),
    );
    columns.push("mean optimum, extra fuel (kg)".into());
    columns.extend(
        methods
            .iter()
            .filter(|&&m| m != Solver::Exact)
            .map(|m| format!("{} / exact", m.name())),
    );
    table_head(&columns);
}

/// A method's name in a table head; the exact search's with its threads.
pub(super) fn method_label(m: Solver, args: &BenchArgs) -> String {
    if m == Solver::Exact {
        format!("exact ({} threads)", threads(args))
    } else {
        m.name().to_string()
    }
}

/// Prints a Markdown table's head: the column names, then the line under them.
pub(super) fn table_head<S: AsRef<str>>(columns: &[S]) {
    table_row(columns);
    println!("|{}", "---|".repeat(columns.len()));
}

/// Prints one Markdown table line.
pub(super) fn table_row<S: AsRef<str>>(cells: &[S]) {
    let cells: Vec<&str> = cells.iter().map(AsRef::as_ref).collect();
    println!("| {} |", cells.join(" | "));
}

pub(super) fn footer(args: &BenchArgs) {
    println!(
        "\n{} runs per row, time-out {} s per run; times are means over successful runs; (x %) is the success rate; 't-o' means no run finished; ratios are paired, over the runs both methods finished (total time, generation included).\n",
        args.runs, args.timeout_s
    );
}

/// Kilograms to two decimals; an optimum equal to the direct flights up to rounding is 0.00,
/// not -0.00.
pub(super) fn kg_2(kg: f64) -> String {
    let s = format!("{kg:.2}");
    if s == "-0.00" {
        "0.00".into()
    } else {
        s
    }
}

/// The median (the upper one of an even count), NaN for none.
pub(super) fn p50(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}
