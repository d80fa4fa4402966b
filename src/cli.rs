//! The command line: `serve`, `solve`, `export-wcsp`, `bench`. Thin: parses flags, reads the
//! conflict file, calls the core or the service, prints JSON.
//!
//! Exit codes, for scripts: 0 an advisory was found (or the export was written); 2 the input
//! or the flags are invalid; 3 no solution exists within the search space; 4 the time limit
//! ran out before any solution; 1 anything else.

// The command line reports its failures on standard error.
#![allow(clippy::print_stderr)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};
use lumberjack_core::anytime::{AnytimeConfig, DriverStop, Improvement, Producer, Sink};
use lumberjack_core::instance::{FixedStatus, Instance, RunnerError};
use lumberjack_core::model::{Conflict, Limits};
use lumberjack_core::search::greedy::greedy;
use lumberjack_core::search::{wcsp, Budget, Solver, StopReason};
use lumberjack_core::sector::{self, ClusterOutcome};
use lumberjack_core::trajectory::Discretisation;
use serde::Serialize;

use crate::toulbar2::Toulbar2;
use crate::wire::{self, AdvisoryDto, DiscretisationDto};
use crate::{bench, service};

#[derive(Debug, Parser)]
#[command(
    name = "lumberjack",
    version,
    about = "Anytime air-traffic conflict resolution"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the HTTP service.
    Serve(service::ServeArgs),
    /// Solve one conflict file offline and print the advisory as JSON.
    Solve(SolveArgs),
    /// Print the ToulBar2 `.wcsp` text of a conflict at one discretisation.
    ExportWcsp(ExportArgs),
    /// Run the paper's experiments and micro-benchmarks.
    Bench(bench::BenchArgs),
    /// Print a benchmark conflict (seeded, with the paper's noise) as a request document.
    Scenario(ScenarioArgs),
}

#[derive(Debug, Args)]
struct ScenarioArgs {
    /// roundabout, crossing or overtake.
    kind: String,
    /// Number of aircraft (roundabout and crossing).
    #[arg(long, default_value_t = 4)]
    aircraft: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Leave the paper's noise out.
    #[arg(long)]
    no_noise: bool,
    /// `realistic` or `paper` (the paper's geometry and trajectory counts; see `bench`).
    #[arg(long, default_value = "realistic")]
    profile: lumberjack_core::scenario::Profile,
}

/// One fixed discretisation: all three flags, or none (then the anytime ladder runs).
#[derive(Debug, Clone, Copy, Args)]
pub struct FixedDisc {
    /// Number of time segments `p`.
    #[arg(long)]
    pub segments: Option<u8>,
    /// Most manoeuvre orders `m`.
    #[arg(long)]
    pub max_orders: Option<u8>,
    /// Granularity `g` (1..=4: 20/10/5/2 degrees and percent).
    #[arg(long)]
    pub granularity: Option<u8>,
}

impl FixedDisc {
    pub fn get(&self) -> Result<Option<Discretisation>, String> {
        match (self.segments, self.max_orders, self.granularity) {
            (None, None, None) => Ok(None),
            (Some(p), Some(m), Some(g)) => {
                let d = Discretisation::new(p, m, g);
                d.validate().map_err(|e| e.to_string())?;
                Ok(Some(d))
            }
            _ => Err("--segments, --max-orders and --granularity go together".into()),
        }
    }
}

#[derive(Debug, Args)]
struct SolveArgs {
    /// Conflict file (the service's JSON); `-` for standard input.
    file: PathBuf,
    #[command(flatten)]
    disc: FixedDisc,
    /// Solver for a fixed discretisation: exact, sbf-classic, greedy or toulbar2.
    #[arg(long, default_value = "exact")]
    solver: Solver,
    /// Time limit in seconds (a fixed discretisation; the anytime ladder uses the file's
    /// `deadline_s`, default 20).
    #[arg(long, default_value_t = 60.0)]
    timeout_s: f64,
    /// Worker threads: of the anytime driver, or of the exact search on one discretisation
    /// (default: the machine's cores).
    #[arg(long)]
    workers: Option<usize>,
    /// Most aircraft accepted.
    #[arg(long, default_value_t = sector::SECTOR_MAX_AIRCRAFT)]
    max_aircraft: usize,
    /// `realistic` (fuel from the per-type tables) or `paper` (the paper's fuel model).
    #[arg(long, default_value = "realistic")]
    profile: lumberjack_core::scenario::Profile,
}

#[derive(Debug, Args)]
struct ExportArgs {
    /// Conflict file (the service's JSON); `-` for standard input.
    file: PathBuf,
    #[command(flatten)]
    disc: FixedDisc,
    /// Give ToulBar2 the greedy cost + 1 as its top (`-ub`), as the paper does.
    #[arg(long)]
    greedy_ub: bool,
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Serve(args) => match service::serve(args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("lumberjack serve: {e:#}");
                ExitCode::from(1)
            }
        },
        Command::Solve(args) => run(catch_panic(|| solve(args))),
        Command::ExportWcsp(args) => run(export_wcsp(args)),
        Command::Bench(args) => {
            run(bench::run(args).map_err(|e| CliError::Other(format!("{e:#}"))))
        }
        Command::Scenario(args) => run(scenario(args)),
    }
}

/// A command's failure, mapped to an exit code.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{0}")]
    Usage(String),
    #[error("no solution within the search space")]
    NoSolution,
    #[error("time limit reached before any solution")]
    Timeout,
    #[error("{0}")]
    Other(String),
}

/// A panic in a solve is an internal error (exit 1), never a time-out: the message says so.
fn catch_panic(f: impl FnOnce() -> Result<(), CliError>) -> Result<(), CliError> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(CliError::Other(format!(
            "internal error in the solver: {message}"
        )))
    })
}

fn run(r: Result<(), CliError>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lumberjack: {e}");
            ExitCode::from(match e {
                CliError::Usage(_) => 2,
                CliError::NoSolution => 3,
                CliError::Timeout => 4,
                CliError::Other(_) => 1,
            })
        }
    }
}

/// Writes a command's output to stdout. A reader that went away (`solve ... | head`) is not
/// an error of ours; any other write failure is.
fn emit(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::Other(format!("stdout: {e}")))
        }
        _ => Ok(()),
    }
}

fn read_conflict(
    file: &PathBuf,
    limits: &Limits,
) -> Result<(wire::ConflictRequest, Conflict), CliError> {
    let body = if file.as_os_str() == "-" {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut v)
            .map_err(|e| CliError::Other(format!("stdin: {e}")))?;
        v
    } else {
        std::fs::read(file).map_err(|e| CliError::Usage(format!("{}: {e}", file.display())))?
    };
    let req = wire::parse_conflict(&body).map_err(|e| CliError::Usage(e.to_string()))?;
    let conflict = req
        .to_conflict(limits)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    Ok((req, conflict))
}

/// How `solve` ended, as printed in its `status` and mapped to its exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
enum SolveStatus {
    /// A fixed discretisation searched to the end: the advisory is its optimum.
    Optimal,
    /// A solution without proof of optimality (the greedy).
    Feasible,
    /// The anytime ladder ran to its top rung.
    Exhausted,
    /// Proven: no solution within the search space.
    NoSolution,
    /// The greedy found none (which proves nothing).
    NotFound,
    Deadline,
    Cancelled,
    Steps,
    Memory,
    /// ToulBar2 could not be run.
    NotInstalled,
    /// ToulBar2 gave an answer that cannot be read.
    Error,
}

impl From<&FixedStatus> for SolveStatus {
    fn from(s: &FixedStatus) -> Self {
        match s {
            FixedStatus::Optimal => SolveStatus::Optimal,
            FixedStatus::Feasible => SolveStatus::Feasible,
            FixedStatus::NoSolution => SolveStatus::NoSolution,
            FixedStatus::NotFound => SolveStatus::NotFound,
            FixedStatus::Stopped(r) => SolveStatus::from(*r),
            FixedStatus::Failed(RunnerError::NotInstalled) => SolveStatus::NotInstalled,
            FixedStatus::Failed(_) => SolveStatus::Error,
        }
    }
}

impl From<StopReason> for SolveStatus {
    fn from(r: StopReason) -> Self {
        match r {
            StopReason::Deadline => SolveStatus::Deadline,
            StopReason::Cancelled => SolveStatus::Cancelled,
            StopReason::Steps => SolveStatus::Steps,
            StopReason::Memory => SolveStatus::Memory,
        }
    }
}

impl From<DriverStop> for SolveStatus {
    fn from(s: DriverStop) -> Self {
        match s {
            DriverStop::Deadline => SolveStatus::Deadline,
            DriverStop::Exhausted => SolveStatus::Exhausted,
            DriverStop::Cancelled => SolveStatus::Cancelled,
            DriverStop::NoSolution => SolveStatus::NoSolution,
            DriverStop::Steps => SolveStatus::Steps,
        }
    }
}

impl SolveStatus {
    /// The exit code's error when no advisory was found (module doc: 3, 4 or 1).
    fn failure(self, detail: Option<String>) -> CliError {
        match self {
            SolveStatus::NoSolution | SolveStatus::NotFound => CliError::NoSolution,
            SolveStatus::Deadline | SolveStatus::Cancelled | SolveStatus::Steps => {
                CliError::Timeout
            }
            SolveStatus::NotInstalled => CliError::Other("toulbar2 is not installed".into()),
            SolveStatus::Memory => {
                CliError::Other("the memory budget ran out before any solution".into())
            }
            SolveStatus::Optimal
            | SolveStatus::Feasible
            | SolveStatus::Exhausted
            | SolveStatus::Error => CliError::Other(detail.unwrap_or_else(|| "no advisory".into())),
        }
    }
}

#[derive(Debug, Serialize)]
struct SolveReport {
    mode: &'static str,
    solver: &'static str,
    discretisation: Option<DiscretisationDto>,
    status: SolveStatus,
    cost_g: Option<i64>,
    trajectories: Vec<usize>,
    generation_ms: f64,
    solve_ms: f64,
    nodes: u64,
    compat_checks: u64,
    advisory: Option<AdvisoryDto>,
    /// Why an external solver failed, when it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    /// A sector solved cluster by cluster: how each cluster ended, in order of urgency.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    clusters: Vec<ClusterReport>,
}

/// How one cluster of a sector ended.
#[derive(Debug, Serialize)]
struct ClusterReport {
    #[serde(flatten)]
    cluster: wire::ClusterDto,
    callsigns: Vec<String>,
    /// Aircraft its instance held on their nominal trajectories but not in conflict.
    neighbours: usize,
    status: SolveStatus,
    /// Fuel of its members on its best plan, grams.
    cost_g: Option<i64>,
}

impl ClusterReport {
    fn of(o: &ClusterOutcome, conflict: &Conflict) -> Self {
        let callsign = |i: usize| {
            conflict
                .aircraft
                .get(i)
                .map(|a| a.callsign.clone())
                .unwrap_or_default()
        };
        ClusterReport {
            cluster: (&o.view).into(),
            callsigns: o.cluster.members.iter().map(|&i| callsign(i)).collect(),
            neighbours: o.cluster.neighbours.len(),
            status: o.stop.into(),
            cost_g: o.members_cost_g,
        }
    }

    /// One line for a person: `cluster 3: 5 aircraft (4 moving, 7 locked), pending, first
    /// loss at 312 s, deadline: AFR1 BAW2 ...`.
    fn line(&self) -> String {
        let c = &self.cluster;
        format!(
            "cluster {}: {} aircraft ({} moving, {} locked), {}, first loss at {:.0} s, {}: {}",
            c.id,
            c.aircraft,
            c.moving,
            c.locked,
            c.state.as_str(),
            c.first_loss_s,
            serde_json::to_value(self.status)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
            self.callsigns.join(" "),
        )
    }
}

struct Latest(Mutex<Option<Improvement>>);

impl Sink for Latest {
    fn improvement(&self, i: &Improvement) {
        if let Ok(mut l) = self.0.lock() {
            *l = Some(i.clone());
        }
    }
}

fn solve(args: SolveArgs) -> Result<(), CliError> {
    if !(args.timeout_s.is_finite() && args.timeout_s > 0.0) {
        return Err(CliError::Usage(
            "--timeout-s must be a positive number".into(),
        ));
    }
    let limits = Limits {
        max_aircraft: args.max_aircraft,
        fuel_model: args.profile.fuel_model(),
    };
    let (req, conflict) = read_conflict(&args.file, &limits)?;
    // Offline, the picture is taken as current: its state time (or now) is T+0.
    let started = Started {
        at: Instant::now(),
        context: wire::AdvisoryContext::new(&req, &conflict, wire::WireTime::now()),
    };
    let disc = args.disc.get().map_err(CliError::Usage)?;
    let workers = args
        .workers
        .unwrap_or(AnytimeConfig::default().workers)
        .max(1);
    let report = match disc {
        None => {
            let deadline_s = req
                .deadline_s(f64::MAX)
                .map_err(|e| CliError::Usage(e.to_string()))?;
            let cfg = AnytimeConfig {
                workers,
                rung_solver: req.rung_solver(),
                ..AnytimeConfig::default()
            };
            solve_anytime(
                &conflict,
                Duration::from_secs_f64(deadline_s),
                &cfg,
                &started,
            )
        }
        Some(d) => solve_fixed(
            &started,
            &conflict,
            d,
            args.solver,
            Duration::from_secs_f64(args.timeout_s),
            workers,
        ),
    };
    let json = serde_json::to_string_pretty(&report).map_err(|e| CliError::Other(e.to_string()))?;
    emit(&format!("{json}\n"))?;
    // A best effort is printed, but it is no resolution: the exit code says so.
    let separated = report.advisory.as_ref().is_none_or(|a| a.separated);
    match report.cost_g {
        Some(_) if separated => Ok(()),
        _ => {
            // Say why: which clusters held the plan up.
            for c in &report.clusters {
                eprintln!("lumberjack: {}", c.line());
            }
            Err(report.status.failure(report.error))
        }
    }
}

/// When an offline solve started, and the wire context of its advisory.
struct Started {
    at: Instant,
    context: wire::AdvisoryContext,
}

/// The anytime ladder on each cluster, as the service runs it, until `deadline`.
fn solve_anytime(
    conflict: &Conflict,
    deadline: Duration,
    cfg: &AnytimeConfig,
    started: &Started,
) -> SolveReport {
    let budget = Budget::unlimited().with_timeout(deadline);
    let sink = Latest(Mutex::new(None));
    let detailed = sector::solve_sector_detailed(conflict, cfg, &budget, &sink);
    let result = detailed.result;
    let elapsed = started.at.elapsed();
    let best = result.best;
    // A partial sector advisory at the end is no plan for the sector: it ended on its stop.
    let partial = best.as_ref().is_some_and(|b| {
        b.clusters
            .iter()
            .any(|c| c.state == lumberjack_core::anytime::ClusterState::Pending)
    });
    SolveReport {
        mode: "anytime",
        solver: best.as_ref().map_or("exact", |b| b.producer.name()),
        discretisation: best.as_ref().map(|b| b.discretisation.into()),
        status: match &best {
            Some(b) if !b.advisory.separated && !partial => SolveStatus::NoSolution,
            _ => result.stop.into(),
        },
        cost_g: best.as_ref().map(|b| b.cost_g),
        trajectories: Vec::new(),
        generation_ms: 0.0,
        solve_ms: elapsed.as_secs_f64() * 1000.0,
        nodes: 0,
        compat_checks: 0,
        advisory: best.as_ref().map(|b| stamped(b, started)),
        error: None,
        clusters: detailed
            .clusters
            .iter()
            .map(|o| ClusterReport::of(o, conflict))
            .collect(),
    }
}

/// The one advisory of an offline solve: seq 1, stamped now.
fn stamped(imp: &Improvement, started: &Started) -> AdvisoryDto {
    AdvisoryDto {
        seq: 1,
        elapsed_ms: u64::try_from(started.at.elapsed().as_millis()).unwrap_or(u64::MAX),
        emitted_at: wire::WireTime::now(),
        ..AdvisoryDto::from_improvement(imp, &started.context)
    }
}

/// One solver on one discretisation, within `timeout` (generation included).
fn solve_fixed(
    started: &Started,
    conflict: &Conflict,
    disc: Discretisation,
    solver: Solver,
    timeout: Duration,
    workers: usize,
) -> SolveReport {
    let t0 = Instant::now();
    let budget = Budget::unlimited().with_timeout(timeout);
    let report = |status: SolveStatus| SolveReport {
        mode: "fixed",
        solver: solver.name(),
        discretisation: Some(disc.into()),
        status,
        cost_g: None,
        trajectories: Vec::new(),
        generation_ms: t0.elapsed().as_secs_f64() * 1000.0,
        solve_ms: 0.0,
        nodes: 0,
        compat_checks: 0,
        advisory: None,
        error: None,
        clusters: Vec::new(),
    };
    let instance = match Instance::generate(conflict, disc, &budget) {
        Ok(instance) => instance,
        Err(r) => return report(r.into()),
    };
    let generated = t0.elapsed();
    let out = instance.solve(solver, &budget, workers, &Toulbar2);
    let elapsed = t0.elapsed();
    let advisory = out.solution.as_ref().map(|s| {
        let imp = Improvement {
            producer: Producer::Solver(solver),
            discretisation: disc,
            proven_optimal: out.status == FixedStatus::Optimal,
            cost_g: s.cost_g,
            advisory: instance.advisory(&s.choice),
            clusters: Vec::new(),
        };
        stamped(&imp, started)
    });
    SolveReport {
        trajectories: instance.trajectory_counts(),
        generation_ms: generated.as_secs_f64() * 1000.0,
        solve_ms: (elapsed - generated).as_secs_f64() * 1000.0,
        nodes: out.stats.nodes,
        compat_checks: out.stats.compat_checks,
        cost_g: out.solution.as_ref().map(|s| s.cost_g),
        advisory,
        error: match &out.status {
            FixedStatus::Failed(e) => Some(format!("{solver}: {e}", solver = solver.name())),
            _ => None,
        },
        ..report((&out.status).into())
    }
}

fn export_wcsp(args: ExportArgs) -> Result<(), CliError> {
    let (_, conflict) = read_conflict(&args.file, &Limits::default())?;
    let disc = args.disc.get().map_err(CliError::Usage)?.ok_or_else(|| {
        CliError::Usage("export-wcsp needs --segments, --max-orders and --granularity".into())
    })?;
    let budget = Budget::unlimited();
    let stopped = |r: StopReason| CliError::Other(format!("export stopped: {r:?}"));
    let instance = Instance::generate(&conflict, disc, &budget).map_err(stopped)?;
    let sep = instance.separation();
    let ub = if args.greedy_ub {
        let order: Vec<usize> = (0..sep.aircraft()).collect();
        greedy(&sep, &order, &mut budget.meter())
            .map_err(stopped)?
            .map(|s| s.cost_g + 1)
    } else {
        None
    };
    let (text, _, _) =
        wcsp::export("lumberjack", &sep, ub, &mut budget.meter()).map_err(stopped)?;
    emit(&text)?;
    Ok(())
}

fn scenario(args: ScenarioArgs) -> Result<(), CliError> {
    use lumberjack_core::scenario::{self, Noise};
    let noise = if args.no_noise {
        Noise::NONE
    } else {
        Noise::PAPER
    };
    if args.aircraft == 0 || args.aircraft > 64 {
        return Err(CliError::Usage("--aircraft must be in 1..=64".into()));
    }
    let spec = args
        .kind
        .parse::<scenario::Benchmark>()
        .map_err(CliError::Usage)?
        .spec_in(args.profile, args.aircraft, args.seed, noise);
    let doc = wire::ConflictRequest::from_spec(&spec);
    let json = serde_json::to_string_pretty(&doc).map_err(|e| CliError::Other(e.to_string()))?;
    emit(&format!("{json}\n"))
}
