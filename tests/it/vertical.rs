//! Vertical resolution (issue 13) against a real server on 127.0.0.1 port 0 and a real SSE
//! client: a head-on at one level is resolved by a level change when that is cheapest (vertical
//! orders are on by default), by turns when the request's weights make level changes dear
//! or turn them off; every advisory passes the independent verify (the service's) and the
//! test's own 3-D check; `levels` and `order_weights` errors point at their fields.

use std::time::Duration;

use crate::common::*;
use serde_json::{json, Value};

/// A head-on at FL370: the example's two aircraft, east- and westbound.
fn head_on() -> Value {
    let mut req = example("head-on", 20.0);
    // Two aircraft close the whole ladder within seconds: the optimum, not the deadline,
    // ends the solve.
    req["deadline_s"] = json!(20.0);
    req["vertical_orders"] = json!(true);
    req
}

/// Streams one solve to its end; its last advisory (the best) and `done`.
async fn best(app: &TestApp, request: &Value) -> (Value, Value) {
    let resp = app.post_stream(request).await;
    assert_eq!(resp.status(), 200);
    let events = read_events(resp, Duration::from_secs(40)).await;
    let done = events.last().expect("events").data.clone();
    let advs = advisories(&events);
    for adv in &advs {
        assert_separated(request, adv);
    }
    let last = (*advs.last().expect("an advisory")).clone();
    (last, done)
}

/// The kinds of the manoeuvre orders (not the final `direct`) of every aircraft.
fn manoeuvres(adv: &Value) -> Vec<Vec<String>> {
    adv["aircraft"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            a["orders"]
                .as_array()
                .unwrap()
                .iter()
                .map(|o| o["kind"].as_str().unwrap().to_string())
                .filter(|k| k != "direct")
                .collect()
        })
        .collect()
}

/// Every aircraft given a level order holds its band (`vertical_band`) from the order until
/// the planned level-off plus the advisory's execution delay, from the level it leaves to the
/// one it is cleared to, and not after (the motion rule in `api/openapi.yaml`).
fn assert_band_held(adv: &Value) {
    let delay_s = adv["assumptions"]["execution_delay_s"].as_f64().unwrap();
    assert!(delay_s > 0.0, "the defaults fly orders late: {adv}");
    let mut seen = 0;
    for a in adv["aircraft"].as_array().unwrap() {
        let points = a["trajectory"].as_array().unwrap();
        let at = |p: &Value, k: &str| p[k].as_f64().unwrap();
        let level_orders: Vec<&Value> = a["orders"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|o| o["kind"] == "climb" || o["kind"] == "descend")
            .collect();
        for (k, o) in level_orders.iter().enumerate() {
            let (t, level) = (at(o, "t_s"), at(o, "level_ft"));
            // The next level order holds a band of its own.
            let next_s = level_orders
                .get(k + 1)
                .map_or(f64::INFINITY, |n| at(n, "t_s"));
            let from = points
                .iter()
                .find(|p| (at(p, "t_s") - t).abs() < 1e-6)
                .expect("a point at the order");
            let z = at(from, "alt_ft");
            let rate = at(o, "vertical_rate_fpm");
            // The motion rule: crossing, reaching the rate and levelling off, the delay.
            let until = t + (level - z).abs() / rate * 60.0 + rate / 300.0 + delay_s;
            for p in points {
                let pt = at(p, "t_s");
                let band = &p["vertical_band"];
                if pt >= t - 1e-6 && pt < until - 1e-3 {
                    let (lo, hi) = (at(band, "min_ft"), at(band, "max_ft"));
                    assert!(
                        lo <= z.min(level) + 1e-3 && hi >= z.max(level) - 1e-3,
                        "{p} for {o}"
                    );
                    seen += 1;
                } else if pt > until + 1e-3 && pt < next_s {
                    assert!(band.is_null(), "{p} after {until} s for {o}");
                }
            }
            assert!(
                points.iter().any(|p| (at(p, "t_s") - until).abs() < 1e-3),
                "the band's end is a point: {until} s"
            );
        }
    }
    assert!(seen > 0, "{adv}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_head_on_is_resolved_vertically_when_cheapest_and_by_turns_when_weighted() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;

    let (vertical, done) = best(&app, &head_on()).await;
    assert_eq!(done["reason"], "exhausted", "{done}");
    let mut flat_req = head_on();
    flat_req["vertical_orders"] = json!(false);
    let (flat, _) = best(&app, &flat_req).await;
    let cost = |a: &Value| a["cost_g"].as_i64().unwrap();
    // Here a level change is cheaper than the two 5-degree turns of the horizontal optimum
    // (with the fuel tables a climb and the descent back even save a little, by OpenAP).
    assert!(cost(&vertical) < cost(&flat), "{vertical}\n{flat}");
    assert!(manoeuvres(&flat)
        .iter()
        .flatten()
        .all(|k| k == "turn" || k.starts_with("speed") || k == "turn_and_speed"));
    {
        // Aircraft moved vertically only (a level change, and at most the resumption of its
        // level), no turn at all. With the fuel tables (issue 26) both may move: by OpenAP a
        // climb and the descent back cost less than the level flight below (the higher level
        // burns less, the descent gives most of the climb back), so each saves a little.
        let m = manoeuvres(&vertical);
        let moved: Vec<&Vec<String>> = m.iter().filter(|k| !k.is_empty()).collect();
        assert!(!moved.is_empty(), "{m:?}");
        assert!(
            moved
                .iter()
                .all(|k| k.iter().all(|k| k == "climb" || k == "descend") && k.len() <= 2),
            "{m:?}"
        );
        let orders = vertical["aircraft"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|a| a["orders"].as_array().unwrap().clone())
            .collect::<Vec<_>>();
        let level = orders
            .iter()
            .find(|o| o["kind"] == "climb" || o["kind"] == "descend")
            .expect("a level change");
        let fl = level["level_ft"].as_f64().unwrap() / 100.0;
        let text = level["text"].as_str().unwrap();
        let rate = level["vertical_rate_fpm"].as_f64().unwrap();
        // The phrase carries the rate the band assumes, rounded up: "..., AT 700 FEET PER
        // MINUTE OR GREATER" for 693 ft/min.
        let spoken: f64 = text
            .split(", AT ")
            .nth(1)
            .and_then(|rest| rest.strip_suffix(" FEET PER MINUTE OR GREATER"))
            .and_then(|n| n.parse().ok())
            .unwrap_or(0.0);
        assert!(
            text.contains(&format!("TO FL{fl:03.0}, AT "))
                && rate > 0.0
                && spoken >= rate
                && spoken < rate + 100.0,
            "{level}"
        );
        assert_band_held(&vertical);
    }

    // Level changes weighted out of the way: turns again, the horizontal optimum.
    let mut weighted = head_on();
    weighted["order_weights"] = json!({"climb": 50.0, "descend": 50.0});
    let (turned, _) = best(&app, &weighted).await;
    let kinds: Vec<String> = manoeuvres(&turned).into_iter().flatten().collect();
    assert!(!kinds.is_empty(), "{turned}");
    assert!(
        kinds.iter().all(|k| k != "climb" && k != "descend"),
        "{kinds:?}"
    );
    assert_eq!(
        cost(&turned),
        cost(&flat),
        "the same optimum as without vertical orders"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn levels_and_weights_errors_point_at_their_fields() {
    let app = spawn_app(test_config()).await;
    for (field, value, pointer) in [
        (
            "levels",
            json!({"min_ft": 41000, "max_ft": 29000}),
            "/levels/min_ft",
        ),
        ("levels", json!({"max_ft": 90000}), "/levels/max_ft"),
        (
            "order_weights",
            json!({"climb": -1}),
            "/order_weights/climb",
        ),
    ] {
        let mut bad = head_on();
        bad[field] = value;
        let resp = app.post(&bad).await;
        assert_eq!(resp.status(), 422, "{field}");
        let v: Value = resp.json().await.expect("problem json");
        assert_eq!(v["errors"][0]["pointer"], pointer, "{v}");
    }
    let mut unknown = head_on();
    unknown["levels"] = json!({"step_ft": 1000});
    assert_eq!(app.post(&unknown).await.status(), 422);
    // Levels for no vertical order: refused, not ignored.
    let mut unused = head_on();
    unused["vertical_orders"] = json!(false);
    unused["levels"] = json!({"min_ft": 33000});
    let resp = app.post(&unused).await;
    assert_eq!(resp.status(), 422);
    let v: Value = resp.json().await.expect("problem json");
    assert_eq!(v["errors"][0]["pointer"], "/levels", "{v}");
}
