//! Where solves run: admission, a dedicated thread per solve, and the supervisor that ends
//! every solve with `done` in time. The handler hands a parsed [`Job`] to
//! [`Launcher::submit`]; everything a solve needs beyond it (budget, sink, re-check, thread,
//! supervisor) is assembled here.
//!
//! - **Admission.** [`SolveSlots`], a semaphore of `--max-concurrent-solves` permits taken
//!   without waiting: when none is free the caller answers 503 with `Retry-After` instead of
//!   queueing work that could not meet its deadline. Memory is admitted the same way: the
//!   process-wide [`MemoryAccount`] (`--memory-limit` less a reserve) must give a new solve
//!   its [`SOLVE_RESERVE_BYTES`], held until its thread returns, or it is refused with 503.
//!   Every solve's budget draws on that one account, so a rung that does not fit what the
//!   others left is abandoned and reported (`progress`, reason `memory`), never an OOM.
//! - **The solve thread.** Each admitted solve runs its [`Runner`] (the anytime driver) on
//!   its own `std::thread` (the driver then uses `--workers` scoped threads), never on the
//!   tokio workers nor in `spawn_blocking`, so that CPU-bound search cannot stall I/O. A
//!   panic is caught at this edge and becomes an `error` event, a metric and a log line;
//!   the server keeps serving.
//! - **The sink.** Each improvement is converted to its wire form, re-checked by
//!   [`verify`](super::verify) on the emitted breakpoints, and only then pushed to the log.
//! - **The supervisor** (a tokio task per solve) ends the solve with `done` at the first of:
//!   the driver returning, the deadline passing (whatever the thread is doing: the timer
//!   fires regardless and the thread is told to stop), or a cancellation. It owns the
//!   solve's permit and frees it just before pushing `done`, so that a client that reads
//!   `done` and POSTs its next conflict is never refused because of its own finished solve.
//!   A thread can outlive its `done` only after being told to stop (the deadline and every
//!   cancellation set the flag the driver polls every 1024 steps), so the extra CPU is
//!   bounded; `lumberjack_solves_running` counts threads, not permits, so it shows it, and a
//!   thread still running 5 s after its `done` is logged as an error.
//! - **The hold timer** (a tokio task per solve) sends a held advisory when the stream
//!   policy's interval since the last one sent is over (the policy is the registry's).
//!
//! This module does not know HTTP.

use crate::wire::ParsedRequest;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::{Duration, Instant};

use lumberjack_core::alternatives::Label;
use lumberjack_core::anytime::{
    Alternative, AnytimeConfig, AnytimeResult, DriverStop, Improvement, Progress, Sink,
};
use lumberjack_core::model::{Conflict, PlannedOrder};
use lumberjack_core::search::budget::{Charge, MemoryAccount};
use lumberjack_core::search::Budget;
use tokio::sync::{oneshot, watch, OwnedSemaphorePermit, Semaphore};

use super::config::Config;
use super::job::{Runner, SolveInput};
use super::memory::{account_bytes, SOLVE_RESERVE_BYTES};
use super::metrics::{CancelCause, Metrics};
use super::registry::{Event, Pushed, Registry, Solve};
use super::stage::Stage;
use super::verify::{verify, VerifyError, VerifySpec};
use crate::wire::{
    AdvisoryContext, AdvisoryDto, AlternativeDto, ConflictRequest, DoneReason, ProgressDto,
    RefusedDto, RefusedSource, WireTime,
};
use lumberjack_core::model::{AircraftPlan, Plan};

/// The driver's budget ends this long before the request's deadline, so that it returns in
/// time and its own `done` (with its own reason) is the one sent.
pub const BUDGET_HEADROOM: Duration = Duration::from_millis(30);

/// After a cancellation, how long the supervisor waits for the driver to hand back its
/// result before sending `done` anyway.
const CANCEL_GRACE: Duration = Duration::from_millis(50);

/// How long after `done` a thread told to stop may run before it is logged as stuck.
const STRAGGLER_LIMIT: Duration = Duration::from_secs(5);

/// Admission: one permit per solve that may run at once.
#[derive(Debug)]
pub struct SolveSlots {
    permits: Arc<Semaphore>,
    capacity: usize,
}

impl SolveSlots {
    pub fn new(capacity: usize) -> Self {
        Self {
            permits: Arc::new(Semaphore::new(capacity)),
            capacity,
        }
    }

    /// A permit if one is free now.
    pub fn try_take(&self) -> Option<OwnedSemaphorePermit> {
        Arc::clone(&self.permits).try_acquire_owned().ok()
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Permits taken: solves admitted and not `done` yet.
    pub fn in_use(&self) -> usize {
        self.capacity - self.permits.available_permits()
    }
}

/// How a solve thread ended.
#[derive(Debug)]
pub enum ThreadEnd {
    Returned(AnytimeResult),
    Panicked(String),
}

/// A parsed, valid `POST /v1/conflicts`: what the handler submits.
#[derive(Debug)]
pub struct Job {
    pub parsed: ParsedRequest,
    /// When the request's headers were in: `t = 0` of the deadline.
    pub arrived: Instant,
    /// For the solve's log lines (`x-request-id`).
    pub request_id: String,
}

/// Why a job was not started.
#[derive(Debug, thiserror::Error)]
pub enum Refused {
    #[error("the service is shutting down")]
    Draining,
    #[error("all {slots} solve slots are busy; retry after {retry_after_s} s")]
    Saturated { slots: usize, retry_after_s: u64 },
    #[error(
        "not enough memory for another solve ({available_mib} MiB left of {account_mib} MiB); \
         retry after {retry_after_s} s"
    )]
    Memory {
        available_mib: usize,
        account_mib: usize,
        retry_after_s: u64,
    },
    #[error("cannot start a solve thread: {0}")]
    NoThread(std::io::Error),
}

impl Refused {
    /// The `cause` label of `lumberjack_admissions_refused_total`.
    pub fn cause(&self) -> &'static str {
        match self {
            Refused::Draining => "draining",
            Refused::Saturated { .. } => "saturated",
            Refused::Memory { .. } => "memory",
            Refused::NoThread(_) => "no_thread",
        }
    }
}

/// Runs admitted solves: the admission, the settings every solve shares and the runner.
#[derive(Debug)]
pub struct Launcher {
    slots: SolveSlots,
    /// What every solve's budget draws on.
    memory: Arc<MemoryAccount>,
    workers: usize,
    deadline_max_s: f64,
    runner: RunnerDebug,
    registry: Arc<Registry>,
    metrics: Arc<Metrics>,
    stage: watch::Receiver<Stage>,
}

/// The runner, printable.
struct RunnerDebug(Runner);

impl std::fmt::Debug for RunnerDebug {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Runner")
    }
}

impl Launcher {
    pub fn new(
        config: &Config,
        registry: Arc<Registry>,
        metrics: Arc<Metrics>,
        stage: watch::Receiver<Stage>,
    ) -> Self {
        let memory = Arc::new(MemoryAccount::new(account_bytes(config.memory_limit.bytes)));
        metrics
            .memory
            .watch(config.memory_limit.bytes, Arc::clone(&memory));
        Self {
            slots: SolveSlots::new(config.max_concurrent_solves),
            memory,
            workers: config.workers,
            deadline_max_s: config.deadline_max_s,
            runner: RunnerDebug(Arc::clone(&config.runner)),
            registry,
            metrics,
            stage,
        }
    }

    /// Solves admitted and not `done` yet.
    pub fn in_use(&self) -> usize {
        self.slots.in_use()
    }

    /// The account every solve's budget draws on.
    pub fn memory(&self) -> &Arc<MemoryAccount> {
        &self.memory
    }

    /// Admits `job` and starts it: registered, its thread running, its supervisor watching.
    /// Must be called inside the tokio runtime. Refused when the service is draining, every
    /// slot is taken or the memory account cannot give the solve its reserve (counted in the
    /// metrics); on `NoThread` the solve is registered and already `done` with reason
    /// `error`, and nothing is left running.
    pub fn submit(&self, job: Job) -> Result<Arc<Solve>, Refused> {
        let admitted = self.admit()?;
        let id = uuid::Uuid::new_v4().simple().to_string();
        let solve = Arc::new(Solve::new(id, job.arrived, job.parsed.deadline_s));
        self.registry.insert(Arc::clone(&solve));
        self.start(job, &solve, admitted)?;
        Ok(solve)
    }

    /// Runs `job` again for a solve already known here (taken over from the shared store:
    /// its log holds what the store had, and the new advisories continue its numbering).
    /// Refused like [`Launcher::submit`]; the solve is left untouched then.
    pub fn resume(&self, job: Job, solve: &Arc<Solve>) -> Result<(), Refused> {
        let admitted = self.admit()?;
        self.start(job, solve, admitted)
    }

    /// Solve slots free now.
    pub fn free_slots(&self) -> usize {
        self.slots.capacity() - self.slots.in_use()
    }

    /// Whether a solve would be admitted now (serving, a free slot, its memory reserve
    /// left), taking nothing: asked before a request's body is read, so that a full service
    /// refuses at once without reading (or holding) the body. [`Launcher::submit`] still
    /// decides: a slot may go in between.
    pub fn precheck(&self) -> Result<(), Refused> {
        let memory_left = self.memory.available_bytes() >= SOLVE_RESERVE_BYTES;
        match self.refusal(self.free_slots() > 0, memory_left) {
            Some(refused) => Err(self.refuse(refused)),
            None => Ok(()),
        }
    }

    /// A slot and the memory reserve of one solve, or why not.
    fn admit(&self) -> Result<(OwnedSemaphorePermit, Charge), Refused> {
        let serving = *self.stage.borrow() == Stage::Serving;
        let permit = serving.then(|| self.slots.try_take()).flatten();
        let reserve = permit
            .as_ref()
            .and_then(|_| self.memory.try_charge(SOLVE_RESERVE_BYTES));
        match (permit, reserve) {
            (Some(permit), Some(reserve)) => Ok((permit, reserve)),
            (permit, _) => {
                let refused = self.refusal(permit.is_some(), false);
                Err(self.refuse(refused.unwrap_or(Refused::Draining)))
            }
        }
    }

    /// Why a solve is refused, in the order a client can act on: stopping, then no slot,
    /// then no memory; None if it would be admitted.
    fn refusal(&self, slot_free: bool, memory_left: bool) -> Option<Refused> {
        if *self.stage.borrow() != Stage::Serving {
            return Some(Refused::Draining);
        }
        let retry_after_s = self.retry_after_s();
        if !slot_free {
            return Some(Refused::Saturated {
                slots: self.slots.capacity(),
                retry_after_s,
            });
        }
        (!memory_left).then(|| Refused::Memory {
            available_mib: self.memory.available_bytes() >> 20,
            account_mib: self.memory.limit_bytes() >> 20,
            retry_after_s,
        })
    }

    /// Counts a refusal (`lumberjack_admissions_refused_total`) and gives it back.
    fn refuse(&self, refused: Refused) -> Refused {
        self.metrics.refused(refused.cause());
        refused
    }

    fn start(
        &self,
        job: Job,
        solve: &Arc<Solve>,
        (permit, reserve): (OwnedSemaphorePermit, Charge),
    ) -> Result<(), Refused> {
        let ParsedRequest {
            request,
            conflict,
            stream,
            deadline_s,
            ..
        } = job.parsed;
        let aircraft = request.aircraft.len();
        solve.set_policy(stream);
        // A request parsed by the service has its state time; else it is the arrival.
        let arrived_at = WireTime::now().plus_s(-solve.arrived.elapsed().as_secs_f64());
        let sink = SolveSink {
            solve: Arc::clone(solve),
            context: AdvisoryContext::new(&request, &conflict, arrived_at),
            spec: VerifySpec::new(&request, &conflict),
            metrics: Arc::clone(&self.metrics),
            route_lens: request.aircraft.iter().map(|a| a.route.len()).collect(),
        };
        let input = self.input_of(solve, request, conflict);
        let thread = SolveThread {
            runner: Arc::clone(&self.runner.0),
            input,
            sink,
            reserve,
            busy_workers: i64::try_from(self.workers).unwrap_or(i64::MAX),
        };
        match thread.spawn(&job.request_id) {
            Ok(result) => {
                let supervisor = Supervisor {
                    solve: Arc::clone(solve),
                    result,
                    permit,
                    metrics: Arc::clone(&self.metrics),
                    stage: self.stage.clone(),
                };
                tokio::spawn(supervisor.run());
                tokio::spawn(release_held(Arc::clone(solve), Arc::clone(&self.metrics)));
            }
            Err(e) => {
                drop(permit);
                solve.finish(DoneReason::Error, &self.metrics);
                return Err(Refused::NoThread(e));
            }
        }
        tracing::info!(
            conflict_id = %solve.id,
            request_id = %job.request_id,
            aircraft,
            deadline_s,
            "solve admitted"
        );
        Ok(())
    }

    fn input_of(&self, solve: &Solve, request: ConflictRequest, conflict: Conflict) -> SolveInput {
        let stop_at = solve
            .deadline
            .checked_sub(BUDGET_HEADROOM)
            .unwrap_or(solve.arrived)
            .max(solve.arrived);
        SolveInput {
            anytime: AnytimeConfig {
                workers: self.workers,
                rung_solver: request.rung_solver(),
                ..AnytimeConfig::default()
            },
            request,
            conflict,
            budget: Budget::unlimited()
                .with_deadline(stop_at)
                .with_cancel(solve.cancel_flag())
                .with_memory_account(Arc::clone(&self.memory)),
        }
    }

    /// `Retry-After` for full slots or memory: when the first running solve reaches its
    /// deadline (and gives back its slot and what it charged).
    fn retry_after_s(&self) -> u64 {
        self.registry
            .soonest_deadline_in(Instant::now())
            .map_or(1, |d| d.as_secs_f64().ceil() as u64)
            .clamp(1, self.deadline_max_s.ceil() as u64)
    }
}

/// The hold timer of one solve: sends the held advisory when its interval is over (see the
/// registry's stream policy), until the solve is over. A solve taken back after a hand-over
/// gets a second timer; both send the same held advisory at most once, under the log's lock.
async fn release_held(solve: Arc<Solve>, metrics: Arc<Metrics>) {
    while !solve.is_done() {
        match solve.release_at() {
            Some(at) => {
                tokio::select! {
                    () = tokio::time::sleep_until(tokio::time::Instant::from_std(at)) => {
                        if let Some(seq) = solve.release_due(Instant::now(), &metrics) {
                            tracing::debug!(conflict_id = %solve.id, seq, "held advisory sent");
                        }
                    }
                    () = solve.hold_changed() => {}
                }
            }
            None => solve.hold_changed().await,
        }
    }
}

/// The driver's sink for one solve: wire form, re-check, log.
#[derive(Debug)]
pub struct SolveSink {
    pub solve: Arc<Solve>,
    /// The instants and assumptions of the request, for the wire form.
    pub context: AdvisoryContext,
    pub spec: VerifySpec,
    pub metrics: Arc<Metrics>,
    /// Route length of each aircraft of the request, in order (for the plans kept).
    pub route_lens: Vec<usize>,
}

/// The orders of an improvement as core data, for a superseding solve to carry over.
fn plan_of(imp: &Improvement, route_lens: &[usize]) -> Plan {
    imp.advisory
        .aircraft
        .iter()
        .enumerate()
        .map(|(i, ac)| AircraftPlan {
            callsign: ac.callsign.clone(),
            route_len: route_lens.get(i).copied().unwrap_or(0),
            orders: ac
                .orders
                .iter()
                .map(|o| PlannedOrder::from(&o.order))
                .collect(),
        })
        .collect()
}

impl SolveSink {
    /// Reports an advisory the independent check refused (the least-fuel plan's, or an
    /// `alternative`'s): counted, logged, and told to the client as a `warning` (what was
    /// refused and why, without its trajectories).
    fn refused(&self, dto: &AdvisoryDto, e: &VerifyError, alternative: Option<Label>) {
        self.metrics.verify_failures.inc();
        let what = alternative.map_or("advisory", Label::name);
        tracing::error!(
            conflict_id = %self.solve.id,
            cost_g = dto.cost_g,
            solver = %dto.solver,
            error = %e,
            "{what} failed the independent re-check; not sent"
        );
        let message = match alternative {
            None => e.to_string(),
            Some(l) => format!("alternative {}: {e}", l.name()),
        };
        let refused = RefusedDto {
            source: RefusedSource::Search,
            seq: None,
            solver: Some(dto.solver),
            cost_g: dto.cost_g,
            extra_fuel_kg: dto.extra_fuel_kg,
            separated: dto.separated,
            check: e.check(),
            message,
            elapsed_ms: self.solve.elapsed_ms(),
        };
        if let Ok(json) = serde_json::to_string(&refused) {
            self.solve.push_event(Event::Warning(json.into()));
        }
    }
}

impl Sink for SolveSink {
    fn improvement(&self, imp: &Improvement) {
        let dto = AdvisoryDto::from_improvement(imp, &self.context);
        if let Err(e) = verify(&self.spec, &dto) {
            self.refused(&dto, &e, None);
            return;
        }
        let plan = Arc::new(plan_of(imp, &self.route_lens));
        match self.solve.push_planned(dto, Some(plan), &self.metrics) {
            Pushed::Sent(seq) => tracing::debug!(
                conflict_id = %self.solve.id,
                seq,
                cost_g = imp.cost_g,
                "advisory sent"
            ),
            Pushed::Suppressed => {
                self.metrics.advisories_suppressed.inc();
                tracing::warn!(
                    conflict_id = %self.solve.id,
                    cost_g = imp.cost_g,
                    "advisory not sent: its extra fuel is above the previous one's"
                );
            }
            Pushed::Held => tracing::debug!(
                conflict_id = %self.solve.id,
                cost_g = imp.cost_g,
                "advisory held: it saves too little, or comes too soon after the last one"
            ),
            Pushed::Closed => {}
        }
    }

    fn progress(&self, p: &Progress) {
        self.solve.push_progress(ProgressDto::from(p));
    }

    /// An alternative passes the same check as an advisory before the log may send it.
    fn alternative(&self, alt: &Alternative) {
        let dto = AlternativeDto::from_alternative(alt, &self.context);
        if let Err(e) = verify(&self.spec, &dto.advisory) {
            self.refused(&dto.advisory, &e, Some(alt.label));
            return;
        }
        if !self.solve.push_alternative(dto) {
            tracing::debug!(
                conflict_id = %self.solve.id,
                label = alt.label.name(),
                "alternative not sent: no better than the last of its label, or too late"
            );
        }
    }
}

/// A solve thread, before it starts.
struct SolveThread {
    runner: Runner,
    input: SolveInput,
    sink: SolveSink,
    /// [`SOLVE_RESERVE_BYTES`] of the memory account, given back when the thread returns.
    reserve: Charge,
    /// Search threads it occupies (`--workers`), for the gauge.
    busy_workers: i64,
}

impl SolveThread {
    /// Starts the thread; its end arrives on the receiver.
    fn spawn(self, request_id: &str) -> std::io::Result<oneshot::Receiver<ThreadEnd>> {
        let (tx, rx) = oneshot::channel();
        let id = self.sink.solve.id.clone();
        let span = tracing::info_span!("solve", conflict_id = %id, request_id = %request_id);
        std::thread::Builder::new()
            .name(format!("solve-{}", id.get(..8).unwrap_or(&id)))
            .spawn(move || {
                let _entered = span.enter();
                // The supervisor may be gone (runtime shutting down); nothing to do then.
                let _ = tx.send(self.run());
            })?;
        Ok(rx)
    }

    fn run(self) -> ThreadEnd {
        let metrics = Arc::clone(&self.sink.metrics);
        metrics.solves_running.inc();
        metrics.busy_workers.inc_by(self.busy_workers);
        let started = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| (self.runner)(&self.input, &self.sink)));
        drop(self.reserve);
        metrics.busy_workers.dec_by(self.busy_workers);
        metrics.solves_running.dec();
        match result {
            Ok(r) => {
                tracing::debug!(
                    stop = ?r.stop,
                    improvements = r.improvements,
                    ms = u64::try_from(started.elapsed().as_millis()).unwrap_or(u64::MAX),
                    "driver returned"
                );
                ThreadEnd::Returned(r)
            }
            Err(payload) => ThreadEnd::Panicked(panic_message(payload.as_ref())),
        }
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// The task that ends one solve with `done`.
struct Supervisor {
    solve: Arc<Solve>,
    result: oneshot::Receiver<ThreadEnd>,
    /// Held until just before `done`.
    permit: OwnedSemaphorePermit,
    metrics: Arc<Metrics>,
    stage: watch::Receiver<Stage>,
}

impl Supervisor {
    async fn run(mut self) {
        let (reason, returned) = self.wait_for_end().await;
        // Free the slot before `done` is out: whoever sees `done` can be admitted.
        drop(self.permit);
        if let Some(done) = self.solve.finish(reason, &self.metrics) {
            tracing::info!(
                conflict_id = %self.solve.id,
                reason = done.reason.as_str(),
                advisories = done.advisories,
                elapsed_ms = done.elapsed_ms,
                "solve done"
            );
        }
        // `done` is out; a driver that has not returned yet has been told to stop. Wait for
        // it off the critical path, so that one that never returns is at least logged.
        if !returned {
            let id = &self.solve.id;
            match tokio::time::timeout(STRAGGLER_LIMIT, &mut self.result).await {
                Ok(Ok(ThreadEnd::Panicked(message))) => {
                    self.metrics.solve_panics.inc();
                    tracing::error!(conflict_id = %id, panic = %message, "solve panicked after done");
                }
                Ok(_) => {}
                Err(_) => {
                    tracing::error!(conflict_id = %id, "solve thread still running 5 s after done")
                }
            }
        }
    }

    /// The reason of `done`, and whether the thread's end has been received (the receiver
    /// may not be polled again then).
    async fn wait_for_end(&mut self) -> (DoneReason, bool) {
        let solve = Arc::clone(&self.solve);
        let metrics = Arc::clone(&self.metrics);
        let deadline = tokio::time::Instant::from_std(solve.deadline);
        let mut stage = self.stage.clone();
        let cut = async move {
            // A closed channel means the server is gone: nothing to cut for.
            if stage.wait_for(|s| *s == Stage::Cutting).await.is_err() {
                std::future::pending::<()>().await;
            }
        };
        let result = &mut self.result;
        tokio::select! {
            biased;
            r = &mut *result => (reason_of(&solve, r, &metrics), true),
            () = tokio::time::sleep_until(deadline) => {
                solve.stop_driver();
                (DoneReason::Deadline, false)
            }
            () = solve.cancelled() => after_cancel(&solve, result, &metrics).await,
            () = cut => {
                if solve.cancel(CancelCause::Shutdown) {
                    metrics.cancelled(CancelCause::Shutdown);
                }
                after_cancel(&solve, result, &metrics).await
            }
        }
    }
}

/// The reason of `done` for a thread that ended.
fn reason_of(
    solve: &Solve,
    end: Result<ThreadEnd, oneshot::error::RecvError>,
    metrics: &Metrics,
) -> DoneReason {
    match end {
        Ok(ThreadEnd::Returned(r)) => match r.stop {
            DriverStop::Cancelled => cancelled_reason(solve),
            stop => stop.into(),
        },
        Ok(ThreadEnd::Panicked(message)) => {
            metrics.solve_panics.inc();
            tracing::error!(conflict_id = %solve.id, panic = %message, "solve panicked");
            let message = "internal error in the solver; the best advisory so far stands";
            let json = serde_json::json!({ "message": message });
            solve.push_event(Event::Error(json.to_string().into()));
            DoneReason::Error
        }
        // The thread ended without a word: cannot happen short of an abort.
        Err(_) => {
            let json = serde_json::json!({ "message": "the solver stopped unexpectedly" });
            solve.push_event(Event::Error(json.to_string().into()));
            DoneReason::Error
        }
    }
}

fn cancelled_reason(solve: &Solve) -> DoneReason {
    match solve.cancel_cause() {
        Some(CancelCause::Shutdown) => DoneReason::Shutdown,
        _ => DoneReason::Cancelled,
    }
}

/// Gives a cancelled driver [`CANCEL_GRACE`] to hand back its result.
async fn after_cancel(
    solve: &Solve,
    result: &mut oneshot::Receiver<ThreadEnd>,
    metrics: &Metrics,
) -> (DoneReason, bool) {
    match tokio::time::timeout(CANCEL_GRACE, result).await {
        Ok(r) => (reason_of(solve, r, metrics), true),
        Err(_) => (cancelled_reason(solve), false),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::job::anytime_runner;
    use crate::service::memory::{LimitSource, MemoryLimit};

    use crate::wire::parse_request;
    use lumberjack_core::model::Limits;
    use std::sync::atomic::Ordering;

    const CROSSING: &str = include_str!("../../examples/crossing.json");

    struct Setup {
        launcher: Launcher,
        metrics: Arc<Metrics>,
        _stage: watch::Sender<Stage>,
    }

    fn setup(runner: Runner, workers: usize) -> Setup {
        let config = Config {
            max_concurrent_solves: 1,
            workers,
            runner,
            memory_limit: MemoryLimit {
                bytes: 256 << 20,
                source: LimitSource::Flag,
            },
            ..Config::default()
        };
        let metrics = Arc::new(Metrics::new());
        let registry = Arc::new(Registry::new(config.retain));
        let stage = watch::Sender::new(Stage::Serving);
        let launcher = Launcher::new(&config, registry, Arc::clone(&metrics), stage.subscribe());
        Setup {
            launcher,
            metrics,
            _stage: stage,
        }
    }

    fn job(deadline_s: f64) -> Job {
        let mut parsed =
            parse_request(CROSSING.as_bytes(), 20.0, &Limits::default()).expect("example");
        parsed.deadline_s = deadline_s;
        Job {
            parsed,
            arrived: Instant::now(),
            request_id: "test".into(),
        }
    }

    async fn wait_done(solve: &Solve) -> DoneReason {
        let mut rx = solve.subscribe();
        let done = rx.wait_for(|l| l.done.is_some()).await.expect("open");
        done.done
            .as_ref()
            .map_or(DoneReason::Error, |d| d.dto.reason)
    }

    /// A "driver" that ignores its deadline, only stops when told to (its budget's cancel
    /// flag), then takes `linger` to return.
    fn lingering(linger: Duration) -> Runner {
        Arc::new(move |input, _sink| {
            let flag = input.budget.cancel_flag();
            while !flag.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(linger);
            AnytimeResult {
                stop: DriverStop::Cancelled,
                best: None,
                improvements: 0,
            }
        })
    }

    #[tokio::test]
    async fn a_panic_becomes_an_error_event_and_frees_the_slot() {
        let s = setup(Arc::new(|_input, _sink| panic!("boom")), 1);
        let solve = s.launcher.submit(job(5.0)).expect("admitted");
        assert!(matches!(
            s.launcher.submit(job(5.0)),
            Err(Refused::Saturated { slots: 1, .. })
        ));
        assert_eq!(wait_done(&solve).await, DoneReason::Error);
        solve.read(|log| assert!(matches!(log.events.last(), Some(Event::Error(_)))));
        assert!(s
            .metrics
            .render()
            .expect("renders")
            .contains("lumberjack_solve_panics_total 1"));
        assert_eq!(s.launcher.in_use(), 0, "slot back");
    }

    #[tokio::test]
    async fn the_deadline_holds_when_the_thread_does_not_return() {
        // The thread lingers three slacks past its cancel: a `done` that waited for it would
        // be late by more than the slack.
        let slack = crate::test_slack();
        let s = setup(lingering(3 * slack), 1);
        let solve = s.launcher.submit(job(0.2)).expect("admitted");
        assert_eq!(wait_done(&solve).await, DoneReason::Deadline);
        let late = Instant::now().saturating_duration_since(solve.deadline);
        assert!(late < slack, "{late:?}");
    }

    /// A workstation that POSTs its next conflict as soon as it reads `done` must find the
    /// slot of its finished solve free, even when the solve thread needs a while to return.
    #[tokio::test]
    async fn the_slot_is_free_when_done_is_sent_even_if_the_thread_lingers() {
        let s = setup(lingering(Duration::from_millis(300)), 1);
        for _ in 0..3 {
            let solve = s
                .launcher
                .submit(job(0.1))
                .expect("the previous solve is done");
            assert_eq!(wait_done(&solve).await, DoneReason::Deadline);
            assert_eq!(
                s.launcher.in_use(),
                0,
                "the finished solve still holds its slot"
            );
        }
    }

    /// Admission counts memory: with the account taken (by other solves' rungs), a new solve
    /// is refused with its reason and a retry time, and nothing is registered or charged;
    /// once memory is back it is admitted, and its reserve is given back when it ends.
    #[tokio::test]
    async fn a_solve_is_refused_when_the_memory_account_cannot_give_its_reserve() {
        let s = setup(anytime_runner(), 1);
        let account = Arc::clone(s.launcher.memory());
        let taken = account
            .try_charge(account.available_bytes() - SOLVE_RESERVE_BYTES / 2)
            .expect("fits");
        let before = account.used_bytes();
        assert!(matches!(
            s.launcher.submit(job(1.0)),
            Err(Refused::Memory { retry_after_s, .. }) if retry_after_s >= 1
        ));
        assert_eq!(
            account.used_bytes(),
            before,
            "a refused solve charges nothing"
        );
        assert_eq!(s.launcher.in_use(), 0, "nor keeps a slot");
        assert!(s
            .metrics
            .render()
            .expect("renders")
            .contains("lumberjack_admissions_refused_total{cause=\"memory\"} 1"));
        drop(taken);
        let solve = s.launcher.submit(job(0.3)).expect("memory is back");
        wait_done(&solve).await;
        // The reserve is given back when the thread returns, shortly after `done`.
        for _ in 0..1000 {
            if account.used_bytes() == 0 {
                break;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        assert_eq!(account.used_bytes(), 0);
    }

    #[tokio::test]
    async fn a_draining_service_refuses() {
        let s = setup(anytime_runner(), 1);
        s._stage.send_replace(Stage::Draining);
        assert!(matches!(
            s.launcher.submit(job(1.0)),
            Err(Refused::Draining)
        ));
        assert_eq!(s.launcher.in_use(), 0);
    }

    #[tokio::test]
    async fn an_advisory_that_fails_the_recheck_is_never_sent_but_a_warning_is() {
        let s = setup(anytime_runner(), 1);
        // The solver separates by 5 NM; the check asks for 60: every advisory fails it.
        let mut j = job(0.5);
        j.parsed.request.separation_nm = Some(60.0);
        let solve = s.launcher.submit(j).expect("admitted");
        wait_done(&solve).await;
        solve.read(|log| {
            assert_eq!(log.advisories, 0);
            assert!(log.latest.is_none());
            assert_eq!(log.done.as_ref().map(|d| d.dto.advisories), Some(0));
            // Each refusal is a `warning` of the stream: what and why, no trajectories.
            assert!(log.visible_refused() >= 1);
            for e in &log.events {
                if let Event::Warning(json) = e {
                    let w: RefusedDto = serde_json::from_str(json).expect("a RefusedDto");
                    assert_eq!(w.source, RefusedSource::Search);
                    assert_eq!(w.check, crate::wire::RefusedCheck::Separation, "{json}");
                    assert!(w.message.contains("below 60 NM"), "{json}");
                    assert!(!json.contains("trajectory"), "{json}");
                }
            }
        });
        let text = s.metrics.render().expect("renders");
        let failures: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix("lumberjack_verify_failures_total "))
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.0);
        assert!(failures >= 1.0, "{text}");
    }

    #[tokio::test]
    async fn a_real_solve_sends_verified_advisories() {
        let s = setup(anytime_runner(), 2);
        let solve = s.launcher.submit(job(1.0)).expect("admitted");
        let reason = wait_done(&solve).await;
        assert!(
            [DoneReason::Deadline, DoneReason::Exhausted].contains(&reason),
            "{reason:?}"
        );
        solve.read(|log| {
            assert!(log.advisories >= 1);
            let fuel: Vec<f64> = log.advisories_after(0).map(|a| a.extra_fuel_kg).collect();
            assert!(fuel.windows(2).all(|w| w[1] <= w[0]), "{fuel:?}");
        });
        assert!(s
            .metrics
            .render()
            .expect("renders")
            .contains("lumberjack_verify_failures_total 0"));
    }
}
