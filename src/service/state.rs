//! The state every handler shares: settings, solves, the solver (admission and solve
//! threads), metrics, the shutdown stage and the shared event store if there is one. Cheap to clone (one `Arc`). Holds no logic
//! beyond small accessors and the stage's one-way moves.

use std::sync::Arc;

use tokio::sync::{watch, Semaphore};

use super::auth::Tokens;
use super::config::Config;
use super::metrics::Metrics;
use super::pool::Launcher;
use super::registry::Registry;
use super::stage::Stage;
use super::store::Store;

/// What [`AppState`] points to.
#[derive(Debug)]
pub struct ServiceState {
    pub config: Config,
    pub registry: Arc<Registry>,
    pub launcher: Arc<Launcher>,
    pub metrics: Arc<Metrics>,
    pub stage: watch::Sender<Stage>,
    /// Who may do what: `--auth-tokens`, and `--auth-token` as an admin one.
    pub tokens: Tokens,
    /// The shared event store (`--event-store`); `None`: this process alone, in memory.
    pub store: Option<Arc<Store>>,
    /// One permit per probe running (`POST /v1/probe`), `--workers` of them: a probe holds
    /// no solve slot, so this is what keeps a burst of probes from taking every core.
    pub probes: Arc<Semaphore>,
}

#[derive(Debug, Clone)]
pub struct AppState(pub Arc<ServiceState>);

impl std::ops::Deref for AppState {
    type Target = ServiceState;

    fn deref(&self) -> &ServiceState {
        &self.0
    }
}

impl AppState {
    pub fn new(config: Config) -> Self {
        let registry = Registry::new(config.retain);
        let registry = Arc::new(match config.event_store {
            Some(_) => registry.gated(),
            None => registry,
        });
        let metrics = Arc::new(Metrics::new());
        let stage = watch::Sender::new(Stage::Serving);
        let launcher = Arc::new(Launcher::new(
            &config,
            Arc::clone(&registry),
            Arc::clone(&metrics),
            stage.subscribe(),
        ));
        // Logs take memory too: counted in the account the solves draw on (issue 22).
        registry.count_logs_in(Arc::clone(launcher.memory()));
        let store = config.event_store.as_ref().map(|at| {
            Arc::new(Store::new(
                at,
                &config,
                Arc::clone(&registry),
                Arc::clone(&launcher),
                Arc::clone(&metrics),
            ))
        });
        let tokens = match &config.auth_token {
            Some(t) => config.tokens.clone().with_admin(t),
            None => config.tokens.clone(),
        };
        let probes = Arc::new(Semaphore::new(config.workers));
        Self(Arc::new(ServiceState {
            probes,
            tokens,
            registry,
            launcher,
            metrics,
            stage,
            store,
            config,
        }))
    }

    pub fn stage(&self) -> Stage {
        *self.stage.borrow()
    }

    pub fn is_draining(&self) -> bool {
        self.stage() != Stage::Serving
    }
}

/// Moves the service towards shutdown; a stage is never left for an earlier one.
#[derive(Debug, Clone)]
pub struct ShutdownHandle(pub(super) AppState);

impl ShutdownHandle {
    /// Readiness false, new solves refused, running ones finish by their deadline.
    pub fn drain(&self) {
        self.advance(Stage::Draining);
    }

    /// Running solves are cut short now.
    pub fn cut(&self) {
        self.advance(Stage::Cutting);
    }

    /// The next stage: drain, then cut (what a second signal does).
    pub fn escalate(&self) {
        let next = if self.0.stage() == Stage::Serving {
            Stage::Draining
        } else {
            Stage::Cutting
        };
        self.advance(next);
    }

    fn advance(&self, to: Stage) {
        self.0.stage.send_if_modified(|s| {
            if *s < to {
                *s = to;
                true
            } else {
                false
            }
        });
    }
}
