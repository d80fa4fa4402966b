//! The service's Prometheus metrics (prometheus-client), served as OpenMetrics text at
//! `GET /metrics`. One [`Metrics`] value holds every family; the rest of the service records
//! into it through its fields and never builds metrics of its own, so the names below are
//! the whole list. Names carry their unit, as Prometheus asks. Label values come from
//! closed sets (route templates, fixed reasons and causes), never from request data, so
//! that clients cannot grow the number of series. This module decides nothing.
//!
//! Every family is prefixed `lumberjack_` but `process_resident_memory_bytes`, which keeps
//! the name every Prometheus client library gives it, so that standard dashboards and alerts
//! find it. It and the memory account's gauges are read when the metrics are rendered.

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

use lumberjack_core::search::budget::MemoryAccount;

use super::memory;
use crate::wire::DoneReason;

/// The content type of [`Metrics::render`].
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RequestLabels {
    /// The route template (`/v1/conflicts/{id}`), or `unmatched`: never the raw path, so
    /// that ids cannot blow up the number of series.
    pub route: String,
    pub method: String,
    pub status: u16,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct ReasonLabels {
    /// [`DoneReason::as_str`]: the `reason` of the `done` event, the same word.
    pub reason: &'static str,
}

#[derive(Debug, Clone, Copy, Hash, PartialEq, Eq)]
pub enum CancelCause {
    /// The client of a POST stream went away.
    Disconnect,
    /// `DELETE /v1/conflicts/{id}`.
    Delete,
    /// A second shutdown signal cut the solve short.
    Shutdown,
}

impl CancelCause {
    pub fn as_str(self) -> &'static str {
        match self {
            CancelCause::Disconnect => "disconnect",
            CancelCause::Delete => "delete",
            CancelCause::Shutdown => "shutdown",
        }
    }
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct CauseLabels {
    pub cause: &'static str,
}

/// Every metric of the service.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    pub requests: Family<RequestLabels, Counter>,
    pub solves: Family<ReasonLabels, Counter>,
    pub first_advisory_seconds: Histogram,
    pub advisories_per_solve: Histogram,
    pub fuel_saved_kg: Histogram,
    pub busy_workers: Gauge,
    pub solves_running: Gauge,
    pub connections_open: Gauge,
    pub admissions_refused: Family<CauseLabels, Counter>,
    pub deadline_overrun_seconds: Histogram,
    pub verify_failures: Counter,
    pub advisories_suppressed: Counter,
    pub solve_panics: Counter,
    pub cancellations: Family<CauseLabels, Counter>,
    pub memory: MemoryMetrics,
}

/// The memory gauges: the process's resident size and the solves' memory account, read
/// when the metrics are rendered.
#[derive(Debug)]
pub struct MemoryMetrics {
    pub process_resident_memory_bytes: Gauge,
    pub limit_bytes: Gauge,
    pub account_bytes: Gauge,
    pub charged_bytes: Gauge,
    pub charged_peak_bytes: Gauge,
    pub refusals: Counter,
    /// The solves' account (set once, by the launcher).
    account: OnceLock<Arc<MemoryAccount>>,
    /// The account's refusals already counted in `refusals`.
    refusals_seen: AtomicU64,
}

impl MemoryMetrics {
    /// Registers `process_resident_memory_bytes` in `root` itself, the rest with the
    /// `lumberjack` prefix.
    fn new(root: &mut Registry) -> Self {
        let process_resident_memory_bytes = add(
            root,
            "process_resident_memory_bytes",
            "Resident memory size in bytes (VmRSS of /proc/self/status)",
            Gauge::default(),
        );
        let r = root.sub_registry_with_prefix("lumberjack");
        Self {
            process_resident_memory_bytes,
            limit_bytes: add(
                r,
                "memory_limit_bytes",
                "The process's memory limit (--memory-limit, else the cgroup's, else half the RAM)",
                Gauge::default(),
            ),
            account_bytes: add(
                r,
                "memory_account_bytes",
                "Bytes all solves may charge together: the limit less the process's reserve",
                Gauge::default(),
            ),
            charged_bytes: add(
                r,
                "memory_charged_bytes",
                "Bytes charged now by solves (trajectory sets, oracles, search memos, reserves) \
                 and by finished logs kept for readers",
                Gauge::default(),
            ),
            charged_peak_bytes: add(
                r,
                "memory_charged_peak_bytes",
                "The most bytes charged by solves at once since the start",
                Gauge::default(),
            ),
            refusals: add(
                r,
                "memory_refusals",
                "Charges the memory account refused: rungs abandoned (or skipped by the greedy \
                 sweep) and solves refused for memory",
                Counter::default(),
            ),
            account: OnceLock::new(),
            refusals_seen: AtomicU64::new(0),
        }
    }

    /// Reports `account` from now on, with the process limit it is drawn from; only the
    /// first call counts.
    pub fn watch(&self, limit_bytes: u64, account: Arc<MemoryAccount>) {
        self.limit_bytes.set(gauge_value(limit_bytes));
        self.account_bytes
            .set(gauge_value(account.limit_bytes() as u64));
        let _ = self.account.set(account);
    }

    /// Reads the resident size and the account now.
    fn observe(&self) {
        if let Some(rss) = memory::resident_bytes() {
            self.process_resident_memory_bytes.set(gauge_value(rss));
        }
        if let Some(account) = self.account.get() {
            self.charged_bytes
                .set(gauge_value(account.used_bytes() as u64));
            self.charged_peak_bytes
                .set(gauge_value(account.peak_bytes() as u64));
            // The counter follows the account's own count; `fetch_max` hands each new
            // refusal to one render only, however many run at once.
            let now = account.refusals();
            let seen = self.refusals_seen.fetch_max(now, Ordering::Relaxed);
            self.refusals.inc_by(now.saturating_sub(seen));
        }
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

/// Registers `metric` under `name` and hands it back (a metric is a shared handle: the clone
/// kept in the registry and the one returned are the same series).
fn add<M>(registry: &mut Registry, name: &str, help: &str, metric: M) -> M
where
    M: prometheus_client::registry::Metric + Clone,
{
    registry.register(name, help, metric.clone());
    metric
}

impl Metrics {
    /// Every family, registered. A flat table: one entry per metric.
    pub fn new() -> Self {
        let mut root = Registry::default();
        let memory = MemoryMetrics::new(&mut root);
        let r = root.sub_registry_with_prefix("lumberjack");
        Self {
            memory,
            requests: add(
                r,
                "http_requests",
                "HTTP requests by route, method and status",
                Family::<RequestLabels, Counter>::default(),
            ),
            solves: add(
                r,
                "solves",
                "Finished solves by the reason of their done event",
                Family::<ReasonLabels, Counter>::default(),
            ),
            first_advisory_seconds: add(
                r,
                "first_advisory_seconds",
                "Time from a request's arrival to its first advisory",
                // 1 ms .. ~16 s.
                Histogram::new(exponential_buckets(0.001, 2.0, 15)),
            ),
            advisories_per_solve: add(
                r,
                "advisories_per_solve",
                "Advisories sent per finished solve",
                Histogram::new(exponential_buckets(1.0, 2.0, 10)),
            ),
            fuel_saved_kg: add(
                r,
                "fuel_saved_kg",
                "Extra fuel of a solve's first advisory minus that of its last",
                Histogram::new(std::iter::once(0.0).chain(exponential_buckets(1.0, 2.0, 14))),
            ),
            busy_workers: add(
                r,
                "busy_workers",
                "Search threads in use (running solve threads times --workers)",
                Gauge::default(),
            ),
            solves_running: add(
                r,
                "solves_running",
                "Solve threads running (one told to stop may outlive its done, and its slot, by \
                 a few ms)",
                Gauge::default(),
            ),
            connections_open: add(
                r,
                "connections_open",
                "Open connections on the API listener (at --max-connections, no more are \
                 accepted until one closes)",
                Gauge::default(),
            ),
            admissions_refused: add(
                r,
                "admissions_refused",
                "Solves refused with 503, by cause",
                Family::<CauseLabels, Counter>::default(),
            ),
            deadline_overrun_seconds: add(
                r,
                "deadline_overrun_seconds",
                "How long after its deadline a stream's done event was sent \
                 (streams that ended at the deadline)",
                // 1 ms .. ~1 s; anything past 100 ms breaks the promise of the API.
                Histogram::new(std::iter::once(0.0).chain(exponential_buckets(0.001, 2.0, 11))),
            ),
            verify_failures: add(
                r,
                "verify_failures",
                "Advisories refused by the independent re-check (never sent)",
                Counter::default(),
            ),
            advisories_suppressed: add(
                r,
                "advisories_suppressed",
                "Advisories not sent because their extra fuel was above the previous one's",
                Counter::default(),
            ),
            solve_panics: add(
                r,
                "solve_panics",
                "Solves that panicked",
                Counter::default(),
            ),
            cancellations: add(
                r,
                "cancellations",
                "Solves cancelled, by cause",
                Family::<CauseLabels, Counter>::default(),
            ),
            registry: root,
        }
    }

    /// The OpenMetrics text of every metric.
    pub fn render(&self) -> Result<String, std::fmt::Error> {
        self.memory.observe();
        let mut out = String::new();
        prometheus_client::encoding::text::encode(&mut out, &self.registry)?;
        Ok(out)
    }

    /// Counts a finished solve under the wire name of its `done` reason.
    pub fn solve_done(&self, reason: DoneReason) {
        self.solves
            .get_or_create(&ReasonLabels {
                reason: reason.as_str(),
            })
            .inc();
    }

    pub fn cancelled(&self, cause: CancelCause) {
        self.cancellations
            .get_or_create(&CauseLabels {
                cause: cause.as_str(),
            })
            .inc();
    }

    /// One admission refused, by its cause ([`super::pool::Refused::cause`]).
    pub fn refused(&self, cause: &'static str) {
        self.admissions_refused
            .get_or_create(&CauseLabels { cause })
            .inc();
    }
}

fn gauge_value(bytes: u64) -> i64 {
    i64::try_from(bytes).unwrap_or(i64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_every_family() {
        let m = Metrics::new();
        m.cancelled(CancelCause::Disconnect);
        m.refused("saturated");
        m.requests
            .get_or_create(&RequestLabels {
                route: "/healthz".into(),
                method: "GET".into(),
                status: 200,
            })
            .inc();
        let text = m.render().expect("renders");
        for name in [
            "lumberjack_http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"} 1",
            "lumberjack_cancellations_total{cause=\"disconnect\"} 1",
            "lumberjack_first_advisory_seconds_bucket",
            "lumberjack_busy_workers",
            "lumberjack_deadline_overrun_seconds",
            "\nprocess_resident_memory_bytes ",
            "lumberjack_memory_limit_bytes 0",
            "# EOF",
        ] {
            assert!(text.contains(name), "{name} missing from\n{text}");
        }
    }

    #[test]
    fn memory_gauges_read_the_process_and_the_account() {
        let m = Metrics::new();
        let account = Arc::new(MemoryAccount::new(3000));
        m.memory.watch(4000, Arc::clone(&account));
        let _held = account.try_charge(1234).expect("fits");
        assert!(account.try_charge(2000).is_none());
        let text = m.render().expect("renders");
        for line in [
            "lumberjack_memory_limit_bytes 4000",
            "lumberjack_memory_account_bytes 3000",
            "lumberjack_memory_charged_bytes 1234",
            "lumberjack_memory_charged_peak_bytes 1234",
            "lumberjack_memory_refusals_total 1",
        ] {
            assert!(text.contains(line), "{line} missing from\n{text}");
        }
        let rss: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix("process_resident_memory_bytes "))
            .and_then(|v| v.parse().ok())
            .expect("a resident size");
        assert!(rss > 1e6, "{rss}");
    }
}
