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
use lumberjack_core::model::{Conflict, ConflictSpec, Limits};
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::greedy::greedy_best;
use lumberjack_core::search::{Budget, SolverKind};
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation, TrajectorySet};
use rand::{Rng, SeedableRng};

use crate::cli::{generate_all, run_fixed, FixedRun};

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
    let methods: Vec<SolverKind> = args
        .methods
        .split(',')
        .map(|m| m.trim().parse::<SolverKind>().map_err(anyhow::Error::msg))
        .collect::<anyhow::Result<_>>()?;
    anyhow::ensure!(args.runs > 0, "--runs must be at least 1");
    anyhow::ensure!(args.timeout_s > 0.0, "--timeout-s must be positive");
    let all = args.experiment == "all";
    let mut known = false;
    for (name, f) in [
        (
            "separation",
            separation as fn(&BenchArgs, &[SolverKind]) -> anyhow::Result<()>,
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

fn separation(args: &BenchArgs, _: &[SolverKind]) -> anyhow::Result<()> {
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
    let t0 = Instant::now();
    let mut generated = 0usize;
    let mut enumerated = 0usize;
    let mut rounds = 0;
    while t0.elapsed() < Duration::from_secs(2) || rounds == 0 {
        for a in &c.aircraft {
            let g = generate(a, &c.zones, &disc, &|| false);
            generated += g.set.len();
            enumerated += g.set.enumerated;
        }
        rounds += 1;
    }
    let gen_s = t0.elapsed().as_secs_f64();
    let (sets, _) = generate_all(&c, &disc, &Budget::unlimited());
    let sep = Separation::new(&c, sets.iter().collect(), 5.0 + anytime::SOLVER_MARGIN_NM);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let pairs: Vec<(usize, usize, usize, usize)> = (0..1_000_000)
        .map(|_| {
            let i = rng.random_range(0..sets.len());
            let j = (i + rng.random_range(1..sets.len())) % sets.len();
            (
                i,
                rng.random_range(0..sets[i].len()),
                j,
                rng.random_range(0..sets[j].len()),
            )
        })
        .collect();
    let t1 = Instant::now();
    let mut compatible = 0usize;
    let mut calls = 0usize;
    while t1.elapsed() < Duration::from_secs(2) || calls == 0 {
        for &(i, a, j, b) in &pairs {
            compatible += usize::from(sep.compatible(i, a, j, b));
        }
        calls += pairs.len();
    }
    let ns = t1.elapsed().as_secs_f64() * 1e9 / calls as f64;
    // The search's own pattern: one trajectory against every trajectory of another aircraft
    // (a compatibility row), one call per pair, and batched with `fill_row`.
    let row_draws: Vec<(usize, usize, usize)> = (0..2000)
        .map(|_| {
            let i = rng.random_range(0..sets.len());
            let j = (i + rng.random_range(1..sets.len())) % sets.len();
            (i, rng.random_range(0..sets[i].len()), j)
        })
        .collect();
    let t2 = Instant::now();
    let mut row_calls = 0usize;
    let mut row_compatible = 0usize;
    for &(i, a, j) in &row_draws {
        for b in 0..sets[j].len() {
            row_compatible += usize::from(sep.compatible(i, a, j, b));
        }
        row_calls += sets[j].len();
    }
    let row_ns = t2.elapsed().as_secs_f64() * 1e9 / row_calls as f64;
    let t3 = Instant::now();
    let mut batch_calls = 0u64;
    let mut batch_compatible = 0usize;
    for &(i, a, j) in &row_draws {
        let len = sets[j].len();
        let mut mask = vec![u64::MAX; len.div_ceil(64)];
        if len % 64 != 0 {
            mask[len / 64] = (1u64 << (len % 64)) - 1;
        }
        let mut out = vec![0u64; mask.len()];
        batch_calls += sep.fill_row(i, a, j, &mask, &mut out);
        batch_compatible += out.iter().map(|w| w.count_ones() as usize).sum::<usize>();
    }
    let batch_ns = t3.elapsed().as_secs_f64() * 1e9 / batch_calls as f64;
    anyhow::ensure!(
        batch_compatible == row_compatible,
        "fill_row disagrees with compatible"
    );
    let sizes: Vec<usize> = sets.iter().map(TrajectorySet::len).collect();
    println!(
        "instance: {label}, 4 aircraft, {disc}, trajectories {sizes:?}, seed {}\n",
        args.seed
    );
    println!("| measure | value |\n|---|---|");
    println!("| compatibility check, mean over random pairs | {ns:.1} ns/call |");
    println!(
        "| compatible fraction | {:.1} % |",
        100.0 * compatible as f64 / calls as f64
    );
    println!("| compatibility check, whole rows, one call per pair | {row_ns:.1} ns/call |");
    println!("| compatibility check, whole rows, batched (`fill_row`, the search's path) | {batch_ns:.1} ns/pair |");
    println!(
        "| compatible fraction in rows | {:.1} % |",
        100.0 * row_compatible as f64 / row_calls as f64
    );
    println!(
        "| legal trajectories generated | {:.0} /s |",
        generated as f64 / gen_s
    );
    println!(
        "| candidates enumerated | {:.0} /s |\n",
        enumerated as f64 / gen_s
    );
    Ok(())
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

fn table1(args: &BenchArgs, _: &[SolverKind]) -> anyhow::Result<()> {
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
                let s = generate(a, &c.zones, &d, &|| false).set;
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
}

/// Runs every method on `runs` instances of one row and prints a table line.
fn row(
    label: &str,
    args: &BenchArgs,
    methods: &[SolverKind],
    disc: Discretisation,
    make: &dyn Fn(u64) -> ConflictSpec,
) -> anyhow::Result<()> {
    let timeout = Duration::from_secs_f64(args.timeout_s);
    let mut cells: Vec<Cell> = methods.iter().map(|_| Cell::default()).collect();
    let mut trajectories = 0.0;
    for k in 0..args.runs {
        let c = conflict(&make(args.seed + k as u64))?;
        for (mi, &m) in methods.iter().enumerate() {
            let cell = &mut cells[mi];
            if cell.consecutive_timeouts >= 2 {
                cell.skipped += 1;
                cell.costs.push(None);
                cell.times.push(None);
                continue;
            }
            let r: FixedRun = run_fixed(&c, &disc, m, timeout, threads(args));
            if mi == 0 {
                trajectories +=
                    r.trajectories.iter().sum::<usize>() as f64 / r.trajectories.len() as f64;
            }
            cell.tried += 1;
            let done =
                matches!(r.status, "optimal") || (m == SolverKind::Greedy && r.solution.is_some());
            let no_solution = r.status == "no_solution";
            if done || no_solution {
                cell.ok += 1;
                cell.consecutive_timeouts = 0;
                cell.gen_s += r.generation.as_secs_f64();
                cell.solve_s += r.solve.as_secs_f64();
                let cost = r.solution.as_ref().map(|s| s.cost_g);
                cell.cost_kg += cost.map_or(0.0, |c| c as f64 / 1000.0 - r.direct_fuel_kg);
                cell.costs.push(cost);
                cell.times
                    .push(Some((r.generation + r.solve).as_secs_f64()));
            } else {
                if r.status == "not_installed" {
                    anyhow::bail!("toulbar2 is not installed: apt-get install toulbar2, or drop it from --methods");
                }
                cell.consecutive_timeouts += 1;
                cell.costs.push(None);
                cell.times.push(None);
            }
        }
    }
    // The exact methods must agree wherever both finished.
    let exact_methods: Vec<usize> = (0..methods.len())
        .filter(|&i| methods[i] != SolverKind::Greedy)
        .collect();
    let mut disagreements = 0;
    for k in 0..args.runs {
        let finished: Vec<i64> = exact_methods
            .iter()
            .filter_map(|&i| cells[i].costs[k])
            .collect();
        if finished.windows(2).any(|w| w[0] != w[1]) {
            disagreements += 1;
        }
    }
    let base = methods.iter().position(|&m| m == SolverKind::Exact);
    let mut line = format!(
        "| {label} | {disc} | {:.0} |",
        trajectories / args.runs as f64
    );
    for cell in &cells {
        line.push_str(&format!(" {} |", cell.show()));
    }
    let cost = base
        .and_then(|b| (cells[b].ok > 0).then(|| cells[b].cost_kg / cells[b].ok as f64))
        .map_or("-".into(), |c| format!("{c:.2}"));
    // Where no exact method finished, the greedy's figure, marked.
    line.push_str(&format!(" {cost} |"));
    for (mi, &m) in methods.iter().enumerate() {
        if m == SolverKind::Exact {
            continue;
        }
        // Paired: over the runs that both finished, their total time over ours.
        let ratio = match base {
            Some(b) => {
                let pairs: Vec<(f64, f64)> = (0..args.runs)
                    .filter_map(|k| Some((cells[b].times[k]?, cells[mi].times[k]?)))
                    .collect();
                if pairs.is_empty() {
                    if cells[mi].tried > 0 {
                        "they t-o".to_string()
                    } else {
                        "-".to_string()
                    }
                } else {
                    let (ours, theirs) = pairs
                        .iter()
                        .fold((0.0, 0.0), |(o, t), &(a, b)| (o + a, t + b));
                    format!("{:.1}x", theirs / ours.max(1e-6))
                }
            }
            None => "-".into(),
        };
        line.push_str(&format!(" {ratio} |"));
    }
    if disagreements > 0 {
        line.push_str(&format!(" **{disagreements} DISAGREE** |"));
    }
    println!("{line}");
    Ok(())
}

fn header(first: &str, methods: &[SolverKind], args: &BenchArgs) {
    let mut h = format!("| {first} | discretisation | trajectories/aircraft |");
    let mut sep = String::from("|---|---|---|");
    for m in methods {
        let label = if *m == SolverKind::Exact {
            format!("exact ({} threads)", threads(args))
        } else {
            m.as_str().to_string()
        };
        h.push_str(&format!(" {label} gen + solve |"));
        sep.push_str("---|");
    }
    h.push_str(" mean optimum, extra fuel (kg) |");
    sep.push_str("---|");
    for m in methods.iter().filter(|&&m| m != SolverKind::Exact) {
        h.push_str(&format!(" {} / exact |", m.as_str()));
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

fn table2(args: &BenchArgs, methods: &[SolverKind]) -> anyhow::Result<()> {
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

fn graph1(args: &BenchArgs, methods: &[SolverKind]) -> anyhow::Result<()> {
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

fn graph2(args: &BenchArgs, methods: &[SolverKind]) -> anyhow::Result<()> {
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
                format!("{} {}", i.producer.as_str(), i.discretisation),
            ));
        }
    }
}

fn anytime_20(args: &BenchArgs, _: &[SolverKind]) -> anyhow::Result<()> {
    println!("## Section 4.3: 20-aircraft Roundabout\n");
    let c = conflict(&scenario::roundabout(20, args.seed, Noise::PAPER))?;
    let direct: f64 = {
        let (sets, _) = generate_all(&c, &Discretisation::new(1, 0, 1), &Budget::unlimited());
        sets.iter().map(|s| s.direct_fuel_kg).sum()
    };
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
        println!(
            "| {:.3} | {:.1} | {from} |",
            t.as_secs_f64(),
            *cost as f64 / 1000.0 - direct
        );
    }
    println!("\nanytime stop: {}\n", result.stop.as_str());
    // Greedy on a rung of about 10000 trajectories per aircraft.
    println!("| method | discretisation | trajectories/aircraft | time (s) | extra fuel (kg) |\n|---|---|---|---|---|");
    let anytime_best = result
        .best
        .as_ref()
        .map(|b| b.cost_g as f64 / 1000.0 - direct);
    println!(
        "| anytime (6 s) | ladder | - | 6.0 | {} |",
        anytime_best.map_or("-".into(), |v| format!("{v:.1}"))
    );
    for (p, m, g) in [(8, 2, 2), (2, 1, 1), (3, 2, 1)] {
        let d = Discretisation::new(p, m, g);
        let t0 = Instant::now();
        let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(args.timeout_s));
        let (sets, _) = generate_all(&c, &d, &budget);
        let sep = Separation::new(&c, sets.iter().collect(), 5.0 + anytime::SOLVER_MARGIN_NM);
        let g_res = greedy_best(&sep, &mut budget.meter()).ok().flatten();
        let mean = sets.iter().map(TrajectorySet::len).sum::<usize>() / sets.len();
        println!(
            "| greedy (best of 4 orders) | {d} | {mean} | {:.2} | {} |",
            t0.elapsed().as_secs_f64(),
            g_res.map_or("none".into(), |s| format!(
                "{:.1}",
                s.cost_g as f64 / 1000.0 - direct
            ))
        );
        if p <= 3 {
            let r = run_fixed(
                &c,
                &d,
                SolverKind::Exact,
                Duration::from_secs_f64(args.timeout_s),
                threads(args),
            );
            println!(
                "| exact | {d} | {mean} | {:.2} | {} ({}) |",
                (r.generation + r.solve).as_secs_f64(),
                r.solution.map_or("none".into(), |s| format!(
                    "{:.1}",
                    s.cost_g as f64 / 1000.0 - direct
                )),
                r.status
            );
        }
    }
    println!();
    Ok(())
}
