//! The wire format of `api/openapi.yaml`: request documents and event payloads, shared by the
//! service and the offline `solve` command. The wire is not the model: requests are parsed
//! here (every error with the JSON pointer of its field) and converted into the core's
//! [`ConflictSpec`], whose validation gives the semantic errors; core results are turned into
//! event payloads here.
//!
//! Time and directions on the wire. The picture a request describes was taken at its
//! `state_time` ([`WireTime`], RFC 3339; the arrival when left out), and every `t_s` counts
//! from it; each order also carries `at`, its UTC instant. The core keeps `t_s` only and reads
//! no clock: the instants are added here, from an [`AdvisoryContext`]. With a lat/lon request
//! the headings and tracks that go out are true at their point, and a `track_deg` that comes
//! in is taken as true at its aircraft: the core works in the plane of its projection, whose
//! north is true only at the centre ([`LocalProjection::true_from_plane_deg`]). Winds are
//! taken as true at the projection's centre, where plane and true directions agree: one wind
//! for the whole conflict, as the core flies it.
//!
//! `time` (instants), `names` (the wire's enums), `request` (documents in, parsed and
//! converted), `event` (payloads out) and `choice` (the controller's choice, issue 24: the
//! movers, alternatives, the what-if probe); the parent re-exports all five, so callers say
//! `wire::ConflictRequest`.

mod choice;
mod event;
mod names;
mod request;
mod time;

pub use choice::*;
pub use event::*;
pub use names::*;
pub use request::*;
pub use time::*;
