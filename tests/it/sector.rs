//! A whole sector against a real server on 127.0.0.1 port 0: 150 aircraft on crossing
//! airways over five levels, POSTed at once with a short deadline. Every advisory sent (each
//! re-checked by the service) is the whole sector; the aircraft in no conflict get no
//! orders in any of them; every separated one keeps the minima at every second by the
//! test's own sampling, and its extra fuel never rises.

use std::collections::BTreeSet;
use std::time::Duration;

use crate::common::*;
use lumberjack::wire::ConflictRequest;
use lumberjack_core::model::{Conflict, Limits};
use lumberjack_core::scenario::{self, Noise};
use lumberjack_core::search::Budget;
use lumberjack_core::sector::{self, SECTOR_MAX_AIRCRAFT};
use serde_json::Value;

const AIRCRAFT: usize = 150;

/// The request, and the aircraft in a conflict of it (by the core's own split).
fn sector_request(seed: u64) -> (Value, BTreeSet<String>) {
    let spec = scenario::sector(AIRCRAFT, seed, Noise::PAPER);
    let limits = Limits {
        max_aircraft: SECTOR_MAX_AIRCRAFT,
        ..Limits::default()
    };
    let conflict = Conflict::new(&spec, &limits).expect("valid");
    let partition = sector::partition(&conflict, &Budget::unlimited())
        .expect("runs")
        .expect("nominal trajectories");
    assert!(partition.clusters.len() >= 2, "{partition:?}");
    let in_conflict = partition
        .conflicts
        .iter()
        .flatten()
        .map(|&i| conflict.aircraft[i].callsign.clone())
        .collect();
    let mut request = serde_json::to_value(ConflictRequest::from_spec(&spec)).expect("json");
    request["deadline_s"] = 5.0.into();
    (request, in_conflict)
}

/// Every pair of a whole-sector advisory, every second from T+0 to the later exit (the
/// trajectories read by the tests' own motion rule, `common::state_at`): at least the minima
/// apart, horizontally or vertically, at each sample. A correct advisory keeps them at every
/// instant, so at the samples too.
fn assert_separated_each_second(request: &Value, advisory: &Value) {
    let aircraft = advisory["aircraft"].as_array().expect("aircraft");
    let end_s = aircraft
        .iter()
        .map(|a| a["exit_t_s"].as_f64().expect("exit"))
        .fold(0.0, f64::max)
        .ceil() as usize;
    let tracks: Vec<Vec<(f64, f64, f64)>> = aircraft
        .iter()
        .map(|a| {
            let points = a["trajectory"].as_array().expect("trajectory");
            (0..=end_s)
                .map(|t| state_at(request, points, t as f64))
                .collect()
        })
        .collect();
    let exit = |i: usize| aircraft[i]["exit_t_s"].as_f64().expect("exit");
    for i in 0..tracks.len() {
        for j in (i + 1)..tracks.len() {
            let until = exit(i).max(exit(j)).floor() as usize;
            let pairs = tracks[i].iter().zip(&tracks[j]).take(until + 1);
            for (t, (p, q)) in pairs.enumerate() {
                let d = (p.0 - q.0).hypot(p.1 - q.1);
                assert!(
                    d >= 5.0 || (p.2 - q.2).abs() >= 1000.0,
                    "advisory {}: {} and {} {d} NM apart at {t} s",
                    advisory["seq"],
                    aircraft[i]["callsign"],
                    aircraft[j]["callsign"]
                );
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_whole_sector_is_resolved_without_moving_unconflicted_aircraft() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let (request, in_conflict) = sector_request(1);
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let events = read_events(resp, Duration::from_secs(60)).await;
    let done = events.last().expect("events");
    assert_eq!(done.event, "done", "{done:?}");
    let advisories = advisories(&events);
    assert!(!advisories.is_empty(), "no advisory: {events:?}");
    let mut last_extra: Option<f64> = None;
    for adv in &advisories {
        let aircraft = adv["aircraft"].as_array().expect("aircraft");
        assert_eq!(aircraft.len(), AIRCRAFT);
        for a in aircraft {
            let callsign = a["callsign"].as_str().expect("callsign");
            let orders = a["orders"].as_array().map_or(0, Vec::len);
            assert!(
                orders == 0 || in_conflict.contains(callsign),
                "{callsign} is in no conflict and got {orders} orders"
            );
        }
        if adv["separated"] == true {
            assert_separated_each_second(&request, adv);
            let extra = adv["extra_fuel_kg"].as_f64().expect("extra fuel");
            assert!(
                last_extra.is_none_or(|l| extra <= l),
                "{extra} after {last_extra:?}"
            );
            last_extra = Some(extra);
        }
    }
    assert!(
        last_extra.is_some(),
        "no separated advisory among {}",
        advisories.len()
    );
}
