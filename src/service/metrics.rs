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

impl Metrics {
    pub fn new() -> Self {
        let mut registry = Registry::with_prefix("lumberjack");
        let requests = Family::<RequestLabels, Counter>::default();
        registry.register(
            "http_requests",
            "HTTP requests by route, method and status",
            requests.clone(),
        );
        let solves = Family::<ReasonLabels, Counter>::default();
        registry.register(
            "solves",
            "Finished solves by the reason of their done event",
            solves.clone(),
        );
        // 1 ms .. ~16 s.
        let first_advisory_seconds = Histogram::new(exponential_buckets(0.001, 2.0, 15));
        registry.register(
            "first_advisory_seconds",
            "Time from a request's arrival to its first advisory",
            first_advisory_seconds.clone(),
        );
        let advisories_per_solve = Histogram::new(exponential_buckets(1.0, 2.0, 10));
        registry.register(
            "advisories_per_solve",
            "Advisories sent per finished solve",
            advisories_per_solve.clone(),
        );
        let fuel_saved_kg =
            Histogram::new(std::iter::once(0.0).chain(exponential_buckets(1.0, 2.0, 14)));
        registry.register(
            "fuel_saved_kg",
            "Extra fuel of a solve's first advisory minus that of its last",
            fuel_saved_kg.clone(),
        );
        let busy_workers = Gauge::default();
        registry.register(
            "busy_workers",
            "Search threads in use (running solves times --workers)",
            busy_workers.clone(),
        );
        let solves_running = Gauge::default();
        registry.register(
            "solves_running",
            "Solves holding an admission permit",
            solves_running.clone(),
        );
        let admissions_refused = Family::<CauseLabels, Counter>::default();
        registry.register(
            "admissions_refused",
            "Solves refused with 503, by cause",
            admissions_refused.clone(),
        );
        // 1 ms .. ~1 s; anything past 100 ms breaks the promise of the API.
        let deadline_overrun_seconds =
            Histogram::new(std::iter::once(0.0).chain(exponential_buckets(0.001, 2.0, 11)));
        registry.register(
            "deadline_overrun_seconds",
            "How long after its deadline a stream's done event was sent \
             (streams that ended at the deadline)",
            deadline_overrun_seconds.clone(),
        );
        let verify_failures = Counter::default();
        registry.register(
            "verify_failures",
            "Advisories refused by the independent re-check (never sent)",
            verify_failures.clone(),
        );
        let advisories_suppressed = Counter::default();
        registry.register(
            "advisories_suppressed",
            "Advisories not sent because their extra fuel was above the previous one's",
            advisories_suppressed.clone(),
        );
        let solve_panics = Counter::default();
        registry.register("solve_panics", "Solves that panicked", solve_panics.clone());
        let cancellations = Family::<CauseLabels, Counter>::default();
        registry.register(
            "cancellations",
            "Solves cancelled, by cause",
            cancellations.clone(),
        );
        Self {
            registry,
            requests,
            solves,
            first_advisory_seconds,
            advisories_per_solve,
            fuel_saved_kg,
            busy_workers,
            solves_running,
            admissions_refused,
            deadline_overrun_seconds,
            verify_failures,
            advisories_suppressed,
            solve_panics,
            cancellations,
        }
    }

    /// The OpenMetrics text of every metric.
    pub fn render(&self) -> Result<String, std::fmt::Error> {
        let mut out = String::new();
        prometheus_client::encoding::text::encode(&mut out, &self.registry)?;
        Ok(out)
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
