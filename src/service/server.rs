//! The listening socket and the life of the server: accept connections (HTTP/1.1 through
//! hyper, with a header read timeout against slowloris), sweep finished solves, and shut down
//! gracefully.
//!
//! Shutdown, in stages driven by a [`ShutdownHandle`] (signals in production, tests call it):
//! 1. **Drain**: `/readyz` answers 503 and new solves are refused with 503 at once, but the
//!    socket stays open, so that probes and late clients get a precise answer while the load
//!    balancer takes the instance out. Running solves go on to their deadline.
//! 2. When no solve is running (at the latest after `--deadline-max-s` plus a margin), the
//!    socket closes and open connections are finished gracefully: event streams have sent
//!    `done` by then and end.
//! 3. **Cut** (a second signal, or the drain bound): running solves end now with `done`
//!    reason `shutdown`.
//!
//! With a shared event store, draining hands every solve run here over (the store's
//! replicas take them over at once) instead of running them to their deadline; this
//! replica's streams then follow the store until `done`. The store's tasks (health check,
//! subscription, takeover scan) run for as long as the server does.
//!
//! This module does not look inside requests (that is `routes`) and only reads the solve
//! registry, to know when draining is over.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio::task::JoinHandle;

use super::config::Config;
use super::routes::{app, metrics_app};
use super::stage::Stage;
use super::state::{AppState, ShutdownHandle};

/// After the drain bound, how long cut solves get to send `done` and connections to finish.
const FINISH_GRACE: Duration = Duration::from_secs(3);

/// A bound server, not yet serving.
#[derive(Debug)]
pub struct Server {
    listener: TcpListener,
    addr: SocketAddr,
    /// `--metrics-listen`'s socket, if set.
    metrics: Option<(TcpListener, SocketAddr)>,
    state: AppState,
}

impl Server {
    /// Binds `config.listen` (port 0 picks a free port).
    pub async fn bind(config: Config) -> anyhow::Result<Self> {
        let listener = TcpListener::bind(config.listen)
            .await
            .map_err(|e| anyhow::anyhow!("cannot listen on {}: {e}", config.listen))?;
        let addr = listener.local_addr()?;
        let metrics = match config.metrics_listen {
            Some(at) => {
                let l = TcpListener::bind(at)
                    .await
                    .map_err(|e| anyhow::anyhow!("cannot listen on {at} (metrics): {e}"))?;
                let bound = l.local_addr()?;
                Some((l, bound))
            }
            None => None,
        };
        Ok(Self {
            listener,
            addr,
            metrics,
            state: AppState::new(config),
        })
    }

    /// The address `/metrics` is served on, when `--metrics-listen` is set.
    pub fn metrics_addr(&self) -> Option<SocketAddr> {
        self.metrics.as_ref().map(|m| m.1)
    }

    /// The address really bound.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    pub fn state(&self) -> AppState {
        self.state.clone()
    }

    pub fn shutdown_handle(&self) -> ShutdownHandle {
        ShutdownHandle(self.state.clone())
    }

    /// Serves until shut down through [`Server::shutdown_handle`], then returns.
    pub async fn run(self) -> anyhow::Result<()> {
        let Server {
            listener,
            addr,
            metrics,
            state,
        } = self;
        let router = app(state.clone());
        let metrics_task = metrics.map(|(l, _)| {
            let router = metrics_app(state.clone());
            tokio::spawn(async move {
                if let Err(e) = axum::serve(l, router).await {
                    tracing::error!(error = %e, "the metrics listener stopped");
                }
            })
        });
        let mut http = http1::Builder::new();
        http.timer(TokioTimer::new())
            .header_read_timeout(state.config.header_read_timeout)
            .keep_alive(true);
        let graceful = GracefulShutdown::new();
        let sweeper = tokio::spawn(sweep(state.clone()));
        let store_tasks = state.store.as_ref().map(|s| s.start()).unwrap_or_default();

        let open = Arc::clone(&state.metrics);
        let accept = |stream: tokio::net::TcpStream, permit: OwnedSemaphorePermit| {
            // Events are small and must not wait for Nagle.
            let _ = stream.set_nodelay(true);
            let svc = TowerToHyperService::new(router.clone());
            let conn = http.serve_connection(TokioIo::new(stream), svc);
            let conn = graceful.watch(conn);
            let open = Arc::clone(&open);
            open.connections_open.inc();
            tokio::spawn(async move {
                if let Err(e) = conn.await {
                    tracing::debug!(error = %e, "connection ended with an error");
                }
                open.connections_open.dec();
                drop(permit);
            });
        };

        accept_until_drained(&listener, &state, accept).await;
        drop(listener);
        // Solves being cut send `done` within their grace.
        let until = tokio::time::Instant::now() + FINISH_GRACE;
        while !state.registry.running().is_empty() && tokio::time::Instant::now() < until {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        if tokio::time::timeout(FINISH_GRACE, graceful.shutdown())
            .await
            .is_err()
        {
            tracing::warn!("some connections did not finish in time");
        }
        sweeper.abort();
        store_tasks.iter().for_each(JoinHandle::abort);
        if let Some(t) = metrics_task {
            t.abort();
        }
        tracing::info!(%addr, "stopped");
        Ok(())
    }
}

/// Accepts connections while serving and while draining, until no solve runs or the drain
/// bound is reached (then running solves are cut). At most `--max-connections` are open at
/// once: at the limit none is accepted (new ones wait in the kernel's backlog) until one
/// closes, so that a flood of idle or slow clients cannot take every file descriptor.
async fn accept_until_drained(
    listener: &TcpListener,
    state: &AppState,
    mut accept: impl FnMut(tokio::net::TcpStream, OwnedSemaphorePermit),
) {
    let slots = Arc::new(Semaphore::new(state.config.max_connections));
    let mut stage = state.stage.subscribe();
    let mut drain_bound = None;
    loop {
        let bound = async {
            match drain_bound {
                Some(at) => tokio::time::sleep_until(at).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            (permit, accepted) = next_connection(listener, &slots) => match (permit, accepted) {
                (Some(permit), Ok((stream, _peer))) => accept(stream, permit),
                (None, _) => break,
                (Some(_), Err(e)) => {
                    // Out of file descriptors, typically: back off instead of spinning.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            },
            changed = stage.changed() => {
                if changed.is_err() {
                    break;
                }
                let now = *stage.borrow_and_update();
                if now >= Stage::Draining && drain_bound.is_none() {
                    let longest = Duration::from_secs_f64(state.config.deadline_max_s);
                    drain_bound =
                        Some(tokio::time::Instant::now() + longest + Duration::from_secs(2));
                    let running = state.registry.running().len();
                    tracing::info!(running, "draining: new solves refused");
                    if let Some(store) = &state.store {
                        // Another replica takes them over; this one's streams follow it.
                        store.hand_over_all();
                    }
                }
            }
            () = tokio::time::sleep(Duration::from_millis(20)), if drain_bound.is_some() => {
                if state.registry.running().is_empty() {
                    break;
                }
            }
            () = bound => {
                tracing::warn!("drain bound reached: cutting running solves");
                ShutdownHandle(state.clone()).cut();
                break;
            }
        }
    }
}

/// The next connection, once a connection slot is free (`None`: the slots are closed).
async fn next_connection(
    listener: &TcpListener,
    slots: &Arc<Semaphore>,
) -> (
    Option<OwnedSemaphorePermit>,
    std::io::Result<(tokio::net::TcpStream, SocketAddr)>,
) {
    let permit = Arc::clone(slots).acquire_owned().await.ok();
    (permit, listener.accept().await)
}

/// Forgets finished solves after their retention.
async fn sweep(state: AppState) {
    let every =
        (state.config.retain / 4).clamp(Duration::from_millis(250), Duration::from_secs(30));
    let mut tick = tokio::time::interval(every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        let gone = state.registry.sweep(std::time::Instant::now());
        if gone > 0 {
            tracing::debug!(
                gone,
                kept = state.registry.len(),
                "finished solves forgotten"
            );
        }
    }
}
