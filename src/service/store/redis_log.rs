//! The store's side of a solve, in Redis: the commands and Lua scripts, and how a log's
//! records are written as stream entries and read back. Nothing here knows what a replica
//! does with them (that is [`super::replica`]).
//!
//! Keys of one solve (all expire `--retain-s` after its deadline):
//! - `lumberjack:{ID}:meta`, a hash: the request body as received (opaque bytes, parsed again
//!   by whoever takes the solve over), its arrival (Unix ms), its deadline (s), its request id;
//!   the plan of the last advisory written (`plan`, JSON: what a superseding request carries
//!   over, on whichever replica it arrives) and, once superseded, the new id
//!   (`superseded_by`);
//! - `lumberjack:{ID}:events`, a stream: entry `N-0` is event `N - 1` of the log, with the
//!   fields `k` (kind), `s` (advisory seq), `f` (extra fuel, kg), `c` (cost, g), `o` (proven
//!   optimal) and `d` (the event's JSON, opaque); the last entry of a finished solve is its
//!   `done`;
//! - `lumberjack:{ID}:lease`, the replica running it, with a time-to-live renewed while it
//!   runs, and the meta's `epoch`: 1 at registration, one more at every claim;
//!   `lumberjack:{ID}:cancel`, set by a `DELETE` anywhere.
//!
//! and `lumberjack:running`, a sorted set of the solves not done yet by deadline (Unix ms),
//! which every replica scans for expired leases. Appends are fenced by the lease and its epoch
//! inside one script: a replica that lost its lease (even one that was frozen past it and
//! finds it free again) cannot write a single entry, and an append repeated after a lost
//! answer writes nothing twice. Each append publishes the solve's id on
//! `lumberjack:events`, each cancel on `lumberjack:cancel`, each supersede `OLD NEW` on
//! `lumberjack:supersede` (and an append answers whether its solve was superseded, should the
//! message be lost).
//!
//! One Redis (a primary, with replicas or Sentinel if wanted), not Redis Cluster: the
//! scripts touch `lumberjack:running` with the keys of a solve.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use redis::aio::{ConnectionManager, ConnectionManagerConfig, PubSub};
use redis::streams::{StreamId, StreamRangeReply};
use redis::Script;

use lumberjack_core::model::{PlannedKind, PlannedOrder};
use serde::{Deserialize, Serialize};

use crate::service::config::EventStore;
use crate::service::registry::{Event, Record, SentAdvisory, SentAlternative};
use crate::wire::{DoneDto, DoneReason};
use lumberjack_core::model::{AircraftPlan, Plan};

/// Channel of "a solve's log grew" (payload: the id).
pub const EVENTS_CHANNEL: &str = "lumberjack:events";
/// Channel of "a solve was cancelled" (payload: the id).
pub const CANCEL_CHANNEL: &str = "lumberjack:cancel";
/// Channel of "a solve was superseded" (payload: `OLD NEW`, the two ids).
pub const SUPERSEDE_CHANNEL: &str = "lumberjack:supersede";
const RUNNING: &str = "lumberjack:running";

/// Longest wait for one command: past it the store counts as unreachable.
const COMMAND_TIMEOUT: Duration = Duration::from_millis(1000);

/// Why a store operation failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("the event store is unreachable: {0}")]
    Unreachable(String),
    /// Another replica holds the solve's lease.
    #[error("the lease is held by another replica")]
    LeaseLost,
    /// The solve is not in the store (never was, or expired).
    #[error("the solve is not in the store")]
    Gone,
    /// The store holds fewer entries than this replica wrote: it lost data.
    #[error("the store lost entries of this solve (it holds {held})")]
    Lost { held: usize },
    #[error("the store holds an unreadable entry: {0}")]
    Corrupt(String),
}

impl From<redis::RedisError> for StoreError {
    fn from(e: redis::RedisError) -> Self {
        Self::Unreachable(e.to_string())
    }
}

/// What an append left in the store.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Appended {
    /// Entries of the solve's stream.
    pub entries: usize,
    /// A `DELETE` asked for the solve to stop.
    pub cancel_requested: bool,
    /// A request superseded the solve: its id.
    pub superseded_by: Option<String>,
}

/// What the store keeps of a solve's request.
#[derive(Debug, Clone)]
pub struct Meta {
    pub body: Vec<u8>,
    pub arrived_unix_ms: u64,
    pub deadline_s: f64,
    pub request_id: String,
    /// The request that superseded the solve, if one did.
    pub superseded_by: Option<String>,
    /// How old the request's picture was when it arrived, s: its freeze horizon moves with
    /// it, so that a replica reading the request again builds the same conflict.
    pub state_age_s: f64,
    /// The name of the token that created it (none while the service was open).
    pub owner: Option<String>,
}

/// A lease as its holder writes under it: the replica's name and the epoch its claim got.
/// An append under an epoch the store has gone past is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fence<'a> {
    pub owner: &'a str,
    pub epoch: u64,
}

/// The epoch of a solve's first lease (its registration); every claim adds one.
pub const FIRST_EPOCH: u64 = 1;

/// Keys of one solve.
struct Keys {
    meta: String,
    events: String,
    lease: String,
    cancel: String,
}

impl Keys {
    fn of(id: &str) -> Self {
        Self {
            meta: format!("lumberjack:{{{id}}}:meta"),
            events: format!("lumberjack:{{{id}}}:events"),
            lease: format!("lumberjack:{{{id}}}:lease"),
            cancel: format!("lumberjack:{{{id}}}:cancel"),
        }
    }
}

/// KEYS: lease, meta, running. ARGV: owner, lease ms, keep ms, id, deadline (Unix ms), body,
/// arrival (Unix ms), deadline (s), request id, epoch, 1 to restore (only if the store does
/// not hold the solve: a store that restarted empty), the picture's age at arrival (s), the
/// name of the token that created it (empty: none). 1 if written.
const REGISTER: &str = r"
if ARGV[11] == '1' and redis.call('EXISTS', KEYS[2]) == 1 then return 0 end
redis.call('HSET', KEYS[2], 'body', ARGV[6], 'arrived_ms', ARGV[7], 'deadline_s', ARGV[8],
           'request_id', ARGV[9], 'epoch', ARGV[10], 'age_s', ARGV[12], 'owner', ARGV[13])
redis.call('PEXPIRE', KEYS[2], ARGV[3])
redis.call('SET', KEYS[1], ARGV[1], 'PX', ARGV[2])
redis.call('ZADD', KEYS[3], ARGV[5], ARGV[4])
return 1
";

/// KEYS: lease, events, meta, running, cancel. ARGV: owner, lease ms, index of the first
/// event given, keep ms, id, 1 if the last event given is `done`, the plan of the last
/// advisory given (JSON, empty if none), the epoch of the writer's lease, then 6 fields per
/// event.
/// Returns {code, entries, cancel, superseded_by}: code 0 ok, -1 lease lost (held by another
/// replica, or claimed since: the epoch grew), -2 entries lost, -3 gone; superseded_by empty
/// if not.
const APPEND: &str = r"
if redis.call('EXISTS', KEYS[3]) == 0 then return {-3, 0, 0, ''} end
local lease = redis.call('GET', KEYS[1])
if lease and lease ~= ARGV[1] then return {-1, 0, 0, ''} end
if redis.call('HGET', KEYS[3], 'epoch') ~= ARGV[8] then return {-1, 0, 0, ''} end
local n = redis.call('XLEN', KEYS[2])
local start = tonumber(ARGV[3])
local count = (#ARGV - 8) / 6
if n < start then return {-2, n, 0, ''} end
if n > start + count then return {-1, n, 0, ''} end
if ARGV[7] ~= '' then redis.call('HSET', KEYS[3], 'plan', ARGV[7]) end
for i = 0, count - 1 do
  local idx = start + i
  if idx >= n then
    local b = 9 + 6 * i
    redis.call('XADD', KEYS[2], (idx + 1) .. '-0', 'k', ARGV[b], 's', ARGV[b + 1],
               'f', ARGV[b + 2], 'c', ARGV[b + 3], 'o', ARGV[b + 4], 'd', ARGV[b + 5])
    n = idx + 1
  end
end
redis.call('PEXPIRE', KEYS[2], ARGV[4])
redis.call('PEXPIRE', KEYS[3], ARGV[4])
if ARGV[6] == '1' then
  redis.call('DEL', KEYS[1])
  redis.call('ZREM', KEYS[4], ARGV[5])
else
  redis.call('SET', KEYS[1], ARGV[1], 'PX', ARGV[2])
end
if count > 0 then redis.call('PUBLISH', 'lumberjack:events', ARGV[5]) end
local by = redis.call('HGET', KEYS[3], 'superseded_by') or ''
return {0, n, redis.call('EXISTS', KEYS[5]), by}
";

/// KEYS: lease, meta, running. ARGV: owner, lease ms, id. The lease's new epoch if it is
/// ours now (the epoch grows at every claim, so that the replica that held it before can
/// append nothing more), 0 if not: only for a solve still running (its `done` leaves the
/// set, with its lease, in one append).
const CLAIM: &str = r"
if redis.call('EXISTS', KEYS[2]) == 0 then
  redis.call('ZREM', KEYS[3], ARGV[3])
  return 0
end
if not redis.call('ZSCORE', KEYS[3], ARGV[3]) then return 0 end
if redis.call('SET', KEYS[1], ARGV[1], 'NX', 'PX', ARGV[2]) then
  return redis.call('HINCRBY', KEYS[2], 'epoch', 1)
end
return 0
";

const RELEASE: &str = r"
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
";

/// KEYS: meta, cancel. ARGV: id, keep ms. 0 if the solve is unknown.
const CANCEL: &str = r"
if redis.call('EXISTS', KEYS[1]) == 0 then return 0 end
redis.call('SET', KEYS[2], '1', 'PX', ARGV[2])
redis.call('PUBLISH', 'lumberjack:cancel', ARGV[1])
return 1
";

/// KEYS: meta. ARGV: old id, new id. 0 if the old solve is unknown.
const SUPERSEDE: &str = r"
if redis.call('EXISTS', KEYS[1]) == 0 then return 0 end
redis.call('HSET', KEYS[1], 'superseded_by', ARGV[2])
redis.call('PUBLISH', 'lumberjack:supersede', ARGV[1] .. ' ' .. ARGV[2])
return 1
";

/// The connection to the store and its scripts. Cheap to share; reconnects by itself.
pub struct RedisLog {
    /// None: the URL was refused (a hand-built config); the store is then never reachable.
    client: Option<redis::Client>,
    conn: tokio::sync::Mutex<Option<ConnectionManager>>,
    healthy: AtomicBool,
    register: Script,
    append: Script,
    claim: Script,
    release: Script,
    cancel: Script,
    supersede: Script,
}

impl std::fmt::Debug for RedisLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Not the URL: it may hold the password.
        f.debug_struct("RedisLog")
            .field("healthy", &self.is_healthy())
            .finish_non_exhaustive()
    }
}

impl RedisLog {
    /// A client for the store `at` (checked by the config); connects on first use.
    pub fn new(at: &EventStore) -> Self {
        Self {
            client: at.client().ok(),
            conn: tokio::sync::Mutex::new(None),
            healthy: AtomicBool::new(false),
            register: Script::new(REGISTER),
            append: Script::new(APPEND),
            claim: Script::new(CLAIM),
            release: Script::new(RELEASE),
            cancel: Script::new(CANCEL),
            supersede: Script::new(SUPERSEDE),
        }
    }

    fn client(&self) -> Result<&redis::Client, StoreError> {
        self.client
            .as_ref()
            .ok_or_else(|| StoreError::Unreachable("the store's URL was refused".into()))
    }

    /// Whether the last command (or ping) got an answer.
    pub fn is_healthy(&self) -> bool {
        self.healthy.load(Ordering::Relaxed)
    }

    async fn conn(&self) -> Result<ConnectionManager, StoreError> {
        let mut slot = self.conn.lock().await;
        if let Some(c) = slot.as_ref() {
            return Ok(c.clone());
        }
        let config = ConnectionManagerConfig::new()
            .set_connection_timeout(Some(COMMAND_TIMEOUT))
            .set_response_timeout(Some(COMMAND_TIMEOUT))
            .set_number_of_retries(2)
            .set_max_delay(Duration::from_millis(500));
        let made = tokio::time::timeout(
            COMMAND_TIMEOUT * 2,
            self.client()?.get_connection_manager_with_config(config),
        )
        .await
        .map_err(|_| StoreError::Unreachable("connecting timed out".into()))??;
        *slot = Some(made.clone());
        Ok(made)
    }

    /// Runs `f` on a connection within [`COMMAND_TIMEOUT`], and records whether the store
    /// answered.
    async fn run<T, F, Fut>(&self, f: F) -> Result<T, StoreError>
    where
        F: FnOnce(ConnectionManager) -> Fut,
        Fut: std::future::Future<Output = redis::RedisResult<T>>,
    {
        let result = async {
            let conn = self.conn().await?;
            match tokio::time::timeout(COMMAND_TIMEOUT, f(conn)).await {
                Ok(r) => r.map_err(StoreError::from),
                Err(_) => Err(StoreError::Unreachable("the command timed out".into())),
            }
        }
        .await;
        self.healthy.store(
            !matches!(result, Err(StoreError::Unreachable(_))),
            Ordering::Relaxed,
        );
        result
    }

    /// Checks that the store answers.
    pub async fn ping(&self) -> Result<(), StoreError> {
        self.run(|mut c| async move {
            redis::cmd("PING")
                .query_async::<String>(&mut c)
                .await
                .map(|_| ())
        })
        .await
    }

    /// A subscription to [`EVENTS_CHANNEL`], [`CANCEL_CHANNEL`] and [`SUPERSEDE_CHANNEL`].
    pub async fn subscribe(&self) -> Result<PubSub, StoreError> {
        let mut ps = tokio::time::timeout(COMMAND_TIMEOUT, self.client()?.get_async_pubsub())
            .await
            .map_err(|_| StoreError::Unreachable("subscribing timed out".into()))??;
        ps.subscribe(&[EVENTS_CHANNEL, CANCEL_CHANNEL, SUPERSEDE_CHANNEL])
            .await?;
        Ok(ps)
    }

    /// Records a new solve with its lease held by `lease`, or (`restore`) writes back the
    /// record of a solve this replica runs and the store lost (it restarted empty), unless the
    /// store holds the solve again. True if written.
    #[allow(clippy::too_many_arguments)]
    pub async fn register(
        &self,
        id: &str,
        lease: &Fence<'_>,
        meta: &Meta,
        deadline_unix_ms: u64,
        lease_for: Duration,
        keep: Duration,
        restore: bool,
    ) -> Result<bool, StoreError> {
        let k = Keys::of(id);
        let mut inv = self.register.prepare_invoke();
        inv.key(&k.lease).key(&k.meta).key(RUNNING);
        inv.arg(lease.owner)
            .arg(ms(lease_for))
            .arg(ms(keep))
            .arg(id)
            .arg(deadline_unix_ms)
            .arg(meta.body.as_slice())
            .arg(meta.arrived_unix_ms)
            .arg(meta.deadline_s)
            .arg(&meta.request_id)
            .arg(lease.epoch)
            .arg(if restore { "1" } else { "0" })
            .arg(meta.state_age_s)
            .arg(meta.owner.as_deref().unwrap_or(""));
        self.run(|mut c| async move { inv.invoke_async::<i64>(&mut c).await })
            .await
            .map(|written| written == 1)
    }

    /// Appends `events` (event `start` of the log first; `done` after them if given) under
    /// `lease` (its owner and epoch), renewing it (or dropping it, with `done`). With no
    /// events and no `done`, only renews the lease. The plan of the last advisory among
    /// `events` (if it has one) becomes the solve's plan in the store.
    #[allow(clippy::too_many_arguments)]
    pub async fn append(
        &self,
        id: &str,
        lease_of: &Fence<'_>,
        start: usize,
        events: &[Event],
        done: Option<&DoneDto>,
        lease: Duration,
        keep: Duration,
    ) -> Result<Appended, StoreError> {
        let k = Keys::of(id);
        let mut inv = self.append.prepare_invoke();
        inv.key(&k.lease)
            .key(&k.events)
            .key(&k.meta)
            .key(RUNNING)
            .key(&k.cancel);
        inv.arg(lease_of.owner)
            .arg(ms(lease))
            .arg(start)
            .arg(ms(keep))
            .arg(id)
            .arg(if done.is_some() { "1" } else { "0" })
            .arg(latest_plan_json(events))
            .arg(lease_of.epoch);
        for e in events {
            for field in encode_event(e) {
                inv.arg(field);
            }
        }
        if let Some(d) = done {
            for field in encode_done(d) {
                inv.arg(field);
            }
        }
        // Integers come back as their decimal text, with the id beside them.
        let reply: Vec<String> = self
            .run(|mut c| async move { inv.invoke_async(&mut c).await })
            .await?;
        let field = |i: usize| {
            reply
                .get(i)
                .and_then(|f| f.parse::<i64>().ok())
                .unwrap_or(0)
        };
        let entries = usize::try_from(field(1)).unwrap_or(0);
        match field(0) {
            0 => Ok(Appended {
                entries,
                cancel_requested: field(2) == 1,
                superseded_by: reply.get(3).filter(|by| !by.is_empty()).cloned(),
            }),
            -1 => Err(StoreError::LeaseLost),
            -2 => Err(StoreError::Lost { held: entries }),
            _ => Err(StoreError::Gone),
        }
    }

    /// Takes the lease of `id` if nobody holds it: its new epoch; None if someone holds it or
    /// `id` is gone.
    pub async fn claim(
        &self,
        id: &str,
        owner: &str,
        lease: Duration,
    ) -> Result<Option<u64>, StoreError> {
        let k = Keys::of(id);
        let mut inv = self.claim.prepare_invoke();
        inv.key(&k.lease).key(&k.meta).key(RUNNING);
        inv.arg(owner).arg(ms(lease)).arg(id);
        let got: i64 = self
            .run(|mut c| async move { inv.invoke_async(&mut c).await })
            .await?;
        Ok(u64::try_from(got).ok().filter(|&e| e > 0))
    }

    /// Gives the lease of `id` up, if `owner` holds it.
    pub async fn release(&self, id: &str, owner: &str) -> Result<(), StoreError> {
        let k = Keys::of(id);
        let mut inv = self.release.prepare_invoke();
        inv.key(&k.lease);
        inv.arg(owner);
        self.run(|mut c| async move { inv.invoke_async::<i64>(&mut c).await })
            .await
            .map(|_| ())
    }

    /// Asks whoever runs `id` to stop; false if the store does not know `id`.
    pub async fn cancel(&self, id: &str, keep: Duration) -> Result<bool, StoreError> {
        let k = Keys::of(id);
        let mut inv = self.cancel.prepare_invoke();
        inv.key(&k.meta).key(&k.cancel);
        inv.arg(id).arg(ms(keep));
        let known: i64 = self
            .run(|mut c| async move { inv.invoke_async(&mut c).await })
            .await?;
        Ok(known == 1)
    }

    /// Records that `new_id` supersedes `old_id` and tells its owner; false if the store does
    /// not know `old_id`.
    pub async fn supersede(&self, old_id: &str, new_id: &str) -> Result<bool, StoreError> {
        let k = Keys::of(old_id);
        let mut inv = self.supersede.prepare_invoke();
        inv.key(&k.meta);
        inv.arg(old_id).arg(new_id);
        let known: i64 = self
            .run(|mut c| async move { inv.invoke_async(&mut c).await })
            .await?;
        Ok(known == 1)
    }

    /// The plan of the last advisory the store holds of `id` (none before the first, or
    /// when unreadable: a superseding solve then starts from nothing).
    pub async fn plan(&self, id: &str) -> Result<Option<Plan>, StoreError> {
        let key = Keys::of(id).meta;
        let json: Option<String> = self
            .run(|mut c| async move {
                redis::cmd("HGET")
                    .arg(key)
                    .arg("plan")
                    .query_async(&mut c)
                    .await
            })
            .await?;
        Ok(json.and_then(|j| decode_plan(&j)))
    }

    /// The solves not done yet, with their deadlines (Unix ms).
    pub async fn running(&self) -> Result<Vec<(String, f64)>, StoreError> {
        self.run(|mut c| async move {
            redis::cmd("ZRANGE")
                .arg(RUNNING)
                .arg(0)
                .arg(-1)
                .arg("WITHSCORES")
                .query_async(&mut c)
                .await
        })
        .await
    }

    /// What the store keeps of `id`'s request, if it knows `id`.
    pub async fn meta(&self, id: &str) -> Result<Option<Meta>, StoreError> {
        let key = Keys::of(id).meta;
        type Fields = (
            Option<Vec<u8>>,
            Option<u64>,
            Option<f64>,
            Option<String>,
            Option<String>,
            Option<f64>,
            Option<String>,
        );
        let (body, arrived, deadline_s, request_id, superseded_by, age_s, owner): Fields = self
            .run(|mut c| async move {
                redis::cmd("HMGET")
                    .arg(key)
                    .arg("body")
                    .arg("arrived_ms")
                    .arg("deadline_s")
                    .arg("request_id")
                    .arg("superseded_by")
                    .arg("age_s")
                    .arg("owner")
                    .query_async(&mut c)
                    .await
            })
            .await?;
        Ok(match (body, arrived, deadline_s) {
            (Some(body), Some(arrived_unix_ms), Some(deadline_s)) => Some(Meta {
                body,
                arrived_unix_ms,
                deadline_s,
                request_id: request_id.unwrap_or_else(|| "-".into()),
                superseded_by,
                state_age_s: age_s.unwrap_or(0.0),
                owner: owner.filter(|o| !o.is_empty()),
            }),
            _ => None,
        })
    }

    /// The records of `id`'s log from event `from` on.
    pub async fn read_from(&self, id: &str, from: usize) -> Result<Vec<Record>, StoreError> {
        let key = Keys::of(id).events;
        let reply: StreamRangeReply = self
            .run(|mut c| async move {
                redis::cmd("XRANGE")
                    .arg(key)
                    .arg(format!("{}-0", from + 1))
                    .arg("+")
                    .query_async(&mut c)
                    .await
            })
            .await?;
        reply.ids.iter().map(decode).collect()
    }
}

fn ms(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX).max(1)
}

/// A plan as the store keeps it: the core's types carry no serde.
#[derive(Debug, Serialize, Deserialize)]
struct StoredAircraft {
    callsign: String,
    route_len: usize,
    orders: Vec<StoredOrder>,
}

#[derive(Debug, Serialize, Deserialize)]
struct StoredOrder {
    t_s: f64,
    #[serde(flatten)]
    kind: StoredKind,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum StoredKind {
    Turn { turn_deg: f64 },
    Speed { speed_kt: f64 },
    TurnAndSpeed { turn_deg: f64, speed_kt: f64 },
    Direct { to: u8, speed_kt: f64 },
    Climb { level_ft: f64 },
    Descend { level_ft: f64 },
}

impl From<PlannedKind> for StoredKind {
    fn from(k: PlannedKind) -> Self {
        match k {
            PlannedKind::Turn { turn_deg } => Self::Turn { turn_deg },
            PlannedKind::Speed { speed_kt } => Self::Speed { speed_kt },
            PlannedKind::TurnAndSpeed { turn_deg, speed_kt } => {
                Self::TurnAndSpeed { turn_deg, speed_kt }
            }
            PlannedKind::Direct { to, speed_kt } => Self::Direct { to, speed_kt },
            PlannedKind::Climb { level_ft } => Self::Climb { level_ft },
            PlannedKind::Descend { level_ft } => Self::Descend { level_ft },
        }
    }
}

impl From<StoredKind> for PlannedKind {
    fn from(k: StoredKind) -> Self {
        match k {
            StoredKind::Turn { turn_deg } => Self::Turn { turn_deg },
            StoredKind::Speed { speed_kt } => Self::Speed { speed_kt },
            StoredKind::TurnAndSpeed { turn_deg, speed_kt } => {
                Self::TurnAndSpeed { turn_deg, speed_kt }
            }
            StoredKind::Direct { to, speed_kt } => Self::Direct { to, speed_kt },
            StoredKind::Climb { level_ft } => Self::Climb { level_ft },
            StoredKind::Descend { level_ft } => Self::Descend { level_ft },
        }
    }
}

fn encode_plan(plan: &Plan) -> String {
    let stored: Vec<StoredAircraft> = plan
        .iter()
        .map(|a| StoredAircraft {
            callsign: a.callsign.clone(),
            route_len: a.route_len,
            orders: a
                .orders
                .iter()
                .map(|o| StoredOrder {
                    t_s: o.t_s,
                    kind: o.kind.into(),
                })
                .collect(),
        })
        .collect();
    serde_json::to_string(&stored).unwrap_or_default()
}

fn decode_plan(json: &str) -> Option<Plan> {
    let stored: Vec<StoredAircraft> = serde_json::from_str(json).ok()?;
    Some(
        stored
            .into_iter()
            .map(|a| AircraftPlan {
                callsign: a.callsign,
                route_len: a.route_len,
                orders: a
                    .orders
                    .into_iter()
                    .map(|o| PlannedOrder {
                        t_s: o.t_s,
                        kind: o.kind.into(),
                    })
                    .collect(),
            })
            .collect(),
    )
}

/// The plan of the last advisory among `events`, as JSON; empty if it has none.
fn latest_plan_json(events: &[Event]) -> String {
    events
        .iter()
        .rev()
        .find_map(|e| match e {
            Event::Advisory(a) => Some(a.plan.as_deref().map(encode_plan).unwrap_or_default()),
            _ => None,
        })
        .unwrap_or_default()
}

/// The six fields of an event's entry: kind, seq, extra fuel, cost, proven, JSON.
fn encode_event(e: &Event) -> [String; 6] {
    match e {
        Event::Advisory(a) => [
            "advisory".into(),
            a.seq.to_string(),
            a.extra_fuel_kg.to_string(),
            a.cost_g.to_string(),
            u8::from(a.proven_optimal).to_string(),
            a.json.clone(),
        ],
        Event::Alternative(a) => plain("alternative", &a.json),
        Event::Progress(json) => plain("progress", json),
        Event::Error(json) => plain("error", json),
        Event::Warning(json) => plain("warning", json),
    }
}

fn plain(kind: &str, json: &str) -> [String; 6] {
    [
        kind.into(),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        json.into(),
    ]
}

fn encode_done(d: &DoneDto) -> [String; 6] {
    let json = serde_json::to_string(d).unwrap_or_else(|_| "{}".into());
    [
        "done".into(),
        d.advisories.to_string(),
        d.elapsed_ms.to_string(),
        d.reason.as_str().into(),
        String::new(),
        json,
    ]
}

fn decode(entry: &StreamId) -> Result<Record, StoreError> {
    let text = |field: &str| -> Result<String, StoreError> {
        entry
            .get::<String>(field)
            .ok_or_else(|| StoreError::Corrupt(format!("entry {} has no {field}", entry.id)))
    };
    decode_fields(
        &entry.id,
        &text("k")?,
        &text("s")?,
        &text("f")?,
        &text("c")?,
        &text("o")?,
        text("d")?,
    )
}

/// Whether a stored advisory's JSON says it is separated (a best effort says `false`; an
/// advisory without the field predates best efforts and was separated).
fn separated_of(json: &str) -> bool {
    #[derive(serde::Deserialize)]
    struct Flag {
        #[serde(default = "yes")]
        separated: bool,
    }
    fn yes() -> bool {
        true
    }
    serde_json::from_str::<Flag>(json).map_or(true, |f| f.separated)
}

/// The `superseded_by` of a stored `done`'s JSON.
fn superseded_by_of(json: &str) -> Option<String> {
    #[derive(serde::Deserialize)]
    struct By {
        superseded_by: Option<String>,
    }
    serde_json::from_str::<By>(json).ok()?.superseded_by
}

/// An entry's fields back to a record.
fn decode_fields(
    id: &str,
    kind: &str,
    s: &str,
    f: &str,
    c: &str,
    o: &str,
    json: String,
) -> Result<Record, StoreError> {
    let bad = |what: &str| StoreError::Corrupt(format!("entry {id}: bad {what}"));
    Ok(match kind {
        "advisory" => Record::Event(Event::Advisory(Arc::new(SentAdvisory {
            seq: s.parse().map_err(|_| bad("seq"))?,
            separated: separated_of(&json),
            extra_fuel_kg: f.parse().map_err(|_| bad("extra fuel"))?,
            cost_g: c.parse().map_err(|_| bad("cost"))?,
            proven_optimal: o == "1",
            json,
            plan: None,
        }))),
        "alternative" => Record::Event(Event::Alternative(Arc::new(SentAlternative {
            dto: serde_json::from_str(&json).map_err(|_| bad("alternative"))?,
            json,
        }))),
        "progress" => Record::Event(Event::Progress(json.into())),
        "error" => Record::Event(Event::Error(json.into())),
        "warning" => Record::Event(Event::Warning(json.into())),
        "done" => Record::Done(DoneDto {
            advisories: s.parse().map_err(|_| bad("advisories"))?,
            elapsed_ms: f.parse().map_err(|_| bad("elapsed"))?,
            reason: DoneReason::ALL
                .iter()
                .copied()
                .find(|r| r.as_str() == c)
                .ok_or_else(|| bad("reason"))?,
            superseded_by: superseded_by_of(&json),
        }),
        _ => return Err(bad("kind")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(fields: [String; 6]) -> Record {
        let [k, s, f, c, o, d] = fields;
        decode_fields("1-0", &k, &s, &f, &c, &o, d).expect("decodes")
    }

    #[test]
    fn records_survive_the_store_as_sent() {
        let a = Event::Advisory(Arc::new(SentAdvisory {
            seq: 7,
            separated: true,
            extra_fuel_kg: 12.345,
            cost_g: 12345,
            proven_optimal: true,
            json: r#"{"seq":7,"future_field":[1,2]}"#.into(),
            plan: None,
        }));
        match roundtrip(encode_event(&a)) {
            Record::Event(Event::Advisory(b)) => {
                assert_eq!((b.seq, b.cost_g, b.proven_optimal), (7, 12345, true));
                assert_eq!(b.extra_fuel_kg, 12.345);
                assert_eq!(b.json, r#"{"seq":7,"future_field":[1,2]}"#);
            }
            other => panic!("{other:?}"),
        }
        let p = Event::Progress(r#"{"phase":"started"}"#.into());
        assert!(matches!(roundtrip(encode_event(&p)),
            Record::Event(Event::Progress(j)) if j.as_ref() == r#"{"phase":"started"}"#));
        for reason in DoneReason::ALL {
            let d = DoneDto {
                reason: *reason,
                elapsed_ms: 1234,
                advisories: 9,
                superseded_by: (*reason == DoneReason::Superseded).then(|| "new".into()),
            };
            match roundtrip(encode_done(&d)) {
                Record::Done(e) => assert_eq!(e, d),
                other => panic!("{other:?}"),
            }
        }
    }

    /// A plan written with an advisory reads back as it was (a superseding request on
    /// another replica carries it over).
    #[test]
    fn plans_survive_the_store() {
        let order = |t_s, kind| PlannedOrder { t_s, kind };
        let plan = vec![AircraftPlan {
            callsign: "AFR123".into(),
            route_len: 2,
            orders: vec![
                order(30.0, PlannedKind::Turn { turn_deg: -20.0 }),
                order(40.0, PlannedKind::Speed { speed_kt: 440.0 }),
                order(
                    50.0,
                    PlannedKind::TurnAndSpeed {
                        turn_deg: 10.0,
                        speed_kt: 450.0,
                    },
                ),
                order(
                    90.0,
                    PlannedKind::Direct {
                        to: 1,
                        speed_kt: 460.0,
                    },
                ),
            ],
        }];
        let advisory = |plan| {
            Event::Advisory(Arc::new(SentAdvisory {
                seq: 1,
                separated: true,
                extra_fuel_kg: 1.0,
                cost_g: 1000,
                proven_optimal: false,
                json: "{}".into(),
                plan,
            }))
        };
        let events = [
            advisory(None),
            advisory(Some(Arc::new(plan.clone()))),
            Event::Progress("{}".into()),
        ];
        assert_eq!(decode_plan(&latest_plan_json(&events)), Some(plan));
        assert_eq!(
            latest_plan_json(&events[..1]),
            "",
            "an advisory without a plan"
        );
        assert_eq!(latest_plan_json(&events[2..]), "", "no advisory");
        assert_eq!(decode_plan("not json"), None);
    }

    #[test]
    fn unreadable_entries_are_refused() {
        let e = decode_fields("3-0", "advisory", "x", "1", "1", "0", "{}".into());
        assert!(matches!(e, Err(StoreError::Corrupt(m)) if m.contains("seq")));
        let e = decode_fields("3-0", "nonsense", "", "", "", "", "{}".into());
        assert!(matches!(e, Err(StoreError::Corrupt(_))));
        let e = decode_fields("3-0", "done", "1", "2", "bored", "", "{}".into());
        assert!(matches!(e, Err(StoreError::Corrupt(m)) if m.contains("reason")));
    }
}
