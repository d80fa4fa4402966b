//! Real traffic in, against a real server on 127.0.0.1 port 0: aircraft as ADS-B reports
//! them (faster than their type's table envelope, of any type designator) are accepted and
//! resolved, each advisory names the performance model of every aircraft, and only the
//! physically impossible is refused, with the pointer of its field.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::*;
use serde_json::{json, Value};

/// An en-route crossing at FL370 as surveillance reports it: an A320 at 491 kt and an E190
/// at 476 kt (both above 1.07 x cruise), less than 2 NM apart where their tracks cross; and,
/// 2,000 ft above, a B39M (a family variant) and an undesignated `XXXX`.
fn fast_encounter() -> Value {
    let aircraft = |cs: &str, ty: &str, from: (f64, f64), to: (f64, f64), alt: f64, kt: f64| {
        json!({"callsign": cs, "type": ty, "altitude_ft": alt, "speed_kt": kt,
               "position": {"x_nm": from.0, "y_nm": from.1},
               "exit": {"x_nm": to.0, "y_nm": to.1}})
    };
    json!({
        "deadline_s": 1.0,
        "aircraft": [
            aircraft("SWR12A", "A320", (-40.0, 0.0), (40.0, 0.0), 37_000.0, 491.0),
            aircraft("EDW3K", "E190", (0.0, -40.0), (0.0, 40.0), 37_000.0, 476.0),
            aircraft("DLH9Y", "B39M", (-40.0, 20.0), (40.0, 20.0), 39_000.0, 470.0),
            aircraft("N123X", "XXXX", (40.0, -20.0), (-40.0, -20.0), 39_000.0, 300.0),
        ]
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fast_real_traffic_of_any_type_is_resolved() {
    let _solves = SOLVES.lock().await;
    let app = spawn_app(test_config()).await;
    let request = fast_encounter();
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let events = read_events(resp, Duration::from_secs(3)).await;
    assert_eq!(events.last().map(|e| e.event.as_str()), Some("done"));
    let advs = advisories(&events);
    let best = advs.last().expect("an advisory");
    assert_separated(&request, best);
    let first = &best["aircraft"][0];
    assert!(
        !first["orders"].as_array().unwrap().is_empty()
            || !best["aircraft"][1]["orders"].as_array().unwrap().is_empty(),
        "the crossing needs an order: {best}"
    );
    let models: Vec<(&str, &str)> = best["aircraft"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            let m = &a["performance_model"];
            (m["source"].as_str().unwrap(), m["model"].as_str().unwrap())
        })
        .collect();
    assert_eq!(
        models,
        [
            ("type", "A320"),
            ("type", "E190"),
            ("family", "B739"),
            ("fallback", "A320"),
        ]
    );
    // The trajectory starts at the reported speed, not at the table's.
    assert_eq!(first["trajectory"][0]["speed_kt"].as_f64(), Some(491.0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_with_its_own_figures_says_so() {
    let _solves = SOLVES.lock().await;
    let app = spawn_app(test_config()).await;
    let mut request = fast_encounter();
    request["aircraft"][3]["performance"] = json!({
        "min_speed_kt": 250, "max_speed_kt": 320, "cruise_speed_kt": 300,
        "accel_kt_per_s": 0.6, "decel_kt_per_s": 0.8, "cruise_fuel_kg_per_s": 0.3
    });
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let events = read_events(resp, Duration::from_secs(3)).await;
    let best = advisories(&events).last().copied().expect("an advisory");
    assert_eq!(
        best["aircraft"][3]["performance_model"],
        json!({"source": "request", "model": "XXXX"})
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_physically_impossible_is_refused() {
    let app = spawn_app(test_config()).await;
    let cases = [
        ("/aircraft/1/speed_kt", json!(0)),
        ("/aircraft/1/speed_kt", json!(-5)),
        ("/aircraft/1/speed_kt", json!(800)),
        ("/aircraft/0/exit_speed_kt", json!(750)),
        ("/aircraft/0/altitude_ft", json!(70_000)),
    ];
    for (pointer, value) in cases {
        let mut request = fast_encounter();
        let field = pointer.rsplit('/').next().unwrap();
        let index: usize = pointer.split('/').nth(2).unwrap().parse().unwrap();
        request["aircraft"][index][field] = value.clone();
        let resp = app.post(&request).await;
        assert_eq!(resp.status(), 422, "{pointer} = {value}");
        let v: Value = resp.json().await.unwrap();
        assert_eq!(v["errors"][0]["pointer"], pointer, "{v}");
        assert!(v["errors"][0]["reason"].as_str().unwrap().len() > 10, "{v}");
    }
}
