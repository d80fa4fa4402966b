//! Who may do what: bearer tokens with scopes, and whose a solve is.
//!
//! Tokens come from `--auth-tokens` (`LUMBERJACK_AUTH_TOKENS`, in `deploy/` from a Secret):
//! comma- or newline-separated `NAME:SCOPE:TOKEN` entries, `SCOPE` one of
//! - `read`: `GET` of a conflict and its event stream;
//! - `write`: that, and `POST` (the solve is then the token's: its `NAME` is recorded with
//!   it, in the event store too), and `DELETE` or `supersedes` of the token's own solves;
//! - `admin`: everything, whoever created the solve.
//!
//! The single `--auth-token` of before is an `admin` token named `default`. Without any
//! token, everything is open, which `serve` allows on a loopback address only (unless
//! `--insecure-no-auth`). The examples, the display's files, `/healthz`, `/readyz` and
//! `/metrics` need no token (the display asks for one and sends it itself).
//!
//! Tokens are compared in constant time; a token's secret never reaches a log line (only
//! its `NAME`). This module reads no files and knows no routes: it answers "may this caller
//! do this".

use axum::http::{header, HeaderMap, HeaderValue};

/// What a token allows, each scope including the ones before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Scope {
    Read,
    Write,
    Admin,
}

impl Scope {
    fn parse(s: &str) -> Option<Self> {
        match s {
            "read" => Some(Self::Read),
            "write" => Some(Self::Write),
            "admin" => Some(Self::Admin),
            _ => None,
        }
    }
}

/// One configured token.
#[derive(Clone, PartialEq, Eq)]
pub struct Token {
    /// Who it is, as recorded with the solves it creates (never secret).
    pub name: String,
    pub scope: Scope,
    secret: String,
}

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Token")
            .field("name", &self.name)
            .field("scope", &self.scope)
            .finish_non_exhaustive()
    }
}

/// A caller the tokens let in, or anyone when there are no tokens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Caller {
    /// No token is configured: the service is open.
    Anyone,
    Token {
        name: String,
        scope: Scope,
    },
}

/// Why a caller may not do what it asked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Denied {
    /// No token, or one that is not configured (401).
    Unauthenticated,
    /// A token whose scope or ownership does not allow it (403), and why.
    Forbidden(String),
}

/// The configured tokens.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tokens(Vec<Token>);

impl Tokens {
    /// Parses `NAME:SCOPE:TOKEN` entries (comma- or newline-separated; blank entries and
    /// `#` lines skipped). The error names the entry by its position and name, never the
    /// secret.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut out = Vec::new();
        let entries = text
            .split([',', '\n'])
            .map(str::trim)
            .filter(|e| !e.is_empty() && !e.starts_with('#'));
        for (i, entry) in entries.enumerate() {
            let mut parts = entry.splitn(3, ':');
            let (Some(name), Some(scope), Some(secret)) =
                (parts.next(), parts.next(), parts.next())
            else {
                return Err(format!("entry {} is not NAME:SCOPE:TOKEN", i + 1));
            };
            let scope = Scope::parse(scope).ok_or_else(|| {
                format!(
                    "entry {} ({name}): scope must be read, write or admin",
                    i + 1
                )
            })?;
            Self::check_entry(i, name, secret)?;
            if out
                .iter()
                .any(|t: &Token| t.name == name || t.secret == secret)
            {
                return Err(format!(
                    "entry {} ({name}): name or token given twice",
                    i + 1
                ));
            }
            out.push(Token {
                name: name.to_string(),
                scope,
                secret: secret.to_string(),
            });
        }
        Ok(Self(out))
    }

    fn check_entry(i: usize, name: &str, secret: &str) -> Result<(), String> {
        let name_ok = (1..=64).contains(&name.len())
            && name
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_' || b == b'.');
        if !name_ok {
            return Err(format!(
                "entry {}: the name must be 1 to 64 letters, digits, '-', '_' or '.'",
                i + 1
            ));
        }
        let secret_ok = secret.len() >= 8
            && secret.bytes().all(|b| b.is_ascii_graphic())
            && HeaderValue::from_str(&format!("Bearer {secret}")).is_ok();
        if !secret_ok {
            return Err(format!(
                "entry {} ({name}): the token must be at least 8 printable ASCII characters without spaces",
                i + 1
            ));
        }
        Ok(())
    }

    /// The tokens with `secret` added as an `admin` token named `default` (`--auth-token`).
    pub fn with_admin(mut self, secret: &str) -> Self {
        if !self.0.iter().any(|t| t.secret == secret) {
            self.0.push(Token {
                name: "default".into(),
                scope: Scope::Admin,
                secret: secret.to_string(),
            });
        }
        self
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Who sends `headers` (`Authorization: Bearer TOKEN`), or `query_token` (the
    /// `access_token` query parameter, for clients that cannot set a header), needing at
    /// least `need`.
    pub fn caller(
        &self,
        headers: &HeaderMap,
        query_token: Option<&str>,
        need: Scope,
    ) -> Result<Caller, Denied> {
        if self.0.is_empty() {
            return Ok(Caller::Anyone);
        }
        let given = bearer(headers).or(query_token).unwrap_or("");
        // Every token is compared, whatever matched, so that the time taken tells nothing.
        let found = self.0.iter().fold(None, |found, t| {
            let same = constant_time_eq(given.as_bytes(), t.secret.as_bytes());
            if same {
                Some(t)
            } else {
                found
            }
        });
        let t = found.ok_or(Denied::Unauthenticated)?;
        if t.scope < need {
            return Err(Denied::Forbidden(format!(
                "the token {:?} has the scope {:?}; this needs {:?}",
                t.name, t.scope, need
            )));
        }
        Ok(Caller::Token {
            name: t.name.clone(),
            scope: t.scope,
        })
    }
}

impl Caller {
    /// The name recorded as the owner of a solve this caller creates.
    pub fn owner(&self) -> Option<&str> {
        match self {
            Self::Anyone => None,
            Self::Token { name, .. } => Some(name),
        }
    }

    /// Whether this caller may cancel or supersede a solve created by `owner`: its creator
    /// or an admin (anyone, when the service is open; an admin only, for a solve created
    /// while it was open).
    pub fn may_act_on(&self, owner: Option<&str>) -> Result<(), Denied> {
        match self {
            Self::Anyone => Ok(()),
            Self::Token {
                scope: Scope::Admin,
                ..
            } => Ok(()),
            Self::Token { name, .. } if Some(name.as_str()) == owner => Ok(()),
            Self::Token { name, .. } => Err(Denied::Forbidden(format!(
                "the solve belongs to {}; the token {name:?} may only act on its own (or be an admin token)",
                owner.map_or_else(|| "no token".to_string(), |o| format!("{o:?}"))
            ))),
        }
    }
}

/// The token of an `Authorization: Bearer TOKEN` header.
fn bearer(headers: &HeaderMap) -> Option<&str> {
    headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| {
            let (scheme, token) = v.trim().split_once(' ')?;
            scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
        })
}

/// Compares every byte of `expected` whatever `given` holds, so that the time taken tells
/// nothing about how much of a guess was right. (A length mismatch is still refused; the
/// length of the token is not the secret.)
pub fn constant_time_eq(given: &[u8], expected: &[u8]) -> bool {
    let mut diff = u8::from(given.len() != expected.len());
    for (i, &e) in expected.iter().enumerate() {
        diff |= given.get(i).copied().unwrap_or(0) ^ e;
    }
    diff == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn headers(token: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(
            header::AUTHORIZATION,
            HeaderValue::from_str(&format!("Bearer {token}")).expect("header"),
        );
        h
    }

    #[test]
    fn scopes_and_owners() {
        let t = Tokens::parse(
            "ops:admin:admin-secret-1, acc:write:write-secret-1\nview:read:read-secret-1",
        )
        .expect("valid");
        assert_eq!(t.len(), 3);
        let none = HeaderMap::new();
        assert_eq!(
            t.caller(&none, None, Scope::Read),
            Err(Denied::Unauthenticated)
        );
        assert_eq!(
            t.caller(&headers("nope-nope-nope"), None, Scope::Read),
            Err(Denied::Unauthenticated)
        );
        let view = t
            .caller(&none, Some("read-secret-1"), Scope::Read)
            .expect("read");
        assert_eq!(view.owner(), Some("view"));
        assert!(matches!(
            t.caller(&headers("read-secret-1"), None, Scope::Write),
            Err(Denied::Forbidden(_))
        ));
        let acc = t
            .caller(&headers("write-secret-1"), None, Scope::Write)
            .expect("write");
        assert_eq!(acc.may_act_on(Some("acc")), Ok(()));
        assert!(matches!(
            acc.may_act_on(Some("other")),
            Err(Denied::Forbidden(_))
        ));
        assert!(matches!(acc.may_act_on(None), Err(Denied::Forbidden(_))));
        let ops = t
            .caller(&headers("admin-secret-1"), None, Scope::Write)
            .expect("admin");
        assert_eq!(ops.may_act_on(Some("acc")), Ok(()));
        let open = Tokens::default();
        assert_eq!(open.caller(&none, None, Scope::Admin), Ok(Caller::Anyone));
        assert_eq!(Caller::Anyone.may_act_on(Some("acc")), Ok(()));
    }

    #[test]
    fn bad_entries_are_refused_without_echoing_the_secret() {
        for (text, says) in [
            ("ops:admin", "NAME:SCOPE:TOKEN"),
            ("ops:root:long-enough-secret", "scope"),
            ("ops:read:short", "at least 8"),
            ("o p:read:long-enough-secret", "name"),
            (
                "a:read:long-enough-secret,a:write:other-long-secret",
                "twice",
            ),
        ] {
            let e = Tokens::parse(text).expect_err(text);
            assert!(e.contains(says), "{text}: {e}");
            assert!(!e.contains("long-enough-secret"), "{e}");
        }
        let dbg = format!(
            "{:?}",
            Tokens::parse("ops:admin:admin-secret-1").expect("valid")
        );
        assert!(!dbg.contains("admin-secret-1"), "{dbg}");
    }
}
