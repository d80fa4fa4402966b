//! Real traffic in, against a real server on 127.0.0.1 port 0: aircraft as ADS-B reports
//! them (faster than their type's table envelope, of any type designator, by ground speed and
//! track, on routes, climbing, in the wind, locked) are accepted and resolved, each advisory
//! names the performance model of every aircraft and keeps the minima in 3-D, only the
//! physically impossible is refused, with the pointer of its field, and what was accepted
//! with a word carries a warning. A conflict already in loss of separation gets a flagged
//! best-effort advisory naming the pair.

use std::time::Duration;

use crate::common::*;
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
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let mut request = fast_encounter();
    request["aircraft"][0]["exit"]["name"] = json!("lumar");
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
    // The trajectory starts at the reported speed, not at the table's, at its level.
    assert_eq!(first["trajectory"][0]["speed_kt"].as_f64(), Some(491.0));
    assert_eq!(first["trajectory"][0]["alt_ft"].as_f64(), Some(37000.0));
    assert_eq!(
        first["trajectory"][0]["vertical_rate_fpm"].as_f64(),
        Some(0.0)
    );
    assert_eq!(best["separated"], true);
    // Every trajectory with orders ends with a direct to its exit, by the exit's name.
    for (a, exit) in best["aircraft"]
        .as_array()
        .unwrap()
        .iter()
        .zip(["LUMAR", "EXIT"])
    {
        if let Some(last) = a["orders"].as_array().unwrap().last() {
            assert_eq!(last["kind"], "direct", "{last}");
            assert_eq!(last["waypoint"], exit, "{last}");
            assert!(last["text"]
                .as_str()
                .unwrap()
                .contains(&format!("PROCEED DIRECT {exit}")));
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_with_its_own_figures_says_so() {
    let _solves = solves().await;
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
    // The request's figures give the envelope; the fuel is the fallback row's table (issue 26).
    let m = &best["aircraft"][3]["performance_model"];
    assert_eq!(
        (
            &m["source"],
            &m["model"],
            &m["fuel_model"],
            &m["mass_source"]
        ),
        (
            &json!("request"),
            &json!("XXXX"),
            &json!("tables"),
            &json!("reference")
        )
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

/// A request with `pointer` set to `value`: `/wind...` at the top, `/aircraft/i/...` in an
/// aircraft (creating the objects and lists on the way).
fn with(mut request: Value, pointer: &str, value: Value) -> Value {
    let mut at = &mut request;
    let parts: Vec<&str> = pointer.trim_start_matches('/').split('/').collect();
    for (k, part) in parts.iter().enumerate() {
        let last = k + 1 == parts.len();
        at = match part.parse::<usize>() {
            Ok(i) => {
                if !at.is_array() {
                    *at = json!([]);
                }
                let list = at.as_array_mut().unwrap();
                while list.len() <= i {
                    list.push(json!({}));
                }
                &mut list[i]
            }
            Err(_) => {
                if !at.is_object() {
                    *at = json!({});
                }
                at.as_object_mut()
                    .unwrap()
                    .entry(part.to_string())
                    .or_insert(Value::Null)
            }
        };
        if last {
            *at = value.clone();
        }
    }
    request
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_new_field_is_validated_with_its_pointer() {
    let app = spawn_app(test_config()).await;
    let base = fast_encounter();
    let climb = |rate: Value, cleared: Value| {
        let r = with(base.clone(), "/aircraft/0/vertical_rate_fpm", rate);
        with(r, "/aircraft/0/cleared_level_ft", cleared)
    };
    let layers = json!([{"base_ft": 0, "from_deg": 270, "speed_kt": 40},
                        {"base_ft": 36000, "from_deg": 250, "speed_kt": 90}]);
    let cases: Vec<(&str, Value)> = vec![
        // Semantics, pointed at by the core.
        (
            "/wind/speed_kt",
            with(
                base.clone(),
                "/wind",
                json!({"from_deg": 270, "speed_kt": 300}),
            ),
        ),
        (
            "/wind/from_deg",
            with(
                base.clone(),
                "/wind",
                json!({"from_deg": 400, "speed_kt": 30}),
            ),
        ),
        (
            "/wind/1/speed_kt",
            with(
                with(base.clone(), "/wind", layers.clone()),
                "/wind/1/speed_kt",
                json!(-3),
            ),
        ),
        (
            "/wind/1/base_ft",
            with(
                base.clone(),
                "/wind",
                json!([{"base_ft": 0, "from_deg": 1, "speed_kt": 3}, {"from_deg": 2, "speed_kt": 4}]),
            ),
        ),
        (
            "/aircraft/0/cleared_level_ft",
            with(base.clone(), "/aircraft/0/vertical_rate_fpm", json!(1500)),
        ),
        (
            "/aircraft/0/vertical_rate_fpm",
            climb(json!(1500), json!(33000)),
        ),
        (
            "/aircraft/0/vertical_rate_fpm",
            climb(json!(9000), json!(39000)),
        ),
        (
            "/aircraft/0/cleared_level_ft",
            climb(json!(1500), json!(70000)),
        ),
        (
            "/aircraft/0/track_deg",
            with(base.clone(), "/aircraft/0/track_deg", json!(400)),
        ),
        (
            "/aircraft/0/ground_speed_kt",
            with(base.clone(), "/aircraft/0/ground_speed_kt", json!(0)),
        ),
        (
            "/aircraft/0/route/0/name",
            with(
                base.clone(),
                "/aircraft/0/route",
                json!([{"name": "NOT A FIX", "x_nm": 0, "y_nm": 1}]),
            ),
        ),
        (
            "/aircraft/0/exit/name",
            with(
                base.clone(),
                "/aircraft/0/exit/name",
                json!("LONGER-THAN-12"),
            ),
        ),
        // Shapes, pointed at by the parser.
        (
            "/wind/0/speed_kt",
            with(
                base.clone(),
                "/wind",
                json!([{"from_deg": 270, "speed_kt": "fast"}]),
            ),
        ),
        (
            "/wind/gusts_kt",
            with(
                base.clone(),
                "/wind",
                json!({"from_deg": 270, "speed_kt": 30, "gusts_kt": 50}),
            ),
        ),
        (
            "/aircraft/0/route/0",
            with(
                base.clone(),
                "/aircraft/0/route",
                json!([{"name": "TOP", "x_nm": 0}]),
            ),
        ),
        (
            "/aircraft/0/route/0/name",
            with(
                base.clone(),
                "/aircraft/0/route",
                json!([{"name": 5, "x_nm": 0, "y_nm": 1}]),
            ),
        ),
        (
            "/aircraft/1/manoeuvrable",
            with(base.clone(), "/aircraft/1/manoeuvrable", json!("no")),
        ),
        (
            "/aircraft/0/track_deg",
            with(base.clone(), "/aircraft/0/track_deg", json!("north")),
        ),
    ];
    for (pointer, request) in cases {
        let resp = app.post(&request).await;
        let status = resp.status();
        let v: Value = resp.json().await.unwrap();
        assert_eq!(status, 422, "{pointer}: {v}");
        assert_eq!(v["errors"][0]["pointer"], pointer, "{v}");
        assert!(v["errors"][0]["reason"].as_str().unwrap().len() > 5, "{v}");
    }
    // A ground speed alone is enough: the true airspeed is derived.
    let mut gs_only = with(base.clone(), "/aircraft/0/ground_speed_kt", json!(480));
    gs_only["aircraft"][0]
        .as_object_mut()
        .unwrap()
        .remove("speed_kt");
    gs_only["deadline_s"] = json!(0.2);
    let resp = app.post(&gs_only).await;
    assert_eq!(resp.status(), 201, "{}", resp.text().await.unwrap());
}

/// FL380 with a 70 kt westerly: an eastbound B738 at 500 kt over the ground (430 kt true),
/// crossing a northbound A21N at 480 kt over the ground; given by their ground speeds alone,
/// as surveillance reports them.
fn tailwind_encounter() -> Value {
    json!({
        "deadline_s": 2.0,
        "wind": {"from_deg": 270, "speed_kt": 70},
        "aircraft": [
            {"callsign": "RYR4TX", "type": "B738", "position": {"x_nm": -45, "y_nm": 1},
             "altitude_ft": 38000, "ground_speed_kt": 500, "exit": {"x_nm": 45, "y_nm": 1}},
            {"callsign": "WZZ81K", "type": "A21N", "position": {"x_nm": 1, "y_nm": -45},
             "altitude_ft": 38000, "ground_speed_kt": 480, "exit": {"x_nm": 1, "y_nm": 45}}
        ]
    })
}

/// Wind by layers; SWR12A on a heading 15 degrees off its exit; EDW3K climbing from FL330
/// through FL360 to FL380; DLH9Y locked (another sector's); BAW4 reporting a ground speed
/// that disagrees with its airspeed and the wind (a warning).
fn real_picture() -> Value {
    json!({
        "deadline_s": 3.0,
        "wind": [{"base_ft": 0, "from_deg": 250, "speed_kt": 40},
                 {"base_ft": 36000, "from_deg": 270, "speed_kt": 80}],
        "aircraft": [
            {"callsign": "SWR12A", "type": "A320", "position": {"x_nm": -40, "y_nm": 0},
             "altitude_ft": 36000, "speed_kt": 450, "track_deg": 75,
             "exit": {"name": "LUMAR", "x_nm": 40, "y_nm": 0}},
            {"callsign": "EDW3K", "type": "E190", "position": {"x_nm": 0, "y_nm": -40},
             "altitude_ft": 33000, "speed_kt": 430, "vertical_rate_fpm": 800,
             "cleared_level_ft": 38000, "exit": {"x_nm": 0, "y_nm": 40}},
            {"callsign": "DLH9Y", "type": "B39M", "position": {"x_nm": -40, "y_nm": 15},
             "altitude_ft": 36000, "speed_kt": 440, "manoeuvrable": false,
             "exit": {"x_nm": 40, "y_nm": 15}},
            {"callsign": "BAW4", "type": "B738", "position": {"x_nm": 40, "y_nm": -10},
             "altitude_ft": 36000, "speed_kt": 440, "ground_speed_kt": 400,
             "route": [{"name": "TOP", "x_nm": 0, "y_nm": -12}],
             "exit": {"x_nm": -40, "y_nm": -10}}
        ]
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_pictures_are_accepted_with_their_warnings() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    for (request, warnings) in [
        (tailwind_encounter(), json!([])),
        (real_picture(), json!(["/aircraft/3/ground_speed_kt"])),
    ] {
        let resp = app.post(&request).await;
        assert_eq!(resp.status(), 201);
        let created: Value = resp.json().await.unwrap();
        let pointers: Vec<&Value> = created["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| &w["pointer"])
            .collect();
        assert_eq!(json!(pointers), warnings, "{created}");
        for w in created["warnings"].as_array().unwrap() {
            assert!(w["message"].as_str().unwrap().contains("kt"), "{w}");
        }
        let (status, state) = app
            .get_json(created["links"]["self"].as_str().unwrap())
            .await;
        assert_eq!(status, 200);
        assert_eq!(state["warnings"], created["warnings"]);
        let del = app
            .client
            .delete(app.url(created["links"]["self"].as_str().unwrap()))
            .send()
            .await
            .unwrap();
        assert_eq!(del.status(), 204);
    }
    // A route point being passed is dropped, with a warning at its pointer.
    let mut passing = fast_encounter();
    passing["aircraft"][0]["route"] = json!([{"name": "PASS", "x_nm": -39.8, "y_nm": 0}]);
    passing["deadline_s"] = json!(0.2);
    let created: Value = app.post(&passing).await.json().await.unwrap();
    assert_eq!(
        created["warnings"][0]["pointer"], "/aircraft/0/route/0",
        "{created}"
    );
}

/// The stream of `request`, checked: it ends with `done` (a deadline or every rung searched,
/// never an error or `no_solution`), every advisory keeps the minima in 3-D by the test's own
/// reading of the motion rule, and the server's own check refused none. Returns the
/// advisories.
async fn resolved(app: &TestApp, request: &Value) -> Vec<Value> {
    let resp = app.post_stream(request).await;
    assert_eq!(resp.status(), 200);
    let deadline = Duration::from_secs_f64(request["deadline_s"].as_f64().unwrap());
    let events = read_events(resp, deadline + Duration::from_secs(3)).await;
    let done = &events.last().expect("events").data;
    assert!(
        ["deadline", "exhausted"].contains(&done["reason"].as_str().unwrap()),
        "{done}"
    );
    let advs: Vec<Value> = advisories(&events).into_iter().cloned().collect();
    assert!(!advs.is_empty(), "no advisory: {events:?}");
    for adv in &advs {
        assert_eq!(adv["separated"], true, "{adv}");
        assert_eq!(adv["losses"], json!([]));
        assert_separated(request, adv);
    }
    assert_eq!(app.metric("lumberjack_verify_failures_total").await, 0.0);
    advs
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_500_kt_encounter_at_fl380_with_a_tailwind_is_resolved() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let request = tailwind_encounter();
    let advs = resolved(&app, &request).await;
    let first = &advs.last().unwrap()["aircraft"][0]["trajectory"][0];
    assert!(
        (first["ground_speed_kt"].as_f64().unwrap() - 500.0).abs() < 0.5,
        "{first}"
    );
    assert!(
        (first["speed_kt"].as_f64().unwrap() - 430.0).abs() < 0.5,
        "{first}"
    );
    assert!(
        (first["track_deg"].as_f64().unwrap() - 90.0).abs() < 0.5,
        "{first}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wind_tracks_a_climb_and_locked_traffic_are_resolved_in_3d() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let request = real_picture();
    let advs = resolved(&app, &request).await;
    // The locked aircraft keeps its nominal: no orders, the trajectory it flies alone.
    let mut alone = request.clone();
    alone["aircraft"] = json!([request["aircraft"][2].clone()]);
    alone["deadline_s"] = json!(1.0);
    let solo = resolved(&app, &alone).await;
    let nominal = solo.last().unwrap()["aircraft"][0]["trajectory"].clone();
    for adv in &advs {
        let locked = &adv["aircraft"][2];
        assert_eq!(locked["callsign"], "DLH9Y");
        assert_eq!(locked["orders"], json!([]), "{locked}");
        // Zero up to rounding: its fuel and the reference's are two sums of the same legs.
        let extra_kg = locked["extra_fuel_kg"].as_f64().unwrap();
        assert!(extra_kg.abs() < 1e-9, "{locked}");
        assert_eq!(locked["trajectory"], nominal, "{locked}");
    }
    let best = advs.last().unwrap();
    // The climber climbs, at its rate, from its level, to its cleared level or to the last
    // level it is told (vertical orders are on).
    let climber = best["aircraft"][1]["trajectory"].as_array().unwrap();
    assert_eq!(climber[0]["alt_ft"].as_f64(), Some(33000.0));
    assert_eq!(climber[0]["vertical_rate_fpm"].as_f64(), Some(800.0));
    let cleared_ft = best["aircraft"][1]["orders"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|o| o["level_ft"].as_f64())
        .next_back()
        .unwrap_or(38000.0);
    assert!(
        climber
            .iter()
            .any(|p| p["alt_ft"].as_f64() == Some(cleared_ft)),
        "{climber:?}"
    );
    // A direct order goes to a named point.
    for a in best["aircraft"].as_array().unwrap() {
        for o in a["orders"].as_array().unwrap() {
            if o["kind"] == "direct" {
                let name = o["waypoint"].as_str().unwrap();
                assert!(o["text"]
                    .as_str()
                    .unwrap()
                    .contains(&format!("DIRECT {name}")));
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_conflict_already_in_loss_gets_a_flagged_best_effort_advisory() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    // Side by side, 3 NM apart at the same level, same way, same speed: in loss at T+0.
    let request = json!({
        "deadline_s": 2.0,
        "aircraft": [
            {"callsign": "AFR1", "type": "A320", "position": {"x_nm": -40, "y_nm": 0},
             "altitude_ft": 35000, "speed_kt": 450, "exit": {"x_nm": 40, "y_nm": 0}},
            {"callsign": "AFR2", "type": "A320", "position": {"x_nm": -40, "y_nm": 3},
             "altitude_ft": 35000, "speed_kt": 450, "exit": {"x_nm": 40, "y_nm": 3}}
        ]
    });
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let events = read_events(resp, Duration::from_secs(5)).await;
    let done = &events.last().expect("events").data;
    assert!(
        ["deadline", "exhausted"].contains(&done["reason"].as_str().unwrap()),
        "never a silent no_solution: {done}"
    );
    let advs = advisories(&events);
    assert!(!advs.is_empty(), "a best-effort advisory: {events:?}");
    for adv in &advs {
        assert_eq!(adv["separated"], false, "{adv}");
        let losses = adv["losses"].as_array().unwrap();
        assert_eq!(losses.len(), 1, "{adv}");
        let mut pair: Vec<&str> = losses[0]["pair"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap())
            .collect();
        pair.sort_unstable();
        assert_eq!(pair, ["AFR1", "AFR2"]);
        assert_eq!(losses[0]["from_s"].as_f64(), Some(0.0));
        let min = losses[0]["min_separation_nm"].as_f64().unwrap();
        assert!(min <= 3.0 + 1e-6, "{min}");
        assert_separated(&request, adv);
    }
    assert_eq!(app.metric("lumberjack_verify_failures_total").await, 0.0);
}
