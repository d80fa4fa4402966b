//! Where solves run: admission, a dedicated thread per solve, and the supervisor that ends
//! every solve with `done` in time.
//!
//! - **Admission.** A semaphore of `--max-concurrent-solves` permits, taken without waiting:
//!   when none is free the caller answers 503 with `Retry-After` instead of queueing work
//!   that could not meet its deadline.
//! - **The solve thread.** Each admitted solve runs `solve_anytime` on its own `std::thread`
//!   (the driver then uses `--workers` scoped threads), never on the tokio workers nor in
//!   `spawn_blocking`, so that CPU-bound search cannot stall I/O. The permit lives in the
//!   thread and is released the moment the driver returns. A panic is caught at this edge
//!   and becomes an `error` event, a metric and a log line; the server keeps serving.
//! - **The sink.** Each improvement is converted to its wire form, re-checked by
//!   [`verify`](super::verify) on the emitted breakpoints, and only then pushed to the log.
//! - **The supervisor** (a tokio task per solve) ends the solve with `done` at the first of:
//!   the driver returning, the deadline passing (whatever the thread is doing: the timer
//!   fires regardless and the thread is told to stop), or a cancellation.
//!
//! This module does not know HTTP.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::{Duration, Instant};

use lumberjack_core::anytime::{AnytimeResult, DriverStop, Improvement, Progress, Sink};
use tokio::sync::{oneshot, OwnedSemaphorePermit, Semaphore};

use super::metrics::{CancelCause, Metrics};
use super::registry::{Event, Pushed, Solve};
use super::verify::{verify, VerifySpec};
use crate::wire::{self, AdvisoryDto, ProgressDto};

/// The driver's budget ends this long before the request's deadline, so that it returns in
/// time and its own `done` (with its own reason) is the one sent.
pub const BUDGET_HEADROOM: Duration = Duration::from_millis(30);

/// After a cancellation, how long the supervisor waits for the driver to hand back its
/// result before sending `done` anyway.
const CANCEL_GRACE: Duration = Duration::from_millis(50);

/// Admission to the solve threads.
#[derive(Debug)]
pub struct Pool {
    permits: Arc<Semaphore>,
    capacity: usize,
    workers: usize,
}

impl Pool {
    pub fn new(capacity: usize, workers: usize) -> Self {
        Self {
            permits: Arc::new(Semaphore::new(capacity)),
            capacity,
            workers,
        }
    }

    /// A permit if one is free now.
    pub fn try_admit(&self) -> Option<OwnedSemaphorePermit> {
        Arc::clone(&self.permits).try_acquire_owned().ok()
    }

    pub fn workers(&self) -> usize {
        self.workers
    }

    /// Solves holding a permit.
    pub fn in_use(&self) -> usize {
        self.capacity - self.permits.available_permits()
    }
}

/// How a solve thread ended.
#[derive(Debug)]
pub enum Outcome {
    Finished(AnytimeResult),
    Panicked(String),
}

/// The driver's sink for one solve: wire form, re-check, log.
#[derive(Debug)]
pub struct SolveSink {
    pub solve: Arc<Solve>,
    pub spec: VerifySpec,
    pub metrics: Arc<Metrics>,
}

impl Sink for SolveSink {
    fn improvement(&self, imp: &Improvement) {
        let dto = AdvisoryDto::from_improvement(imp, 0, std::time::Duration::ZERO);
        if let Err(e) = verify(&self.spec, &dto) {
            self.metrics.verify_failures.inc();
            tracing::error!(
                conflict_id = %self.solve.id,
                solver = dto.solver,
                error = %e,
                "advisory failed the independent re-check; not sent"
            );
            return;
        }
        match self.solve.push_advisory(dto, &self.metrics) {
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
                        "advisory not sent: its extra fuel is above the previous one's"
                );
            }
            Pushed::Closed => {}
        }
    }

    fn progress(&self, p: &Progress) {
        let mut dto = ProgressDto::from(p);
        dto.elapsed_ms = self.solve.elapsed_ms();
        if let Ok(json) = serde_json::to_string(&dto) {
            self.solve.push_event(Event::Progress(json.into()));
        }
    }
}

/// The work of a solve thread, given its sink (the real one calls `solve_anytime`; tests
/// pass others).
pub type Work = Box<dyn FnOnce(&dyn Sink) -> AnytimeResult + Send + 'static>;

/// Starts an admitted solve: its thread and its supervisor. Must be called inside the tokio
/// runtime. On error (the OS refused a thread) nothing is left running.
pub fn start(
    solve: Arc<Solve>,
    sink: SolveSink,
    work: Work,
    permit: OwnedSemaphorePermit,
    workers: usize,
    cut: tokio::sync::watch::Receiver<super::state::Stage>,
    request_id: &str,
) -> std::io::Result<()> {
    let metrics = Arc::clone(&sink.metrics);
    let (tx, rx) = oneshot::channel();
    let id = solve.id.clone();
    let request_id = request_id.to_string();
    let thread_metrics = Arc::clone(&metrics);
    let busy = i64::try_from(workers).unwrap_or(i64::MAX);
    std::thread::Builder::new()
        .name(format!("solve-{}", id.get(..8).unwrap_or(&id)))
        .spawn(move || {
            let span = tracing::info_span!("solve", conflict_id = %id, request_id = %request_id);
            let _entered = span.enter();
            thread_metrics.solves_running.inc();
            thread_metrics.busy_workers.inc_by(busy);
            let started = Instant::now();
            let result = catch_unwind(AssertUnwindSafe(|| work(&sink)));
            thread_metrics.busy_workers.dec_by(busy);
            thread_metrics.solves_running.dec();
            // Free the permit before reporting, so that whoever sees `done` can be admitted.
            drop(permit);
            let outcome = match result {
                Ok(r) => {
                    tracing::debug!(
                        stop = ?r.stop,
                        improvements = r.improvements,
                        ms = started.elapsed().as_millis() as u64,
                        "driver returned"
                    );
                    Outcome::Finished(r)
                }
                Err(payload) => Outcome::Panicked(panic_message(payload.as_ref())),
            };
            // The supervisor may be gone (runtime shutting down); nothing to do then.
            let _ = tx.send(outcome);
        })?;
    tokio::spawn(supervise(solve, rx, metrics, cut));
    Ok(())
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

/// The reason of `done` for a driver that returned.
fn reason_of(
    solve: &Solve,
    outcome: Result<Outcome, oneshot::error::RecvError>,
    metrics: &Metrics,
) -> &'static str {
    match outcome {
        Ok(Outcome::Finished(r)) => match r.stop {
            DriverStop::Cancelled => cancelled_reason(solve),
            stop => wire::done_reason(stop),
        },
        Ok(Outcome::Panicked(message)) => {
            metrics.solve_panics.inc();
            tracing::error!(conflict_id = %solve.id, panic = %message, "solve panicked");
            let message = "internal error in the solver; the best advisory so far stands";
            let json = serde_json::json!({ "message": message });
            solve.push_event(Event::Error(json.to_string().into()));
            "error"
        }
        // The thread ended without a word: cannot happen short of an abort.
        Err(_) => {
            let json = serde_json::json!({ "message": "the solver stopped unexpectedly" });
            solve.push_event(Event::Error(json.to_string().into()));
            "error"
        }
    }
}

fn cancelled_reason(solve: &Solve) -> &'static str {
    match solve.cancel_cause() {
        Some(CancelCause::Shutdown) => "shutdown",
        _ => "cancelled",
    }
}

async fn supervise(
    solve: Arc<Solve>,
    mut result: oneshot::Receiver<Outcome>,
    metrics: Arc<Metrics>,
    mut stage: tokio::sync::watch::Receiver<super::state::Stage>,
) {
    let deadline = tokio::time::Instant::from_std(solve.deadline);
    let cut = async {
        // A closed channel means the server is gone: nothing to cut for.
        if stage
            .wait_for(|s| *s == super::state::Stage::Cutting)
            .await
            .is_err()
        {
            std::future::pending::<()>().await;
        }
    };
    // `returned`: whether the driver's outcome has been received (the receiver may not be
    // polled again then).
    let (reason, returned) = tokio::select! {
        biased;
        r = &mut result => (reason_of(&solve, r, &metrics), true),
        () = tokio::time::sleep_until(deadline) => {
            solve.stop_driver();
            ("deadline", false)
        }
        () = solve.cancelled() => after_cancel(&solve, &mut result, &metrics).await,
        () = cut => {
            if solve.cancel(CancelCause::Shutdown) {
                metrics.cancelled(CancelCause::Shutdown);
            }
            after_cancel(&solve, &mut result, &metrics).await
        }
    };
    if let Some(done) = solve.finish(reason, &metrics) {
        tracing::info!(
            conflict_id = %solve.id,
            reason = done.reason,
            advisories = done.advisories,
            elapsed_ms = done.elapsed_ms,
            "solve done"
        );
    }
    // `done` is out; a driver that has not returned yet has been told to stop. Wait for it
    // off the critical path, so that one that never returns is at least logged.
    if !returned {
        match tokio::time::timeout(Duration::from_secs(5), &mut result).await {
            Ok(Ok(Outcome::Panicked(message))) => {
                metrics.solve_panics.inc();
                let id = &solve.id;
                tracing::error!(conflict_id = %id, panic = %message, "solve panicked after done");
            }
            Ok(_) => {}
            Err(_) => {
                let id = &solve.id;
                tracing::error!(conflict_id = %id, "solve thread still running 5 s after done");
            }
        }
    }
}

/// Gives a cancelled driver [`CANCEL_GRACE`] to hand back its result.
async fn after_cancel(
    solve: &Solve,
    result: &mut oneshot::Receiver<Outcome>,
    metrics: &Metrics,
) -> (&'static str, bool) {
    match tokio::time::timeout(CANCEL_GRACE, result).await {
        Ok(r) => (reason_of(solve, r, metrics), true),
        Err(_) => (cancelled_reason(solve), false),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::state::Stage;
    use crate::wire::parse_conflict;
    use lumberjack_core::anytime::{solve_anytime, AnytimeConfig};
    use lumberjack_core::model::Limits;
    use lumberjack_core::search::Budget;

    const CROSSING: &str = include_str!("../../examples/crossing.json");

    fn setup(deadline_s: f64) -> (Arc<Solve>, SolveSink, Arc<Metrics>) {
        let metrics = Arc::new(Metrics::new());
        let solve = Arc::new(Solve::new("test".into(), Instant::now(), deadline_s));
        let req = parse_conflict(CROSSING.as_bytes()).expect("example");
        let sink = SolveSink {
            solve: Arc::clone(&solve),
            spec: VerifySpec::from_request(&req),
            metrics: Arc::clone(&metrics),
        };
        (solve, sink, metrics)
    }

    async fn wait_done(solve: &Solve) -> &'static str {
        let mut rx = solve.subscribe();
        let done = rx.wait_for(|l| l.done.is_some()).await.expect("open");
        done.done.as_ref().map(|d| d.dto.reason).unwrap_or_default()
    }

    #[tokio::test]
    async fn a_panic_becomes_an_error_event_and_frees_the_permit() {
        let pool = Pool::new(1, 1);
        let (solve, sink, metrics) = setup(5.0);
        let (_tx, stage) = tokio::sync::watch::channel(Stage::Serving);
        let permit = pool.try_admit().expect("free");
        assert!(pool.try_admit().is_none());
        let work: Work = Box::new(|_sink| panic!("boom"));
        start(Arc::clone(&solve), sink, work, permit, 1, stage, "test").expect("thread");
        assert_eq!(wait_done(&solve).await, "error");
        solve.read(|log| assert!(matches!(log.events.last(), Some(Event::Error(_)))));
        assert!(metrics
            .render()
            .expect("renders")
            .contains("lumberjack_solve_panics_total 1"));
        assert!(pool.try_admit().is_some(), "permit back");
    }

    #[tokio::test]
    async fn the_deadline_holds_when_the_thread_does_not_return() {
        let pool = Pool::new(1, 1);
        let (solve, sink, _metrics) = setup(0.2);
        let (_tx, stage) = tokio::sync::watch::channel(Stage::Serving);
        let flag = solve.cancel_flag();
        // A "driver" that ignores its deadline and only stops when told to.
        let work: Work = Box::new(move |_sink| {
            while !flag.load(std::sync::atomic::Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(5));
            }
            std::thread::sleep(Duration::from_millis(300));
            AnytimeResult {
                stop: DriverStop::Cancelled,
                best: None,
                improvements: 0,
            }
        });
        let permit = pool.try_admit().expect("free");
        start(Arc::clone(&solve), sink, work, permit, 1, stage, "test").expect("thread");
        assert_eq!(wait_done(&solve).await, "deadline");
        let late = Instant::now().saturating_duration_since(solve.deadline);
        assert!(late < Duration::from_millis(100), "{late:?}");
    }

    #[tokio::test]
    async fn an_advisory_that_fails_the_recheck_is_never_sent() {
        let pool = Pool::new(1, 1);
        let (solve, mut sink, metrics) = setup(0.5);
        // The solver separates by 5 NM; the check asks for 60: every advisory fails it.
        sink.spec.separation_nm = 60.0;
        let (_tx, stage) = tokio::sync::watch::channel(Stage::Serving);
        let req = parse_conflict(CROSSING.as_bytes()).expect("example");
        let conflict = req.to_conflict(&Limits::default()).expect("valid");
        let budget = Budget::unlimited()
            .with_deadline(solve.deadline - BUDGET_HEADROOM)
            .with_cancel(solve.cancel_flag());
        let cfg = AnytimeConfig {
            workers: 1,
            ..AnytimeConfig::default()
        };
        let work: Work = Box::new(move |sink| solve_anytime(&conflict, &cfg, &budget, sink));
        let permit = pool.try_admit().expect("free");
        start(Arc::clone(&solve), sink, work, permit, 1, stage, "test").expect("thread");
        wait_done(&solve).await;
        solve.read(|log| {
            assert_eq!(log.advisories, 0);
            assert!(log.latest.is_none());
            assert_eq!(log.done.as_ref().map(|d| d.dto.advisories), Some(0));
        });
        let text = metrics.render().expect("renders");
        let failures: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix("lumberjack_verify_failures_total "))
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.0);
        assert!(failures >= 1.0, "{text}");
    }

    #[tokio::test]
    async fn a_real_solve_sends_verified_advisories() {
        let pool = Pool::new(1, 2);
        let (solve, sink, metrics) = setup(1.0);
        let (_tx, stage) = tokio::sync::watch::channel(Stage::Serving);
        let req = parse_conflict(CROSSING.as_bytes()).expect("example");
        let conflict = req.to_conflict(&Limits::default()).expect("valid");
        let budget = Budget::unlimited()
            .with_deadline(solve.deadline - BUDGET_HEADROOM)
            .with_cancel(solve.cancel_flag());
        let cfg = AnytimeConfig {
            workers: 2,
            ..AnytimeConfig::default()
        };
        let work: Work = Box::new(move |sink| solve_anytime(&conflict, &cfg, &budget, sink));
        let permit = pool.try_admit().expect("free");
        start(Arc::clone(&solve), sink, work, permit, 2, stage, "test").expect("thread");
        let reason = wait_done(&solve).await;
        assert!(["deadline", "exhausted"].contains(&reason), "{reason}");
        solve.read(|log| {
            assert!(log.advisories >= 1);
            let fuel: Vec<f64> = log
                .advisories_after(0)
                .map(|a| a.dto.extra_fuel_kg)
                .collect();
            assert!(fuel.windows(2).all(|w| w[1] <= w[0]), "{fuel:?}");
        });
        assert!(metrics
            .render()
            .expect("renders")
            .contains("lumberjack_verify_failures_total 0"));
    }
}
