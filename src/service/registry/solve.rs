//! One solve ([`Solve`]) and its event log.
//!
//! A solve owns its event log inside a `tokio::sync::watch` channel: the latest advisory,
//! every event in order (for `Last-Event-ID` replay and late subscribers) and, once over,
//! its `done`. Solve threads write to it (the watch sender is safe to use from any thread);
//! streams and `GET` read it and are woken on change, so a slow client never slows the solver
//! and skips to the latest advisory instead. Two rules hold here: nothing is added after
//! `done`, and `extra_fuel_kg` never rises along the log.

use super::log::Held;
use super::policy::{replaces, verdict, Rank, Verdict};
use super::{Done, Event, Log, SentAdvisory};
use crate::wire::StreamPolicy;
use lumberjack_core::model::Plan;
use lumberjack_core::search::budget::{Charge, MemoryAccount};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use tokio::sync::{watch, Notify};

use crate::service::metrics::{CancelCause, Metrics};
use crate::wire::{AdvisoryDto, DoneDto, DoneReason, ProgressDto, WarningDto, WireTime};

/// What became of an advisory offered to the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    /// Sent with this `seq`.
    Sent(u64),
    /// Not sent: its extra fuel is above the previous advisory's.
    Suppressed,
    /// Not sent yet: it saves less than the threshold (sent before `done`), or came too
    /// soon after the last one sent (sent when the interval is over); unless a better one
    /// is sent first.
    Held,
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
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) cancel_cause: Mutex<Option<CancelCause>>,
    pub(super) cancelled: Notify,
    /// Set once the solve is handed over: its thread's pushes are refused.
    pub(super) handed_over: AtomicBool,
    pub(super) log: watch::Sender<Log>,
    /// What validation accepted with a word (set once, when the request is answered).
    pub(super) warnings: OnceLock<Vec<WarningDto>>,
    /// The solve that superseded this one (set once).
    pub(super) superseded_by: OnceLock<String>,
    /// The name of the token that created it (set once; none while the service is open).
    pub(super) owner: OnceLock<String>,
    /// Woken when a held advisory gets a time to be sent, and at `done`.
    pub(super) hold_changed: Notify,
    /// T+0 of its orders (set once, when the request is answered).
    pub(super) state_time: OnceLock<WireTime>,
    /// The account its log is counted in once it is over ([`Solve::count_log_in`]).
    pub(super) memory: OnceLock<Arc<MemoryAccount>>,
    /// What its log holds once over, in that account, until the last reader lets it go.
    pub(super) log_bytes: Mutex<Charge>,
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
            handed_over: AtomicBool::new(false),
            log: watch::Sender::new(Log::default()),
            warnings: OnceLock::new(),
            superseded_by: OnceLock::new(),
            owner: OnceLock::new(),
            hold_changed: Notify::new(),
            state_time: OnceLock::new(),
            memory: OnceLock::new(),
            log_bytes: Mutex::new(Charge::default()),
        }
    }

    /// When a new advisory replaces the last one sent ([`StreamPolicy::EVERY`] until set).
    pub fn set_policy(&self, policy: StreamPolicy) {
        self.log.send_modify(|log| log.policy = policy);
    }

    /// Records the solve that superseded this one without ending it here (a mirror: its
    /// `done` comes from the store); only the first call counts.
    /// Records the name of the token that created the solve (once).
    pub fn set_owner(&self, owner: Option<&str>) {
        if let Some(o) = owner {
            let _first = self.owner.set(o.to_string());
        }
    }

    /// The name of the token that created the solve, if one did.
    pub fn owner(&self) -> Option<&str> {
        self.owner.get().map(String::as_str)
    }

    pub fn set_superseded_by(&self, new_id: &str) {
        let _first = self.superseded_by.set(new_id.to_string());
    }

    /// The plan of the last advisory sent, as the store holds it (a mirror).
    pub fn set_best_plan(&self, plan: Option<Arc<Plan>>) {
        self.log.send_modify(|log| log.best_plan = plan);
    }

    /// Records the request's state time; only the first call counts.
    pub fn set_state_time(&self, t: WireTime) {
        let _first = self.state_time.set(t);
    }

    /// T+0 of its orders, when known here.
    pub fn state_time(&self) -> Option<WireTime> {
        self.state_time.get().copied()
    }

    /// The solve that superseded this one, if one did.
    pub fn superseded_by(&self) -> Option<&str> {
        self.superseded_by.get().map(String::as_str)
    }

    /// The plan of the last advisory sent, when this replica solved it.
    pub fn best_plan(&self) -> Option<Arc<Plan>> {
        self.read(|log| log.best_plan.clone())
    }

    /// Ends the solve because `new_id` supersedes it: the driver is told to stop, the best
    /// held advisory is sent and `done` (reason `superseded`, naming `new_id`) follows. A
    /// solve already over only records `superseded_by`. Returns the `done` if this ended it.
    pub fn supersede(&self, new_id: &str, metrics: &Metrics) -> Option<DoneDto> {
        let _first = self.superseded_by.set(new_id.to_string());
        self.stop_driver();
        self.finish(DoneReason::Superseded, metrics)
    }

    /// Records the request's warnings; only the first call counts.
    pub fn set_warnings(&self, warnings: Vec<WarningDto>) {
        let _first = self.warnings.set(warnings);
    }

    /// The request's warnings (none until set).
    pub fn warnings(&self) -> &[WarningDto] {
        self.warnings.get().map_or(&[], Vec::as_slice)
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
    /// reads no clock), renders it. An advisory that saves too little is held instead.
    pub fn push_advisory(&self, dto: AdvisoryDto, metrics: &Metrics) -> Pushed {
        self.push_planned(dto, None, metrics)
    }

    /// [`Solve::push_advisory`], keeping the advisory's plan for a superseding solve.
    pub fn push_planned(
        &self,
        dto: AdvisoryDto,
        plan: Option<Arc<Plan>>,
        metrics: &Metrics,
    ) -> Pushed {
        let mut result = Pushed::Closed;
        self.log.send_if_modified(|log| {
            if log.done.is_some() || self.is_handed_over() {
                return false;
            }
            let new = Rank::of_dto(&dto);
            let beats_held = log
                .held
                .as_ref()
                .is_none_or(|h| replaces(Rank::of_dto(&h.dto), new));
            let beats_sent = log.latest.as_ref().is_none_or(|p| replaces(p.rank(), new));
            if !beats_held || !beats_sent {
                result = Pushed::Suppressed;
                return false;
            }
            let what = log.latest.as_ref().map_or(Verdict::Send, |p| {
                verdict(&log.policy, p.rank(), new, log.last_sent_at)
            });
            let due = match what {
                Verdict::Send => {
                    log.held = None;
                    return match self.send(log, dto, plan, metrics) {
                        Some(seq) => {
                            result = Pushed::Sent(seq);
                            true
                        }
                        None => false,
                    };
                }
                Verdict::HoldUntil(at) => Some(at),
                Verdict::HoldToEnd => None,
            };
            log.held = Some(Held { dto, plan, due });
            if due.is_some() {
                self.hold_changed.notify_one();
            }
            result = Pushed::Held;
            false
        });
        result
    }

    /// When the held advisory is to be sent, if it has a time.
    pub fn release_at(&self) -> Option<Instant> {
        self.read(|log| log.held.as_ref().and_then(|h| h.due))
    }

    /// Sends the held advisory if its time has come (`now`); its seq if it did.
    pub fn release_due(&self, now: Instant, metrics: &Metrics) -> Option<u64> {
        let mut seq = None;
        self.log.send_if_modified(|log| {
            let due = log.held.as_ref().and_then(|h| h.due);
            if log.done.is_some() || self.is_handed_over() || due.is_none_or(|at| at > now) {
                return false;
            }
            let Some(held) = log.held.take() else {
                return false;
            };
            seq = self.send(log, held.dto, held.plan, metrics);
            seq.is_some()
        });
        seq
    }

    /// Resolves when a held advisory gets a time to be sent, or the solve is over (or was
    /// since the last call).
    pub async fn hold_changed(&self) {
        self.hold_changed.notified().await;
    }

    /// Numbers, stamps, renders and appends `dto`; its seq, or `None` if it cannot be
    /// rendered, or if it is too late to send: an order would be due sooner than the
    /// request's `reaction_s` after now (the freeze horizon makes that impossible unless the
    /// machine is so loaded that the stream runs over a second past its deadline; the
    /// promise holds all the same).
    fn send(
        &self,
        log: &mut Log,
        mut dto: AdvisoryDto,
        plan: Option<Arc<Plan>>,
        metrics: &Metrics,
    ) -> Option<u64> {
        let now = WireTime::now();
        if dto.too_late_to_send_at(now) {
            tracing::warn!(
                conflict_id = %self.id,
                cost_g = dto.cost_g,
                "advisory not sent: an order would be due within reaction_s of now"
            );
            return None;
        }
        dto.seq = log.advisories + 1;
        dto.elapsed_ms = self.elapsed_ms();
        dto.emitted_at = now;
        dto.alternatives = log.alternative_summaries(dto.extra_fuel_kg);
        let json = serde_json::to_string(&dto).ok()?;
        log.advisories += 1;
        if log.advisories == 1 {
            log.first_extra_fuel_kg = Some(dto.extra_fuel_kg);
            metrics
                .first_advisory_seconds
                .observe(self.arrived.elapsed().as_secs_f64());
        }
        let sent = Arc::new(SentAdvisory {
            seq: dto.seq,
            separated: dto.separated,
            extra_fuel_kg: dto.extra_fuel_kg,
            cost_g: dto.cost_g,
            proven_optimal: dto.proven_optimal,
            json,
            plan: plan.clone(),
        });
        // The plan shown: the one a controller may be giving.
        log.best_plan = plan;
        log.last_sent_at = Some(Instant::now());
        log.latest = Some(Arc::clone(&sent));
        log.events.push(Event::Advisory(sent));
        Some(log.advisories)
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

    /// Appends a progress, error or warning event; false once the solve is over.
    pub fn push_event(&self, event: Event) -> bool {
        self.log.send_if_modified(|log| {
            if log.done.is_some() || self.is_handed_over() {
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
            if log.done.is_some() || self.is_handed_over() {
                return false;
            }
            // The best found is always the last advisory before `done` (a held one is
            // still checked: after a takeover the log may hold a better one from the store).
            if let Some(held) = log.held.take() {
                let still_better = log
                    .latest
                    .as_ref()
                    .is_none_or(|p| replaces(p.rank(), Rank::of_dto(&held.dto)));
                if still_better {
                    let _sent = self.send(log, held.dto, held.plan, metrics);
                }
            }
            let dto = DoneDto {
                reason,
                elapsed_ms: self.elapsed_ms(),
                advisories: log.advisories,
                superseded_by: self.superseded_by.get().cloned(),
            };
            metrics.solve_done(reason);
            metrics.advisories_per_solve.observe(log.advisories as f64);
            if let (Some(first), Some(last)) = (log.first_extra_fuel_kg, &log.latest) {
                metrics
                    .fuel_saved_kg
                    .observe((first - last.extra_fuel_kg).max(0.0));
            }
            log.done = Some(Done {
                dto: dto.clone(),
                at: Instant::now(),
            });
            self.count_retained(log);
            out = Some(dto);
            true
        });
        // The hold timer ends with the solve.
        self.hold_changed.notify_one();
        out
    }

    /// Counts this log in `account` once the solve is over (now, if it is): a retained log,
    /// and one a reader holds after it is forgotten, take memory the solves' budget must see.
    /// While the solve runs its log is covered by the solve's reserve.
    pub fn count_log_in(&self, account: &Arc<MemoryAccount>) {
        let _first = self.memory.set(Arc::clone(account));
        self.read(|log| {
            if log.done.is_some() {
                self.count_retained(log);
            }
        });
    }

    /// Charges what `log` holds, the solve being over, to the account if one is set.
    pub(super) fn count_retained(&self, log: &Log) {
        let Some(account) = self.memory.get() else {
            return;
        };
        let mut charge = account.tally();
        charge.grow_past_limit(log.events.iter().map(|e| event_bytes(e.json())).sum());
        *lock(&self.log_bytes) = charge;
    }

    /// When the solve ended, if it has.
    pub(super) fn done_at(&self) -> Option<Instant> {
        self.log.borrow().done.as_ref().map(|d| d.at)
    }
}

/// What an event of `json` takes in a log: its text and the event around it.
fn event_bytes(json: &str) -> usize {
    json.len() + EVENT_OVERHEAD_BYTES
}

/// An event's own size beyond its JSON (the enum, the `Arc`, the log's slot), rounded up.
const EVENT_OVERHEAD_BYTES: usize = 128;

fn lock(charge: &Mutex<Charge>) -> std::sync::MutexGuard<'_, Charge> {
    // A charge is a number: a panic elsewhere cannot leave it half-written.
    charge
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::metrics::Metrics;
    use crate::service::registry::fixtures::adv;
    use crate::service::registry::*;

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
            cluster: None,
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
}
