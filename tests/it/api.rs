//! The service against a real HTTP client and SSE parser, on a real server on 127.0.0.1
//! port 0: streams and their deadline, errors, admission, cancellation, replay, shutdown.
//! Deadlines are 1-3 s to keep the suite fast; tests that run solves take [`solves`](crate::common::solves) so that
//! their timings do not depend on each other.

use std::time::{Duration, Instant};

use crate::common::*;
use eventsource_stream::Eventsource;
use lumberjack::service::Config;
use serde_json::{json, Value};

/// Checks a whole POST stream: advisories, then `done` last and in time; returns the events.
async fn check_stream(app: &TestApp, request: &Value) -> Vec<Received> {
    let deadline = Duration::from_secs_f64(request["deadline_s"].as_f64().unwrap());
    let sent = Instant::now();
    let resp = app.post_stream(request).await;
    assert_eq!(resp.status(), 200);
    let h = resp.headers();
    assert!(h["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/event-stream"));
    assert_eq!(h["cache-control"], "no-cache");
    assert_eq!(h["x-accel-buffering"], "no");
    assert!(h["location"]
        .to_str()
        .unwrap()
        .starts_with("/v1/conflicts/"));
    assert!(h.contains_key("x-request-id"));
    let events = read_events(resp, deadline + Duration::from_secs(2)).await;

    let last = events.last().expect("events");
    assert_eq!(last.event, "done", "the stream ends with done");
    assert_eq!(events.iter().filter(|e| e.event == "done").count(), 1);
    let late = last.at.saturating_duration_since(sent + deadline);
    assert!(late <= slack(), "done {late:?} after the deadline");

    let advs = advisories(&events);
    assert!(!advs.is_empty(), "at least one advisory");
    let mut prev: Option<&Value> = None;
    for (e, adv) in events.iter().filter(|e| e.event == "advisory").zip(&advs) {
        assert_eq!(e.id, adv["seq"].to_string(), "the event id is the seq");
        assert_separated(request, adv);
        if let Some(p) = prev {
            assert!(adv["seq"].as_u64() > p["seq"].as_u64());
            assert!(
                adv["extra_fuel_kg"].as_f64() <= p["extra_fuel_kg"].as_f64(),
                "extra fuel rose from {} to {}",
                p["extra_fuel_kg"],
                adv["extra_fuel_kg"]
            );
            assert!(adv["cost_g"].as_i64() <= p["cost_g"].as_i64());
        }
        prev = Some(adv);
    }
    assert!(last.data["advisories"].as_u64().unwrap() >= advs.len() as u64);
    let first = events
        .iter()
        .find(|e| e.event == "advisory")
        .map(|e| e.at - sent);
    let end_ms = last.at.duration_since(sent).as_secs_f64() * 1e3 - deadline.as_secs_f64() * 1e3;
    eprintln!(
        "{} aircraft: first advisory {first:?} after the POST, \
         done {end_ms:+.1} ms from the deadline ({})",
        request["aircraft"].as_array().map_or(0, Vec::len),
        last.data["reason"]
    );
    events
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn streams_give_safe_improving_advisories_and_end_in_time() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let events = check_stream(&app, &example("crossing", 2.0)).await;
    assert!(["deadline", "exhausted"]
        .contains(&events.last().unwrap().data["reason"].as_str().unwrap()));
    assert!(events.iter().any(|e| e.event == "progress"));
    // Four aircraft, 1.5 s: runs to its deadline (its whole ladder takes about 3 s here, so
    // a 3 s deadline would sometimes see it exhausted just before).
    let events = check_stream(&app, &example("roundabout", 1.5)).await;
    assert_eq!(events.last().unwrap().data["reason"], "deadline");
    // Positions in WGS84: the output carries them too.
    let events = check_stream(&app, &example("crossing-geo", 1.0)).await;
    let adv = advisories(&events)[0];
    assert!(adv["aircraft"][0]["trajectory"][0]["lat_deg"].is_f64());
    assert!(adv["aircraft"][0]["trajectory"][0]["x_nm"].is_f64());
    let m = app.metrics().await;
    assert_eq!(metric_value(&m, "lumberjack_verify_failures_total"), 0.0);
    assert!(metric_value(&m, "lumberjack_first_advisory_seconds_count") >= 3.0);
    assert!(metric_value(&m, "lumberjack_deadline_overrun_seconds_count") >= 1.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_conflict_free_request_gets_one_advisory_without_orders() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let request = conflict_free();
    let events = check_stream(&app, &request).await;
    let advs = advisories(&events);
    assert_eq!(advs.len(), 1);
    assert_eq!(advs[0]["solver"], "direct");
    assert!(advs[0]["aircraft"]
        .as_array()
        .unwrap()
        .iter()
        .all(|a| a["orders"].as_array().unwrap().is_empty()));
    assert_eq!(advs[0]["extra_fuel_kg"].as_f64(), Some(0.0));
    // Vertically separated: no pair to measure.
    assert!(advs[0]["min_separation_nm"].is_null());
    let done = &events.last().unwrap().data;
    assert_eq!(done["reason"], "exhausted");
    assert_eq!(done["advisories"], 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_gets_a_precise_problem() {
    let app = spawn_app(Config {
        body_limit_bytes: 4096,
        max_aircraft: 4,
        ..test_config()
    })
    .await;
    let post = |body: Vec<u8>, ct: Option<&'static str>| {
        let mut req = app.client.post(app.url("/v1/conflicts")).body(body);
        if let Some(ct) = ct {
            req = req.header("content-type", ct);
        }
        req.send()
    };
    let json_ct = Some("application/json");
    let problem = |resp: reqwest::Response| async move {
        let status = resp.status().as_u16();
        assert_eq!(resp.headers()["content-type"], "application/problem+json");
        let v: Value = resp.json().await.expect("problem json");
        assert_eq!(v["status"], status);
        assert_eq!(v["type"], "about:blank");
        assert!(v["title"].is_string() && v["detail"].is_string());
        (status, v)
    };
    let crossing = example("crossing", 2.0);

    let (s, v) = problem(post(b"{\"aircraft\": [".to_vec(), json_ct).await.unwrap()).await;
    assert_eq!(s, 400, "{v}");

    let (s, _) = problem(post(b"{}".to_vec(), Some("text/plain")).await.unwrap()).await;
    assert_eq!(s, 415);
    let (s, _) = problem(post(b"{}".to_vec(), None).await.unwrap()).await;
    assert_eq!(s, 415);

    let (s, v) = problem(post(vec![b' '; 5000], json_ct).await.unwrap()).await;
    assert_eq!(s, 413, "{v}");

    let mut bad = crossing.clone();
    bad["aircraft"][0]["speed_kt"] = json!(-5);
    let (s, v) = problem(
        post(serde_json::to_vec(&bad).unwrap(), json_ct)
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(s, 422);
    assert_eq!(v["errors"][0]["pointer"], "/aircraft/0/speed_kt", "{v}");
    assert!(v["errors"][0]["reason"].as_str().unwrap().len() > 3);

    let mut bad = crossing.clone();
    bad["aircraft"][1]["speed_kt"] = json!("fast");
    let (s, v) = problem(
        post(serde_json::to_vec(&bad).unwrap(), json_ct)
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(
        (s, v["errors"][0]["pointer"].as_str()),
        (422, Some("/aircraft/1/speed_kt"))
    );

    let mut bad = crossing.clone();
    bad["aircraft"][0]["wingspan_m"] = json!(35);
    let (s, v) = problem(
        post(serde_json::to_vec(&bad).unwrap(), json_ct)
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(
        (s, v["errors"][0]["pointer"].as_str()),
        (422, Some("/aircraft/0/wingspan_m"))
    );

    // More than the maximum deadline is refused, not clamped.
    let bad = example("crossing", 60.0);
    let (s, v) = problem(
        post(serde_json::to_vec(&bad).unwrap(), json_ct)
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(
        (s, v["errors"][0]["pointer"].as_str()),
        (422, Some("/deadline_s"))
    );

    let mut bad = example("roundabout", 2.0);
    let one = bad["aircraft"][0].clone();
    for k in 0..2 {
        let mut extra = one.clone();
        extra["callsign"] = json!(format!("XTR{k}"));
        bad["aircraft"].as_array_mut().unwrap().push(extra);
    }
    let (s, v) = problem(
        post(serde_json::to_vec(&bad).unwrap(), json_ct)
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(s, 422, "{v}");
    assert!(
        v["errors"][0]["pointer"]
            .as_str()
            .unwrap()
            .starts_with("/aircraft"),
        "{v}"
    );

    let (s, _) = problem(
        app.client
            .get(app.url("/v1/conflicts/nope"))
            .send()
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(s, 404);
    let (s, _) = problem(
        app.client
            .get(app.url("/v1/examples/nope"))
            .send()
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(s, 404);
    let (s, _) = problem(app.client.get(app.url("/nope")).send().await.unwrap()).await;
    assert_eq!(s, 404);
    let (s, _) = problem(
        app.client
            .put(app.url("/v1/conflicts"))
            .send()
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(s, 405);

    // Nothing was admitted.
    assert_eq!(app.state.registry.len(), 0);
    let m = app.metrics().await;
    assert_eq!(
        metric_value(
            &m,
            r#"lumberjack_http_requests_total{route="/v1/conflicts",method="POST",status="422"}"#
        ),
        5.0
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_pool_answers_503_with_retry_after() {
    let _solves = solves().await;
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        ..test_config()
    })
    .await;
    let first = app.post_stream(&example("roundabout", 3.0)).await;
    assert_eq!(first.status(), 200);
    let second = app.post_stream(&example("crossing", 3.0)).await;
    assert_eq!(second.status(), 503);
    let retry: u64 = second.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!((1..=3).contains(&retry), "{retry}");
    assert_eq!(second.headers()["content-type"], "application/problem+json");
    let v: Value = second.json().await.unwrap();
    assert_eq!(v["status"], 503);
    assert_eq!(
        app.metric(r#"lumberjack_admissions_refused_total{cause="saturated"}"#)
            .await,
        1.0
    );

    // The first stream is unaffected, and its end frees the slot (when its thread has
    // returned: just before `done`, or, under load, just after the deadline's `done`).
    let events = read_events(first, Duration::from_secs(5)).await;
    assert_eq!(events.last().unwrap().event, "done");
    let probe = conflict_free();
    let admitted = wait_for(slack(), || async { app.post(&probe).await.status() == 201 }).await;
    assert!(admitted.is_some(), "the slot was not freed");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_goes_away_cancels_its_solve() {
    let _solves = solves().await;
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        ..test_config()
    })
    .await;
    let resp = app.post_stream(&example("roundabout", 10.0)).await;
    let id = resp.headers()["location"]
        .to_str()
        .unwrap()
        .trim_start_matches("/v1/conflicts/")
        .to_string();
    let mut stream = resp.bytes_stream().eventsource();
    read_until(&mut stream, "advisory", Duration::from_secs(5)).await;
    assert_eq!(app.metric("lumberjack_solves_running").await, 1.0);
    drop(stream);
    let gone = Instant::now();

    // The permit comes back at once (within the slack, the solve had 10 s to run): a new
    // solve is admitted.
    let refused = std::cell::Cell::new(0u32);
    let probe = conflict_free();
    let admitted = wait_for(slack(), || async {
        let ok = app.post(&probe).await.status() == 201;
        refused.set(refused.get() + u32::from(!ok));
        ok
    })
    .await;
    let took = gone.elapsed();
    assert!(
        admitted.is_some(),
        "no new solve admitted within {:?} of the disconnect",
        slack()
    );
    assert_eq!(
        app.metric(r#"lumberjack_cancellations_total{cause="disconnect"}"#)
            .await,
        1.0
    );
    let (_, state) = app.get_json(&format!("/v1/conflicts/{id}")).await;
    assert_eq!(state["state"], "done");
    assert_eq!(state["done"]["reason"], "cancelled");
    assert!(state["done"]["elapsed_ms"].as_u64().unwrap() < 9000);
    eprintln!(
        "disconnect to admission: {took:?} ({} refusals)",
        refused.get()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn delete_cancels_and_frees_the_worker() {
    let _solves = solves().await;
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        ..test_config()
    })
    .await;
    let resp = app.post(&example("roundabout", 10.0)).await;
    assert_eq!(resp.status(), 201);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let created: Value = resp.json().await.unwrap();
    assert_eq!(created["state"], "running");
    assert_eq!(created["links"]["self"], location.as_str());
    let events = app
        .client
        .get(app.url(created["links"]["events"].as_str().unwrap()))
        .header("accept", "text/event-stream")
        .send()
        .await
        .unwrap();
    assert_eq!(events.status(), 200);
    let mut events = events.bytes_stream().eventsource();
    read_until(&mut events, "advisory", Duration::from_secs(5)).await;

    let t0 = Instant::now();
    let del = app.client.delete(app.url(&location)).send().await.unwrap();
    assert_eq!(del.status(), 204);
    let rest = read_until(&mut events, "done", Duration::from_secs(1)).await;
    assert_eq!(rest.last().unwrap().data["reason"], "cancelled");
    assert!(t0.elapsed() < slack(), "{:?}", t0.elapsed());
    assert!(
        wait_for(slack(), || async { app.state.launcher.in_use() == 0 })
            .await
            .is_some()
    );
    assert_eq!(app.post(&conflict_free()).await.status(), 201);

    // Again: still 204, counted once.
    assert_eq!(
        app.client
            .delete(app.url(&location))
            .send()
            .await
            .unwrap()
            .status(),
        204
    );
    assert_eq!(
        app.metric(r#"lumberjack_cancellations_total{cause="delete"}"#)
            .await,
        1.0
    );
    assert_eq!(
        app.client
            .delete(app.url("/v1/conflicts/nope"))
            .send()
            .await
            .unwrap()
            .status(),
        404
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn events_replay_after_last_event_id() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let resp = app.post(&example("crossing", 2.0)).await;
    let created: Value = resp.json().await.unwrap();
    let events_url = app.url(created["links"]["events"].as_str().unwrap());

    // While running: the latest advisory first, then live to done.
    let live = read_events(
        app.client.get(&events_url).send().await.unwrap(),
        Duration::from_secs(4),
    )
    .await;
    assert_eq!(live.last().unwrap().event, "done");
    let n = live.last().unwrap().data["advisories"].as_u64().unwrap();
    assert!(n >= 2, "needs two advisories to replay, got {n}");

    let replay = |last: Option<u64>| {
        let mut req = app.client.get(&events_url);
        if let Some(l) = last {
            req = req.header("last-event-id", l.to_string());
        }
        async move { read_events(req.send().await.unwrap(), Duration::from_secs(1)).await }
    };
    let seqs = |evs: &[Received]| -> Vec<u64> {
        advisories(evs)
            .iter()
            .map(|a| a["seq"].as_u64().unwrap())
            .collect()
    };

    let all = replay(Some(0)).await;
    assert_eq!(seqs(&all), (1..=n).collect::<Vec<_>>());
    assert_eq!(all.last().unwrap().event, "done");
    assert_eq!(seqs(&replay(Some(n - 1)).await), vec![n]);
    let none = replay(Some(n)).await;
    assert_eq!(seqs(&none), Vec::<u64>::new());
    assert_eq!(none.len(), 1, "only done");
    // No header: the latest advisory is repeated.
    assert_eq!(seqs(&replay(None).await), vec![n]);

    let bad = app
        .client
        .get(&events_url)
        .header("last-event-id", "abc")
        .send()
        .await
        .unwrap();
    assert_eq!(bad.status(), 400);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_state_of_a_conflict_reads_back() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let request = example("roundabout", 1.0);
    let created: Value = app.post(&request).await.json().await.unwrap();
    let path = created["links"]["self"].as_str().unwrap().to_string();
    let (status, running) = app.get_json(&path).await;
    assert_eq!(status, 200);
    assert_eq!(running["id"], created["id"]);
    assert_eq!(running["state"], "running");
    assert!(running["done"].is_null());
    assert_eq!(running["deadline_s"], 1.0);

    let done = wait_for(Duration::from_secs(1) + slack(), || async {
        app.get_json(&path).await.1["state"] == "done"
    })
    .await;
    assert!(done.is_some());
    let (_, state) = app.get_json(&path).await;
    assert_eq!(state["done"]["reason"], "deadline");
    assert!(
        Duration::from_millis(state["elapsed_ms"].as_u64().unwrap())
            <= Duration::from_secs(1) + slack()
    );
    assert_eq!(state["advisories"], state["done"]["advisories"]);
    assert_eq!(state["best"]["seq"], state["advisories"]);
    assert_separated(&request, &state["best"]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn finished_solves_are_forgotten_after_retention() {
    let _solves = solves().await;
    let app = spawn_app(Config {
        retain: Duration::ZERO,
        ..test_config()
    })
    .await;
    let created: Value = app.post(&conflict_free()).await.json().await.unwrap();
    let path = created["links"]["self"].as_str().unwrap().to_string();
    let gone = wait_for(Duration::from_secs(2), || async {
        app.get_json(&path).await.0 == 404
    })
    .await;
    assert!(gone.is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn examples_are_listed_and_served() {
    let app = spawn_app(test_config()).await;
    let (status, list) = app.get_json("/v1/examples").await;
    assert_eq!(status, 200);
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    for want in ["crossing", "head-on", "roundabout", "overtake"] {
        assert!(names.contains(&want), "{names:?}");
    }
    for e in list.as_array().unwrap() {
        let name = e["name"].as_str().unwrap();
        assert!(!e["title"].as_str().unwrap().is_empty());
        let (status, body) = app.get_json(&format!("/v1/examples/{name}")).await;
        assert_eq!(status, 200);
        assert_eq!(
            e["aircraft"].as_u64(),
            body["aircraft"].as_array().map(|a| a.len() as u64)
        );
    }
    let roundabout = list
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "roundabout")
        .unwrap();
    assert_eq!(roundabout["aircraft"], 4);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_display_and_metrics() {
    let app = spawn_app(test_config()).await;
    let get = |p: &'static str| app.client.get(app.url(p)).send();
    let r = get("/healthz").await.unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.text().await.unwrap(), "ok");
    assert_eq!(get("/readyz").await.unwrap().status(), 200);
    for (path, ct) in [
        ("/", "text/html"),
        ("/assets/app.js", "text/javascript"),
        ("/assets/style.css", "text/css"),
    ] {
        let r = get(path).await.unwrap();
        assert_eq!(r.status(), 200, "{path}");
        assert!(
            r.headers()["content-type"]
                .to_str()
                .unwrap()
                .starts_with(ct),
            "{path}"
        );
        assert!(!r.text().await.unwrap().is_empty());
    }
    let r = get("/metrics").await.unwrap();
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("application/openmetrics-text"));
    let text = r.text().await.unwrap();
    for name in [
        "lumberjack_http_requests",
        "lumberjack_solves",
        "lumberjack_first_advisory_seconds",
        "lumberjack_advisories_per_solve",
        "lumberjack_fuel_saved_kg",
        "lumberjack_busy_workers",
        "lumberjack_solves_running",
        "lumberjack_admissions_refused",
        "lumberjack_deadline_overrun_seconds",
        "lumberjack_verify_failures",
        "lumberjack_advisories_suppressed",
        "lumberjack_solve_panics",
        "lumberjack_cancellations",
        "lumberjack_memory_limit_bytes",
        "lumberjack_memory_account_bytes",
        "lumberjack_memory_charged_bytes",
        "lumberjack_memory_charged_peak_bytes",
        "lumberjack_memory_refusals",
        "process_resident_memory_bytes",
    ] {
        // OpenMetrics names counters without `_total` in their TYPE line.
        assert!(text.contains(&format!("# TYPE {name} ")), "{name} missing");
    }
    // Every sample line is `name{labels} value` with a number.
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
    {
        let value = line.rsplit(' ').next().unwrap();
        assert!(value.parse::<f64>().is_ok(), "{line}");
    }
    assert_eq!(text.lines().last(), Some("# EOF"));
    assert!(
        metric_value(
            &text,
            r#"lumberjack_http_requests_total{route="/healthz",method="GET",status="200"}"#
        ) >= 1.0
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_drains_then_exits() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let sent = Instant::now();
    let stream = app.post_stream(&example("crossing", 2.0)).await;
    assert_eq!(stream.status(), 200);
    app.shutdown.drain();
    let r = app.client.get(app.url("/readyz")).send().await.unwrap();
    assert_eq!(r.status(), 503);
    let refused = app.post_stream(&example("head-on", 1.0)).await;
    assert_eq!(refused.status(), 503);
    assert!(refused.headers().contains_key("retry-after"));
    assert_eq!(
        app.metric(r#"lumberjack_admissions_refused_total{cause="draining"}"#)
            .await,
        1.0
    );
    // The running stream goes on to its end (the deadline at the latest).
    let events = read_events(stream, Duration::from_secs(4)).await;
    let done = events.last().unwrap();
    assert!(
        ["deadline", "exhausted"].contains(&done.data["reason"].as_str().unwrap()),
        "{:?}",
        done.data
    );
    assert!(
        done.at
            .saturating_duration_since(sent + Duration::from_secs(2))
            <= slack()
    );
    let exited = tokio::time::timeout(Duration::from_secs(3), app.server).await;
    assert!(matches!(exited, Ok(Ok(Ok(())))), "{exited:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_signal_cuts_running_solves_short() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let stream = app.post_stream(&example("roundabout", 10.0)).await;
    let mut events = stream.bytes_stream().eventsource();
    read_until(&mut events, "advisory", Duration::from_secs(5)).await;
    app.shutdown.drain();
    app.shutdown.cut();
    let t0 = Instant::now();
    let rest = read_until(&mut events, "done", Duration::from_secs(1)).await;
    assert_eq!(rest.last().unwrap().data["reason"], "shutdown");
    assert!(t0.elapsed() < slack(), "{:?}", t0.elapsed());
    drop(events);
    let exited = tokio::time::timeout(Duration::from_secs(5), app.server).await;
    assert!(matches!(exited, Ok(Ok(Ok(())))), "{exited:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stalled_clients_are_cut_off() {
    let app = spawn_app(Config {
        header_read_timeout: Duration::from_millis(300),
        body_read_timeout: Duration::from_millis(300),
        ..test_config()
    })
    .await;
    let addr = app.base.trim_start_matches("http://").to_string();
    // Plain blocking sockets, off the runtime: the test plays a client that stalls.
    let (closed_after, answer) = tokio::task::spawn_blocking(move || {
        use std::io::{Read, Write};
        let timeout = Some(Duration::from_secs(3));

        // Headers that never end: the connection is closed.
        let mut conn = std::net::TcpStream::connect(&addr).unwrap();
        conn.set_read_timeout(timeout).unwrap();
        conn.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
            .unwrap();
        let t0 = Instant::now();
        let mut buf = Vec::new();
        let _ = conn.read_to_end(&mut buf);
        let closed_after = t0.elapsed();

        // A body that never ends: 408, as a problem.
        let mut conn = std::net::TcpStream::connect(&addr).unwrap();
        conn.set_read_timeout(timeout).unwrap();
        conn.write_all(
            b"POST /v1/conflicts HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 100\r\n\r\n{\"aircraft\"",
        )
        .unwrap();
        let mut buf = vec![0u8; 4096];
        let n = conn.read(&mut buf).unwrap();
        (closed_after, String::from_utf8_lossy(&buf[..n]).to_string())
    })
    .await
    .unwrap();
    assert!(
        (Duration::from_millis(250)..Duration::from_millis(300) + slack()).contains(&closed_after),
        "stalled headers closed after {closed_after:?}"
    );
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(
        answer.to_lowercase().contains("application/problem+json"),
        "{answer}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_chunked_body_over_the_limit_is_413() {
    let app = spawn_app(Config {
        body_limit_bytes: 2048,
        ..test_config()
    })
    .await;
    let chunks = (0..10).map(|_| Ok::<_, std::io::Error>(vec![b' '; 512]));
    let resp = app
        .client
        .post(app.url("/v1/conflicts"))
        .header("content-type", "application/json")
        .body(reqwest::Body::wrap_stream(futures_util::stream::iter(
            chunks,
        )))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 413);
    assert_eq!(resp.headers()["content-type"], "application/problem+json");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_answers_the_configured_origin_only() {
    let origin = "https://display.example";
    let app = spawn_app(Config {
        cors_origin: Some(origin.parse().unwrap()),
        ..test_config()
    })
    .await;
    let preflight = app
        .client
        .request(reqwest::Method::OPTIONS, app.url("/v1/conflicts"))
        .header("origin", origin)
        .header("access-control-request-method", "POST")
        .header("access-control-request-headers", "content-type")
        .send()
        .await
        .unwrap();
    assert!(preflight.status().is_success());
    assert_eq!(preflight.headers()["access-control-allow-origin"], origin);
    // Another origin is never echoed back (the browser then refuses the response).
    let other = app
        .client
        .get(app.url("/v1/examples"))
        .header("origin", "https://evil.example")
        .send()
        .await
        .unwrap();
    assert_ne!(
        other
            .headers()
            .get("access-control-allow-origin")
            .map(|v| v.to_str().unwrap()),
        Some("https://evil.example")
    );
}

/// `--metrics-listen` (issue 22): `/metrics` moves to its own listener, for a scraper on
/// another network than the API's clients; the API's listener no longer serves it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_can_move_to_their_own_listener() {
    use lumberjack::service::{Config, Server};
    let server = Server::bind(Config {
        listen: "127.0.0.1:0".parse().unwrap(),
        metrics_listen: Some("127.0.0.1:0".parse().unwrap()),
        ..test_config()
    })
    .await
    .expect("binds");
    let api = format!("http://{}", server.local_addr());
    let metrics = format!(
        "http://{}",
        server.metrics_addr().expect("a metrics address")
    );
    let shutdown = server.shutdown_handle();
    let run = tokio::spawn(server.run());
    let client = reqwest::Client::new();
    let there = client
        .get(format!("{metrics}/metrics"))
        .send()
        .await
        .unwrap();
    assert_eq!(there.status(), 200);
    assert!(there.text().await.unwrap().contains("lumberjack_"));
    let not_here = client.get(format!("{api}/metrics")).send().await.unwrap();
    assert_eq!(not_here.status(), 404, "not on the API's listener");
    let api_only = client
        .get(format!("{metrics}/v1/examples"))
        .send()
        .await
        .unwrap();
    assert_eq!(
        api_only.status(),
        404,
        "the metrics listener serves nothing else"
    );
    assert_eq!(
        client
            .get(format!("{api}/healthz"))
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
    shutdown.cut();
    let _ = tokio::time::timeout(std::time::Duration::from_secs(10), run).await;
}

/// Admission before the body (issue 22): with every slot taken, a POST announcing a large
/// body that it never sends is refused with 503 and `Retry-After` at once, without waiting
/// for (or reading) the body.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_service_refuses_before_reading_the_body() {
    use std::io::{Read, Write};
    let _solves = solves().await;
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        ..test_config()
    })
    .await;
    let busy = app.post(&example("roundabout", 5.0)).await;
    assert_eq!(busy.status(), 201);
    let addr = app.base.trim_start_matches("http://").to_string();
    let answer = tokio::task::spawn_blocking(move || {
        let mut s = std::net::TcpStream::connect(addr).expect("connects");
        s.set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .expect("timeout");
        let t0 = std::time::Instant::now();
        write!(
            s,
            "POST /v1/conflicts HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
             Content-Length: 500000\r\n\r\n{{\"aircraft\": ["
        )
        .expect("writes");
        let mut buf = [0u8; 4096];
        let n = s.read(&mut buf).expect("an answer before the body");
        (String::from_utf8_lossy(&buf[..n]).to_string(), t0.elapsed())
    })
    .await
    .expect("joins");
    let (text, took) = answer;
    assert!(text.starts_with("HTTP/1.1 503"), "{text}");
    assert!(text.to_ascii_lowercase().contains("retry-after"), "{text}");
    assert!(
        took < slack(),
        "answered in {took:?}, not after the body timeout"
    );
    let _ = app
        .client
        .delete(app.url(busy.headers()["location"].to_str().unwrap()))
        .send()
        .await;
}
