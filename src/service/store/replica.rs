//! One replica's part in the shared store: what it does for the solves it runs, the solves
//! others run, and the solves whose replica died.
//!
//! - **Owned solves.** A solve admitted here is registered in the store (request and lease)
//!   before its POST is answered; a *journal* task per solve then appends what its log gains,
//!   in order, in batches, and renews the lease every [`RENEW_EVERY`] (an append with nothing
//!   to add is a renewal). Readers of the log see an event once the store holds it (the
//!   registry's gate), so that whatever a client has seen can be replayed by any replica.
//!   When the store cannot be reached the gate opens: the replica keeps serving its own
//!   streams from memory, and the journal writes the backlog once the store answers again.
//! - **Mirrors.** A `GET` here for a solve run elsewhere loads it from the store into the
//!   local registry and keeps it up to date from the store (woken by `lumberjack:events`,
//!   polled every [`MIRROR_POLL`] in case a message was missed), so that streams, `GET` and
//!   `Last-Event-ID` work exactly as for a local solve. Every advisory read from the store is
//!   checked again here ([`super::checked`]) before it is sent; one refused is a `warning`.
//! - **Takeover.** Every [`SCAN_EVERY`] the replica looks for running solves without a lease
//!   (their replica died or let go) and claims one when it has a free slot: it parses the
//!   stored request again and resumes the solve on the same log, so that seq numbers go on
//!   from the store's, the best stored advisory is the incumbent (only a strictly better one
//!   is sent) and the original deadline holds. A solve found past its deadline is just ended.
//! - **Cancel.** A `DELETE` of a solve run elsewhere sets its cancel key and publishes on
//!   `lumberjack:cancel`; the owner stops it at once (and, should the message be lost, at its
//!   next renewal).
//! - **Supersede.** A request superseding a solve, on any replica, reads the solve's plan from
//!   the store (the journal writes the plan of each advisory with it), records the new id in
//!   the store and publishes on `lumberjack:supersede`: the owner ends the solve with `done`
//!   reason `superseded` (at once, or at its next renewal should the message be lost; a
//!   replica taking an orphan over ends it so too), the `done` reaches every mirror through
//!   the store, and a `GET` anywhere shows `superseded_by`.
//! - **Hand-over.** On SIGTERM each owned solve stops its driver, writes what it has, gives
//!   its lease up and becomes a mirror here: another replica takes it over within a scan, and
//!   the streams of this replica's clients go on from the store until `done`.
//!
//! This module starts tasks and talks to the store through [`super::redis_log`] only; it
//! runs searches only through the [`Launcher`] and never writes a log but through the
//! registry's methods.

use crate::wire::{ParsedRequest, RequestError};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures_util::StreamExt;
use lumberjack_core::model::Limits;
use tokio::sync::{watch, Notify};
use tokio::task::JoinHandle;

use super::checked::{checked, read_stored, StoredCheck};
use super::redis_log::{
    Appended, Fence, Meta, RedisLog, StoreError, CANCEL_CHANNEL, EVENTS_CHANNEL, FIRST_EPOCH,
    SUPERSEDE_CHANNEL,
};
use crate::service::config::{Config, EventStore};
use crate::service::metrics::{CancelCause, Metrics};
use crate::service::pool::{Job, Launcher};
use crate::service::registry::{Event, Gate, Record, Registry, Solve};
use crate::wire::{DoneDto, DoneReason};

/// A lease lives this long unless renewed: how long a dead replica's solves wait.
pub const LEASE: Duration = Duration::from_millis(2000);
/// How often an owner renews its leases (four chances per lease).
pub const RENEW_EVERY: Duration = Duration::from_millis(500);
/// How long after sending its last confirmed append an owner may show its readers what the
/// store does not hold yet (while the store cannot be reached): less than [`LEASE`], which
/// the store counts from when it ran that append, so that nobody can have claimed the solve
/// meanwhile. Past it the owner stops streaming until the store answers again.
pub const LEASE_SAFE: Duration = Duration::from_millis(1500);
/// How often a replica looks for solves to take over.
pub const SCAN_EVERY: Duration = Duration::from_millis(250);
/// How often a replica checks that the store answers (`/readyz`).
const PING_EVERY: Duration = Duration::from_millis(250);
/// Pause between two tries of a failed write.
const RETRY_EVERY: Duration = Duration::from_millis(100);
/// A mirror polls this often besides being woken.
const MIRROR_POLL: Duration = Duration::from_secs(1);
/// After the store comes back, leases are left this long to their owners (whose renewals
/// failed too) before anyone takes a solve over.
const RECOVERY_GRACE: Duration = Duration::from_millis(4000);
/// A mirror still without `done` this long after its solve's deadline ends it here with an
/// `error` event; an owner that cannot reach the store this long after its deadline ends
/// its readers' wait so too.
pub const MIRROR_GIVE_UP: Duration = Duration::from_secs(10);
/// How long a hand-over tries to write what the solve has.
const HANDOVER_FLUSH: Duration = Duration::from_secs(2);
/// `Retry-After` of a POST refused because the store cannot be reached.
pub const STORE_RETRY_AFTER_S: u64 = 2;

/// What the journal does after an append.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Next {
    /// Wait for the log to grow (or the next renewal).
    Wait,
    /// Try the same append again after a pause.
    Retry,
    /// Append again at once, from the corrected position.
    Again,
    /// The store does not hold the solve (it restarted empty): write it back, then append.
    Restore,
    /// The journal is over.
    Stop,
}

/// Why a mirror ended its stream without the store's `done`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stall {
    /// The store cannot be reached.
    Unreachable,
    /// The store no longer holds the solve, and no replica wrote it back.
    Gone,
    /// The store holds the solve, but no replica ended it.
    Silent,
}

impl Stall {
    fn message(self) -> &'static str {
        match self {
            Self::Unreachable => {
                "the event store has been unreachable past the solve's deadline; the best advisory so far stands"
            }
            Self::Gone => {
                "the event store lost this solve and the replica running it did not write it back; the best advisory so far stands"
            }
            Self::Silent => {
                "no replica ended this solve in the event store by its deadline; the best advisory so far stands"
            }
        }
    }
}

/// A solve run here, as its journal holds it: the lease's epoch, and what it takes to write
/// the solve back should the store lose it.
#[derive(Debug)]
struct Tenure {
    epoch: u64,
    meta: Arc<Meta>,
    deadline_unix_ms: u64,
    /// The check of its request, for following the solve once it is handed over: made from
    /// the request as parsed when it was admitted or taken over, not parsed again.
    check: Arc<StoredCheck>,
}

/// A mirror's wake-up and its task.
#[derive(Debug)]
struct Mirror {
    wake: Arc<Notify>,
    task: tokio::task::AbortHandle,
}

/// The shared event store, as this replica uses it.
#[derive(Debug)]
pub struct Store {
    log: RedisLog,
    /// This replica's name in leases.
    owner: String,
    registry: Arc<Registry>,
    launcher: Arc<Launcher>,
    metrics: Arc<Metrics>,
    retain: Duration,
    deadline_max_s: f64,
    /// What the stored requests are validated under (the service's own).
    limits: Limits,
    /// Solves run here, with the switch that hands each over (its journal holds it too, so
    /// that the switch outlives any change to this map).
    owned: Mutex<HashMap<String, Arc<watch::Sender<bool>>>>,
    mirrors: Mutex<HashMap<String, Mirror>>,
    draining: AtomicBool,
    /// When the store answered again after not answering.
    recovered_at: Mutex<Option<Instant>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Every critical section is one map operation: a panic cannot leave one half done.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn unix_ms_now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

fn ms(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}

impl Store {
    /// The store `at` (connected on first use: a replica starts, unready, while the store
    /// is down).
    pub fn new(
        at: &EventStore,
        config: &Config,
        registry: Arc<Registry>,
        launcher: Arc<Launcher>,
        metrics: Arc<Metrics>,
    ) -> Self {
        let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "replica".into());
        let tag = uuid::Uuid::new_v4().simple().to_string();
        Self {
            log: RedisLog::new(at),
            owner: format!("{host}-{}", tag.get(..8).unwrap_or(&tag)),
            registry,
            launcher,
            metrics,
            retain: config.retain,
            deadline_max_s: config.deadline_max_s,
            limits: config.limits(),
            owned: Mutex::new(HashMap::new()),
            mirrors: Mutex::new(HashMap::new()),
            draining: AtomicBool::new(false),
            recovered_at: Mutex::new(None),
        }
    }

    /// Whether the store answered the last command (`/readyz`, admission).
    pub fn is_healthy(&self) -> bool {
        self.log.is_healthy()
    }

    /// Whether this replica runs `id`.
    pub fn runs_here(&self, id: &str) -> bool {
        lock(&self.owned).contains_key(id)
    }

    /// How long the store keeps a solve: to its deadline, then the retention.
    fn keep(&self, solve: &Solve) -> Duration {
        solve.deadline.saturating_duration_since(Instant::now()) + self.retain
    }

    /// Records a solve just admitted here, then journals it. On error nothing is journaled
    /// and the caller refuses the POST.
    pub async fn register(
        self: &Arc<Self>,
        solve: &Arc<Solve>,
        body: &[u8],
        check: Arc<StoredCheck>,
        request_id: &str,
        state_age_s: f64,
    ) -> Result<(), StoreError> {
        let arrived_unix_ms = unix_ms_now().saturating_sub(ms(solve.arrived.elapsed()));
        let meta = Meta {
            body: body.to_vec(),
            arrived_unix_ms,
            deadline_s: solve.deadline_s,
            request_id: request_id.to_string(),
            superseded_by: None,
            state_age_s,
            owner: solve.owner().map(str::to_string),
        };
        let deadline_unix_ms = arrived_unix_ms + ms(solve.deadline - solve.arrived);
        let fence = Fence {
            owner: &self.owner,
            epoch: FIRST_EPOCH,
        };
        let keep = self.keep(solve);
        self.log
            .register(
                &solve.id,
                &fence,
                &meta,
                deadline_unix_ms,
                LEASE,
                keep,
                false,
            )
            .await?;
        let tenure = Tenure {
            epoch: FIRST_EPOCH,
            meta: Arc::new(meta),
            deadline_unix_ms,
            check,
        };
        self.own(Arc::clone(solve), 0, tenure);
        Ok(())
    }

    fn fence<'a>(&'a self, tenure: &Tenure) -> Fence<'a> {
        Fence {
            owner: &self.owner,
            epoch: tenure.epoch,
        }
    }

    /// Starts the journal of a solve run here, whose first `durable` events the store holds.
    fn own(self: &Arc<Self>, solve: Arc<Solve>, durable: usize, tenure: Tenure) {
        let (switch, handover) = watch::channel(false);
        let switch = Arc::new(switch);
        let mut owned = lock(&self.owned);
        if self.draining.load(Ordering::Relaxed) {
            switch.send_replace(true);
        }
        owned.insert(solve.id.clone(), Arc::clone(&switch));
        tokio::spawn(Arc::clone(self).journal(solve, durable, tenure, (switch, handover)));
    }

    /// Writes a solve's log to the store as it grows, renews its lease, hands it over when
    /// told; ends with `done` written (or the solve lost to another replica). Readers see
    /// what the store does not hold yet only within [`LEASE_SAFE`] of the last confirmed
    /// append: past it, the solve's stream waits for the store.
    async fn journal(
        self: Arc<Self>,
        solve: Arc<Solve>,
        mut durable: usize,
        tenure: Tenure,
        (_switch, mut handover): (Arc<watch::Sender<bool>>, watch::Receiver<bool>),
    ) {
        let id = solve.id.clone();
        let mut rx = solve.subscribe();
        let mut renewed = Instant::now();
        // When the last append the store confirmed was sent (its lease runs from later).
        let mut confirmed = Instant::now();
        loop {
            if *handover.borrow_and_update() && self.hand_over(&solve, &mut durable, &tenure).await
            {
                break;
            }
            let (events, done) = solve.records_from(durable);
            if !events.is_empty() || done.is_some() || renewed.elapsed() >= RENEW_EVERY {
                let sent_at = Instant::now();
                let fence = self.fence(&tenure);
                let append = self.log.append(
                    &id,
                    &fence,
                    durable,
                    &events,
                    done.as_ref(),
                    LEASE,
                    self.keep(&solve),
                );
                let result = fenced(&solve, append, confirmed + LEASE_SAFE).await;
                if result.is_ok() {
                    confirmed = sent_at;
                }
                let within_lease = confirmed.elapsed() < LEASE_SAFE;
                let outcome = (done.is_some(), within_lease, result);
                match self.after_append(&solve, &mut durable, &tenure, outcome) {
                    Next::Wait => renewed = Instant::now(),
                    Next::Retry => {
                        tokio::time::sleep(RETRY_EVERY).await;
                        continue;
                    }
                    Next::Again => continue,
                    Next::Restore => {
                        if self.restore(&solve, &tenure, &mut durable).await {
                            continue;
                        }
                        break;
                    }
                    Next::Stop => break,
                }
            }
            let overdue = tokio::time::Instant::from_std(confirmed + LEASE_SAFE);
            let open = solve.read(|log| log.gate) == Gate::Open;
            tokio::select! {
                changed = rx.changed() => if changed.is_err() { break },
                _ = handover.changed() => {}
                () = tokio::time::sleep(RENEW_EVERY) => {}
                () = tokio::time::sleep_until(overdue), if open => stop_showing(&solve),
            }
        }
        lock(&self.owned).remove(&id);
    }

    /// Writes back a solve the store lost (it restarted empty) from this replica's copy: its
    /// request and lease, then (the journal's next append) its whole log. False when the
    /// journal is over (the solve's time in the store is over anyway).
    async fn restore(&self, solve: &Arc<Solve>, tenure: &Tenure, durable: &mut usize) -> bool {
        if Instant::now() > solve.deadline + self.retain {
            return false;
        }
        let fence = self.fence(tenure);
        let keep = self.keep(solve);
        let written = self
            .log
            .register(
                &solve.id,
                &fence,
                &tenure.meta,
                tenure.deadline_unix_ms,
                LEASE,
                keep,
                true,
            )
            .await;
        match written {
            Ok(true) => {
                tracing::warn!(conflict_id = %solve.id, events = solve.len(),
                    "the event store lost this solve; writing it back");
                *durable = 0;
            }
            // Written back by someone else meanwhile: the next append says where it stands.
            Ok(false) => {}
            Err(_) => tokio::time::sleep(RETRY_EVERY).await,
        }
        true
    }

    /// What an append's result means for the journal: the store's count, a cancel asked
    /// for elsewhere, an outage (serve from memory within the lease, and retry), a store
    /// that lost entries or the whole solve (write them again), a lease lost (follow the new
    /// owner).
    fn after_append(
        self: &Arc<Self>,
        solve: &Arc<Solve>,
        durable: &mut usize,
        tenure: &Tenure,
        (sent_done, within_lease, result): (bool, bool, Result<Appended, StoreError>),
    ) -> Next {
        let id = &solve.id;
        match result {
            Ok(a) => {
                *durable = if sent_done {
                    a.entries.saturating_sub(1)
                } else {
                    a.entries
                };
                // Heard from the store: readers see what it holds from now on.
                solve.hold_what_is_shown();
                solve.mark_durable(*durable, sent_done);
                if let Some(new_id) = &a.superseded_by {
                    self.supersede_here(solve, new_id);
                }
                if a.cancel_requested && solve.cancel(CancelCause::Delete) {
                    self.metrics.cancelled(CancelCause::Delete);
                    tracing::info!(conflict_id = %id, "solve cancelled through the store");
                }
                if sent_done {
                    Next::Stop
                } else {
                    Next::Wait
                }
            }
            Err(StoreError::Unreachable(e)) => self.unreachable(solve, within_lease, &e),
            Err(StoreError::Lost { held }) => {
                // The store restarted without some of its data: write it again from memory.
                tracing::warn!(conflict_id = %id, held, durable = *durable,
                    "event store lost entries; writing them again");
                *durable = held;
                Next::Again
            }
            Err(StoreError::Gone) => Next::Restore,
            Err(StoreError::LeaseLost) => {
                tracing::warn!(conflict_id = %id, "lease taken by another replica; following it");
                solve.hand_over();
                solve.truncate_to(*durable);
                self.follow(Arc::clone(solve), Arc::clone(&tenure.check));
                Next::Stop
            }
            Err(e) => {
                tracing::error!(conflict_id = %id, error = %e, "solve no longer journaled");
                solve.abandon(error_json(&format!(
                    "the event store refused this solve: {e}"
                )));
                Next::Stop
            }
        }
    }

    /// The store did not answer an append: within the lease, readers are shown the log from
    /// memory; past it they wait for the store, and past the deadline and
    /// [`MIRROR_GIVE_UP`] their streams end with an `error` event.
    fn unreachable(&self, solve: &Arc<Solve>, within_lease: bool, e: &str) -> Next {
        let id = &solve.id;
        if within_lease {
            if solve.read(|log| log.gate) != Gate::Open {
                tracing::warn!(conflict_id = %id, error = %e,
                    "event store unreachable: serving this solve from memory within its lease");
            }
            solve.open_gate();
        } else {
            stop_showing(solve);
        }
        if Instant::now() > solve.deadline + MIRROR_GIVE_UP && !within_lease {
            if solve
                .abandon(error_json(Stall::Unreachable.message()))
                .is_some()
            {
                tracing::error!(conflict_id = %id, error = %e,
                    "event store unreachable past the deadline; streams ended with an error");
            }
            return Next::Stop;
        }
        Next::Retry
    }

    /// Stops running `solve` here: the driver stops, the store gets what the log has, the
    /// lease is given up and the solve is mirrored from then on. False (nothing done) when
    /// the solve is over already: its `done` is then written as usual.
    async fn hand_over(
        self: &Arc<Self>,
        solve: &Arc<Solve>,
        durable: &mut usize,
        tenure: &Tenure,
    ) -> bool {
        if solve.is_done() {
            return false;
        }
        solve.hand_over();
        if solve.is_done() {
            // It ended between the look and the hand-over: write its `done` instead.
            solve.take_back();
            return false;
        }
        let until = Instant::now() + HANDOVER_FLUSH;
        loop {
            let (events, _) = solve.records_from(*durable);
            if events.is_empty() {
                break;
            }
            let keep = self.keep(solve);
            match self
                .log
                .append(
                    &solve.id,
                    &self.fence(tenure),
                    *durable,
                    &events,
                    None,
                    LEASE,
                    keep,
                )
                .await
            {
                Ok(a) => *durable = a.entries,
                Err(StoreError::Unreachable(_)) if Instant::now() < until => {
                    tokio::time::sleep(RETRY_EVERY).await;
                }
                Err(_) => break,
            }
        }
        if let Err(e) = self.log.release(&solve.id, &self.owner).await {
            tracing::warn!(conflict_id = %solve.id, error = %e, "lease not released; it expires");
        }
        solve.truncate_to(*durable);
        tracing::info!(conflict_id = %solve.id, events = *durable, "solve handed over");
        self.follow(Arc::clone(solve), Arc::clone(&tenure.check));
        true
    }

    /// Hands every solve run here over (SIGTERM), and takes none over from now on.
    pub fn hand_over_all(&self) {
        self.draining.store(true, Ordering::Relaxed);
        for switch in lock(&self.owned).values() {
            switch.send_replace(true);
        }
    }

    /// The request the store keeps as `meta`, read here.
    fn read(&self, meta: &Meta) -> Result<ParsedRequest, RequestError> {
        read_stored(meta, self.deadline_max_s, &self.limits)
    }

    /// The independent check of what the store holds of the solve whose request is `meta`.
    fn check_of(&self, meta: &Meta) -> Arc<StoredCheck> {
        Arc::new(StoredCheck::of(&self.read(meta)))
    }

    /// `records` of `solve` read from the store, checked, applied to its log.
    async fn apply_checked(&self, solve: &Solve, check: &Arc<StoredCheck>, records: Vec<Record>) {
        let records = checked(
            Arc::clone(check),
            solve.id.clone(),
            records,
            solve.elapsed_ms(),
            Arc::clone(&self.metrics),
        )
        .await;
        records.into_iter().for_each(|r| solve.apply(r));
    }

    /// Keeps `solve` up to date from the store until its `done`, each advisory checked.
    fn follow(self: &Arc<Self>, solve: Arc<Solve>, check: Arc<StoredCheck>) {
        let wake = Arc::new(Notify::new());
        let mut mirrors = lock(&self.mirrors);
        let id = solve.id.clone();
        let task = tokio::spawn(Arc::clone(self).mirror(solve, Arc::clone(&wake), check));
        mirrors.insert(
            id,
            Mirror {
                wake,
                task: task.abort_handle(),
            },
        );
    }

    /// Applies the store's records of `solve` as they come, until its `done`; a solve still
    /// without one [`MIRROR_GIVE_UP`] after its deadline is ended here with an `error` event
    /// saying why, so that no reader waits forever.
    async fn mirror(
        self: Arc<Self>,
        solve: Arc<Solve>,
        wake: Arc<Notify>,
        check: Arc<StoredCheck>,
    ) {
        while !solve.is_done() {
            let stall = match self.log.read_from(&solve.id, solve.len()).await {
                Ok(records) => {
                    self.apply_checked(&solve, &check, records).await;
                    None
                }
                Err(_) => Some(Stall::Unreachable),
            };
            if solve.is_done() {
                break;
            }
            if Instant::now() > solve.deadline + MIRROR_GIVE_UP {
                let stall = match stall {
                    Some(s) => s,
                    None => match self.log.meta(&solve.id).await {
                        Ok(Some(_)) => Stall::Silent,
                        Ok(None) => Stall::Gone,
                        Err(_) => Stall::Unreachable,
                    },
                };
                tracing::error!(conflict_id = %solve.id, ?stall,
                    "no done from the event store past the deadline; stream ended");
                solve.apply(Record::Event(Event::Error(
                    error_json(stall.message()).into(),
                )));
                solve.close(DoneReason::Error);
                break;
            }
            tokio::select! {
                () = wake.notified() => {}
                () = tokio::time::sleep(MIRROR_POLL) => {}
            }
        }
        lock(&self.mirrors).remove(&solve.id);
    }

    /// Stops mirroring `id` (this replica takes it over).
    fn stop_mirror(&self, id: &str) {
        if let Some(m) = lock(&self.mirrors).remove(id) {
            m.task.abort();
        }
    }

    /// A local solve from the store's record of its request (no events yet).
    fn solve_of(id: &str, meta: &Meta) -> Solve {
        let age = Duration::from_millis(unix_ms_now().saturating_sub(meta.arrived_unix_ms));
        let now = Instant::now();
        let arrived = now.checked_sub(age).unwrap_or(now);
        let solve = Solve::new(id.to_string(), arrived, meta.deadline_s);
        solve.set_owner(meta.owner.as_deref());
        solve
    }

    /// The solve `id`, from the registry or else from the store (then mirrored here).
    pub async fn find(self: &Arc<Self>, id: &str) -> Result<Option<Arc<Solve>>, StoreError> {
        if let Some(s) = self.registry.get(id) {
            return Ok(Some(s));
        }
        let Some(meta) = self.log.meta(id).await? else {
            return Ok(None);
        };
        let solve = Arc::new(Self::solve_of(id, &meta));
        if let Some(new_id) = &meta.superseded_by {
            solve.set_superseded_by(new_id);
        }
        let check = self.check_of(&meta);
        let records = self.log.read_from(id, 0).await?;
        self.apply_checked(&solve, &check, records).await;
        // Inserted whole, so that no reader ever starts on a half-loaded log.
        let (kept, inserted) = self.registry.insert_mirror(solve);
        if inserted && !kept.is_done() {
            self.follow(Arc::clone(&kept), check);
        }
        Ok(Some(kept))
    }

    /// Whose `id` is as the store records it (the name of the token that created it): None
    /// if the store does not know `id`.
    pub async fn owner_of(&self, id: &str) -> Result<Option<Option<String>>, StoreError> {
        Ok(self.log.meta(id).await?.map(|m| m.owner))
    }

    /// The solve `id` for a request that supersedes it: [`Store::find`], with the plan of its
    /// last advisory as the store holds it when another replica runs it (this replica's own
    /// plan is the freshest when it runs it).
    pub async fn find_superseded(
        self: &Arc<Self>,
        id: &str,
    ) -> Result<Option<Arc<Solve>>, StoreError> {
        let Some(solve) = self.find(id).await? else {
            return Ok(None);
        };
        if !self.runs_here(id) && solve.best_plan().is_none() {
            let plan = self.log.plan(id).await?;
            tracing::info!(
                conflict_id = %id,
                aircraft = plan.as_ref().map_or(0, Vec::len),
                "superseded plan read from the event store"
            );
            solve.set_best_plan(plan.map(Arc::new));
        }
        Ok(Some(solve))
    }

    /// Ends `old` because `new_id` supersedes it, wherever it runs: recorded in the store
    /// (which tells its owner), and ended here if it runs here. A mirror only records the
    /// new id: its `done` comes from the store. Returns the `done` if this call ended it.
    pub async fn supersede(&self, old: &Solve, new_id: &str, metrics: &Metrics) -> Option<DoneDto> {
        if let Err(e) = self.log.supersede(&old.id, new_id).await {
            tracing::warn!(conflict_id = %old.id, superseded_by = %new_id, error = %e,
                "supersede not recorded in the event store");
        }
        if self.runs_here(&old.id) {
            old.supersede(new_id, metrics)
        } else {
            old.set_superseded_by(new_id);
            None
        }
    }

    /// Ends a solve run here because `new_id` superseded it (told through the store).
    fn supersede_here(&self, solve: &Solve, new_id: &str) {
        if let Some(done) = solve.supersede(new_id, &self.metrics) {
            tracing::info!(conflict_id = %solve.id, superseded_by = %new_id,
                advisories = done.advisories, "solve done: superseded through the store");
        }
    }

    /// Asks whoever runs `id` to stop it; false when the store does not know `id`.
    pub async fn cancel(&self, id: &str) -> Result<bool, StoreError> {
        let keep = Duration::from_secs_f64(self.deadline_max_s) + self.retain;
        self.log.cancel(id, keep).await
    }

    /// Starts the replica's background tasks: the health check, the subscription, the scan.
    pub fn start(self: &Arc<Self>) -> Vec<JoinHandle<()>> {
        vec![
            tokio::spawn(Arc::clone(self).watch_health()),
            tokio::spawn(Arc::clone(self).listen()),
            tokio::spawn(Arc::clone(self).scan()),
        ]
    }

    async fn watch_health(self: Arc<Self>) {
        let mut was_ok = None;
        loop {
            let ping = self.log.ping().await;
            let ok = ping.is_ok();
            if was_ok != Some(ok) {
                match ping {
                    Ok(()) => {
                        *lock(&self.recovered_at) = Some(Instant::now());
                        tracing::info!("event store reachable");
                    }
                    // Why (refused, timed out, WRONGPASS, NOPERM): what an operator needs first.
                    Err(e) => tracing::warn!(error = %e,
                        "event store unreachable: not ready, new solves refused"),
                }
                was_ok = Some(ok);
            }
            tokio::time::sleep(PING_EVERY).await;
        }
    }

    /// Wakes mirrors when their log grows; stops owned solves cancelled elsewhere.
    async fn listen(self: Arc<Self>) {
        loop {
            if let Ok(ps) = self.log.subscribe().await {
                // Messages sent while not subscribed are lost: every mirror looks again.
                for m in lock(&self.mirrors).values() {
                    m.wake.notify_one();
                }
                let mut messages = ps.into_on_message();
                while let Some(msg) = messages.next().await {
                    let Ok(id) = msg.get_payload::<String>() else {
                        continue;
                    };
                    match msg.get_channel_name() {
                        EVENTS_CHANNEL => {
                            if let Some(m) = lock(&self.mirrors).get(&id) {
                                m.wake.notify_one();
                            }
                        }
                        CANCEL_CHANNEL if self.runs_here(&id) => self.cancel_here(&id),
                        SUPERSEDE_CHANNEL => {
                            let Some((old_id, new_id)) = id.split_once(' ') else {
                                continue;
                            };
                            if let Some(old) =
                                self.registry.get(old_id).filter(|_| self.runs_here(old_id))
                            {
                                self.supersede_here(&old, new_id);
                            }
                        }
                        _ => {}
                    }
                }
                tracing::warn!("event store subscription lost");
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }

    fn cancel_here(&self, id: &str) {
        if let Some(solve) = self.registry.get(id) {
            if solve.cancel(CancelCause::Delete) {
                self.metrics.cancelled(CancelCause::Delete);
                tracing::info!(conflict_id = %id, "solve cancelled by a delete on another replica");
            }
        }
    }

    /// Looks for solves without a lease and takes them over.
    async fn scan(self: Arc<Self>) {
        loop {
            tokio::time::sleep(SCAN_EVERY).await;
            let settling = lock(&self.recovered_at).is_none_or(|at| at.elapsed() < RECOVERY_GRACE);
            if self.draining.load(Ordering::Relaxed) || !self.is_healthy() || settling {
                continue;
            }
            let Ok(running) = self.log.running().await else {
                continue;
            };
            let now_ms = unix_ms_now() as f64;
            for (id, deadline_ms) in running {
                let overdue = deadline_ms <= now_ms;
                if self.runs_here(&id) || (!overdue && self.launcher.free_slots() == 0) {
                    continue;
                }
                if let Ok(Some(epoch)) = self.log.claim(&id, &self.owner, LEASE).await {
                    if let Err(e) = self.take_over(&id, epoch).await {
                        tracing::warn!(conflict_id = %id, error = %e, "takeover failed");
                        let _ = self.log.release(&id, &self.owner).await;
                    }
                }
            }
        }
    }

    /// Resumes `id`, whose lease this replica has just claimed with `epoch`.
    async fn take_over(self: &Arc<Self>, id: &str, epoch: u64) -> anyhow::Result<()> {
        let meta = self.log.meta(id).await?.ok_or(StoreError::Gone)?;
        // Read once: for the check of what is stored and for the search resumed.
        let read = self.read(&meta);
        let check = Arc::new(StoredCheck::of(&read));
        let tenure = Tenure {
            epoch,
            deadline_unix_ms: meta.arrived_unix_ms
                + ms(Duration::try_from_secs_f64(meta.deadline_s).unwrap_or_default()),
            meta: Arc::new(meta.clone()),
            check: Arc::clone(&check),
        };
        let solve = match self.registry.get(id) {
            Some(s) => {
                self.stop_mirror(id);
                s
            }
            None => {
                // Filled before it is inserted: a reader never starts on a half-loaded log.
                let fresh = Arc::new(Self::solve_of(id, &meta));
                let records = self.log.read_from(id, 0).await?;
                self.apply_checked(&fresh, &check, records).await;
                self.registry.insert_mirror(fresh).0
            }
        };
        let records = self.log.read_from(id, solve.len()).await?;
        self.apply_checked(&solve, &check, records).await;
        let stored = solve.len();
        solve.take_back();
        solve.hold_until_durable();
        if solve.is_done() {
            // Over already: the journal only drops the lease and the running entry.
            self.own(solve, stored, tenure);
            return Ok(());
        }
        if let Some(new_id) = &meta.superseded_by {
            self.supersede_here(&solve, new_id);
        } else if solve.cancel_cause().is_some() {
            solve.finish(DoneReason::Cancelled, &self.metrics);
        } else if Instant::now() >= solve.deadline {
            solve.finish(DoneReason::Deadline, &self.metrics);
        } else if let Err(e) = self.resume(&solve, &meta, read) {
            solve.hand_over();
            solve.open_gate();
            self.follow(Arc::clone(&solve), check);
            return Err(e);
        }
        tracing::info!(conflict_id = %id, events = stored, epoch, "solve taken over");
        self.own(solve, stored, tenure);
        Ok(())
    }

    /// Starts the stored request again on `solve`'s log.
    fn resume(
        &self,
        solve: &Arc<Solve>,
        meta: &Meta,
        read: Result<ParsedRequest, RequestError>,
    ) -> anyhow::Result<()> {
        let parsed = match read {
            Ok(parsed) => parsed,
            Err(e) => {
                // Another version of the service accepted it; this one cannot run it.
                let json = serde_json::json!({ "message": format!("cannot resume: {e}") });
                solve.push_event(Event::Error(json.to_string().into()));
                solve.finish(DoneReason::Error, &self.metrics);
                return Ok(());
            }
        };
        let job = Job {
            parsed,
            arrived: solve.arrived,
            request_id: meta.request_id.clone(),
        };
        Ok(self.launcher.resume(job, solve)?)
    }
}

/// An `error` event's JSON.
fn error_json(message: &str) -> String {
    serde_json::json!({ "message": message }).to_string()
}

/// Stops showing readers what the store does not hold (the lease may have run out).
fn stop_showing(solve: &Solve) {
    if solve.hold_what_is_shown() {
        tracing::warn!(conflict_id = %solve.id,
            "lease overdue: streams wait for the event store");
    }
}

/// `append`, and readers stopped from seeing what the store does not hold should it not
/// answer by `overdue`.
async fn fenced(
    solve: &Solve,
    append: impl std::future::Future<Output = Result<Appended, StoreError>>,
    overdue: Instant,
) -> Result<Appended, StoreError> {
    tokio::pin!(append);
    tokio::select! {
        r = &mut append => return r,
        () = tokio::time::sleep_until(tokio::time::Instant::from_std(overdue)) => stop_showing(solve),
    }
    append.await
}
