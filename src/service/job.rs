//! What a solve thread runs: the inputs of one admitted solve ([`SolveInput`]) and the
//! [`Runner`] that turns them into a result. Production runs [`run_anytime`], the core's
//! anytime driver (through its sector split: one cluster is solved as before); the runner is a seam of the service's `Config` (`runner`) so that tests
//! can inject faults (a panicking solve, a thread slow to return) through the real server,
//! with no test hook in the production path. This module knows nothing of HTTP, threads or
//! the event log.

use std::sync::Arc;

use lumberjack_core::anytime::{AnytimeConfig, AnytimeResult, Sink};
use lumberjack_core::model::Conflict;
use lumberjack_core::search::Budget;
use lumberjack_core::sector::solve_sector_choosing;

use crate::wire::ConflictRequest;

/// Everything one solve thread needs.
#[derive(Debug)]
pub struct SolveInput {
    /// The document as received (the production runner reads its choice of alternatives).
    pub request: ConflictRequest,
    pub conflict: Conflict,
    pub anytime: AnytimeConfig,
    /// Ends before the request's deadline, with the solve's cancel flag.
    pub budget: Budget,
}

/// What a solve thread runs, given its inputs and its sink. Called on the solve thread; a
/// panic in it is caught there.
pub type Runner = Arc<dyn Fn(&SolveInput, &dyn Sink) -> AnytimeResult + Send + Sync>;

/// The production runner: the anytime driver, on each independent cluster of the request,
/// with the alternatives the request asks for (issue 24).
pub fn run_anytime(input: &SolveInput, sink: &dyn Sink) -> AnytimeResult {
    let choice = input.request.choice();
    solve_sector_choosing(
        &input.conflict,
        &input.anytime,
        &choice,
        &input.budget,
        sink,
    )
    .result
}

/// [`run_anytime`] as a [`Runner`].
pub fn anytime_runner() -> Runner {
    Arc::new(run_anytime)
}
