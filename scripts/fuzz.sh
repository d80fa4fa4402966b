#!/usr/bin/env bash
# Fuzzes the request edge (fuzz/: `service::routes::parse_request`, that is
# `wire::parse_conflict` then `to_conflict`) for a bounded time, in process (no network).
#
#   scripts/fuzz.sh            # 30 s of libFuzzer through cargo-fuzz
#   scripts/fuzz.sh 300        # five minutes
#
# cargo-fuzz needs nightly features; the stable toolchain lends them with RUSTC_BOOTSTRAP=1,
# and `-s none` skips AddressSanitizer (the code under test is safe Rust; coverage guidance
# is what matters). New corpus entries go to a scratch directory, not into the seeds under
# fuzz/corpus/parse_conflict; a crash is written to fuzz/artifacts/parse_conflict/.
# Without cargo-fuzz (or when its build fails), the libFuzzer-free harness `replay` runs the
# same check on seeded mutations instead, built with a plain `cargo build`.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT/fuzz"
SECONDS_BUDGET="${1:-30}"
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"

LUMBERJACK_INSTALL_CARGO_FUZZ=1 bash "$ROOT/scripts/install-deps.sh" >/dev/null || true

if cargo fuzz --version >/dev/null 2>&1 \
    && RUSTC_BOOTSTRAP=1 cargo fuzz build -s none parse_conflict; then
    scratch="$(mktemp -d)"
    trap 'rm -rf "$scratch"' EXIT
    echo "fuzz.sh: cargo fuzz run parse_conflict for ${SECONDS_BUDGET} s"
    RUSTC_BOOTSTRAP=1 cargo fuzz run -s none parse_conflict "$scratch" corpus/parse_conflict -- \
        -max_total_time="$SECONDS_BUDGET" -max_len=65536 -rss_limit_mb=2048 -timeout=10 \
        -print_final_stats=1
else
    echo "fuzz.sh: cargo-fuzz unavailable; the libFuzzer-free replay harness instead"
    cargo run --release --bin replay -- --seconds "$SECONDS_BUDGET" corpus/parse_conflict
fi
