//! Re-planning (issue 12): a request that supersedes a running solve ends the old stream with
//! `done` reason `superseded` naming the new id, `GET` of the old shows `superseded_by`, and
//! the new solve starts from the old best plan (producer `carried_over`), never worse than it,
//! when the new picture is the old one moved on in time.
//! A real server on 127.0.0.1 and a real SSE client.

use std::time::Duration;

use crate::common::*;
use eventsource_stream::Eventsource;
use lumberjack::wire::WireTime;
use serde_json::{json, Value};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_superseding_request_ends_the_old_stream_and_starts_from_its_plan() {
    let _solves = solves().await;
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

    // Both requests leave `state_time` out: each is its arrival, the old plan is re-timed by
    // their difference, and whatever the new solve starts from is separated.
    let first = advisories(&new_events)[0];
    assert_separated(&new_request, first);
    assert!(!advisories(&old_events).is_empty());
}

/// `request` as seen `dt_s` later: each aircraft moved along its course to the next point
/// at its speed (still air, no order due yet), the state time `dt_s` later.
fn advanced(request: &Value, state_time: WireTime, dt_s: f64) -> Value {
    let mut out = request.clone();
    for a in out["aircraft"].as_array_mut().unwrap() {
        let f = |v: &Value, k: &str| v[k].as_f64().unwrap();
        let (x, y) = (f(&a["position"], "x_nm"), f(&a["position"], "y_nm"));
        let next = a["route"].get(0).unwrap_or(&a["exit"]).clone();
        let (dx, dy) = (f(&next, "x_nm") - x, f(&next, "y_nm") - y);
        let d = dx.hypot(dy);
        let step = f(a, "speed_kt") * dt_s / 3600.0;
        a["position"] = json!({"x_nm": x + dx / d * step, "y_nm": y + dy / d * step});
        if let Some(by) = a["exit_by_s"].as_f64() {
            a["exit_by_s"] = (by - dt_s).into();
        }
    }
    out["state_time"] = state_time.plus_s(dt_s).to_string().into();
    out
}

/// Re-posting the picture as it is a little later (the aircraft moved on, no order given
/// yet) with `supersedes`: the new stream starts with the old plan, `carried_over`, no
/// worse than the old best. The old solve is stopped first (DELETE), with every
/// improvement streamed (`min_improvement_kg: 0`), so that the old best is the plan carried.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_old_plan_carried_over_starts_the_new_stream() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let state_time = WireTime::now();
    let mut old_request = example("crossing", 20.0);
    old_request["state_time"] = state_time.to_string().into();
    old_request["min_improvement_kg"] = 0.0.into();
    let resp = app.post_stream(&old_request).await;
    assert_eq!(resp.status(), 200);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let old_id = location.trim_start_matches("/v1/conflicts/").to_string();
    let mut old_stream = resp.bytes_stream().eventsource();
    let mut old_events = read_until(&mut old_stream, "advisory", Duration::from_secs(20)).await;
    let deleted = app.client.delete(app.url(&location)).send().await.unwrap();
    assert_eq!(deleted.status().as_u16(), 204);
    old_events.extend(read_until(&mut old_stream, "done", Duration::from_secs(10)).await);
    let old_best = *advisories(&old_events).last().unwrap();
    // Its orders wait until the old horizon, 31 s after its state time: a new picture a few
    // seconds later, with a 2 s deadline, has its horizon before them (if this machine took
    // 18 s to get here, it does not, and the test says so below).
    let dt_s = WireTime::now().seconds_since(state_time).floor().max(1.0);
    let mut new_request = advanced(&example("crossing", 2.0), state_time, dt_s);
    new_request["supersedes"] = old_id.into();
    let resp = app.post_stream(&new_request).await;
    assert_eq!(resp.status(), 200);
    let new_events = read_events(resp, Duration::from_secs(10)).await;
    let first = advisories(&new_events)[0];
    assert_separated(&new_request, first);
    let earliest_s = first["assumptions"]["earliest_order_s"].as_f64().unwrap();
    let first_old_order_s = old_best["aircraft"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|a| a["orders"].as_array().unwrap())
        .map(|o| o["t_s"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(
        first_old_order_s - dt_s >= earliest_s,
        "the old plan's first order, at {first_old_order_s} s, is before the new horizon \
         ({earliest_s} s, {dt_s} s later): this machine was too slow for the test"
    );
    assert_eq!(first["solver"], "carried_over", "{first}");
    let kg = |a: &Value| a["extra_fuel_kg"].as_f64().unwrap();
    // The same trajectories less their first seconds, flown by both plan and nominal: the
    // same extra fuel, to the gram.
    assert!(
        kg(first) <= kg(old_best) + 0.001,
        "carried over {} kg, the old best was {} kg",
        kg(first),
        kg(old_best)
    );
    eprintln!(
        "old best {} kg ({}), carried over {} kg after {dt_s} s, new last {} kg",
        kg(old_best),
        old_best["solver"],
        kg(first),
        kg(advisories(&new_events).last().unwrap())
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
