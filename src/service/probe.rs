//! `POST /v1/probe`, the what-if probe (issue 24), past its parse: the core's probe
//! ([`lumberjack_core::probe`]) on a blocking thread, then the same independent check as every
//! advisory ([`verify`]) on the picture flown and on the completion, before the answer
//! leaves. A picture the check does not confirm is not answered (500, logged): nothing leaves
//! the process unverified. This module knows no HTTP beyond [`ApiError`].

use std::time::{Duration, Instant};

use lumberjack_core::anytime::default_ladder;
use lumberjack_core::model::Conflict;
use lumberjack_core::probe::{probe, Completion, ProbeFailure, Trial};
use lumberjack_core::search::Budget;
use lumberjack_core::trajectory::Discretisation;

use super::error::ApiError;
use super::verify::{verify, VerifySpec};
use crate::wire::{
    probe_error, AbandonReason, AdvisoryContext, AdvisoryDto, CompletionDto, ConflictRequest,
    Found, ProbeDto, ProducerName, WireTime,
};

/// How long the probe may take from the request's arrival: the 100 ms, less room
/// for the check and the answer. The completion searches what it can in it.
pub const PROBE_BUDGET: Duration = Duration::from_millis(80);

/// The completion's discretisations: the first rungs of the solve's ladder, which finish
/// in milliseconds on a few aircraft.
const COMPLETION_RUNGS: usize = 4;

/// A parsed probe.
#[derive(Debug)]
pub struct ProbeJob {
    pub request: ConflictRequest,
    pub conflict: Conflict,
    pub trials: Vec<Trial>,
    pub complete: bool,
    pub arrived: Instant,
}

/// Runs the probe on a blocking thread and checks its answer.
pub async fn answer(job: ProbeJob) -> Result<ProbeDto, ApiError> {
    let run = move || run(&job);
    tokio::task::spawn_blocking(run)
        .await
        .unwrap_or_else(|e| Err(ApiError::Internal(format!("the probe failed: {e}"))))
}

fn run(job: &ProbeJob) -> Result<ProbeDto, ApiError> {
    let budget = Budget::unlimited().with_deadline(job.arrived + PROBE_BUDGET);
    let ladder: Vec<Discretisation> = default_ladder()
        .into_iter()
        .take(COMPLETION_RUNGS)
        .collect();
    let rungs = job.complete.then_some(ladder.as_slice());
    let answer = probe(&job.conflict, &job.trials, rungs, &budget).map_err(|e| match e {
        ProbeFailure::Refused(e) => ApiError::from(probe_error(&e)),
        other => ApiError::Internal(other.to_string()),
    })?;
    let ctx = AdvisoryContext::new(&job.request, &job.conflict, WireTime::now());
    let spec = VerifySpec::new(&job.request, &job.conflict);
    let flown_found = Found {
        solver: ProducerName::Probe,
        discretisation: Discretisation::new(1, 0, 1),
        proven_optimal: false,
        cost_g: answer.cost_g,
    };
    let flown = checked(
        &spec,
        AdvisoryDto::from_advisory(&answer.flown, flown_found, &ctx),
    )?;
    let completion = answer
        .completion
        .map(|c| -> Result<CompletionDto, ApiError> {
            match c {
                Completion::Found {
                    discretisation,
                    cost_g,
                    advisory,
                    proven,
                } => {
                    let found = Found {
                        solver: ProducerName::Exact,
                        discretisation,
                        proven_optimal: proven,
                        cost_g,
                    };
                    let dto = checked(&spec, AdvisoryDto::from_advisory(&advisory, found, &ctx))?;
                    Ok(CompletionDto {
                        found: true,
                        stopped: None,
                        extra_fuel_kg: Some(dto.total_fuel_kg - flown.total_fuel_kg),
                        advisory: Some(dto),
                    })
                }
                Completion::NotFound { stopped } => Ok(CompletionDto {
                    found: false,
                    stopped: stopped.map(AbandonReason::from),
                    advisory: None,
                    extra_fuel_kg: None,
                }),
            }
        });
    Ok(ProbeDto {
        separated: flown.separated,
        losses: flown.losses.clone(),
        total_fuel_kg: flown.total_fuel_kg,
        extra_fuel_kg: flown.extra_fuel_kg,
        min_separation_nm: flown.min_separation_nm,
        completion: completion.transpose()?,
        flown,
    })
}

/// `dto` once the independent check accepts it.
fn checked(spec: &VerifySpec, dto: AdvisoryDto) -> Result<AdvisoryDto, ApiError> {
    match verify(spec, &dto) {
        Ok(_) => Ok(dto),
        Err(e) => {
            tracing::error!(error = %e, solver = %dto.solver, "probe answer failed the independent re-check");
            Err(ApiError::Internal(format!(
                "the probe's answer failed the independent re-check: {e}"
            )))
        }
    }
}
