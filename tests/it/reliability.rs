//! Reliability and security (issue 7): hostile input, faults and slow clients against the
//! service, in process (`tower::ServiceExt::oneshot` on `service::app`, for the property
//! tests) and on a real server on 127.0.0.1 (port 0), including the release binary itself for
//! SIGTERM. `docs/reliability.md` lists every test with its command and figures.
//!
//! Already covered elsewhere and not repeated here: a client that disconnects mid-stream
//! (`tests/it/api.rs`, `a_client_that_goes_away_cancels_its_solve`), body limits
//! (`bad_input_gets_a_precise_problem`, `a_chunked_body_over_the_limit_is_413`), stalled
//! headers and bodies (`stalled_clients_are_cut_off`), CORS
//! (`cors_answers_the_configured_origin_only`), in-process shutdown
//! (`shutdown_drains_then_exits`, `a_second_signal_cuts_running_solves_short`).

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::common::*;
use crate::fuzz_check::{self, pointer_parent_exists, well_formed_pointer, Verdict};
use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use axum::Router;
use eventsource_stream::Eventsource;
use futures_util::StreamExt;
use lumberjack::service::job::{run_anytime, Runner, SolveInput};
use lumberjack::service::{app, AppState, Config};
use lumberjack_core::anytime::{AnytimeResult, DriverStop, Improvement, Progress, Sink};
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngAlgorithm, TestRng, TestRunner};
use serde_json::{json, Value};
use tower::ServiceExt;

// ------------------------------------------------------------------------------ the edge

/// An in-process service for the property tests: short deadlines so that the documents
/// that are valid cost little, two solves at a time.
struct Edge {
    state: AppState,
    router: Router,
}

impl Edge {
    fn new(config: Config) -> Self {
        let state = AppState::new(config);
        Self {
            router: app(state.clone()),
            state,
        }
    }

    async fn post(&self, body: Body) -> (StatusCode, axum::http::HeaderMap, Vec<u8>) {
        // A full service refuses before it reads a body (issue 22), so that a bad document
        // would get 503 rather than its 4xx: wait (bounded) for a slot, as the tests ask
        // what the body gets.
        wait_for(Duration::from_secs(2), || async {
            self.state.launcher.free_slots() > 0
        })
        .await;
        let req = Request::post("/v1/conflicts")
            .header(header::CONTENT_TYPE, "application/json")
            .body(body)
            .unwrap();
        let resp = self.router.clone().oneshot(req).await.expect("infallible");
        let status = resp.status();
        let headers = resp.headers().clone();
        let bytes = axum::body::to_bytes(resp.into_body(), 1 << 22)
            .await
            .expect("a body");
        (status, headers, bytes.to_vec())
    }

    /// Waits for every admitted solve to end, then checks that none panicked, none failed
    /// the re-check, and no request got a 500.
    async fn assert_clean(&self) {
        let settled = wait_for(Duration::from_secs(5), || async {
            self.state.registry.running().is_empty() && self.state.launcher.in_use() == 0
        })
        .await;
        assert!(settled.is_some(), "solves still running");
        let text = self.state.metrics.render().unwrap();
        assert_eq!(metric_value(&text, "lumberjack_solve_panics_total"), 0.0);
        assert_eq!(metric_value(&text, "lumberjack_verify_failures_total"), 0.0);
        assert!(
            !text.contains("status=\"500\""),
            "a request got a 500:\n{text}"
        );
    }
}

fn edge_config() -> Config {
    Config {
        workers: 1,
        max_concurrent_solves: 2,
        deadline_max_s: 0.15,
        ..Config::default()
    }
}

/// What the service answered to one body.
#[derive(Debug, Default, Clone, Copy)]
struct Tally {
    admitted: u32,
    saturated: u32,
    bad_request: u32,
    unprocessable: u32,
    too_large: u32,
}

impl Tally {
    fn total(&self) -> u32 {
        self.admitted + self.saturated + self.bad_request + self.unprocessable + self.too_large
    }
}

/// The properties of any answer to `body`: no 5xx but a 503 with `Retry-After`; a refusal is
/// a problem+json whose status matches; a 422 names a field whose parent is in the
/// document; 400 exactly when the body is not JSON (as the edge's own parser says).
fn check_answer(
    body: &[u8],
    status: StatusCode,
    headers: &axum::http::HeaderMap,
    answer: &[u8],
    tally: &mut Tally,
) {
    let text = String::from_utf8_lossy(answer);
    if status == StatusCode::CREATED {
        tally.admitted += 1;
        return;
    }
    assert_eq!(
        headers[header::CONTENT_TYPE],
        "application/problem+json",
        "{status}: {text}"
    );
    let problem: Value = serde_json::from_slice(answer).expect("problem JSON");
    assert_eq!(problem["status"], status.as_u16(), "{text}");
    for e in problem["errors"].as_array().expect("errors") {
        let p = e["pointer"].as_str().expect("pointer");
        assert!(well_formed_pointer(p), "{p:?} in {text}");
        assert!(!e["reason"].as_str().expect("reason").is_empty(), "{text}");
    }
    let verdict = fuzz_check::classify(body);
    match status {
        StatusCode::SERVICE_UNAVAILABLE => {
            assert!(headers.contains_key(header::RETRY_AFTER), "{text}");
            tally.saturated += 1;
        }
        StatusCode::BAD_REQUEST => {
            assert_eq!(verdict, Verdict::Syntax, "{text}");
            tally.bad_request += 1;
        }
        StatusCode::PAYLOAD_TOO_LARGE => tally.too_large += 1,
        StatusCode::UNPROCESSABLE_ENTITY => {
            assert_ne!(verdict, Verdict::Syntax, "{text}");
            assert!(fuzz_check::is_json(body), "422 for a body that is not JSON");
            let errors = problem["errors"].as_array().unwrap();
            assert!(!errors.is_empty(), "a 422 names its field: {text}");
            let p = errors[0]["pointer"].as_str().unwrap();
            // A number beyond f64 (`1e400`) is JSON that `Value` cannot hold.
            let doc: Option<Value> = serde_json::from_slice(body).ok();
            assert!(
                doc.is_none_or(|doc| pointer_parent_exists(&doc, p)),
                "{p:?} leads nowhere in {}",
                String::from_utf8_lossy(body)
            );
            tally.unprocessable += 1;
        }
        other => panic!("unexpected {other}: {text}"),
    }
}

/// The shipped examples as documents, with a deadline the edge admits.
fn base_docs() -> Vec<Value> {
    [
        "crossing",
        "crossing-geo",
        "head-on",
        "roundabout",
        "overtake",
    ]
    .iter()
    .map(|n| example(n, 0.1))
    .collect()
}

const FIELDS: &[&str] = &[
    "aircraft",
    "callsign",
    "type",
    "position",
    "exit",
    "x_nm",
    "y_nm",
    "lat_deg",
    "lon_deg",
    "altitude_ft",
    "speed_kt",
    "exit_speed_kt",
    "exit_by_s",
    "performance",
    "separation_nm",
    "vertical_separation_ft",
    "deadline_s",
    "forbidden_zones",
    "polygon",
    "name",
    "min_speed_kt",
    "max_speed_kt",
    "cruise_speed_kt",
    "accel_kt_per_s",
    "decel_kt_per_s",
    "cruise_fuel_kg_per_s",
];

/// Numbers no aircraft flies, JSON can barely hold, or that sit on a boundary.
const HOSTILE_NUMBERS: &[f64] = &[
    1e308,
    -1e308,
    f64::MAX,
    f64::MIN_POSITIVE,
    5e-324,
    1e-300,
    -0.0,
    0.0,
    -1.0,
    0.5,
    1.0,
    20.0,
    20.000001,
    85.0,
    85.000001,
    180.0,
    1000.0,
    1000.0001,
    1200.0,
    14400.0,
    60000.0,
    4294967296.0,
    9007199254740993.0,
];

fn key() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(FIELDS).prop_map(str::to_string),
        1 => "[a-z_~/]{0,8}",
    ]
}

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        // NaN and infinities become null: JSON has no way to say them.
        any::<f64>().prop_map(Value::from),
        prop::sample::select(HOSTILE_NUMBERS).prop_map(Value::from),
        "\\PC{0,16}".prop_map(Value::from),
        prop::sample::select(vec![
            "NaN",
            "nan",
            "Infinity",
            "-Infinity",
            "inf",
            "1e400",
            "450",
            "A320",
            "ZZZZ",
            "",
        ])
        .prop_map(Value::from),
    ]
}

/// Arbitrary JSON documents, biased towards the field names of a conflict.
fn json_value() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(6, 96, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec((key(), inner), 0..8)
                .prop_map(|kv| Value::Object(kv.into_iter().collect())),
        ]
    })
}

/// Every JSON pointer into `doc`, the root included.
fn pointers(doc: &Value) -> Vec<String> {
    fn walk(v: &Value, at: &str, out: &mut Vec<String>) {
        out.push(at.to_string());
        match v {
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    walk(x, &format!("{at}/{i}"), out);
                }
            }
            Value::Object(m) => {
                for (k, x) in m {
                    let k = k.replace('~', "~0").replace('/', "~1");
                    walk(x, &format!("{at}/{k}"), out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(doc, "", &mut out);
    out
}

fn nested(depth: usize) -> Value {
    let mut v = json!(1);
    for _ in 0..depth {
        v = Value::Array(vec![v]);
    }
    v
}

/// A value to put into a document: anything, or something known to be nasty.
fn hostile_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => leaf(),
        2 => json_value(),
        1 => (1usize..120).prop_map(nested),
        1 => Just(json!([{"x_nm": 0, "y_nm": 5}, {"x_nm": 5, "y_nm": 10},
                         {"x_nm": 5, "y_nm": 5}, {"x_nm": 0, "y_nm": 10}])),
        1 => Just(json!({"lat_deg": 48.0, "lon_deg": 2.0})),
        1 => Just(json!({"x_nm": 0.0, "y_nm": 0.0, "lat_deg": 1.0})),
        1 => Just(json!({"min_speed_kt": 1e-300, "max_speed_kt": 1e-299, "cruise_speed_kt": 1e-300,
                         "accel_kt_per_s": 1e-300, "decel_kt_per_s": 1e-300,
                         "cruise_fuel_kg_per_s": 1e-300})),
    ]
}

/// Applies one edit to `doc` at `at`: 0-1 replace the value, 2 remove it, 3 add a field,
/// 4 repeat an array element (duplicate callsigns, too many aircraft).
fn edit(doc: &mut Value, at: &str, op: u8, v: Value, k: String) {
    let (parent, last) = match at.rfind('/') {
        Some(i) => (&at[..i], at[i + 1..].replace("~1", "/").replace("~0", "~")),
        None => ("", String::new()),
    };
    match op {
        0 | 1 => {
            if let Some(slot) = doc.pointer_mut(at) {
                *slot = v;
            }
        }
        2 => match doc.pointer_mut(parent) {
            Some(Value::Object(m)) => {
                m.remove(&last);
            }
            Some(Value::Array(a)) => {
                if let Ok(i) = last.parse::<usize>() {
                    if i < a.len() {
                        a.remove(i);
                    }
                }
            }
            _ => {}
        },
        3 => {
            if let Some(Value::Object(m)) = doc.pointer_mut(at) {
                m.insert(k, v);
            }
        }
        _ => {
            if let Some(Value::Array(a)) = doc.pointer_mut(parent) {
                if let Ok(i) = last.parse::<usize>() {
                    if let Some(x) = a.get(i).cloned() {
                        let times = 1 + (k.len() * 7) % 40;
                        a.extend(std::iter::repeat_n(x, times));
                    }
                }
            }
        }
    }
}

/// A valid conflict with a few hostile edits.
fn mutated_doc() -> impl Strategy<Value = Value> {
    let edits = prop::collection::vec(
        (any::<prop::sample::Index>(), 0u8..5, hostile_value(), key()),
        1..4,
    );
    (prop::sample::select(base_docs()), edits).prop_map(|(mut doc, edits)| {
        for (ix, op, v, k) in edits {
            let all = pointers(&doc);
            let at = ix.get(&all).clone();
            edit(&mut doc, &at, op, v, k);
        }
        doc
    })
}

/// Bytes of a valid conflict after the fuzz target's byte-level mutations: invalid UTF-8,
/// duplicate keys, numbers out of range, truncation, deep nesting.
fn mutated_bytes() -> impl Strategy<Value = Vec<u8>> {
    let bases: Vec<Vec<u8>> = base_docs()
        .iter()
        .map(|d| serde_json::to_vec_pretty(d).unwrap())
        .collect();
    (prop::sample::select(bases), any::<u64>())
        .prop_map(|(b, seed)| fuzz_check::mutate(&b, &mut fuzz_check::Rng::new(seed)))
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        ProptestConfig {
            cases,
            failure_persistence: None,
            ..ProptestConfig::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    )
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

/// Any JSON document, a mutated valid conflict (as a document and as bytes): never a panic,
/// never a 5xx but 503 when the two solve slots are taken, every refusal a 4xx problem whose
/// pointer names a field of the document.
#[test]
fn arbitrary_documents_get_4xx_problems_never_5xx() {
    let rt = runtime();
    let _solves = rt.block_on(solves());
    let edge = rt.block_on(async { Edge::new(edge_config()) });
    let t0 = Instant::now();
    let tally = std::cell::Cell::new(Tally::default());
    let send = |body: Vec<u8>| {
        let (mut status, mut headers, mut answer) =
            rt.block_on(edge.post(Body::from(body.clone())));
        if status == StatusCode::SERVICE_UNAVAILABLE {
            // Both slots taken: wait for one and try again, so that valid documents are
            // solved too, not only refused.
            rt.block_on(async {
                wait_for(Duration::from_secs(2), || async {
                    edge.state.launcher.in_use() < edge.state.config.max_concurrent_solves
                })
                .await;
                (status, headers, answer) = edge.post(Body::from(body.clone())).await;
            });
        }
        let mut t = tally.get();
        check_answer(&body, status, &headers, &answer, &mut t);
        tally.set(t);
    };
    let strategies: [(&str, u32, BoxedStrategy<Vec<u8>>); 3] = [
        (
            "arbitrary JSON",
            400,
            json_value()
                .prop_map(|v| serde_json::to_vec(&v).unwrap())
                .boxed(),
        ),
        (
            "edited conflicts",
            600,
            mutated_doc()
                .prop_map(|v| serde_json::to_vec(&v).unwrap())
                .boxed(),
        ),
        ("mutated bytes", 600, mutated_bytes().boxed()),
    ];
    for (name, cases, strategy) in strategies {
        let before = tally.get();
        runner(cases)
            .run(&strategy, |body| {
                send(body);
                Ok(())
            })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let after = tally.get();
        eprintln!(
            "{name}: {} documents: {} admitted, {} saturated (503), {} 400, {} 422, {} 413",
            after.total() - before.total(),
            after.admitted - before.admitted,
            after.saturated - before.saturated,
            after.bad_request - before.bad_request,
            after.unprocessable - before.unprocessable,
            after.too_large - before.too_large,
        );
    }
    rt.block_on(edge.assert_clean());
    let t = tally.get();
    assert!(t.admitted > 0, "some edits leave a valid conflict: {t:?}");
    assert!(t.bad_request > 0 && t.unprocessable > 0, "{t:?}");
    eprintln!("{} documents in {:?}", t.total(), t0.elapsed());
}

/// Whether two edges cross at a point inside both (clearly, not by rounding).
fn edges_cross(a0: (f64, f64), a1: (f64, f64), b0: (f64, f64), b1: (f64, f64)) -> bool {
    let cross = |o: (f64, f64), p: (f64, f64), q: (f64, f64)| {
        (p.0 - o.0) * (q.1 - o.1) - (p.1 - o.1) * (q.0 - o.0)
    };
    let (d1, d2) = (cross(a0, a1, b0), cross(a0, a1, b1));
    let (d3, d4) = (cross(b0, b1, a0), cross(b0, b1, a1));
    let eps = 1e-6;
    ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
}

fn crosses_itself(pts: &[(f64, f64)]) -> bool {
    let n = pts.len();
    (0..n).any(|i| {
        ((i + 2)..n).any(|j| {
            !(i == 0 && j == n - 1)
                && edges_cross(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])
        })
    })
}

/// Random forbidden zones: one that crosses itself is always refused, naming its polygon.
#[test]
fn self_intersecting_zones_are_always_refused() {
    let rt = runtime();
    let _solves = rt.block_on(solves());
    let edge = rt.block_on(async { Edge::new(edge_config()) });
    let crossing_seen = std::cell::Cell::new(0u32);
    let strategy = prop::collection::vec((-60.0..60.0f64, -60.0..60.0f64), 4..9);
    runner(300)
        .run(&strategy, |pts| {
            let mut doc = example("crossing", 0.1);
            doc["forbidden_zones"] = json!([{
                "name": "Z",
                "polygon": pts.iter().map(|&(x, y)| json!({"x_nm": x, "y_nm": y})).collect::<Vec<_>>()
            }]);
            let body = serde_json::to_vec(&doc).unwrap();
            let (status, headers, answer) = rt.block_on(edge.post(Body::from(body.clone())));
            check_answer(&body, status, &headers, &answer, &mut Tally::default());
            if crosses_itself(&pts) {
                crossing_seen.set(crossing_seen.get() + 1);
                prop_assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
                let v: Value = serde_json::from_slice(&answer).unwrap();
                prop_assert_eq!(&v["errors"][0]["pointer"], "/forbidden_zones/0/polygon");
            }
            Ok(())
        })
        .unwrap();
    assert!(crossing_seen.get() > 50, "{}", crossing_seen.get());
    rt.block_on(edge.assert_clean());
}

/// The fuzz corpus (fuzz/corpus/parse_conflict) through the fuzz target's check, then through
/// the service: the same properties as `cargo fuzz run`, on every run of the fast tier.
#[test]
fn the_fuzz_corpus_keeps_its_properties() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/parse_conflict");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 5, "{files:?}");
    let rt = runtime();
    let _solves = rt.block_on(solves());
    let edge = rt.block_on(async { Edge::new(edge_config()) });
    let mut rng = fuzz_check::Rng::new(7);
    for f in &files {
        let data = std::fs::read(f).unwrap();
        fuzz_check::check(&data);
        for _ in 0..200 {
            fuzz_check::check(&fuzz_check::mutate(&data, &mut rng));
        }
        let (status, headers, answer) = rt.block_on(edge.post(Body::from(data.clone())));
        check_answer(&data, status, &headers, &answer, &mut Tally::default());
    }
    rt.block_on(edge.assert_clean());
}

// ------------------------------------------------------------------- hostile, one by one

/// Named hostile documents against the real server: each refused with the status and the
/// field expected (or, for the few a controller could mean, accepted).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_documents_are_refused_naming_the_field() {
    let app = spawn_app(Config {
        deadline_max_s: 20.0,
        ..test_config()
    })
    .await;
    let base = example("crossing", 2.0);
    let text = serde_json::to_string(&base).unwrap();
    let with = |f: &dyn Fn(&mut Value)| {
        let mut d = base.clone();
        f(&mut d);
        serde_json::to_vec(&d).unwrap()
    };
    let raw = |s: String| s.into_bytes();
    let deep = |n: usize| format!("{}{}", "[".repeat(n), "]".repeat(n));
    let speed = "\"speed_kt\":450";
    assert!(text.contains(speed), "{text}");
    let mut non_utf8 = text.clone().into_bytes();
    non_utf8[text.find("AFR").unwrap()] = 0xFF;
    let cases: Vec<(&str, Vec<u8>, u16, &str)> = vec![
        (
            "NaN as a string",
            with(&|d| d["aircraft"][0]["speed_kt"] = json!("NaN")),
            422,
            "/aircraft/0/speed_kt",
        ),
        (
            "Infinity as a string",
            with(&|d| d["separation_nm"] = json!("Infinity")),
            422,
            "/separation_nm",
        ),
        (
            "bare NaN",
            raw(text.replacen(speed, "\"speed_kt\":NaN", 1)),
            400,
            "",
        ),
        (
            "1e400",
            raw(text.replacen(speed, "\"speed_kt\":1e400", 1)),
            400,
            "",
        ),
        (
            "1e308 kt",
            with(&|d| d["aircraft"][0]["speed_kt"] = json!(1e308)),
            422,
            "/aircraft/0/speed_kt",
        ),
        (
            "negative speed",
            with(&|d| d["aircraft"][0]["speed_kt"] = json!(-450)),
            422,
            "/aircraft/0/speed_kt",
        ),
        (
            "huge integer",
            raw(text.replacen(speed, "\"speed_kt\":123456789012345678901234567890", 1)),
            422,
            "/aircraft/0/speed_kt",
        ),
        (
            "altitude -1e308",
            with(&|d| d["aircraft"][1]["altitude_ft"] = json!(-1e308)),
            422,
            "/aircraft/1/altitude_ft",
        ),
        (
            "x 1e300 NM",
            with(&|d| d["aircraft"][0]["position"]["x_nm"] = json!(1e300)),
            422,
            "/aircraft/0/position/x_nm",
        ),
        (
            "exit by 1e308 s",
            with(&|d| d["aircraft"][0]["exit_by_s"] = json!(1e308)),
            422,
            "/aircraft/0/exit_by_s",
        ),
        (
            "deadline 0",
            with(&|d| d["deadline_s"] = json!(0)),
            422,
            "/deadline_s",
        ),
        (
            "deadline -1",
            with(&|d| d["deadline_s"] = json!(-1)),
            422,
            "/deadline_s",
        ),
        (
            "deadline 1e308",
            with(&|d| d["deadline_s"] = json!(1e308)),
            422,
            "/deadline_s",
        ),
        (
            "separation 0",
            with(&|d| d["separation_nm"] = json!(0)),
            422,
            "/separation_nm",
        ),
        (
            "tiny performance",
            with(&|d| {
                d["aircraft"][0]["performance"] = json!({
            "min_speed_kt": 1e-300, "max_speed_kt": 1e-299, "cruise_speed_kt": 1e-300,
            "accel_kt_per_s": 1e-300, "decel_kt_per_s": 1e-300, "cruise_fuel_kg_per_s": 1e-300})
            }),
            422,
            "/aircraft/0/performance/min_speed_kt",
        ),
        (
            "duplicate top-level key",
            raw(text.replacen("{", "{\"aircraft\":[],", 1)),
            422,
            "",
        ),
        (
            "duplicate aircraft key",
            raw(text.replacen(speed, "\"speed_kt\":450,\"speed_kt\":440", 1)),
            422,
            "/aircraft/0",
        ),
        (
            "duplicate callsign",
            with(&|d| d["aircraft"][1]["callsign"] = d["aircraft"][0]["callsign"].clone()),
            422,
            "/aircraft/1/callsign",
        ),
        ("non-UTF-8 byte", non_utf8, 400, ""),
        (
            "UTF-8 byte-order mark",
            [&[0xEF, 0xBB, 0xBF][..], text.as_bytes()].concat(),
            400,
            "",
        ),
        (
            "lone surrogate",
            raw(text.replacen("AFR", "\\ud800", 1)),
            400,
            "",
        ),
        (
            "NUL in a string",
            raw(text.replacen("AFR", "A\u{0}", 1)),
            400,
            "",
        ),
        ("10^5 nested arrays", raw(deep(100_000)), 422, ""),
        (
            "nested arrays as aircraft",
            raw(format!("{{\"aircraft\":{}}}", deep(100_000))),
            422,
            "/aircraft/0",
        ),
        (
            "nested objects in a field",
            raw(format!(
                "{{\"aircraft\":[], \"separation_nm\":{}1{}}}",
                "{\"a\":".repeat(50_000),
                "}".repeat(50_000)
            )),
            422,
            "/separation_nm",
        ),
        ("null document", raw("null".into()), 422, ""),
        ("empty body", Vec::new(), 400, ""),
        (
            "no aircraft",
            raw("{\"aircraft\":[]}".into()),
            422,
            "/aircraft",
        ),
        (
            "201 aircraft",
            with(&|d| {
                let one = d["aircraft"][0].clone();
                d["aircraft"] = (0..201)
                    .map(|k| {
                        let mut a = one.clone();
                        a["callsign"] = json!(format!("A{k}"));
                        a
                    })
                    .collect();
            }),
            422,
            "/aircraft",
        ),
        (
            "self-intersecting zone",
            with(&|d| {
                d["forbidden_zones"] = json!([{"name": "BOWTIE", "polygon": [
            {"x_nm": 0, "y_nm": 5}, {"x_nm": 5, "y_nm": 10}, {"x_nm": 5, "y_nm": 5}, {"x_nm": 0, "y_nm": 10}]}])
            }),
            422,
            "/forbidden_zones/0/polygon",
        ),
        (
            "zone of 300 vertices",
            with(&|d| {
                d["forbidden_zones"] = json!([{"polygon":
            (0..300).map(|k| { let a = f64::from(k) / 300.0 * std::f64::consts::TAU; json!({"x_nm": 100.0 + a.cos(), "y_nm": a.sin()}) }).collect::<Vec<_>>()}])
            }),
            422,
            "/forbidden_zones/0/polygon",
        ),
        (
            "zone without area",
            with(&|d| {
                d["forbidden_zones"] = json!([{"polygon": [
            {"x_nm": 0, "y_nm": 5}, {"x_nm": 1, "y_nm": 5}, {"x_nm": 2, "y_nm": 5}]}])
            }),
            422,
            "/forbidden_zones/0/polygon",
        ),
        (
            "zone over a start",
            with(&|d| {
                d["forbidden_zones"] = json!([{"polygon": [
            {"x_nm": -45, "y_nm": -5}, {"x_nm": -35, "y_nm": -5}, {"x_nm": -35, "y_nm": 5}, {"x_nm": -45, "y_nm": 5}]}])
            }),
            422,
            "/forbidden_zones/0/polygon",
        ),
        (
            "plane and WGS84 mixed",
            with(&|d| d["aircraft"][1]["position"] = json!({"lat_deg": 48.0, "lon_deg": 2.0})),
            422,
            "/aircraft/1/position",
        ),
        (
            "both kinds in one position",
            with(&|d| d["aircraft"][0]["exit"]["lat_deg"] = json!(1.0)),
            422,
            "/aircraft/0/exit",
        ),
        (
            "exit on the start",
            with(&|d| d["aircraft"][0]["exit"] = d["aircraft"][0]["position"].clone()),
            422,
            "/aircraft/0/exit",
        ),
        (
            "unknown field",
            with(&|d| d["aircraft"][0]["wingspan_m"] = json!(35)),
            422,
            "/aircraft/0/wingspan_m",
        ),
        (
            "10 kB callsign",
            with(&|d| d["aircraft"][0]["callsign"] = json!("A".repeat(10_000))),
            422,
            "/aircraft/0/callsign",
        ),
    ];
    let antipodes = json!({"aircraft": [
        {"callsign": "A1", "type": "A320", "position": {"lat_deg": 0.0, "lon_deg": 0.0},
         "altitude_ft": 35000, "speed_kt": 450, "exit": {"lat_deg": 0.0, "lon_deg": 179.9}}]});
    let mut all = cases;
    all.push((
        "antipodes",
        serde_json::to_vec(&antipodes).unwrap(),
        422,
        "/aircraft/0/",
    ));
    for (name, body, status, pointer) in all {
        let t0 = Instant::now();
        let resp = app
            .client
            .post(app.url("/v1/conflicts"))
            .header("content-type", "application/json")
            .body(body.clone())
            .send()
            .await
            .unwrap();
        let took = t0.elapsed();
        let got = resp.status().as_u16();
        assert_eq!(
            resp.headers()["content-type"],
            "application/problem+json",
            "{name}"
        );
        let v: Value = resp.json().await.unwrap();
        assert_eq!(got, status, "{name}: {v}");
        let p = v["errors"][0]["pointer"].as_str().unwrap_or("");
        assert!(
            p.starts_with(pointer),
            "{name}: pointer {p:?}, wanted {pointer:?}: {v}"
        );
        assert!(well_formed_pointer(p), "{name}: {p:?}");
        if let Ok(doc) = serde_json::from_slice::<Value>(&body) {
            assert!(pointer_parent_exists(&doc, p), "{name}: {p:?}");
        }
        assert!(took < slack(), "{name}: answered in {took:?}");
    }
    assert_eq!(app.state.registry.len(), 0, "nothing was admitted");
    assert_eq!(app.metric("lumberjack_solve_panics_total").await, 0.0);
}

/// Documents at the edges of what is valid are solved like any other: each stream ends with
/// `done` by its deadline, no `error` event, every advisory separated.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn extreme_but_valid_documents_are_solved_in_time() {
    let _solves = solves().await;
    let app = spawn_app(test_config()).await;
    let deadline_s = 1.0;
    let base = example("crossing", deadline_s);
    let with = |f: &dyn Fn(&mut Value)| {
        let mut d = base.clone();
        f(&mut d);
        d
    };
    let converging = {
        let mut d = base.clone();
        let one = d["aircraft"][0].clone();
        d["aircraft"] = (0..24)
            .map(|k| {
                let a = f64::from(k) / 24.0 * std::f64::consts::TAU;
                let mut ac = one.clone();
                ac["callsign"] = json!(format!("C{k}"));
                ac["position"] = json!({"x_nm": -60.0 * a.cos(), "y_nm": -60.0 * a.sin()});
                ac["exit"] = json!({"x_nm": 60.0 * a.cos(), "y_nm": 60.0 * a.sin()});
                ac.as_object_mut().unwrap().remove("exit_by_s");
                ac
            })
            .collect();
        d
    };
    let cases: Vec<(&str, Value)> = vec![
        (
            "a tiny acceleration",
            with(&|d| {
                d["aircraft"][0]["performance"] = json!({
                "min_speed_kt": 300, "max_speed_kt": 500, "cruise_speed_kt": 450,
                "accel_kt_per_s": 1e-300, "decel_kt_per_s": 1e-300, "cruise_fuel_kg_per_s": 1e-300});
                d["aircraft"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("exit_by_s");
            }),
        ),
        (
            "the largest acceleration",
            with(&|d| {
                d["aircraft"][1]["performance"] = json!({
                "min_speed_kt": 100, "max_speed_kt": 700, "cruise_speed_kt": 700,
                "accel_kt_per_s": 20, "decel_kt_per_s": 20, "cruise_fuel_kg_per_s": 1000});
                d["aircraft"][1]["speed_kt"] = json!(700);
            }),
        ),
        (
            "the widest separation",
            with(&|d| d["separation_nm"] = json!(50)),
        ),
        (
            "no vertical separation",
            with(&|d| d["vertical_separation_ft"] = json!(0)),
        ),
        (
            "1000 NM out",
            with(&|d| {
                d["aircraft"][0]["position"] = json!({"x_nm": -1000, "y_nm": 0});
                d["aircraft"][0]["exit"] = json!({"x_nm": 500, "y_nm": 0});
                d["aircraft"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("exit_by_s");
            }),
        ),
        ("24 aircraft converging", converging),
    ];
    for (name, request) in cases {
        let sent = Instant::now();
        let resp = app.post_stream(&request).await;
        assert_eq!(resp.status(), 200, "{name}: {:?}", resp.text().await);
        let events = read_events(resp, Duration::from_secs(3)).await;
        assert!(
            !events.iter().any(|e| e.event == "error"),
            "{name}: {events:?}"
        );
        let done = events.last().unwrap();
        assert_eq!(done.event, "done", "{name}");
        let late = done
            .at
            .saturating_duration_since(sent + Duration::from_secs_f64(deadline_s));
        assert!(late <= slack(), "{name}: done {late:?} late");
        for adv in advisories(&events) {
            assert_separated(&request, adv);
        }
        eprintln!(
            "{name}: {} advisories, done {}",
            advisories(&events).len(),
            done.data["reason"]
        );
    }
    assert_eq!(app.metric("lumberjack_solve_panics_total").await, 0.0);
    assert_eq!(app.metric("lumberjack_verify_failures_total").await, 0.0);
}

/// A body of 10^6 aircraft (about 100 MB, streamed without a length) is refused with 413
/// after reading no more than the limit; declared with its length, before reading any.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_million_aircraft_are_refused_after_at_most_the_limit() {
    // CPU-heavy parsing: not while another test times a deadline.
    let _solves = solves().await;
    let edge = Edge::new(edge_config());
    let limit = edge.state.config.body_limit_bytes;
    let aircraft = br#"{"callsign":"A1","type":"A320","position":{"x_nm":-40,"y_nm":0},"altitude_ft":35000,"speed_kt":450,"exit":{"x_nm":40,"y_nm":0}},"#;
    let produced = Arc::new(AtomicUsize::new(0));
    let chunk: Vec<u8> = aircraft.repeat(500);
    let chunk_len = chunk.len();
    let chunks = 1_000_000 / 500;
    let counter = Arc::clone(&produced);
    let stream = futures_util::stream::iter(0..=chunks + 1).map(move |k| {
        let bytes = if k == 0 {
            b"{\"aircraft\":[".to_vec()
        } else if k == chunks + 1 {
            br#"{"callsign":"Z","type":"A320","position":{"x_nm":0,"y_nm":0},"altitude_ft":0,"speed_kt":450,"exit":{"x_nm":9,"y_nm":0}}]}"#.to_vec()
        } else {
            chunk.clone()
        };
        counter.fetch_add(bytes.len(), Ordering::Relaxed);
        Ok::<_, std::io::Error>(bytes)
    });
    let t0 = Instant::now();
    let (status, headers, _) = edge.post(Body::from_stream(stream)).await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
    assert_eq!(headers[header::CONTENT_TYPE], "application/problem+json");
    let read = produced.load(Ordering::Relaxed);
    assert!(
        read <= limit + chunk_len,
        "read {read} bytes for a limit of {limit}"
    );
    eprintln!(
        "10^6 aircraft: 413 after {read} of {} bytes, in {:?}",
        aircraft.len() * 1_000_000,
        t0.elapsed()
    );

    // Over the wire, with Content-Length: refused before the body is read.
    let app = spawn_app(test_config()).await;
    let addr = app.base.trim_start_matches("http://").to_string();
    let head = format!(
        "POST /v1/conflicts HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\n\r\n{{\"aircraft\":[",
        aircraft.len() * 1_000_000
    );
    let answer = tokio::task::spawn_blocking(move || raw_exchange(&addr, head.as_bytes()))
        .await
        .unwrap();
    assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
}

/// With the largest body the operator allows, 200 000 well-formed aircraft parse and are
/// refused for their number, naming `/aircraft`, in bounded time.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_biggest_allowed_body_is_refused_in_bounded_time() {
    // CPU-heavy parsing: not while another test times a deadline.
    let _solves = solves().await;
    let edge = Edge::new(Config {
        body_limit_bytes: 32 << 20,
        ..edge_config()
    });
    let n = 200_000;
    let mut body = b"{\"aircraft\":[".to_vec();
    for k in 0..n {
        if k > 0 {
            body.push(b',');
        }
        body.extend_from_slice(
            format!(
                r#"{{"callsign":"A{k}","type":"A320","position":{{"x_nm":-40,"y_nm":{}}},"altitude_ft":35000,"speed_kt":450,"exit":{{"x_nm":40,"y_nm":0}}}}"#,
                k % 100
            )
            .as_bytes(),
        );
    }
    body.extend_from_slice(b"]}");
    let size = body.len();
    let t0 = Instant::now();
    let (status, _, answer) = edge.post(Body::from(body)).await;
    let took = t0.elapsed();
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    let v: Value = serde_json::from_slice(&answer).unwrap();
    assert_eq!(v["errors"][0]["pointer"], "/aircraft", "{v}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    eprintln!("{n} aircraft ({size} bytes): 422 in {took:?}");
}

// ------------------------------------------------------------------------------ faults

/// A workstation POSTs its next conflict the moment it reads `done`: its own finished solve
/// must never make the service refuse it, with one slot, however busy the cores are. (The
/// slot used to be freed only when the solve thread returned, a few ms after a `done` sent
/// at the deadline; on a loaded machine the next POST then got 503.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_next_post_right_after_done_is_never_refused() {
    let _solves = solves().await;
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        ..test_config()
    })
    .await;
    // The roundabout does not finish its ladder in 0.2 s: every solve ends at the deadline,
    // where the supervisor's `done` races the solve thread's return.
    let request = example("roundabout", 0.2);
    for round in 0..20 {
        let resp = app.post_stream(&request).await;
        assert_eq!(
            resp.status(),
            200,
            "round {round}: refused after the previous done"
        );
        let events = read_events(resp, Duration::from_secs(5)).await;
        assert_eq!(
            events.last().map(|e| e.event.as_str()),
            Some("done"),
            "round {round}"
        );
    }
}

/// The same through the real server, deterministically: a solve thread that only stops
/// when told to and then takes 300 ms to return (far longer than any scheduling delay), so
/// every `done` is sent while the thread still runs. With one slot, the next POST is still
/// admitted each time.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_thread_slow_to_return_does_not_hold_the_slot_past_done() {
    let _solves = solves().await;
    let lingering: Runner = Arc::new(|input: &SolveInput, _sink: &dyn Sink| {
        let flag = input.budget.cancel_flag();
        while !flag.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(1));
        }
        std::thread::sleep(Duration::from_millis(300));
        AnytimeResult {
            stop: DriverStop::Cancelled,
            best: None,
            improvements: 0,
        }
    });
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        runner: lingering,
        ..test_config()
    })
    .await;
    let request = example("crossing", 0.1);
    for round in 0..5 {
        let resp = app.post_stream(&request).await;
        assert_eq!(
            resp.status(),
            200,
            "round {round}: refused after the previous done"
        );
        let events = read_events(resp, Duration::from_secs(3)).await;
        let done = events.last().unwrap();
        assert_eq!(done.event, "done", "round {round}");
        assert_eq!(done.data["reason"], "deadline", "round {round}");
    }
}

/// The fault injected through the runner seam of [`Config`]: passes the first advisory on,
/// then panics on the solve thread.
struct PanicAfterFirst<'a>(&'a dyn Sink);

impl Sink for PanicAfterFirst<'_> {
    fn improvement(&self, improvement: &Improvement) {
        self.0.improvement(improvement);
        panic!("fault injection: a solve panics after its first advisory");
    }

    fn progress(&self, progress: &Progress) {
        self.0.progress(progress);
    }
}

/// The production runner, except that a conflict with an aircraft called `callsign` panics
/// after its first advisory.
fn panics_for(callsign: &'static str) -> Runner {
    Arc::new(move |input: &SolveInput, sink: &dyn Sink| {
        if input
            .request
            .aircraft
            .iter()
            .any(|a| a.callsign == callsign)
        {
            run_anytime(input, &PanicAfterFirst(sink))
        } else {
            run_anytime(input, sink)
        }
    })
}

/// A solve that panics (through the runner seam) sends an `error` event and a `done` with
/// reason `error`; the best advisory so far stands, the slot is back, the panic is counted,
/// and the next solve is served normally.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_solve_that_panics_ends_with_an_error_event_and_the_server_keeps_serving() {
    let _solves = solves().await;
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        runner: panics_for("FAULT1"),
        ..test_config()
    })
    .await;
    let mut request = example("crossing", 3.0);
    request["aircraft"][0]["callsign"] = json!("FAULT1");
    let resp = app.post_stream(&request).await;
    assert_eq!(resp.status(), 200);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let events = read_events(resp, Duration::from_secs(4)).await;
    let names: Vec<&str> = events.iter().map(|e| e.event.as_str()).collect();
    let error = names
        .iter()
        .position(|&n| n == "error")
        .expect("an error event");
    assert!(names[..error].contains(&"advisory"), "{names:?}");
    assert_eq!(names.last(), Some(&"done"), "{names:?}");
    let done = &events.last().unwrap().data;
    assert_eq!(done["reason"], "error", "{done}");
    assert!(events[error].data["message"].as_str().unwrap().len() > 5);
    // Internals stay inside: the event says what happened, not where.
    assert!(!events[error].data.to_string().contains("fault injection"));
    let (_, state) = app.get_json(&location).await;
    assert_eq!(state["done"]["reason"], "error");
    assert!(
        state["best"]["seq"].as_u64().is_some(),
        "the best so far stands: {state}"
    );
    assert_separated(&request, &state["best"]);
    assert_eq!(app.metric("lumberjack_solve_panics_total").await, 1.0);
    assert_eq!(
        app.metric(r#"lumberjack_solves_total{reason="error"}"#)
            .await,
        1.0
    );

    // The slot is free and the next solve is normal.
    assert!(
        wait_for(slack(), || async { app.state.launcher.in_use() == 0 })
            .await
            .is_some()
    );
    let next = app.post_stream(&example("crossing", 1.0)).await;
    assert_eq!(next.status(), 200);
    let events = read_events(next, Duration::from_secs(3)).await;
    assert!(!events.iter().any(|e| e.event == "error"));
    assert_ne!(events.last().unwrap().data["reason"], "error");
    assert_eq!(app.metric("lumberjack_solve_panics_total").await, 1.0);
}

/// SIGTERM to the release binary with two streams running: readiness 503 at once, a new
/// POST 503 with `Retry-After`, both streams end with their own `done` by their deadline, and
/// the process exits 0.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_drains_the_real_process() {
    let _solves = solves().await;
    let mut served = serve(
        std::process::Command::new(bin())
            .args(["serve", "--listen", "127.0.0.1:0", "--workers", "1"])
            .env("RUST_LOG", "warn")
            .stderr(std::process::Stdio::inherit()),
    );
    let base = served.base.clone();
    let client = reqwest::Client::new();
    let post = |deadline_s: f64, name: &str| {
        client
            .post(format!("{base}/v1/conflicts"))
            .header("accept", "text/event-stream")
            .json(&example(name, deadline_s))
            .send()
    };
    let sent = Instant::now();
    let deadline = Duration::from_secs(3);
    let a = post(3.0, "roundabout").await.unwrap();
    let b = post(3.0, "overtake").await.unwrap();
    assert_eq!((a.status().as_u16(), b.status().as_u16()), (200, 200));
    let mut a = a.bytes_stream().eventsource();
    let mut b = b.bytes_stream().eventsource();
    let mut a_events = read_until(&mut a, "advisory", Duration::from_secs(2)).await;
    let mut b_events = read_until(&mut b, "advisory", Duration::from_secs(2)).await;

    let killed = Instant::now();
    send_signal(served.pid(), "-TERM");
    let not_ready = wait_for(Duration::from_secs(1), || async {
        client
            .get(format!("{base}/readyz"))
            .send()
            .await
            .is_ok_and(|r| r.status() == 503)
    })
    .await
    .expect("readiness turns false");
    let refused = post(1.0, "crossing").await.unwrap();
    assert_eq!(refused.status(), 503);
    assert!(refused.headers().contains_key("retry-after"));
    assert_eq!(
        refused.headers()["content-type"],
        "application/problem+json"
    );

    a_events.extend(read_until(&mut a, "done", Duration::from_secs(4)).await);
    b_events.extend(read_until(&mut b, "done", Duration::from_secs(4)).await);
    for events in [&a_events, &b_events] {
        let done = events.last().unwrap();
        let reason = done.data["reason"].as_str().unwrap();
        assert!(["deadline", "exhausted"].contains(&reason), "{reason}");
        let late = done.at.saturating_duration_since(sent + deadline);
        assert!(late <= slack(), "done {late:?} after the deadline");
    }
    drop((a, b));
    let exited = loop {
        if let Some(status) = served.child.try_wait().unwrap() {
            break Some(status);
        }
        if killed.elapsed() > Duration::from_secs(10) {
            break None;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let status = exited.expect("the process exits by itself");
    assert!(status.success(), "{status}");
    eprintln!(
        "SIGTERM: not ready after {not_ready:?}, exited {:?} after the signal",
        killed.elapsed()
    );
}

/// Writes `request` on a fresh connection and reads the answer until the server closes it
/// (or 3 s pass).
fn raw_exchange(addr: &str, request: &[u8]) -> String {
    let mut conn = TcpStream::connect(addr).unwrap();
    conn.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
    conn.write_all(request).unwrap();
    let mut buf = Vec::new();
    let _ = conn.read_to_end(&mut buf);
    String::from_utf8_lossy(&buf).to_string()
}

/// A client that POSTs a stream and never reads a byte of it: its solve still ends at its
/// deadline and frees its slot (the solve thread never touches the socket: it writes to the
/// solve's log, and the stream reads from there), other clients are served meanwhile, and
/// once the response is written the connection is closed after the idle timeout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reader_that_never_reads_holds_no_worker_past_its_deadline() {
    let _solves = solves().await;
    let app = spawn_app(Config {
        max_concurrent_solves: 1,
        header_read_timeout: Duration::from_millis(500),
        ..test_config()
    })
    .await;
    let addr: std::net::SocketAddr = app.base.trim_start_matches("http://").parse().unwrap();
    let body = serde_json::to_vec(&example("roundabout", 2.0)).unwrap();
    let socket = tokio::net::TcpSocket::new_v4().unwrap();
    // As small a window as the kernel allows. (Loopback still buffers a few tens of kB, which
    // here is the whole 2 s stream; a stream too big for the buffers would stay open, blocked
    // on its writes, but would hold no solve slot either.)
    socket.set_recv_buffer_size(1).unwrap();
    let conn = socket.connect(addr).await.unwrap().into_std().unwrap();
    conn.set_nonblocking(false).unwrap();
    let head = format!(
        "POST /v1/conflicts HTTP/1.1\r\nHost: x\r\nAccept: text/event-stream\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    let sent = Instant::now();
    let mut conn = tokio::task::spawn_blocking(move || {
        let mut conn = conn;
        conn.write_all(head.as_bytes()).unwrap();
        conn.write_all(&body).unwrap();
        conn
    })
    .await
    .unwrap();
    assert!(
        wait_for(Duration::from_secs(1), || async {
            app.state.launcher.in_use() == 1
        })
        .await
        .is_some(),
        "the stream was not admitted"
    );
    // Meanwhile the service answers others.
    let r = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(
        app.post(&conflict_free()).await.status(),
        503,
        "the slot is taken"
    );
    // By the deadline (plus the slack) the slot is free again.
    let deadline = sent + Duration::from_secs(2);
    tokio::time::sleep_until(deadline.into()).await;
    let admitted = wait_for(slack(), || async { app.state.launcher.in_use() == 0 }).await;
    assert!(
        admitted.is_some(),
        "the slot is still held after the deadline"
    );
    assert_eq!(app.post(&conflict_free()).await.status(), 201);
    // The slot is freed at `done`; the thread, told to stop then, returns soon after.
    let returned = wait_for(Duration::from_secs(1), || async {
        app.metric("lumberjack_solves_running").await == 0.0
    })
    .await;
    assert!(
        returned.is_some(),
        "a solve thread still runs after its done"
    );
    // Now read: the whole stream is there, ending with done, then the server closes.
    let t0 = Instant::now();
    let (got, closed) = tokio::task::spawn_blocking(move || {
        conn.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut got = Vec::new();
        let closed = conn.read_to_end(&mut got).is_ok();
        (got, closed)
    })
    .await
    .unwrap();
    assert!(closed, "the connection was never closed");
    let text = String::from_utf8_lossy(&got);
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    assert!(text.contains("event: done"), "{text}");
    eprintln!(
        "never-reading client: {} bytes waiting, connection closed {:?} after reading began",
        got.len(),
        t0.elapsed()
    );
}

/// Slowloris: headers trickled a byte every 50 ms are cut at the header timeout although
/// bytes keep coming; an idle connection is closed after the same timeout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slowloris_and_idle_connections_are_cut_at_the_header_timeout() {
    let app = spawn_app(Config {
        header_read_timeout: Duration::from_millis(400),
        ..test_config()
    })
    .await;
    let addr = app.base.trim_start_matches("http://").to_string();
    let (trickled, idle, kept_alive) = tokio::task::spawn_blocking(move || {
        // Trickle.
        let mut conn = TcpStream::connect(&addr).unwrap();
        let request = b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\r\n\r\n";
        let t0 = Instant::now();
        let mut cut = None;
        for &b in request {
            if conn.write_all(&[b]).is_err() {
                cut = Some(t0.elapsed());
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
            conn.set_nonblocking(true).unwrap();
            let mut probe = [0u8; 64];
            let closed = matches!(conn.read(&mut probe), Ok(0));
            conn.set_nonblocking(false).unwrap();
            if closed {
                cut = Some(t0.elapsed());
                break;
            }
        }
        // Idle: connect and say nothing.
        let mut conn = TcpStream::connect(&addr).unwrap();
        conn.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        let t0 = Instant::now();
        let mut buf = Vec::new();
        let _ = conn.read_to_end(&mut buf);
        let idle = t0.elapsed();
        // Keep-alive after a request: the wait for the next one is bounded too.
        let mut conn = TcpStream::connect(&addr).unwrap();
        conn.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        conn.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        let t0 = Instant::now();
        let mut buf = Vec::new();
        let _ = conn.read_to_end(&mut buf);
        let kept = (t0.elapsed(), String::from_utf8_lossy(&buf).to_string());
        (cut, idle, kept)
    })
    .await
    .unwrap();
    let trickled = trickled.expect("the trickling client was never cut off");
    assert!(
        (Duration::from_millis(350)..Duration::from_millis(400) + slack()).contains(&trickled),
        "trickled headers cut after {trickled:?}"
    );
    assert!(
        (Duration::from_millis(350)..Duration::from_millis(400) + slack()).contains(&idle),
        "idle connection closed after {idle:?}"
    );
    assert!(kept_alive.1.starts_with("HTTP/1.1 200"), "{}", kept_alive.1);
    assert!(
        kept_alive.0 < Duration::from_millis(400) + slack(),
        "idle keep-alive closed after {:?}",
        kept_alive.0
    );
    eprintln!(
        "slowloris cut after {trickled:?}, idle after {idle:?}, keep-alive after {:?}",
        kept_alive.0
    );
}

// ---------------------------------------------------------------------------- security

/// Too many headers or a header block larger than the buffer: 431, the connection closed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_header_blocks_are_refused() {
    let app = spawn_app(test_config()).await;
    let addr = app.base.trim_start_matches("http://").to_string();
    let (many, big) = tokio::task::spawn_blocking(move || {
        let mut many = String::from("GET /healthz HTTP/1.1\r\nHost: x\r\n");
        for k in 0..150 {
            many.push_str(&format!("X-H{k}: v\r\n"));
        }
        many.push_str("\r\n");
        let big = format!(
            "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: {}\r\n\r\n",
            "a".repeat(600_000)
        );
        (
            raw_exchange(&addr, many.as_bytes()),
            raw_exchange(&addr, big.as_bytes()),
        )
    })
    .await
    .unwrap();
    assert!(many.starts_with("HTTP/1.1 431"), "{many}");
    assert!(big.starts_with("HTTP/1.1 431"), "{big}");
    // The service is fine.
    let r = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(r.status(), 200);
}

/// With `--auth-token` (an admin token), POST, DELETE and the reads of a conflict need
/// `Authorization: Bearer <token>` over the wire (a GET may carry it as `access_token`); a
/// wrong token, another scheme or none is a 401 problem.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_bearer_token_guards_writes_over_the_wire() {
    let _solves = solves().await;
    let token = "s3cret-token-42";
    let app = spawn_app(Config {
        auth_token: Some(token.into()),
        ..test_config()
    })
    .await;
    let post = |auth: Option<String>| {
        let mut req = app
            .client
            .post(app.url("/v1/conflicts"))
            .json(&conflict_free());
        if let Some(a) = auth {
            req = req.header("authorization", a);
        }
        req.send()
    };
    for auth in [
        None,
        Some(format!("Bearer {token}x")),
        Some("Bearer s3cret-token-41".to_string()),
        Some(format!("Basic {token}")),
        Some(token.to_string()),
        Some("Bearer ".to_string()),
    ] {
        let resp = post(auth.clone()).await.unwrap();
        assert_eq!(resp.status(), 401, "{auth:?}");
        assert_eq!(resp.headers()["www-authenticate"], "Bearer");
        assert_eq!(resp.headers()["content-type"], "application/problem+json");
    }
    let ok = post(Some(format!("bearer  {token} "))).await.unwrap();
    assert_eq!(ok.status(), 201);
    let created: Value = ok.json().await.unwrap();
    let path = created["links"]["self"].as_str().unwrap().to_string();
    let anonymous = app.client.get(app.url(&path)).send().await.unwrap();
    assert_eq!(anonymous.status(), 401, "reads need a token too (issue 22)");
    let read = app
        .client
        .get(app.url(&path))
        .bearer_auth(token)
        .send()
        .await;
    assert_eq!(read.unwrap().status(), 200);
    let query = format!("{path}?access_token={token}");
    let read = app.client.get(app.url(&query)).send().await.unwrap();
    assert_eq!(read.status(), 200, "the token as a query parameter");
    let del = app.client.delete(app.url(&path)).send().await.unwrap();
    assert_eq!(del.status(), 401);
    let del = app
        .client
        .delete(app.url(&path))
        .bearer_auth(token)
        .send()
        .await
        .unwrap();
    assert_eq!(del.status(), 204);
    assert_eq!(
        app.state.registry.len(),
        1,
        "only the authorised POST was admitted"
    );
}

/// Who may do what (issue 22): `read`, `write` and `admin` tokens; a solve belongs to the
/// token that created it, and only that token or an admin one may DELETE or supersede it
/// (403 otherwise, naming why); a read token reads (with the header or `access_token`) and
/// may not create.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn scoped_tokens_and_owned_solves() {
    use lumberjack::service::auth::Tokens;
    let _solves = solves().await;
    let tokens = "ops:admin:admin-token-1, acc1:write:write-token-1, acc2:write:write-token-2, \
                  view:read:read-token-1";
    let app = spawn_app(Config {
        tokens: Tokens::parse(tokens).expect("tokens"),
        ..test_config()
    })
    .await;
    let post = |token: &'static str, body: Value| {
        app.client
            .post(app.url("/v1/conflicts"))
            .bearer_auth(token)
            .json(&body)
            .send()
    };
    let mut long = example("crossing", 10.0);
    long["deadline_s"] = 10.0.into();
    let refused = post("read-token-1", long.clone()).await.unwrap();
    assert_eq!(refused.status(), 403, "a read token may not create");
    let problem: Value = refused.json().await.unwrap();
    assert!(
        problem["detail"].as_str().unwrap_or("").contains("view"),
        "{problem}"
    );
    let created = post("write-token-1", long.clone()).await.unwrap();
    assert_eq!(created.status(), 201);
    let v: Value = created.json().await.unwrap();
    let path = v["links"]["self"].as_str().unwrap().to_string();
    let id = v["id"].as_str().unwrap().to_string();
    // Anyone with a token reads it.
    for token in ["read-token-1", "write-token-2", "admin-token-1"] {
        let r = app
            .client
            .get(app.url(&path))
            .bearer_auth(token)
            .send()
            .await;
        assert_eq!(r.unwrap().status(), 200, "{token}");
    }
    let events = app
        .client
        .get(app.url(&format!("{path}/events?access_token=read-token-1")))
        .send()
        .await
        .unwrap();
    assert_eq!(events.status(), 200);
    drop(events);
    // Another write token may neither cancel nor supersede it.
    let del = |token: &'static str| app.client.delete(app.url(&path)).bearer_auth(token).send();
    let other = del("write-token-2").await.unwrap();
    assert_eq!(other.status(), 403);
    let mut replan = example("crossing", 1.0);
    replan["supersedes"] = id.clone().into();
    let stolen = post("write-token-2", replan.clone()).await.unwrap();
    assert_eq!(stolen.status(), 403, "supersede needs the owner");
    assert!(app.state.registry.get(&id).is_some_and(|s| !s.is_done()));
    // Its owner may supersede it, and an admin may cancel what another token created.
    let replaced = post("write-token-1", replan).await.unwrap();
    assert_eq!(replaced.status(), 201);
    let new: Value = replaced.json().await.unwrap();
    let new_path = new["links"]["self"].as_str().unwrap().to_string();
    let by_admin = app
        .client
        .delete(app.url(&new_path))
        .bearer_auth("admin-token-1")
        .send()
        .await
        .unwrap();
    assert_eq!(by_admin.status(), 204);
    let by_reader = app
        .client
        .delete(app.url(&new_path))
        .bearer_auth("read-token-1")
        .send()
        .await
        .unwrap();
    assert_eq!(by_reader.status(), 403, "a read token may not cancel");
}

// ------------------------------------------------------------------------ connections

/// `--max-connections`: at the limit the server accepts no more connections, so a new client
/// waits (in the kernel's backlog) instead of taking a file descriptor; once one closes, the
/// waiting client is served. The open connections are a gauge of `/metrics`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connections_beyond_the_limit_wait_until_one_closes() {
    let app = spawn_app(Config {
        max_connections: 2,
        ..test_config()
    })
    .await;
    let addr = app.base.trim_start_matches("http://").to_string();
    // Two clients, each served once and holding its keep-alive connection open.
    let held = tokio::task::spawn_blocking({
        let addr = addr.clone();
        move || {
            (0..2)
                .map(|_| {
                    let mut conn = TcpStream::connect(&addr).expect("connects");
                    conn.set_read_timeout(Some(Duration::from_secs(10)))
                        .expect("timeout");
                    conn.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
                        .expect("writes");
                    let mut buf = [0u8; 512];
                    let n = conn.read(&mut buf).expect("an answer");
                    assert!(buf[..n].starts_with(b"HTTP/1.1 200"), "{:?}", &buf[..n]);
                    conn
                })
                .collect::<Vec<_>>()
        }
    })
    .await
    .expect("two clients");
    let client = || {
        reqwest::Client::builder()
            .pool_max_idle_per_host(0)
            .build()
            .expect("client")
    };
    let third = client()
        .get(app.url("/healthz"))
        .timeout(Duration::from_millis(1500))
        .send()
        .await;
    assert!(third.is_err(), "a third connection was served: {third:?}");
    drop(held);
    let after = client()
        .get(app.url("/metrics"))
        .timeout(Duration::from_secs(5) + slack())
        .send()
        .await
        .expect("served once a connection closed");
    assert_eq!(after.status(), 200);
    let text = after.text().await.expect("metrics");
    let open = metric_value(&text, "lumberjack_connections_open");
    assert!((1.0..=2.0).contains(&open), "open connections {open}");
}
