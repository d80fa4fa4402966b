//! `bench sector`: a synthetic sector (200 aircraft on crossing airways over five levels)
//! split into clusters and solved as the service does: conflicts, clusters, time until every
//! cluster is resolved, extra fuel, orders per aircraft.

use super::compare::table_head;
use super::{anytime_run, list, peak_rss, threads, BenchArgs, Recorder};
use std::time::Duration;

use lumberjack_core::anytime::{AnytimeConfig, Improvement, LnsPolicy};
use lumberjack_core::model::Conflict;
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::sector;

/// Whether a whole-sector advisory is separated.
pub(super) fn separated(i: &Improvement) -> bool {
    i.advisory.separated
}

pub(super) fn sector_bench(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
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
