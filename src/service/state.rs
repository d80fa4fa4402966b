//! The state every handler shares: settings, solves, admission, metrics and the shutdown
//! stage. Cheap to clone (one `Arc`). Holds no logic beyond small accessors.

use std::sync::Arc;

use tokio::sync::watch;

use super::config::Config;
use super::metrics::Metrics;
use super::pool::Pool;
use super::registry::Registry;

/// Where the service is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    Serving,
    /// Not ready, refusing new solves, letting running ones reach their deadline.
    Draining,
    /// Cutting running solves short (done reason `shutdown`).
    Cutting,
}

#[derive(Debug)]
pub struct Shared {
    pub config: Config,
    pub registry: Registry,
    pub pool: Pool,
    pub metrics: Arc<Metrics>,
    pub stage: watch::Sender<Stage>,
}

#[derive(Debug, Clone)]
pub struct AppState(pub Arc<Shared>);

impl std::ops::Deref for AppState {
    type Target = Shared;

    fn deref(&self) -> &Shared {
        &self.0
    }
}

impl AppState {
    pub fn new(config: Config) -> Self {
        let pool = Pool::new(config.max_concurrent_solves, config.workers);
        Self(Arc::new(Shared {
            registry: Registry::new(config.retain),
            pool,
            metrics: Arc::new(Metrics::new()),
            stage: watch::Sender::new(Stage::Serving),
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
