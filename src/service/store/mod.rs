//! The event store shared by several replicas behind one address (`--event-store URL`,
//! `LUMBERJACK_EVENT_STORE`): each solve's request, lease and event log live in Redis, so
//! that any replica serves any solve, a solve survives the replica that ran it, and a
//! `DELETE` anywhere stops it. Without a URL there is no store: one process, memory only.
//!
//! Why Redis Streams rather than NATS JetStream: a solve's log is exactly a stream with
//! caller-chosen entry ids (`N-0` is event `N - 1`, so `Last-Event-ID` maps to a range read
//! with no index of our own), a lease is one key with a time-to-live, and fencing an append
//! by its lease is a few lines of Lua run atomically by the server; JetStream would need a
//! key-value bucket for leases beside the stream, optimistic concurrency on subjects for the
//! fencing, and a consumer per reader. Redis is also the store a cluster operator most likely
//! runs already (managed offerings everywhere), its Debian package starts in milliseconds for
//! the tests, and the `redis` crate is well kept.
//!
//! - [`redis_log`]: the keys, the scripts and the encoding of records (no replica logic).
//! - [`checked`]: the independent check of every advisory read from the store.
//! - [`replica`]: what a replica does with them: journal its own solves, mirror the others',
//!   take over the orphans, cancel across replicas, hand over on SIGTERM.
//!
//! This module runs no search itself and does not know HTTP; the routes call it.

pub mod checked;
pub mod redis_log;
pub mod replica;

pub use redis_log::StoreError;
pub use replica::{Store, STORE_RETRY_AFTER_S};
