//! The paper's experiments, measured side by side on this machine (`lumberjack bench`):
//!
//! - `separation`: nanoseconds per compatibility check and trajectories generated per second.
//! - `table1`: trajectory counts of Table 1's rows on a 3-aircraft Roundabout, beside the
//!   paper's.
//! - `table2`: Crossing Flows with 2/4/6/8 aircraft on Table 2's four (p;m;n) rows.
//! - `graph1`: the 3-aircraft Roundabout over Table 1's rows (Fig. "graph1").
//! - `graph2`: the Roundabout with 2 to 10 aircraft at about 850 trajectories each
//!   (Fig. "graph2").
//! - `section43`: the 20-aircraft Roundabout of Section 4.3 (the greedy against the exact
//!   search on single rungs).
//! - `anytime`: extra fuel at 2, 5, 10 and 20 s on the 15-, 20- and 30-aircraft Roundabouts,
//!   side by side: the anytime method without and with the large-neighbourhood search, the
//!   best the same build finds in a long run, and ToulBar2 on the largest rung it can load.
//! - `sector`: a synthetic sector (200 aircraft on crossing airways over five levels) split
//!   into clusters and solved as the service does: conflicts, clusters, time until every
//!   cluster is resolved, extra fuel, orders per aircraft.
//!
//! - `density`: airway-grid sectors at three densities and circles of 8 to 40 aircraft
//!   (issue 20, [`density`]).
//! - `vertical`: the vertical variants of Crossing Flows and the Roundabout (issue 13: the
//!   aircraft over 3 and 5 levels, one in three climbing): every method (`--methods`) on the
//!   instances with level changes and the exact search without them, on one discretisation
//!   (time to the proven optimum, extra fuel, orders); then the anytime ladder with and
//!   without level changes (first advisory latency, time to the best, extra fuel, orders).
//!
//! Every method runs on the same seeded noisy instances in one process; times include
//! generation. A method that times out twice in a row on a row is not run again on that row
//! (its remaining runs count as time-outs and are marked). Results print as Markdown tables.

use std::time::{Duration, Instant};

use anyhow::Context;
use lumberjack_core::advisory::Advisory;
use lumberjack_core::anytime::{
    self, AnytimeConfig, Improvement, LnsPolicy, Phase, Progress, Sink,
};
use lumberjack_core::instance::{FixedStatus, Instance, RunnerError};
use lumberjack_core::model::{Conflict, ConflictSpec, FuelModel, Limits};
use lumberjack_core::scenario::{self, Noise, Profile};
use lumberjack_core::search::greedy::greedy_best;
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::sector;
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation};
use rand::{Rng, SeedableRng};

use crate::toulbar2::Toulbar2;

mod density;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Which experiment: separation, table1, table2, graph1, graph2, section43, anytime, sector, density, vertical, or all.
    #[arg(default_value = "all")]
    pub experiment: String,
    /// Noisy instances per row (the paper uses 100).
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// Time-out per run, seconds (the paper uses 60).
    #[arg(long, default_value_t = 60.0)]
    pub timeout_s: f64,
    /// Methods to compare, comma-separated.
    #[arg(long, default_value = "exact,sbf-classic,toulbar2")]
    pub methods: String,
    /// Only rows with at most this many aircraft.
    #[arg(long, default_value_t = usize::MAX)]
    pub max_aircraft: usize,
    /// First seed; run k uses seed + k.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Threads of the exact search (sbf-classic, greedy and ToulBar2 use one); default: the
    /// machine's cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// `anytime`: the long run's length, seconds (the best answer the same build and
    /// ToulBar2 find, the reference of the 20 s figures).
    #[arg(long, default_value_t = 600.0)]
    pub long_s: f64,
    /// `anytime`: the Roundabout sizes, comma-separated.
    #[arg(long, default_value = "15,20,30")]
    pub aircraft: String,
    /// `sector`: aircraft in the sector.
    #[arg(long, default_value_t = 200)]
    pub sector_aircraft: usize,
    /// `sector`: the solve's deadline, seconds.
    #[arg(long, default_value_t = 20.0)]
    pub sector_deadline_s: f64,
    /// `sector`: the seeds of the sectors, comma-separated.
    #[arg(long, default_value = "1,2,3")]
    pub sector_seeds: String,
    /// `density`: the sides of the airway-grid squares, NM, comma-separated (the sector's
    /// aircraft on each: three densities).
    #[arg(long, default_value = "240,180,140")]
    pub density_sides: String,
    /// `density`: the circles' sizes, comma-separated.
    #[arg(long, default_value = "8,16,24,32,40")]
    pub density_circles: String,
    /// `density`: where the rows are written as CSV (for `scripts/plot_density.py`).
    #[arg(long, default_value = "target/density.csv")]
    pub density_csv: String,
    /// `vertical`: the instances' sizes, comma-separated `AIRCRAFTxLEVELS` (the aircraft
    /// spread over that many adjacent levels), each for Crossing Flows and the Roundabout.
    #[arg(long, default_value = "6x3,6x5")]
    pub vertical_sizes: String,
    /// `vertical`: a discretisation every method solves, `p,m,g`; repeat the flag for more.
    #[arg(long, default_values = ["2,2,2", "4,2,2"])]
    pub vertical_disc: Vec<String>,
    /// Which instances: `realistic` (the service's envelope and due times, the Crossing Flows'
    /// streams 3 NM apart) or `paper` (the paper's geometry and trajectory counts).
    #[arg(long, default_value = "realistic")]
    pub profile: Profile,
    /// How fuel is costed: `tables` (OpenAP's, the service's default) or `paper` [default:
    /// the profile's, `paper` for `--profile paper`].
    #[arg(long)]
    pub fuel_model: Option<FuelModel>,
}

impl BenchArgs {
    /// The fuel model the runs cost with.
    pub fn fuel_model(&self) -> FuelModel {
        self.fuel_model.unwrap_or(self.profile.fuel_model())
    }

    /// The configuration the instances are validated under.
    pub(crate) fn limits(&self, max_aircraft: usize) -> Limits {
        Limits {
            max_aircraft,
            fuel_model: self.fuel_model(),
        }
    }
}

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let methods: Vec<Solver> = args
        .methods
        .split(',')
        .map(|m| m.trim().parse::<Solver>().map_err(anyhow::Error::msg))
        .collect::<anyhow::Result<_>>()?;
    anyhow::ensure!(args.runs > 0, "--runs must be at least 1");
    anyhow::ensure!(args.timeout_s > 0.0, "--timeout-s must be positive");
    let all = args.experiment == "all";
    let mut known = false;
    for (name, f) in [
        (
            "separation",
            separation as fn(&BenchArgs, &[Solver]) -> anyhow::Result<()>,
        ),
        ("table1", table1),
        ("table2", table2),
        ("graph1", graph1),
        ("graph2", graph2),
        ("section43", anytime_20),
        ("anytime", anytime_compare),
        ("sector", sector_bench),
        ("density", density::density_bench),
        ("vertical", vertical_bench),
    ] {
        if all || args.experiment == name {
            known = true;
            f(&args, &methods).with_context(|| format!("bench {name}"))?;
        }
    }
    anyhow::ensure!(known, "unknown experiment '{}'", args.experiment);
    Ok(())
}

fn threads(args: &BenchArgs) -> usize {
    args.threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

fn conflict(spec: &ConflictSpec, args: &BenchArgs) -> anyhow::Result<Conflict> {
    Conflict::new(spec, &args.limits(64)).map_err(|e| anyhow::anyhow!("{e}"))
}

fn separation(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    println!("## Separation and generation\n");
    separation_on(
        "Crossing Flows",
        &scenario::crossing_flows_in(args.profile, 4, args.seed, Noise::PAPER),
        args,
    )?;
    separation_on(
        "Roundabout",
        &scenario::roundabout_in(args.profile, 4, args.seed, Noise::PAPER),
        args,
    )?;
    // Issue 13: the same instances over three levels, one aircraft climbing, with level
    // changes: every trajectory its own vertical profile.
    separation_on(
        "Crossing Flows, vertical (3 levels, climb/descend orders)",
        &scenario::vertical(
            scenario::crossing_flows_in(args.profile, 4, args.seed, Noise::PAPER),
            3,
        ),
        args,
    )?;
    separation_on(
        "Roundabout, vertical (3 levels, climb/descend orders)",
        &scenario::vertical(
            scenario::roundabout_in(args.profile, 4, args.seed, Noise::PAPER),
            3,
        ),
        args,
    )
}

fn separation_on(label: &str, spec: &ConflictSpec, args: &BenchArgs) -> anyhow::Result<()> {
    let c = conflict(spec, args)?;
    let disc = Discretisation::new(5, 2, 2);
    let (generated_per_s, enumerated_per_s) = generation_rates(&c, &disc);
    let instance = Instance::generate(&c, disc, &Budget::unlimited())
        .map_err(|r| anyhow::anyhow!("generation stopped: {r:?}"))?;
    let sep = instance.separation();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let random = random_pairs(&sep, &mut rng);
    let rows = rows_of(&sep, &mut rng);
    anyhow::ensure!(
        rows.batched_compatible == rows.compatible,
        "fill_row disagrees with compatible"
    );
    println!(
        "instance: {label}, 4 aircraft, {disc}, trajectories {:?}, seed {}\n",
        instance.trajectory_counts(),
        args.seed
    );
    table_head(&["measure", "value"]);
    println!(
        "| compatibility check, mean over random pairs | {:.1} ns/call |",
        random.ns
    );
    println!("| compatible fraction | {:.1} % |", 100.0 * random.fraction);
    println!(
        "| compatibility check, whole rows, one call per pair | {:.1} ns/call |",
        rows.ns
    );
    println!(
        "| compatibility check, whole rows, batched (`fill_row`, the search's path) | {:.1} ns/pair |",
        rows.batched_ns
    );
    println!(
        "| compatible fraction in rows | {:.1} % |",
        100.0 * rows.compatible as f64 / rows.calls as f64
    );
    println!("| legal trajectories generated | {generated_per_s:.0} /s |");
    println!("| candidates enumerated | {enumerated_per_s:.0} /s |\n");
    Ok(())
}

/// Legal trajectories and candidates per second, generating every aircraft's set for 2 s.
fn generation_rates(c: &Conflict, disc: &Discretisation) -> (f64, f64) {
    let t0 = Instant::now();
    let (mut generated, mut enumerated, mut rounds) = (0usize, 0usize, 0);
    while t0.elapsed() < Duration::from_secs(2) || rounds == 0 {
        for a in &c.aircraft {
            let g = generate(a, &c.zones, &c.wind, &c.execution, disc, &|| false);
            generated += g.set.len();
            enumerated += g.set.enumerated;
        }
        rounds += 1;
    }
    let s = t0.elapsed().as_secs_f64();
    (generated as f64 / s, enumerated as f64 / s)
}

struct RandomPairs {
    ns: f64,
    fraction: f64,
}

/// One compatibility check per random pair of trajectories, a million pairs for 2 s.
fn random_pairs(sep: &Separation<'_>, rng: &mut rand_chacha::ChaCha8Rng) -> RandomPairs {
    let n = sep.aircraft();
    let pairs: Vec<(usize, usize, usize, usize)> = (0..1_000_000)
        .map(|_| {
            let i = rng.random_range(0..n);
            let j = (i + rng.random_range(1..n)) % n;
            let a = rng.random_range(0..sep.set(i).len());
            (i, a, j, rng.random_range(0..sep.set(j).len()))
        })
        .collect();
    let t0 = Instant::now();
    let (mut compatible, mut calls) = (0usize, 0usize);
    while t0.elapsed() < Duration::from_secs(2) || calls == 0 {
        compatible += count_compatible(sep, &pairs);
        calls += pairs.len();
    }
    RandomPairs {
        ns: t0.elapsed().as_secs_f64() * 1e9 / calls as f64,
        fraction: compatible as f64 / calls as f64,
    }
}

/// The timed loop, kept out of line so that what is measured does not depend on how the
/// caller around it is compiled.
#[inline(never)]
fn count_compatible(sep: &Separation<'_>, pairs: &[(usize, usize, usize, usize)]) -> usize {
    pairs
        .iter()
        .map(|&(i, a, j, b)| usize::from(sep.compatible(i, a, j, b)))
        .sum()
}

struct Rows {
    ns: f64,
    batched_ns: f64,
    calls: usize,
    compatible: usize,
    batched_compatible: usize,
}

/// The search's own pattern: one trajectory against every trajectory of another aircraft
/// (a compatibility row), one call per pair, then batched with `fill_row`.
fn rows_of(sep: &Separation<'_>, rng: &mut rand_chacha::ChaCha8Rng) -> Rows {
    let n = sep.aircraft();
    let draws: Vec<(usize, usize, usize)> = (0..2000)
        .map(|_| {
            let i = rng.random_range(0..n);
            let j = (i + rng.random_range(1..n)) % n;
            (i, rng.random_range(0..sep.set(i).len()), j)
        })
        .collect();
    let t0 = Instant::now();
    let (mut calls, mut compatible) = (0usize, 0usize);
    for &(i, a, j) in &draws {
        for b in 0..sep.set(j).len() {
            compatible += usize::from(sep.compatible(i, a, j, b));
        }
        calls += sep.set(j).len();
    }
    let ns = t0.elapsed().as_secs_f64() * 1e9 / calls as f64;
    let t1 = Instant::now();
    let (mut batch_calls, mut batched_compatible) = (0u64, 0usize);
    for &(i, a, j) in &draws {
        let len = sep.set(j).len();
        let mut mask = vec![u64::MAX; len.div_ceil(64)];
        if !len.is_multiple_of(64) {
            mask[len / 64] = (1u64 << (len % 64)) - 1;
        }
        let mut out = vec![0u64; mask.len()];
        batch_calls += sep.fill_row(i, a, j, &mask, &mut out);
        batched_compatible += out.iter().map(|w| w.count_ones() as usize).sum::<usize>();
    }
    Rows {
        ns,
        batched_ns: t1.elapsed().as_secs_f64() * 1e9 / batch_calls as f64,
        calls,
        compatible,
        batched_compatible,
    }
}

/// Table 1 of the paper: (segments, orders, granularity, manoeuvres, mean legal trajectories).
const TABLE1: [(u8, u8, u8, usize, f64); 9] = [
    (4, 2, 2, 17, 785.47),
    (5, 2, 2, 17, 1761.61),
    (4, 3, 2, 17, 2836.8),
    (6, 2, 2, 17, 3478.37),
    (7, 2, 2, 17, 5930.66),
    (8, 2, 2, 17, 9409.97),
    (6, 2, 3, 33, 13989.03),
    (4, 3, 3, 33, 20982.39),
    (7, 2, 3, 33, 24225.66),
];

fn table1(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    println!(
        "## Table 1: trajectories per aircraft, 3-aircraft Roundabout (profile {})\n",
        args.profile.name()
    );
    table_head(&[
        "p",
        "m",
        "g",
        "n (paper)",
        "n (ours)",
        "legal trajectories (paper)",
        "legal (ours, mean)",
        "ours / paper",
        "enumerated (ours, mean)",
    ]);
    let runs = args.runs.min(20);
    for (p, m, g, n_paper, t_paper) in TABLE1 {
        let d = Discretisation::new(p, m, g);
        let (mut legal, mut enumerated, mut count) = (0usize, 0usize, 0usize);
        for k in 0..runs {
            let c = conflict(
                &scenario::roundabout_in(args.profile, 3, args.seed + k as u64, Noise::PAPER),
                args,
            )?;
            for a in &c.aircraft {
                let s = generate(a, &c.zones, &c.wind, &c.execution, &d, &|| false).set;
                legal += s.len();
                enumerated += s.enumerated;
                count += 1;
            }
        }
        let mean = legal as f64 / count as f64;
        println!(
            "| {p} | {m} | {g} | {n_paper} | {} | {t_paper:.0} | {mean:.0} | {:+.1} % | {:.0} |",
            d.choices_per_segment(),
            100.0 * (mean / t_paper - 1.0),
            enumerated as f64 / count as f64
        );
    }
    println!("\n(mean over {runs} noisy instances x 3 aircraft)\n");
    Ok(())
}

/// One method's results over the runs of a row.
#[derive(Default)]
struct Cell {
    ok: usize,
    tried: usize,
    skipped: usize,
    gen_s: f64,
    solve_s: f64,
    cost_kg: f64,
    costs: Vec<Option<i64>>,
    /// Generation plus solve of each run, `None` when it did not finish.
    times: Vec<Option<f64>>,
    /// The orders of each run's solution, `None` when it did not finish.
    orders: Vec<Option<OrderCount>>,
    consecutive_timeouts: usize,
}

impl Cell {
    fn show(&self) -> String {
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
    status: FixedStatus,
    cost_g: Option<i64>,
    /// The solution's orders, when there is one.
    orders: Option<OrderCount>,
    generation: Duration,
    solve: Duration,
    direct_fuel_kg: f64,
}

/// An advisory's manoeuvre orders (a direct to a route point is not one), and how many of
/// them are level changes.
#[derive(Debug, Clone, Copy, Default)]
struct OrderCount {
    manoeuvres: usize,
    vertical: usize,
}

impl OrderCount {
    fn of(advisory: &Advisory) -> Self {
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
fn row(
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
fn run_row(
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
fn disagreements(cells: &[Cell], methods: &[Solver], runs: usize) -> usize {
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

fn header(first: &str, methods: &[Solver], args: &BenchArgs) {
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
fn method_label(m: Solver, args: &BenchArgs) -> String {
    if m == Solver::Exact {
        format!("exact ({} threads)", threads(args))
    } else {
        m.name().to_string()
    }
}

/// Prints a Markdown table's head: the column names, then the line under them.
fn table_head<S: AsRef<str>>(columns: &[S]) {
    table_row(columns);
    println!("|{}", "---|".repeat(columns.len()));
}

/// Prints one Markdown table line.
fn table_row<S: AsRef<str>>(cells: &[S]) {
    let cells: Vec<&str> = cells.iter().map(AsRef::as_ref).collect();
    println!("| {} |", cells.join(" | "));
}

fn footer(args: &BenchArgs) {
    println!(
        "\n{} runs per row, time-out {} s per run; times are means over successful runs; (x %) is the success rate; 't-o' means no run finished; ratios are paired, over the runs both methods finished (total time, generation included).\n",
        args.runs, args.timeout_s
    );
}

/// One discretisation of Table 2, with the paper's figures.
struct Table2Row {
    disc: (u8, u8, u8),
    /// Legal trajectories per aircraft.
    trajectories: f64,
    /// The optimum's fuel (kg) for 2, 4, 6 and 8 aircraft; `None`: no method finished.
    optimum_kg: [Option<f64>; 4],
}

const TABLE2: [Table2Row; 4] = [
    Table2Row {
        disc: (2, 2, 3),
        trajectories: 929.0,
        optimum_kg: [Some(19.68), Some(42.15), Some(67.57), Some(93.22)],
    },
    Table2Row {
        disc: (4, 2, 2),
        trajectories: 1924.0,
        optimum_kg: [Some(17.46), Some(36.85), Some(62.30), Some(87.69)],
    },
    Table2Row {
        disc: (5, 2, 2),
        trajectories: 3694.0,
        optimum_kg: [Some(18.32), Some(39.75), None, None],
    },
    Table2Row {
        disc: (7, 2, 2),
        trajectories: 9809.0,
        optimum_kg: [Some(17.28), None, None, None],
    },
];

/// Table 2's aircraft counts.
const TABLE2_AIRCRAFT: [usize; 4] = [2, 4, 6, 8];

/// Table 2's trajectory counts beside the paper's (generation only, so every row).
fn table2_counts(args: &BenchArgs) -> anyhow::Result<()> {
    table_head(&[
        "aircraft",
        "p",
        "m",
        "g",
        "legal trajectories (paper)",
        "legal (ours, mean)",
        "ours / paper",
        "optimum, paper (kg)",
    ]);
    let runs = args.runs.min(20);
    for (k, n) in TABLE2_AIRCRAFT.into_iter().enumerate() {
        if n > args.max_aircraft {
            continue;
        }
        for row in &TABLE2 {
            let (p, m, g) = row.disc;
            let (t_paper, optima) = (row.trajectories, row.optimum_kg);
            let d = Discretisation::new(p, m, g);
            let (mut legal, mut count) = (0usize, 0usize);
            for run in 0..runs {
                let seed = args.seed + run as u64;
                let c = conflict(
                    &scenario::crossing_flows_in(args.profile, n, seed, Noise::PAPER),
                    args,
                )?;
                for a in &c.aircraft {
                    legal += generate(a, &c.zones, &c.wind, &c.execution, &d, &|| false)
                        .set
                        .len();
                    count += 1;
                }
            }
            let mean = legal as f64 / count as f64;
            println!(
                "| {n} | {p} | {m} | {g} | {t_paper:.0} | {mean:.0} | {:+.1} % | {} |",
                100.0 * (mean / t_paper - 1.0),
                optima[k].map_or("-".into(), |o| format!("{o:.2}"))
            );
        }
    }
    println!("\n(mean over {runs} noisy instances)\n");
    Ok(())
}

fn table2(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    println!(
        "## Table 2: Crossing Flows (profile {})\n",
        args.profile.name()
    );
    table2_counts(args)?;
    header("aircraft", methods, args);
    for n in TABLE2_AIRCRAFT {
        if n > args.max_aircraft {
            continue;
        }
        for &Table2Row {
            disc: (p, m, g), ..
        } in &TABLE2
        {
            row(
                &n.to_string(),
                args,
                methods,
                Discretisation::new(p, m, g),
                &|seed| scenario::crossing_flows_in(args.profile, n, seed, Noise::PAPER),
            )?;
        }
    }
    footer(args);
    Ok(())
}

fn graph1(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    println!("## Fig. graph1: 3-aircraft Roundabout against trajectories per aircraft\n");
    header("aircraft", methods, args);
    for (p, m, g, _, _) in TABLE1 {
        row("3", args, methods, Discretisation::new(p, m, g), &|seed| {
            scenario::roundabout_in(args.profile, 3, seed, Noise::PAPER)
        })?;
    }
    footer(args);
    Ok(())
}

fn graph2(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    println!(
        "## Fig. graph2: Roundabout against aircraft count, about 850 trajectories per aircraft\n"
    );
    header("aircraft", methods, args);
    for n in 2..=10usize {
        if n > args.max_aircraft {
            continue;
        }
        row(
            &n.to_string(),
            args,
            methods,
            Discretisation::new(4, 2, 2),
            &|seed| scenario::roundabout_in(args.profile, n, seed, Noise::PAPER),
        )?;
    }
    footer(args);
    Ok(())
}

/// The improvements of one run, timed from its start (s): what `point` keeps of each, in
/// the order they came. Every experiment's sink.
struct Recorder<P> {
    t0: Instant,
    point: fn(&Improvement) -> P,
    points: std::sync::Mutex<Vec<(f64, P)>>,
}

impl<P> Recorder<P> {
    fn new(point: fn(&Improvement) -> P) -> Self {
        Self {
            t0: Instant::now(),
            point,
            points: std::sync::Mutex::new(Vec::new()),
        }
    }

    fn into_points(self) -> Vec<(f64, P)> {
        self.points.into_inner().unwrap_or_default()
    }
}

impl<P: Send> Sink for Recorder<P> {
    fn improvement(&self, i: &Improvement) {
        let point = (self.point)(i);
        if let Ok(mut p) = self.points.lock() {
            p.push((self.t0.elapsed().as_secs_f64(), point));
        }
    }
}

/// An improvement's cost and what found it ("exact p=4 m=2 g=2").
fn cost_and_producer(i: &Improvement) -> (i64, String) {
    (
        i.cost_g,
        format!("{} {}", i.producer.name(), i.discretisation),
    )
}

fn anytime_20(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    println!("## Section 4.3: 20-aircraft Roundabout\n");
    let c = conflict(
        &scenario::roundabout_in(args.profile, 20, args.seed, Noise::PAPER),
        args,
    )?;
    let direct = Instance::generate(&c, Discretisation::new(1, 0, 1), &Budget::unlimited())
        .map_err(|r| anyhow::anyhow!("generation stopped: {r:?}"))?
        .direct_fuel_kg();
    let extra = |cost_g: i64| format!("{:.1}", cost_g as f64 / 1000.0 - direct);
    // The driver for 6 s.
    let trace = Recorder::new(cost_and_producer);
    let budget = Budget::unlimited().with_timeout(Duration::from_secs(6));
    let result = anytime::solve_anytime(&c, &AnytimeConfig::default(), &budget, &trace);
    table_head(&["t (s)", "extra fuel (kg)", "from"]);
    for (t, (cost, from)) in &trace.into_points() {
        println!("| {t:.3} | {} | {from} |", extra(*cost));
    }
    println!("\nanytime stop: {:?}\n", result.stop);
    table_head(&[
        "method",
        "discretisation",
        "trajectories/aircraft",
        "time (s)",
        "extra fuel (kg)",
    ]);
    println!(
        "| anytime (6 s) | ladder | - | 6.0 | {} |",
        result.best.as_ref().map_or("-".into(), |b| extra(b.cost_g))
    );
    // Greedy on a rung of about 10000 trajectories per aircraft, and on small rungs beside
    // the exact search.
    for (p, m, g) in [(8, 2, 2), (2, 1, 1), (3, 2, 1)] {
        let d = Discretisation::new(p, m, g);
        let t0 = Instant::now();
        let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(args.timeout_s));
        let instance = Instance::generate(&c, d, &budget)
            .map_err(|r| anyhow::anyhow!("generation of {d} stopped: {r:?}"))?;
        let generation = t0.elapsed();
        let counts = instance.trajectory_counts();
        let mean = counts.iter().sum::<usize>() / counts.len();
        let greedy = greedy_best(&instance.separation(), &mut budget.meter())
            .ok()
            .flatten();
        println!(
            "| greedy (best of 4 orders) | {d} | {mean} | {:.2} | {} |",
            t0.elapsed().as_secs_f64(),
            greedy.map_or("none".into(), |s| extra(s.cost_g))
        );
        if p <= 3 {
            let t1 = Instant::now();
            let out = instance.solve(Solver::Exact, &budget, threads(args), &Toulbar2);
            println!(
                "| exact | {d} | {mean} | {:.2} | {} ({:?}) |",
                (generation + t1.elapsed()).as_secs_f64(),
                out.solution.map_or("none".into(), |s| extra(s.cost_g)),
                out.status
            );
        }
    }
    println!();
    Ok(())
}

/// Improvements and the latest bound of one anytime run, timed from its start.
struct Timeline {
    improvements: Recorder<(i64, String)>,
    bound: std::sync::Mutex<Option<(f64, anytime::RungBound, Discretisation)>>,
}

impl Timeline {
    fn new() -> Self {
        Self {
            improvements: Recorder::new(cost_and_producer),
            bound: std::sync::Mutex::new(None),
        }
    }

    /// The best cost found by `t_s`, and what found it.
    fn at(&self, t_s: f64) -> Option<(i64, String)> {
        let points = self.improvements.points.lock().ok()?;
        points
            .iter()
            .filter(|p| p.0 <= t_s)
            .min_by_key(|p| p.1 .0)
            .map(|p| p.1.clone())
    }

    /// The best cost, when it was found and what found it.
    fn best(&self) -> Option<(f64, i64, String)> {
        let points = self.improvements.points.lock().ok()?;
        let (t_s, (cost, from)) = points.iter().min_by_key(|p| p.1 .0)?;
        Some((*t_s, *cost, from.clone()))
    }
}

impl Sink for Timeline {
    fn improvement(&self, i: &Improvement) {
        self.improvements.improvement(i);
    }

    fn progress(&self, p: &Progress) {
        if let (Phase::Bounded | Phase::Finished, Some(b)) = (p.phase, p.bound) {
            if let Ok(mut bound) = self.bound.lock() {
                let t_s = self.improvements.t0.elapsed().as_secs_f64();
                *bound = Some((t_s, b, p.discretisation));
            }
        }
    }
}

/// One anytime run of `deadline_s` with `policy`.
fn timeline(c: &Conflict, policy: LnsPolicy, deadline_s: f64, workers: usize) -> Timeline {
    let t = Timeline::new();
    anytime_run(c, policy, deadline_s, workers, &t);
    t
}

/// One anytime run on `c`: `workers` threads, stopped after `deadline_s`, improvements to
/// `sink`.
fn anytime_run(
    c: &Conflict,
    policy: LnsPolicy,
    deadline_s: f64,
    workers: usize,
    sink: &dyn Sink,
) -> anytime::AnytimeResult {
    let cfg = AnytimeConfig {
        workers,
        ..AnytimeConfig::default()
    };
    let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(deadline_s));
    anytime::solve_anytime_with(c, &cfg, policy, &budget, sink)
}

/// The checkpoints of the `anytime` table, seconds.
const CHECKPOINTS_S: [f64; 4] = [2.0, 5.0, 10.0, 20.0];

/// ToulBar2 gets the largest rung whose export checks at most this many pairs of
/// trajectories: the export enumerates every pair (about a minute here at this size), and
/// ToulBar2 must hold the tuples in memory.
const TOULBAR2_MAX_PAIRS: u64 = 30_000_000;

fn anytime_compare(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    anyhow::ensure!(args.long_s > 0.0, "--long-s must be positive");
    let sizes = list::<usize>(&args.aircraft, "--aircraft")?;
    let short_s = args.timeout_s;
    let checkpoints: Vec<f64> = CHECKPOINTS_S
        .into_iter()
        .filter(|&t| t <= short_s)
        .collect();
    println!("## Anytime: extra fuel against time on large Roundabouts\n");
    for n in sizes {
        anytime_compare_one(args, n, short_s, &checkpoints)?;
    }
    Ok(())
}

fn anytime_compare_one(
    args: &BenchArgs,
    n: usize,
    short_s: f64,
    checkpoints: &[f64],
) -> anyhow::Result<()> {
    let c = conflict(
        &scenario::roundabout_in(args.profile, n, args.seed, Noise::PAPER),
        args,
    )?;
    let direct = Instance::generate(&c, Discretisation::new(1, 0, 1), &Budget::unlimited())
        .map_err(|r| anyhow::anyhow!("generation stopped: {r:?}"))?
        .direct_fuel_kg();
    let kg = |cost_g: i64| cost_g as f64 / 1000.0 - direct;
    let workers = threads(args);
    let off = timeline(&c, LnsPolicy::Off, short_s, workers);
    let on = timeline(&c, LnsPolicy::default(), short_s, workers);
    let long = timeline(&c, LnsPolicy::default(), args.long_s, workers);
    let tb = toulbar2_on_largest_rung(&c, &[short_s, args.long_s])?;
    println!(
        "### {n}-aircraft Roundabout (seed {}), extra fuel (kg)\n",
        args.seed
    );
    let mut heads = vec!["method".to_string()];
    heads.extend(checkpoints.iter().map(|t| format!("{t:.0} s")));
    heads.push("best from".into());
    table_head(&heads);
    for (label, t) in [
        ("(a) anytime, LNS off", &off),
        ("(b) anytime with LNS", &on),
    ] {
        let cells: Vec<String> = checkpoints
            .iter()
            .map(|&s| {
                t.at(s)
                    .map_or("-".into(), |(cost, _)| format!("{:.1}", kg(cost)))
            })
            .collect();
        let from = t.at(short_s).map_or("-".into(), |(_, f)| f);
        println!("| {label} | {} | {from} |", cells.join(" | "));
    }
    let long_best = long.best();
    println!();
    table_head(&["reference", "extra fuel (kg)", "found at (s)", "from"]);
    if let Some((t_s, cost, from)) = &long_best {
        println!(
            "| (c) anytime with LNS, {:.0} s | {:.1} | {t_s:.1} | {from} |",
            args.long_s,
            kg(*cost)
        );
    }
    for run in &tb {
        println!(
            "| (d) ToulBar2, {:.0} s, {} ({} trajectories/aircraft, export {:.1} s) | {} | - | {} |",
            run.limit_s,
            run.disc,
            run.mean_trajectories,
            run.export_s,
            run.cost_g.map_or("-".into(), |c| format!("{:.1}", kg(c))),
            run.status,
        );
    }
    let reference = long_best
        .map(|b| b.1)
        .into_iter()
        .chain(tb.iter().filter_map(|r| r.cost_g))
        .min();
    verdict(&on, reference, short_s, &kg);
    println!();
    Ok(())
}

/// (b) at the short deadline against the best reference, and (b)'s last bound.
fn verdict(on: &Timeline, reference: Option<i64>, short_s: f64, kg: &dyn Fn(i64) -> f64) {
    if let (Some(r), Some((b, _))) = (reference, on.at(short_s)) {
        let excess_pct = 100.0 * (kg(b) - kg(r)) / kg(r).abs().max(1e-9);
        println!(
            "\n(b) at {short_s:.0} s: {:.1} kg against the best reference {:.1} kg: {excess_pct:+.1} % \
             (target: within 5 %)",
            kg(b),
            kg(r)
        );
    }
    if let Ok(Some((t_s, bound, disc))) = on.bound.lock().map(|b| *b) {
        println!(
            "(b)'s last bound: {disc} at {t_s:.1} s, lower bound {:.1} kg, gap {:.1} kg ({:.0} % of the best's extra fuel over the floor)",
            kg(bound.lower_bound_g),
            bound.gap_g().map_or(f64::NAN, |g| g as f64 / 1000.0),
            100.0 * bound.gap().unwrap_or(f64::NAN)
        );
    }
}

/// One ToulBar2 run of the `anytime` benchmark.
struct Toulbar2Run {
    disc: Discretisation,
    mean_trajectories: usize,
    export_s: f64,
    limit_s: f64,
    cost_g: Option<i64>,
    status: String,
}

/// ToulBar2 on the largest rung of the ladder whose export fits [`TOULBAR2_MAX_PAIRS`],
/// with the greedy's cost + 1 as `-ub` (the paper's protocol), once per CPU-time limit.
fn toulbar2_on_largest_rung(c: &Conflict, limits_s: &[f64]) -> anyhow::Result<Vec<Toulbar2Run>> {
    let unlimited = Budget::unlimited();
    for disc in anytime::default_ladder().into_iter().rev() {
        let Ok(instance) = Instance::generate(c, disc, &unlimited) else {
            continue;
        };
        let sep = instance.separation();
        let n = sep.aircraft();
        let pairs: u64 = (0..n)
            .flat_map(|i| ((i + 1)..n).map(move |j| (i, j)))
            .filter(|&(i, j)| sep.interacts(i, j))
            .map(|(i, j)| (sep.set(i).len() * sep.set(j).len()) as u64)
            .sum();
        if pairs > TOULBAR2_MAX_PAIRS {
            continue;
        }
        let greedy = greedy_best(&sep, &mut unlimited.meter())
            .ok()
            .flatten()
            .map(|s| s.cost_g);
        let ub = greedy.map(|g| g + 1);
        let t0 = Instant::now();
        let (text, _, _) =
            lumberjack_core::search::wcsp::export("lumberjack", &sep, ub, &mut unlimited.meter())
                .map_err(|r| anyhow::anyhow!("export of {disc} stopped: {r:?}"))?;
        let export_s = t0.elapsed().as_secs_f64();
        let counts = instance.trajectory_counts();
        let mean_trajectories = counts.iter().sum::<usize>() / counts.len().max(1);
        let mut runs = Vec::new();
        for &limit_s in limits_s {
            let (cost_g, status) = run_toulbar2(&text, ub, limit_s, &sep)?;
            // Nothing better than the bound it was given: its answer is the greedy's.
            let cost_g = cost_g.or(greedy);
            runs.push(Toulbar2Run {
                disc,
                mean_trajectories,
                export_s,
                limit_s,
                cost_g,
                status,
            });
        }
        return Ok(runs);
    }
    Ok(Vec::new())
}

/// Runs ToulBar2 with `-timer` (CPU seconds after loading) and reads the best solution it
/// printed, whether it finished or was stopped; its cost is checked against its values.
fn run_toulbar2(
    wcsp: &str,
    ub: Option<i64>,
    limit_s: f64,
    sep: &Separation<'_>,
) -> anyhow::Result<(Option<i64>, String)> {
    use lumberjack_core::search::wcsp::{parse_toulbar2_output, Toulbar2Answer};
    use std::io::Read as _;
    let Some(bin) = crate::toulbar2::binary() else {
        return Ok((None, "not installed".into()));
    };
    let path = std::env::temp_dir().join(format!("lumberjack-bench-{}.wcsp", std::process::id()));
    std::fs::write(&path, wcsp)?;
    let mut cmd = std::process::Command::new(bin);
    cmd.arg(&path)
        .arg("-s")
        .arg(format!("-timer={}", limit_s.ceil() as u64));
    if let Some(ub) = ub {
        cmd.arg(format!("-ub={ub}"));
    }
    let mut child = cmd
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()?;
    let mut stdout = child.stdout.take().context("no stdout")?;
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stdout.read_to_string(&mut s);
        s
    });
    // Loading is outside `-timer`: give it as long again, then stop it.
    let wall = Duration::from_secs_f64(2.0 * limit_s + 60.0);
    let t0 = Instant::now();
    let mut killed = false;
    while child.try_wait()?.is_none() {
        if t0.elapsed() >= wall {
            let _ = child.kill();
            killed = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.wait();
    let out = reader.join().unwrap_or_default();
    let _ = std::fs::remove_file(&path);
    let checked = |cost: i64, values: Option<Vec<usize>>| {
        values
            .filter(|v| v.len() == sep.aircraft())
            .filter(|v| v.iter().enumerate().all(|(i, &k)| k < sep.set(i).len()))
            .map(|v| lumberjack_core::search::Solution::from_choice(sep, v))
            .filter(|s| s.cost_g == cost && s.is_feasible(sep))
            .map(|s| s.cost_g)
    };
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(match parse_toulbar2_output(&out) {
        Toulbar2Answer::Optimum { cost, values } => (
            checked(cost, values),
            format!("optimum, {wall_s:.0} s wall"),
        ),
        Toulbar2Answer::Feasible { cost, values } => (
            checked(cost, values),
            format!(
                "stopped{}, {wall_s:.0} s wall",
                if killed { " (killed)" } else { "" }
            ),
        ),
        Toulbar2Answer::NoSolution => (None, "nothing below the greedy bound".into()),
        Toulbar2Answer::TimeLimit => (None, "time limit, nothing below the greedy bound".into()),
        Toulbar2Answer::Unknown(_) => (None, "unreadable".into()),
    })
}

// ---- `bench sector` -------------------------------------------------------------------

/// Whether a whole-sector advisory is separated.
fn separated(i: &Improvement) -> bool {
    i.advisory.separated
}

fn sector_bench(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.sector_deadline_s > 0.0,
        "--sector-deadline-s must be positive"
    );
    let seeds = list::<u64>(&args.sector_seeds, "--sector-seeds")?;
    let n = args.sector_aircraft;
    println!(
        "## A whole sector: {n} aircraft, {:.0} s deadline, {} threads\n",
        args.sector_deadline_s,
        threads(args)
    );
    table_head(&[
        "seed",
        "conflicts (pairs)",
        "aircraft in conflict",
        "clusters",
        "largest (moving + locked)",
        "resolved",
        "first advisory (s)",
        "all resolved (s)",
        "extra fuel (kg)",
        "aircraft ordered",
        "orders per ordered aircraft",
        "orders to unconflicted",
    ]);
    for &seed in &seeds {
        sector_run(n, seed, args)?;
    }
    println!(
        "\nThe same sectors as one instance (the anytime driver on the whole request, every \
         aircraft free to move, as before the split):\n"
    );
    table_head(&[
        "seed",
        "first separated advisory (s)",
        "extra fuel (kg)",
        "aircraft ordered",
        "orders to unconflicted",
    ]);
    for &seed in &seeds {
        sector_whole_run(n, seed, args)?;
    }
    println!(
        "\nThe time to resolve all is the first whole-sector advisory in which every cluster is \
         separated; each advisory is the whole sector (the nominal trajectory for every aircraft \
         in no conflict). Peak resident memory of the process: {}.\n",
        peak_rss().map_or("unknown".into(), |kib| format!("{} MiB", kib >> 10))
    );
    Ok(())
}

/// The process's peak resident set (`VmHWM` of `/proc/self/status`), KiB.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn sector_run(n: usize, seed: u64, args: &BenchArgs) -> anyhow::Result<()> {
    let limits = args.limits(n.max(1));
    let c = Conflict::new(&scenario::sector(n, seed, Noise::PAPER), &limits)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let cfg = AnytimeConfig {
        workers: threads(args),
        ..AnytimeConfig::default()
    };
    let trace = Recorder::new(separated);
    let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(args.sector_deadline_s));
    let out = sector::solve_sector_detailed(&c, &cfg, &budget, &trace);
    let points = trace.into_points();
    let in_conflict: std::collections::BTreeSet<usize> = out
        .partition
        .iter()
        .flat_map(|p| p.conflicts.iter().flatten().copied())
        .collect();
    let conflicts = out.partition.as_ref().map_or(0, |p| p.conflicts.len());
    let largest = out
        .clusters
        .iter()
        .max_by_key(|o| o.cluster.members.len())
        .map_or("-".into(), |o| {
            format!(
                "{} + {}",
                o.cluster.members.len(),
                o.cluster.neighbours.len()
            )
        });
    let resolved = out.clusters.iter().filter(|o| o.separated).count();
    let first = points.first().map_or("-".into(), |p| format!("{:.2}", p.0));
    let all = points
        .iter()
        .find(|p| p.1)
        .map_or("not within the deadline".into(), |p| format!("{:.2}", p.0));
    let best = out.result.best.as_ref();
    let extra = best.map_or("-".into(), |b| format!("{:.1}", b.advisory.extra_fuel_kg));
    let orders: Vec<(usize, usize)> = best.map_or(Vec::new(), |b| {
        b.advisory
            .aircraft
            .iter()
            .enumerate()
            .filter(|(_, a)| !a.orders.is_empty())
            .map(|(i, a)| (i, a.orders.len()))
            .collect()
    });
    let ordered = orders.len();
    let per = if ordered == 0 {
        "-".into()
    } else {
        let total: usize = orders.iter().map(|o| o.1).sum();
        format!("{:.2}", total as f64 / ordered as f64)
    };
    let stray = orders
        .iter()
        .filter(|o| !in_conflict.contains(&o.0))
        .count();
    println!(
        "| {seed} | {conflicts} | {} | {} | {largest} | {resolved}/{} | {first} | {all} | {extra} | \
         {ordered} | {per} | {stray} |",
        in_conflict.len(),
        out.clusters.len(),
        out.clusters.len(),
    );
    Ok(())
}

/// One sector as a single instance (no split), for comparison.
fn sector_whole_run(n: usize, seed: u64, args: &BenchArgs) -> anyhow::Result<()> {
    let limits = args.limits(n.max(1));
    let c = Conflict::new(&scenario::sector(n, seed, Noise::PAPER), &limits)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let in_conflict: std::collections::BTreeSet<usize> =
        sector::partition(&c, &Budget::unlimited())
            .map_err(|r| anyhow::anyhow!("partition stopped: {r:?}"))?
            .iter()
            .flat_map(|p| p.conflicts.iter().flatten().copied())
            .collect();
    let trace = Recorder::new(separated);
    let result = anytime_run(
        &c,
        LnsPolicy::default(),
        args.sector_deadline_s,
        threads(args),
        &trace,
    );
    let points = trace.into_points();
    let first = points
        .iter()
        .find(|p| p.1)
        .map_or("not within the deadline".into(), |p| format!("{:.2}", p.0));
    let best = result.best.as_ref().filter(|b| b.advisory.separated);
    let extra = best.map_or("-".into(), |b| format!("{:.1}", b.advisory.extra_fuel_kg));
    let ordered: Vec<usize> = best.map_or(Vec::new(), |b| {
        b.advisory
            .aircraft
            .iter()
            .enumerate()
            .filter(|(_, a)| !a.orders.is_empty())
            .map(|(i, _)| i)
            .collect()
    });
    let stray = ordered.iter().filter(|i| !in_conflict.contains(i)).count();
    println!(
        "| {seed} | {first} | {extra} | {} | {stray} |",
        ordered.len()
    );
    Ok(())
}

// ---- `bench vertical` -----------------------------------------------------------------

/// What the `vertical` experiment keeps of an advisory: its extra fuel (kg) and orders.
fn fuel_and_orders(i: &Improvement) -> (f64, OrderCount) {
    (i.advisory.extra_fuel_kg, OrderCount::of(&i.advisory))
}

/// A benchmark's generator: (profile, aircraft, seed, noise) to a request.
type Make = fn(Profile, usize, u64, Noise) -> ConflictSpec;

/// The benchmarks the `vertical` experiment spreads over levels: (name, generator).
const VERTICAL_BENCHMARKS: [(&str, Make); 2] = [
    ("Crossing Flows", scenario::crossing_flows_in),
    ("Roundabout", scenario::roundabout_in),
];

/// One instance of the `vertical` experiment: a benchmark with `aircraft` aircraft over
/// `levels` adjacent levels ([`scenario::vertical`]).
struct VerticalRow {
    benchmark: &'static str,
    make: Make,
    aircraft: usize,
    levels: usize,
}

impl VerticalRow {
    fn name(&self) -> String {
        format!(
            "{} {}, {} levels",
            self.benchmark, self.aircraft, self.levels
        )
    }

    /// The instance of `seed`, with level changes allowed or not (then the same aircraft at
    /// the same levels, climbing alike, without vertical orders).
    fn spec(&self, profile: Profile, seed: u64, level_changes: bool) -> ConflictSpec {
        let base = (self.make)(profile, self.aircraft, seed, Noise::PAPER);
        let mut spec = scenario::vertical(base, self.levels);
        if !level_changes {
            spec.levels = None;
        }
        spec
    }
}

/// The `vertical` experiment (issue 13): the vertical variants of Crossing Flows and the
/// Roundabout, every method on one discretisation, then the anytime ladder.
fn vertical_bench(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    let discs = args
        .vertical_disc
        .iter()
        .map(|d| match list::<u8>(d, "--vertical-disc")?[..] {
            [p, m, g] => {
                let disc = Discretisation::new(p, m, g);
                disc.validate().context("--vertical-disc")?;
                Ok(disc)
            }
            _ => anyhow::bail!("--vertical-disc takes p,m,g, not '{d}'"),
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let sizes = list::<String>(&args.vertical_sizes, "--vertical-sizes")?
        .iter()
        .map(
            |s| match s.split_once('x').map(|(n, l)| (n.parse(), l.parse())) {
                Some((Ok(n), Ok(l))) => Ok((n, l)),
                _ => anyhow::bail!("--vertical-sizes takes AIRCRAFTxLEVELS, not '{s}'"),
            },
        )
        .collect::<anyhow::Result<Vec<(usize, usize)>>>()?;
    let rows: Vec<VerticalRow> = VERTICAL_BENCHMARKS
        .into_iter()
        .flat_map(|(benchmark, make)| {
            sizes.iter().map(move |&(aircraft, levels)| VerticalRow {
                benchmark,
                make,
                aircraft,
                levels,
            })
        })
        .collect();
    println!(
        "## Vertical resolution (issue 13, profile {})\n",
        args.profile.name()
    );
    for disc in discs {
        vertical_fixed(args, methods, disc, &rows)?;
    }
    vertical_anytime(args, &rows)
}

/// Every method on the vertical instances at `disc`, and the exact search on the same
/// instances without level changes: time to the proven optimum, its extra fuel and orders.
fn vertical_fixed(
    args: &BenchArgs,
    methods: &[Solver],
    disc: Discretisation,
    rows: &[VerticalRow],
) -> anyhow::Result<()> {
    println!("### Every method on one discretisation ({disc})\n");
    table_head(&[
        "instance",
        "method",
        "trajectories/aircraft",
        "proved optimum",
        "gen + solve, mean",
        "extra fuel mean (kg)",
        "manoeuvre orders mean",
        "of them level changes",
    ]);
    let mut verdicts = Vec::new();
    for r in rows {
        let (vertical, vertical_n) = run_row(args, methods, disc, &|seed| {
            r.spec(args.profile, seed, true)
        })?;
        let (horizontal, horizontal_n) = run_row(args, &[Solver::Exact], disc, &|seed| {
            r.spec(args.profile, seed, false)
        })?;
        for (&m, cell) in methods.iter().zip(&vertical) {
            let method = format!("{}, level changes", method_label(m, args));
            vertical_fixed_line(&r.name(), &method, vertical_n, cell, args.runs);
        }
        let method = format!("{}, horizontal only", method_label(Solver::Exact, args));
        vertical_fixed_line(&r.name(), &method, horizontal_n, &horizontal[0], args.runs);
        let disagree = disagreements(&vertical, methods, args.runs);
        if disagree > 0 {
            verdicts.push(format!(
                "- {}: **{disagree} runs DISAGREE** between methods",
                r.name()
            ));
        }
        if let Some(b) = methods.iter().position(|&m| m == Solver::Exact) {
            verdicts.push(format!(
                "- {}: {}",
                r.name(),
                level_changes_verdict(&vertical[b], &horizontal[0], args.runs)
            ));
        }
    }
    println!(
        "\n{} runs per instance, time-out {} s per run (generation included); 'proved optimum': \
         the runs in which the method proved its optimum within the time-out (a method that \
         timed out twice in a row on an instance is not run again); means over those runs.\n",
        args.runs, args.timeout_s
    );
    if !verdicts.is_empty() {
        println!("Level changes against horizontal only, the exact optima paired by run:\n");
        println!("{}\n", verdicts.join("\n"));
    }
    Ok(())
}

/// One line of the methods' table.
fn vertical_fixed_line(instance: &str, method: &str, trajectories: f64, cell: &Cell, runs: usize) {
    let done: Vec<OrderCount> = cell.orders.iter().flatten().copied().collect();
    let mean = |f: fn(&OrderCount) -> usize| {
        if done.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{:.1}",
                done.iter().map(f).sum::<usize>() as f64 / done.len() as f64
            )
        }
    };
    let fuel = if cell.ok == 0 {
        "-".to_string()
    } else {
        kg_2(cell.cost_kg / cell.ok as f64)
    };
    table_row(&[
        instance.to_string(),
        method.to_string(),
        format!("{trajectories:.0}"),
        format!("{}/{runs}", cell.ok),
        cell.show(),
        fuel,
        mean(|o| o.manoeuvres),
        mean(|o| o.vertical),
    ]);
}

/// Whether allowing level changes lowered the optimum's fuel and its orders, over the runs
/// both exact searches proved.
fn level_changes_verdict(vertical: &Cell, horizontal: &Cell, runs: usize) -> String {
    // (vertical cost, horizontal cost, vertical orders, horizontal orders) of one run.
    type Paired = (i64, i64, OrderCount, OrderCount);
    let paired: Vec<Paired> = (0..runs)
        .filter_map(|k| {
            Some((
                vertical.costs[k]?,
                horizontal.costs[k]?,
                vertical.orders[k]?,
                horizontal.orders[k]?,
            ))
        })
        .collect();
    if paired.is_empty() {
        return "no run in which both exact searches proved their optimum".into();
    }
    let count = |f: &dyn Fn(&Paired) -> bool| paired.iter().filter(|p| f(p)).count();
    let saved_kg =
        paired.iter().map(|p| (p.1 - p.0) as f64).sum::<f64>() / 1000.0 / paired.len() as f64;
    format!(
        "of {} runs, extra fuel lower in {} (saving {saved_kg:.2} kg on average over all), \
         equal in {}, higher in {}; orders fewer in {}, as many in {}, more in {}",
        paired.len(),
        count(&|p| p.0 < p.1),
        count(&|p| p.0 == p.1),
        count(&|p| p.0 > p.1),
        count(&|p| p.2.manoeuvres < p.3.manoeuvres),
        count(&|p| p.2.manoeuvres == p.3.manoeuvres),
        count(&|p| p.2.manoeuvres > p.3.manoeuvres),
    )
}

/// The anytime ladder on the same instances with and without level changes, deadline
/// `min(--timeout-s, 5)`: first advisory, time to the best, its extra fuel and orders.
fn vertical_anytime(args: &BenchArgs, rows: &[VerticalRow]) -> anyhow::Result<()> {
    let deadline_s = args.timeout_s.min(5.0);
    let runs = args.runs.min(20);
    println!(
        "### The anytime ladder, {runs} runs per row, deadline {deadline_s} s, {} workers\n",
        threads(args)
    );
    table_head(&[
        "instance",
        "orders",
        "first advisory p50 (ms)",
        "time to best p50 (s)",
        "extra fuel mean (kg)",
        "manoeuvre orders mean",
        "of them level changes",
    ]);
    let mut all_first_ms = Vec::new();
    for r in rows {
        for level_changes in [true, false] {
            let (mut first_ms, mut best_s) = (Vec::new(), Vec::new());
            let (mut fuel_kg, mut orders) = (Vec::new(), Vec::new());
            for k in 0..runs {
                let c = conflict(
                    &r.spec(args.profile, args.seed + k as u64, level_changes),
                    args,
                )?;
                let stream = Recorder::new(fuel_and_orders);
                anytime_run(&c, LnsPolicy::default(), deadline_s, threads(args), &stream);
                let points = stream.into_points();
                let (Some(f), Some(b)) = (points.first(), points.last()) else {
                    continue;
                };
                first_ms.push(f.0 * 1000.0);
                best_s.push(b.0);
                fuel_kg.push(b.1 .0);
                orders.push(b.1 .1);
            }
            if level_changes {
                all_first_ms.extend(&first_ms);
            }
            let n = orders.len().max(1) as f64;
            table_row(&[
                r.name(),
                if level_changes {
                    "with level changes".into()
                } else {
                    "horizontal only".into()
                },
                format!("{:.1}", p50(&mut first_ms)),
                format!("{:.2}", p50(&mut best_s)),
                kg_2(fuel_kg.iter().sum::<f64>() / n),
                format!(
                    "{:.1}",
                    orders.iter().map(|o| o.manoeuvres).sum::<usize>() as f64 / n
                ),
                format!(
                    "{:.1}",
                    orders.iter().map(|o| o.vertical).sum::<usize>() as f64 / n
                ),
            ]);
        }
    }
    println!(
        "\nFirst advisory with level changes, p50 over all {} runs: {:.1} ms (issue 13's \
         target: at most 10 ms).\n",
        all_first_ms.len(),
        p50(&mut all_first_ms)
    );
    Ok(())
}

/// Kilograms to two decimals; an optimum equal to the direct flights up to rounding is 0.00,
/// not -0.00.
fn kg_2(kg: f64) -> String {
    let s = format!("{kg:.2}");
    if s == "-0.00" {
        "0.00".into()
    } else {
        s
    }
}

/// The median (the upper one of an even count), NaN for none.
fn p50(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// A comma-separated flag's values.
fn list<T: std::str::FromStr>(s: &str, flag: &str) -> anyhow::Result<Vec<T>>
where
    T::Err: std::error::Error + Send + Sync + 'static,
{
    s.split(',')
        .map(|v| v.trim().parse::<T>().with_context(|| flag.to_string()))
        .collect()
}
