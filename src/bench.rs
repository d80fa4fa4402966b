//! The paper's experiments and ours, measured side by side on this machine (`lumberjack
//! bench <experiment>`), one module each: `separation` (`separation`), `paper` (`table1`,
//! `table2`, `graph1`, `graph2`), `anytime` (`section43`, `anytime`), `sector`, `density`,
//! `vertical` and `choice` (the controller's alternatives and the probe, issue 24); `compare` holds the methods-side-by-side cells and tables they share.
//! This file holds the flags, the dispatch and the recording sink.
//!
//! Every method runs on the same seeded noisy instances in one process; times include
//! generation. A method that times out twice in a row on a row is not run again on that row
//! (its remaining runs count as time-outs and are marked). Results print as Markdown tables.

use std::time::{Duration, Instant};

use anyhow::Context;
use lumberjack_core::anytime::{AnytimeConfig, Improvement, LnsPolicy, Sink};
use lumberjack_core::model::{Conflict, ConflictSpec, FuelModel, Limits};
use lumberjack_core::scenario::Profile;
use lumberjack_core::search::{Budget, Solver};

mod anytime;
mod choice;
mod compare;
mod density;
mod paper;
mod sector;
mod separation;
mod vertical;

use anytime::{anytime_20, anytime_compare};
use paper::{graph1, graph2, table1, table2};
use sector::sector_bench;
use separation::separation;
use vertical::vertical_bench;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Which experiment: separation, table1, table2, graph1, graph2, section43, anytime, sector, density, vertical, choice, or all.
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
    /// `choice`: the instances' sizes, comma-separated.
    #[arg(long, default_value = "2,3,4,5,6")]
    pub aircraft_choice: String,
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
        ("choice", choice::choice_bench),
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

/// The process's peak resident set (`VmHWM` of `/proc/self/status`), KiB.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// One anytime run on `c`: `workers` threads, stopped after `deadline_s`, improvements to
/// `sink`.
fn anytime_run(
    c: &Conflict,
    policy: LnsPolicy,
    deadline_s: f64,
    workers: usize,
    sink: &dyn Sink,
) -> lumberjack_core::anytime::AnytimeResult {
    let cfg = AnytimeConfig {
        workers,
        ..AnytimeConfig::default()
    };
    let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(deadline_s));
    lumberjack_core::anytime::solve_anytime_with(c, &cfg, policy, &budget, sink)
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
