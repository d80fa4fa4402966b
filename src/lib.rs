//! lumberjack: the shell around `lumberjack-core`. The HTTP service ([`service`]), the
//! offline commands ([`cli`]), the paper's experiments ([`bench`]), the ToulBar2 backend
//! ([`toulbar2`]) and the wire format they share ([`wire`]). The method itself lives in the
//! core crate, which does no I/O.

pub mod bench;
pub mod cli;
pub mod examples;
pub mod service;
pub mod toulbar2;
pub mod wire;

/// The wall-clock slack of the unit tests' timing assertions: `LUMBERJACK_TEST_SLACK_MS`, the
/// one value the integration tests read too (set in `.cargo/config.toml`; see
/// `tests/it/common/timing.rs`).
#[cfg(test)]
pub(crate) fn test_slack() -> std::time::Duration {
    let ms = std::env::var("LUMBERJACK_TEST_SLACK_MS")
        .expect("LUMBERJACK_TEST_SLACK_MS is set by .cargo/config.toml (run through cargo)");
    std::time::Duration::from_millis(ms.parse().expect("whole milliseconds"))
}
