//! The solves the service knows, by id, and what each has said so far.
//!
//! A [`Solve`] owns its event log inside a `tokio::sync::watch` channel: the latest advisory,
//! every event in order (for `Last-Event-ID` replay and late subscribers) and, once over,
//! its `done`. Solve threads write to it (the watch sender is safe to use from any thread);
//! streams and `GET` read it and are woken on change, so a slow client never slows the solver
//! and skips to the latest advisory instead. Two rules hold here: nothing is added after
//! `done`, and `extra_fuel_kg` never rises along the log.
//!
//! With a shared event store (`--event-store`), a log is also the local copy of what the store
//! holds: a solve this replica runs is *gated* ([`Gate`]): readers see an event only once the
//! store has it, so that a client never holds an advisory that another replica, taking the
//! solve over, could not replay; a solve another replica runs is *mirrored* here from the
//! store ([`Solve::apply`]), with the seq numbers the store gave it. A solve may be *handed
//! over* ([`Solve::hand_over`]): from then on its own thread can add nothing, and only the
//! store's records reach the log.
//!
//! Stability (the service's stream policy, [`StreamPolicy`]; the core pushes every
//! improvement and knows nothing of it): a controller cannot re-read a plan every half
//! second, so a new advisory replaces the last one streamed only when
//! - it is the first, or follows a best effort (safety first: a controller facing a
//!   conflict needs a separated plan now), or is proven optimal: streamed at once;
//! - or else it saves at least the *threshold*, the larger of the request's
//!   `min_improvement_kg` (default 1 kg) and `min_improvement_pct` (default 5 %) of the last
//!   streamed advisory's extra fuel, and at least `min_interval_s` (default 1 s) has passed
//!   since the last one streamed; found sooner, it is *held* and the best held is streamed
//!   when the interval is over ([`Solve::release_due`], called by a timer of the pool).
//!
//! Any other improvement is held, not sent; the held one (the best found) is sent just
//! before `done`, whatever ends the solve, so that the best found is always the last advisory
//! a client reads. Ties go to the plan shown: a candidate that saves less than the
//! threshold never replaces it while the solve runs (so an equal cost never does).
//!
//! Why these defaults: measured on the 20-aircraft Roundabout over a 20 s stream (one
//! search thread; the improvements the solve finds replayed against each policy, with their
//! timings stretched 1 to 10 times for a loaded machine), 1 kg alone streams 35 to 44
//! advisories, most of them in bursts of dozens within half a second, each a few kg better
//! out of about 1,000 kg. A 5 % threshold alone streams 9 to 11, an interval of 1 s alone 7
//! to 9, both together 5 to 7; what a controller reading the stream at a random moment sees
//! is then on average 30 kg more than the best found by then (16 kg for 5 % alone, 19 kg
//! for 1 s alone), and the last advisory is the best found whatever the policy. A 2 s
//! interval saves one more advisory for 46 kg; 2 % streams up to 8. Measured on the service
//! (`tests/it/stability.rs`): 35 advisories with 1 kg alone, 6 or 7 with the defaults.
//!
//! Finished solves are kept for `--retain-s` and at most [`MAX_FINISHED`] of them, then
//! forgotten by [`Registry::sweep`]. This module does not start threads or tasks, does not
//! verify advisories (the sink does, before pushing) and does not talk to the store.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use tokio::sync::{watch, Notify};

use super::metrics::{CancelCause, Metrics};
use crate::wire::{
    AdvisoryDto, AlternativeDto, DoneDto, DoneReason, ProgressDto, RungBoundDto, WarningDto,
    WireTime,
};
use lumberjack_core::model::PlannedOrder;

/// What a log shows its readers (streams, `GET`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gate {
    /// Everything, as soon as it is in the log: no shared store, a mirrored solve, or a
    /// store that could not be reached (the replica then serves its own streams from memory).
    Open,
    /// The first `events` events, and `done` once `done` is true: what the store holds.
    Durable { events: usize, done: bool },
}

/// Most finished solves kept, whatever `--retain-s` says: bounds memory under a flood of
/// quick solves.
pub const MAX_FINISHED: usize = 10_000;

/// An advisory as sent: the numbers the log needs and the JSON of it, rendered once for every
/// client. The JSON is opaque here: a mirrored advisory comes from the store as it was sent.
#[derive(Debug)]
pub struct SentAdvisory {
    pub seq: u64,
    /// False for a best effort.
    pub separated: bool,
    pub extra_fuel_kg: f64,
    pub cost_g: i64,
    pub proven_optimal: bool,
    pub json: String,
    /// Its orders, when this replica solved it (for a superseding solve and the store).
    pub plan: Option<Arc<Plan>>,
}

/// An advisory's orders as core data, per aircraft, for a superseding solve to carry over.
#[derive(Debug, Clone, PartialEq)]
pub struct AircraftPlan {
    pub callsign: String,
    /// Length of the aircraft's route (points before the exit) in the request it was solved
    /// for: `Direct` orders index it.
    pub route_len: usize,
    /// Seconds from the request's arrival, as solved.
    pub orders: Vec<PlannedOrder>,
}

/// The plan of an advisory: every aircraft's orders.
pub type Plan = Vec<AircraftPlan>;

/// When a new advisory replaces the one streamed: the request's stability fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamPolicy {
    /// Smallest saving, kg.
    pub min_improvement_kg: f64,
    /// Smallest saving, percent of the streamed advisory's extra fuel.
    pub min_improvement_pct: f64,
    /// Shortest time between two streamed advisories.
    pub min_interval: Duration,
}

impl StreamPolicy {
    /// Every improvement streamed at once (a log's policy until set).
    pub const EVERY: Self = Self {
        min_improvement_kg: 0.0,
        min_improvement_pct: 0.0,
        min_interval: Duration::ZERO,
    };

    /// Smallest saving over an advisory of `shown_kg` extra fuel worth streaming.
    fn threshold_kg(&self, shown_kg: f64) -> f64 {
        self.min_improvement_kg
            .max(self.min_improvement_pct / 100.0 * shown_kg.max(0.0))
    }
}

/// An advisory not sent yet: sent when `due` (if set) or before `done`, unless a better one
/// is sent first.
#[derive(Debug)]
struct Held {
    dto: AdvisoryDto,
    plan: Option<Arc<Plan>>,
    /// When it is to be sent: it saves enough but came too soon after the last one sent.
    /// `None`: it saves too little, and waits for `done` (or a better one).
    due: Option<Instant>,
}

/// What to do with an advisory that may replace the last one sent.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Verdict {
    Send,
    HoldUntil(Instant),
    HoldToEnd,
}

/// An alternative as sent (issue 24): its data, and its JSON as streamed.
#[derive(Debug, Clone, PartialEq)]
pub struct SentAlternative {
    pub dto: AlternativeDto,
    pub json: String,
}

/// One event of a solve's log.
#[derive(Debug, Clone)]
pub enum Event {
    Advisory(Arc<SentAdvisory>),
    /// An `alternative` event: the latest plan of one label.
    Alternative(Arc<SentAlternative>),
    /// `ProgressDto` JSON.
    Progress(Arc<str>),
    /// `{"message": ...}` JSON.
    Error(Arc<str>),
    /// `RefusedDto` JSON: an advisory the independent check refused, in its place.
    Warning(Arc<str>),
}

/// The end of a solve.
#[derive(Debug, Clone)]
pub struct Done {
    pub dto: DoneDto,
    pub at: Instant,
}

/// What a solve has said so far.
#[derive(Debug)]
pub struct Log {
    pub events: Vec<Event>,
    pub latest: Option<Arc<SentAdvisory>>,
    pub advisories: u64,
    pub first_extra_fuel_kg: Option<f64>,
    pub done: Option<Done>,
    pub gate: Gate,
    /// The latest discretisation bound a progress event carried.
    pub bound: Option<RungBoundDto>,
    /// When a new advisory replaces the last one sent.
    policy: StreamPolicy,
    /// The best advisory found but not sent yet.
    held: Option<Held>,
    /// When the last advisory was sent by this replica.
    last_sent_at: Option<Instant>,
    /// The plan of the last advisory sent (what a controller may be giving): this
    /// replica's, or the store's for a mirror.
    best_plan: Option<Arc<Plan>>,
    /// The latest alternative sent of each label, and how many were sent.
    alternatives: Vec<Arc<SentAlternative>>,
    alternatives_sent: u64,
}

impl Default for Log {
    fn default() -> Self {
        Self {
            events: Vec::new(),
            latest: None,
            advisories: 0,
            first_extra_fuel_kg: None,
            done: None,
            gate: Gate::Open,
            bound: None,
            policy: StreamPolicy::EVERY,
            held: None,
            last_sent_at: None,
            best_plan: None,
            alternatives: Vec::new(),
            alternatives_sent: 0,
        }
    }
}

impl Log {
    /// The latest bound against the latest advisory: its gap as of now.
    pub fn bound_now(&self) -> Option<RungBoundDto> {
        let bound = self.bound.as_ref()?;
        Some(match &self.latest {
            Some(a) => bound.with_best(a.cost_g),
            None => bound.clone(),
        })
    }

    /// The events readers may see, in order.
    pub fn visible_events(&self) -> &[Event] {
        match self.gate {
            Gate::Open => &self.events,
            Gate::Durable { events, .. } => self.events.get(..events).unwrap_or(&self.events),
        }
    }

    /// The `done` readers may see: only after every event before it.
    pub fn visible_done(&self) -> Option<&Done> {
        match self.gate {
            Gate::Open => self.done.as_ref(),
            Gate::Durable { events, done } => self
                .done
                .as_ref()
                .filter(|_| done && events >= self.events.len()),
        }
    }

    /// The best advisory readers may see.
    pub fn visible_latest(&self) -> Option<&Arc<SentAdvisory>> {
        self.visible_events().iter().rev().find_map(|e| match e {
            Event::Advisory(a) => Some(a),
            _ => None,
        })
    }

    /// The latest visible alternative of each label, for a stream that starts late.
    pub fn visible_alternatives(&self) -> Vec<&Arc<SentAlternative>> {
        let mut out: Vec<&Arc<SentAlternative>> = Vec::new();
        for e in self.visible_events().iter().rev() {
            if let Event::Alternative(a) = e {
                if out.iter().all(|o| o.dto.label != a.dto.label) {
                    out.push(a);
                }
            }
        }
        out.reverse();
        out
    }

    /// Advisories the independent check refused that readers may see (`warning` events).
    pub fn visible_refused(&self) -> usize {
        self.visible_events()
            .iter()
            .filter(|e| matches!(e, Event::Warning(_)))
            .count()
    }

    /// Visible advisories with `seq` above `after`, in order.
    pub fn advisories_after(&self, after: u64) -> impl Iterator<Item = &Arc<SentAdvisory>> {
        self.visible_events().iter().filter_map(move |e| match e {
            Event::Advisory(a) if a.seq > after => Some(a),
            _ => None,
        })
    }
}

/// One record of a solve's log as the store keeps it (and as a mirror applies it).
#[derive(Debug, Clone)]
pub enum Record {
    Event(Event),
    Done(DoneDto),
}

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
    cancel: Arc<AtomicBool>,
    cancel_cause: Mutex<Option<CancelCause>>,
    cancelled: Notify,
    /// Set once the solve is handed over: its thread's pushes are refused.
    handed_over: AtomicBool,
    log: watch::Sender<Log>,
    /// What validation accepted with a word (set once, when the request is answered).
    warnings: OnceLock<Vec<WarningDto>>,
    /// The solve that superseded this one (set once).
    superseded_by: OnceLock<String>,
    /// The name of the token that created it (set once; none while the service is open).
    owner: OnceLock<String>,
    /// Woken when a held advisory gets a time to be sent, and at `done`.
    hold_changed: Notify,
    /// T+0 of its orders (set once, when the request is answered).
    state_time: OnceLock<WireTime>,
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
            let beats_sent = log
                .latest
                .as_ref()
                .is_none_or(|p| replaces(Rank::of_sent(p), new));
            if !beats_held || !beats_sent {
                result = Pushed::Suppressed;
                return false;
            }
            let what = log.latest.as_ref().map_or(Verdict::Send, |p| {
                verdict(&log.policy, Rank::of_sent(p), new, log.last_sent_at)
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
        dto.alternatives = log
            .alternatives
            .iter()
            .map(|a| a.dto.summary(dto.extra_fuel_kg))
            .collect();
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

    /// Appends an `alternative` event when `dto` is better by its label's measure than the
    /// last one sent of its label (never worse, never the same again) and none of its orders
    /// is due within `reaction_s` of now; stamped here as advisories are, against the
    /// advisory shown. True when sent.
    pub fn push_alternative(&self, mut dto: AlternativeDto) -> bool {
        self.log.send_if_modified(|log| {
            if log.done.is_some() || self.is_handed_over() {
                return false;
            }
            let rank = dto.rank();
            let same = log
                .alternatives
                .iter()
                .position(|a| a.dto.label == dto.label);
            if same.is_some_and(|k| log.alternatives[k].dto.rank() <= rank) {
                return false;
            }
            let now = WireTime::now();
            if dto.advisory.too_late_to_send_at(now) {
                return false;
            }
            dto.alternative_seq = log.alternatives_sent + 1;
            dto.advisory.elapsed_ms = self.elapsed_ms();
            dto.advisory.emitted_at = now;
            dto.against_seq = log.latest.as_ref().map(|a| a.seq);
            dto.extra_fuel_kg = log
                .latest
                .as_ref()
                .map(|a| dto.advisory.extra_fuel_kg - a.extra_fuel_kg);
            let Ok(json) = serde_json::to_string(&dto) else {
                return false;
            };
            log.alternatives_sent += 1;
            let sent = Arc::new(SentAlternative { dto, json });
            match same {
                Some(k) => log.alternatives[k] = Arc::clone(&sent),
                None => log.alternatives.push(Arc::clone(&sent)),
            }
            log.events.push(Event::Alternative(sent));
            true
        })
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
                    .is_none_or(|p| replaces(Rank::of_sent(p), Rank::of_dto(&held.dto)));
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
            out = Some(dto);
            true
        });
        // The hold timer ends with the solve.
        self.hold_changed.notify_one();
        out
    }

    /// Readers see only what the store holds ([`Gate::Durable`]) from now on: what the log
    /// holds now, and what the store confirms next.
    pub fn hold_until_durable(&self) {
        self.log.send_modify(|log| {
            log.gate = Gate::Durable {
                events: log.events.len(),
                done: false,
            };
        });
    }

    /// The store holds the first `events` events (and `done`, when `done`). A gate that is
    /// open stays open, and a gate never hides what it showed (after an outage readers may
    /// have seen more than the store holds: the journal writes it next).
    pub fn mark_durable(&self, events: usize, done: bool) {
        self.log.send_if_modified(|log| match log.gate {
            Gate::Open => false,
            Gate::Durable {
                events: shown,
                done: done_shown,
            } => {
                log.gate = Gate::Durable {
                    events: events.max(shown),
                    done: done || done_shown,
                };
                true
            }
        });
    }

    /// Readers see nothing more than they may have seen already until the store confirms it
    /// ([`Solve::mark_durable`]): an open gate closes on what the log holds now. True if it
    /// was open (an owner whose lease may have run out stops streaming until it has heard
    /// from the store again).
    pub fn hold_what_is_shown(&self) -> bool {
        self.log.send_if_modified(|log| {
            if log.gate != Gate::Open {
                return false;
            }
            log.gate = Gate::Durable {
                events: log.events.len(),
                done: log.done.is_some(),
            };
            true
        })
    }

    /// Ends the solve here with an `error` event (`error_json`) after what readers were shown,
    /// dropping what they were not (the store never confirmed it): a replica that can no
    /// longer reach the store ends its readers' wait. None if `done` was shown already.
    pub fn abandon(&self, error_json: String) -> Option<DoneDto> {
        let (shown, done_shown) =
            self.read(|log| (log.visible_events().len(), log.visible_done().is_some()));
        if done_shown {
            return None;
        }
        self.hand_over();
        self.truncate_to(shown);
        self.apply(Record::Event(Event::Error(error_json.into())));
        self.close(DoneReason::Error)
    }

    /// Readers see everything in the log from now on (the store is out of reach).
    pub fn open_gate(&self) {
        self.log.send_if_modified(|log| {
            let closed = log.gate != Gate::Open;
            log.gate = Gate::Open;
            closed
        });
    }

    /// Stops this replica's part in the solve: the driver is told to stop and nothing it
    /// pushes is taken from now on; only [`Solve::apply`] adds to the log.
    pub fn hand_over(&self) {
        self.log
            .send_modify(|_| self.handed_over.store(true, Ordering::Relaxed));
        self.stop_driver();
    }

    /// Forgets every event from `len` on (the store never took them: another replica
    /// continues from there), so that the log is the store's again.
    pub fn truncate_to(&self, len: usize) {
        self.log.send_modify(|log| {
            log.events.truncate(len);
            log.latest = log.events.iter().rev().find_map(|e| match e {
                Event::Advisory(a) => Some(Arc::clone(a)),
                _ => None,
            });
            log.advisories = log.latest.as_ref().map_or(0, |a| a.seq);
            log.done = None;
            log.gate = Gate::Open;
        });
    }

    /// Takes the solve back after [`Solve::hand_over`] (this replica resumes it).
    pub fn take_back(&self) {
        self.log
            .send_modify(|_| self.handed_over.store(false, Ordering::Relaxed));
        // `hand_over` stopped the old driver through the flag; the new one starts clear,
        // unless the solve was cancelled meanwhile.
        if self.cancel_cause().is_none() {
            self.cancel.store(false, Ordering::Relaxed);
        }
    }

    pub fn is_handed_over(&self) -> bool {
        self.handed_over.load(Ordering::Relaxed)
    }

    /// How many events the log holds (the store's index of the next one).
    pub fn len(&self) -> usize {
        self.log.borrow().events.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// What the log holds from event `from` on, as records (with `done` last, if over).
    pub fn records_from(&self, from: usize) -> (Vec<Event>, Option<DoneDto>) {
        let log = self.log.borrow();
        let events = log.events.get(from..).unwrap_or_default().to_vec();
        (events, log.done.as_ref().map(|d| d.dto.clone()))
    }

    /// Adds a record read from the store, as it was sent (its seq, its JSON). Nothing is
    /// added after `done`.
    pub fn apply(&self, record: Record) {
        self.log.send_if_modified(|log| {
            if log.done.is_some() {
                return false;
            }
            match record {
                Record::Event(event) => {
                    if let Event::Advisory(a) = &event {
                        log.advisories = log.advisories.max(a.seq);
                        log.first_extra_fuel_kg.get_or_insert(a.extra_fuel_kg);
                        log.latest = Some(Arc::clone(a));
                    }
                    log.events.push(event);
                }
                Record::Done(dto) => {
                    if let Some(by) = &dto.superseded_by {
                        let _first = self.superseded_by.set(by.clone());
                    }
                    log.done = Some(Done {
                        dto,
                        at: Instant::now(),
                    });
                }
            }
            true
        });
        self.hold_changed.notify_one();
    }

    /// Ends the solve here without metrics (a mirror whose store is gone for good, or a
    /// solve found over when taken over): the `done` is this replica's word only.
    pub fn close(&self, reason: DoneReason) -> Option<DoneDto> {
        let dto = self.read(|log| DoneDto {
            reason,
            elapsed_ms: self.elapsed_ms(),
            advisories: log.advisories,
            superseded_by: self.superseded_by.get().cloned(),
        });
        let was_open = !self.is_done();
        self.apply(Record::Done(dto.clone()));
        was_open.then_some(dto)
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
    gated: bool,
}

impl Registry {
    pub fn new(retain: Duration) -> Self {
        Self {
            solves: Mutex::new(HashMap::new()),
            retain,
            gated: false,
        }
    }

    fn map(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Solve>>> {
        // A panic while holding this lock cannot leave the map inconsistent (every
        // operation is a single insert, lookup or retain), so poisoning is ignored.
        self.solves
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Readers of the solves this replica runs see only what the store holds (a shared
    /// store is configured).
    pub fn gated(mut self) -> Self {
        self.gated = true;
        self
    }

    pub fn insert(&self, solve: Arc<Solve>) {
        if self.gated {
            solve.hold_until_durable();
        }
        self.map().insert(solve.id.clone(), solve);
    }

    /// Inserts `solve` unless a solve of that id is known: returns the one kept, and whether
    /// it is `solve`. Not gated (a mirror of the store).
    pub fn insert_mirror(&self, solve: Arc<Solve>) -> (Arc<Solve>, bool) {
        let mut map = self.map();
        if let Some(known) = map.get(&solve.id) {
            return (Arc::clone(known), false);
        }
        map.insert(solve.id.clone(), Arc::clone(&solve));
        (solve, true)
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

/// The numbers that rank advisories in the stream.
#[derive(Debug, Clone, Copy)]
struct Rank {
    separated: bool,
    extra_fuel_kg: f64,
    cost_g: i64,
    proven_optimal: bool,
}

impl Rank {
    fn of_sent(a: &SentAdvisory) -> Self {
        Self {
            separated: a.separated,
            extra_fuel_kg: a.extra_fuel_kg,
            cost_g: a.cost_g,
            proven_optimal: a.proven_optimal,
        }
    }

    fn of_dto(a: &AdvisoryDto) -> Self {
        Self {
            separated: a.separated,
            extra_fuel_kg: a.extra_fuel_kg,
            cost_g: a.cost_g,
            proven_optimal: a.proven_optimal,
        }
    }
}

/// Whether `new` may replace `prev` in the stream. A separated advisory always replaces a
/// best effort, never the other way round; best efforts follow each other in the driver's
/// order (a larger separation kept first, then less fuel). Among separated advisories: the
/// driver's cost in grams never rises, but the kilograms are a float sum of other roundings,
/// so the promise is held on the number the client sees; and after a takeover the driver
/// starts again from the top of its ladder with the best stored advisory as incumbent, so
/// only a strictly cheaper one (or the same cost newly proven optimal) is news.
fn replaces(prev: Rank, new: Rank) -> bool {
    match (prev.separated, new.separated) {
        (true, true) => {
            let not_better = new.cost_g > prev.cost_g
                || (new.cost_g == prev.cost_g && (prev.proven_optimal || !new.proven_optimal));
            new.extra_fuel_kg <= prev.extra_fuel_kg && !not_better
        }
        (true, false) => false,
        (false, _) => true,
    }
}

/// What to do with `new`, which [`replaces`] `prev` (the last sent, at `sent_at`): send it
/// now if it follows a best effort (the first separated advisory, or a best effort that
/// loses less: safety, not fuel) or is proven optimal; else, if it saves at least the
/// policy's threshold, send it once the policy's interval since `prev` is over; else hold it
/// to the end (a tie, or nearly: the plan shown stays).
fn verdict(policy: &StreamPolicy, prev: Rank, new: Rank, sent_at: Option<Instant>) -> Verdict {
    if !prev.separated || new.proven_optimal {
        return Verdict::Send;
    }
    if prev.extra_fuel_kg - new.extra_fuel_kg < policy.threshold_kg(prev.extra_fuel_kg) {
        return Verdict::HoldToEnd;
    }
    match sent_at.map(|at| at + policy.min_interval) {
        Some(due) if due > Instant::now() => Verdict::HoldUntil(due),
        _ => Verdict::Send,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{AircraftAdvisoryDto, AssumptionsDto, DiscretisationDto, OrderDto};

    /// `adv` with one order `in_s` seconds from now.
    fn ordered(extra_fuel_kg: f64, in_s: f64) -> AdvisoryDto {
        let mut a = adv(extra_fuel_kg);
        let order = OrderDto {
            t_s: in_s,
            at: WireTime::now().plus_s(in_s),
            kind: crate::wire::OrderKindName::Speed,
            turn_direction: None,
            turn_deg: None,
            heading_deg: None,
            speed_kt: Some(440.0),
            speed_change_pct: Some(-2.0),
            waypoint: None,
            level_ft: None,
            vertical_rate_fpm: None,
            text: "AFR123 REDUCE SPEED TO MACH .76".into(),
        };
        a.aircraft.push(AircraftAdvisoryDto {
            callsign: "AFR123".into(),
            performance_model: crate::wire::PerformanceModelDto {
                source: crate::wire::ModelSourceName::Type,
                model: "A320".into(),
                fuel_model: crate::wire::FuelModelName::Tables,
                fuel_source: "openap".into(),
                mass_kg: Some(60_300.0),
                mass_source: Some(crate::wire::MassSourceName::Reference),
            },
            fuel_kg: 1000.0,
            extra_fuel_kg,
            exit_t_s: 600.0,
            orders: vec![order],
            trajectory: Vec::new(),
        });
        a
    }

    /// An advisory is stamped with its emission, and one whose order would be due sooner
    /// than `reaction_s` after it is not sent (nor when held and released by `done`).
    #[test]
    fn no_advisory_is_sent_with_an_order_due_within_the_reaction_time() {
        let m = Metrics::new();
        let s = Solve::new("r".into(), Instant::now(), 1.0);
        let before = WireTime::now();
        assert_eq!(s.push_advisory(ordered(10.0, 60.0), &m), Pushed::Sent(1));
        let emitted = s.read(|log| {
            let json = &log.latest.as_ref().expect("sent").json;
            let v: serde_json::Value = serde_json::from_str(json).expect("json");
            WireTime::parse(v["emitted_at"].as_str().expect("stamped")).expect("a time")
        });
        // Written to the millisecond, truncated.
        assert!(
            emitted >= before.plus_s(-0.001) && emitted <= WireTime::now(),
            "{emitted}"
        );
        assert_ne!(s.push_advisory(ordered(5.0, 5.0), &m), Pushed::Sent(2));
        s.set_policy(StreamPolicy {
            min_improvement_kg: 100.0,
            ..StreamPolicy::EVERY
        });
        assert_eq!(s.push_advisory(ordered(4.0, 60.0), &m), Pushed::Held);
        let late = Solve::new("l".into(), Instant::now(), 1.0);
        late.set_policy(StreamPolicy {
            min_improvement_kg: 100.0,
            ..StreamPolicy::EVERY
        });
        assert_eq!(late.push_advisory(ordered(10.0, 60.0), &m), Pushed::Sent(1));
        assert_eq!(late.push_advisory(ordered(4.0, 9.0), &m), Pushed::Held);
        let done = late.finish(DoneReason::Deadline, &m).expect("done");
        assert_eq!(done.advisories, 1, "the held one is too late by now");
        // Idealised requests (`reaction_s: null`) promise nothing of the kind.
        let idealised = Solve::new("i".into(), Instant::now(), 1.0);
        let mut now_due = ordered(10.0, 0.0);
        now_due.assumptions.reaction_s = None;
        assert_eq!(idealised.push_advisory(now_due, &m), Pushed::Sent(1));
    }

    /// The absolute threshold alone (1 kg).
    const KG_ONLY: StreamPolicy = StreamPolicy {
        min_improvement_kg: 1.0,
        ..StreamPolicy::EVERY
    };

    fn adv(extra_fuel_kg: f64) -> AdvisoryDto {
        adv_proven(extra_fuel_kg, false)
    }

    fn adv_proven(extra_fuel_kg: f64, proven_optimal: bool) -> AdvisoryDto {
        AdvisoryDto {
            seq: 99,
            elapsed_ms: 0,
            emitted_at: WireTime::now(),
            assumptions: AssumptionsDto {
                reaction_s: Some(10.0),
                execution_delay_s: 10.0,
                bank_deg: Some(25.0),
                earliest_order_s: 31.0,
                state_time: WireTime::now(),
            },
            solver: "greedy".into(),
            discretisation: DiscretisationDto {
                segments: 2,
                max_orders: 1,
                granularity: 1,
            },
            proven_optimal,
            cost_g: (extra_fuel_kg * 1000.0).round() as i64,
            total_fuel_kg: 1000.0 + extra_fuel_kg,
            extra_fuel_kg,
            min_separation_nm: Some(5.1),
            min_separation_flown_nm: Some(5.1),
            separated: true,
            losses: Vec::new(),
            aircraft: Vec::new(),
            sector: None,
            alternatives: Vec::new(),
        }
    }

    #[test]
    fn numbers_advisories_and_never_lets_fuel_rise() {
        let m = Metrics::new();
        let s = Solve::new("a".into(), Instant::now(), 1.0);
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Sent(1));
        assert_eq!(s.push_advisory(adv(10.5), &m), Pushed::Suppressed);
        // A best effort never replaces a separated advisory, and is replaced by any.
        let effort = |kg| AdvisoryDto {
            separated: false,
            ..adv(kg)
        };
        assert_eq!(s.push_advisory(effort(1.0), &m), Pushed::Suppressed);
        let under_way = Solve::new("b".into(), Instant::now(), 1.0);
        assert_eq!(under_way.push_advisory(effort(1.0), &m), Pushed::Sent(1));
        assert_eq!(under_way.push_advisory(adv(30.0), &m), Pushed::Sent(2));
        // The same cost again is no news (a resumed driver finding the incumbent again)...
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Suppressed);
        // ... unless it is now proven optimal.
        assert_eq!(s.push_advisory(adv_proven(10.0, true), &m), Pushed::Sent(2));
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
            let seqs: Vec<u64> = log.advisories_after(1).map(|a| a.seq).collect();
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

    /// Small improvements are held, not streamed; a large one, a proven optimum or the
    /// first separated one after best efforts is streamed; the latest held one (the best) is
    /// streamed just before `done`, whatever ends the solve.
    #[test]
    fn small_improvements_are_held_and_the_best_is_sent_before_done() {
        let m = Metrics::new();
        let sent_kg = |s: &Solve| -> Vec<f64> {
            s.read(|log| log.advisories_after(0).map(|a| a.extra_fuel_kg).collect())
        };
        for reason in [
            DoneReason::Deadline,
            DoneReason::Cancelled,
            DoneReason::Superseded,
        ] {
            let s = Solve::new("s".into(), Instant::now(), 1.0);
            s.set_policy(KG_ONLY);
            let effort = AdvisoryDto {
                separated: false,
                ..adv(3.0)
            };
            assert_eq!(s.push_advisory(effort, &m), Pushed::Sent(1));
            assert_eq!(
                s.push_advisory(adv(20.0), &m),
                Pushed::Sent(2),
                "first separated"
            );
            assert_eq!(s.push_advisory(adv(19.5), &m), Pushed::Held);
            // Worse than the held one: not even held.
            assert_eq!(s.push_advisory(adv(19.8), &m), Pushed::Suppressed);
            assert_eq!(
                s.push_advisory(adv(18.0), &m),
                Pushed::Sent(3),
                "2 kg saved"
            );
            assert_eq!(s.push_advisory(adv(17.6), &m), Pushed::Held);
            assert_eq!(s.push_advisory(adv(17.2), &m), Pushed::Held);
            assert_eq!(sent_kg(&s), vec![3.0, 20.0, 18.0]);
            let done = s.finish(reason, &m).expect("ends");
            assert_eq!(
                sent_kg(&s),
                vec![3.0, 20.0, 18.0, 17.2],
                "the best before done"
            );
            assert_eq!(done.advisories, 4);
        }
        // A proven optimum is sent however little it saves; nothing is held after it.
        let s = Solve::new("p".into(), Instant::now(), 1.0);
        s.set_policy(KG_ONLY);
        s.push_advisory(adv(5.0), &m);
        assert_eq!(s.push_advisory(adv(4.9), &m), Pushed::Held);
        assert_eq!(s.push_advisory(adv_proven(4.8, true), &m), Pushed::Sent(2));
        assert_eq!(
            s.finish(DoneReason::Exhausted, &m).map(|d| d.advisories),
            Some(2)
        );
    }

    /// The relative threshold: a saving under `min_improvement_pct` of the streamed extra
    /// fuel is held to the end however many kg it is; the larger threshold wins.
    #[test]
    fn a_saving_below_the_percentage_is_held_to_the_end() {
        let m = Metrics::new();
        let s = Solve::new("r".into(), Instant::now(), 1.0);
        s.set_policy(StreamPolicy {
            min_improvement_kg: 1.0,
            min_improvement_pct: 5.0,
            min_interval: Duration::ZERO,
        });
        assert_eq!(s.push_advisory(adv(100.0), &m), Pushed::Sent(1));
        assert_eq!(s.push_advisory(adv(95.5), &m), Pushed::Held, "4.5 kg < 5 %");
        assert!(s.release_at().is_none(), "held to the end, not to a time");
        assert_eq!(
            s.push_advisory(adv(95.0), &m),
            Pushed::Sent(2),
            "5 kg = 5 %"
        );
        // Near zero the kilograms rule: 5 % of 10 kg is less than 1 kg.
        assert_eq!(s.push_advisory(adv(10.0), &m), Pushed::Sent(3));
        assert_eq!(s.push_advisory(adv(9.2), &m), Pushed::Held);
        assert_eq!(s.push_advisory(adv(9.0), &m), Pushed::Sent(4));
        s.finish(DoneReason::Deadline, &m);
        assert_eq!(s.read(|log| log.advisories), 4, "nothing held at the end");
    }

    /// The interval: an improvement worth sending that comes too soon is held until the
    /// interval since the last one sent is over, then the best held is sent (by the pool's
    /// timer); a proven optimum goes out at once; the plan kept is the one sent.
    #[test]
    fn an_improvement_too_soon_is_sent_when_the_interval_is_over() {
        let m = Metrics::new();
        let s = Solve::new("i".into(), Instant::now(), 1.0);
        s.set_policy(StreamPolicy {
            min_interval: Duration::from_secs(60),
            ..KG_ONLY
        });
        let plan = |callsign: &str| {
            Some(Arc::new(vec![AircraftPlan {
                callsign: callsign.into(),
                route_len: 0,
                orders: Vec::new(),
            }]))
        };
        let push = |kg, p| s.push_planned(adv(kg), p, &m);
        assert_eq!(push(50.0, plan("A")), Pushed::Sent(1), "the first at once");
        assert_eq!(push(40.0, plan("B")), Pushed::Held);
        let due = s.release_at().expect("a time to send it");
        assert!(due > Instant::now() + Duration::from_secs(50));
        assert_eq!(
            push(39.5, plan("C")),
            Pushed::Held,
            "the best held, same time"
        );
        assert_eq!(s.release_at(), Some(due));
        assert_eq!(s.release_due(Instant::now(), &m), None, "not yet");
        assert_eq!(s.release_due(due, &m), Some(2));
        assert_eq!(s.release_due(due, &m), None, "sent once");
        assert_eq!(s.best_plan(), plan("C"), "the plan of the one sent");
        assert_eq!(
            s.read(|log| log.latest.as_ref().map(|a| a.extra_fuel_kg)),
            Some(39.5)
        );
        // A new interval from there; a proven optimum does not wait for it.
        assert_eq!(push(30.0, plan("D")), Pushed::Held);
        assert_eq!(
            s.push_planned(adv_proven(29.0, true), plan("E"), &m),
            Pushed::Sent(3)
        );
        assert!(s.release_at().is_none(), "nothing held after it");
        assert_eq!(s.best_plan(), plan("E"));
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

    #[test]
    fn a_gated_log_shows_only_what_the_store_holds() {
        let m = Metrics::new();
        let r = Registry::new(Duration::from_secs(10)).gated();
        let s = Arc::new(Solve::new("g".into(), Instant::now(), 5.0));
        r.insert(Arc::clone(&s));
        s.push_advisory(adv(10.0), &m);
        s.push_advisory(adv(9.0), &m);
        s.read(|log| {
            assert!(log.visible_events().is_empty() && log.visible_latest().is_none());
        });
        s.mark_durable(1, false);
        s.finish(DoneReason::Exhausted, &m);
        s.read(|log| {
            assert_eq!(log.visible_latest().map(|a| a.seq), Some(1));
            assert!(
                log.visible_done().is_none(),
                "done before the events it follows"
            );
        });
        s.mark_durable(2, true);
        s.read(|log| assert!(log.visible_done().is_some()));
        // An outage opens the gate for good: the replica serves from memory.
        let t = Arc::new(Solve::new("o".into(), Instant::now(), 5.0));
        r.insert(Arc::clone(&t));
        t.push_advisory(adv(3.0), &m);
        t.open_gate();
        t.mark_durable(0, false);
        t.read(|log| assert_eq!(log.visible_events().len(), 1));
    }

    #[test]
    fn a_mirror_keeps_the_stored_numbering_and_a_resumed_solve_continues_it() {
        let m = Metrics::new();
        let a = Solve::new("a".into(), Instant::now(), 5.0);
        a.push_advisory(adv(10.0), &m);
        a.push_advisory(adv(8.0), &m);
        let (events, _) = a.records_from(0);
        let b = Solve::new("a".into(), Instant::now(), 5.0);
        events.into_iter().for_each(|e| b.apply(Record::Event(e)));
        // Resumed: the incumbent is the stored best; a worse or equal one is no news.
        assert_eq!(b.push_advisory(adv(9.0), &m), Pushed::Suppressed);
        assert_eq!(b.push_advisory(adv(8.0), &m), Pushed::Suppressed);
        assert_eq!(b.push_advisory(adv(7.0), &m), Pushed::Sent(3));
        assert_eq!(b.len(), 3);
    }

    #[test]
    fn a_handed_over_solve_takes_nothing_from_its_thread() {
        let m = Metrics::new();
        let s = Solve::new("h".into(), Instant::now(), 5.0);
        s.push_advisory(adv(10.0), &m);
        s.push_advisory(adv(9.0), &m);
        s.hand_over();
        assert!(
            s.cancel_flag().load(Ordering::Relaxed),
            "the driver is told to stop"
        );
        assert_eq!(s.push_advisory(adv(1.0), &m), Pushed::Closed);
        assert!(s.finish(DoneReason::Cancelled, &m).is_none());
        // The store had only the first: the log is the store's again.
        s.truncate_to(1);
        assert_eq!(s.read(|log| (log.advisories, log.events.len())), (1, 1));
        s.take_back();
        assert!(!s.cancel_flag().load(Ordering::Relaxed));
        assert_eq!(s.push_advisory(adv(9.5), &m), Pushed::Sent(2));
        let done = s.close(DoneReason::Deadline).expect("closes");
        assert_eq!(done.advisories, 2);
        assert!(s.close(DoneReason::Deadline).is_none());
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
