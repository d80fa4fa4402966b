//! The service's Prometheus metrics (prometheus-client), served as OpenMetrics text at
//! `GET /metrics`. One [`Metrics`] value holds every family; the rest of the service records
//! into it through its fields and never builds metrics of its own, so the names below are
//! the whole list. Names carry their unit, as Prometheus asks. Label values come from
//! closed sets (route templates, fixed reasons and causes), never from request data, so
//! that clients cannot grow the number of series. This module decides nothing.

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry;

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

#[derive(Debug, Clone, Copy, Hash, PartialEq, Eq)]
pub enum RefusedCause {
    /// Every permit is taken.
    Saturated,
    /// The service is shutting down.
    Draining,
}

impl RefusedCause {
    pub fn as_str(self) -> &'static str {
        match self {
            RefusedCause::Saturated => "saturated",
            RefusedCause::Draining => "draining",
        }
    }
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
    pub admissions_refused: Family<CauseLabels, Counter>,
    pub deadline_overrun_seconds: Histogram,
    pub verify_failures: Counter,
    pub advisories_suppressed: Counter,
    pub solve_panics: Counter,
    pub cancellations: Family<CauseLabels, Counter>,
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
        let mut r = Registry::with_prefix("lumberjack");
        Self {
            requests: add(
                &mut r,
                "http_requests",
                "HTTP requests by route, method and status",
                Family::<RequestLabels, Counter>::default(),
            ),
            solves: add(
                &mut r,
                "solves",
                "Finished solves by the reason of their done event",
                Family::<ReasonLabels, Counter>::default(),
            ),
            first_advisory_seconds: add(
                &mut r,
                "first_advisory_seconds",
                "Time from a request's arrival to its first advisory",
                // 1 ms .. ~16 s.
                Histogram::new(exponential_buckets(0.001, 2.0, 15)),
            ),
            advisories_per_solve: add(
                &mut r,
                "advisories_per_solve",
                "Advisories sent per finished solve",
                Histogram::new(exponential_buckets(1.0, 2.0, 10)),
            ),
            fuel_saved_kg: add(
                &mut r,
                "fuel_saved_kg",
                "Extra fuel of a solve's first advisory minus that of its last",
                Histogram::new(std::iter::once(0.0).chain(exponential_buckets(1.0, 2.0, 14))),
            ),
            busy_workers: add(
                &mut r,
                "busy_workers",
                "Search threads in use (running solve threads times --workers)",
                Gauge::default(),
            ),
            solves_running: add(
                &mut r,
                "solves_running",
                "Solve threads running (one told to stop may outlive its done, and its slot, by \
                 a few ms)",
                Gauge::default(),
            ),
            admissions_refused: add(
                &mut r,
                "admissions_refused",
                "Solves refused with 503, by cause",
                Family::<CauseLabels, Counter>::default(),
            ),
            deadline_overrun_seconds: add(
                &mut r,
                "deadline_overrun_seconds",
                "How long after its deadline a stream's done event was sent \
                 (streams that ended at the deadline)",
                // 1 ms .. ~1 s; anything past 100 ms breaks the promise of the API.
                Histogram::new(std::iter::once(0.0).chain(exponential_buckets(0.001, 2.0, 11))),
            ),
            verify_failures: add(
                &mut r,
                "verify_failures",
                "Advisories refused by the independent re-check (never sent)",
                Counter::default(),
            ),
            advisories_suppressed: add(
                &mut r,
                "advisories_suppressed",
                "Advisories not sent because their extra fuel was above the previous one's",
                Counter::default(),
            ),
            solve_panics: add(
                &mut r,
                "solve_panics",
                "Solves that panicked",
                Counter::default(),
            ),
            cancellations: add(
                &mut r,
                "cancellations",
                "Solves cancelled, by cause",
                Family::<CauseLabels, Counter>::default(),
            ),
            registry: r,
        }
    }

    /// The OpenMetrics text of every metric.
    pub fn render(&self) -> Result<String, std::fmt::Error> {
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

    pub fn refused(&self, cause: RefusedCause) {
        self.admissions_refused
            .get_or_create(&CauseLabels {
                cause: cause.as_str(),
            })
            .inc();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_every_family() {
        let m = Metrics::new();
        m.cancelled(CancelCause::Disconnect);
        m.refused(RefusedCause::Saturated);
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
            "# EOF",
        ] {
            assert!(text.contains(name), "{name} missing from\n{text}");
        }
    }
}
