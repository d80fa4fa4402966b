//! A solve's log as a server-sent event stream: `advisory` (with `id:` its `seq`),
//! `progress`, `warning` (an advisory the independent check refused), `error`, and finally
//! `done`, after which the stream ends. Keep-alive comments
//! every 15 s; `Cache-Control: no-cache` and `X-Accel-Buffering: no` so that proxies pass
//! each event on at once.
//!
//! Where a stream starts: a `POST` stream from the beginning of the log; `GET .../events`
//! with the latest advisory (repeated), or with `Last-Event-ID: n` every advisory after `n`.
//! Live, a stream that fell behind sends only the newest of the advisories it missed (each is
//! better than the last, so the older ones are stale), but every progress and error event.
//!
//! A stream shows only what the log lets readers see ([`Log::visible_events`]): with a
//! shared store, an event of a solve run here goes out once the store holds it, so that a
//! client reconnecting to another replica with `Last-Event-ID` finds it there.
//!
//! A `POST` stream owns its solve: dropping it before `done` (the client went away) cancels
//! the solve at once. This module reads the log and never writes to it, except through that
//! cancellation.

use std::collections::VecDeque;
use std::convert::Infallible;
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::http::{header, HeaderValue};
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::Stream;
use tokio::sync::watch;

use super::metrics::{CancelCause, Metrics};
use super::registry::{Event, Log, Solve};
use crate::wire::DoneReason;

/// Interval of keep-alive comments.
pub const KEEP_ALIVE: Duration = Duration::from_secs(15);

/// Where a new stream starts in the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// Every event from the first (the `POST` stream).
    Beginning,
    /// The latest advisory, then live.
    Latest,
    /// Every advisory after this `seq` (`Last-Event-ID`), then live.
    After(u64),
}

/// Cancels the solve when dropped before its `done`.
struct CancelOnDrop {
    solve: Arc<Solve>,
    metrics: Arc<Metrics>,
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        if self.solve.cancel(CancelCause::Disconnect) {
            self.metrics.cancelled(CancelCause::Disconnect);
            tracing::info!(conflict_id = %self.solve.id, "client went away; solve cancelled");
        }
    }
}

/// Where one stream is in its solve's log, and what it still has to send.
struct StreamCursor {
    solve: Arc<Solve>,
    rx: watch::Receiver<Log>,
    /// Next log index to look at.
    next: usize,
    /// Highest advisory `seq` sent (or seen by the client, from `Last-Event-ID`).
    last_seq: u64,
    queue: VecDeque<Event>,
    finished: bool,
    /// The solve was running when this stream started (a POST stream's always was: it was
    /// admitted for it): its `done` is live, and timed.
    live: bool,
    // Held for its Drop only.
    _guard: Option<CancelOnDrop>,
    metrics: Arc<Metrics>,
}

impl StreamCursor {
    fn new(solve: Arc<Solve>, start: Start, owns_solve: bool, metrics: Arc<Metrics>) -> Self {
        let mut rx = solve.subscribe();
        let mut queue = VecDeque::new();
        let (next, last_seq, live) = {
            let log = rx.borrow_and_update();
            let live = owns_solve || log.done.is_none();
            match start {
                Start::Beginning => (0, 0, live),
                Start::Latest => {
                    let latest = log.visible_latest();
                    let seq = latest.map_or(0, |a| a.seq);
                    if let Some(a) = latest {
                        queue.push_back(Event::Advisory(Arc::clone(a)));
                    }
                    // The plans its alternatives' summaries refer to.
                    for a in log.visible_alternatives() {
                        queue.push_back(Event::Alternative(Arc::clone(a)));
                    }
                    (log.visible_events().len(), seq, live)
                }
                Start::After(n) => {
                    let mut seq = n;
                    for a in log.advisories_after(n) {
                        seq = seq.max(a.seq);
                        queue.push_back(Event::Advisory(Arc::clone(a)));
                    }
                    (log.visible_events().len(), seq, live)
                }
            }
        };
        let guard = owns_solve.then(|| CancelOnDrop {
            solve: Arc::clone(&solve),
            metrics: Arc::clone(&metrics),
        });
        Self {
            solve,
            rx,
            next,
            last_seq,
            queue,
            finished: false,
            live,
            _guard: guard,
            metrics,
        }
    }

    /// Queues what the log gained since the last look; `done` (JSON and reason) if the log
    /// is closed.
    fn collect(&mut self) -> Option<(String, DoneReason)> {
        let log = self.rx.borrow_and_update();
        let visible = log.visible_events();
        let new = visible.get(self.next..).unwrap_or_default();
        let newest_advisory = new.iter().rposition(|e| matches!(e, Event::Advisory(_)));
        for (k, e) in new.iter().enumerate() {
            match e {
                Event::Advisory(a) => {
                    if Some(k) == newest_advisory && a.seq > self.last_seq {
                        self.last_seq = a.seq;
                        self.queue.push_back(e.clone());
                    }
                }
                _ => self.queue.push_back(e.clone()),
            }
        }
        self.next = visible.len();
        let done = log.visible_done()?;
        let json = serde_json::to_string(&done.dto).unwrap_or_else(|_| "{}".into());
        Some((json, done.dto.reason))
    }
}

fn render(e: &Event) -> SseEvent {
    match e {
        Event::Advisory(a) => SseEvent::default()
            .event("advisory")
            .id(a.seq.to_string())
            .data(a.json.as_str()),
        Event::Alternative(a) => SseEvent::default()
            .event("alternative")
            .data(a.json.as_str()),
        Event::Progress(json) => SseEvent::default().event("progress").data(json.as_ref()),
        Event::Error(json) => SseEvent::default().event("error").data(json.as_ref()),
        Event::Warning(json) => SseEvent::default().event("warning").data(json.as_ref()),
    }
}

/// The event stream of `solve`; `owns_solve` makes dropping it cancel the solve.
pub fn stream(
    solve: Arc<Solve>,
    start: Start,
    owns_solve: bool,
    metrics: Arc<Metrics>,
) -> impl Stream<Item = Result<SseEvent, Infallible>> + Send + 'static {
    let cursor = StreamCursor::new(solve, start, owns_solve, metrics);
    futures_util::stream::unfold(cursor, |mut st| async move {
        loop {
            if let Some(e) = st.queue.pop_front() {
                return Some((Ok(render(&e)), st));
            }
            if st.finished {
                return None;
            }
            // Events first: `done` goes out only after everything before it (a closed log
            // gains nothing more, so looking again after the queue drains finds it again).
            let done = st.collect();
            if !st.queue.is_empty() {
                continue;
            }
            if let Some((done, reason)) = done {
                st.finished = true;
                // Over: disarm (the guard finds the solve done and does nothing).
                st._guard = None;
                if st.live && reason == DoneReason::Deadline {
                    let late = Instant::now().saturating_duration_since(st.solve.deadline);
                    st.metrics
                        .deadline_overrun_seconds
                        .observe(late.as_secs_f64());
                }
                return Some((Ok(SseEvent::default().event("done").data(done)), st));
            }
            if st.rx.changed().await.is_err() {
                // The solve was forgotten while streaming; cannot happen before `done`.
                return None;
            }
        }
    })
}

/// The HTTP response of an event stream.
pub fn response(
    events: impl Stream<Item = Result<SseEvent, Infallible>> + Send + 'static,
    location: Option<&str>,
) -> Response {
    let mut resp = Sse::new(events)
        .keep_alive(KeepAlive::new().interval(KEEP_ALIVE))
        .into_response();
    let h = resp.headers_mut();
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    h.insert("x-accel-buffering", HeaderValue::from_static("no"));
    if let Some(loc) = location.and_then(|l| HeaderValue::from_str(l).ok()) {
        h.insert(header::LOCATION, loc);
    }
    resp
}
