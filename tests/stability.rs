//! The stream does not churn (issue 12, Stability): on the 20-aircraft Roundabout, a real
//! server and SSE client, each advisory after the first saves at least `min_improvement_kg`
//! (default 1 kg) over the one before it, unless it is proven optimal or follows a best
//! effort, and the last advisory before `done` is the best of the stream.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

mod common;

use std::time::Duration;

use common::*;
use lumberjack::wire::ConflictRequest;
use lumberjack_core::scenario::{self, Noise};

/// The default.
const MIN_IMPROVEMENT_KG: f64 = 1.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_roundabout_streams_a_handful_of_advisories_and_ends_on_the_best() {
    let _solves = SOLVES.lock().await;
    let app = spawn_app(test_config()).await;
    let spec = scenario::roundabout(20, 1, Noise::PAPER);
    let mut request = serde_json::to_value(ConflictRequest::from_spec(&spec)).unwrap();
    request["deadline_s"] = 5.0.into();
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let events = read_events(resp, Duration::from_secs(30)).await;
    assert_eq!(events.last().map(|e| e.event.as_str()), Some("done"));
    let advs = advisories(&events);
    assert!(!advs.is_empty(), "at least one advisory");
    for pair in advs.windows(2) {
        let (prev, next) = (pair[0], pair[1]);
        let saved_kg =
            prev["extra_fuel_kg"].as_f64().unwrap() - next["extra_fuel_kg"].as_f64().unwrap();
        let after_best_effort = prev["separated"] == false;
        let proven = next["proven_optimal"] == true;
        // The last may save less: it is the best, released just before `done`.
        let last = std::ptr::eq(next, *advs.last().unwrap());
        assert!(
            saved_kg >= MIN_IMPROVEMENT_KG || proven || after_best_effort || last,
            "advisory {} saves only {saved_kg} kg over {}",
            next["seq"],
            prev["seq"]
        );
    }
    // The best is the last: no advisory of the stream has less extra fuel, and it is
    // separated if any is.
    let last = advs.last().unwrap();
    let best_kg = advs
        .iter()
        .filter(|a| a["separated"] == last["separated"])
        .map(|a| a["extra_fuel_kg"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(last["extra_fuel_kg"].as_f64(), Some(best_kg));
    assert!(last["separated"] == true || advs.iter().all(|a| a["separated"] == false));
    let done = &events.last().unwrap().data;
    // A slow reader skips to the latest advisory: it may see fewer than were streamed.
    assert!(done["advisories"].as_u64() >= Some(advs.len() as u64));
    eprintln!(
        "20-aircraft Roundabout, 5 s: {} advisories streamed, {} read (done: {}), extra fuel {} -> {} kg",
        done["advisories"],
        advs.len(),
        done["reason"],
        advs[0]["extra_fuel_kg"],
        last["extra_fuel_kg"]
    );
}

/// A negative threshold is refused on its pointer (JSON has no NaN or infinity: a
/// non-finite one cannot arrive).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_threshold_is_refused_on_its_pointer() {
    let app = spawn_app(test_config()).await;
    let mut request = example("crossing", 1.0);
    request["min_improvement_kg"] = (-0.5).into();
    let resp = app.post(&request).await;
    assert_eq!(resp.status().as_u16(), 422);
    let body: serde_json::Value = resp.json().await.unwrap();
    assert_eq!(
        body["errors"][0]["pointer"], "/min_improvement_kg",
        "{body}"
    );
}
