//! The HTTP service (`lumberjack serve`): a controller POSTs a conflict and receives better
//! and better advisories over server-sent events until the deadline. Glue around the core's
//! anytime driver; the API is `api/openapi.yaml`.
//!
//! Code map:
//! - [`config`]: flags and environment, validated once ([`ServeArgs`] -> [`Config`]).
//! - [`routes`]: the router ([`app`]) and the handlers; input is checked here, at the edge
//!   (the document itself by [`wire::parse_request`](crate::wire::parse_request)).
//! - [`pool`]: the [`Launcher`](pool::Launcher) a handler submits a parsed job to: admission
//!   (solve slots), one dedicated thread per solve, the sink, the supervisor that sends
//!   `done` by the deadline. [`job`]: what a solve thread runs (the runner seam).
//! - [`state`]: what every handler shares; [`stage`]: serving, draining, cutting.
//! - [`verify`]: the independent re-check every advisory passes before it is sent.
//! - [`probe`]: `POST /v1/probe` past its parse: the core's what-if probe on a blocking
//!   thread, its answer checked by [`verify`] (issue 24).
//! - [`registry`]: solves by id and their event logs (`watch` channels), retention.
//! - [`sse`]: a log as an event stream; a POST stream's drop cancels its solve.
//! - [`error`]: `ApiError`, the problem+json answers. [`metrics`]: Prometheus.
//! - [`auth`]: bearer tokens with scopes (`read`, `write`, `admin`) and whose a solve is.
//! - [`memory`]: the process's memory limit (flag, cgroup, RAM) and resident memory.
//! - [`store`]: the event store shared by replicas (`--event-store`): journal, mirrors,
//!   leases and takeover, cancel across replicas. Absent by default (memory only).
//! - [`server`]: the socket, timeouts, the connection limit and graceful shutdown.
//!   [`assets`]: the display.
//!
//! Dependencies point one way: `server` -> `routes` -> `state` -> `store` -> `pool` ->
//! {`registry`, `verify`, `job`, `stage`, `config`} -> {`metrics`, `auth`, `memory`} (`sse`,
//! `error` and `probe` serve `routes`, `probe` checking with `verify`); `assets`, `auth`, `error`, `job`, `memory`, `stage` and `verify`
//! import nothing of the service.
//!
//! **Architecture Invariant:** no search runs on a tokio thread; handlers and streams only
//! read logs and flip flags. **Architecture Invariant:** an advisory reaches a client only
//! after [`verify`] has accepted it, and `extra_fuel_kg` never rises along a log.

pub mod assets;
pub mod auth;
pub mod config;
pub mod error;
pub mod job;
pub mod memory;
pub mod metrics;
pub mod pool;
pub mod probe;
pub mod registry;
pub mod routes;
pub mod server;
pub mod sse;
pub mod stage;
pub mod state;
pub mod store;
pub mod verify;

use std::io::Write;

pub use config::{Config, LogFormat, ServeArgs};
pub use routes::app;
pub use server::Server;
pub use state::{AppState, ShutdownHandle};

/// Runs the service until SIGTERM or Ctrl-C (a second one cuts running solves short), then
/// returns `Ok` once every stream has ended. Builds its own tokio runtime.
pub fn serve(args: ServeArgs) -> anyhow::Result<()> {
    let config = Config::try_from(args)?;
    init_tracing(config.log_format)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("lumberjack-io")
        .build()?;
    runtime.block_on(async move {
        tracing::info!(config = ?config, "starting");
        let server = Server::bind(config).await?;
        let addr = server.local_addr();
        // The one line on stdout: scripts and the browser test read the real port from it.
        let mut out = std::io::stdout().lock();
        writeln!(out, "listening on http://{addr}")?;
        out.flush()?;
        drop(out);
        tracing::info!(%addr, "listening");
        if let Some(metrics) = server.metrics_addr() {
            tracing::info!(%metrics, "metrics listening");
        }
        tokio::spawn(signals(server.shutdown_handle()));
        server.run().await
    })
}

fn init_tracing(format: LogFormat) -> anyhow::Result<()> {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    // Logs go to stderr: stdout carries only the `listening on` line.
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let installed = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder
            .json()
            .flatten_event(true)
            .with_current_span(true)
            .try_init(),
    };
    installed.map_err(|e| anyhow::anyhow!("cannot install the logger: {e}"))
}

/// First SIGTERM or Ctrl-C: drain. Each later one: cut running solves short.
#[cfg(unix)]
async fn signals(handle: ShutdownHandle) {
    use tokio::signal::unix::{signal, SignalKind};
    let mut term = match signal(SignalKind::terminate()) {
        Ok(s) => s,
        Err(e) => {
            tracing::error!(error = %e, "cannot listen for SIGTERM");
            return;
        }
    };
    loop {
        tokio::select! {
            r = tokio::signal::ctrl_c() => {
                if let Err(e) = r {
                    tracing::error!(error = %e, "cannot listen for Ctrl-C");
                    return;
                }
            }
            _ = term.recv() => {}
        }
        tracing::info!("shutdown signal received");
        handle.escalate();
    }
}

#[cfg(not(unix))]
async fn signals(handle: ShutdownHandle) {
    while tokio::signal::ctrl_c().await.is_ok() {
        tracing::info!("shutdown signal received");
        handle.escalate();
    }
}
