//! `"solver"` in a request, against a real server on 127.0.0.1 port 0 and a real SSE client:
//! `"sbf-classic"` runs the paper's SBF (Algorithm 1) on every rung of the anytime ladder, the
//! default the exact search, and on a small conflict whose whole ladder both finish they
//! reach the same optimum; an unknown solver is a 422 that names the field.

use std::time::Duration;

use crate::common::*;
use lumberjack::service::Config;
use serde_json::{json, Value};

/// Streams one solve to its end; returns its advisories and `done`.
async fn solve(app: &TestApp, request: &Value) -> (Vec<Value>, Value) {
    let resp = app.post_stream(request).await;
    assert_eq!(resp.status(), 200);
    let deadline_s = request["deadline_s"].as_f64().unwrap();
    let events = read_events(resp, Duration::from_secs_f64(deadline_s + 10.0)).await;
    let done = events.last().expect("events");
    assert_eq!(done.event, "done", "the stream ends with done");
    let advs: Vec<Value> = advisories(&events).into_iter().cloned().collect();
    for adv in &advs {
        assert_separated(request, adv);
    }
    (advs, done.data.clone())
}

/// The names of the searches that produced the advisories.
fn producers(advs: &[Value]) -> Vec<&str> {
    advs.iter().map(|a| a["solver"].as_str().unwrap()).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sbf_and_the_exact_search_reach_the_same_optimum() {
    let _solves = solves().await;
    // One search thread: the rungs run in ladder order, each from the same bound, whichever
    // search runs them. Two aircraft close the whole ladder in about a second, so the
    // deadline (the largest allowed) is never what ends the solves, even on a busy machine.
    // The paper's fuel model: with the fuel tables (issue 26) the greedy already finds this
    // crossing's optimum on every rung, and neither search has anything cheaper to stream.
    let app = spawn_app(Config {
        fuel_model: lumberjack_core::model::FuelModel::Paper,
        ..test_config()
    })
    .await;
    let exact_req = example("crossing", 20.0);
    let mut sbf_req = exact_req.clone();
    sbf_req["solver"] = json!("sbf-classic");

    let (exact_advs, exact_done) = solve(&app, &exact_req).await;
    let (sbf_advs, sbf_done) = solve(&app, &sbf_req).await;

    // Every rung finished: each search proved its rungs' optima below the bound.
    assert_eq!(exact_done["reason"], "exhausted", "{exact_done}");
    assert_eq!(sbf_done["reason"], "exhausted", "{sbf_done}");
    let exact_names = producers(&exact_advs);
    let sbf_names = producers(&sbf_advs);
    assert!(exact_names.contains(&"exact"), "{exact_names:?}");
    assert!(!exact_names.contains(&"sbf-classic"), "{exact_names:?}");
    assert!(sbf_names.contains(&"sbf-classic"), "{sbf_names:?}");
    assert!(!sbf_names.contains(&"exact"), "{sbf_names:?}");
    let last = |advs: &[Value]| advs.last().expect("an advisory")["cost_g"].as_i64();
    assert!(last(&exact_advs).is_some());
    assert_eq!(last(&sbf_advs), last(&exact_advs), "the same optimum");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_solver_is_refused_with_its_field() {
    let app = spawn_app(test_config()).await;
    let mut bad = example("crossing", 2.0);
    // The old spelling too: one word for it, the advisory's `sbf-classic`.
    bad["solver"] = json!("sbf");
    let resp = app.post(&bad).await;
    assert_eq!(resp.status(), 422);
    assert_eq!(resp.headers()["content-type"], "application/problem+json");
    let v: Value = resp.json().await.expect("problem json");
    assert_eq!(v["errors"][0]["pointer"], "/solver", "{v}");
    let reason = v["errors"][0]["reason"].as_str().unwrap();
    assert!(reason.contains("`exact` or `sbf-classic`"), "{reason}");
}
