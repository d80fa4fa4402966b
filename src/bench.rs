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
//! - `vertical`: the vertical variants of Crossing Flows and the Roundabout (issue 13: three
//!   levels, climbers), the anytime method with and without level changes side by side: first
//!   advisory latency, time to the best, extra fuel, orders.
//!
//! Every method runs on the same seeded noisy instances in one process; times include
//! generation. A method that times out twice in a row on a row is not run again on that row
//! (its remaining runs count as time-outs and are marked). Results print as Markdown tables.

use std::time::{Duration, Instant};

use anyhow::Context;
use lumberjack_core::anytime::{
    self, AnytimeConfig, Improvement, LnsPolicy, Phase, Progress, Sink,
};
use lumberjack_core::instance::{FixedStatus, Instance, RunnerError};
use lumberjack_core::model::{Conflict, ConflictSpec, Limits};
use lumberjack_core::scenario::{self, Noise, Profile};
use lumberjack_core::search::greedy::greedy_best;
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::sector;
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation};
use rand::{Rng, SeedableRng};

use crate::toulbar2::Toulbar2;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Which experiment: separation, table1, table2, graph1, graph2, section43, anytime, sector, vertical, or all.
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
    /// Which instances: `realistic` (the service's envelope and due times, the Crossing Flows'
    /// streams 3 NM apart) or `paper` (the paper's geometry and trajectory counts).
    #[arg(long, default_value = "realistic")]
    pub profile: Profile,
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

fn conflict(spec: &ConflictSpec) -> anyhow::Result<Conflict> {
    Conflict::new(spec, &Limits { max_aircraft: 64 }).map_err(|e| anyhow::anyhow!("{e}"))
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
    let c = conflict(spec)?;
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
    println!("| measure | value |\n|---|---|");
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
    println!("| p | m | g | n (paper) | n (ours) | legal trajectories (paper) | legal (ours, mean) | ours / paper | enumerated (ours, mean) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let runs = args.runs.min(20);
    for (p, m, g, n_paper, t_paper) in TABLE1 {
        let d = Discretisation::new(p, m, g);
        let (mut legal, mut enumerated, mut count) = (0usize, 0usize, 0usize);
        for k in 0..runs {
            let c = conflict(&scenario::roundabout_in(
                args.profile,
                3,
                args.seed + k as u64,
                Noise::PAPER,
            ))?;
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
        Ok(())
    }
}

/// One method on one instance.
struct Run {
    status: FixedStatus,
    cost_g: Option<i64>,
    generation: Duration,
    solve: Duration,
    direct_fuel_kg: f64,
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
            Some(Run {
                status: out.status,
                cost_g: out.solution.map(|s| s.cost_g),
                generation,
                solve: t1.elapsed(),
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
    let timeout = Duration::from_secs_f64(args.timeout_s);
    let mut cells: Vec<Cell> = methods.iter().map(|_| Cell::default()).collect();
    let mut trajectories = 0.0;
    for k in 0..args.runs {
        let c = conflict(&make(args.seed + k as u64))?;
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
    let mut line = format!(
        "| {label} | {disc} | {:.0} |",
        trajectories / args.runs as f64
    );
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
    let mut h = format!("| {first} | discretisation | trajectories/aircraft |");
    let mut sep = String::from("|---|---|---|");
    for m in methods {
        let label = if *m == Solver::Exact {
            format!("exact ({} threads)", threads(args))
        } else {
            m.name().to_string()
        };
        h.push_str(&format!(" {label} gen + solve |"));
        sep.push_str("---|");
    }
    h.push_str(" mean optimum, extra fuel (kg) |");
    sep.push_str("---|");
    for m in methods.iter().filter(|&&m| m != Solver::Exact) {
        h.push_str(&format!(" {} / exact |", m.name()));
        sep.push_str("---|");
    }
    println!("{h}\n{sep}");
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
    println!("| aircraft | p | m | g | legal trajectories (paper) | legal (ours, mean) | ours / paper | optimum, paper (kg) |");
    println!("|---|---|---|---|---|---|---|---|");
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
                let c = conflict(&scenario::crossing_flows_in(
                    args.profile,
                    n,
                    seed,
                    Noise::PAPER,
                ))?;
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

struct Trace {
    t0: Instant,
    points: std::sync::Mutex<Vec<(Duration, i64, String)>>,
}

impl Sink for Trace {
    fn improvement(&self, i: &Improvement) {
        if let Ok(mut p) = self.points.lock() {
            p.push((
                self.t0.elapsed(),
                i.cost_g,
                format!("{} {}", i.producer.name(), i.discretisation),
            ));
        }
    }
}

fn anytime_20(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    println!("## Section 4.3: 20-aircraft Roundabout\n");
    let c = conflict(&scenario::roundabout_in(
        args.profile,
        20,
        args.seed,
        Noise::PAPER,
    ))?;
    let direct = Instance::generate(&c, Discretisation::new(1, 0, 1), &Budget::unlimited())
        .map_err(|r| anyhow::anyhow!("generation stopped: {r:?}"))?
        .direct_fuel_kg();
    let extra = |cost_g: i64| format!("{:.1}", cost_g as f64 / 1000.0 - direct);
    // The driver for 6 s.
    let trace = Trace {
        t0: Instant::now(),
        points: std::sync::Mutex::new(Vec::new()),
    };
    let budget = Budget::unlimited().with_timeout(Duration::from_secs(6));
    let result = anytime::solve_anytime(&c, &AnytimeConfig::default(), &budget, &trace);
    let points = trace.points.into_inner().unwrap_or_default();
    println!("| t (s) | extra fuel (kg) | from |\n|---|---|---|");
    for (t, cost, from) in &points {
        println!("| {:.3} | {} | {from} |", t.as_secs_f64(), extra(*cost));
    }
    println!("\nanytime stop: {:?}\n", result.stop);
    println!("| method | discretisation | trajectories/aircraft | time (s) | extra fuel (kg) |\n|---|---|---|---|---|");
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
    t0: Instant,
    points: std::sync::Mutex<Vec<(f64, i64, String)>>,
    bound: std::sync::Mutex<Option<(f64, anytime::RungBound, Discretisation)>>,
}

impl Timeline {
    fn new() -> Self {
        Self {
            t0: Instant::now(),
            points: std::sync::Mutex::new(Vec::new()),
            bound: std::sync::Mutex::new(None),
        }
    }

    /// The best cost found by `t_s`, and what found it.
    fn at(&self, t_s: f64) -> Option<(i64, String)> {
        let points = self.points.lock().ok()?;
        points
            .iter()
            .filter(|p| p.0 <= t_s)
            .min_by_key(|p| p.1)
            .map(|p| (p.1, p.2.clone()))
    }

    /// The best cost, when it was found and what found it.
    fn best(&self) -> Option<(f64, i64, String)> {
        let points = self.points.lock().ok()?;
        points.iter().min_by_key(|p| p.1).cloned()
    }
}

impl Sink for Timeline {
    fn improvement(&self, i: &Improvement) {
        if let Ok(mut p) = self.points.lock() {
            let from = format!("{} {}", i.producer.name(), i.discretisation);
            p.push((self.t0.elapsed().as_secs_f64(), i.cost_g, from));
        }
    }

    fn progress(&self, p: &Progress) {
        if let (Phase::Bounded | Phase::Finished, Some(b)) = (p.phase, p.bound) {
            if let Ok(mut bound) = self.bound.lock() {
                *bound = Some((self.t0.elapsed().as_secs_f64(), b, p.discretisation));
            }
        }
    }
}

/// One anytime run of `deadline_s` with `policy`.
fn timeline(c: &Conflict, policy: LnsPolicy, deadline_s: f64, workers: usize) -> Timeline {
    let t = Timeline::new();
    let cfg = AnytimeConfig {
        workers,
        ..AnytimeConfig::default()
    };
    let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(deadline_s));
    anytime::solve_anytime_with(c, &cfg, policy, &budget, &t);
    t
}

/// The checkpoints of the `anytime` table, seconds.
const CHECKPOINTS_S: [f64; 4] = [2.0, 5.0, 10.0, 20.0];

/// ToulBar2 gets the largest rung whose export checks at most this many pairs of
/// trajectories: the export enumerates every pair (about a minute here at this size), and
/// ToulBar2 must hold the tuples in memory.
const TOULBAR2_MAX_PAIRS: u64 = 30_000_000;

fn anytime_compare(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    anyhow::ensure!(args.long_s > 0.0, "--long-s must be positive");
    let sizes: Vec<usize> = args
        .aircraft
        .split(',')
        .map(|n| n.trim().parse::<usize>().context("--aircraft"))
        .collect::<anyhow::Result<_>>()?;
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
    let c = conflict(&scenario::roundabout_in(
        args.profile,
        n,
        args.seed,
        Noise::PAPER,
    ))?;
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
    let heads: Vec<String> = checkpoints.iter().map(|t| format!("{t:.0} s")).collect();
    println!("| method | {} | best from |", heads.join(" | "));
    println!("|---|{}---|", "---|".repeat(checkpoints.len()));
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
    println!("\n| reference | extra fuel (kg) | found at (s) | from |\n|---|---|---|---|");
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

/// Whole-sector advisories of one run, timed from its start: (s, separated, extra fuel kg).
struct SectorTrace {
    t0: Instant,
    points: std::sync::Mutex<Vec<(f64, bool, f64)>>,
}

impl Sink for SectorTrace {
    fn improvement(&self, i: &Improvement) {
        if let Ok(mut p) = self.points.lock() {
            let t = self.t0.elapsed().as_secs_f64();
            p.push((t, i.advisory.separated, i.advisory.extra_fuel_kg));
        }
    }
}

fn sector_bench(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.sector_deadline_s > 0.0,
        "--sector-deadline-s must be positive"
    );
    let seeds: Vec<u64> = args
        .sector_seeds
        .split(',')
        .map(|s| s.trim().parse::<u64>())
        .collect::<Result<_, _>>()
        .context("--sector-seeds")?;
    let n = args.sector_aircraft;
    println!(
        "## A whole sector: {n} aircraft, {:.0} s deadline, {} threads\n",
        args.sector_deadline_s,
        threads(args)
    );
    println!(
        "| seed | conflicts (pairs) | aircraft in conflict | clusters | largest (moving + locked) | \
         resolved | first advisory (s) | all resolved (s) | extra fuel (kg) | aircraft ordered | \
         orders per ordered aircraft | orders to unconflicted |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &seed in &seeds {
        sector_run(n, seed, args)?;
    }
    println!(
        "\nThe same sectors as one instance (the anytime driver on the whole request, every \
         aircraft free to move, as before the split):\n"
    );
    println!("| seed | first separated advisory (s) | extra fuel (kg) | aircraft ordered | orders to unconflicted |");
    println!("|---|---|---|---|---|");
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
    let limits = Limits {
        max_aircraft: n.max(1),
    };
    let c = Conflict::new(&scenario::sector(n, seed, Noise::PAPER), &limits)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let cfg = AnytimeConfig {
        workers: threads(args),
        ..AnytimeConfig::default()
    };
    let trace = SectorTrace {
        t0: Instant::now(),
        points: std::sync::Mutex::new(Vec::new()),
    };
    let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(args.sector_deadline_s));
    let out = sector::solve_sector_detailed(&c, &cfg, &budget, &trace);
    let points = trace.points.into_inner().unwrap_or_default();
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
    let limits = Limits {
        max_aircraft: n.max(1),
    };
    let c = Conflict::new(&scenario::sector(n, seed, Noise::PAPER), &limits)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let in_conflict: std::collections::BTreeSet<usize> =
        sector::partition(&c, &Budget::unlimited())
            .map_err(|r| anyhow::anyhow!("partition stopped: {r:?}"))?
            .iter()
            .flat_map(|p| p.conflicts.iter().flatten().copied())
            .collect();
    let cfg = AnytimeConfig {
        workers: threads(args),
        ..AnytimeConfig::default()
    };
    let trace = SectorTrace {
        t0: Instant::now(),
        points: std::sync::Mutex::new(Vec::new()),
    };
    let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(args.sector_deadline_s));
    let result = anytime::solve_anytime(&c, &cfg, &budget, &trace);
    let points = trace.points.into_inner().unwrap_or_default();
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

/// What one anytime run of the `vertical` experiment streamed: (time s, extra fuel kg,
/// manoeuvre orders, of which vertical), in order.
struct Stream {
    t0: Instant,
    points: std::sync::Mutex<Vec<(f64, f64, usize, usize)>>,
}

impl Sink for Stream {
    fn improvement(&self, i: &Improvement) {
        let orders = i.advisory.aircraft.iter().flat_map(|a| &a.orders);
        let (all, vertical) = orders.fold((0, 0), |(n, v), o| {
            (
                n + usize::from(o.order.is_manoeuvre()),
                v + usize::from(o.order.is_vertical()),
            )
        });
        if let Ok(mut p) = self.points.lock() {
            let t = self.t0.elapsed().as_secs_f64();
            p.push((t, i.advisory.extra_fuel_kg, all, vertical));
        }
    }

    fn progress(&self, _: &Progress) {}
}

/// The `vertical` experiment: each instance solved by the anytime method with level changes
/// and without (the same aircraft and levels), deadline `min(--timeout-s, 5)`.
fn vertical_bench(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    let deadline_s = args.timeout_s.min(5.0);
    let runs = args.runs.min(20);
    println!("## Vertical resolution (issue 13)\n");
    println!(
        "{runs} runs per row, deadline {deadline_s} s, {} workers; aircraft over 3 levels, one in three climbing.\n",
        threads(args)
    );
    println!("| instance | orders | first advisory p50 (ms) | time to best p50 (s) | extra fuel mean (kg) | orders mean | vertical orders mean |");
    println!("|---|---|---|---|---|---|---|");
    type Make = fn(Profile, usize, u64, Noise) -> ConflictSpec;
    let rows: [(&str, Make, usize); 2] = [
        ("Crossing Flows", scenario::crossing_flows_in, 6),
        ("Roundabout", scenario::roundabout_in, 6),
    ];
    for (label, make, n) in rows {
        for vertical in [true, false] {
            let (mut first, mut best_t) = (Vec::new(), Vec::new());
            let (mut fuel, mut orders, mut vorders) = (0.0, 0.0, 0.0);
            for k in 0..runs {
                let mut spec = scenario::vertical(
                    make(args.profile, n, args.seed + k as u64, Noise::PAPER),
                    3,
                );
                if !vertical {
                    spec.levels = None;
                }
                let c = conflict(&spec)?;
                let stream = Stream {
                    t0: Instant::now(),
                    points: std::sync::Mutex::new(Vec::new()),
                };
                let cfg = AnytimeConfig {
                    workers: threads(args),
                    ..AnytimeConfig::default()
                };
                let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(deadline_s));
                anytime::solve_anytime_with(&c, &cfg, LnsPolicy::default(), &budget, &stream);
                let points = stream
                    .points
                    .lock()
                    .map_err(|_| anyhow::anyhow!("poisoned"))?;
                let (Some(f), Some(b)) = (points.first(), points.last()) else {
                    continue;
                };
                first.push(f.0 * 1000.0);
                best_t.push(b.0);
                fuel += b.1 / runs as f64;
                orders += b.2 as f64 / runs as f64;
                vorders += b.3 as f64 / runs as f64;
            }
            let p50 = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
            };
            println!(
                "| {label} {n}, vertical | {} | {:.1} | {:.2} | {fuel:.1} | {orders:.1} | {vorders:.1} |",
                if vertical { "with level changes" } else { "horizontal only" },
                p50(&mut first),
                p50(&mut best_t),
            );
        }
    }
    println!();
    Ok(())
}
