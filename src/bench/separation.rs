//! `bench separation`: nanoseconds per compatibility check (random pairs and batched rows) and
//! trajectories generated per second.

use super::compare::table_head;
use super::{conflict, BenchArgs};
use std::time::{Duration, Instant};

use lumberjack_core::instance::Instance;
use lumberjack_core::model::{Conflict, ConflictSpec};
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation};
use rand::{Rng, SeedableRng};

pub(super) fn separation(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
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

pub(super) struct Rows {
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
