//! Where the service is in its life ([`Stage`]): the value of the `watch` channel that the
//! server, the admission and every solve's supervisor read. A leaf: it imports nothing of the
//! service, so that whoever reads the stage does not depend on whoever moves it.

/// Where the service is in its life; it only ever moves forward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    Serving,
    /// Not ready, refusing new solves, letting running ones reach their deadline.
    Draining,
    /// Cutting running solves short (done reason `shutdown`).
    Cutting,
}
