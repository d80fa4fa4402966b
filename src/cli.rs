//! The command line: `serve`, `solve`, `export-wcsp`, `bench`. Thin: parses flags, reads the
//! conflict file, calls the core or the service, prints JSON.
//!
//! Exit codes, for scripts: 0 an advisory was found (or the export was written); 2 the input
//! or the flags are invalid; 3 no solution exists within the search space; 4 the time limit
//! ran out before any solution; 1 anything else.

// The command line reports its failures on standard error.
#![allow(clippy::print_stderr)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};
use lumberjack_core::advisory;
use lumberjack_core::anytime::{self, AnytimeConfig, Improvement, Producer, Sink};
use lumberjack_core::model::{Conflict, Limits};
use lumberjack_core::search::{
    self, exact, greedy, sbf_classic, wcsp, Budget, SearchStats, Solution, SolverKind, StopReason,
};
use lumberjack_core::separation::Separation;
use lumberjack_core::trajectory::{generate, Discretisation, TrajectorySet};
use serde::Serialize;

use crate::wire::{self, AdvisoryDto, DiscretisationDto};
use crate::{bench, service, toulbar2};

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
    solver: SolverKind,
    /// Time limit in seconds (a fixed discretisation; the anytime ladder uses the file's
    /// `deadline_s`, default 20).
    #[arg(long, default_value_t = 60.0)]
    timeout_s: f64,
    /// Worker threads: of the anytime driver, or of the exact search on one discretisation
    /// (default: the machine's cores).
    #[arg(long)]
    workers: Option<usize>,
    /// Most aircraft accepted.
    #[arg(long, default_value_t = Limits::default().max_aircraft)]
    max_aircraft: usize,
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
        Command::Solve(args) => run(solve(args)),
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

/// The trajectory sets of a conflict at one discretisation, and how long they took.
pub fn generate_all(
    conflict: &Conflict,
    disc: &Discretisation,
    budget: &Budget,
) -> (Vec<TrajectorySet>, Duration) {
    let t0 = Instant::now();
    let stop = || budget.check().is_err();
    let sets = conflict
        .aircraft
        .iter()
        .map(|a| generate(a, &conflict.zones, disc, &stop).set)
        .collect();
    (sets, t0.elapsed())
}

/// One solver on one fixed discretisation.
#[derive(Debug, Clone)]
pub struct FixedRun {
    pub solution: Option<Solution>,
    /// Optimal (complete search), feasible (not proven), no solution, or stopped.
    pub status: &'static str,
    pub generation: Duration,
    pub solve: Duration,
    pub stats: SearchStats,
    pub trajectories: Vec<usize>,
    /// Fuel of every aircraft flying direct, kg: costs above it are the paper's "extra fuel".
    pub direct_fuel_kg: f64,
}

/// Runs `solver` on `conflict` at `disc` within `timeout` (generation included).
pub fn run_fixed(
    conflict: &Conflict,
    disc: &Discretisation,
    solver: SolverKind,
    timeout: Duration,
    threads: usize,
) -> FixedRun {
    let budget = Budget::unlimited().with_timeout(timeout);
    let (sets, generation) = generate_all(conflict, disc, &budget);
    let trajectories = sets.iter().map(TrajectorySet::len).collect();
    let direct_fuel_kg = sets.iter().map(|s| s.direct_fuel_kg).sum();
    let check_nm = conflict.separation.horizontal_nm + anytime::SOLVER_MARGIN_NM;
    let sep = Separation::new(conflict, sets.iter().collect(), check_nm);
    let t0 = Instant::now();
    let mut stats = SearchStats::default();
    let stopped = |r: StopReason| {
        if r == StopReason::Memory {
            "memory"
        } else {
            "timeout"
        }
    };
    let (solution, status) = if budget.check().is_err() {
        (None, "timeout")
    } else {
        match solver {
            SolverKind::Greedy => {
                let order: Vec<usize> = (0..sets.len()).collect();
                match greedy(&sep, &order, &mut budget.meter()) {
                    Ok(Some(s)) => (Some(s), "feasible"),
                    Ok(None) => (None, "no_solution_found"),
                    Err(r) => (None, stopped(r)),
                }
            }
            SolverKind::SbfClassic | SolverKind::Exact => {
                let out = if solver == SolverKind::Exact {
                    exact::exact_parallel(&sep, None, &budget, threads, &|_| {})
                } else {
                    sbf_classic(&sep, None, &mut budget.meter())
                };
                stats = out.stats;
                match (out.stopped, out.best) {
                    (None, Some(s)) => (Some(s), "optimal"),
                    (None, None) => (None, "no_solution"),
                    (Some(r), best) => (best, stopped(r)),
                }
            }
            SolverKind::Toulbar2 => run_toulbar2(&sep, &budget, timeout.saturating_sub(generation)),
        }
    };
    FixedRun {
        solution,
        status,
        generation,
        solve: t0.elapsed(),
        stats,
        trajectories,
        direct_fuel_kg,
    }
}

/// ToulBar2 as the paper runs it: the greedy cost + 1 as `-ub`, the full `.wcsp` export
/// (counted in the solve time here; `bench` reports it apart).
fn run_toulbar2(
    sep: &Separation<'_>,
    budget: &Budget,
    timeout: Duration,
) -> (Option<Solution>, &'static str) {
    let order: Vec<usize> = (0..sep.aircraft()).collect();
    let ub = match greedy(sep, &order, &mut budget.meter()) {
        Ok(g) => g.map(|s| s.cost_g + 1),
        Err(_) => return (None, "timeout"),
    };
    let text = match wcsp::export("lumberjack", sep, ub, &mut budget.meter()) {
        Ok((text, _, _)) => text,
        Err(StopReason::Memory) => return (None, "memory"),
        Err(_) => return (None, "timeout"),
    };
    let left = budget
        .deadline()
        .map_or(timeout, |d| d.saturating_duration_since(Instant::now()));
    match toulbar2::solve(&text, ub, left) {
        Ok(wcsp::Toulbar2Answer::Optimum { cost, values }) => {
            (Some(solution_of(sep, cost, values)), "optimal")
        }
        Ok(wcsp::Toulbar2Answer::Feasible { cost, values }) => {
            (Some(solution_of(sep, cost, values)), "timeout")
        }
        Ok(wcsp::Toulbar2Answer::NoSolution) => (None, "no_solution"),
        Ok(wcsp::Toulbar2Answer::TimeLimit) | Err(toulbar2::Toulbar2Error::Timeout(_)) => {
            (None, "timeout")
        }
        Ok(wcsp::Toulbar2Answer::Unknown(_)) => (None, "error"),
        Err(toulbar2::Toulbar2Error::NotInstalled) => (None, "not_installed"),
        Err(_) => (None, "error"),
    }
}

/// ToulBar2's values mapped back to trajectories (its cost alone when it printed none).
fn solution_of(sep: &Separation<'_>, cost: i64, values: Option<Vec<usize>>) -> Solution {
    values
        .filter(|v| v.len() == sep.aircraft())
        .map(|v| Solution::from_choice(sep, v))
        .unwrap_or(Solution {
            choice: Vec::new(),
            cost_g: cost,
        })
}

#[derive(Debug, Serialize)]
struct SolveReport {
    mode: &'static str,
    solver: &'static str,
    discretisation: Option<DiscretisationDto>,
    status: &'static str,
    cost_g: Option<i64>,
    trajectories: Vec<usize>,
    generation_ms: f64,
    solve_ms: f64,
    nodes: u64,
    compat_checks: u64,
    advisory: Option<AdvisoryDto>,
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
    };
    let (req, conflict) = read_conflict(&args.file, &limits)?;
    let disc = args.disc.get().map_err(CliError::Usage)?;
    let report = match disc {
        None => {
            let deadline = req
                .deadline_s(f64::MAX)
                .map_err(|e| CliError::Usage(e.to_string()))?;
            let cfg = AnytimeConfig {
                workers: args.workers.unwrap_or(AnytimeConfig::default().workers),
                ..AnytimeConfig::default()
            };
            let budget = Budget::unlimited().with_timeout(Duration::from_secs_f64(deadline));
            let sink = Latest(Mutex::new(None));
            let t0 = Instant::now();
            let result = anytime::solve_anytime(&conflict, &cfg, &budget, &sink);
            let best = result.best;
            SolveReport {
                mode: "anytime",
                solver: best.as_ref().map_or("exact", |b| b.producer.as_str()),
                discretisation: best.as_ref().map(|b| b.discretisation.into()),
                status: wire::done_reason(result.stop),
                cost_g: best.as_ref().map(|b| b.cost_g),
                trajectories: Vec::new(),
                generation_ms: 0.0,
                solve_ms: t0.elapsed().as_secs_f64() * 1000.0,
                nodes: 0,
                compat_checks: 0,
                advisory: best.as_ref().map(AdvisoryDto::from_improvement),
            }
        }
        Some(d) => {
            let timeout = Duration::from_secs_f64(args.timeout_s);
            let threads = args
                .workers
                .unwrap_or(AnytimeConfig::default().workers)
                .max(1);
            let run = run_fixed(&conflict, &d, args.solver, timeout, threads);
            let advisory = run
                .solution
                .as_ref()
                .filter(|s| !s.choice.is_empty())
                .map(|s| {
                    let budget = Budget::unlimited();
                    let (sets, _) = generate_all(&conflict, &d, &budget);
                    let refs: Vec<&TrajectorySet> = sets.iter().collect();
                    AdvisoryDto::from_improvement(&Improvement {
                        seq: 1,
                        elapsed: run.generation + run.solve,
                        producer: match args.solver {
                            SolverKind::Greedy => Producer::Greedy,
                            _ => Producer::Exact,
                        },
                        discretisation: d,
                        proven_optimal: run.status == "optimal",
                        cost_g: s.cost_g,
                        advisory: advisory::build(&conflict, &refs, &s.choice),
                    })
                });
            SolveReport {
                mode: "fixed",
                solver: args.solver.as_str(),
                discretisation: Some(d.into()),
                status: run.status,
                cost_g: run.solution.as_ref().map(|s| s.cost_g),
                trajectories: run.trajectories,
                generation_ms: run.generation.as_secs_f64() * 1000.0,
                solve_ms: run.solve.as_secs_f64() * 1000.0,
                nodes: run.stats.nodes,
                compat_checks: run.stats.compat_checks,
                advisory,
            }
        }
    };
    let json = serde_json::to_string_pretty(&report).map_err(|e| CliError::Other(e.to_string()))?;
    println!("{json}");
    match (report.cost_g, report.status) {
        (Some(_), _) => Ok(()),
        (None, "no_solution") | (None, "no_solution_found") => Err(CliError::NoSolution),
        (None, "not_installed") => Err(CliError::Other("toulbar2 is not installed".into())),
        (None, "error") => Err(CliError::Other(
            "toulbar2 gave an answer we cannot read".into(),
        )),
        (None, _) => Err(CliError::Timeout),
    }
}

fn export_wcsp(args: ExportArgs) -> Result<(), CliError> {
    let (_, conflict) = read_conflict(&args.file, &Limits::default())?;
    let disc = args.disc.get().map_err(CliError::Usage)?.ok_or_else(|| {
        CliError::Usage("export-wcsp needs --segments, --max-orders and --granularity".into())
    })?;
    let budget = Budget::unlimited();
    let (sets, _) = generate_all(&conflict, &disc, &budget);
    let check_nm = conflict.separation.horizontal_nm + anytime::SOLVER_MARGIN_NM;
    let sep = Separation::new(&conflict, sets.iter().collect(), check_nm);
    let ub = if args.greedy_ub {
        let order: Vec<usize> = (0..sets.len()).collect();
        greedy(&sep, &order, &mut budget.meter())
            .map_err(|r| CliError::Other(r.as_str().into()))?
            .map(|s| s.cost_g + 1)
    } else {
        None
    };
    let (text, _, _) = search::wcsp::export("lumberjack", &sep, ub, &mut budget.meter())
        .map_err(|r| CliError::Other(format!("export stopped: {}", r.as_str())))?;
    print!("{text}");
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
    let spec = match args.kind.as_str() {
        "roundabout" => scenario::roundabout(args.aircraft, args.seed, noise),
        "crossing" => scenario::crossing_flows(args.aircraft, args.seed, noise),
        "overtake" => scenario::overtake(args.seed, noise),
        other => {
            return Err(CliError::Usage(format!(
                "unknown scenario '{other}': expected roundabout, crossing or overtake"
            )))
        }
    };
    let doc = wire::ConflictRequest::from_spec(&spec);
    let json = serde_json::to_string_pretty(&doc).map_err(|e| CliError::Other(e.to_string()))?;
    println!("{json}");
    Ok(())
}
