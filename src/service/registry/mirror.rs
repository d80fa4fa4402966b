//! A solve's part in the shared event store (`--event-store`): its log is also the local
//! copy of what the store holds. A solve this replica runs is *gated* ([`Gate`]): readers
//! see an event only once the store has it, so that a client never holds an advisory that another replica, taking the
//! solve over, could not replay; a solve another replica runs is *mirrored* here from the
//! store ([`Solve::apply`]), with the seq numbers the store gave it. A solve may be *handed
//! over* ([`Solve::hand_over`]): from then on its own thread can add nothing, and only the
//! store's records reach the log.

use super::{Done, Event, Gate, Record, Solve};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

use crate::wire::{DoneDto, DoneReason};

impl Solve {
    /// Readers see only what the store holds ([`Gate::Durable`]) from now on: what the log
    /// holds now, and what the store confirms next.
    pub fn hold_until_durable(&self) {
        self.log.send_modify(|log| {
            log.gate = Gate::Durable {
                events: log.events.len(),
                done: false,
            };
        });
    }

    /// The store holds the first `events` events (and `done`, when `done`). A gate that is
    /// open stays open, and a gate never hides what it showed (after an outage readers may
    /// have seen more than the store holds: the journal writes it next).
    pub fn mark_durable(&self, events: usize, done: bool) {
        self.log.send_if_modified(|log| match log.gate {
            Gate::Open => false,
            Gate::Durable {
                events: shown,
                done: done_shown,
            } => {
                log.gate = Gate::Durable {
                    events: events.max(shown),
                    done: done || done_shown,
                };
                true
            }
        });
    }

    /// Readers see nothing more than they may have seen already until the store confirms it
    /// ([`Solve::mark_durable`]): an open gate closes on what the log holds now. True if it
    /// was open (an owner whose lease may have run out stops streaming until it has heard
    /// from the store again).
    pub fn hold_what_is_shown(&self) -> bool {
        self.log.send_if_modified(|log| {
            if log.gate != Gate::Open {
                return false;
            }
            log.gate = Gate::Durable {
                events: log.events.len(),
                done: log.done.is_some(),
            };
            true
        })
    }

    /// Ends the solve here with an `error` event (`error_json`) after what readers were shown,
    /// dropping what they were not (the store never confirmed it): a replica that can no
    /// longer reach the store ends its readers' wait. None if `done` was shown already.
    pub fn abandon(&self, error_json: String) -> Option<DoneDto> {
        let (shown, done_shown) =
            self.read(|log| (log.visible_events().len(), log.visible_done().is_some()));
        if done_shown {
            return None;
        }
        self.hand_over();
        self.truncate_to(shown);
        self.apply(Record::Event(Event::Error(error_json.into())));
        self.close(DoneReason::Error)
    }

    /// Readers see everything in the log from now on (the store is out of reach).
    pub fn open_gate(&self) {
        self.log.send_if_modified(|log| {
            let closed = log.gate != Gate::Open;
            log.gate = Gate::Open;
            closed
        });
    }

    /// Stops this replica's part in the solve: the driver is told to stop and nothing it
    /// pushes is taken from now on; only [`Solve::apply`] adds to the log.
    pub fn hand_over(&self) {
        self.log
            .send_modify(|_| self.handed_over.store(true, Ordering::Relaxed));
        self.stop_driver();
    }

    /// Forgets every event from `len` on (the store never took them: another replica
    /// continues from there), so that the log is the store's again.
    pub fn truncate_to(&self, len: usize) {
        self.log.send_modify(|log| {
            log.events.truncate(len);
            log.latest = log.events.iter().rev().find_map(|e| match e {
                Event::Advisory(a) => Some(Arc::clone(a)),
                _ => None,
            });
            log.advisories = log.latest.as_ref().map_or(0, |a| a.seq);
            log.done = None;
            log.gate = Gate::Open;
        });
    }

    /// Takes the solve back after [`Solve::hand_over`] (this replica resumes it).
    pub fn take_back(&self) {
        self.log
            .send_modify(|_| self.handed_over.store(false, Ordering::Relaxed));
        // `hand_over` stopped the old driver through the flag; the new one starts clear,
        // unless the solve was cancelled meanwhile.
        if self.cancel_cause().is_none() {
            self.cancel.store(false, Ordering::Relaxed);
        }
    }

    pub fn is_handed_over(&self) -> bool {
        self.handed_over.load(Ordering::Relaxed)
    }

    /// How many events the log holds (the store's index of the next one).
    pub fn len(&self) -> usize {
        self.log.borrow().events.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// What the log holds from event `from` on, as records (with `done` last, if over).
    pub fn records_from(&self, from: usize) -> (Vec<Event>, Option<DoneDto>) {
        let log = self.log.borrow();
        let events = log.events.get(from..).unwrap_or_default().to_vec();
        (events, log.done.as_ref().map(|d| d.dto.clone()))
    }

    /// Adds a record read from the store, as it was sent (its seq, its JSON). Nothing is
    /// added after `done`.
    pub fn apply(&self, record: Record) {
        self.log.send_if_modified(|log| {
            if log.done.is_some() {
                return false;
            }
            match record {
                Record::Event(event) => {
                    if let Event::Advisory(a) = &event {
                        log.advisories = log.advisories.max(a.seq);
                        log.first_extra_fuel_kg.get_or_insert(a.extra_fuel_kg);
                        log.latest = Some(Arc::clone(a));
                    }
                    log.events.push(event);
                }
                Record::Done(dto) => {
                    if let Some(by) = &dto.superseded_by {
                        let _first = self.superseded_by.set(by.clone());
                    }
                    log.done = Some(Done {
                        dto,
                        at: Instant::now(),
                    });
                    self.count_retained(log);
                }
            }
            true
        });
        self.hold_changed.notify_one();
    }

    /// Ends the solve here without metrics (a mirror whose store is gone for good, or a
    /// solve found over when taken over): the `done` is this replica's word only.
    pub fn close(&self, reason: DoneReason) -> Option<DoneDto> {
        let dto = self.read(|log| DoneDto {
            reason,
            elapsed_ms: self.elapsed_ms(),
            advisories: log.advisories,
            superseded_by: self.superseded_by.get().cloned(),
        });
        let was_open = !self.is_done();
        self.apply(Record::Done(dto.clone()));
        was_open.then_some(dto)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::metrics::Metrics;
    use crate::service::registry::fixtures::adv;
    use crate::service::registry::*;

    #[test]
    fn a_gated_log_shows_only_what_the_store_holds() {
        let m = Metrics::new();
        let r = Registry::new(Duration::from_secs(10)).gated();
        let s = Arc::new(Solve::new("g".into(), Instant::now(), 5.0));
        r.insert(Arc::clone(&s));
        s.push_advisory(adv(10.0), &m);
        s.push_advisory(adv(9.0), &m);
        s.read(|log| {
            assert!(log.visible_events().is_empty() && log.visible_latest().is_none());
        });
        s.mark_durable(1, false);
        s.finish(DoneReason::Exhausted, &m);
        s.read(|log| {
            assert_eq!(log.visible_latest().map(|a| a.seq), Some(1));
            assert!(
                log.visible_done().is_none(),
                "done before the events it follows"
            );
        });
        s.mark_durable(2, true);
        s.read(|log| assert!(log.visible_done().is_some()));
        // An outage opens the gate for good: the replica serves from memory.
        let t = Arc::new(Solve::new("o".into(), Instant::now(), 5.0));
        r.insert(Arc::clone(&t));
        t.push_advisory(adv(3.0), &m);
        t.open_gate();
        t.mark_durable(0, false);
        t.read(|log| assert_eq!(log.visible_events().len(), 1));
    }

    #[test]
    fn a_mirror_keeps_the_stored_numbering_and_a_resumed_solve_continues_it() {
        let m = Metrics::new();
        let a = Solve::new("a".into(), Instant::now(), 5.0);
        a.push_advisory(adv(10.0), &m);
        a.push_advisory(adv(8.0), &m);
        let (events, _) = a.records_from(0);
        let b = Solve::new("a".into(), Instant::now(), 5.0);
        events.into_iter().for_each(|e| b.apply(Record::Event(e)));
        // Resumed: the incumbent is the stored best; a worse or equal one is no news.
        assert_eq!(b.push_advisory(adv(9.0), &m), Pushed::Suppressed);
        assert_eq!(b.push_advisory(adv(8.0), &m), Pushed::Suppressed);
        assert_eq!(b.push_advisory(adv(7.0), &m), Pushed::Sent(3));
        assert_eq!(b.len(), 3);
    }

    #[test]
    fn a_handed_over_solve_takes_nothing_from_its_thread() {
        let m = Metrics::new();
        let s = Solve::new("h".into(), Instant::now(), 5.0);
        s.push_advisory(adv(10.0), &m);
        s.push_advisory(adv(9.0), &m);
        s.hand_over();
        assert!(
            s.cancel_flag().load(Ordering::Relaxed),
            "the driver is told to stop"
        );
        assert_eq!(s.push_advisory(adv(1.0), &m), Pushed::Closed);
        assert!(s.finish(DoneReason::Cancelled, &m).is_none());
        // The store had only the first: the log is the store's again.
        s.truncate_to(1);
        assert_eq!(s.read(|log| (log.advisories, log.events.len())), (1, 1));
        s.take_back();
        assert!(!s.cancel_flag().load(Ordering::Relaxed));
        assert_eq!(s.push_advisory(adv(9.5), &m), Pushed::Sent(2));
        let done = s.close(DoneReason::Deadline).expect("closes");
        assert_eq!(done.advisories, 2);
        assert!(s.close(DoneReason::Deadline).is_none());
    }
}
