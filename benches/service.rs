//! Service benchmark (`cargo bench --bench service`): time from POST to the first advisory,
//! and when the stream's `done` arrives relative to the request's deadline, on the shipped
//! examples and on deadline-bound Roundabouts, against the real binary on 127.0.0.1.
//!
//! Requests go one at a time (latency, not throughput: the load test is in
//! `docs/reliability.md`). Deadlines are shortened to `DEADLINE_S` to keep the run short; the
//! service treats every deadline the same way.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use eventsource_stream::Eventsource;
use futures_util::StreamExt;

const DEADLINE_S: f64 = 2.0;
const RUNS: usize = 20;

struct Sample {
    first_ms: f64,
    overrun_ms: f64,
    reason: String,
}

async fn one(client: &reqwest::Client, base: &str, body: &serde_json::Value) -> Sample {
    let t0 = Instant::now();
    let resp = client
        .post(format!("{base}/v1/conflicts"))
        .header("content-type", "application/json")
        .header("accept", "text/event-stream")
        .json(body)
        .send()
        .await
        .expect("post");
    assert_eq!(resp.status(), 200, "admitted");
    let mut events = resp.bytes_stream().eventsource();
    let mut first_ms = f64::NAN;
    while let Some(ev) = events.next().await {
        let ev = ev.expect("event");
        match ev.event.as_str() {
            "advisory" if first_ms.is_nan() => first_ms = t0.elapsed().as_secs_f64() * 1e3,
            "done" => {
                let done: serde_json::Value = serde_json::from_str(&ev.data).unwrap();
                let overrun_ms = t0.elapsed().as_secs_f64() * 1e3 - DEADLINE_S * 1e3;
                return Sample {
                    first_ms,
                    overrun_ms,
                    reason: done["reason"].as_str().unwrap_or("?").to_string(),
                };
            }
            _ => {}
        }
    }
    panic!("stream ended without done");
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let k = ((v.len() as f64 - 1.0) * p).round() as usize;
    v[k]
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --all-targets` runs this binary without it,
    // and a benchmark has no place in the test suite.
    if !std::env::args().any(|a| a == "--bench") {
        println!("service benchmark: run it with `cargo bench --bench service`");
        return;
    }
    let bin = env!("CARGO_BIN_EXE_lumberjack");
    let mut child = Command::new(bin)
        .args(["serve", "--listen", "127.0.0.1:0", "--log-format", "json"])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start the server");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .strip_prefix("listening on ")
        .expect("listening line")
        .to_string();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let client = reqwest::Client::new();
    let mut cases: Vec<(String, serde_json::Value)> = lumberjack::examples::EXAMPLES
        .iter()
        .map(|e| (e.name.to_string(), serde_json::from_str(e.json).unwrap()))
        .collect();
    for n in [6usize, 8] {
        let spec =
            lumberjack_core::scenario::roundabout(n, 7, lumberjack_core::scenario::Noise::PAPER);
        let doc =
            serde_json::to_value(lumberjack::wire::ConflictRequest::from_spec(&spec)).unwrap();
        cases.push((format!("roundabout-{n} (scenario)"), doc));
    }
    println!("| conflict | aircraft | first advisory p50 (ms) | p99 (ms) | max (ms) | done reasons | done vs deadline, max (ms) |");
    println!("|---|---|---|---|---|---|---|");
    let mut worst_overrun = f64::NEG_INFINITY;
    rt.block_on(async {
        for (name, mut body) in cases {
            body["deadline_s"] = serde_json::json!(DEADLINE_S);
            let n = body["aircraft"].as_array().map_or(0, Vec::len);
            let mut firsts = Vec::new();
            let mut overruns = Vec::new();
            let mut reasons = std::collections::BTreeMap::new();
            for _ in 0..RUNS {
                let s = one(&client, &addr, &body).await;
                firsts.push(s.first_ms);
                overruns.push(s.overrun_ms);
                *reasons.entry(s.reason).or_insert(0) += 1;
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            let max_over = overruns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            worst_overrun = worst_overrun.max(max_over);
            let reasons: Vec<String> = reasons.iter().map(|(r, c)| format!("{r} x{c}")).collect();
            println!(
                "| {name} | {n} | {:.1} | {:.1} | {:.1} | {} | {:+.1} |",
                pct(&mut firsts.clone(), 0.5),
                pct(&mut firsts.clone(), 0.99),
                firsts.iter().copied().fold(0.0, f64::max),
                reasons.join(", "),
                max_over
            );
        }
    });
    println!(
        "\n{RUNS} sequential runs per conflict, deadline {DEADLINE_S} s; 'done vs deadline' is negative when the ladder finished early. Worst: {worst_overrun:+.1} ms."
    );
    let _ = child.kill();
    let _ = child.wait();
}
