//! Helpers shared by the integration tests: a real server on 127.0.0.1 port 0 in this
//! process ([`spawn_app`]) or as a real process ([`process`]), request documents from the
//! shipped examples, an SSE reader, a separation check of the test's own (dense sampling of
//! the emitted breakpoints), so that the tests do not take the service's word for what it
//! sends; the timing slack, `wait_for` and the solve lock ([`timing`]); the skip rule for
//! installed tools ([`skip`]).

use std::time::{Duration, Instant};

use eventsource_stream::Eventsource;
use futures_util::StreamExt;
use lumberjack::service::{AppState, Config, Server, ShutdownHandle};
use serde_json::Value;

pub mod process;
pub mod skip;
pub mod timing;

pub use process::{bin, send_signal, serve, Served};
pub use skip::{require, toulbar2_installed};
pub use timing::{slack, solves, wait_for};

pub struct TestApp {
    pub base: String,
    pub client: reqwest::Client,
    pub shutdown: ShutdownHandle,
    pub state: AppState,
    pub server: tokio::task::JoinHandle<anyhow::Result<()>>,
}

/// Settings for tests: one search thread per solve, so that two solves fit on two cores.
pub fn test_config() -> Config {
    Config {
        workers: 1,
        ..Config::default()
    }
}

pub async fn spawn_app(config: Config) -> TestApp {
    let config = Config {
        listen: "127.0.0.1:0".parse().unwrap(),
        ..config
    };
    let server = Server::bind(config).await.expect("binds");
    let base = format!("http://{}", server.local_addr());
    let shutdown = server.shutdown_handle();
    let state = server.state();
    let server = tokio::spawn(server.run());
    TestApp {
        base,
        client: reqwest::Client::new(),
        shutdown,
        state,
        server,
    }
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// POSTs a conflict asking for the event stream.
    pub async fn post_stream(&self, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url("/v1/conflicts"))
            .header("accept", "text/event-stream")
            .json(body)
            .send()
            .await
            .expect("post")
    }

    /// POSTs a conflict without asking for the stream (201).
    pub async fn post(&self, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url("/v1/conflicts"))
            .json(body)
            .send()
            .await
            .expect("post")
    }

    pub async fn get_json(&self, path: &str) -> (u16, Value) {
        let resp = self.client.get(self.url(path)).send().await.expect("get");
        let status = resp.status().as_u16();
        (status, resp.json().await.expect("json"))
    }

    pub async fn metrics(&self) -> String {
        self.client
            .get(self.url("/metrics"))
            .send()
            .await
            .expect("metrics")
            .text()
            .await
            .expect("text")
    }

    /// The value of one metric line (`name{labels}` exactly as rendered), 0 when absent.
    pub async fn metric(&self, series: &str) -> f64 {
        metric_value(&self.metrics().await, series)
    }
}

pub fn metric_value(text: &str, series: &str) -> f64 {
    text.lines()
        .find_map(|l| {
            l.strip_prefix(series)
                .and_then(|rest| rest.strip_prefix(' '))
        })
        .map_or(0.0, |v| v.trim().parse().expect("number"))
}

/// An example request with its deadline set.
pub fn example(name: &str, deadline_s: f64) -> Value {
    let e = lumberjack::examples::find(name).expect("example");
    let mut v: Value = serde_json::from_str(e.json).expect("json");
    v["deadline_s"] = deadline_s.into();
    v
}

/// The crossing, with the second aircraft 2000 ft higher: no conflict at all.
pub fn conflict_free() -> Value {
    let mut v = example("crossing", 2.0);
    v["aircraft"][1]["altitude_ft"] = 37000.0.into();
    v
}

/// One SSE event as received.
#[derive(Debug, Clone)]
pub struct Received {
    pub event: String,
    pub id: String,
    pub data: Value,
    pub at: Instant,
}

/// Reads events until the stream ends (or `limit` passes, which fails the test).
pub async fn read_events(resp: reqwest::Response, limit: Duration) -> Vec<Received> {
    let mut stream = resp.bytes_stream().eventsource();
    let mut out = Vec::new();
    let until = tokio::time::Instant::now() + limit;
    loop {
        match tokio::time::timeout_at(until, stream.next()).await {
            Err(_) => panic!("stream still open after {limit:?}; got {out:?}"),
            Ok(None) => return out,
            Ok(Some(Err(e))) => panic!("bad event stream: {e}"),
            Ok(Some(Ok(ev))) => out.push(Received {
                event: ev.event,
                id: ev.id,
                data: serde_json::from_str(&ev.data).expect("event data is JSON"),
                at: Instant::now(),
            }),
        }
    }
}

/// Reads events until one named `name` arrives; returns them with the open stream.
pub async fn read_until(
    stream: &mut (impl futures_util::Stream<
        Item = Result<
            eventsource_stream::Event,
            eventsource_stream::EventStreamError<reqwest::Error>,
        >,
    > + Unpin),
    name: &str,
    limit: Duration,
) -> Vec<Received> {
    let mut out = Vec::new();
    let until = tokio::time::Instant::now() + limit;
    loop {
        let ev = tokio::time::timeout_at(until, stream.next())
            .await
            .unwrap_or_else(|_| panic!("no {name} event within {limit:?}; got {out:?}"))
            .expect("stream open")
            .expect("valid event");
        let last = ev.event == name;
        out.push(Received {
            event: ev.event,
            id: ev.id,
            data: serde_json::from_str(&ev.data).expect("event data is JSON"),
            at: Instant::now(),
        });
        if last {
            return out;
        }
    }
}

pub fn advisories(events: &[Received]) -> Vec<&Value> {
    events
        .iter()
        .filter(|e| e.event == "advisory")
        .map(|e| &e.data)
        .collect()
}

/// The request's wind at `alt_ft`, kt (east, north): the layer with the highest base at or
/// below it, else the lowest layer; a single object everywhere.
pub fn wind_at(request: &Value, alt_ft: f64) -> (f64, f64) {
    let f = |w: &Value, k: &str| w[k].as_f64();
    let layers: Vec<&Value> = match &request["wind"] {
        Value::Array(list) => list.iter().collect(),
        Value::Object(_) => vec![&request["wind"]],
        _ => Vec::new(),
    };
    let base = |w: &Value| f(w, "base_ft").unwrap_or(f64::NEG_INFINITY);
    let below = layers
        .iter()
        .filter(|w| base(w) <= alt_ft)
        .max_by(|a, b| base(a).total_cmp(&base(b)));
    let lowest = layers.iter().min_by(|a, b| base(a).total_cmp(&base(b)));
    below.or(lowest).map_or((0.0, 0.0), |w| {
        let from = f(w, "from_deg").unwrap().to_radians();
        let kt = f(w, "speed_kt").unwrap();
        (-from.sin() * kt, -from.cos() * kt)
    })
}

/// The position and altitude of a trajectory (wire breakpoints) at `t`, by the test's own
/// reading of the wire's motion rule: the heading of a point held to the next, the airspeed
/// linear in time between their speeds, the wind at the mid-point altitude added, the
/// altitude linear; after the last point straight on, level.
pub fn state_at(request: &Value, traj: &[Value], t: f64) -> (f64, f64, f64) {
    let f = |p: &Value, k: &str| p[k].as_f64().expect("number");
    let k = traj.iter().rposition(|p| f(p, "t_s") <= t).unwrap_or(0);
    let p = &traj[k];
    let dt = t - f(p, "t_s");
    // With a lat/lon request `heading_deg` is true; the plane's is the motion rule's.
    let h = p["plane_heading_deg"]
        .as_f64()
        .unwrap_or_else(|| f(p, "heading_deg"))
        .to_radians();
    let v0 = f(p, "speed_kt");
    let (air_nm, alt_ft, wind) = match traj.get(k + 1) {
        Some(q) => {
            let dur = f(q, "t_s") - f(p, "t_s");
            let v1 = f(q, "speed_kt");
            let (z0, z1) = (f(p, "alt_ft"), f(q, "alt_ft"));
            (
                (v0 * dt + 0.5 * (v1 - v0) / dur * dt * dt) / 3600.0,
                z0 + (z1 - z0) * dt / dur,
                wind_at(request, 0.5 * (z0 + z1)),
            )
        }
        None => (
            v0 * dt / 3600.0,
            f(p, "alt_ft"),
            wind_at(request, f(p, "alt_ft")),
        ),
    };
    (
        f(p, "x_nm") + h.sin() * air_nm + wind.0 * dt / 3600.0,
        f(p, "y_nm") + h.cos() * air_nm + wind.1 * dt / 3600.0,
        alt_ft,
    )
}

/// The callsign pairs an advisory lists as losses of separation.
fn listed_losses(advisory: &Value) -> Vec<(String, String)> {
    advisory["losses"]
        .as_array()
        .map(|l| {
            l.iter()
                .map(|loss| {
                    let cs = |k: usize| loss["pair"][k].as_str().unwrap().to_string();
                    (cs(0), cs(1))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Samples every pair of an advisory every 50 ms from T+0 to the later exit and asserts,
/// in 3-D, that it keeps the requested minima (horizontal or vertical) at every sample;
/// pairs the advisory lists as losses of separation are left out. Returns the smallest
/// horizontal distance seen while vertically close.
pub fn assert_separated(request: &Value, advisory: &Value) -> Option<f64> {
    let sep = request["separation_nm"].as_f64().unwrap_or(5.0);
    let vsep = request["vertical_separation_ft"].as_f64().unwrap_or(1000.0);
    let req_ac = request["aircraft"].as_array().expect("aircraft");
    let adv_ac = advisory["aircraft"].as_array().expect("aircraft");
    assert_eq!(req_ac.len(), adv_ac.len());
    let losses = listed_losses(advisory);
    let mut min: Option<f64> = None;
    for i in 0..adv_ac.len() {
        for j in (i + 1)..adv_ac.len() {
            let cs = |k: usize| adv_ac[k]["callsign"].as_str().unwrap().to_string();
            let pair = (cs(i), cs(j));
            if losses.contains(&pair) || losses.contains(&(pair.1.clone(), pair.0.clone())) {
                continue;
            }
            let (ti, tj) = (
                adv_ac[i]["trajectory"].as_array().unwrap(),
                adv_ac[j]["trajectory"].as_array().unwrap(),
            );
            let end = adv_ac[i]["exit_t_s"]
                .as_f64()
                .unwrap()
                .max(adv_ac[j]["exit_t_s"].as_f64().unwrap());
            let mut t = 0.0;
            while t <= end {
                let at_s = t;
                t += 0.05;
                let (p, q) = (state_at(request, ti, at_s), state_at(request, tj, at_s));
                // The verify's rounding (1e-6 ft): a level-off exactly at the minimum from
                // the other aircraft is separated.
                if vsep > 0.0 && (p.2 - q.2).abs() >= vsep - 1e-6 {
                    continue;
                }
                let d = (p.0 - q.0).hypot(p.1 - q.1);
                assert!(
                    d >= sep,
                    "advisory {} puts {} and {} {d} NM apart at t = {at_s} s, {} ft apart",
                    advisory["seq"],
                    pair.0,
                    pair.1,
                    (p.2 - q.2).abs()
                );
                min = Some(min.map_or(d, |m| m.min(d)));
            }
        }
    }
    min
}
