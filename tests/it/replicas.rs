//! Several replicas behind one address (issue 15), with real processes: a `redis-server`
//! started by the test on a free port of 127.0.0.1 (its own data directory, stopped and
//! removed afterwards) and three `lumberjack serve --event-store redis://127.0.0.1:PORT`
//! processes on port 0. Nothing leaves 127.0.0.1.
//!
//!     scripts/store.sh test   # the behaviour (both tiers)
//!     scripts/store.sh load   # the load test alone (slow tier)
//!
//! `redis-server` comes from Debian's package (`scripts/store.sh install`, run by `.ci/run`
//! and `scripts/test.sh`); without it the tests say so and pass locally, and fail under
//! `CI=true`. The tests run one at a time (each spends the 2 cores on 20-aircraft solves),
//! wait with generous limits and assert outcomes: what each stream holds, in what order,
//! and how it ended. Each replica's log is in the temporary directory, named in failures.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use lumberjack::service::config::EventStore;
use lumberjack::service::registry::{Event, Record};
use lumberjack::service::store::redis_log::{Fence, Meta, RedisLog, StoreError, FIRST_EPOCH};
use lumberjack::wire::{DoneDto, DoneReason};

use crate::common::{
    assert_separated, bin, example, require, send_signal, serve, slack, solves, wait_for, Received,
    Served,
};
use eventsource_stream::Eventsource;
use futures_util::{Stream, StreamExt};
use serde_json::Value;

/// How long any wait may take before the test fails: generous, for a busy machine.
const PATIENCE: Duration = Duration::from_secs(60);
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .expect("a free port")
        .local_addr()
        .expect("addr")
        .port()
}

/// A redis-server of the test's own, with append-only persistence in its own directory so
/// that a stop and restart keeps the data (as the StatefulSet in deploy/ does).
struct Redis {
    child: Option<Child>,
    port: u16,
    dir: PathBuf,
    /// Settings of its own (`--user ...`).
    settings: Vec<String>,
    /// Only TLS, on `port` (no plain port), with these certificates.
    tls: Option<Pki>,
}

impl Redis {
    /// None (with a message) when redis-server is not installed, outside CI.
    fn start() -> Option<Self> {
        Self::start_with(&[])
    }

    /// [`Redis::start`] with more settings on its command line.
    fn start_with(settings: &[&str]) -> Option<Self> {
        let installed = Command::new("redis-server")
            .arg("--version")
            .output()
            .is_ok();
        if !require(installed, "redis-server", "scripts/store.sh install") {
            return None;
        }
        let port = free_port();
        let dir =
            std::env::temp_dir().join(format!("lumberjack-redis-{}-{port}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("data directory");
        let mut redis = Self {
            child: None,
            port,
            dir,
            settings: settings.iter().map(|s| s.to_string()).collect(),
            tls: None,
        };
        redis.run();
        Some(redis)
    }

    /// A redis-server that speaks TLS only, its certificate issued by `pki`'s authority,
    /// asking every client for a certificate of that authority (`tls-auth-clients yes`).
    fn start_tls(pki: Pki) -> Option<Self> {
        let mut redis = Self::start_with(&[])?;
        redis.stop();
        redis.tls = Some(pki);
        redis.run();
        Some(redis)
    }

    /// `--port P`, or `--port 0 --tls-port P` and the certificates.
    fn listen_args(&self) -> Vec<std::ffi::OsString> {
        let port = self.port.to_string();
        let Some(pki) = &self.tls else {
            return ["--port", &port].map(Into::into).to_vec();
        };
        let mut args: Vec<std::ffi::OsString> = ["--port", "0", "--tls-port", &port]
            .map(Into::into)
            .to_vec();
        for (flag, file) in [
            ("--tls-cert-file", "server.pem"),
            ("--tls-key-file", "server.key"),
            ("--tls-ca-cert-file", "ca.pem"),
        ] {
            args.push(flag.into());
            args.push(pki.file(file).into());
        }
        args.extend(["--tls-auth-clients", "yes"].map(Into::into));
        args
    }

    fn run(&mut self) {
        let child = Command::new("redis-server")
            .args(["--bind", "127.0.0.1"])
            .args(self.listen_args())
            .args([
                "--save",
                "",
                "--appendonly",
                "yes",
                "--protected-mode",
                "yes",
            ])
            .arg("--dir")
            .arg(&self.dir)
            .args(&self.settings)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("redis-server starts");
        self.child = Some(child);
        let t0 = Instant::now();
        while !self.answers() {
            assert!(t0.elapsed() < PATIENCE, "redis-server does not answer");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn answers(&self) -> bool {
        let Ok(mut s) = TcpStream::connect(("127.0.0.1", self.port)) else {
            return false;
        };
        if self.tls.is_some() {
            // Listening is all a plain socket can tell of a TLS port.
            return true;
        }
        let _ = s.set_read_timeout(Some(Duration::from_secs(1)));
        let mut buf = [0u8; 7];
        // Without a password, a server that wants one still answers: NOAUTH.
        s.write_all(b"PING\r\n").is_ok()
            && s.read_exact(&mut buf).is_ok()
            && (&buf == b"+PONG\r\n" || &buf == b"-NOAUTH")
    }

    fn url(&self) -> String {
        let scheme = if self.tls.is_some() {
            "rediss"
        } else {
            "redis"
        };
        format!("{scheme}://127.0.0.1:{}", self.port)
    }

    /// SIGTERM (redis writes its append-only file and exits), and waits.
    fn stop(&mut self) {
        if let Some(mut c) = self.child.take() {
            send_signal(c.id(), "-TERM");
            c.wait().expect("redis-server exits");
        }
    }

    fn restart(&mut self) {
        self.stop();
        self.run();
    }

    /// SIGKILL, its data removed, and after `away` a new, empty redis-server on the same port:
    /// a store that restarted without persistence.
    fn kill_and_start_empty(&mut self, away: Duration) {
        if let Some(mut c) = self.child.take() {
            c.kill().expect("SIGKILL");
            c.wait().expect("redis-server is gone");
        }
        let _ = std::fs::remove_dir_all(&self.dir);
        std::fs::create_dir_all(&self.dir).expect("data directory");
        std::thread::sleep(away);
        self.run();
    }
}

impl Drop for Redis {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A certificate authority of the test's own and what it issued, as PEM files in a directory
/// of their own: `ca.pem`, `server.pem`/`server.key` (for 127.0.0.1 and localhost),
/// `client.pem`/`client.key`, and `stranger-ca.pem`, an authority that issued neither.
struct Pki {
    dir: PathBuf,
}

impl Pki {
    fn new() -> Self {
        use rcgen::{
            BasicConstraints, CertificateParams, CertifiedIssuer, DistinguishedName, DnType, IsCa,
            KeyPair,
        };
        let dir = std::env::temp_dir().join(format!(
            "lumberjack-pki-{}-{}",
            std::process::id(),
            free_port()
        ));
        std::fs::create_dir_all(&dir).expect("pki directory");
        // Distinct names: OpenSSL (redis's side) takes a certificate whose subject is its
        // issuer's for a self-signed one.
        let named = |names: Vec<&str>, common_name: &str| {
            let names: Vec<String> = names.into_iter().map(String::from).collect();
            let mut params = CertificateParams::new(names).expect("params");
            params.distinguished_name = DistinguishedName::new();
            params
                .distinguished_name
                .push(DnType::CommonName, common_name);
            params
        };
        let authority = |common_name: &str| {
            let mut params = named(vec![], common_name);
            params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
            CertifiedIssuer::self_signed(params, KeyPair::generate().expect("CA key"))
                .expect("CA certificate")
        };
        let ca = authority("lumberjack test CA");
        let pki = Self { dir };
        pki.write("ca.pem", &ca.pem());
        pki.write("stranger-ca.pem", &authority("a stranger CA").pem());
        for (name, names) in [
            ("server", vec!["127.0.0.1", "localhost"]),
            ("client", vec![]),
        ] {
            let key = KeyPair::generate().expect("key");
            let cert = named(names, name)
                .signed_by(&key, &ca)
                .expect("certificate");
            pki.write(&format!("{name}.pem"), &cert.pem());
            pki.write(&format!("{name}.key"), &key.serialize_pem());
        }
        pki
    }

    fn write(&self, name: &str, pem: &str) {
        std::fs::write(self.file(name), pem).expect("PEM file");
    }

    fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

impl Drop for Pki {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// One `lumberjack serve` process, its log in a file of its own.
struct Replica {
    served: Served,
    base: String,
    log: PathBuf,
}

impl Replica {
    fn start(store_url: &str, name: &str) -> Self {
        Self::start_with(store_url, name, &[])
    }

    /// [`Replica::start`] with more environment (`LUMBERJACK_EVENT_STORE_CA_FILE`, ...).
    fn start_with(store_url: &str, name: &str, env: &[(&str, PathBuf)]) -> Self {
        let log = std::env::temp_dir().join(format!(
            "lumberjack-replica-{}-{name}-{}.log",
            std::process::id(),
            free_port()
        ));
        let served = serve(
            Command::new(bin())
                .args(["serve", "--listen", "127.0.0.1:0", "--workers", "1"])
                .args(["--max-concurrent-solves", "4", "--retain-s", "120"])
                .env("LUMBERJACK_EVENT_STORE", store_url)
                .envs(env.iter().map(|(k, v)| (k, v)))
                .env("RUST_LOG", "info")
                .stderr(std::fs::File::create(&log).expect("log file")),
        );
        let base = served.base.clone();
        Self { served, base, log }
    }

    fn url(&self, path: &str) -> String {
        self.served.url(path)
    }

    fn pid(&self) -> u32 {
        self.served.pid()
    }

    async fn ready(&self, client: &reqwest::Client) -> bool {
        client
            .get(self.url("/readyz"))
            .send()
            .await
            .is_ok_and(|r| r.status() == 200)
    }
}

impl Drop for Replica {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.log);
    }
}

/// Three replicas on one store, each ready.
async fn three(redis: &Redis, client: &reqwest::Client) -> [Replica; 3] {
    let rs = ["a", "b", "c"].map(|n| Replica::start(&redis.url(), n));
    for r in &rs {
        let ready = wait_for(PATIENCE, || r.ready(client)).await;
        assert!(ready.is_some(), "{} never ready (log {:?})", r.base, r.log);
    }
    rs
}

/// The paper's 20-aircraft Roundabout (seed 3) as a request, from the CLI.
fn roundabout_20(deadline_s: f64) -> Value {
    let out = Command::new(bin())
        .args(["scenario", "roundabout", "--aircraft", "20", "--seed", "3"])
        .output()
        .expect("scenario runs");
    assert!(out.status.success());
    let mut v: Value = serde_json::from_slice(&out.stdout).expect("a request document");
    v["deadline_s"] = deadline_s.into();
    v
}

type Events = std::pin::Pin<
    Box<
        dyn Stream<
                Item = Result<
                    eventsource_stream::Event,
                    eventsource_stream::EventStreamError<reqwest::Error>,
                >,
            > + Send,
    >,
>;

fn events_of(resp: reqwest::Response) -> Events {
    assert_eq!(resp.status(), 200, "an event stream");
    Box::pin(resp.bytes_stream().eventsource())
}

/// The next event, within [`PATIENCE`]; None at the end of the stream.
async fn next_event(stream: &mut Events) -> Option<Received> {
    let ev = tokio::time::timeout(PATIENCE, stream.next())
        .await
        .expect("an event within the patience")?
        .expect("a valid event");
    Some(Received {
        event: ev.event,
        id: ev.id,
        data: serde_json::from_str(&ev.data).expect("JSON data"),
        at: Instant::now(),
    })
}

/// Events until the stream ends (after `done`).
async fn rest_of(stream: &mut Events) -> Vec<Received> {
    let mut out = Vec::new();
    while let Some(e) = next_event(stream).await {
        out.push(e);
    }
    out
}

async fn post_stream(client: &reqwest::Client, r: &Replica, body: &Value) -> reqwest::Response {
    client
        .post(r.url("/v1/conflicts"))
        .header("accept", "text/event-stream")
        .json(body)
        .send()
        .await
        .expect("post")
}

async fn post_id(client: &reqwest::Client, r: &Replica, body: &Value) -> String {
    let resp = client
        .post(r.url("/v1/conflicts"))
        .json(body)
        .send()
        .await
        .expect("post");
    assert_eq!(resp.status(), 201);
    let v: Value = resp.json().await.expect("json");
    v["id"].as_str().expect("id").to_string()
}

async fn events_from(
    client: &reqwest::Client,
    r: &Replica,
    id: &str,
    after: Option<u64>,
) -> Events {
    let mut req = client.get(r.url(&format!("/v1/conflicts/{id}/events")));
    if let Some(n) = after {
        req = req.header("last-event-id", n.to_string());
    }
    events_of(req.send().await.expect("get events"))
}

fn seq(e: &Received) -> u64 {
    e.data["seq"].as_u64().expect("seq")
}

fn fuel(e: &Received) -> f64 {
    e.data["extra_fuel_kg"].as_f64().expect("extra fuel")
}

fn done_of(events: &[Received]) -> &Value {
    let last = events.last().expect("some events");
    assert_eq!(last.event, "done", "the stream ends with done: {events:?}");
    &last.data
}

fn advisories(events: &[Received]) -> Vec<&Received> {
    events.iter().filter(|e| e.event == "advisory").collect()
}

/// Every advisory after `after` up to the end, each once, in order: what a `Last-Event-ID`
/// replay must give.
async fn replay(client: &reqwest::Client, r: &Replica, id: &str, after: u64) -> Vec<Received> {
    let mut s = events_from(client, r, id, Some(after)).await;
    let events = rest_of(&mut s).await;
    let seqs: Vec<u64> = advisories(&events).iter().map(|e| seq(e)).collect();
    let last = done_of(&events)["advisories"].as_u64().expect("count");
    assert_eq!(
        seqs,
        ((after + 1)..=last).collect::<Vec<_>>(),
        "replay after {after} from {}",
        r.base
    );
    events
}

macro_rules! need_redis {
    () => {
        match Redis::start() {
            Some(r) => r,
            None => return,
        }
    };
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_solve_posted_to_one_replica_is_read_from_the_others() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let [a, b, c] = three(&redis, &client).await;
    let body = example("roundabout", 3.0);
    let id = post_id(&client, &a, &body).await;
    let (mut from_b, mut from_c) = tokio::join!(
        events_from(&client, &b, &id, Some(0)),
        events_from(&client, &c, &id, Some(0))
    );
    let (on_b, on_c) = tokio::join!(rest_of(&mut from_b), rest_of(&mut from_c));
    let done = done_of(&on_b);
    assert_eq!(done, done_of(&on_c));
    assert!(["deadline", "exhausted"].contains(&done["reason"].as_str().unwrap_or("")));
    let n = done["advisories"].as_u64().expect("count");
    assert!(n >= 1);
    // The whole log, replayed from either, numbered from 1 without a gap, the same on both.
    let (all_b, all_c) = tokio::join!(replay(&client, &b, &id, 0), replay(&client, &c, &id, 0));
    let stored: Vec<&Value> = advisories(&all_b).iter().map(|e| &e.data).collect();
    assert!(
        stored
            == advisories(&all_c)
                .iter()
                .map(|e| &e.data)
                .collect::<Vec<_>>(),
        "B and C replay the same advisories"
    );
    // What each live stream showed is the log's, in order (live, a stream sends the newest
    // of the advisories it has not sent yet: api/openapi.yaml).
    for live in [&on_b, &on_c] {
        let seqs: Vec<u64> = advisories(live).iter().map(|e| seq(e)).collect();
        assert!(seqs.windows(2).all(|w| w[0] < w[1]), "{seqs:?}");
        assert_eq!(seqs.last().copied(), Some(n), "the best comes last");
        for e in advisories(live) {
            assert!(
                stored[(seq(e) - 1) as usize] == &e.data,
                "advisory {}",
                seq(e)
            );
        }
    }
    let best = *stored.last().expect("one");
    assert_separated(&body, best);
    // The state reads the same everywhere.
    for r in [&a, &b, &c] {
        let state: Value = client
            .get(r.url(&format!("/v1/conflicts/{id}")))
            .send()
            .await
            .expect("get")
            .json()
            .await
            .expect("json");
        assert_eq!(state["state"], "done", "{}", r.base);
        assert_eq!(state["advisories"], n, "{}", r.base);
        assert!(&state["best"] == best, "the best on {}", r.base);
    }
    let unknown = client
        .get(c.url("/v1/conflicts/0123456789abcdef0123456789abcdef"))
        .send()
        .await
        .expect("get");
    assert_eq!(unknown.status(), 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_solve_survives_the_sigkill_of_its_replica() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let [mut a, b, c] = three(&redis, &client).await;
    let deadline_s = 12.0;
    let body = roundabout_20(deadline_s);
    let t0 = Instant::now();
    let resp = post_stream(&client, &a, &body).await;
    let location = resp.headers()["location"]
        .to_str()
        .expect("ascii")
        .to_string();
    let id = location.rsplit('/').next().expect("id").to_string();
    let mut on_a = events_of(resp);
    let mut seen = Vec::new();
    while advisories(&seen).len() < 2 {
        seen.push(next_event(&mut on_a).await.expect("A streams"));
    }
    // Mid-solve: 2 advisories out of the dozens of this 12 s solve.
    a.served.child.kill().expect("SIGKILL");
    a.served.child.wait().expect("A is gone");
    drop(on_a);
    // A flagged best effort may come first (the first rung of this ladder has no separated
    // set) and cost less than the first separated plan: the rule is among separated ones.
    let separated = |e: &&Received| e.data["separated"] != false;
    let from_a = advisories(&seen)
        .iter()
        .map(|e| (seq(e), fuel(e), separated(e)))
        .collect::<Vec<_>>();
    let (last_seq, best_on_a, _) = *from_a.last().expect("two");

    let mut on_b = events_from(&client, &b, &id, Some(last_seq)).await;
    let rest = rest_of(&mut on_b).await;
    let done = done_of(&rest);
    let after = advisories(&rest);
    let seqs: Vec<u64> = after.iter().map(|e| seq(e)).collect();
    // Live, a stream sends the newest of the advisories it has not sent yet (api/openapi.yaml);
    // the replays below show that the log itself has every one, without a gap.
    assert!(
        seqs.first().is_some_and(|&s| s > last_seq),
        "B goes on after {last_seq}: {seqs:?}"
    );
    assert!(
        seqs.windows(2).all(|w| w[0] < w[1]),
        "no duplicate: {seqs:?}"
    );
    assert_eq!(seqs.last().copied(), done["advisories"].as_u64());
    let fuels: Vec<f64> = from_a
        .iter()
        .filter(|x| x.2)
        .map(|x| x.1)
        .chain(after.iter().filter(|e| separated(e)).map(|e| fuel(e)))
        .collect();
    assert!(
        fuels.windows(2).all(|w| w[1] <= w[0]),
        "the best never rises among separated advisories: {fuels:?}"
    );
    assert!(
        after.iter().any(|e| fuel(e) < best_on_a),
        "improvements continue after the takeover: {fuels:?}"
    );
    assert!(
        ["deadline", "exhausted"].contains(&done["reason"].as_str().unwrap_or("")),
        "{done}"
    );
    let deadline = Duration::from_secs_f64(deadline_s);
    let elapsed = Duration::from_millis(done["elapsed_ms"].as_u64().expect("ms"));
    assert!(elapsed <= deadline + slack(), "done at {elapsed:?}");
    assert!(t0.elapsed() <= deadline + slack());
    for e in &after {
        assert_separated(&body, &e.data);
    }
    // The whole log, from either survivor, has no gap and no duplicate, and holds what the
    // client saw on A as it was sent.
    let all = replay(&client, &c, &id, 0).await;
    for e in advisories(&seen) {
        let stored = advisories(&all)
            .into_iter()
            .find(|s| seq(s) == seq(e))
            .expect("every advisory sent by A is stored");
        assert!(stored.data == e.data, "advisory {} as sent", seq(e));
    }
    replay(&client, &b, &id, last_seq).await;
    let logs = std::fs::read_to_string(&b.log).unwrap_or_default()
        + &std::fs::read_to_string(&c.log).unwrap_or_default();
    assert!(logs.contains("solve taken over"), "B or C took it over");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_delete_on_one_replica_cancels_the_solve_on_another() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let [_a, b, c] = three(&redis, &client).await;
    let id = post_id(&client, &b, &roundabout_20(15.0)).await;
    let mut on_b = events_from(&client, &b, &id, None).await;
    loop {
        let e = next_event(&mut on_b).await.expect("streams");
        if e.event == "advisory" {
            break;
        }
    }
    let sent = Instant::now();
    let resp = client
        .delete(c.url(&format!("/v1/conflicts/{id}")))
        .send()
        .await
        .expect("delete");
    assert_eq!(resp.status(), 204);
    let rest = rest_of(&mut on_b).await;
    let latency = sent.elapsed();
    let done = done_of(&rest);
    assert_eq!(done["reason"], "cancelled", "{done}");
    assert!(done["elapsed_ms"].as_u64().expect("ms") < 15_000);
    eprintln!("cancel across replicas: done on B {latency:?} after the DELETE on C was sent");
    // B writes its log line on its own time: poll for it (bounded), not once. The cancel
    // reaches B by the store's message, or by its lease renewal when that comes first.
    let stopped_by_b = wait_for(PATIENCE, || async {
        let log = std::fs::read_to_string(&b.log).unwrap_or_default();
        log.contains("cancelled by a delete on another replica")
            || log.contains("solve cancelled through the store")
    })
    .await;
    assert!(stopped_by_b.is_some(), "B stopped it");
    // The state agrees on C, which never ran it.
    let state: Value = client
        .get(c.url(&format!("/v1/conflicts/{id}")))
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    assert_eq!(state["done"]["reason"], "cancelled");
}

/// `text` without its terminal colour codes (`ESC [ ... m`).
fn without_colours(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(ch) = chars.next() {
        if ch == '\u{1b}' {
            chars.by_ref().find(|&c| c == 'm');
        } else {
            out.push(ch);
        }
    }
    out
}

/// The id at the end of a `Location`.
fn id_of(resp: &reqwest::Response) -> String {
    let location = resp.headers()["location"].to_str().expect("location");
    location.trim_start_matches("/v1/conflicts/").to_string()
}

/// Re-planning across replicas (issue 12): a request on B superseding a solve that A runs
/// ends the old stream on A, and on C (a mirror), with `done` reason `superseded` naming the
/// new id; `GET` on every replica shows `superseded_by`; B carried over the plan A streamed,
/// read from the store.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_supersede_on_another_replica_ends_the_old_stream_and_carries_its_plan() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let [a, b, c] = three(&redis, &client).await;
    let old_deadline_s = 15.0;
    let resp = post_stream(&client, &a, &example("crossing", old_deadline_s)).await;
    let old_id = id_of(&resp);
    let mut on_a = events_of(resp);
    let mut seen_on_a = Vec::new();
    // A client sees an advisory only once the store holds it (and its plan).
    while !seen_on_a.iter().any(|e: &Received| e.event == "advisory") {
        seen_on_a.push(next_event(&mut on_a).await.expect("streams"));
    }
    let mut on_c = events_from(&client, &c, &old_id, Some(0)).await;
    let mut new_body = example("crossing", 2.0);
    new_body["supersedes"] = old_id.clone().into();
    let resp = post_stream(&client, &b, &new_body).await;
    let new_id = id_of(&resp);
    let new_events = rest_of(&mut events_of(resp)).await;
    let (rest_a, rest_c) = tokio::join!(rest_of(&mut on_a), rest_of(&mut on_c));
    seen_on_a.extend(rest_a);
    for (replica, events) in [("A (owner)", &seen_on_a), ("C (mirror)", &rest_c)] {
        let done = done_of(events);
        assert_eq!(done["reason"], "superseded", "on {replica}: {done}");
        assert_eq!(done["superseded_by"], new_id.as_str(), "on {replica}");
        assert!(
            done["elapsed_ms"].as_u64().expect("ms") < 15_000,
            "before its deadline"
        );
    }
    for r in [&a, &b, &c] {
        let state: Value = client
            .get(r.url(&format!("/v1/conflicts/{old_id}")))
            .send()
            .await
            .expect("get")
            .json()
            .await
            .expect("json");
        assert_eq!(state["superseded_by"], new_id.as_str(), "on {}", r.base);
        assert_eq!(state["done"]["reason"], "superseded", "on {}", r.base);
    }
    // B read the old plan (every aircraft's orders) from the store.
    let log = without_colours(&std::fs::read_to_string(&b.log).unwrap_or_default());
    let read = log
        .lines()
        .find(|l| l.contains("superseded plan read from the event store") && l.contains(&old_id));
    assert!(
        read.is_some_and(|l| l.contains("aircraft=2")),
        "B's log {:?}: {read:?}",
        b.log
    );
    let new_done = done_of(&new_events);
    assert!(["deadline", "exhausted"].contains(&new_done["reason"].as_str().unwrap_or("")));
    let first = advisories(&new_events)[0];
    assert_separated(&new_body, &first.data);
    let old_best = advisories(&seen_on_a).last().map(|e| fuel(e)).expect("one");
    if first.data["solver"] == "carried_over" {
        assert!(
            fuel(first) <= old_best,
            "carried over more than the old best"
        );
    }
    eprintln!(
        "supersede across replicas: the new solve starts with {} ({} kg; the old best {old_best} kg)",
        first.data["solver"],
        fuel(first)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_store_outage_holds_streams_and_refuses_new_solves_until_it_is_back() {
    let _solves = solves().await;
    let mut redis = need_redis!();
    let client = reqwest::Client::new();
    let [a, b, _c] = three(&redis, &client).await;
    let body = roundabout_20(8.0);
    let resp = post_stream(&client, &a, &body).await;
    let location = resp.headers()["location"]
        .to_str()
        .expect("ascii")
        .to_string();
    let mut on_a = events_of(resp);
    let mut seen = Vec::new();
    while advisories(&seen).is_empty() {
        seen.push(next_event(&mut on_a).await.expect("A streams"));
    }
    redis.stop();
    // Not ready, and new solves refused with Retry-After, while the store is away.
    let unready = wait_for(PATIENCE, || async {
        client
            .get(a.url("/readyz"))
            .send()
            .await
            .is_ok_and(|r| r.status() == 503)
    })
    .await;
    assert!(unready.is_some(), "A says it is not ready");
    let refused = client
        .post(a.url("/v1/conflicts"))
        .json(&example("crossing", 2.0))
        .send()
        .await
        .expect("post");
    assert_eq!(refused.status(), 503);
    assert!(refused.headers().contains_key("retry-after"));
    let problem: Value = refused.json().await.expect("problem");
    assert!(problem["detail"]
        .as_str()
        .unwrap_or("")
        .contains("event store"));
    // The stream A owns goes on from memory within its lease (nobody can have taken the
    // solve over by then), then waits for the store (issue 22: past its lease an owner shows
    // nothing the store has not confirmed); the store is back 3 s later, with its data.
    let away = Instant::now();
    let rest = read_all(on_a);
    tokio::time::sleep(Duration::from_secs(3).saturating_sub(away.elapsed())).await;
    redis.restart();
    seen.extend(rest.await.expect("A's reader"));
    let done = done_of(&seen).clone();
    assert!(["deadline", "exhausted"].contains(&done["reason"].as_str().unwrap_or("")));
    let seqs: Vec<u64> = advisories(&seen).iter().map(|e| seq(e)).collect();
    assert!(seqs.windows(2).all(|w| w[0] < w[1]), "{seqs:?}");
    assert!(seqs.len() >= 2, "advisories kept coming: {seqs:?}");

    let ready = wait_for(PATIENCE, || a.ready(&client)).await;
    assert!(ready.is_some(), "A is ready again");
    assert!(wait_for(PATIENCE, || b.ready(&client)).await.is_some());
    // Nothing A sent was lost: once back, the store has all of it, and B serves it.
    let id = location.rsplit('/').next().expect("id");
    let stored = wait_for(PATIENCE, || async {
        let Ok(r) = client.get(b.url(&location)).send().await else {
            return false;
        };
        let v: Value = r.json().await.unwrap_or_default();
        v["state"] == "done" && v["advisories"] == done["advisories"]
    })
    .await;
    assert!(stored.is_some(), "the store caught up with what A sent");
    let all = replay(&client, &b, id, 0).await;
    for e in advisories(&seen) {
        let kept = advisories(&all).into_iter().find(|s| seq(s) == seq(e));
        assert!(
            kept.map(|k| &k.data) == Some(&e.data),
            "advisory {}",
            seq(e)
        );
    }
    // And new solves are taken again.
    let again = client
        .post(b.url("/v1/conflicts"))
        .json(&example("crossing", 1.0))
        .send()
        .await
        .expect("post");
    assert_eq!(again.status(), 201);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_hands_a_running_solve_over_and_its_stream_goes_on() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let [mut a, b, c] = three(&redis, &client).await;
    let body = roundabout_20(8.0);
    let mut on_a = events_of(post_stream(&client, &a, &body).await);
    let mut seen = Vec::new();
    while advisories(&seen).len() < 2 {
        seen.push(next_event(&mut on_a).await.expect("A streams"));
    }
    let best_before = fuel(advisories(&seen).last().expect("two"));
    send_signal(a.pid(), "-TERM");
    seen.extend(rest_of(&mut on_a).await);
    let done = done_of(&seen);
    assert!(
        ["deadline", "exhausted"].contains(&done["reason"].as_str().unwrap_or("")),
        "not cut short: {done}"
    );
    let adv = advisories(&seen);
    let seqs: Vec<u64> = adv.iter().map(|e| seq(e)).collect();
    assert!(seqs.windows(2).all(|w| w[0] < w[1]), "{seqs:?}");
    assert!(
        adv.iter().any(|e| fuel(e) < best_before),
        "improved after the hand-over"
    );
    let exited = wait_for(PATIENCE, || {
        let gone = a.served.child.try_wait().is_ok_and(|s| s.is_some());
        async move { gone }
    })
    .await;
    assert!(exited.is_some(), "A exits once its streams are over");
    let logs = std::fs::read_to_string(&a.log).unwrap_or_default();
    assert!(logs.contains("solve handed over"), "{logs}");
    let others = std::fs::read_to_string(&b.log).unwrap_or_default()
        + &std::fs::read_to_string(&c.log).unwrap_or_default();
    assert!(others.contains("solve taken over"));
}

/// What one solve of the load test saw.
#[derive(Debug, Default)]
struct Outcome {
    status: u16,
    first_advisory_ms: Option<f64>,
    /// `done` as the client saw it, minus the deadline counted from before the POST.
    overrun_ms: Option<f64>,
    reason: String,
    /// Advisories the live stream showed that the store's replay lacks or holds otherwise,
    /// plus gaps in the replay's numbering.
    lost: usize,
    error_events: usize,
}

fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((p / 100.0) * (v.len() - 1) as f64).round() as usize;
    v[k.min(v.len() - 1)]
}

/// One solve: POST a stream to `to`, read it to `done`, then compare with the store's
/// replay from `check`.
async fn one_solve(client: reqwest::Client, to: String, check: String, body: Value) -> Outcome {
    let deadline_ms = body["deadline_s"].as_f64().unwrap_or(3.0) * 1000.0;
    let t0 = Instant::now();
    let resp = client
        .post(format!("{to}/v1/conflicts"))
        .header("accept", "text/event-stream")
        .json(&body)
        .send()
        .await
        .expect("post");
    let mut out = Outcome {
        status: resp.status().as_u16(),
        ..Outcome::default()
    };
    if out.status != 200 {
        return out;
    }
    let location = resp.headers()["location"]
        .to_str()
        .expect("ascii")
        .to_string();
    let live = rest_of(&mut events_of(resp)).await;
    let ms = |e: &Received| e.at.duration_since(t0).as_secs_f64() * 1000.0;
    out.first_advisory_ms = live.iter().find(|e| e.event == "advisory").map(ms);
    out.error_events = live.iter().filter(|e| e.event == "error").count();
    if let Some(done) = live.last().filter(|e| e.event == "done") {
        out.reason = done.data["reason"].as_str().unwrap_or("").to_string();
        if out.reason == "deadline" {
            out.overrun_ms = Some(ms(done) - deadline_ms);
        }
    }
    let replayed = client
        .get(format!("{check}{location}/events"))
        .header("last-event-id", "0")
        .send()
        .await
        .expect("replay");
    let stored = rest_of(&mut events_of(replayed)).await;
    let stored_adv = advisories(&stored);
    let gaps = stored_adv
        .iter()
        .enumerate()
        .filter(|(k, e)| seq(e) != *k as u64 + 1)
        .count();
    let missing = advisories(&live)
        .iter()
        .filter(|e| {
            stored_adv
                .get((seq(e) as usize).wrapping_sub(1))
                .is_none_or(|s| s.data != e.data)
        })
        .count();
    out.lost = gaps + missing;
    if out.lost > 0 {
        let live_seqs: Vec<u64> = advisories(&live).iter().map(|e| seq(e)).collect();
        let stored_seqs: Vec<u64> = stored_adv.iter().map(|e| seq(e)).collect();
        eprintln!("{location}: live {live_seqs:?}, replayed from {check} {stored_seqs:?}");
    }
    out
}

/// The bounded load test through three replicas: `LUMBERJACK_STORE_LOAD_SOLVES` (100)
/// solves of the built-in examples (3 s deadlines) started at an even pace over
/// `LUMBERJACK_STORE_LOAD_SECONDS` (60), each POSTed to the next replica in turn and, once
/// done, replayed from another replica and compared with what its client saw live. Only
/// 127.0.0.1; ends by itself. Run by `scripts/store.sh load`; the figures are in
/// docs/reliability.md.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_load_through_three_replicas() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let replicas = three(&redis, &client).await;
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let solves = env("LUMBERJACK_STORE_LOAD_SOLVES", 100) as usize;
    let seconds = env("LUMBERJACK_STORE_LOAD_SECONDS", 60);
    let pace = Duration::from_secs(seconds) / solves.max(1) as u32;
    let names = ["crossing", "roundabout", "head-on", "overtake"];
    let started = Instant::now();
    let mut tasks = Vec::new();
    for k in 0..solves {
        tokio::time::sleep_until(tokio::time::Instant::from_std(started + pace * k as u32)).await;
        let to = replicas[k % 3].base.clone();
        let check = replicas[(k + 1) % 3].base.clone();
        let body = example(names[k % names.len()], 3.0);
        tasks.push(tokio::spawn(one_solve(client.clone(), to, check, body)));
    }
    let mut outcomes = Vec::new();
    for t in tasks {
        outcomes.push(
            tokio::time::timeout(PATIENCE, t)
                .await
                .expect("in time")
                .expect("no panic"),
        );
    }
    let admitted: Vec<&Outcome> = outcomes.iter().filter(|o| o.status == 200).collect();
    let refused = outcomes.iter().filter(|o| o.status == 503).count();
    let first: Vec<f64> = admitted
        .iter()
        .filter_map(|o| o.first_advisory_ms)
        .collect();
    let overrun: Vec<f64> = admitted.iter().filter_map(|o| o.overrun_ms).collect();
    let lost: usize = admitted.iter().map(|o| o.lost).sum();
    let mut reasons = std::collections::BTreeMap::new();
    for o in &admitted {
        *reasons.entry(o.reason.as_str()).or_insert(0) += 1;
    }
    eprintln!(
        "load through 3 replicas: {solves} solves over {seconds} s ({:.1} s): admitted {}, refused {refused}, reasons {reasons:?}",
        started.elapsed().as_secs_f64(),
        admitted.len()
    );
    eprintln!(
        "first advisory (client, from before the POST): p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        percentile(&first, 50.0),
        percentile(&first, 99.0),
        percentile(&first, 100.0)
    );
    eprintln!(
        "deadline overrun (done seen by the client minus the deadline, {} deadline-bound): p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        overrun.len(),
        percentile(&overrun, 50.0),
        percentile(&overrun, 99.0),
        percentile(&overrun, 100.0)
    );
    eprintln!("events lost: {lost}");
    if lost > 0 {
        for r in &replicas {
            let log = std::fs::read_to_string(&r.log).unwrap_or_default();
            for line in log
                .lines()
                .filter(|l| l.contains("WARN") || l.contains("ERROR"))
            {
                eprintln!("{}: {line}", r.base);
            }
        }
    }
    assert!(
        outcomes.iter().all(|o| [200, 503].contains(&o.status)),
        "only streams and refusals"
    );
    assert_eq!(
        lost, 0,
        "every advisory a client saw is in the store, in order"
    );
    assert!(admitted
        .iter()
        .all(|o| !o.reason.is_empty() && o.error_events == 0));
    assert_eq!(
        first.len(),
        admitted.len(),
        "every admitted solve sent an advisory"
    );
}

/// Reads `stream` to its end in a task of its own (so that several replicas are read at once).
fn read_all(mut stream: Events) -> tokio::task::JoinHandle<Vec<Received>> {
    tokio::spawn(async move { rest_of(&mut stream).await })
}

/// What fencing promises every reader (issue 22): one history. On each stream: advisory ids
/// strictly increasing, one event per id, extra fuel never rising among separated advisories,
/// exactly one `done`, last; across streams and the store's replay: one advisory per seq.
fn assert_one_history(streams: &[(&str, &[Received])], stored: &[Received]) {
    let mut by_seq: std::collections::HashMap<u64, &Value> = advisories(stored)
        .iter()
        .map(|e| (seq(e), &e.data))
        .collect();
    for (name, events) in streams {
        let dones = events.iter().filter(|e| e.event == "done").count();
        assert_eq!(dones, 1, "one done on {name}: {events:?}");
        done_of(events);
        let adv = advisories(events);
        let ids: Vec<u64> = adv
            .iter()
            .map(|e| e.id.parse().expect("numeric id"))
            .collect();
        assert!(
            ids.windows(2).all(|w| w[0] < w[1]),
            "ids on {name}: {ids:?}"
        );
        assert!(
            adv.iter().all(|e| e.id == seq(e).to_string()),
            "id is seq on {name}"
        );
        let fuels: Vec<f64> = adv
            .iter()
            .filter(|e| e.data["separated"] != false)
            .map(|e| fuel(e))
            .collect();
        assert!(
            fuels.windows(2).all(|w| w[1] <= w[0]),
            "cost never rises on {name}: {fuels:?}"
        );
        for e in adv {
            let one = by_seq.entry(seq(e)).or_insert(&e.data);
            assert!(
                *one == &e.data,
                "advisory {} on {name} is the one of the other streams and the store",
                seq(e)
            );
        }
    }
}

/// The three readers of a solve run on A: A's POST stream, B's and C's `GET` streams from
/// the first advisory, the first two advisories read on A before returning.
async fn readers_on_every_replica(
    client: &reqwest::Client,
    [a, b, c]: [&Replica; 3],
    body: &Value,
) -> (String, Vec<Received>, Events, Events, Events) {
    let resp = post_stream(client, a, body).await;
    let id = id_of(&resp);
    let mut on_a = events_of(resp);
    let mut seen = Vec::new();
    while advisories(&seen).len() < 2 {
        seen.push(next_event(&mut on_a).await.expect("A streams"));
    }
    let (on_b, on_c) = tokio::join!(
        events_from(client, b, &id, Some(0)),
        events_from(client, c, &id, Some(0))
    );
    (id, seen, on_a, on_b, on_c)
}

/// Issue 22's reproduced outage: a store killed mid-solve and back empty 3 s later. Before,
/// B's reader stalled for ever with no `done` and the store stayed empty (C then served
/// nothing); now the owner writes its log back, and every replica serves one history to its
/// end, as does a reader arriving afterwards.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_store_restarted_empty_mid_solve_gets_the_log_back_and_every_reader_its_done() {
    let _solves = solves().await;
    let mut redis = need_redis!();
    let client = reqwest::Client::new();
    let [a, b, c] = three(&redis, &client).await;
    let deadline_s = 12.0;
    let body = roundabout_20(deadline_s);
    let t0 = Instant::now();
    let (id, mut seen_a, on_a, on_b, on_c) =
        readers_on_every_replica(&client, [&a, &b, &c], &body).await;
    let (rest_a, on_b, on_c) = (read_all(on_a), read_all(on_b), read_all(on_c));
    redis.kill_and_start_empty(Duration::from_secs(3));
    seen_a.extend(rest_a.await.expect("A's reader"));
    let on_b = on_b.await.expect("B's reader");
    let on_c = on_c.await.expect("C's reader");
    for events in [&seen_a, &on_b, &on_c] {
        let done = done_of(events);
        assert!(
            ["deadline", "exhausted"].contains(&done["reason"].as_str().unwrap_or("")),
            "{done}"
        );
        assert!(!events.iter().any(|e| e.event == "error"), "{events:?}");
    }
    let stored = replay(&client, &c, &id, 0).await;
    assert_one_history(&[("A", &seen_a), ("B", &on_b), ("C", &on_c)], &stored);
    assert_eq!(done_of(&stored), done_of(&seen_a), "C replays A's done");
    let elapsed = t0.elapsed();
    assert!(
        elapsed <= Duration::from_secs_f64(deadline_s) + Duration::from_secs(3) + slack() * 3,
        "every stream over in {elapsed:?}"
    );
    let logs = std::fs::read_to_string(&a.log).unwrap_or_default();
    assert!(logs.contains("writing it back"), "A wrote its log back");
    eprintln!(
        "store restarted empty: {} advisories, every stream done {:.1} s after the POST",
        advisories(&stored).len(),
        elapsed.as_secs_f64()
    );
}

/// An owner frozen (SIGSTOP) past its lease: another replica takes the solve over and ends
/// it; thawed, the old owner finds the lease free (the solve is done), and the epoch its
/// claim got refuses every append it tries: its reader gets the successor's history, not
/// its own.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_owner_frozen_past_its_lease_writes_nothing_and_its_readers_follow_the_successor() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let [a, b, c] = three(&redis, &client).await;
    let deadline_s = 8.0;
    let body = roundabout_20(deadline_s);
    let (id, mut seen_a, on_a, on_b, on_c) =
        readers_on_every_replica(&client, [&a, &b, &c], &body).await;
    send_signal(a.pid(), "-STOP");
    let rest_a = read_all(on_a);
    let (on_b, on_c) = (read_all(on_b), read_all(on_c));
    let on_b = on_b.await.expect("B's reader");
    let on_c = on_c.await.expect("C's reader");
    // The successor's done is in the store, its lease gone: thaw A now.
    send_signal(a.pid(), "-CONT");
    seen_a.extend(
        tokio::time::timeout(PATIENCE, rest_a)
            .await
            .expect("A's reader ends")
            .expect("A's reader"),
    );
    let stored = replay(&client, &b, &id, 0).await;
    assert_one_history(&[("A", &seen_a), ("B", &on_b), ("C", &on_c)], &stored);
    for events in [&seen_a, &on_b, &on_c] {
        assert_eq!(done_of(events), done_of(&stored), "{events:?}");
    }
    let stored_after = replay(&client, &c, &id, 0).await;
    assert_eq!(
        advisories(&stored_after).len(),
        advisories(&stored).len(),
        "the thawed owner appended nothing"
    );
    let logs = std::fs::read_to_string(&a.log).unwrap_or_default();
    assert!(
        logs.contains("lease taken by another replica"),
        "A was refused"
    );
    let others = std::fs::read_to_string(&b.log).unwrap_or_default()
        + &std::fs::read_to_string(&c.log).unwrap_or_default();
    assert!(others.contains("solve taken over"));
}

/// The fence itself, on the store's scripts: an owner frozen past its lease, whose successor
/// has finished (so that the lease is free again), appends nothing under its old epoch; a
/// write-back happens only when the store lost the solve.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_append_under_a_stale_epoch_is_refused_even_with_the_lease_free() {
    let redis = need_redis!();
    let log = RedisLog::new(&EventStore::new(&redis.url(), None).expect("a redis:// URL"));
    let now_ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("after 1970")
        .as_millis() as u64;
    let meta = Meta {
        body: b"{}".to_vec(),
        arrived_unix_ms: now_ms,
        deadline_s: 30.0,
        request_id: "test".into(),
        superseded_by: None,
        state_age_s: 0.0,
        owner: None,
    };
    let (lease, keep) = (Duration::from_millis(300), Duration::from_secs(60));
    let a = Fence {
        owner: "a",
        epoch: FIRST_EPOCH,
    };
    let id = "fence";
    let registered = log
        .register(id, &a, &meta, now_ms + 30_000, lease, keep, false)
        .await;
    assert!(registered.expect("registered"));
    let ev = || Event::Progress(r#"{"phase":"started"}"#.into());
    let first = log.append(id, &a, 0, &[ev()], None, lease, keep).await;
    assert_eq!(first.expect("appended").entries, 1);
    // A freezes; its lease runs out; B claims (epoch 2) and ends the solve.
    tokio::time::sleep(lease + Duration::from_millis(200)).await;
    let epoch = log.claim(id, "b", lease).await.expect("store answers");
    assert_eq!(epoch, Some(FIRST_EPOCH + 1), "the epoch grows at the claim");
    let b = Fence {
        owner: "b",
        epoch: FIRST_EPOCH + 1,
    };
    let done = DoneDto {
        reason: DoneReason::Deadline,
        elapsed_ms: 1,
        advisories: 0,
        superseded_by: None,
    };
    let ended = log
        .append(id, &b, 1, &[ev()], Some(&done), lease, keep)
        .await;
    assert_eq!(ended.expect("appended").entries, 3);
    // A thaws: the lease is free, but its epoch is not the store's.
    let stale = log
        .append(id, &a, 1, &[ev(), ev(), ev()], None, lease, keep)
        .await;
    assert!(matches!(stale, Err(StoreError::LeaseLost)), "{stale:?}");
    let renewal = log.append(id, &a, 3, &[], None, lease, keep).await;
    assert!(matches!(renewal, Err(StoreError::LeaseLost)), "{renewal:?}");
    assert_eq!(log.read_from(id, 0).await.expect("reads").len(), 3);
    let again = log
        .register(id, &a, &meta, now_ms + 30_000, lease, keep, true)
        .await;
    assert!(
        !again.expect("answers"),
        "no write-back over a stored solve"
    );
    assert_eq!(
        log.claim(id, "c", lease).await.expect("answers"),
        None,
        "done"
    );
}

/// No reader waits for ever: the owner SIGKILLed and the store restarted empty, nobody can
/// write the solve back, and B's mirror ends its stream with an `error` saying why, then
/// `done` (reason `error`), bounded: the deadline plus the mirror's 10 s.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mirror_that_cannot_get_the_rest_ends_with_an_error_saying_why() {
    let _solves = solves().await;
    let mut redis = need_redis!();
    let client = reqwest::Client::new();
    let [mut a, b, c] = three(&redis, &client).await;
    let deadline_s = 4.0;
    let body = roundabout_20(deadline_s);
    let t0 = Instant::now();
    let (id, _seen_a, on_a, on_b, on_c) =
        readers_on_every_replica(&client, [&a, &b, &c], &body).await;
    a.served.child.kill().expect("SIGKILL");
    a.served.child.wait().expect("A is gone");
    drop(on_a);
    redis.kill_and_start_empty(Duration::from_millis(500));
    let (on_b, on_c) = (read_all(on_b), read_all(on_c));
    let on_b = on_b.await.expect("B's reader");
    let on_c = on_c.await.expect("C's reader");
    let elapsed = t0.elapsed();
    let mut message = String::new();
    for (name, events) in [("B", &on_b), ("C", &on_c)] {
        let done = done_of(events);
        assert_eq!(done["reason"], "error", "{name}: {events:?}");
        let error = events
            .iter()
            .find(|e| e.event == "error")
            .expect("an error event before done");
        message = error.data["message"].as_str().unwrap_or("").to_string();
        assert!(message.contains("lost this solve"), "{name}: {message}");
    }
    let bound = Duration::from_secs_f64(deadline_s) + Duration::from_secs(10) + slack() * 2;
    assert!(elapsed <= bound, "ended after {elapsed:?}, bound {bound:?}");
    let state: Value = client
        .get(c.url(&format!("/v1/conflicts/{id}")))
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    assert_eq!(state["state"], "done", "{state}");
    eprintln!(
        "mirror of a lost solve: error and done {:.1} s after the POST ({message})",
        elapsed.as_secs_f64()
    );
}

/// Checked wherever advice leaves (issue 22): an advisory spoiled in the store (its first
/// aircraft's first point moved 1 NM) is refused by the mirror's own check, and its
/// live reader gets a `warning` event (what was refused and why, no trajectories) in its
/// place; `GET` counts it, and the best shown is the last advisory that passed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_advisory_spoiled_in_the_store_is_a_warning_on_the_mirror() {
    let _solves = solves().await;
    let redis = need_redis!();
    let client = reqwest::Client::new();
    let [a, b, _c] = three(&redis, &client).await;
    let resp = post_stream(&client, &a, &example("crossing", 2.0)).await;
    let id = id_of(&resp);
    let on_a = rest_of(&mut events_of(resp)).await;
    done_of(&on_a);
    // A copy of A's solve under a new id, written to the store as an owner would.
    let log = RedisLog::new(&EventStore::new(&redis.url(), None).expect("a redis:// URL"));
    let meta = log.meta(&id).await.expect("answers").expect("stored");
    let mut events = Vec::new();
    let mut done = None;
    for r in log.read_from(&id, 0).await.expect("reads") {
        match r {
            Record::Event(e) => events.push(e),
            Record::Done(d) => done = Some(d),
        }
    }
    let done = done.expect("A's done");
    let last = events
        .iter()
        .rposition(|e| matches!(e, Event::Advisory(_)))
        .expect("an advisory");
    let Event::Advisory(good) = &events[last] else {
        unreachable!()
    };
    let spoiled_seq = good.seq;
    let mut json: Value = serde_json::from_str(&good.json).expect("json");
    let x = json["aircraft"][0]["trajectory"][0]["x_nm"]
        .as_f64()
        .expect("x");
    json["aircraft"][0]["trajectory"][0]["x_nm"] = (x + 1.0).into();
    let spoiled = lumberjack::service::registry::SentAdvisory {
        seq: good.seq,
        separated: good.separated,
        extra_fuel_kg: good.extra_fuel_kg,
        cost_g: good.cost_g,
        proven_optimal: good.proven_optimal,
        json: json.to_string(),
        plan: None,
    };
    events[last] = Event::Advisory(std::sync::Arc::new(spoiled));
    let copy = "0123456789abcdef0123456789abcdef";
    let fence = Fence {
        owner: "test",
        epoch: FIRST_EPOCH,
    };
    let now_ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("after 1970")
        .as_millis() as u64;
    let (lease, keep) = (Duration::from_secs(60), Duration::from_secs(120));
    let fresh = Meta {
        arrived_unix_ms: now_ms,
        ..meta
    };
    let registered = log
        .register(copy, &fence, &fresh, now_ms + 20_000, lease, keep, false)
        .await;
    assert!(registered.expect("registered"));
    // B's reader is live before the log arrives.
    let mut on_b = events_from(&client, &b, copy, None).await;
    let appended = log
        .append(copy, &fence, 0, &events, Some(&done), lease, keep)
        .await;
    appended.expect("appended");
    let seen = rest_of(&mut on_b).await;
    done_of(&seen);
    let warning = seen
        .iter()
        .find(|e| e.event == "warning")
        .unwrap_or_else(|| panic!("a warning on B: {seen:?}"));
    assert_eq!(warning.data["source"], "store", "{}", warning.data);
    assert_eq!(warning.data["seq"], spoiled_seq);
    // The motion from its first point no longer reaches its second: caught first.
    assert_eq!(warning.data["check"], "malformed", "{}", warning.data);
    let why = warning.data["message"].as_str().unwrap_or("");
    assert!(why.contains("AFR123"), "{why}");
    assert!(warning.data.get("aircraft").is_none(), "no trajectories");
    assert!(
        !advisories(&seen).iter().any(|e| seq(e) == spoiled_seq),
        "the spoiled advisory is not sent"
    );
    let state: Value = client
        .get(b.url(&format!("/v1/conflicts/{copy}")))
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    assert_eq!(state["refused_advisories"], 1, "{state}");
    let best_seq = state["best"]["seq"].as_u64().unwrap_or(0);
    assert!(
        best_seq < spoiled_seq,
        "the best shown passed the check: {state}"
    );
    // Every advisory A sent passed B's check when B mirrored it (no false refusal).
    let mirrored = replay(&client, &b, &id, 0).await;
    assert_eq!(
        advisories(&mirrored).len() as u64,
        done_of(&on_a)["advisories"].as_u64().expect("count")
    );
}

/// A store behind a Redis ACL user (the default user switched off), as a managed Redis is
/// run: with the user and its password in the URL a replica is ready and serves a solve
/// through the store; with a wrong password it is never ready, and says why.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_store_behind_an_acl_user_is_used_with_its_password_and_refused_without() {
    let _solves = solves().await;
    let Some(redis) = Redis::start_with(&[
        "--user",
        "default",
        "off",
        "--user",
        "lumberjack",
        "on",
        ">acl-pass-1",
        // Its own keys and channels only, as a least-privilege user would be given.
        "~lumberjack:*",
        "&lumberjack:*",
        "+@all",
    ]) else {
        return;
    };
    let client = reqwest::Client::new();
    let as_user = format!("redis://lumberjack:acl-pass-1@127.0.0.1:{}", redis.port);
    let a = Replica::start(&as_user, "acl");
    let ready = wait_for(PATIENCE, || a.ready(&client)).await;
    assert!(ready.is_some(), "the ACL user's replica is not ready");
    let id = post_id(&client, &a, &example("crossing", 2.0)).await;
    let events = rest_of(&mut events_from(&client, &a, &id, Some(0)).await).await;
    assert!(
        !advisories(&events).is_empty(),
        "no advisory through the store"
    );
    let wrong = format!("redis://lumberjack:wrong-pass@127.0.0.1:{}", redis.port);
    let b = Replica::start(&wrong, "acl-wrong");
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert!(!b.ready(&client).await, "ready with a wrong password");
    let log = std::fs::read_to_string(&b.log).unwrap_or_default();
    assert!(
        log.contains("WRONGPASS") || log.contains("invalid username-password"),
        "the log does not say why: {}",
        without_colours(&log)
    );
    assert!(!log.contains("wrong-pass"), "the password is in the log");
}

/// `rediss://` (issue 22): a store that speaks TLS only and asks for client certificates.
/// With its authority and a client certificate a replica is ready and serves a solve
/// through it; against the system's roots, or without a client certificate, a replica is
/// never ready and its log says why.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tls_store_is_used_with_its_authority_and_a_client_certificate_and_refused_without() {
    let _solves = solves().await;
    let pki = Pki::new();
    let files = |names: &[(&'static str, &str)]| -> Vec<(&'static str, PathBuf)> {
        names.iter().map(|(k, f)| (*k, pki.file(f))).collect()
    };
    let trusted = files(&[
        ("LUMBERJACK_EVENT_STORE_CA_FILE", "ca.pem"),
        ("LUMBERJACK_EVENT_STORE_CERT_FILE", "client.pem"),
        ("LUMBERJACK_EVENT_STORE_KEY_FILE", "client.key"),
    ]);
    let stranger = files(&[
        ("LUMBERJACK_EVENT_STORE_CA_FILE", "stranger-ca.pem"),
        ("LUMBERJACK_EVENT_STORE_CERT_FILE", "client.pem"),
        ("LUMBERJACK_EVENT_STORE_KEY_FILE", "client.key"),
    ]);
    let no_client_cert = files(&[("LUMBERJACK_EVENT_STORE_CA_FILE", "ca.pem")]);
    let Some(redis) = Redis::start_tls(pki) else {
        return;
    };
    let client = reqwest::Client::new();
    let a = Replica::start_with(&redis.url(), "tls", &trusted);
    let ready = wait_for(PATIENCE, || a.ready(&client)).await;
    assert!(
        ready.is_some(),
        "the TLS replica is not ready: {}",
        without_colours(&std::fs::read_to_string(&a.log).unwrap_or_default())
    );
    let id = post_id(&client, &a, &example("crossing", 2.0)).await;
    let events = rest_of(&mut events_from(&client, &a, &id, Some(0)).await).await;
    assert!(
        !advisories(&events).is_empty(),
        "no advisory through the TLS store"
    );
    let b = Replica::start_with(&redis.url(), "tls-stranger", &stranger);
    let c = Replica::start_with(&redis.url(), "tls-anonymous", &no_client_cert);
    let d = Replica::start_with(&redis.url(), "tls-system-roots", &[]);
    tokio::time::sleep(Duration::from_secs(3)).await;
    for (r, why) in [
        (&b, "UnknownIssuer"),
        (&c, "CertificateRequired"),
        (&d, "UnknownIssuer"),
    ] {
        assert!(!r.ready(&client).await, "{} ready without trust", r.base);
        let log = std::fs::read_to_string(&r.log).unwrap_or_default();
        assert!(
            log.contains(why),
            "{}'s log does not say {why}: {}",
            r.base,
            without_colours(&log)
        );
    }
}
