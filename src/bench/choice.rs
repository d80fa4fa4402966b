//! `bench choice` (issue 24): the controller's choice measured. On the benchmark instances
//! (Crossing Flows and the Roundabout, horizontal and over three levels) at one
//! discretisation: the least-fuel optimum, every label's alternative over the same sets, the
//! share of conflicts a single clearance resolves (one aircraft, one manoeuvre and its
//! resumption) and its fuel premium over the least fuel, and the time the labels take on top
//! of the least-fuel search; then the what-if probe's time (the direct flights, and the
//! best completion around nothing held). The anytime stream's own cost of the alternatives
//! is the slice per finished rung ([`ALTERNATIVES_SLICE`]), bounded here by the labels'
//! time per rung.

use super::compare::{kg_2, p50};
use super::{conflict, list, BenchArgs};

use std::time::Instant;

use lumberjack_core::alternatives::{search, Label, Movers};
use lumberjack_core::anytime::{default_ladder, ALTERNATIVES_SLICE};
use lumberjack_core::instance::Instance;
use lumberjack_core::model::ConflictSpec;
use lumberjack_core::probe::probe;
use lumberjack_core::scenario::{self, Noise, Profile};
use lumberjack_core::search::{exact, Budget, Solver};
use lumberjack_core::trajectory::Discretisation;

/// A benchmark's generator: (profile, aircraft, seed, noise) to a request.
type Make = fn(Profile, usize, u64, Noise) -> ConflictSpec;

/// The discretisation every instance is solved at: a middle rung of the ladder (four
/// segments, two orders, 10-degree and 10 % steps).
const DISC: Discretisation = Discretisation::new(4, 2, 2);

/// One row's figures over its runs.
#[derive(Default)]
struct Row {
    solved: usize,
    /// Solved instances whose direct flights are not separated: the conflicts.
    conflicts: usize,
    single: usize,
    /// Fuel premium of each single-clearance alternative over the optimum, kg.
    premium_kg: Vec<f64>,
    /// Aircraft the least-fuel plan moves, and orders per moved aircraft, summed.
    least_moved: usize,
    least_orders: usize,
    fewest_moved: usize,
    fewest_orders: usize,
    /// Per label, how often it exists.
    exists: [usize; 5],
    exact_s: Vec<f64>,
    labels_s: Vec<f64>,
    /// Labels whose search the slice cut.
    cut: usize,
}

/// The `choice` experiment.
pub(super) fn choice_bench(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    let sizes = list::<usize>(&args.aircraft_choice, "--aircraft-choice")?;
    let benchmarks: [(&str, Make); 2] = [
        ("Crossing Flows", scenario::crossing_flows_in),
        ("Roundabout", scenario::roundabout_in),
    ];
    println!(
        "\n## bench choice: alternatives at {DISC}, {} runs per row\n",
        args.runs
    );
    println!(
        "| instances | conflicts / solved | single clearance (of the conflicts) | its premium p50 / max kg | least fuel: moved, orders/moved | fewest: moved, orders/moved | h / v / s only | exact p50 s | labels p50 / max s | labels cut |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut probe_s: Vec<f64> = Vec::new();
    let mut complete_s: Vec<f64> = Vec::new();
    for (name, make) in benchmarks {
        for levels in [1usize, 3] {
            for &n in sizes.iter().filter(|&&n| n <= args.max_aircraft) {
                let row = run_row(args, make, n, levels, (&mut probe_s, &mut complete_s))?;
                print_row(&format!("{name} {n}, {levels} level(s)"), &row);
            }
        }
    }
    anytime_with_and_without(args, &sizes)?;
    println!(
        "\nProbe (core, no trial): p50 {:.1} ms, max {:.1} ms; with the best completion on the ladder's first 4 rungs: p50 {:.1} ms, max {:.1} ms ({} probes).",
        1e3 * p50(&mut probe_s.clone()),
        1e3 * probe_s.iter().copied().fold(0.0, f64::max),
        1e3 * p50(&mut complete_s.clone()),
        1e3 * complete_s.iter().copied().fold(0.0, f64::max),
        probe_s.len()
    );
    Ok(())
}

fn run_row(
    args: &BenchArgs,
    make: Make,
    n: usize,
    levels: usize,
    (probe_s, complete_s): (&mut Vec<f64>, &mut Vec<f64>),
) -> anyhow::Result<Row> {
    let mut row = Row::default();
    let rungs: Vec<Discretisation> = default_ladder().into_iter().take(4).collect();
    for k in 0..args.runs {
        let base = make(args.profile, n, args.seed + k as u64, Noise::PAPER);
        let spec = if levels > 1 {
            scenario::vertical(base, levels)
        } else {
            base
        };
        let c = conflict(&spec, args)?;
        let budget =
            Budget::unlimited().with_timeout(std::time::Duration::from_secs_f64(args.timeout_s));
        let inst = Instance::generate(&c, DISC, &budget).map_err(|r| anyhow::anyhow!("{r:?}"))?;
        let sep = inst.separation();
        let t0 = Instant::now();
        let out = exact(&sep, None, &mut budget.meter(), &mut |_| {});
        row.exact_s.push(t0.elapsed().as_secs_f64());
        let complete = out.is_complete();
        let Some(best) = out.best.filter(|_| complete) else {
            continue;
        };
        row.solved += 1;
        let least = lumberjack_core::alternatives::Plan::of(
            &inst.sets(),
            Label::FewestClearances,
            best.clone(),
        );
        row.least_moved += least.aircraft_moved;
        row.least_orders += least.orders;
        // The labels as the driver runs them after a finished rung: one slice for all.
        let slice = Budget::unlimited().with_timeout(ALTERNATIVES_SLICE);
        let mut meter = slice.meter();
        let t1 = Instant::now();
        for (li, label) in Label::ALL.into_iter().take(4).enumerate() {
            let found = search(&sep, label, &Movers::default(), &mut meter);
            row.cut += usize::from(found.stopped.is_some());
            let Some(plan) = found.plan else { continue };
            row.exists[li] += 1;
            if label == Label::FewestClearances {
                row.conflicts += usize::from(plan.aircraft_moved > 0);
                row.fewest_moved += plan.aircraft_moved;
                row.fewest_orders += plan.orders;
                if plan.aircraft_moved == 1 && plan.orders <= 2 {
                    row.single += 1;
                    row.premium_kg
                        .push((plan.solution.cost_g - best.cost_g) as f64 / 1000.0);
                }
            }
        }
        row.labels_s.push(t1.elapsed().as_secs_f64());
        let t2 = Instant::now();
        let probed = Budget::unlimited().with_timeout(crate::service::probe::PROBE_BUDGET);
        if probe(&c, &[], None, &probed).is_ok() {
            probe_s.push(t2.elapsed().as_secs_f64());
        }
        let t3 = Instant::now();
        let probed = Budget::unlimited().with_timeout(crate::service::probe::PROBE_BUDGET);
        if probe(&c, &[], Some(&rungs), &probed).is_ok() {
            complete_s.push(t3.elapsed().as_secs_f64());
        }
    }
    Ok(row)
}

/// The anytime stream with and without the alternatives, on the same instances and deadline:
/// the least-fuel stream's best and when it came (the alternatives run on the rung workers,
/// after each finished rung: what they may delay), and how many alternatives streamed.
fn anytime_with_and_without(args: &BenchArgs, sizes: &[usize]) -> anyhow::Result<()> {
    use lumberjack_core::alternatives::Choice;
    use lumberjack_core::anytime::{solve_anytime_choosing, AnytimeConfig, LnsPolicy};
    let deadline_s = args.timeout_s.min(5.0);
    println!("\n| Roundabout, {deadline_s} s, 2 workers | best kg without / with | last improvement s without / with | alternatives streamed |");
    println!("|---|---|---|---|");
    for &n in sizes.iter().filter(|&&n| n >= 4 && n <= args.max_aircraft) {
        for k in 0..args.runs.min(3) {
            let spec = scenario::roundabout_in(args.profile, n, args.seed + k as u64, Noise::PAPER);
            let c = conflict(&spec, args)?;
            let cfg = AnytimeConfig {
                workers: 2,
                ..AnytimeConfig::default()
            };
            let mut cells = Vec::new();
            for choice in [Choice::none(), Choice::all(Vec::new(), Vec::new())] {
                let sink = Timed::new();
                let budget = Budget::unlimited()
                    .with_timeout(std::time::Duration::from_secs_f64(deadline_s));
                let r =
                    solve_anytime_choosing(&c, &cfg, LnsPolicy::default(), &choice, &budget, &sink);
                let last_s = sink.last_s.lock().map_or(f64::NAN, |t| *t);
                let alts = sink.alternatives.load(std::sync::atomic::Ordering::Relaxed);
                cells.push((r.best.map(|b| b.advisory.extra_fuel_kg), last_s, alts));
            }
            let kg = |v: Option<f64>| v.map_or("-".into(), kg_2);
            println!(
                "| {n} seed {} | {} / {} | {:.3} / {:.3} | {} |",
                args.seed + k as u64,
                kg(cells[0].0),
                kg(cells[1].0),
                cells[0].1,
                cells[1].1,
                cells[1].2
            );
        }
    }
    Ok(())
}

/// When the last improvement came, s from the start, and how many alternatives came.
struct Timed {
    t0: Instant,
    last_s: std::sync::Mutex<f64>,
    alternatives: std::sync::atomic::AtomicUsize,
}

impl Timed {
    fn new() -> Self {
        Self {
            t0: Instant::now(),
            last_s: std::sync::Mutex::new(f64::NAN),
            alternatives: std::sync::atomic::AtomicUsize::new(0),
        }
    }
}

impl lumberjack_core::anytime::Sink for Timed {
    fn improvement(&self, _: &lumberjack_core::anytime::Improvement) {
        if let Ok(mut t) = self.last_s.lock() {
            *t = self.t0.elapsed().as_secs_f64();
        }
    }
    fn alternative(&self, _: &lumberjack_core::anytime::Alternative) {
        self.alternatives
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

fn print_row(name: &str, r: &Row) {
    let per = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    let pct = |a: usize| 100.0 * per(a, r.solved);
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let premium = if r.premium_kg.is_empty() {
        "-".to_string()
    } else {
        format!(
            "{} / {}",
            kg_2(p50(&mut r.premium_kg.clone())),
            kg_2(max(&r.premium_kg))
        )
    };
    println!(
        "| {name} | {} / {} | {} ({:.0} %) | {premium} | {:.2}, {:.2} | {:.2}, {:.2} | {:.0} / {:.0} / {:.0} % | {:.3} | {:.3} / {:.3} | {} |",
        r.conflicts,
        r.solved,
        r.single,
        100.0 * per(r.single, r.conflicts),
        per(r.least_moved, r.solved),
        per(r.least_orders, r.least_moved),
        per(r.fewest_moved, r.solved),
        per(r.fewest_orders, r.fewest_moved),
        pct(r.exists[1]),
        pct(r.exists[2]),
        pct(r.exists[3]),
        p50(&mut r.exact_s.clone()),
        p50(&mut r.labels_s.clone()),
        max(&r.labels_s),
        r.cut,
    );
}
