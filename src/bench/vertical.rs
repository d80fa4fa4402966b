//! `bench vertical` (issue 13): the vertical variants of Crossing Flows and the Roundabout (the
//! aircraft over 3 and 5 levels, one in three climbing): every method on the instances with
//! level changes and the exact search without them, on one discretisation (time to the
//! proven optimum, extra fuel, orders); then the anytime ladder with and without level
//! changes (first advisory latency, time to the best, extra fuel, orders).

use super::compare::{
    disagreements, kg_2, method_label, p50, run_row, table_head, table_row, Cell, OrderCount,
};
use super::{anytime_run, conflict, list, threads, BenchArgs, Recorder};

use anyhow::Context;
use lumberjack_core::anytime::{Improvement, LnsPolicy};
use lumberjack_core::model::ConflictSpec;
use lumberjack_core::scenario::{self, Noise, Profile};
use lumberjack_core::search::Solver;
use lumberjack_core::trajectory::Discretisation;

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
pub(super) fn vertical_bench(args: &BenchArgs, methods: &[Solver]) -> anyhow::Result<()> {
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
