//! The paper's experiments, measured side by side on this machine (`lumberjack bench`):
//!
//! - `separation`: nanoseconds per compatibility check and trajectories generated per second.
//! - `table1`: trajectory counts of Table 1's rows on a 3-aircraft Roundabout, beside the
//!   paper's.
//! - `table2`: Crossing Flows with 2/4/6/8 aircraft on Table 2's four (p;m;n) rows.
//! - `graph1`: the 3-aircraft Roundabout over Table 1's rows (Fig. "graph1").
//! - `graph2`: the Roundabout with 2 to 10 aircraft at about 850 trajectories each
//!   (Fig. "graph2").
//! - `anytime`: the 20-aircraft Roundabout of Section 4.3.
//!
//! Every method runs on the same seeded noisy instances in one process; times include
//! generation. A method that times out twice in a row on a row is not run again on that row
//! (its remaining runs count as time-outs and are marked). Results print as Markdown tables.

use std::time::{Duration, Instant};

use anyhow::Context;
use lumberjack_core::anytime::{self, AnytimeConfig, Improvement, Sink};
use lumberjack_core::instance::{FixedStatus, Instance, RunnerError};
use lumberjack_core::model::{Conflict, ConflictSpec, Limits};
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::greedy::greedy_best;
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation};
use rand::{Rng, SeedableRng};

use crate::toulbar2::Toulbar2;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Which experiment: separation, table1, table2, graph1, graph2, anytime, or all.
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
        ("anytime", anytime_20),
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
        &scenario::crossing_flows(4, args.seed, Noise::PAPER),
        args,
    )?;
    separation_on(
        "Roundabout",
        &scenario::roundabout(4, args.seed, Noise::PAPER),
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
            let g = generate(a, &c.zones, &c.wind, disc, &|| false);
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
    println!("## Table 1: trajectories per aircraft, 3-aircraft Roundabout\n");
    println!("| p | m | g | n (paper) | n (ours) | legal trajectories (paper) | legal (ours, mean) | enumerated (ours, mean) |");
    println!("|---|---|---|---|---|---|---|---|");
    let runs = args.runs.min(20);
    for (p, m, g, n_paper, t_paper) in TABLE1 {
        let d = Discretisation::new(p, m, g);
        let (mut legal, mut enumerated, mut count) = (0usize, 0usize, 0usize);
        for k in 0..runs {
            let c = conflict(&scenario::roundabout(3, args.seed + k as u64, Noise::PAPER))?;
            for a in &c.aircraft {
                let s = generate(a, &c.zones, &c.wind, &d, &|| false).set;
                legal += s.len();
                enumerated += s.enumerated;
                count += 1;
            }
        }
        println!(
            "| {p} | {m} | {g} | {n_paper} | {} | {t_paper:.0} | {:.0} | {:.0} |",
            d.choices_per_segment(),
            legal as f64 / count as f64,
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

fn table2(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
    println!("## Table 2: Crossing Flows\n");
    header("aircraft", methods, args);
    for n in [2usize, 4, 6, 8] {
        if n > args.max_aircraft {
            continue;
        }
        for (p, m, g) in [(2, 2, 3), (4, 2, 2), (5, 2, 2), (7, 2, 2)] {
            row(
                &n.to_string(),
                args,
                methods,
                Discretisation::new(p, m, g),
                &|seed| scenario::crossing_flows(n, seed, Noise::PAPER),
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
            scenario::roundabout(3, seed, Noise::PAPER)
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
            &|seed| scenario::roundabout(n, seed, Noise::PAPER),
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
    let c = conflict(&scenario::roundabout(20, args.seed, Noise::PAPER))?;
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
