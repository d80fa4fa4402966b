//! The state every handler shares: settings, solves, the solver (admission and solve
//! threads), metrics and the shutdown stage. Cheap to clone (one `Arc`). Holds no logic
//! beyond small accessors and the stage's one-way moves.

use std::sync::Arc;

use tokio::sync::watch;

use super::config::Config;
use super::metrics::Metrics;
use super::pool::Launcher;
use super::registry::Registry;
use super::stage::Stage;

/// What [`AppState`] points to.
#[derive(Debug)]
pub struct ServiceState {
    pub config: Config,
    pub registry: Arc<Registry>,
    pub launcher: Launcher,
    pub metrics: Arc<Metrics>,
    pub stage: watch::Sender<Stage>,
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
        let registry = Arc::new(Registry::new(config.retain));
        let metrics = Arc::new(Metrics::new());
        let stage = watch::Sender::new(Stage::Serving);
        let launcher = Launcher::new(
            &config,
            Arc::clone(&registry),
            Arc::clone(&metrics),
            stage.subscribe(),
        );
        Self(Arc::new(ServiceState {
            registry,
            launcher,
            metrics,
            stage,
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
