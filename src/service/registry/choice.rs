//! The controller's choice in a solve's log (issue 24): the `alternative` events, the latest
//! of each label (for the summaries every advisory carries, and for a stream that starts
//! late), and the rule each label's stream keeps: never worse than the last one sent of
//! its label, never the same one again, never with an order due within `reaction_s`.

use std::sync::Arc;

use super::log::{Event, Log, SentAlternative};
use super::solve::Solve;
use crate::wire::{AlternativeDto, AlternativeSummaryDto, WireTime};

impl Log {
    /// The latest visible alternative of each label, in the order they were sent.
    pub fn visible_alternatives(&self) -> Vec<&Arc<SentAlternative>> {
        let mut out: Vec<&Arc<SentAlternative>> = Vec::new();
        for e in self.visible_events().iter().rev() {
            if let Event::Alternative(a) = e {
                if out.iter().all(|o| o.dto.label != a.dto.label) {
                    out.push(a);
                }
            }
        }
        out.reverse();
        out
    }

    /// The summaries an advisory of `extra_fuel_kg` carries: the latest of each label.
    pub(super) fn alternative_summaries(&self, extra_fuel_kg: f64) -> Vec<AlternativeSummaryDto> {
        self.alternatives
            .iter()
            .map(|a| a.dto.summary(extra_fuel_kg))
            .collect()
    }
}

impl Solve {
    /// Appends an `alternative` event when `dto` is better by its label's measure than the
    /// last one sent of its label and none of its orders is due within `reaction_s` of now;
    /// stamped here as advisories are, against the advisory shown. True when sent.
    pub fn push_alternative(&self, mut dto: AlternativeDto) -> bool {
        self.log.send_if_modified(|log| {
            if log.done.is_some() || self.is_handed_over() {
                return false;
            }
            let same = log
                .alternatives
                .iter()
                .position(|a| a.dto.label == dto.label);
            if same.is_some_and(|k| log.alternatives[k].dto.rank() <= dto.rank()) {
                return false;
            }
            let now = WireTime::now();
            if dto.advisory.too_late_to_send_at(now) {
                return false;
            }
            dto.alternative_seq = log.alternatives_sent + 1;
            dto.advisory.elapsed_ms = self.elapsed_ms();
            dto.advisory.emitted_at = now;
            dto.against_seq = log.latest.as_ref().map(|a| a.seq);
            dto.extra_fuel_kg = log
                .latest
                .as_ref()
                .map(|a| dto.advisory.extra_fuel_kg - a.extra_fuel_kg);
            let Ok(json) = serde_json::to_string(&dto) else {
                return false;
            };
            log.alternatives_sent += 1;
            let sent = Arc::new(SentAlternative { dto, json });
            match same {
                Some(k) => log.alternatives[k] = Arc::clone(&sent),
                None => log.alternatives.push(Arc::clone(&sent)),
            }
            log.events.push(Event::Alternative(sent));
            true
        })
    }
}
