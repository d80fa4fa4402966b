//! The stream does not churn (issue 12, Stability): on the 20-aircraft Roundabout over a full
//! 20 s stream, a real server and SSE client, with the request's defaults, a handful of
//! advisories are streamed; each after the first separated one saves at least the threshold
//! (the larger of `min_improvement_kg` and `min_improvement_pct` of the one before) unless it
//! is proven optimal or is the best released just before `done`; and the last one is the best
//! the solve found. Assertions are on counts and costs (and the deadline), never on timings.

use std::time::Duration;

use crate::common::*;
use lumberjack::wire::ConflictRequest;
use lumberjack_core::scenario::{self, Noise};
use serde_json::Value;

/// The target: "a handful of advisories, not dozens" (47 before issue 12, 35 with the
/// 1 kg threshold alone; 6 measured with the defaults, 5 to 7 on a replay of the stream
/// stretched up to 10 times for a loaded machine). Best efforts included.
const MAX_ADVISORIES: u64 = 8;
/// Why 20 s (the slow tier): "a handful, not dozens" is a claim about a stream of the
/// service's default deadline, the one a workstation gets; a shorter stream holds only a
/// prefix of its advisories, so it could pass without the threshold.
const DEADLINE_S: f64 = 20.0;

fn kg(a: &Value) -> f64 {
    a["extra_fuel_kg"].as_f64().unwrap()
}

/// The defaults' threshold over an advisory of `shown_kg` extra fuel.
fn threshold_kg(shown_kg: f64) -> f64 {
    ConflictRequest::DEFAULT_MIN_IMPROVEMENT_KG
        .max(ConflictRequest::DEFAULT_MIN_IMPROVEMENT_PCT / 100.0 * shown_kg)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_the_roundabout_streams_a_handful_of_advisories_and_ends_on_the_best() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let spec = scenario::roundabout(20, 1, Noise::PAPER);
    let mut request = serde_json::to_value(ConflictRequest::from_spec(&spec)).unwrap();
    request["deadline_s"] = DEADLINE_S.into();
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let events = read_events(resp, Duration::from_secs(60)).await;
    let done = &events.last().expect("events").data;
    assert_eq!(events.last().map(|e| e.event.as_str()), Some("done"));
    assert!(
        Duration::from_millis(done["elapsed_ms"].as_u64().unwrap())
            <= Duration::from_secs_f64(DEADLINE_S) + slack()
    );
    // A slow reader skips to the latest advisory: replay every one from the log.
    let replay = app
        .client
        .get(app.url(&format!("{location}/events")))
        .header("accept", "text/event-stream")
        .header("last-event-id", "0")
        .send()
        .await
        .unwrap();
    let replayed = read_events(replay, Duration::from_secs(10)).await;
    let advs = advisories(&replayed);
    let streamed = done["advisories"].as_u64().unwrap();
    assert_eq!(
        advs.len() as u64,
        streamed,
        "the replay holds every advisory"
    );
    assert!(
        (1..=MAX_ADVISORIES).contains(&streamed),
        "{streamed} advisories streamed, target at most {MAX_ADVISORIES}"
    );
    let last = *advs.last().unwrap();
    assert_eq!(last["separated"], true, "the Roundabout is resolved");
    for pair in advs.windows(2) {
        let (prev, next) = (pair[0], pair[1]);
        if prev["separated"] == false {
            continue; // Safety first: the first separated one, or a smaller loss.
        }
        assert_eq!(next["separated"], true, "a best effort after a resolution");
        let saved_kg = kg(prev) - kg(next);
        let proven = next["proven_optimal"] == true && prev["proven_optimal"] == false;
        if proven {
            assert!(saved_kg >= 0.0, "a proven optimum costs more: {next}");
        } else if std::ptr::eq(next, last) {
            // The best found, released just before `done`: it may save less.
            assert!(
                saved_kg > 0.0,
                "the last one saves nothing: {}",
                next["seq"]
            );
        } else {
            assert!(
                saved_kg >= threshold_kg(kg(prev)),
                "advisory {} saves only {saved_kg:.2} kg over {} ({:.2} kg)",
                next["seq"],
                prev["seq"],
                kg(prev)
            );
        }
    }
    // The last one is the best the solve found: what `GET` says is its best, and no
    // advisory of the stream has less extra fuel.
    let (status, state) = app.get_json(&location).await;
    assert_eq!(status, 200);
    assert_eq!(state["best"]["seq"], last["seq"]);
    assert_eq!(state["best"]["extra_fuel_kg"], last["extra_fuel_kg"]);
    assert!(advs
        .iter()
        .all(|a| a["separated"] == false || kg(a) >= kg(last)));
    eprintln!(
        "20-aircraft Roundabout, {DEADLINE_S} s: {streamed} advisories (done: {}), extra fuel {} -> {} kg",
        done["reason"], advs[0]["extra_fuel_kg"], last["extra_fuel_kg"]
    );
}

/// Thresholds out of range are refused on their pointers (JSON has no NaN or infinity: a
/// non-finite one cannot arrive).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_threshold_is_refused_on_its_pointer() {
    let app = spawn_app(test_config()).await;
    for (field, value) in [
        ("min_improvement_kg", -0.5),
        ("min_improvement_pct", -1.0),
        ("min_improvement_pct", 101.0),
        ("min_interval_s", -0.1),
        ("min_interval_s", 61.0),
    ] {
        let mut request = example("crossing", 1.0);
        request[field] = value.into();
        let resp = app.post(&request).await;
        assert_eq!(resp.status().as_u16(), 422, "{field} = {value}");
        let body: Value = resp.json().await.unwrap();
        assert_eq!(
            body["errors"][0]["pointer"],
            format!("/{field}"),
            "{field} = {value}: {body}"
        );
    }
}
