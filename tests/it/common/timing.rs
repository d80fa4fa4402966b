//! Time in the tests: the one wall-clock slack every timing assertion allows, waiting for a
//! condition, and the lock that keeps solves of different tests off the 2 cores at once.

use std::time::{Duration, Instant};

/// The wall-clock tolerance of every timing assertion in the suite: how late something may
/// be on a busy 2-core machine (both cores compiling or solving) and still count as on time.
/// `LUMBERJACK_TEST_SLACK_MS` (set in `.cargo/config.toml`, read by the unit tests as well);
/// no assertion in the suite is tighter. A test whose failure mode is "late by less than the
/// slack" cannot fail, so each one makes the wrong behaviour take several slacks.
pub fn slack() -> Duration {
    let ms = std::env::var("LUMBERJACK_TEST_SLACK_MS")
        .expect("LUMBERJACK_TEST_SLACK_MS is set by .cargo/config.toml (run through cargo)");
    Duration::from_millis(
        ms.parse()
            .expect("LUMBERJACK_TEST_SLACK_MS is whole milliseconds"),
    )
}

/// Polls `pred` every 5 ms until it holds or `limit` passes; returns the time it took.
pub async fn wait_for<F, Fut>(limit: Duration, mut pred: F) -> Option<Duration>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = bool>,
{
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if pred().await {
            return Some(t0.elapsed());
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    None
}

/// Held by every test that runs solves, so that a test timing a deadline does not share the
/// 2 cores with another test's search. A file lock (`flock`), so that it holds across the
/// processes of `cargo nextest` (one per test) as well as across the threads of `cargo test`.
pub struct SolveLock {
    _file: std::fs::File,
}

/// What [`solves`] prints once it holds the lock; `scripts/slowest-tests.py` reads it from the
/// JUnit report and subtracts the wait, so that the slowest tests listed are the slow ones,
/// not the ones that queued longest.
pub const LOCK_WAIT_LINE: &str = "solve lock: waited";

/// Waits for [`SolveLock`], and says how long it waited ([`LOCK_WAIT_LINE`]).
pub async fn solves() -> SolveLock {
    let t0 = Instant::now();
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("lumberjack-solves.lock");
    tokio::task::spawn_blocking(move || {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        file.lock().expect("flock");
        SolveLock { _file: file }
    })
    .await
    .inspect(|_| eprintln!("{LOCK_WAIT_LINE} {:.3} s", t0.elapsed().as_secs_f64()))
    .expect("the lock task")
}
