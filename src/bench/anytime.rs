//! `bench section43` (the 20-aircraft Roundabout of Section 4.3: the greedy against the exact
//! search on single rungs) and `bench anytime` (extra fuel at 2, 5, 10 and 20 s on the 15-,
//! 20- and 30-aircraft Roundabouts: the anytime method without and with the
//! large-neighbourhood search, the best the same build finds in a long run, and ToulBar2 on
//! the largest rung it can load).

use super::compare::table_head;
use super::{anytime_run, conflict, list, threads, BenchArgs, Recorder};
use std::time::{Duration, Instant};

use anyhow::Context;
use lumberjack_core::anytime::{
    self, AnytimeConfig, Improvement, LnsPolicy, Phase, Progress, Sink,
};
use lumberjack_core::instance::Instance;
use lumberjack_core::model::Conflict;
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::greedy::greedy_best;
use lumberjack_core::search::{Budget, Solver};
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::Discretisation;

use crate::toulbar2::Toulbar2;

/// An improvement's cost and what found it ("exact p=4 m=2 g=2").
fn cost_and_producer(i: &Improvement) -> (i64, String) {
    (
        i.cost_g,
        format!("{} {}", i.producer.name(), i.discretisation),
    )
}

pub(super) fn anytime_20(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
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

/// The checkpoints of the `anytime` table, seconds.
const CHECKPOINTS_S: [f64; 4] = [2.0, 5.0, 10.0, 20.0];

/// ToulBar2 gets the largest rung whose export checks at most this many pairs of
/// trajectories: the export enumerates every pair (about a minute here at this size), and
/// ToulBar2 must hold the tuples in memory.
const TOULBAR2_MAX_PAIRS: u64 = 30_000_000;

pub(super) fn anytime_compare(args: &BenchArgs, _: &[Solver]) -> anyhow::Result<()> {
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
