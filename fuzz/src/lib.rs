//! The property every fuzz input must keep, shared by the libFuzzer target
//! (`fuzz_targets/parse_conflict.rs`), the libFuzzer-free `replay` harness and the
//! integration test `tests/it/reliability.rs` (which includes this file as a module).
//!
//! Given any bytes as a request body, [`check`] runs the edge's whole path from bytes to a
//! validated conflict, `wire::parse_request` (that is `wire::parse_conflict`,
//! `deadline_s` and `to_conflict`), and asserts:
//! - it never panics (the fuzzer's own oracle);
//! - a refusal maps to a 4xx `ApiError`, never a 5xx;
//! - its pointer is a well-formed RFC 6901 pointer and, when the body is JSON, names a field
//!   whose parent exists in the document (the field itself may be the one that is missing);
//! - an accepted request is accepted again once serialised back to JSON.
//!
//! It knows nothing of HTTP beyond the status an error maps to, and does no I/O.

use lumberjack::service::error::ApiError;
use lumberjack::wire::{parse_request, RequestError};
use lumberjack_core::model::Limits;
use serde_json::Value;

/// The limits the fuzzed edge runs with: the service's defaults.
pub const MAX_DEADLINE_S: f64 = 20.0;

/// What became of an input: for the harness's statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Accepted,
    /// 400: not JSON, or not UTF-8.
    Syntax,
    /// 422: JSON, but not a conflict document.
    Shape,
    /// 422: a conflict that cannot be flown.
    Semantic,
}

/// What the edge makes of `data`, without asserting anything.
pub fn classify(data: &[u8]) -> Verdict {
    match parse_request(data, MAX_DEADLINE_S, &Limits::default()) {
        Ok(_) => Verdict::Accepted,
        Err(RequestError::Syntax(_)) => Verdict::Syntax,
        Err(RequestError::Shape(_)) => Verdict::Shape,
        Err(RequestError::Semantic(_)) => Verdict::Semantic,
    }
}

/// Runs the edge on `data` and asserts its properties; panics when one is broken.
pub fn check(data: &[u8]) -> Verdict {
    match parse_request(data, MAX_DEADLINE_S, &Limits::default()) {
        Ok(parsed) => {
            let req = parsed.request;
            // Written back out, it is accepted again. (Not always bit for bit the same: without
            // its `float_roundtrip` feature serde_json may round a long decimal one ulp off.)
            let again = serde_json::to_vec(&req).expect("an accepted request serialises");
            let back = parse_request(&again, MAX_DEADLINE_S, &Limits::default());
            assert!(
                back.is_ok(),
                "accepted, then refused once re-serialised: {back:?}"
            );
            Verdict::Accepted
        }
        Err(e) => {
            assert_refusal(data, &e);
            match e {
                RequestError::Syntax(_) => Verdict::Syntax,
                RequestError::Shape(_) => Verdict::Shape,
                RequestError::Semantic(_) => Verdict::Semantic,
            }
        }
    }
}

/// The properties of a refusal of `data`.
pub fn assert_refusal(data: &[u8], e: &RequestError) {
    let status = ApiError::from(e.clone()).status();
    assert!(status.is_client_error(), "{e} maps to {status}");
    let pointer = &e.field().pointer;
    assert!(
        well_formed_pointer(pointer),
        "bad pointer {pointer:?} ({e})"
    );
    assert!(!e.field().reason.is_empty(), "no reason given ({e})");
    if matches!(e, RequestError::Syntax(_)) {
        return;
    }
    // Shape and semantic errors are about a JSON document: the pointer leads into it.
    assert!(
        is_json(data),
        "a shape error about a body that is not JSON ({e})"
    );
    let Ok(doc) = serde_json::from_slice::<Value>(data) else {
        // JSON by the grammar, but with a number beyond f64 (`1e400`) that `Value` refuses
        // to hold: nothing to follow the pointer into.
        return;
    };
    assert!(
        pointer_parent_exists(&doc, pointer),
        "{pointer:?} leads nowhere in the document ({e})"
    );
}

/// Whether `data` is one JSON document by the grammar (numbers of any size, as RFC 8259
/// allows), at any depth (serde_json skips values iteratively).
pub fn is_json(data: &[u8]) -> bool {
    let mut de = serde_json::Deserializer::from_slice(data);
    serde::de::Deserialize::deserialize(&mut de)
        .map(|_: serde::de::IgnoredAny| ())
        .and_then(|()| de.end())
        .is_ok()
}

/// RFC 6901: empty, or `/`-separated segments where `~` is only ever `~0` or `~1`.
pub fn well_formed_pointer(p: &str) -> bool {
    if p.is_empty() {
        return true;
    }
    let Some(rest) = p.strip_prefix('/') else {
        return false;
    };
    rest.split('/').all(|seg| {
        let b = seg.as_bytes();
        b.iter()
            .enumerate()
            .all(|(i, &c)| c != b'~' || matches!(b.get(i + 1), Some(b'0' | b'1')))
    })
}

/// Whether the object or array holding the field `p` names exists in `doc` (so that a
/// missing field is still named at the right place).
pub fn pointer_parent_exists(doc: &Value, p: &str) -> bool {
    let parent = p.rfind('/').map_or("", |k| &p[..k]);
    doc.pointer(parent).is_some()
}

/// A small deterministic generator (xorshift64*), so that the harness needs no crate.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// Hostile tokens spliced into documents: numbers JSON cannot hold or that no aircraft flies,
/// NaN spelled every way, wrong types, deep nesting, broken UTF-8.
pub const HOSTILE: &[&str] = &[
    "1e400",
    "-1e400",
    "1e308",
    "-1e308",
    "4.9e-324",
    "-0",
    "0",
    "-1",
    "18446744073709551616",
    "-9223372036854775809",
    "123456789012345678901234567890",
    "NaN",
    "\"NaN\"",
    "\"nan\"",
    "\"Infinity\"",
    "\"-Infinity\"",
    "Infinity",
    "null",
    "true",
    "\"\"",
    "[]",
    "{}",
    "\"\u{0}\"",
    "\"\\ud800\"",
    "\"\u{1F6E9}\u{FE0F}\"",
    "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]",
    "{\"a\":{\"a\":{\"a\":{\"a\":{\"a\":{\"a\":{}}}}}}}",
];

/// One random mutation of `seed_doc` (bytes of a JSON document): a hostile token in place of
/// a value, a byte flipped, removed or inserted (invalid UTF-8 included), a key duplicated,
/// the document cut short or nested deeply.
pub fn mutate(seed_doc: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut out = seed_doc.to_vec();
    let rounds = 1 + rng.below(3);
    for _ in 0..rounds {
        if out.is_empty() {
            out.extend_from_slice(b"{}");
        }
        let at = rng.below(out.len());
        match rng.below(9) {
            // Replace the value after a `:` with a hostile token.
            0 | 1 => {
                if let Some(colon) = out[at..].iter().position(|&c| c == b':') {
                    let start = at + colon + 1;
                    let end = out[start..]
                        .iter()
                        .position(|&c| c == b',' || c == b'}' || c == b']')
                        .map_or(out.len(), |k| start + k);
                    let token = HOSTILE[rng.below(HOSTILE.len())].as_bytes();
                    out.splice(start..end, token.iter().copied());
                }
            }
            2 => out[at] = rng.next_u64() as u8,
            3 => {
                out.remove(at);
            }
            4 => out.insert(at, [0xff, 0xfe, 0xc0, 0x80, 0xed][rng.below(5)]),
            // Duplicate the key-value pair that starts after the next `{`.
            5 => {
                if let Some(brace) = out[at..].iter().position(|&c| c == b'{') {
                    let start = at + brace + 1;
                    if let Some(comma) = out[start..].iter().position(|&c| c == b',') {
                        let pair: Vec<u8> = out[start..=start + comma].to_vec();
                        out.splice(start..start, pair);
                    }
                }
            }
            6 => out.truncate(at),
            7 => {
                let depth = 1 + rng.below(4000);
                let mut nested = vec![b'['; depth];
                nested.extend(std::iter::repeat_n(b']', depth));
                out.splice(at..at, nested);
            }
            _ => {
                let token = HOSTILE[rng.below(HOSTILE.len())].as_bytes();
                out.splice(at..at, token.iter().copied());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pointers() {
        assert!(well_formed_pointer(""));
        assert!(well_formed_pointer("/aircraft/0/speed_kt"));
        assert!(well_formed_pointer("/a~0b/c~1d"));
        assert!(!well_formed_pointer("aircraft"));
        assert!(!well_formed_pointer("/a~2"));
        let doc: Value = serde_json::json!({"aircraft": [{"callsign": "A"}]});
        assert!(pointer_parent_exists(&doc, "/aircraft/0/speed_kt"));
        assert!(pointer_parent_exists(&doc, ""));
        assert!(!pointer_parent_exists(&doc, "/aircraft/3/speed_kt"));
    }
}
