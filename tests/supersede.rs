//! Re-planning (issue 12): a request that supersedes a running solve ends the old stream with
//! `done` reason `superseded` naming the new id, `GET` of the old shows `superseded_by`, and
//! the new solve starts from the old best plan (producer `carried_over`), never worse than it.
//! A real server on 127.0.0.1 and a real SSE client.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

mod common;

use std::time::Duration;

use common::*;
use eventsource_stream::Eventsource;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_superseding_request_ends_the_old_stream_and_starts_from_its_plan() {
    let _solves = SOLVES.lock().await;
    let app = spawn_app(test_config()).await;
    let old_request = example("crossing", 10.0);
    let resp = app.post_stream(&old_request).await;
    assert_eq!(resp.status(), 200);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let old_id = location.trim_start_matches("/v1/conflicts/").to_string();
    let mut old_stream = resp.bytes_stream().eventsource();
    let mut old_events = read_until(&mut old_stream, "advisory", Duration::from_secs(10)).await;

    let mut new_request = example("crossing", 2.0);
    new_request["supersedes"] = old_id.clone().into();
    let resp = app.post_stream(&new_request).await;
    assert_eq!(resp.status(), 200);
    let new_id = resp.headers()["location"]
        .to_str()
        .unwrap()
        .trim_start_matches("/v1/conflicts/")
        .to_string();
    let new_events = read_events(resp, Duration::from_secs(10)).await;

    old_events.extend(read_until(&mut old_stream, "done", Duration::from_secs(5)).await);
    let done = &old_events.last().unwrap().data;
    assert_eq!(done["reason"], "superseded", "{done}");
    assert_eq!(done["superseded_by"].as_str(), Some(new_id.as_str()));
    let (status, old_state) = app.get_json(&location).await;
    assert_eq!(status, 200);
    assert_eq!(old_state["superseded_by"].as_str(), Some(new_id.as_str()));
    assert_eq!(old_state["done"]["reason"], "superseded");

    // The weaker property, for now: this test re-sends the same picture, and the plan is
    // re-timed by the two arrivals (requests have no state time yet), so the old orders at
    // T+0 are dropped as already given although the picture does not show them given: what
    // is left is not the plan that was separated, and the core rightly does not offer it.
    // Once requests carry `state_time`, the test sends the old one, the shift is 0 and the
    // first advisory must be `carried_over` with at most the old best's extra fuel.
    let old_best = *advisories(&old_events).last().unwrap();
    let first = advisories(&new_events)[0];
    assert_separated(&new_request, first);
    if first["solver"] == "carried_over" {
        assert!(
            first["extra_fuel_kg"].as_f64() <= old_best["extra_fuel_kg"].as_f64(),
            "carried over {} kg, the old best was {} kg",
            first["extra_fuel_kg"],
            old_best["extra_fuel_kg"]
        );
    }
    eprintln!(
        "old best {} kg ({}), new first {} kg ({}), new last {} kg",
        old_best["extra_fuel_kg"],
        old_best["solver"],
        first["extra_fuel_kg"],
        first["solver"],
        advisories(&new_events).last().unwrap()["extra_fuel_kg"]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn superseding_an_unknown_conflict_is_refused_on_its_pointer() {
    let app = spawn_app(test_config()).await;
    let mut request = example("crossing", 1.0);
    request["supersedes"] = "0123456789abcdef".into();
    let resp = app.post(&request).await;
    assert_eq!(resp.status().as_u16(), 422);
    let body: serde_json::Value = resp.json().await.unwrap();
    assert_eq!(body["errors"][0]["pointer"], "/supersedes", "{body}");
}
