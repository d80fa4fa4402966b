//! Settings of `lumberjack serve`: the flags and environment variables ([`ServeArgs`]) and the
//! validated [`Config`] the rest of the service is built from. Everything is checked once, at
//! start, with an error that names the flag and its variable; nothing below this module ever
//! sees an unchecked setting. This module reads only the files its flags name (tokens, the
//! event store's certificates), once, and starts nothing.

use std::net::SocketAddr;
use std::time::Duration;

use axum::http::HeaderValue;
use lumberjack_core::model::{FuelModel, Limits};
use lumberjack_core::scenario::Profile;
use lumberjack_core::sector::SECTOR_MAX_AIRCRAFT;

use super::auth::Tokens;
use super::job::{anytime_runner, Runner};
use super::memory::{self, LimitSource, MemoryLimit, MIN_MEMORY_LIMIT_BYTES};

/// Flags of `lumberjack serve`; each has an environment variable.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on (`HOST:PORT`; port 0 picks a free port).
    #[arg(long, env = "LUMBERJACK_LISTEN", default_value = "127.0.0.1:8080")]
    pub listen: String,
    /// Search threads inside each solve [default: the number of available cores].
    #[arg(long, env = "LUMBERJACK_WORKERS")]
    pub workers: Option<usize>,
    /// Solves running at once; beyond that a POST is answered 503 with Retry-After.
    #[arg(long, env = "LUMBERJACK_MAX_CONCURRENT_SOLVES", default_value_t = 4)]
    pub max_concurrent_solves: usize,
    /// Largest deadline a request may ask for, seconds (also the default deadline).
    #[arg(long, env = "LUMBERJACK_DEADLINE_MAX_S", default_value_t = 20.0)]
    pub deadline_max_s: f64,
    /// Oldest picture a request may describe: a `state_time` more than this many seconds
    /// before its arrival is refused with 422 (the orders would be planned from where the
    /// aircraft no longer are).
    #[arg(long, env = "LUMBERJACK_MAX_STATE_AGE_S", default_value_t = 30.0)]
    pub max_state_age_s: f64,
    /// Most aircraft in one conflict.
    #[arg(long, env = "LUMBERJACK_MAX_AIRCRAFT", default_value_t = SECTOR_MAX_AIRCRAFT)]
    pub max_aircraft: usize,
    /// Largest request body, bytes.
    #[arg(long, env = "LUMBERJACK_BODY_LIMIT_BYTES", default_value_t = 1 << 20)]
    pub body_limit_bytes: usize,
    /// Most connections open at once on `--listen` (each SSE reader holds one); at the limit
    /// no more are accepted until one closes.
    #[arg(long, env = "LUMBERJACK_MAX_CONNECTIONS", default_value_t = 1024)]
    pub max_connections: usize,
    /// Log format: `text` or `json`.
    #[arg(long, env = "LUMBERJACK_LOG_FORMAT", default_value = "text")]
    pub log_format: String,
    /// How long a finished solve stays readable, seconds.
    #[arg(long, env = "LUMBERJACK_RETAIN_S", default_value_t = 300)]
    pub retain_s: u64,
    /// One bearer token with every right (an `admin` token named `default`; see
    /// `--auth-tokens`).
    #[arg(long, env = "LUMBERJACK_AUTH_TOKEN", hide_env_values = true)]
    pub auth_token: Option<String>,
    /// Bearer tokens with scopes, `NAME:SCOPE:TOKEN` separated by commas or newlines, SCOPE
    /// `read` (GET a conflict and its stream), `write` (also POST, and DELETE or supersede
    /// the token's own solves) or `admin` (everything). Unset, with no `--auth-token`:
    /// everything is open, on a loopback address only.
    #[arg(long, env = "LUMBERJACK_AUTH_TOKENS", hide_env_values = true)]
    pub auth_tokens: Option<String>,
    /// A file of `--auth-tokens` entries, one per line (`#` lines are comments): a mounted
    /// Secret, read once at start. Not with `--auth-tokens`.
    #[arg(long, env = "LUMBERJACK_AUTH_TOKENS_FILE")]
    pub auth_tokens_file: Option<std::path::PathBuf>,
    /// Listen on a non-loopback address without any token (anyone who reaches the port may
    /// create, read, cancel and supersede any solve).
    #[arg(long, env = "LUMBERJACK_INSECURE_NO_AUTH")]
    pub insecure_no_auth: bool,
    /// Serve `/metrics` on this address (`HOST:PORT`) only, not on `--listen` (unset: on
    /// `--listen`, with the API).
    #[arg(long, env = "LUMBERJACK_METRICS_LISTEN")]
    pub metrics_listen: Option<String>,
    /// Origin allowed by CORS, e.g. `https://display.example` (unset: no CORS headers).
    #[arg(long, env = "LUMBERJACK_CORS_ORIGIN")]
    pub cors_origin: Option<String>,
    /// Memory all solves share, bytes (`2147483648`, `2Gi`, `2GiB`, `1.5G`); a rung that
    /// does not fit what is left is abandoned, a solve that cannot get its minimum is
    /// refused with 503 [default: the cgroup's limit, else half the RAM].
    #[arg(long, env = "LUMBERJACK_MEMORY_LIMIT")]
    pub memory_limit: Option<String>,
    /// Event store shared by the replicas, `redis://[[USER]:PASSWORD@]HOST:PORT[/DB]`, or
    /// `rediss://` for TLS (the server's certificate checked against the system's roots, or
    /// `--event-store-ca-file`); a Redis ACL user needs `~lumberjack:*`, `&lumberjack:*` and
    /// the commands it runs. Unset: this process alone, in memory.
    #[arg(long, env = "LUMBERJACK_EVENT_STORE", hide_env_values = true)]
    pub event_store: Option<String>,
    /// PEM file of the certificate authorities a `rediss://` store's certificate is checked
    /// against, instead of the system's roots (a private CA).
    #[arg(long, env = "LUMBERJACK_EVENT_STORE_CA_FILE")]
    pub event_store_ca_file: Option<std::path::PathBuf>,
    /// PEM file of this replica's client certificate (chain), for a `rediss://` store that
    /// asks for one (Redis's `tls-auth-clients yes`, its default). With
    /// `--event-store-key-file`.
    #[arg(long, env = "LUMBERJACK_EVENT_STORE_CERT_FILE")]
    pub event_store_cert_file: Option<std::path::PathBuf>,
    /// PEM file of the client certificate's private key.
    #[arg(long, env = "LUMBERJACK_EVENT_STORE_KEY_FILE")]
    pub event_store_key_file: Option<std::path::PathBuf>,
    /// `realistic` (fuel from the per-type tables, OpenAP 2.6.2) or `paper` (the paper's
    /// fuel model, for the paper's comparisons).
    #[arg(long, env = "LUMBERJACK_PROFILE", default_value = "realistic")]
    pub profile: Profile,
}

/// How log lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFormat {
    Text,
    Json,
}

/// The validated settings.
#[derive(Clone)]
pub struct Config {
    pub listen: SocketAddr,
    /// Where `/metrics` is served instead of `listen`, if set.
    pub metrics_listen: Option<SocketAddr>,
    pub workers: usize,
    pub max_concurrent_solves: usize,
    pub deadline_max_s: f64,
    /// Oldest `state_time` accepted, seconds before the arrival.
    pub max_state_age_s: f64,
    pub max_aircraft: usize,
    pub body_limit_bytes: usize,
    pub max_connections: usize,
    pub log_format: LogFormat,
    pub retain: Duration,
    pub auth_token: Option<String>,
    /// `--auth-tokens` (the service adds `auth_token` to them as an admin token).
    pub tokens: Tokens,
    pub cors_origin: Option<HeaderValue>,
    /// The process's memory limit: the solves share it, less a reserve
    /// ([`memory::account_bytes`]).
    pub memory_limit: MemoryLimit,
    /// A client must send its request headers within this time (slowloris).
    pub header_read_timeout: Duration,
    /// A client must send its request body within this time (slowloris).
    pub body_read_timeout: Duration,
    /// The shared event store (its URL may hold a password: never logged).
    pub event_store: Option<EventStore>,
    /// How fuel is costed (`--profile`).
    pub fuel_model: FuelModel,
    /// What a solve thread runs: always [`anytime_runner`] from flags
    /// ([`TryFrom<ServeArgs>`] has no way to set another). A seam for Rust code that builds
    /// a [`Config`] itself: the integration tests inject faults here (a solve that panics,
    /// a thread slow to return) through the real server.
    pub runner: Runner,
}

// By hand, so that the token never reaches a log line.
impl std::fmt::Debug for Config {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Config")
            .field("listen", &self.listen)
            .field("metrics_listen", &self.metrics_listen)
            .field("workers", &self.workers)
            .field("max_concurrent_solves", &self.max_concurrent_solves)
            .field("deadline_max_s", &self.deadline_max_s)
            .field("max_state_age_s", &self.max_state_age_s)
            .field("max_aircraft", &self.max_aircraft)
            .field("body_limit_bytes", &self.body_limit_bytes)
            .field("max_connections", &self.max_connections)
            .field("log_format", &self.log_format)
            .field("retain", &self.retain)
            .field("auth_token", &self.auth_token.as_ref().map(|_| "<set>"))
            .field("tokens", &self.tokens)
            .field("cors_origin", &self.cors_origin)
            .field("memory_limit", &self.memory_limit)
            .field("event_store", &self.event_store)
            .field("fuel_model", &self.fuel_model)
            .field("header_read_timeout", &self.header_read_timeout)
            .field("body_read_timeout", &self.body_read_timeout)
            .field("runner", &"<fn>")
            .finish()
    }
}

/// Bounds of the settings: generous, but they keep a typo from taking the machine down.
const MAX_WORKERS: usize = 256;
const MAX_CONCURRENT_SOLVES: usize = 1024;
const MAX_DEADLINE_S: f64 = 3600.0;
const MAX_STATE_AGE_S: f64 = 3600.0;
const MAX_AIRCRAFT: usize = 200;
const MIN_BODY_LIMIT_BYTES: usize = 1024;
const MAX_BODY_LIMIT_BYTES: usize = 64 << 20;
const MAX_RETAIN_S: u64 = 7 * 24 * 3600;
/// Far beyond what one process serves: a bound on the setting, not a tuning.
const MAX_CONNECTIONS: usize = 1 << 20;

fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl Default for Config {
    /// The defaults of the flags, except `listen`, which is `127.0.0.1:0` (any free port).
    fn default() -> Self {
        Self {
            listen: SocketAddr::from(([127, 0, 0, 1], 0)),
            metrics_listen: None,
            workers: available_cores(),
            max_concurrent_solves: 4,
            deadline_max_s: 20.0,
            max_state_age_s: 30.0,
            max_aircraft: SECTOR_MAX_AIRCRAFT,
            body_limit_bytes: 1 << 20,
            max_connections: 1024,
            log_format: LogFormat::Text,
            retain: Duration::from_secs(300),
            auth_token: None,
            tokens: Tokens::default(),
            cors_origin: None,
            memory_limit: memory::detect_limit(),
            event_store: None,
            fuel_model: FuelModel::default(),
            header_read_timeout: Duration::from_secs(10),
            body_read_timeout: Duration::from_secs(10),
            runner: anytime_runner(),
        }
    }
}

fn in_range<T: PartialOrd + std::fmt::Display + Copy>(
    flag: &str,
    env: &str,
    v: T,
    lo: T,
    hi: T,
) -> anyhow::Result<T> {
    if v < lo || v > hi {
        anyhow::bail!("--{flag} ({env}) must be in [{lo}, {hi}], got {v}");
    }
    Ok(v)
}

/// The scoped tokens of `--auth-tokens` or `--auth-tokens-file` (at most one of them).
fn tokens_of(a: &ServeArgs) -> anyhow::Result<Tokens> {
    match (&a.auth_tokens, &a.auth_tokens_file) {
        (Some(_), Some(_)) => anyhow::bail!(
            "--auth-tokens (LUMBERJACK_AUTH_TOKENS) and --auth-tokens-file \
             (LUMBERJACK_AUTH_TOKENS_FILE) are both set: give the tokens one way"
        ),
        (Some(text), None) => Tokens::parse(text)
            .map_err(|e| anyhow::anyhow!("--auth-tokens (LUMBERJACK_AUTH_TOKENS): {e}")),
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                anyhow::anyhow!("--auth-tokens-file {}: cannot be read: {e}", path.display())
            })?;
            let tokens = Tokens::parse(&text)
                .map_err(|e| anyhow::anyhow!("--auth-tokens-file {}: {e}", path.display()))?;
            if tokens.is_empty() {
                anyhow::bail!("--auth-tokens-file {}: holds no token", path.display());
            }
            Ok(tokens)
        }
        (None, None) => Ok(Tokens::default()),
    }
}

impl Config {
    /// What a request is validated under: the same for a new solve, a probe, a takeover and a
    /// mirror's check.
    pub fn limits(&self) -> Limits {
        Limits {
            max_aircraft: self.max_aircraft,
            fuel_model: self.fuel_model,
        }
    }
}

impl TryFrom<ServeArgs> for Config {
    type Error = anyhow::Error;

    fn try_from(a: ServeArgs) -> anyhow::Result<Self> {
        let workers = a.workers.unwrap_or_else(available_cores);
        let listen = parse_listen(&a.listen)?;
        let tokens = tokens_of(&a)?;
        if !listen.ip().is_loopback()
            && tokens.is_empty()
            && a.auth_token.is_none()
            && !a.insecure_no_auth
        {
            anyhow::bail!(
                "--listen {listen} is not a loopback address and no token is given: set \
                 --auth-tokens (LUMBERJACK_AUTH_TOKENS) or --auth-token, or pass \
                 --insecure-no-auth to let anyone who reaches the port do anything"
            );
        }
        let metrics_listen = a
            .metrics_listen
            .as_deref()
            .map(parse_metrics_listen)
            .transpose()?;
        let event_store = event_store_of(&a)?;
        Ok(Self {
            listen,
            metrics_listen,
            tokens,
            event_store,
            workers: in_range("workers", "LUMBERJACK_WORKERS", workers, 1, MAX_WORKERS)?,
            max_concurrent_solves: in_range(
                "max-concurrent-solves",
                "LUMBERJACK_MAX_CONCURRENT_SOLVES",
                a.max_concurrent_solves,
                1,
                MAX_CONCURRENT_SOLVES,
            )?,
            deadline_max_s: parse_deadline_max_s(a.deadline_max_s)?,
            max_state_age_s: parse_max_state_age_s(a.max_state_age_s)?,
            max_aircraft: in_range(
                "max-aircraft",
                "LUMBERJACK_MAX_AIRCRAFT",
                a.max_aircraft,
                1,
                MAX_AIRCRAFT,
            )?,
            body_limit_bytes: in_range(
                "body-limit-bytes",
                "LUMBERJACK_BODY_LIMIT_BYTES",
                a.body_limit_bytes,
                MIN_BODY_LIMIT_BYTES,
                MAX_BODY_LIMIT_BYTES,
            )?,
            max_connections: in_range(
                "max-connections",
                "LUMBERJACK_MAX_CONNECTIONS",
                a.max_connections,
                1,
                MAX_CONNECTIONS,
            )?,
            log_format: parse_log_format(&a.log_format)?,
            retain: Duration::from_secs(in_range(
                "retain-s",
                "LUMBERJACK_RETAIN_S",
                a.retain_s,
                0,
                MAX_RETAIN_S,
            )?),
            auth_token: a.auth_token.map(parse_auth_token).transpose()?,
            cors_origin: a.cors_origin.map(|o| parse_origin(o.trim())).transpose()?,
            memory_limit: match a.memory_limit {
                Some(text) => parse_memory_limit(&text)?,
                None => memory::detect_limit(),
            },
            fuel_model: a.profile.fuel_model(),
            // The timeouts have no flags; the runner is never set from the outside.
            ..Config::default()
        })
    }
}

fn parse_metrics_listen(m: &str) -> anyhow::Result<SocketAddr> {
    m.trim().parse().map_err(|_| {
        anyhow::anyhow!(
            "--metrics-listen (LUMBERJACK_METRICS_LISTEN) must be an IP address and port such \
             as 127.0.0.1:9090, got {m:?}"
        )
    })
}

fn parse_listen(listen: &str) -> anyhow::Result<SocketAddr> {
    listen.trim().parse().map_err(|_| {
        anyhow::anyhow!(
            "--listen (LUMBERJACK_LISTEN) must be an IP address and port such as \
             127.0.0.1:8080 or 0.0.0.0:8080, got {listen:?}"
        )
    })
}

fn parse_deadline_max_s(s: f64) -> anyhow::Result<f64> {
    if !s.is_finite() || s <= 0.0 {
        anyhow::bail!(
            "--deadline-max-s (LUMBERJACK_DEADLINE_MAX_S) must be a positive number of \
             seconds, got {s}"
        );
    }
    in_range(
        "deadline-max-s",
        "LUMBERJACK_DEADLINE_MAX_S",
        s,
        0.001,
        MAX_DEADLINE_S,
    )
}

fn parse_max_state_age_s(s: f64) -> anyhow::Result<f64> {
    if !s.is_finite() {
        anyhow::bail!(
            "--max-state-age-s (LUMBERJACK_MAX_STATE_AGE_S) must be a number of seconds, got {s}"
        );
    }
    in_range(
        "max-state-age-s",
        "LUMBERJACK_MAX_STATE_AGE_S",
        s,
        0.0,
        MAX_STATE_AGE_S,
    )
}

fn parse_log_format(f: &str) -> anyhow::Result<LogFormat> {
    match f.trim().to_ascii_lowercase().as_str() {
        "text" => Ok(LogFormat::Text),
        "json" => Ok(LogFormat::Json),
        other => {
            anyhow::bail!(
                "--log-format (LUMBERJACK_LOG_FORMAT) must be text or json, got {other:?}"
            )
        }
    }
}

fn parse_memory_limit(text: &str) -> anyhow::Result<MemoryLimit> {
    let bytes = memory::parse_bytes(text).ok_or_else(|| {
        anyhow::anyhow!(
            "--memory-limit (LUMBERJACK_MEMORY_LIMIT) must be a number of bytes such as \
             2147483648, 2Gi or 512MiB, got {text:?}"
        )
    })?;
    if bytes < MIN_MEMORY_LIMIT_BYTES {
        anyhow::bail!(
            "--memory-limit (LUMBERJACK_MEMORY_LIMIT) must be at least {} MiB, got {text:?}",
            MIN_MEMORY_LIMIT_BYTES >> 20
        );
    }
    Ok(MemoryLimit {
        bytes,
        source: LimitSource::Flag,
    })
}

/// A token that cannot appear in an Authorization header would lock everyone out; an
/// empty one would be a typo that disables nothing.
fn parse_auth_token(t: String) -> anyhow::Result<String> {
    if t.len() < 8
        || !t.bytes().all(|b| b.is_ascii_graphic())
        || HeaderValue::from_str(&format!("Bearer {t}")).is_err()
    {
        anyhow::bail!(
            "--auth-token (LUMBERJACK_AUTH_TOKEN) must be at least 8 printable ASCII \
             characters without spaces"
        );
    }
    Ok(t)
}

/// Where the event store is and how it is reached: a URL the client library accepts and,
/// for `rediss://`, the certificates read from the files the flags name.
#[derive(Clone)]
pub struct EventStore {
    /// `redis://` or `rediss://`; it may hold the password.
    url: String,
    /// None: plain TCP, or TLS against the system's roots without a client certificate.
    tls: Option<redis::TlsCertificates>,
}

// By hand: the URL may hold the password.
impl std::fmt::Debug for EventStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventStore")
            .field("tls", &self.is_tls())
            .finish_non_exhaustive()
    }
}

impl EventStore {
    /// The store at `url` (`redis://` or `rediss://`), with `tls`'s certificates (only for
    /// `rediss://`).
    pub fn new(url: &str, tls: Option<redis::TlsCertificates>) -> anyhow::Result<Self> {
        let store = EventStore {
            url: url.to_string(),
            tls,
        };
        let plain = url.starts_with("redis://");
        if plain && store.tls.is_some() {
            anyhow::bail!(
                "--event-store-ca-file and --event-store-cert-file are for a TLS store: \
                 --event-store (LUMBERJACK_EVENT_STORE) must then start with rediss://"
            );
        }
        if !(plain || store.is_tls()) || store.client().is_err() {
            anyhow::bail!(
                "--event-store (LUMBERJACK_EVENT_STORE) must be a URL such as \
                 redis://redis:6379, redis://:PASSWORD@redis:6379/0 or rediss://redis:6380"
            );
        }
        Ok(store)
    }

    /// The client of this store (checked at start, so it only fails on a hand-built one).
    pub fn client(&self) -> redis::RedisResult<redis::Client> {
        match &self.tls {
            Some(certificates) => {
                redis::Client::build_with_tls(self.url.as_str(), certificates.clone())
            }
            None => redis::Client::open(self.url.as_str()),
        }
    }

    /// Whether the store is reached over TLS.
    pub fn is_tls(&self) -> bool {
        self.url.starts_with("rediss://")
    }
}

/// The store of `--event-store` and its certificate flags, checked here so that a typo or a
/// missing file stops the start, not the first solve. The URL is not echoed: it may hold the
/// password.
fn event_store_of(a: &ServeArgs) -> anyhow::Result<Option<EventStore>> {
    let Some(url) = a.event_store.as_deref().map(str::trim) else {
        let files = [
            &a.event_store_ca_file,
            &a.event_store_cert_file,
            &a.event_store_key_file,
        ];
        if files.iter().any(|f| f.is_some()) {
            anyhow::bail!(
                "--event-store-ca-file, --event-store-cert-file and --event-store-key-file \
                 need --event-store (LUMBERJACK_EVENT_STORE)"
            );
        }
        return Ok(None);
    };
    EventStore::new(url, store_certificates(a)?).map(Some)
}

/// The certificates of `--event-store-ca-file`, `--event-store-cert-file` and
/// `--event-store-key-file`; None when no file is named.
fn store_certificates(a: &ServeArgs) -> anyhow::Result<Option<redis::TlsCertificates>> {
    let root_cert = match &a.event_store_ca_file {
        Some(path) => Some(pem_certificates("--event-store-ca-file", path)?),
        None => None,
    };
    let client_tls = match (&a.event_store_cert_file, &a.event_store_key_file) {
        (Some(cert), Some(key)) => Some(redis::ClientTlsConfig {
            client_cert: pem_certificates("--event-store-cert-file", cert)?,
            client_key: pem_key("--event-store-key-file", key)?,
        }),
        (None, None) => None,
        _ => anyhow::bail!(
            "--event-store-cert-file (LUMBERJACK_EVENT_STORE_CERT_FILE) and \
             --event-store-key-file (LUMBERJACK_EVENT_STORE_KEY_FILE) go together"
        ),
    };
    Ok(
        (root_cert.is_some() || client_tls.is_some()).then_some(redis::TlsCertificates {
            client_tls,
            root_cert,
        }),
    )
}

/// The file's bytes if it holds at least one PEM certificate and nothing unreadable.
fn pem_certificates(flag: &str, path: &std::path::Path) -> anyhow::Result<Vec<u8>> {
    use rustls::pki_types::{pem::PemObject, CertificateDer};
    let pem = std::fs::read(path)
        .map_err(|e| anyhow::anyhow!("{flag} {}: cannot be read: {e}", path.display()))?;
    let certificates = CertificateDer::pem_slice_iter(&pem)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("{flag} {}: not PEM certificates: {e}", path.display()))?;
    if certificates.is_empty() {
        anyhow::bail!("{flag} {}: holds no PEM certificate", path.display());
    }
    Ok(pem)
}

/// The file's bytes if it holds a PEM private key.
fn pem_key(flag: &str, path: &std::path::Path) -> anyhow::Result<Vec<u8>> {
    use rustls::pki_types::{pem::PemObject, PrivateKeyDer};
    let pem = std::fs::read(path)
        .map_err(|e| anyhow::anyhow!("{flag} {}: cannot be read: {e}", path.display()))?;
    // The key is not echoed, and neither is the parser's message about it.
    PrivateKeyDer::from_pem_slice(&pem)
        .map_err(|_| anyhow::anyhow!("{flag} {}: holds no PEM private key", path.display()))?;
    Ok(pem)
}

/// `*`, or `scheme://host[:port]` with no path: what a browser sends in `Origin`.
fn parse_origin(o: &str) -> anyhow::Result<HeaderValue> {
    let bad = || {
        anyhow::anyhow!(
            "--cors-origin (LUMBERJACK_CORS_ORIGIN) must be * or an origin such as \
             https://display.example:8443 (scheme, host, optional port, no path), got {o:?}"
        )
    };
    if o != "*" {
        let rest = o
            .strip_prefix("https://")
            .or_else(|| o.strip_prefix("http://"))
            .ok_or_else(bad)?;
        if rest.is_empty()
            || rest.contains('/')
            || !rest
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"-.:[]".contains(&b))
        {
            return Err(bad());
        }
    }
    HeaderValue::from_str(o).map_err(|_| bad())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        args: ServeArgs,
    }

    fn parse(flags: &[&str]) -> anyhow::Result<Config> {
        let mut argv = vec!["serve"];
        argv.extend_from_slice(flags);
        let cli = Cli::try_parse_from(argv)?;
        Config::try_from(cli.args)
    }

    #[test]
    fn defaults_are_valid() {
        let c = parse(&["--listen", "127.0.0.1:0"]).expect("valid");
        assert_eq!(c.max_concurrent_solves, 4);
        assert_eq!(c.deadline_max_s, 20.0);
        assert_eq!(c.max_state_age_s, 30.0);
        assert_eq!(
            parse(&["--max-state-age-s", "5"])
                .expect("valid")
                .max_state_age_s,
            5.0
        );
        assert_eq!(c.body_limit_bytes, 1 << 20);
        assert_eq!(c.retain, Duration::from_secs(300));
        assert!(c.workers >= 1);
        assert!(c.memory_limit.bytes >= MIN_MEMORY_LIMIT_BYTES);
        assert_ne!(c.memory_limit.source, LimitSource::Flag);
        let c = parse(&["--memory-limit", "2Gi"]).expect("valid");
        assert_eq!(
            c.memory_limit,
            MemoryLimit {
                bytes: 2 << 30,
                source: LimitSource::Flag
            }
        );
    }

    /// Open to anyone only on a loopback address, unless asked for by name.
    #[test]
    fn a_public_address_needs_tokens_or_insecure_no_auth() {
        let e = parse(&["--listen", "0.0.0.0:8080"]).expect_err("refused");
        assert!(e.to_string().contains("--insecure-no-auth"), "{e}");
        assert!(parse(&["--listen", "[::]:8080"]).is_err());
        parse(&["--listen", "0.0.0.0:8080", "--insecure-no-auth"]).expect("asked for");
        parse(&["--listen", "0.0.0.0:8080", "--auth-token", "s3cret-token"]).expect("a token");
        let c = parse(&[
            "--listen",
            "0.0.0.0:8080",
            "--auth-tokens",
            "ops:admin:admin-secret-1,acc:write:write-secret-1",
        ])
        .expect("tokens");
        assert_eq!(c.tokens.len(), 2);
        let e = parse(&["--auth-tokens", "ops:root:admin-secret-1"]).expect_err("bad scope");
        assert!(e.to_string().contains("--auth-tokens"), "{e}");
        assert!(!e.to_string().contains("admin-secret-1"), "{e}");
        parse(&["--listen", "127.0.0.1:8080"]).expect("loopback stays open");
    }

    /// Tokens from a file (a mounted Secret): one entry per line, comments skipped; the file
    /// named in every error, never a secret; not together with `--auth-tokens`.
    #[test]
    fn tokens_come_from_a_file() {
        let dir = std::env::temp_dir().join(format!("lj-tokens-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp");
        let good = dir.join("tokens");
        std::fs::write(
            &good,
            "# ops and the display\nops:admin:admin-secret-1\ndisplay:read:read-secret-1\n",
        )
        .expect("write");
        let path = good.to_str().expect("utf-8");
        let c = parse(&["--listen", "0.0.0.0:8080", "--auth-tokens-file", path]).expect("file");
        assert_eq!(c.tokens.len(), 2);
        let bad = dir.join("bad");
        std::fs::write(&bad, "ops:root:admin-secret-1\n").expect("write");
        let e = parse(&["--auth-tokens-file", bad.to_str().expect("utf-8")]).expect_err("scope");
        assert!(e.to_string().contains("--auth-tokens-file"), "{e}");
        assert!(!e.to_string().contains("admin-secret-1"), "{e}");
        let empty = dir.join("empty");
        std::fs::write(&empty, "# nothing yet\n").expect("write");
        let e = parse(&["--auth-tokens-file", empty.to_str().expect("utf-8")]).expect_err("none");
        assert!(e.to_string().contains("no token"), "{e}");
        let missing = dir.join("missing");
        let e = parse(&["--auth-tokens-file", missing.to_str().expect("utf-8")]).expect_err("gone");
        assert!(e.to_string().contains("cannot be read"), "{e}");
        let both = [
            "--auth-tokens",
            "ops:admin:admin-secret-1",
            "--auth-tokens-file",
            path,
        ];
        assert!(parse(&both)
            .expect_err("both")
            .to_string()
            .contains("one way"));
        std::fs::remove_dir_all(&dir).expect("clean");
    }

    #[test]
    fn bad_settings_name_their_flag() {
        let cases: &[(&[&str], &str)] = &[
            (&["--listen", "localhost"], "--listen"),
            (&["--workers", "0"], "--workers"),
            (&["--max-concurrent-solves", "0"], "--max-concurrent-solves"),
            (&["--deadline-max-s", "NaN"], "--deadline-max-s"),
            (&["--deadline-max-s=-1"], "--deadline-max-s"),
            (&["--max-aircraft", "0"], "--max-aircraft"),
            (&["--max-connections", "0"], "--max-connections"),
            (&["--max-state-age-s=-1"], "--max-state-age-s"),
            (&["--max-state-age-s", "inf"], "--max-state-age-s"),
            (&["--body-limit-bytes", "10"], "--body-limit-bytes"),
            (&["--log-format", "xml"], "--log-format"),
            (&["--auth-token", "short"], "--auth-token"),
            (&["--auth-token", "with space inside"], "--auth-token"),
            (
                &["--cors-origin", "https://a.example/path"],
                "--cors-origin",
            ),
            (&["--cors-origin", "a.example"], "--cors-origin"),
            (&["--memory-limit", "lots"], "--memory-limit"),
            (&["--memory-limit", "1Mi"], "--memory-limit"),
            (&["--event-store", "http://redis:6379"], "--event-store"),
            (&["--event-store", "redis://"], "--event-store"),
            (&["--event-store", "rediss://"], "--event-store"),
            (&["--event-store-ca-file", "/etc/hostname"], "--event-store"),
            (
                &[
                    "--event-store",
                    "rediss://redis:6380",
                    "--event-store-ca-file",
                    "/nowhere",
                ],
                "--event-store-ca-file",
            ),
            (
                &[
                    "--event-store",
                    "rediss://redis:6380",
                    "--event-store-cert-file",
                    "/x",
                ],
                "--event-store-key-file",
            ),
        ];
        for (flags, name) in cases {
            let e = parse(flags).expect_err("invalid");
            assert!(e.to_string().contains(name), "{flags:?}: {e}");
        }
    }

    #[test]
    fn debug_hides_the_token() {
        let c = parse(&["--auth-token", "s3cret-token"]).expect("valid");
        assert!(!format!("{c:?}").contains("s3cret"));
        let c = parse(&["--cors-origin", "https://display.example:8443"]).expect("valid");
        assert!(c.cors_origin.is_some());
        let c = parse(&["--event-store", "redis://:pa55word@redis:6379/0"]).expect("valid");
        assert!(c.event_store.is_some() && !format!("{c:?}").contains("pa55word"));
        let c = parse(&["--event-store", "rediss://:pa55word@redis:6380"]).expect("valid");
        assert!(c.event_store.as_ref().is_some_and(EventStore::is_tls));
        assert!(!format!("{c:?}").contains("pa55word"));
    }

    /// The certificate files are read at start: a file that holds no certificate (or no
    /// key) stops the start with the flag's name, good ones are taken, and only for
    /// `rediss://`.
    #[test]
    fn store_certificates_are_checked_at_start() {
        let dir =
            std::env::temp_dir().join(format!("lumberjack-config-pem-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let write = |name: &str, text: &str| {
            let path = dir.join(name);
            std::fs::write(&path, text).expect("file");
            path.display().to_string()
        };
        // A certificate and key rustls parses (rcgen's, made once for this test).
        let key = rcgen::KeyPair::generate().expect("key");
        let cert = rcgen::CertificateParams::new(vec!["redis".to_string()])
            .expect("params")
            .self_signed(&key)
            .expect("cert");
        let ca = write("ca.pem", &cert.pem());
        let key_file = write("client.key", &key.serialize_pem());
        let empty = write("empty.pem", "no certificate here\n");
        let store = ["--event-store", "rediss://redis:6380"];
        let with = |more: &[&str]| parse(&[&store[..], more].concat());
        let c = with(&["--event-store-ca-file", &ca]).expect("a CA file");
        assert!(c.event_store.as_ref().is_some_and(|s| s.client().is_ok()));
        with(&["--event-store-ca-file", &ca, "--event-store-cert-file", &ca])
            .map(|_| ())
            .expect_err("a certificate without its key");
        with(&[
            "--event-store-cert-file",
            &ca,
            "--event-store-key-file",
            &key_file,
        ])
        .expect("a client certificate and its key");
        for (more, flag) in [
            (["--event-store-ca-file", &empty], "--event-store-ca-file"),
            (
                ["--event-store-ca-file", &key_file],
                "--event-store-ca-file",
            ),
        ] {
            let e = with(&more).map(|_| ()).expect_err("refused");
            assert!(
                e.to_string().contains(flag) && e.to_string().contains("no PEM"),
                "{e}"
            );
        }
        let e = with(&[
            "--event-store-cert-file",
            &ca,
            "--event-store-key-file",
            &ca,
        ])
        .map(|_| ())
        .expect_err("a certificate is not a key");
        assert!(e.to_string().contains("--event-store-key-file"), "{e}");
        let e = parse(&[
            "--event-store",
            "redis://redis:6379",
            "--event-store-ca-file",
            &ca,
        ])
        .map(|_| ())
        .expect_err("certificates for a plain store");
        assert!(e.to_string().contains("rediss://"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
