//! The bounded load test of issue 7: in the slow tier (`scripts/test-slow.sh`), and alone
//! by `scripts/load.sh`; a minute of load is no part of the fast tier.
//!
//! It starts the release binary on 127.0.0.1 (port 0) with `--max-concurrent-solves 4
//! --workers 1` and, for `LUMBERJACK_LOAD_SECONDS` (60) seconds, keeps 4 times as many
//! clients as there are slots each POSTing a 3 s stream, again and again: refused clients
//! retry after a short pause, so that the slots stay full and the refusals keep coming. Every
//! request goes to 127.0.0.1, and the run ends by itself.
//!
//! It asserts: every admitted stream ends with `done` at most the slack after its deadline (as
//! the client sees it, from before its request was sent), with no `error` event; every
//! refusal is a 503 with `Retry-After`; no other 5xx; the server's resident memory (VmRSS in
//! /proc) stays bounded and does not grow with the number of solves served. It prints p50 and
//! p99 of the time to the first advisory and of the deadline overrun, and the memory.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::common::{bin, example, send_signal, serve, slack};
use eventsource_stream::Eventsource;
use futures_util::StreamExt;

const SLOTS: usize = 4;
const CLIENTS: usize = 4 * SLOTS;
const DEADLINE: Duration = Duration::from_secs(3);
/// A refused client tries again after this long (plus a jitter), not after `Retry-After`:
/// the point is to keep the pressure on.
const RETRY_PAUSE: Duration = Duration::from_millis(100);
/// Resident memory the server may not exceed under this load: four solves of a few hundred
/// MiB at their peak (glibc keeps what they freed in its arenas; see docs/reliability.md).
const RSS_LIMIT_KB: u64 = 1024 * 1024;

#[derive(Debug, Default)]
struct Stats {
    admitted: u64,
    refused: u64,
    refused_without_retry_after: u64,
    other_status: Vec<u16>,
    first_advisory_ms: Vec<f64>,
    /// `done` time minus the deadline, for every admitted stream (negative: ended early).
    done_vs_deadline_ms: Vec<f64>,
    /// The same, for streams whose `done` reason is `deadline`.
    overrun_ms: Vec<f64>,
    late: Vec<String>,
    errors: Vec<String>,
    reasons: std::collections::BTreeMap<String, u64>,
}

fn percentile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = ((p / 100.0) * (v.len() - 1) as f64).round() as usize;
    v[k.min(v.len() - 1)]
}

fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// One admitted stream, read to its end.
async fn follow(resp: reqwest::Response, sent: Instant, stats: &Mutex<Stats>) {
    let mut events = resp.bytes_stream().eventsource();
    let mut first = None;
    let limit = sent + DEADLINE + Duration::from_secs(3);
    loop {
        let next = tokio::time::timeout_at(limit.into(), events.next()).await;
        let ev = match next {
            Err(_) => {
                stats
                    .lock()
                    .unwrap()
                    .errors
                    .push("a stream still open 3 s after its deadline".into());
                return;
            }
            Ok(None) => {
                stats
                    .lock()
                    .unwrap()
                    .errors
                    .push("a stream ended without done".into());
                return;
            }
            Ok(Some(Err(e))) => {
                stats
                    .lock()
                    .unwrap()
                    .errors
                    .push(format!("bad stream: {e}"));
                return;
            }
            Ok(Some(Ok(ev))) => ev,
        };
        let at = Instant::now();
        match ev.event.as_str() {
            "advisory" if first.is_none() => first = Some(at - sent),
            "error" => stats
                .lock()
                .unwrap()
                .errors
                .push(format!("error event: {}", ev.data)),
            "done" => {
                let data: serde_json::Value = serde_json::from_str(&ev.data).unwrap();
                let reason = data["reason"].as_str().unwrap_or("?").to_string();
                let vs = at.duration_since(sent).as_secs_f64() - DEADLINE.as_secs_f64();
                let mut s = stats.lock().unwrap();
                s.done_vs_deadline_ms.push(vs * 1e3);
                if reason == "deadline" {
                    s.overrun_ms.push(vs * 1e3);
                }
                if at > sent + DEADLINE + slack() {
                    s.late.push(format!(
                        "done {:.1} ms after the deadline ({reason})",
                        vs * 1e3
                    ));
                }
                if let Some(f) = first {
                    s.first_advisory_ms.push(f.as_secs_f64() * 1e3);
                }
                *s.reasons.entry(reason).or_default() += 1;
                return;
            }
            _ => {}
        }
    }
}

async fn client(
    k: usize,
    base: String,
    until: Instant,
    stats: Arc<Mutex<Stats>>,
    running: Arc<AtomicBool>,
) {
    let http = reqwest::Client::new();
    // Mostly conflicts that search until their deadline, some that finish early.
    let names = [
        "roundabout",
        "overtake",
        "roundabout",
        "crossing",
        "head-on",
    ];
    let mut round = k;
    while Instant::now() < until && running.load(Ordering::Relaxed) {
        round += 1;
        let body = example(names[round % names.len()], DEADLINE.as_secs_f64());
        let sent = Instant::now();
        let resp = http
            .post(format!("{base}/v1/conflicts"))
            .header("accept", "text/event-stream")
            .json(&body)
            .send()
            .await;
        let resp = match resp {
            Ok(r) => r,
            Err(e) => {
                stats
                    .lock()
                    .unwrap()
                    .errors
                    .push(format!("POST failed: {e}"));
                tokio::time::sleep(RETRY_PAUSE).await;
                continue;
            }
        };
        match resp.status().as_u16() {
            200 => {
                stats.lock().unwrap().admitted += 1;
                follow(resp, sent, &stats).await;
            }
            503 => {
                {
                    let mut s = stats.lock().unwrap();
                    s.refused += 1;
                    if !resp.headers().contains_key("retry-after") {
                        s.refused_without_retry_after += 1;
                    }
                }
                drop(resp.bytes().await);
                let jitter = Duration::from_millis((round as u64 * 37 + k as u64 * 11) % 50);
                tokio::time::sleep(RETRY_PAUSE + jitter).await;
            }
            other => {
                stats.lock().unwrap().other_status.push(other);
                tokio::time::sleep(RETRY_PAUSE).await;
            }
        }
    }
}

#[test]
fn slow_bounded_load_keeps_every_deadline() {
    let seconds: u64 = std::env::var("LUMBERJACK_LOAD_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60);
    let mut server = serve(
        std::process::Command::new(bin())
            .args(["serve", "--listen", "127.0.0.1:0"])
            .args(["--max-concurrent-solves", &SLOTS.to_string()])
            .args(["--workers", "1", "--retain-s", "30"])
            .env("RUST_LOG", "warn")
            .stderr(std::process::Stdio::inherit()),
    );
    let pid = server.pid();
    let base = server.base.clone();

    // Resident memory, sampled every 200 ms.
    let sampling = Arc::new(AtomicBool::new(true));
    let samples = Arc::new(Mutex::new(Vec::<(f64, u64)>::new()));
    let sampler = {
        let (sampling, samples) = (Arc::clone(&sampling), Arc::clone(&samples));
        let t0 = Instant::now();
        std::thread::spawn(move || {
            while sampling.load(Ordering::Relaxed) {
                if let Some(kb) = rss_kb(pid) {
                    samples
                        .lock()
                        .unwrap()
                        .push((t0.elapsed().as_secs_f64(), kb));
                }
                std::thread::sleep(Duration::from_millis(200));
            }
        })
    };
    let rss_idle = rss_kb(pid).unwrap_or(0);

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let stats = Arc::new(Mutex::new(Stats::default()));
    let running = Arc::new(AtomicBool::new(true));
    let t0 = Instant::now();
    let until = t0 + Duration::from_secs(seconds);
    let metrics = rt.block_on(async {
        let tasks: Vec<_> = (0..CLIENTS)
            .map(|k| {
                tokio::spawn(client(
                    k,
                    base.clone(),
                    until,
                    Arc::clone(&stats),
                    Arc::clone(&running),
                ))
            })
            .collect();
        for t in tasks {
            t.await.unwrap();
        }
        reqwest::get(format!("{base}/metrics"))
            .await
            .unwrap()
            .text()
            .await
            .unwrap()
    });
    let elapsed = t0.elapsed();
    sampling.store(false, Ordering::Relaxed);
    sampler.join().unwrap();
    send_signal(pid, "-TERM");
    // Given five seconds to drain; dropping `server` kills it if it has not exited.
    let exited = (0..100).find_map(|_| {
        std::thread::sleep(Duration::from_millis(50));
        server.child.try_wait().unwrap()
    });

    let s = stats.lock().unwrap();
    let samples = samples.lock().unwrap();
    let rss_max = samples.iter().map(|&(_, kb)| kb).max().unwrap_or(0);
    // Memory after the first quarter (warmed up) against the end: no growth with solves.
    let quarter = elapsed.as_secs_f64() / 4.0;
    let warm_max = samples
        .iter()
        .filter(|&&(t, _)| t <= quarter)
        .map(|&(_, kb)| kb)
        .max()
        .unwrap_or(0);
    let late_max = samples
        .iter()
        .filter(|&&(t, _)| t >= 3.0 * quarter)
        .map(|&(_, kb)| kb)
        .max()
        .unwrap_or(0);
    let server_500 = metrics
        .lines()
        .filter(|l| l.starts_with("lumberjack_http_requests_total") && l.contains("status=\"5"))
        .filter(|l| !l.contains("status=\"503\""))
        .count();
    eprintln!("load: {elapsed:?}, {CLIENTS} clients on {SLOTS} slots, deadline {DEADLINE:?}");
    eprintln!(
        "load: {} admitted streams ({:.1}/s), {} refused with 503 ({:.1}/s), reasons {:?}",
        s.admitted,
        s.admitted as f64 / elapsed.as_secs_f64(),
        s.refused,
        s.refused as f64 / elapsed.as_secs_f64(),
        s.reasons
    );
    eprintln!(
        "load: first advisory p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        percentile(&s.first_advisory_ms, 50.0),
        percentile(&s.first_advisory_ms, 99.0),
        percentile(&s.first_advisory_ms, 100.0)
    );
    eprintln!(
        "load: deadline overrun (done reason deadline, {} streams) p50 {:+.1} ms, p99 {:+.1} ms, \
         max {:+.1} ms; every admitted stream: max {:+.1} ms",
        s.overrun_ms.len(),
        percentile(&s.overrun_ms, 50.0),
        percentile(&s.overrun_ms, 99.0),
        percentile(&s.overrun_ms, 100.0),
        percentile(&s.done_vs_deadline_ms, 100.0)
    );
    eprintln!(
        "load: server VmRSS idle {} MiB, max {} MiB (first quarter max {} MiB, last quarter max \
         {} MiB), {} samples",
        rss_idle / 1024,
        rss_max / 1024,
        warm_max / 1024,
        late_max / 1024,
        samples.len()
    );
    for line in metrics.lines().filter(|l| {
        l.starts_with("lumberjack_deadline_overrun_seconds_")
            || l.starts_with("lumberjack_first_advisory_seconds_sum")
            || l.starts_with("lumberjack_first_advisory_seconds_count")
            || l.starts_with("lumberjack_solve_panics_total")
            || l.starts_with("lumberjack_verify_failures_total")
            || l.starts_with("lumberjack_admissions_refused_total")
    }) {
        eprintln!("load: server {line}");
    }

    assert!(s.errors.is_empty(), "{:?}", s.errors);
    assert!(s.late.is_empty(), "{} late: {:?}", s.late.len(), s.late);
    assert!(s.other_status.is_empty(), "{:?}", s.other_status);
    assert_eq!(s.refused_without_retry_after, 0);
    assert_eq!(server_500, 0, "{metrics}");
    assert!(
        s.admitted >= (seconds / 3) * SLOTS as u64 / 2,
        "too few solves: {}",
        s.admitted
    );
    assert!(s.refused > 0, "the load never saturated the slots");
    assert!(rss_max < RSS_LIMIT_KB, "VmRSS {rss_max} kB");
    assert!(
        late_max <= warm_max + warm_max / 2 + 16 * 1024,
        "memory grew from {warm_max} kB to {late_max} kB"
    );
    assert!(exited.is_some_and(|s| s.success()), "{exited:?}");
}
