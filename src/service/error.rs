//! The one error type of the HTTP edge, [`ApiError`], and its `application/problem+json`
//! body (RFC 9457): `{type, title, status, detail, errors: [{pointer, reason}]}`. 4xx say
//! which field and why; 5xx are opaque to the client and logged here. Every rejection the
//! service gives, including unknown routes and methods, goes through this type, so a client
//! never sees axum's plain-text rejections. Once SSE headers are sent, errors are `error`
//! events instead (see `sse`). This module knows nothing of solves.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use crate::wire::{FieldError, RequestError};

/// The media type of problem details.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// Why a request was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ApiError {
    /// 400: not JSON, or a header that cannot be read.
    #[error("{detail}")]
    BadRequest {
        detail: String,
        errors: Vec<FieldError>,
    },
    /// 401: POST and DELETE need the configured bearer token.
    #[error("missing or wrong bearer token")]
    Unauthorized,
    /// 403: a known token that may not do this (its scope, or another token's solve).
    #[error("{0}")]
    Forbidden(String),
    /// 404: an unknown conflict or example.
    #[error("{0}")]
    NotFound(String),
    /// 404: no route has this path.
    #[error("no route for {0}")]
    NoRoute(String),
    /// 405: the path exists, not with this method.
    #[error("method {method} is not allowed on {path}")]
    MethodNotAllowed { method: String, path: String },
    /// 408: the body did not arrive in time.
    #[error("the request body was not received within {0} s")]
    BodyTimeout(u64),
    /// 413.
    #[error("the request body is larger than {limit_bytes} bytes")]
    PayloadTooLarge { limit_bytes: usize },
    /// 415.
    #[error("{0}")]
    UnsupportedMediaType(String),
    /// 422: JSON, but not a conflict that can be solved.
    #[error("{detail}")]
    Unprocessable {
        detail: String,
        errors: Vec<FieldError>,
    },
    /// 503: saturated or draining; retry after this many seconds.
    #[error("{detail}")]
    Unavailable { detail: String, retry_after_s: u64 },
    /// 500: logged with its cause; the client only learns that it happened.
    #[error("internal error: {0}")]
    Internal(String),
}

#[derive(Debug, Serialize)]
struct Problem<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    title: &'a str,
    status: u16,
    detail: String,
    errors: &'a [FieldError],
}

impl ApiError {
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::BadRequest { .. } => StatusCode::BAD_REQUEST,
            ApiError::Unauthorized => StatusCode::UNAUTHORIZED,
            ApiError::Forbidden(_) => StatusCode::FORBIDDEN,
            ApiError::NotFound(_) | ApiError::NoRoute(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed { .. } => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::BodyTimeout(_) => StatusCode::REQUEST_TIMEOUT,
            ApiError::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::Unprocessable { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::Unavailable { .. } => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn errors(&self) -> &[FieldError] {
        match self {
            ApiError::BadRequest { errors, .. } | ApiError::Unprocessable { errors, .. } => errors,
            _ => &[],
        }
    }
}

impl From<RequestError> for ApiError {
    fn from(e: RequestError) -> Self {
        match e {
            RequestError::Syntax(f) => ApiError::BadRequest {
                detail: "the body is not well-formed JSON".into(),
                errors: vec![f],
            },
            RequestError::Shape(f) => ApiError::Unprocessable {
                detail: "the body is JSON but not a conflict document".into(),
                errors: vec![f],
            },
            RequestError::Semantic(f) => ApiError::Unprocessable {
                detail: "the conflict cannot be resolved as given".into(),
                errors: vec![f],
            },
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        let detail = match &self {
            ApiError::Internal(cause) => {
                tracing::error!(cause = %cause, "internal error");
                "internal error; it has been logged".to_string()
            }
            other => other.to_string(),
        };
        let problem = Problem {
            kind: "about:blank",
            title: status.canonical_reason().unwrap_or("Error"),
            status: status.as_u16(),
            detail,
            errors: self.errors(),
        };
        // Serialising plain strings and numbers cannot fail; fall back to a fixed body anyway.
        let body = serde_json::to_vec(&problem).unwrap_or_else(|_| {
            br#"{"type":"about:blank","title":"Error","status":500,"detail":"","errors":[]}"#
                .to_vec()
        });
        let mut resp = (status, body).into_response();
        let headers = resp.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        match &self {
            ApiError::Unavailable { retry_after_s, .. } => {
                headers.insert(header::RETRY_AFTER, HeaderValue::from(*retry_after_s));
            }
            ApiError::Unauthorized => {
                headers.insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            }
            _ => {}
        }
        resp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    async fn body_json(resp: Response) -> serde_json::Value {
        let bytes = axum::body::to_bytes(resp.into_body(), 1 << 16)
            .await
            .expect("body");
        serde_json::from_slice(&bytes).expect("json")
    }

    #[tokio::test]
    async fn problems_carry_status_pointer_and_headers() {
        let e = ApiError::from(RequestError::Semantic(FieldError {
            pointer: "/aircraft/0/speed_kt".into(),
            reason: "must be > 0".into(),
        }));
        let resp = e.into_response();
        assert_eq!(resp.status(), StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(resp.headers()[header::CONTENT_TYPE], PROBLEM_JSON);
        let v = body_json(resp).await;
        assert_eq!(v["status"], 422);
        assert_eq!(v["errors"][0]["pointer"], "/aircraft/0/speed_kt");

        let resp = ApiError::Unavailable {
            detail: "busy".into(),
            retry_after_s: 3,
        }
        .into_response();
        assert_eq!(resp.headers()[header::RETRY_AFTER], "3");

        let resp = ApiError::Internal("secret cause".into()).into_response();
        let v = body_json(resp).await;
        assert!(!v["detail"].as_str().unwrap_or_default().contains("secret"));
    }
}
