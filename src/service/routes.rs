//! The HTTP API of `api/openapi.yaml`: [`app`] builds the router, the handlers below check
//! each request at the edge (token, content type, size; the document itself through
//! [`wire::parse_request`]) and submit solves to the [`Launcher`](super::pool::Launcher). Every
//! failure is an [`ApiError`]. Handlers never block: the search runs on solve threads, and
//! nothing here waits for it.

use crate::wire::ParsedRequest;
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::extract::{FromRequestParts, MatchedPath, Path, Request, State};
use axum::http::request::Parts;
use axum::http::{header, HeaderMap, HeaderName, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures_util::StreamExt;
use lumberjack_core::model::Limits;
use serde::Serialize;
use tower_http::classify::ServerErrorsFailureClass;
use tower_http::cors::CorsLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::{DefaultOnResponse, TraceLayer};

use super::auth::{Caller, Denied, Scope};
use super::error::ApiError;
use super::metrics::{self, CancelCause, RequestLabels};
use super::pool::{Job, Refused};
use super::registry::Solve;
use super::sse::{self, Start};
use super::state::AppState;
use super::store::checked::StoredCheck;
use super::store::{StoreError, STORE_RETRY_AFTER_S};
use crate::examples;
use crate::wire::{
    self, Arrival, ConflictRequest, DoneDto, FieldError, RequestError, WarningDto, WireTime,
};

/// Every route of the service, as `(method, path template)`: the list that
/// `tests/it/openapi_contract.rs` holds against `api/openapi.yaml`. [`app`] routes exactly
/// these.
pub const ROUTES: &[(&str, &str)] = &[
    ("POST", "/v1/conflicts"),
    ("GET", "/v1/conflicts/{id}"),
    ("DELETE", "/v1/conflicts/{id}"),
    ("GET", "/v1/conflicts/{id}/events"),
    ("POST", "/v1/probe"),
    ("GET", "/v1/examples"),
    ("GET", "/v1/examples/{name}"),
    ("GET", "/healthz"),
    ("GET", "/readyz"),
    ("GET", "/metrics"),
    ("GET", "/"),
    ("GET", "/assets/app.js"),
    ("GET", "/assets/style.css"),
];

const REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// The router of `--metrics-listen`: `/metrics` alone (for a scraper on another network
/// than the API's clients).
pub fn metrics_app(state: AppState) -> Router {
    Router::new()
        .route("/metrics", get(metrics_text))
        .fallback(no_route)
        .with_state(state)
}

/// The router with all its layers: request ids, tracing, request metrics, CORS.
pub fn app(state: AppState) -> Router {
    let router = Router::new()
        .route("/v1/conflicts", post(create_conflict))
        .route(
            "/v1/conflicts/{id}",
            get(get_conflict).delete(delete_conflict),
        )
        .route("/v1/conflicts/{id}/events", get(conflict_events))
        .route("/v1/probe", post(probe_orders))
        .route("/v1/examples", get(list_examples))
        .route("/v1/examples/{name}", get(get_example))
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .route("/", get(super::assets::index))
        .route("/assets/app.js", get(super::assets::app_js))
        .route("/assets/style.css", get(super::assets::style_css))
        .fallback(no_route)
        .method_not_allowed_fallback(method_not_allowed);
    // With `--metrics-listen`, `/metrics` is served there only ([`metrics_app`]).
    let router = match state.config.metrics_listen {
        Some(_) => router,
        None => router.route("/metrics", get(metrics_text)),
    };
    let router = router
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            count_requests,
        ))
        .with_state(state.clone());
    let traced = router
        .layer(PropagateRequestIdLayer::new(REQUEST_ID))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|req: &Request| {
                    let id = req
                        .headers()
                        .get(REQUEST_ID)
                        .and_then(|v| v.to_str().ok())
                        .unwrap_or("-");
                    tracing::info_span!(
                        "request",
                        request_id = %id,
                        method = %req.method(),
                        path = %req.uri().path(),
                    )
                })
                .on_response(DefaultOnResponse::new().level(tracing::Level::INFO))
                .on_failure(log_failure),
        )
        .layer(SetRequestIdLayer::new(REQUEST_ID, MakeRequestUuid));
    match &state.config.cors_origin {
        None => traced,
        Some(origin) => traced.layer(
            CorsLayer::new()
                .allow_origin(origin.clone())
                .allow_methods([Method::GET, Method::POST, Method::DELETE])
                .allow_headers([
                    header::CONTENT_TYPE,
                    header::AUTHORIZATION,
                    header::ACCEPT,
                    HeaderName::from_static("last-event-id"),
                ])
                .expose_headers([header::LOCATION, header::RETRY_AFTER, REQUEST_ID])
                .max_age(Duration::from_secs(600)),
        ),
    }
}

/// The trace layer's word on a failed response. A 503 is a refusal by design (a full pool or
/// a draining service), counted in `lumberjack_admissions_refused_total` and logged by its
/// handler: logging each as an error would flood the log exactly when the service is busiest
/// (tower-http's default) and cry wolf. A 500 is logged with its cause by [`ApiError`].
fn log_failure(class: ServerErrorsFailureClass, latency: Duration, _span: &tracing::Span) {
    match class {
        ServerErrorsFailureClass::StatusCode(StatusCode::SERVICE_UNAVAILABLE) => {}
        other => tracing::warn!(
            classification = %other,
            latency_ms = u64::try_from(latency.as_millis()).unwrap_or(u64::MAX),
            "response failed"
        ),
    }
}

/// Counts every response by route template, method and status (tower-http has no metrics
/// layer; `TraceLayer` logs, it does not count).
async fn count_requests(State(st): State<AppState>, req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |m| m.as_str().to_string());
    // Only the methods the API knows, so that clients cannot mint label values.
    let method = match *req.method() {
        Method::GET => "GET",
        Method::POST => "POST",
        Method::DELETE => "DELETE",
        Method::HEAD => "HEAD",
        Method::OPTIONS => "OPTIONS",
        Method::PUT => "PUT",
        Method::PATCH => "PATCH",
        _ => "other",
    };
    let resp = next.run(req).await;
    st.metrics
        .requests
        .get_or_create(&RequestLabels {
            route,
            method: method.to_string(),
            status: resp.status().as_u16(),
        })
        .inc();
    resp
}

async fn no_route(method: Method, uri: axum::http::Uri) -> ApiError {
    ApiError::NoRoute(format!("{method} {}", uri.path()))
}

async fn method_not_allowed(method: Method, uri: axum::http::Uri) -> ApiError {
    ApiError::MethodNotAllowed {
        method: method.to_string(),
        path: uri.path().to_string(),
    }
}

/// The one path parameter of a route (`{id}`, `{name}`), with axum's plain-text rejection
/// (a segment that is not UTF-8 once percent-decoded) turned into a problem.
struct Param(String);

impl<S: Send + Sync> FromRequestParts<S> for Param {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        match Path::<String>::from_request_parts(parts, state).await {
            Ok(Path(v)) => Ok(Self(v)),
            Err(e) => Err(ApiError::BadRequest {
                detail: format!("bad path parameter: {e}"),
                errors: Vec::new(),
            }),
        }
    }
}

/// Who is calling, needing at least `need` ([`auth`]): 401 without a known token, 403 with
/// one whose scope is too small. `query` is the request's query string: a GET may carry its
/// token as `access_token` (a client that cannot set a header).
fn caller(
    st: &AppState,
    headers: &HeaderMap,
    query: Option<&str>,
    need: Scope,
) -> Result<Caller, ApiError> {
    let from_query = query.and_then(access_token);
    st.tokens
        .caller(headers, from_query.as_deref(), need)
        .map_err(denied)
}

fn denied(d: Denied) -> ApiError {
    match d {
        Denied::Unauthenticated => ApiError::Unauthorized,
        Denied::Forbidden(why) => ApiError::Forbidden(why),
    }
}

/// The `access_token` of a query string, percent-decoded.
fn access_token(query: &str) -> Option<String> {
    let raw = query
        .split('&')
        .find_map(|kv| kv.strip_prefix("access_token="))?;
    let bytes = raw.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while let Some(&b) = bytes.get(i) {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (b, hex) {
            (b'%', Some(v)) => {
                out.push(v);
                i += 3;
            }
            _ => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

fn require_json(headers: &HeaderMap) -> Result<(), ApiError> {
    let ct = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let media = ct.split(';').next().unwrap_or("").trim();
    if media.eq_ignore_ascii_case("application/json") {
        Ok(())
    } else if ct.is_empty() {
        Err(ApiError::UnsupportedMediaType(
            "a conflict is sent as Content-Type: application/json; none was given".into(),
        ))
    } else {
        Err(ApiError::UnsupportedMediaType(format!(
            "a conflict is sent as Content-Type: application/json, not {media:?}"
        )))
    }
}

fn wants_event_stream(headers: &HeaderMap) -> bool {
    headers
        .get_all(header::ACCEPT)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|range| {
            range
                .split(';')
                .next()
                .is_some_and(|m| m.trim().eq_ignore_ascii_case("text/event-stream"))
        })
}

/// Reads the body within the size limit (a declared `Content-Length` over it is refused
/// before reading a byte) and the body timeout, both answered as problems.
///
/// By hand rather than with tower-http's layers, whose answers are worse here:
/// `RequestBodyLimitLayer` answers an oversized `Content-Length` with its own plain-text
/// 413 before the handler runs (so also before the bearer check: an anonymous client would
/// learn the limit instead of getting 401), and `RequestBodyTimeoutLayer` times each frame,
/// not the body (a client trickling a byte every few seconds never times out), while
/// `TimeoutLayer` answers a bare 408 and also times what the handler does after the read.
async fn read_body(headers: &HeaderMap, body: Body, st: &AppState) -> Result<Vec<u8>, ApiError> {
    let limit = st.config.body_limit_bytes;
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return Err(ApiError::PayloadTooLarge { limit_bytes: limit });
    }
    let read = async {
        let mut data = body.into_data_stream();
        let mut buf = Vec::new();
        while let Some(chunk) = data.next().await {
            let chunk = chunk.map_err(|e| ApiError::BadRequest {
                detail: format!("the body could not be read: {e}"),
                errors: Vec::new(),
            })?;
            if buf.len() + chunk.len() > limit {
                return Err(ApiError::PayloadTooLarge { limit_bytes: limit });
            }
            buf.extend_from_slice(&chunk);
        }
        Ok(buf)
    };
    let timeout = st.config.body_read_timeout;
    tokio::time::timeout(timeout, read)
        .await
        .map_err(|_| ApiError::BodyTimeout(timeout.as_secs()))?
}

#[derive(Debug, Serialize)]
struct Links {
    #[serde(rename = "self")]
    this: String,
    events: String,
}

#[derive(Debug, Serialize)]
struct Created<'a> {
    id: String,
    state: &'static str,
    links: Links,
    warnings: &'a [WarningDto],
}

/// `POST /v1/conflicts`: check the request, submit it, answer with its stream or its links.
async fn create_conflict(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    // The deadline counts from here: headers are in, the body is not read yet.
    let arrived = Instant::now();
    let arrival = Arrival::checked(WireTime::now(), st.config.max_state_age_s);
    let who = caller(&st, &headers, None, Scope::Write)?;
    require_json(&headers)?;
    // Admission before the body (issue 22): a full service reads none of it.
    st.launcher.precheck().map_err(refusal)?;
    let bytes = read_body(&headers, body, &st).await?;
    let limits = st.config.limits();
    let mut parsed = wire::parse_request_at(&bytes, st.config.deadline_max_s, &limits, &arrival)?;
    let superseded = superseded_solve(&st, &parsed.request, &who).await?;
    if let Some(old) = &superseded {
        carry_over(&mut parsed, old, &limits);
    }
    if st.store.as_ref().is_some_and(|s| !s.is_healthy()) {
        return Err(store_unreachable());
    }
    // Recorded with its state time made explicit: a replica resuming it reads the same T+0.
    let stored = match &st.store {
        Some(_) => serde_json::to_vec(&parsed.request).unwrap_or(bytes),
        None => bytes,
    };
    let request_id = headers
        .get(REQUEST_ID)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-")
        .to_string();
    // The check other replicas' copies of this solve get, should this one hand it over:
    // made from this parse, not from the stored copy parsed again.
    let check = st
        .store
        .as_ref()
        .map(|_| Arc::new(StoredCheck::new(&parsed)));
    let (warnings, state_time) = (wire::warnings_of(&parsed.conflict), parsed.state_time);
    let state_age_s = parsed.state_age_s;
    let job = Job {
        parsed,
        arrived,
        request_id: request_id.clone(),
    };
    let solve = st.launcher.submit(job).map_err(refusal)?;
    solve.set_owner(who.owner());
    solve.set_warnings(warnings);
    solve.set_state_time(state_time);
    if let (Some(store), Some(check)) = (&st.store, check) {
        // Recorded before it is answered, so that any replica can serve it and take it over,
        // and before the old solve is superseded, so that a store failure leaves it running.
        if let Err(e) = store
            .register(&solve, &stored, check, &request_id, state_age_s)
            .await
        {
            tracing::warn!(conflict_id = %solve.id, error = %e, "solve refused: not recorded");
            solve.stop_driver();
            return Err(store_unreachable());
        }
    }
    if let Some(old) = superseded {
        supersede(&st, &old, &solve).await;
    }
    Ok(created(&headers, solve, &st))
}

/// `POST /v1/probe`: a controller's trial orders flown against a conflict (issue 24), with
/// the best completion when asked; answered at once, within [`super::probe::PROBE_BUDGET`].
/// Admitted as a solve is (a full service answers 503), but it holds no slot.
async fn probe_orders(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let arrived = Instant::now();
    let arrival = Arrival::checked(WireTime::now(), st.config.max_state_age_s);
    caller(&st, &headers, None, Scope::Write)?;
    require_json(&headers)?;
    st.launcher.precheck().map_err(refusal)?;
    // Held until answered; taken before the body is read, as a solve's slot is.
    let _probe = Arc::clone(&st.probes)
        .try_acquire_owned()
        .map_err(|_| ApiError::Unavailable {
            detail: format!(
                "all {} probe slots are busy; retry in a second",
                st.config.workers
            ),
            retry_after_s: 1,
        })?;
    let bytes = read_body(&headers, body, &st).await?;
    let limits = st.config.limits();
    let (request, conflict, trials, complete) =
        wire::parse_probe(&bytes, st.config.deadline_max_s, &limits, &arrival)?;
    let job = super::probe::ProbeJob {
        request,
        conflict,
        trials,
        complete,
        arrived,
    };
    Ok(Json(super::probe::answer(job).await?).into_response())
}

/// The solve `request` supersedes, if it names one the caller may act on: on this replica,
/// or with a store on any (issue 12). 422 on `/supersedes` when there is no such solve.
async fn superseded_solve(
    st: &AppState,
    request: &ConflictRequest,
    who: &Caller,
) -> Result<Option<Arc<Solve>>, ApiError> {
    let Some(old_id) = &request.supersedes else {
        return Ok(None);
    };
    let found = match &st.store {
        Some(store) => store.find_superseded(old_id).await.map_err(|e| match e {
            StoreError::Unreachable(_) => store_unreachable(),
            other => ApiError::Internal(other.to_string()),
        })?,
        None => st.registry.get(old_id),
    };
    let old = found.ok_or_else(|| {
        ApiError::from(RequestError::Semantic(FieldError {
            pointer: "/supersedes".into(),
            reason: format!("no such conflict {old_id:?}"),
        }))
    })?;
    who.may_act_on(old.owner()).map_err(denied)?;
    Ok(Some(old))
}

/// `parsed` with the plan of the solve it supersedes (its last advisory sent: the one a
/// controller may be giving), re-timed to the new picture ([`ParsedRequest::carry_over`]; the
/// core offers those orders first when they are still legal and separated). A plan that no
/// longer fits is left out, with a log line: the new solve then starts from nothing, as
/// without `supersedes`.
fn carry_over(parsed: &mut ParsedRequest, old: &Solve, limits: &Limits) {
    let (Some(plan), Some(planned_at)) = (old.best_plan(), old.state_time()) else {
        return;
    };
    if let Err(e) = parsed.carry_over(&plan, planned_at, limits) {
        tracing::warn!(
            conflict_id = %old.id,
            error = %e.field().reason,
            pointer = %e.field().pointer,
            "the superseded plan does not fit the new request; not carried over"
        );
    }
}

/// Ends `old`, superseded by `new` (with a store: on every replica).
async fn supersede(st: &AppState, old: &Solve, new: &Solve) {
    let done = match &st.store {
        Some(store) => store.supersede(old, &new.id, &st.metrics).await,
        None => old.supersede(&new.id, &st.metrics),
    };
    if let Some(done) = done {
        tracing::info!(
            conflict_id = %old.id,
            superseded_by = %new.id,
            advisories = done.advisories,
            "solve done: superseded"
        );
    }
}

/// The answer to an admitted POST: its event stream, or 201 with its links.
fn created(headers: &HeaderMap, solve: Arc<Solve>, st: &AppState) -> Response {
    let location = format!("/v1/conflicts/{}", solve.id);
    if wants_event_stream(headers) {
        let events = sse::stream(solve, Start::Beginning, true, Arc::clone(&st.metrics));
        return sse::response(events, Some(&location));
    }
    let body = Created {
        id: solve.id.clone(),
        state: "running",
        links: Links {
            this: location.clone(),
            events: format!("{location}/events"),
        },
        warnings: solve.warnings(),
    };
    let mut resp = (StatusCode::CREATED, Json(body)).into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    resp
}

/// The answer to a job the solver did not start.
fn refusal(r: Refused) -> ApiError {
    match r {
        Refused::Draining => ApiError::Unavailable {
            detail: "the service is shutting down; retry on another instance".into(),
            retry_after_s: 1,
        },
        Refused::Saturated { retry_after_s, .. } => {
            tracing::info!(retry_after_s, "solve refused: every slot is taken");
            ApiError::Unavailable {
                detail: r.to_string(),
                retry_after_s,
            }
        }
        Refused::Memory { retry_after_s, .. } => {
            tracing::warn!(retry_after_s, "solve refused: not enough memory left");
            ApiError::Unavailable {
                detail: r.to_string(),
                retry_after_s,
            }
        }
        Refused::NoThread(_) => ApiError::Internal(r.to_string()),
    }
}

/// The answer while the shared event store cannot be reached.
fn store_unreachable() -> ApiError {
    ApiError::Unavailable {
        detail: "the event store is unreachable; retry shortly".into(),
        retry_after_s: STORE_RETRY_AFTER_S,
    }
}

/// The solve `id`: known here, or (with a shared store) run or kept by another replica.
async fn find(st: &AppState, id: &str) -> Result<Arc<Solve>, ApiError> {
    let found = match &st.store {
        Some(store) if st.registry.get(id).is_none() => {
            store.find(id).await.map_err(|e| match e {
                StoreError::Unreachable(_) => store_unreachable(),
                other => ApiError::Internal(other.to_string()),
            })?
        }
        _ => st.registry.get(id),
    };
    found.ok_or_else(|| {
        ApiError::NotFound(format!(
            "no conflict {id:?} (unknown, or forgotten after its retention)"
        ))
    })
}

/// The name of the token that created `id`: from this replica, or the store's record
/// (without loading the solve here); 404 when nobody knows it.
async fn owner_of(st: &AppState, id: &str) -> Result<Option<String>, ApiError> {
    if let Some(s) = st.registry.get(id) {
        return Ok(s.owner().map(str::to_string));
    }
    let Some(store) = &st.store else {
        return find(st, id).await.map(|s| s.owner().map(str::to_string));
    };
    match store.owner_of(id).await {
        Ok(Some(owner)) => Ok(owner),
        Ok(None) => find(st, id).await.map(|s| s.owner().map(str::to_string)),
        Err(StoreError::Unreachable(_)) => Err(store_unreachable()),
        Err(other) => Err(ApiError::Internal(other.to_string())),
    }
}

#[derive(Debug, Serialize)]
struct ConflictState<'a> {
    id: &'a str,
    state: &'static str,
    elapsed_ms: u64,
    deadline_s: f64,
    advisories: u64,
    best: Option<Box<serde_json::value::RawValue>>,
    done: Option<&'a DoneDto>,
    /// The conflict that superseded this one.
    #[serde(skip_serializing_if = "Option::is_none")]
    superseded_by: Option<&'a str>,
    warnings: &'a [WarningDto],
    /// Advisories the independent check refused (each a `warning` event of the stream).
    refused_advisories: usize,
    /// The latest discretisation bound, its gap against `best`.
    bound: Option<crate::wire::RungBoundDto>,
}

async fn get_conflict(
    State(st): State<AppState>,
    Param(id): Param,
    headers: HeaderMap,
    uri: axum::http::Uri,
) -> Result<Response, ApiError> {
    caller(&st, &headers, uri.query(), Scope::Read)?;
    let solve = find(&st, &id).await?;
    let body = solve.read(|log| {
        let done = log.visible_done().map(|d| &d.dto);
        serde_json::to_vec(&ConflictState {
            id: &solve.id,
            state: if done.is_some() { "done" } else { "running" },
            elapsed_ms: done.map_or_else(|| solve.elapsed_ms(), |d| d.elapsed_ms),
            deadline_s: solve.deadline_s,
            advisories: log.visible_latest().map_or(0, |a| a.seq),
            // The advisory as sent (opaque JSON: a mirrored one comes from the store).
            best: log
                .visible_latest()
                .and_then(|a| serde_json::value::RawValue::from_string(a.json.clone()).ok()),
            done,
            superseded_by: solve.superseded_by(),
            warnings: solve.warnings(),
            refused_advisories: log.visible_refused(),
            bound: log.bound_now(),
        })
    });
    let body = body.map_err(|e| ApiError::Internal(format!("cannot serialise a state: {e}")))?;
    Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
}

async fn delete_conflict(
    State(st): State<AppState>,
    Param(id): Param,
    headers: HeaderMap,
) -> Result<StatusCode, ApiError> {
    let who = caller(&st, &headers, None, Scope::Write)?;
    // Whose it is, wherever it runs (the store records the creator's name).
    who.may_act_on(owner_of(&st, &id).await?.as_deref())
        .map_err(denied)?;
    if let Some(store) = st.store.as_ref().filter(|s| !s.runs_here(&id)) {
        // Run elsewhere (or nowhere any more): its replica stops it through the store.
        match store.cancel(&id).await {
            Ok(true) => {
                tracing::info!(conflict_id = %id, "cancel sent through the event store");
                return Ok(StatusCode::NO_CONTENT);
            }
            Ok(false) => {}
            Err(_) => return Err(store_unreachable()),
        }
    }
    let solve = find(&st, &id).await?;
    if solve.cancel(CancelCause::Delete) {
        st.metrics.cancelled(CancelCause::Delete);
        tracing::info!(conflict_id = %id, "solve cancelled by delete");
    }
    Ok(StatusCode::NO_CONTENT)
}

async fn conflict_events(
    State(st): State<AppState>,
    Param(id): Param,
    headers: HeaderMap,
    uri: axum::http::Uri,
) -> Result<Response, ApiError> {
    caller(&st, &headers, uri.query(), Scope::Read)?;
    let solve = find(&st, &id).await?;
    let start = match headers.get("last-event-id") {
        None => Start::Latest,
        Some(v) => {
            let n = v
                .to_str()
                .ok()
                .and_then(|s| s.trim().parse::<u64>().ok())
                .ok_or_else(|| ApiError::BadRequest {
                    detail: "Last-Event-ID must be the seq of an advisory (a non-negative integer)"
                        .into(),
                    errors: Vec::new(),
                })?;
            Start::After(n)
        }
    };
    Ok(sse::response(
        sse::stream(solve, start, false, Arc::clone(&st.metrics)),
        None,
    ))
}

#[derive(Debug, Serialize)]
struct ExampleSummary {
    name: &'static str,
    title: &'static str,
    aircraft: usize,
}

async fn list_examples() -> Json<Vec<ExampleSummary>> {
    let list = examples::EXAMPLES
        .iter()
        .filter_map(|e| {
            // An example that does not parse is a build defect caught by its unit test;
            // leave it out rather than fail the list.
            let req = wire::parse_conflict(e.json.as_bytes()).ok()?;
            Some(ExampleSummary {
                name: e.name,
                title: e.title,
                aircraft: req.aircraft.len(),
            })
        })
        .collect();
    Json(list)
}

async fn get_example(Param(name): Param) -> Result<Response, ApiError> {
    let e =
        examples::find(&name).ok_or_else(|| ApiError::NotFound(format!("no example {name:?}")))?;
    Ok(([(header::CONTENT_TYPE, "application/json")], e.json).into_response())
}

async fn healthz() -> &'static str {
    "ok"
}

async fn readyz(State(st): State<AppState>) -> Response {
    if st.is_draining() {
        (StatusCode::SERVICE_UNAVAILABLE, "draining").into_response()
    } else if st.store.as_ref().is_some_and(|s| !s.is_healthy()) {
        (StatusCode::SERVICE_UNAVAILABLE, "event store unreachable").into_response()
    } else {
        (StatusCode::OK, "ready").into_response()
    }
}

async fn metrics_text(State(st): State<AppState>) -> Result<Response, ApiError> {
    let text = st
        .metrics
        .render()
        .map_err(|e| ApiError::Internal(format!("cannot encode metrics: {e}")))?;
    Ok(([(header::CONTENT_TYPE, metrics::CONTENT_TYPE)], text).into_response())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::auth::constant_time_eq;
    use crate::service::config::Config;
    use tower::ServiceExt;

    fn test_app(cfg: Config) -> Router {
        app(AppState::new(cfg))
    }

    async fn call(app: &Router, req: axum::http::Request<Body>) -> Response {
        app.clone().oneshot(req).await.expect("infallible")
    }

    #[tokio::test]
    async fn every_listed_route_is_routed() {
        let app = test_app(Config::default());
        for (method, path) in ROUTES {
            let uri = path.replace("{id}", "nope").replace("{name}", "crossing");
            let req = axum::http::Request::builder()
                .method(*method)
                .uri(&uri)
                .header(header::CONTENT_TYPE, "text/plain")
                .body(Body::empty())
                .expect("request");
            let resp = call(&app, req).await;
            assert_ne!(
                resp.status(),
                StatusCode::METHOD_NOT_ALLOWED,
                "{method} {path}"
            );
            let body = axum::body::to_bytes(resp.into_body(), 1 << 20)
                .await
                .expect("body");
            assert!(
                !String::from_utf8_lossy(&body).contains("no route for"),
                "{method} {path}"
            );
        }
    }

    #[tokio::test]
    async fn unknown_routes_and_methods_are_problems() {
        let app = test_app(Config::default());
        let resp = call(
            &app,
            axum::http::Request::get("/nope")
                .body(Body::empty())
                .expect("req"),
        )
        .await;
        assert_eq!(resp.status(), StatusCode::NOT_FOUND);
        assert_eq!(
            resp.headers()[header::CONTENT_TYPE],
            super::super::error::PROBLEM_JSON
        );
        let resp = call(
            &app,
            axum::http::Request::put("/v1/conflicts")
                .body(Body::empty())
                .expect("req"),
        )
        .await;
        assert_eq!(resp.status(), StatusCode::METHOD_NOT_ALLOWED);
        assert_eq!(
            resp.headers()[header::CONTENT_TYPE],
            super::super::error::PROBLEM_JSON
        );
    }

    #[tokio::test]
    async fn the_token_guards_post_and_delete() {
        let cfg = Config {
            auth_token: Some("s3cret-token".into()),
            ..Config::default()
        };
        let app = test_app(cfg);
        let post = |auth: Option<&str>| {
            let mut b = axum::http::Request::post("/v1/conflicts")
                .header(header::CONTENT_TYPE, "text/plain");
            if let Some(a) = auth {
                b = b.header(header::AUTHORIZATION, a);
            }
            b.body(Body::empty()).expect("req")
        };
        assert_eq!(
            call(&app, post(None)).await.status(),
            StatusCode::UNAUTHORIZED
        );
        assert_eq!(
            call(&app, post(Some("Bearer s3cret-tokem"))).await.status(),
            StatusCode::UNAUTHORIZED
        );
        assert_eq!(
            call(&app, post(Some("Bearer s3cret-token-longer")))
                .await
                .status(),
            StatusCode::UNAUTHORIZED
        );
        // The right token gets past authentication to the content-type check.
        assert_eq!(
            call(&app, post(Some("bearer s3cret-token"))).await.status(),
            StatusCode::UNSUPPORTED_MEDIA_TYPE
        );
        let del = axum::http::Request::delete("/v1/conflicts/x")
            .body(Body::empty())
            .expect("req");
        assert_eq!(call(&app, del).await.status(), StatusCode::UNAUTHORIZED);
        // Reads stay open.
        let get = axum::http::Request::get("/v1/examples")
            .body(Body::empty())
            .expect("req");
        assert_eq!(call(&app, get).await.status(), StatusCode::OK);
    }

    #[test]
    fn constant_time_eq_is_eq() {
        assert!(constant_time_eq(b"abcdefgh", b"abcdefgh"));
        assert!(!constant_time_eq(b"abcdefgi", b"abcdefgh"));
        assert!(!constant_time_eq(b"abcdefg", b"abcdefgh"));
        assert!(!constant_time_eq(b"abcdefgh\0", b"abcdefgh"));
        assert!(!constant_time_eq(b"", b"abcdefgh"));
    }

    #[test]
    fn accept_and_content_type_parsing() {
        let mut h = HeaderMap::new();
        h.insert(
            header::ACCEPT,
            HeaderValue::from_static("application/json, Text/Event-Stream;q=0.9"),
        );
        assert!(wants_event_stream(&h));
        h.insert(header::ACCEPT, HeaderValue::from_static("*/*"));
        assert!(!wants_event_stream(&h));
        h.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json; charset=utf-8"),
        );
        assert!(require_json(&h).is_ok());
        h.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/jsonx"),
        );
        assert!(require_json(&h).is_err());
    }
}
