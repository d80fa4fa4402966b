//! Time on the wire (issue 12), against a real server on 127.0.0.1 with a real SSE client:
//! every order of every advisory event of full 20 s streams is at least `reaction_s` after
//! the event's emission (`emitted_at`, stamped by the event log) and its `at` is the state
//! time plus its `t_s`; a picture 20 s old still gets orders in the future; a stale, future
//! or unreadable `state_time` is a 422 on its pointer.

use std::time::{Duration, SystemTime};

use crate::common::*;
use lumberjack::wire::{ConflictRequest, WireTime};
use lumberjack_core::scenario::{self, Noise};
use serde_json::Value;

fn time_of(v: &Value) -> WireTime {
    WireTime::parse(v.as_str().unwrap_or_else(|| panic!("not a time: {v}")))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The 20-aircraft Roundabout as a request with the service's defaults (the scenario's spec
/// is the idealised world, said explicitly in the document `from_spec` writes).
fn roundabout_20() -> Value {
    let spec = scenario::roundabout(20, 1, Noise::PAPER);
    let mut request = serde_json::to_value(ConflictRequest::from_spec(&spec)).unwrap();
    let doc = request.as_object_mut().unwrap();
    for field in ["reaction_s", "execution_delay_s", "bank_deg"] {
        doc.remove(field);
    }
    request
}

/// Checks every order of every advisory of a stream; returns (advisories, orders) seen.
fn check_times(name: &str, request: &Value, events: &[Received]) -> (usize, usize) {
    let mut orders = 0;
    let advs = advisories(events);
    for adv in &advs {
        let emitted = time_of(&adv["emitted_at"]);
        // Stamped by this machine's clock when sent: never after it was read here.
        assert!(
            emitted.to_system() <= SystemTime::now(),
            "{name}: {emitted}"
        );
        let assumptions = &adv["assumptions"];
        let reaction_s = assumptions["reaction_s"].as_f64().expect("the default");
        assert_eq!(reaction_s, 10.0, "{name}");
        assert_eq!(assumptions["execution_delay_s"], 10.0, "{name}");
        assert_eq!(assumptions["bank_deg"], 25.0, "{name}");
        let state_time = time_of(&assumptions["state_time"]);
        if let Some(asked) = request.get("state_time") {
            assert_eq!(state_time, time_of(asked), "{name}");
        }
        let earliest_s = assumptions["earliest_order_s"].as_f64().unwrap();
        for a in adv["aircraft"].as_array().unwrap() {
            for o in a["orders"].as_array().unwrap() {
                orders += 1;
                let t_s = o["t_s"].as_f64().unwrap();
                let at = time_of(&o["at"]);
                // `at` is the state time plus `t_s`, written to the millisecond, truncated.
                let off_s = at.seconds_since(state_time.plus_s(t_s));
                assert!(
                    (-0.001..=0.0).contains(&off_s),
                    "{name} seq {}: at {at}, state time {state_time} + {t_s} s",
                    adv["seq"]
                );
                assert!(
                    at >= emitted.plus_s(reaction_s),
                    "{name} seq {}: {} at {at}, emitted {emitted}, reaction {reaction_s} s",
                    adv["seq"],
                    o["text"]
                );
                assert!(t_s >= earliest_s, "{name}: {t_s} s before {earliest_s} s");
            }
        }
    }
    (advs.len(), orders)
}

async fn stream(app: &TestApp, request: &Value) -> Vec<Received> {
    let resp = app.post_stream(request).await;
    assert_eq!(resp.status(), 200);
    read_events(resp, Duration::from_secs(60)).await
}

/// Why 20 s (the slow tier): an advisory emitted late in the stream has less of the picture's
/// future left before its first order, the case a short stream never reaches; 20 s is the
/// service's default deadline, the stream a workstation gets.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_no_order_of_a_20_s_stream_is_due_within_the_reaction_time_of_its_event() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let mut roundabout = roundabout_20();
    roundabout["deadline_s"] = 20.0.into();
    // The crossing with its own 20 s deadline, and a state time of its own.
    let mut crossing = example("crossing", 20.0);
    crossing["state_time"] = WireTime::now().to_string().into();
    // Two solves of one search thread each: both fit on two cores at once.
    let (r, c) = tokio::join!(stream(&app, &roundabout), stream(&app, &crossing));
    let mut total = 0;
    for (name, request, events) in [
        ("roundabout-20", &roundabout, &r),
        ("crossing", &crossing, &c),
    ] {
        assert_eq!(events.last().unwrap().event, "done", "{name}");
        let (advs, orders) = check_times(name, request, events);
        assert!(advs > 0, "{name}: no advisory");
        eprintln!("{name}: {advs} advisories read, {orders} orders checked");
        total += orders;
    }
    assert!(total > 0, "no order to check: the test could not fail");
    assert_eq!(
        app.metric("lumberjack_verify_failures_total").await,
        0.0,
        "every advisory passed the independent check"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_picture_20_s_old_still_gets_orders_in_the_future() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let mut request = example("head-on", 2.0);
    let state_time = WireTime::now().plus_s(-20.0);
    request["state_time"] = state_time.to_string().into();
    let events = stream(&app, &request).await;
    let (advs, orders) = check_times("head-on, 20 s old", &request, &events);
    assert!(advs > 0 && orders > 0, "{advs} advisories, {orders} orders");
    let first = advisories(&events)[0];
    // T+0 is the picture's time: the horizon is 20 s later than for a fresh one.
    let earliest_s = first["assumptions"]["earliest_order_s"].as_f64().unwrap();
    assert!(earliest_s >= 20.0 + 2.0 + 10.0 + 1.0, "{earliest_s}");
    assert_separated(&request, first);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stale_future_or_unreadable_state_time_is_refused_on_its_pointer() {
    let app = spawn_app(test_config()).await;
    let now = WireTime::now();
    let cases: [(Value, &str); 5] = [
        (now.plus_s(-31.0).to_string().into(), "older than 30 s"),
        (now.plus_s(5.0).to_string().into(), "ahead"),
        ("yesterday".into(), "RFC 3339"),
        ("2026-12-15T12:00:00".into(), "RFC 3339"),
        (1_765_800_000.into(), "string"),
    ];
    for (state_time, why) in cases {
        let mut request = example("crossing", 1.0);
        request["state_time"] = state_time.clone();
        let resp = app.post(&request).await;
        assert_eq!(resp.status().as_u16(), 422, "{state_time}");
        let body: Value = resp.json().await.unwrap();
        assert_eq!(body["errors"][0]["pointer"], "/state_time", "{body}");
        let reason = body["errors"][0]["reason"].as_str().unwrap();
        assert!(reason.contains(why), "{state_time}: {reason}");
    }
    // The age is the service's to set.
    let strict = spawn_app(lumberjack::service::Config {
        max_state_age_s: 5.0,
        ..test_config()
    })
    .await;
    let mut request = example("crossing", 1.0);
    request["state_time"] = now.plus_s(-10.0).to_string().into();
    assert_eq!(strict.post(&request).await.status().as_u16(), 422);
    request["state_time"] = now.to_string().into();
    assert_eq!(strict.post(&request).await.status().as_u16(), 201);
}
