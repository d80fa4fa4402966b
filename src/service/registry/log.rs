//! What a solve has said so far: its [`Log`] of events and `done`, what readers may see of
//! it ([`Gate`]), and the records the event store keeps ([`Record`]).

use super::policy::Rank;
use crate::wire::StreamPolicy;
use lumberjack_core::model::Plan;
use std::sync::Arc;
use std::time::Instant;

use crate::wire::{AdvisoryDto, AlternativeDto, DoneDto, RungBoundDto};

/// What a log shows its readers (streams, `GET`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gate {
    /// Everything, as soon as it is in the log: no shared store, a mirrored solve, or a
    /// store that could not be reached (the replica then serves its own streams from memory).
    Open,
    /// The first `events` events, and `done` once `done` is true: what the store holds.
    Durable { events: usize, done: bool },
}

/// An advisory as sent: the numbers the log needs and the JSON of it, rendered once for every
/// client. The JSON is opaque here: a mirrored advisory comes from the store as it was sent.
#[derive(Debug)]
pub struct SentAdvisory {
    pub seq: u64,
    /// False for a best effort.
    pub separated: bool,
    pub extra_fuel_kg: f64,
    pub cost_g: i64,
    pub proven_optimal: bool,
    pub json: String,
    /// Its orders, when this replica solved it (for a superseding solve and the store).
    pub plan: Option<Arc<Plan>>,
}

impl SentAdvisory {
    /// Its numbers that rank it in the stream.
    pub(super) fn rank(&self) -> Rank {
        Rank {
            separated: self.separated,
            extra_fuel_kg: self.extra_fuel_kg,
            cost_g: self.cost_g,
            proven_optimal: self.proven_optimal,
        }
    }
}

/// An alternative as sent (issue 24): its data, and its JSON as streamed.
#[derive(Debug, Clone, PartialEq)]
pub struct SentAlternative {
    pub dto: AlternativeDto,
    pub json: String,
}

/// One event of a solve's log.
#[derive(Debug, Clone)]
pub enum Event {
    Advisory(Arc<SentAdvisory>),
    /// An `alternative` event: the latest plan of one label (issue 24).
    Alternative(Arc<SentAlternative>),
    /// `ProgressDto` JSON.
    Progress(Arc<str>),
    /// `{"message": ...}` JSON.
    Error(Arc<str>),
    /// `RefusedDto` JSON: an advisory the independent check refused, in its place.
    Warning(Arc<str>),
}

impl Event {
    /// Its JSON, as sent.
    pub fn json(&self) -> &str {
        match self {
            Event::Advisory(a) => &a.json,
            Event::Alternative(a) => &a.json,
            Event::Progress(j) | Event::Error(j) | Event::Warning(j) => j,
        }
    }
}

/// The end of a solve.
#[derive(Debug, Clone)]
pub struct Done {
    pub dto: DoneDto,
    pub at: Instant,
}

/// What a solve has said so far.
#[derive(Debug)]
pub struct Log {
    pub events: Vec<Event>,
    pub latest: Option<Arc<SentAdvisory>>,
    pub advisories: u64,
    pub first_extra_fuel_kg: Option<f64>,
    pub done: Option<Done>,
    pub gate: Gate,
    /// The latest discretisation bound a progress event carried.
    pub bound: Option<RungBoundDto>,
    /// When a new advisory replaces the last one sent.
    pub(super) policy: StreamPolicy,
    /// The best advisory found but not sent yet.
    pub(super) held: Option<Held>,
    /// When the last advisory was sent by this replica.
    pub(super) last_sent_at: Option<Instant>,
    /// The plan of the last advisory sent (what a controller may be giving): this
    /// replica's, or the store's for a mirror.
    pub(super) best_plan: Option<Arc<Plan>>,
    /// The latest alternative sent of each label, and how many were sent.
    pub(super) alternatives: Vec<Arc<SentAlternative>>,
    pub(super) alternatives_sent: u64,
}

impl Default for Log {
    fn default() -> Self {
        Self {
            events: Vec::new(),
            latest: None,
            advisories: 0,
            first_extra_fuel_kg: None,
            done: None,
            gate: Gate::Open,
            bound: None,
            policy: StreamPolicy::EVERY,
            held: None,
            last_sent_at: None,
            best_plan: None,
            alternatives: Vec::new(),
            alternatives_sent: 0,
        }
    }
}

impl Log {
    /// The latest bound against the latest advisory: its gap as of now.
    pub fn bound_now(&self) -> Option<RungBoundDto> {
        let bound = self.bound.as_ref()?;
        Some(match &self.latest {
            Some(a) => bound.with_best(a.cost_g),
            None => bound.clone(),
        })
    }

    /// The events readers may see, in order.
    pub fn visible_events(&self) -> &[Event] {
        match self.gate {
            Gate::Open => &self.events,
            Gate::Durable { events, .. } => self.events.get(..events).unwrap_or(&self.events),
        }
    }

    /// The `done` readers may see: only after every event before it.
    pub fn visible_done(&self) -> Option<&Done> {
        match self.gate {
            Gate::Open => self.done.as_ref(),
            Gate::Durable { events, done } => self
                .done
                .as_ref()
                .filter(|_| done && events >= self.events.len()),
        }
    }

    /// The best advisory readers may see.
    pub fn visible_latest(&self) -> Option<&Arc<SentAdvisory>> {
        self.visible_events().iter().rev().find_map(|e| match e {
            Event::Advisory(a) => Some(a),
            _ => None,
        })
    }

    /// Advisories the independent check refused that readers may see (`warning` events).
    pub fn visible_refused(&self) -> usize {
        self.visible_events()
            .iter()
            .filter(|e| matches!(e, Event::Warning(_)))
            .count()
    }

    /// Visible advisories with `seq` above `after`, in order.
    pub fn advisories_after(&self, after: u64) -> impl Iterator<Item = &Arc<SentAdvisory>> {
        self.visible_events().iter().filter_map(move |e| match e {
            Event::Advisory(a) if a.seq > after => Some(a),
            _ => None,
        })
    }
}

/// One record of a solve's log as the store keeps it (and as a mirror applies it).
#[derive(Debug, Clone)]
pub enum Record {
    Event(Event),
    Done(DoneDto),
}

/// An advisory not sent yet: sent when `due` (if set) or before `done`, unless a better one
/// is sent first.
#[derive(Debug)]
pub(super) struct Held {
    pub(super) dto: AdvisoryDto,
    pub(super) plan: Option<Arc<Plan>>,
    /// When it is to be sent: it saves enough but came too soon after the last one sent.
    /// `None`: it saves too little, and waits for `done` (or a better one).
    pub(super) due: Option<Instant>,
}
