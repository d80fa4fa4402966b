//! The solves the service knows, by id, and what each has said so far.
//!
//! A [`Solve`] owns its event log inside a `tokio::sync::watch` channel: the latest advisory,
//! every event in order (for `Last-Event-ID` replay and late subscribers) and, once over,
//! its `done`. Solve threads write to it (the watch sender is safe to use from any thread);
//! streams and `GET` read it and are woken on change, so a slow client never slows the solver
//! and skips to the latest advisory instead. Two rules hold here: nothing is added after
//! `done`, and `extra_fuel_kg` never rises along the log.
//!
//! Finished solves are kept for `--retain-s` and at most [`MAX_FINISHED`] of them, then
//! forgotten by [`Registry::sweep`]. This module does not start threads or tasks and does not
//! verify advisories (the sink does, before pushing).

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::{watch, Notify};

use super::metrics::{CancelCause, Metrics};
use crate::wire::{AdvisoryDto, DoneDto, DoneReason, ProgressDto, RungBoundDto};

/// Most finished solves kept, whatever `--retain-s` says: bounds memory under a flood of
/// quick solves.
pub const MAX_FINISHED: usize = 10_000;

/// An advisory as sent: its payload and the JSON of it, rendered once for every client.
#[derive(Debug)]
pub struct SentAdvisory {
    pub dto: AdvisoryDto,
    pub json: String,
}

/// One event of a solve's log.
#[derive(Debug, Clone)]
pub enum Event {
    Advisory(Arc<SentAdvisory>),
    /// `ProgressDto` JSON.
    Progress(Arc<str>),
    /// `{"message": ...}` JSON.
    Error(Arc<str>),
}

/// The end of a solve.
#[derive(Debug, Clone)]
pub struct Done {
    pub dto: DoneDto,
    pub at: Instant,
}

/// What a solve has said so far.
#[derive(Debug, Default)]
pub struct Log {
    pub events: Vec<Event>,
    pub latest: Option<Arc<SentAdvisory>>,
    pub advisories: u64,
    pub first_extra_fuel_kg: Option<f64>,
    pub done: Option<Done>,
    /// The latest discretisation bound a progress event carried.
    pub bound: Option<RungBoundDto>,
}

impl Log {
    /// The latest bound against the latest advisory: its gap as of now.
    pub fn bound_now(&self) -> Option<RungBoundDto> {
        let bound = self.bound.as_ref()?;
        Some(match &self.latest {
            Some(a) => bound.with_best(a.dto.cost_g),
            None => bound.clone(),
        })
    }

    /// Advisories with `seq` above `after`, in order.
    pub fn advisories_after(&self, after: u64) -> impl Iterator<Item = &Arc<SentAdvisory>> {
        self.events.iter().filter_map(move |e| match e {
            Event::Advisory(a) if a.dto.seq > after => Some(a),
            _ => None,
        })
    }
}

/// What became of an advisory offered to the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    /// Sent with this `seq`.
    Sent(u64),
    /// Not sent: its extra fuel is above the previous advisory's.
    Suppressed,
    /// Not sent: the solve is over.
    Closed,
}

/// One conflict being (or having been) resolved.
#[derive(Debug)]
pub struct Solve {
    pub id: String,
    /// When the request arrived: `t = 0` of the deadline and of every `elapsed_ms`.
    pub arrived: Instant,
    pub deadline: Instant,
    pub deadline_s: f64,
    /// The flag the driver polls.
    cancel: Arc<AtomicBool>,
    cancel_cause: Mutex<Option<CancelCause>>,
    cancelled: Notify,
    log: watch::Sender<Log>,
}

impl Solve {
    pub fn new(id: String, arrived: Instant, deadline_s: f64) -> Self {
        Self {
            id,
            arrived,
            deadline: arrived + Duration::from_secs_f64(deadline_s),
            deadline_s,
            cancel: Arc::new(AtomicBool::new(false)),
            cancel_cause: Mutex::new(None),
            cancelled: Notify::new(),
            log: watch::Sender::new(Log::default()),
        }
    }

    pub fn elapsed_ms(&self) -> u64 {
        u64::try_from(self.arrived.elapsed().as_millis()).unwrap_or(u64::MAX)
    }

    /// The flag to hand to the driver's budget.
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.cancel)
    }

    /// Tells the driver to stop, without a cause (the deadline passed).
    pub fn stop_driver(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Cancels a running solve; true when this call did it (for metrics and logs).
    pub fn cancel(&self, cause: CancelCause) -> bool {
        if self.is_done() {
            return false;
        }
        let Ok(mut c) = self.cancel_cause.lock() else {
            return false;
        };
        if c.is_some() {
            return false;
        }
        *c = Some(cause);
        drop(c);
        self.cancel.store(true, Ordering::Relaxed);
        self.cancelled.notify_one();
        true
    }

    pub fn cancel_cause(&self) -> Option<CancelCause> {
        self.cancel_cause.lock().ok().and_then(|c| *c)
    }

    /// Resolves once [`Solve::cancel`] has been called.
    pub async fn cancelled(&self) {
        self.cancelled.notified().await;
    }

    pub fn subscribe(&self) -> watch::Receiver<Log> {
        self.log.subscribe()
    }

    /// Reads the log (briefly: writers wait meanwhile).
    pub fn read<R>(&self, f: impl FnOnce(&Log) -> R) -> R {
        f(&self.log.borrow())
    }

    pub fn is_done(&self) -> bool {
        self.log.borrow().done.is_some()
    }

    /// Sends a verified advisory: numbers it, stamps it with the time since the request's
    /// arrival (the only `seq` and `elapsed_ms` an advisory gets: the core numbers nothing and
    /// reads no clock), renders it.
    pub fn push_advisory(&self, mut dto: AdvisoryDto, metrics: &Metrics) -> Pushed {
        let mut result = Pushed::Closed;
        self.log.send_if_modified(|log| {
            if log.done.is_some() {
                return false;
            }
            if let Some(prev) = &log.latest {
                // The driver's cost in grams never rises, but the kilograms are a float sum
                // of other roundings: hold the promise on the number the client sees.
                if dto.extra_fuel_kg > prev.dto.extra_fuel_kg {
                    result = Pushed::Suppressed;
                    return false;
                }
            }
            log.advisories += 1;
            dto.seq = log.advisories;
            dto.elapsed_ms = self.elapsed_ms();
            let Ok(json) = serde_json::to_string(&dto) else {
                log.advisories -= 1;
                return false;
            };
            if log.advisories == 1 {
                log.first_extra_fuel_kg = Some(dto.extra_fuel_kg);
                metrics
                    .first_advisory_seconds
                    .observe(self.arrived.elapsed().as_secs_f64());
            }
            let sent = Arc::new(SentAdvisory { dto, json });
            log.latest = Some(Arc::clone(&sent));
            log.events.push(Event::Advisory(sent));
            result = Pushed::Sent(log.advisories);
            true
        });
        result
    }

    /// Appends a progress event, stamped with the time since the request's arrival (this
    /// log is the one clock of the wire); false once the solve is over.
    pub fn push_progress(&self, mut dto: ProgressDto) -> bool {
        dto.elapsed_ms = self.elapsed_ms();
        let Ok(json) = serde_json::to_string(&dto) else {
            return false;
        };
        self.log.send_if_modified(|log| {
            if log.done.is_some() {
                return false;
            }
            if dto.bound.is_some() {
                log.bound = dto.bound;
            }
            log.events.push(Event::Progress(json.into()));
            true
        })
    }

    /// Appends a progress or error event; false once the solve is over.
    pub fn push_event(&self, event: Event) -> bool {
        self.log.send_if_modified(|log| {
            if log.done.is_some() {
                return false;
            }
            log.events.push(event);
            true
        })
    }

    /// Ends the solve with `reason`; returns the `done` if this call ended it. Records the
    /// per-solve metrics once.
    pub fn finish(&self, reason: DoneReason, metrics: &Metrics) -> Option<DoneDto> {
        let mut out = None;
        self.log.send_if_modified(|log| {
            if log.done.is_some() {
                return false;
            }
            let dto = DoneDto {
                reason,
                elapsed_ms: self.elapsed_ms(),
                advisories: log.advisories,
            };
            metrics.solve_done(reason);
            metrics.advisories_per_solve.observe(log.advisories as f64);
            if let (Some(first), Some(last)) = (log.first_extra_fuel_kg, &log.latest) {
                metrics
                    .fuel_saved_kg
                    .observe((first - last.dto.extra_fuel_kg).max(0.0));
            }
            log.done = Some(Done {
                dto: dto.clone(),
                at: Instant::now(),
            });
            out = Some(dto);
            true
        });
        out
    }

    /// When the solve ended, if it has.
    fn done_at(&self) -> Option<Instant> {
        self.log.borrow().done.as_ref().map(|d| d.at)
    }
}

/// Every solve by id.
#[derive(Debug)]
pub struct Registry {
    solves: Mutex<HashMap<String, Arc<Solve>>>,
    retain: Duration,
}

impl Registry {
    pub fn new(retain: Duration) -> Self {
        Self {
            solves: Mutex::new(HashMap::new()),
            retain,
        }
    }

    fn map(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Solve>>> {
        // A panic while holding this lock cannot leave the map inconsistent (every
        // operation is a single insert, lookup or retain), so poisoning is ignored.
        self.solves
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    pub fn insert(&self, solve: Arc<Solve>) {
        self.map().insert(solve.id.clone(), solve);
    }

    pub fn get(&self, id: &str) -> Option<Arc<Solve>> {
        self.map().get(id).cloned()
    }

    /// Solves not done yet.
    pub fn running(&self) -> Vec<Arc<Solve>> {
        self.map()
            .values()
            .filter(|s| !s.is_done())
            .cloned()
            .collect()
    }

    /// Time until the first running solve reaches its deadline (for `Retry-After`).
    pub fn soonest_deadline_in(&self, now: Instant) -> Option<Duration> {
        self.running()
            .iter()
            .map(|s| s.deadline.saturating_duration_since(now))
            .min()
    }

    /// Forgets solves finished more than `retain` ago, and the oldest finished ones beyond
    /// [`MAX_FINISHED`]. Returns how many were forgotten.
    pub fn sweep(&self, now: Instant) -> usize {
        let mut map = self.map();
        let before = map.len();
        map.retain(|_, s| {
            s.done_at()
                .is_none_or(|at| now.saturating_duration_since(at) < self.retain)
        });
        let mut finished: Vec<(Instant, String)> = map
            .iter()
            .filter_map(|(id, s)| s.done_at().map(|at| (at, id.clone())))
            .collect();
        if finished.len() > MAX_FINISHED {
            finished.sort();
            let excess = finished.len() - MAX_FINISHED;
            for (_, id) in finished.into_iter().take(excess) {
                map.remove(&id);
            }
        }
        before - map.len()
    }

    pub fn len(&self) -> usize {
        self.map().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::DiscretisationDto;

    fn adv(extra_fuel_kg: f64) -> AdvisoryDto {
        AdvisoryDto {
            seq: 99,
            elapsed_ms: 0,
            solver: "greedy",
            discretisation: DiscretisationDto {
                segments: 2,
                max_orders: 1,
                granularity: 1,
            },
            proven_optimal: false,
            cost_g: 0,
            total_fuel_kg: 1000.0 + extra_fuel_kg,
            extra_fuel_kg,
            min_separation_nm: Some(5.1),
            aircraft: Vec::new(),
        }
    }

    #[test]
    fn numbers_advisories_and_never_lets_fuel_rise() {
        let m = Metrics::new();
        let s = Solve::new("a".into(), Instant::now(), 1.0);
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Sent(1));
        assert_eq!(s.push_advisory(adv(10.5), &m), Pushed::Suppressed);
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Sent(2));
        assert_eq!(s.push_advisory(adv(4.0), &m), Pushed::Sent(3));
        let done = s.finish(DoneReason::Exhausted, &m).expect("first finish");
        assert_eq!(done.advisories, 3);
        assert!(
            s.finish(DoneReason::Deadline, &m).is_none(),
            "done only once"
        );
        assert_eq!(s.push_advisory(adv(1.0), &m), Pushed::Closed);
        assert!(!s.push_event(Event::Progress("{}".into())));
        s.read(|log| {
            let seqs: Vec<u64> = log.advisories_after(1).map(|a| a.dto.seq).collect();
            assert_eq!(seqs, vec![2, 3]);
            assert_eq!(
                log.done.as_ref().map(|d| d.dto.reason),
                Some(DoneReason::Exhausted)
            );
        });
        assert!(m
            .render()
            .expect("renders")
            .contains("lumberjack_solves_total{reason=\"exhausted\"} 1"));
    }

    /// The latest bound is kept from the progress events, and `GET` measures its gap
    /// against the latest advisory: capped at it, never negative.
    #[test]
    fn the_bound_is_measured_against_the_latest_advisory() {
        use lumberjack_core::anytime::{Phase, Progress, RungBound};
        use lumberjack_core::search::SearchStats;
        use lumberjack_core::trajectory::Discretisation;
        let m = Metrics::new();
        let s = Solve::new("a".into(), Instant::now(), 1.0);
        let progress = |phase, bound| Progress {
            discretisation: Discretisation::new(2, 1, 1),
            phase,
            trajectories: Vec::new(),
            stats: SearchStats::default(),
            improved: false,
            bound,
        };
        s.push_progress(ProgressDto::from(&progress(Phase::Started, None)));
        s.read(|log| assert!(log.bound_now().is_none()));
        let mut first = adv(10.0);
        first.cost_g = 1_010_000;
        s.push_advisory(first, &m);
        let bound = RungBound::new(1_004_000, 1_000_000, Some(1_010_000));
        s.push_progress(ProgressDto::from(&progress(Phase::Bounded, Some(bound))));
        // A progress without a bound leaves the last one.
        s.push_progress(ProgressDto::from(&progress(Phase::Started, None)));
        let gap = |log: &Log| log.bound_now().and_then(|b| b.gap);
        s.read(|log| assert_eq!(gap(log), Some(0.6)));
        let mut better = adv(2.0);
        better.cost_g = 1_002_000;
        s.push_advisory(better, &m);
        s.read(|log| {
            let b = log.bound_now().expect("a bound");
            assert_eq!(b.best_cost_g, Some(1_002_000));
            assert_eq!(b.lower_bound_g, 1_002_000, "capped at the best");
            assert_eq!((b.gap_g, b.gap), (Some(0), Some(0.0)));
        });
    }

    #[test]
    fn cancel_once_and_not_after_done() {
        let m = Metrics::new();
        let s = Solve::new("a".into(), Instant::now(), 1.0);
        assert!(s.cancel(CancelCause::Delete));
        assert!(!s.cancel(CancelCause::Disconnect));
        assert_eq!(s.cancel_cause(), Some(CancelCause::Delete));
        assert!(s.cancel_flag().load(Ordering::Relaxed));
        let t = Solve::new("b".into(), Instant::now(), 1.0);
        t.finish(DoneReason::Deadline, &m);
        assert!(!t.cancel(CancelCause::Delete));
    }

    #[test]
    fn sweep_forgets_finished_solves_after_retention() {
        let m = Metrics::new();
        let r = Registry::new(Duration::from_secs(10));
        let running = Arc::new(Solve::new("run".into(), Instant::now(), 5.0));
        let finished = Arc::new(Solve::new("fin".into(), Instant::now(), 5.0));
        finished.finish(DoneReason::Exhausted, &m);
        r.insert(Arc::clone(&running));
        r.insert(finished);
        assert_eq!(r.sweep(Instant::now()), 0);
        assert_eq!(r.sweep(Instant::now() + Duration::from_secs(11)), 1);
        assert!(r.get("run").is_some() && r.get("fin").is_none());
        assert_eq!(r.running().len(), 1);
        assert!(r
            .soonest_deadline_in(Instant::now())
            .is_some_and(|d| d <= Duration::from_secs(5)));
    }
}
