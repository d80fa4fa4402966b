//! The independent check of what a replica reads from the store: every advisory of a solve
//! run (or begun) on another replica is verified ([`crate::service::verify`]) against the
//! stored request, read again as it was first read (its picture's age kept), before this
//! replica sends it, be it as a mirror or taking the solve over. An advisory refused becomes
//! a `warning` event in its place, at the same index of the log, so that the log stays the
//! store's copy and a takeover never starts from a refused incumbent.
//!
//! The check is CPU work: it runs on a blocking thread, never on the runtime's. This module
//! does not talk to the store and does not write a log: it turns records into records.

use std::sync::Arc;

use lumberjack_core::model::Limits;

use super::redis_log::Meta;
use crate::service::metrics::Metrics;
use crate::service::registry::{Event, Record, SentAdvisory, SentAlternative};
use crate::service::verify::{verify, VerifySpec};
use crate::wire::{
    self, AdvisoryDto, ParsedRequest, RefusedCheck, RefusedDto, RefusedSource, RequestError,
};

/// The request the store keeps as `meta`, read as it was first read (its picture's age kept,
/// its deadline the one it was given): once per solve a replica mirrors or takes over.
pub fn read_stored(
    meta: &Meta,
    deadline_max_s: f64,
    limits: &Limits,
) -> Result<ParsedRequest, RequestError> {
    let max_deadline_s = meta.deadline_s.max(deadline_max_s);
    wire::parse_stored_request(&meta.body, max_deadline_s, limits, meta.state_age_s).map(|p| {
        ParsedRequest {
            deadline_s: meta.deadline_s,
            ..p
        }
    })
}

/// The spec every stored advisory of one solve is checked against.
#[derive(Debug)]
pub struct StoredCheck {
    /// Why there is none: the request cannot be read here (another version accepted it).
    spec: Result<VerifySpec, String>,
}

impl StoredCheck {
    /// The check of a request this replica has parsed (its own, or the store's read once).
    pub fn new(parsed: &ParsedRequest) -> Self {
        Self {
            spec: Ok(VerifySpec::new(&parsed.request, &parsed.conflict)),
        }
    }

    /// The check of the solve whose stored request read as `read` ([`read_stored`]).
    pub fn of(read: &Result<ParsedRequest, RequestError>) -> Self {
        match read {
            Ok(parsed) => Self::new(parsed),
            Err(e) => Self {
                spec: Err(format!("the stored request cannot be read here: {e}")),
            },
        }
    }

    /// Why `a` may not be sent, if it may not.
    fn refusal(&self, a: &SentAdvisory) -> Option<(RefusedCheck, String)> {
        let spec = match &self.spec {
            Ok(spec) => spec,
            Err(why) => return Some((RefusedCheck::Unchecked, why.clone())),
        };
        let dto = match AdvisoryDto::from_json(&a.json) {
            Ok(dto) => dto,
            Err(e) => return Some((RefusedCheck::Malformed, format!("unreadable: {e}"))),
        };
        if dto.seq != a.seq || dto.cost_g != a.cost_g {
            let why = "its JSON is not the advisory the store indexes (seq or cost differ)";
            return Some((RefusedCheck::Malformed, why.into()));
        }
        verify(spec, &dto).err().map(|e| (e.check(), e.to_string()))
    }

    /// Why alternative `a` may not be sent, if it may not: its plan is checked as an
    /// advisory is.
    fn alternative_refusal(&self, a: &SentAlternative) -> Option<(RefusedCheck, String)> {
        let spec = match &self.spec {
            Ok(spec) => spec,
            Err(why) => return Some((RefusedCheck::Unchecked, why.clone())),
        };
        verify(spec, &a.dto.advisory).err().map(|e| {
            (
                e.check(),
                format!("alternative {}: {e}", a.dto.label.as_str()),
            )
        })
    }

    /// `records` with every advisory the check refuses replaced by its `warning`.
    pub fn records(
        &self,
        id: &str,
        records: Vec<Record>,
        elapsed_ms: u64,
        metrics: &Metrics,
    ) -> Vec<Record> {
        records
            .into_iter()
            .map(|r| match r {
                Record::Event(Event::Advisory(a)) => match self.refusal(&a) {
                    None => Record::Event(Event::Advisory(a)),
                    Some((check, message)) => {
                        metrics.verify_failures.inc();
                        tracing::error!(conflict_id = %id, seq = a.seq, ?check, error = %message,
                            "advisory from the event store failed the independent re-check; not sent");
                        Record::Event(Event::Warning(warning_json(&a, check, message, elapsed_ms)))
                    }
                },
                Record::Event(Event::Alternative(a)) => match self.alternative_refusal(&a) {
                    None => Record::Event(Event::Alternative(a)),
                    Some((check, message)) => {
                        metrics.verify_failures.inc();
                        tracing::error!(conflict_id = %id, label = a.dto.label.as_str(), ?check,
                            error = %message,
                            "alternative from the event store failed the independent re-check; not sent");
                        let adv = &a.dto.advisory;
                        let dto = RefusedDto {
                            source: RefusedSource::Store,
                            seq: None,
                            solver: Some(adv.solver),
                            cost_g: adv.cost_g,
                            extra_fuel_kg: adv.extra_fuel_kg,
                            separated: adv.separated,
                            check,
                            message,
                            elapsed_ms,
                        };
                        let json = serde_json::to_string(&dto).unwrap_or_else(|_| "{}".into());
                        Record::Event(Event::Warning(json.into()))
                    }
                },
                other => other,
            })
            .collect()
    }
}

/// [`StoredCheck::records`] on a blocking thread.
pub async fn checked(
    check: Arc<StoredCheck>,
    id: String,
    records: Vec<Record>,
    elapsed_ms: u64,
    metrics: Arc<Metrics>,
) -> Vec<Record> {
    if !records
        .iter()
        .any(|r| matches!(r, Record::Event(Event::Advisory(_) | Event::Alternative(_))))
    {
        return records;
    }
    let job = move || check.records(&id, records, elapsed_ms, &metrics);
    // A panic in the check is a refusal of everything: nothing unchecked goes out.
    tokio::task::spawn_blocking(job).await.unwrap_or_default()
}

fn warning_json(
    a: &SentAdvisory,
    check: RefusedCheck,
    message: String,
    elapsed_ms: u64,
) -> Arc<str> {
    // None: the stored copy does not even read as an advisory.
    let solver = AdvisoryDto::from_json(&a.json).ok().map(|d| d.solver);
    let dto = RefusedDto {
        source: RefusedSource::Store,
        seq: Some(a.seq),
        solver,
        cost_g: a.cost_g,
        extra_fuel_kg: a.extra_fuel_kg,
        separated: a.separated,
        check,
        message,
        elapsed_ms,
    };
    serde_json::to_string(&dto)
        .unwrap_or_else(|_| "{}".into())
        .into()
}
