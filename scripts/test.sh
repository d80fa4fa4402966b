#!/usr/bin/env bash
# The project's test command (see README): dependencies, Rust tests, then browser tests.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

# The machine has 2 cores; keep cargo from oversubscribing it.
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"
export RUST_BACKTRACE="${RUST_BACKTRACE:-1}"

echo "test.sh: installing dependencies"
bash scripts/install-deps.sh

echo "test.sh: cargo test --release --workspace --all-targets"
cargo test --release --workspace --all-targets

if [ -f tests/browser/package.json ]; then
    # `cargo test` above built target/release/lumberjack for the integration tests; a separate
    # `cargo build` would rebuild every dependency with other features (minutes on 2 cores).
    if [ ! -x target/release/lumberjack ]; then
        echo "test.sh: cargo build --release --bin lumberjack"
        cargo build --release --bin lumberjack
    fi

    # For the browser tests: the server binary to spawn and the browser to drive.
    export LUMBERJACK_BIN="${LUMBERJACK_BIN:-$ROOT/target/release/lumberjack}"
    if command -v chromium >/dev/null 2>&1; then
        export CHROMIUM_PATH="${CHROMIUM_PATH:-$(command -v chromium)}"
        export PUPPETEER_EXECUTABLE_PATH="${PUPPETEER_EXECUTABLE_PATH:-$CHROMIUM_PATH}"
    fi

    # Equivalent to `node --test tests/browser/`, run from inside the directory so that
    # node's default test-file patterns behave the same on every Node version and
    # tests/browser/node_modules is skipped.
    echo "test.sh: node --test tests/browser/"
    (cd tests/browser && timeout 600 node --test)
fi

echo "test.sh: all tests passed"
