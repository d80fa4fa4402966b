//! `bench density` (issue 20): how the cost of a resolution grows with the work. Airway-grid
//! sectors at three densities (200 aircraft on squares of three sides) and Roundabout
//! circles of 8 to 40 aircraft, each solved as the service does until its deadline: time to
//! the first separated advisory (for a sector: the first advisory, in which the most urgent
//! resolved cluster carries its orders), time until every cluster of at most
//! [`SMALL_CLUSTER`] aircraft is resolved, time until every cluster is, extra fuel at the
//! deadline, orders per ordered aircraft, and the solver's peak accounted memory. Then four
//! 24-aircraft circles at once on one memory account. The rows are also written as CSV
//! (`--density-csv`) for `scripts/plot_density.py`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use lumberjack_core::anytime::{AnytimeConfig, ClusterState, Improvement};
use lumberjack_core::model::{Conflict, ConflictSpec, LevelsSpec, Limits};
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::budget::MemoryAccount;
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::sector;

use super::compare::table_head;
use super::{peak_rss, threads, BenchArgs, Recorder};

/// The clusters the 1 s budget is about: at most this many aircraft.
pub const SMALL_CLUSTER: usize = 8;

/// The memory limit of the concurrent run: the service's `--memory-limit 2GiB`.
const CONCURRENT_LIMIT_BYTES: usize = 2 << 30;

/// What the density benchmark keeps of each advisory.
#[derive(Debug, Clone, Copy)]
struct Point {
    /// Every cluster resolved (or a single instance's separated advisory).
    separated: bool,
    /// At least one cluster resolved (or, for one instance, separated).
    any_resolved: bool,
    /// Every cluster of at most [`SMALL_CLUSTER`] aircraft resolved.
    small_resolved: bool,
}

fn point(i: &Improvement) -> Point {
    if i.clusters.is_empty() {
        let s = i.advisory.separated;
        return Point {
            separated: s,
            any_resolved: s,
            small_resolved: s,
        };
    }
    let resolved = |c: &lumberjack_core::anytime::ClusterView| c.state == ClusterState::Resolved;
    let mut small = i
        .clusters
        .iter()
        .filter(|c| c.members.len() <= SMALL_CLUSTER)
        .peekable();
    // With no small cluster, the small ones are resolved when all are.
    let small_resolved = if small.peek().is_some() {
        small.all(resolved)
    } else {
        i.advisory.separated
    };
    Point {
        separated: i.advisory.separated,
        any_resolved: i.clusters.iter().any(resolved),
        small_resolved,
    }
}

/// One row of the tables and the CSV.
struct Row {
    kind: &'static str,
    name: String,
    aircraft: usize,
    /// Aircraft per 10,000 NM^2 (sectors only).
    density: Option<f64>,
    conflicts: usize,
    clusters: usize,
    largest: usize,
    first_s: Option<f64>,
    small_s: Option<f64>,
    all_s: Option<f64>,
    extra_kg: Option<f64>,
    orders_per_aircraft: Option<f64>,
    peak_mib: f64,
}

pub(super) fn density_bench(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.sector_deadline_s > 0.0,
        "--sector-deadline-s must be positive"
    );
    let sides = super::list::<f64>(&args.density_sides, "--density-sides")?;
    let circles = super::list::<usize>(&args.density_circles, "--density-circles")?;
    let n = args.sector_aircraft;
    println!(
        "## Density: {n}-aircraft airway grids and Roundabout circles, {:.0} s deadline, {} \
         threads\n",
        args.sector_deadline_s,
        threads(args)
    );
    let mut rows = Vec::new();
    for &side in &sides {
        let mut spec = scenario::airway_grid(n, side, args.seed, Noise::PAPER);
        spec.levels = Some(LevelsSpec::default());
        let density = n as f64 / (side * side / 10_000.0);
        rows.push(run(
            "grid",
            format!("grid {side:.0} NM"),
            &spec,
            Some(density),
            args,
        )?);
    }
    for &k in &circles {
        let spec = scenario::roundabout(k, args.seed, Noise::PAPER);
        rows.push(run("circle", format!("circle {k}"), &spec, None, args)?);
    }
    table_head(&[
        "instance",
        "aircraft",
        "density (per 10,000 NM^2)",
        "conflicting pairs",
        "clusters",
        "largest cluster",
        "first separated (s)",
        "clusters <= 8 resolved (s)",
        "all resolved (s)",
        "extra fuel at deadline (kg)",
        "orders per ordered aircraft",
        "peak solver memory (MiB)",
    ]);
    let s = |v: Option<f64>, p: usize| v.map_or("-".into(), |v| format!("{v:.p$}"));
    for r in &rows {
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} |",
            r.name,
            r.aircraft,
            s(r.density, 1),
            r.conflicts,
            r.clusters,
            r.largest,
            s(r.first_s, 2),
            s(r.small_s, 2),
            s(r.all_s, 2),
            s(r.extra_kg, 1),
            s(r.orders_per_aircraft, 2),
            r.peak_mib,
        );
    }
    concurrent(args)?;
    println!(
        "\n\"-\": not within the deadline. Peak resident memory of the process: {}.\n",
        peak_rss().map_or("unknown".into(), |kib| format!("{} MiB", kib >> 10))
    );
    write_csv(&args.density_csv, &rows)?;
    Ok(())
}

/// One instance solved as the service solves it, until the deadline.
fn run(
    kind: &'static str,
    name: String,
    spec: &ConflictSpec,
    density: Option<f64>,
    args: &BenchArgs,
) -> anyhow::Result<Row> {
    let limits = args.limits(spec.aircraft.len().max(1));
    let c = Conflict::new(spec, &limits).map_err(|e| anyhow::anyhow!("{e}"))?;
    let cfg = AnytimeConfig {
        workers: threads(args),
        ..AnytimeConfig::default()
    };
    let account = Arc::new(MemoryAccount::new(CONCURRENT_LIMIT_BYTES));
    let budget = Budget::unlimited()
        .with_timeout(Duration::from_secs_f64(args.sector_deadline_s))
        .with_memory_account(Arc::clone(&account));
    let trace = Recorder::new(point);
    let out = sector::solve_sector_detailed(&c, &cfg, &budget, &trace);
    let points = trace.into_points();
    let unresolved: Vec<String> = out
        .clusters
        .iter()
        .filter(|o| o.view.state != ClusterState::Resolved)
        .map(|o| format!("{} ({:?})", o.cluster.members.len(), o.view.state))
        .collect();
    if !unresolved.is_empty() {
        println!(
            "{name}: {} of {} clusters unresolved at the deadline, of sizes {}",
            unresolved.len(),
            out.clusters.len(),
            unresolved.join(", ")
        );
    }
    let when = |f: fn(&Point) -> bool| points.iter().find(|p| f(&p.1)).map(|p| p.0);
    // A conflict solved as one instance has no partition of its own: its split is counted.
    let counted = match &out.partition {
        Some(_) => out.partition.clone(),
        None => sector::partition(&c, &Budget::unlimited()).unwrap_or(None),
    };
    let conflicts = counted.as_ref().map_or(0, |p| p.conflicts.len());
    let (clusters, largest) = match &out.partition {
        Some(p) => (
            p.clusters.len(),
            p.clusters
                .iter()
                .map(|c| c.members.len())
                .max()
                .unwrap_or(0),
        ),
        None => (1, c.aircraft.len()),
    };
    let best = out.result.best.as_ref().filter(|b| b.advisory.separated);
    let orders: Vec<usize> = best.map_or(Vec::new(), |b| {
        b.advisory
            .aircraft
            .iter()
            .map(|a| a.orders.len())
            .filter(|&k| k > 0)
            .collect()
    });
    let row = Row {
        kind,
        name,
        aircraft: c.aircraft.len(),
        density,
        conflicts,
        clusters,
        largest,
        first_s: when(|p| p.any_resolved),
        small_s: when(|p| p.small_resolved),
        all_s: when(|p| p.separated),
        extra_kg: best.map(|b| b.advisory.extra_fuel_kg),
        orders_per_aircraft: (!orders.is_empty())
            .then(|| orders.iter().sum::<usize>() as f64 / orders.len() as f64),
        peak_mib: account.peak_bytes() as f64 / f64::from(1 << 20),
    };
    Ok(row)
}

/// Four 24-aircraft circles at once, each with the threads one solve gets, on one 2 GiB
/// memory account (the service's `--memory-limit 2GiB`).
fn concurrent(args: &BenchArgs) -> anyhow::Result<()> {
    const AT_ONCE: usize = 4;
    const CIRCLE: usize = 24;
    let account = Arc::new(MemoryAccount::new(CONCURRENT_LIMIT_BYTES));
    let limits = Limits::default();
    let conflicts: Vec<Conflict> = (0..AT_ONCE as u64)
        .map(|k| {
            Conflict::new(
                &scenario::roundabout(CIRCLE, args.seed + k, Noise::PAPER),
                &limits,
            )
            .map_err(|e| anyhow::anyhow!("{e}"))
        })
        .collect::<anyhow::Result<_>>()?;
    let t0 = Instant::now();
    let firsts: Vec<Option<f64>> = std::thread::scope(|scope| {
        let handles: Vec<_> = conflicts
            .iter()
            .map(|c| {
                let account = Arc::clone(&account);
                scope.spawn(move || {
                    let cfg = AnytimeConfig {
                        workers: threads(args),
                        ..AnytimeConfig::default()
                    };
                    let budget = Budget::unlimited()
                        .with_timeout(Duration::from_secs_f64(args.sector_deadline_s))
                        .with_memory_account(account);
                    let trace = Recorder::new(point);
                    sector::solve_sector(c, &cfg, &budget, &trace);
                    trace
                        .into_points()
                        .iter()
                        .find(|p| p.1.separated)
                        .map(|p| p.0)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let shown: Vec<String> = firsts
        .iter()
        .map(|f| f.map_or("-".into(), |s| format!("{s:.2}")))
        .collect();
    println!(
        "\n{AT_ONCE} {CIRCLE}-aircraft circles at once ({:.0} s, one 2 GiB memory account): \
         first separated advisory at {} s; solver memory peak {:.0} MiB, {} refused charges.",
        t0.elapsed().as_secs_f64(),
        shown.join(", "),
        account.peak_bytes() as f64 / f64::from(1 << 20),
        account.refusals()
    );
    Ok(())
}

fn write_csv(path: &str, rows: &[Row]) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let mut out = String::from(
        "kind,name,aircraft,density_per_10k_nm2,conflicts,clusters,largest,first_s,small_s,\
         all_s,extra_kg,orders_per_aircraft,peak_mib\n",
    );
    let f = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    for r in rows {
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{:.1}",
            r.kind,
            r.name,
            r.aircraft,
            f(r.density),
            r.conflicts,
            r.clusters,
            r.largest,
            f(r.first_s),
            f(r.small_s),
            f(r.all_s),
            f(r.extra_kg),
            f(r.orders_per_aircraft),
            r.peak_mib
        )?;
    }
    if let Some(dir) = std::path::Path::new(path).parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)?;
        }
    }
    std::fs::write(path, out)?;
    println!("Rows written to {path}.");
    Ok(())
}
