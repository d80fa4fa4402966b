//! The controller's choice (issue 24) against a real server on 127.0.0.1 and a real SSE
//! client: alternatives stream beside the least-fuel plan, each checked by the service's
//! verify and by the test's own 3-D check, never worse than the last of its label, their
//! summaries in each advisory; the named movers are honoured; the what-if probe answers a
//! hand-built loss exactly, completes around a trial, and refuses bad input with a 422 that
//! names the field.

use std::sync::Arc;
use std::time::Duration;

use crate::common::*;
use serde_json::{json, Value};

/// The rank an alternative's label minimises.
fn rank(alt: &Value) -> (u64, u64, i64) {
    let cost = alt["advisory"]["cost_g"].as_i64().unwrap();
    match alt["label"].as_str().unwrap() {
        "fewest-clearances" => (
            alt["aircraft_moved"].as_u64().unwrap(),
            alt["orders"].as_u64().unwrap(),
            cost,
        ),
        _ => (0, 0, cost),
    }
}

fn moved(adv: &Value) -> Vec<String> {
    adv["aircraft"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| !a["orders"].as_array().unwrap().is_empty())
        .map(|a| a["callsign"].as_str().unwrap().to_string())
        .collect()
}

/// Streams `request` to its end.
async fn stream(app: &TestApp, request: &Value) -> Vec<Received> {
    let resp = app.post_stream(request).await;
    assert_eq!(resp.status(), 200);
    read_events(resp, Duration::from_secs(60)).await
}

#[tokio::test]
async fn alternatives_stream_checked_and_never_worse_per_label() {
    let app = spawn_app(test_config()).await;
    let mut request = example("roundabout", 20.0);
    request["avoid_moving"] = json!(["RND00"]);
    let events = stream(&app, &request).await;
    let mut last: Vec<(String, (u64, u64, i64))> = Vec::new();
    let mut sent: Vec<Value> = Vec::new();
    let mut shown: Option<Value> = None;
    for e in &events {
        match e.event.as_str() {
            "advisory" => {
                // Its summaries are of alternatives already sent, against itself.
                for s in e.data["alternatives"].as_array().into_iter().flatten() {
                    let k = s["alternative_seq"].as_u64().unwrap();
                    let alt = sent
                        .iter()
                        .find(|a| a["alternative_seq"].as_u64() == Some(k))
                        .expect("a summary refers to an alternative sent before");
                    assert_eq!(s["label"], alt["label"]);
                    let extra = alt["advisory"]["extra_fuel_kg"].as_f64().unwrap()
                        - e.data["extra_fuel_kg"].as_f64().unwrap();
                    assert!((s["extra_fuel_kg"].as_f64().unwrap() - extra).abs() < 1e-6);
                }
                shown = Some(e.data.clone());
            }
            "alternative" => {
                let alt = &e.data;
                let adv = &alt["advisory"];
                assert_eq!(adv["separated"], true, "{alt}");
                assert_separated(&request, adv);
                assert_eq!(
                    alt["against_seq"].as_u64(),
                    shown.as_ref().and_then(|s| s["seq"].as_u64())
                );
                let label = alt["label"].as_str().unwrap().to_string();
                let r = rank(alt);
                match last.iter_mut().find(|(l, _)| *l == label) {
                    Some((_, prev)) => {
                        assert!(r < *prev, "{label}: {r:?} after {prev:?}");
                        *prev = r;
                    }
                    None => last.push((label, r)),
                }
                assert_eq!(
                    alt["aircraft_moved"].as_u64().unwrap() as usize,
                    moved(adv).len()
                );
                sent.push(alt.clone());
            }
            _ => {}
        }
    }
    let latest = |label: &str| sent.iter().rev().find(|a| a["label"] == label).cloned();
    let fewest = latest("fewest-clearances").expect("a fewest-clearances plan");
    let best = shown.expect("an advisory");
    assert!(
        fewest["aircraft_moved"].as_u64().unwrap() as usize <= moved(&best).len(),
        "no more aircraft moved than by the least-fuel plan"
    );
    let preferred = latest("preferred-movers").expect("a preferred-movers plan");
    assert!(!moved(&preferred["advisory"]).contains(&"RND00".to_string()));
    assert!(
        latest("horizontal-only").is_some(),
        "turns resolve a roundabout"
    );
    assert_eq!(events.last().unwrap().event, "done");
}

#[tokio::test]
async fn alternatives_false_streams_none_and_bad_movers_are_refused() {
    let app = spawn_app(test_config()).await;
    let mut request = example("head-on", 5.0);
    request["alternatives"] = json!(false);
    let events = stream(&app, &request).await;
    assert!(events.iter().all(|e| e.event != "alternative"));
    assert!(!advisories(&events).is_empty());

    let mut bad = example("head-on", 5.0);
    bad["prefer_moving"] = json!(["DLH4AB", "NOPE"]);
    let resp = app.post(&bad).await;
    assert_eq!(resp.status(), 422);
    let problem: Value = resp.json().await.unwrap();
    assert_eq!(problem["errors"][0]["pointer"], "/prefer_moving/1");
}

async fn probe(app: &TestApp, body: &Value) -> (u16, Value) {
    let resp = app
        .client
        .post(app.url("/v1/probe"))
        .json(body)
        .send()
        .await
        .expect("post");
    let status = resp.status().as_u16();
    (status, resp.json().await.expect("json"))
}

/// The head-on in the idealised world (orders from T+0, flown on time, point turns), so
/// that the loss of the direct flights is the geometry's alone.
fn ideal_head_on() -> Value {
    let mut c = example("head-on", 5.0);
    c["reaction_s"] = Value::Null;
    c["execution_delay_s"] = Value::Null;
    c["bank_deg"] = Value::Null;
    c
}

/// The head-on flown as it is: 100 NM apart along x, 1 NM apart along y, closing at
/// 450 + 445 kt in still air, at one level. Closer than 5 NM while |dx| < sqrt(24) NM:
/// from (100 - sqrt 24) / 895 h to (100 + sqrt 24) / 895 h, 1 NM apart at the closest.
#[tokio::test]
async fn the_probe_reports_a_hand_built_loss_exactly() {
    let app = spawn_app(test_config()).await;
    let (status, answer) = probe(&app, &json!({"conflict": ideal_head_on(), "orders": []})).await;
    assert_eq!(status, 200, "{answer}");
    assert_eq!(answer["separated"], false);
    let losses = answer["losses"].as_array().unwrap();
    assert_eq!(losses.len(), 1, "{answer}");
    let loss = &losses[0];
    assert_eq!(loss["pair"], json!(["DLH4AB", "EZY12K"]));
    let half = 24f64.sqrt();
    let from_s = (100.0 - half) / 895.0 * 3600.0;
    let to_s = (100.0 + half) / 895.0 * 3600.0;
    assert!(
        (loss["from_s"].as_f64().unwrap() - from_s).abs() < 0.01,
        "{loss} vs {from_s}"
    );
    assert!(
        (loss["to_s"].as_f64().unwrap() - to_s).abs() < 0.01,
        "{loss} vs {to_s}"
    );
    assert!((loss["min_separation_nm"].as_f64().unwrap() - 1.0).abs() < 1e-3);
    assert!(answer.get("completion").is_none(), "not asked for");
    assert!(
        answer["extra_fuel_kg"].as_f64().unwrap().abs() < 1e-6,
        "direct flights"
    );
}

/// A climb of one aircraft resolves the head-on vertically: separated, at a fuel price;
/// asked for the completion, the probe holds the climb and costs no more than the picture.
#[tokio::test]
async fn a_trial_climb_separates_and_completes() {
    let app = spawn_app(test_config()).await;
    let body = json!({
        "conflict": ideal_head_on(),
        "orders": [{"callsign": "DLH4AB", "orders": [
            {"t_s": 0, "kind": "climb", "level_ft": 39000},
            {"t_s": 120, "kind": "direct"}
        ]}],
        "complete": true
    });
    let (status, answer) = probe(&app, &body).await;
    assert_eq!(status, 200, "{answer}");
    assert_eq!(answer["separated"], true, "{answer}");
    assert!(answer["losses"].as_array().unwrap().is_empty());
    assert!(
        answer["extra_fuel_kg"].as_f64().unwrap() > 0.0,
        "a climb costs fuel"
    );
    let flown = &answer["flown"];
    assert_eq!(flown["solver"], "probe");
    assert_eq!(flown["aircraft"][0]["orders"][0]["kind"], "climb");
    let completion = &answer["completion"];
    assert_eq!(completion["found"], true, "{completion}");
    let adv = &completion["advisory"];
    assert_eq!(adv["separated"], true);
    assert_eq!(
        adv["aircraft"][0]["orders"][0]["kind"], "climb",
        "the trial is held"
    );
    // The direct flight of the other is one completion: the best costs no more (a slower
    // speed may even save fuel).
    assert!(
        completion["extra_fuel_kg"].as_f64().unwrap() <= 1e-6,
        "{completion}"
    );
}

#[tokio::test]
async fn bad_probes_are_422s_naming_the_field() {
    let app = spawn_app(test_config()).await;
    let mut locked = ideal_head_on();
    locked["aircraft"][1]["manoeuvrable"] = json!(false);
    let direct = json!([{"t_s": 60, "kind": "direct"}]);
    let cases = [
        (
            ideal_head_on(),
            json!([{"callsign": "NOPE", "orders": direct}]),
            "/orders/0/callsign",
        ),
        (
            ideal_head_on(),
            json!([{"callsign": "DLH4AB", "orders": [{"t_s": -5, "kind": "direct"}]}]),
            "/orders/0/orders/0/t_s",
        ),
        (
            locked,
            json!([{"callsign": "EZY12K", "orders": direct}]),
            "/orders/0/callsign",
        ),
        (
            example("head-on", 5.0),
            // The real world's freeze horizon: no order before the reaction time.
            json!([{"callsign": "DLH4AB", "orders": [{"t_s": 1, "kind": "direct"}]}]),
            "/orders/0/orders/0/t_s",
        ),
        (
            ideal_head_on(),
            json!([{"callsign": "DLH4AB", "orders": [{"t_s": 10, "kind": "turn", "turn_deg": 20, "turn_direction": "left"}]}]),
            "/orders/0/orders/0",
        ),
    ];
    for (conflict, orders, pointer) in cases {
        let (status, problem) = probe(&app, &json!({"conflict": conflict, "orders": orders})).await;
        assert_eq!(status, 422, "{problem}");
        assert_eq!(problem["errors"][0]["pointer"], pointer, "{problem}");
    }
    let (status, problem) = probe(&app, &json!({"conflict": {"aircraft": []}, "orders": []})).await;
    assert_eq!(status, 422, "{problem}");
    assert!(
        problem["errors"][0]["pointer"]
            .as_str()
            .unwrap()
            .starts_with("/conflict"),
        "{problem}"
    );
}

/// At most `--workers` probes run at once (a probe holds no solve slot): with every probe
/// slot taken a probe gets 503 with `Retry-After` before its body is read; once one is free,
/// it is answered.
#[tokio::test]
async fn probes_beyond_the_workers_get_503_until_one_is_free() {
    let app = spawn_app(test_config()).await;
    let slots = app.state.config.workers as u32;
    let held = Arc::clone(&app.state.probes)
        .acquire_many_owned(slots)
        .await
        .expect("the probe slots");
    let body = json!({"conflict": ideal_head_on(), "orders": []});
    let resp = app
        .client
        .post(app.url("/v1/probe"))
        .json(&body)
        .send()
        .await
        .expect("post");
    assert_eq!(resp.status(), 503);
    assert_eq!(resp.headers()["retry-after"], "1");
    drop(held);
    let (status, answer) = probe(&app, &body).await;
    assert_eq!(status, 200, "{answer}");
}
