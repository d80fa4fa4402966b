#!/usr/bin/env bash
# The project's test command (README): the fast tier. Every unit and property test and every
# integration test that needs no long real-time stream (.config/nextest.toml: the tests not
# named slow_), then the browser tests of the display. The slow tier is scripts/test-slow.sh;
# .ci/run runs both.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source scripts/lib.sh

echo "test.sh: installing dependencies"
bash scripts/install-deps.sh
# redis-server, for tests/it/replicas.rs (several replicas on a shared event store).
bash scripts/store.sh install

echo "test.sh: cargo nextest run --workspace --cargo-profile $PROFILE (the fast tier)"
nextest default

if [ -f tests/browser/package.json ]; then
    # The binary the Rust tests were built with (CARGO_BIN_EXE_lumberjack): no second build.
    ensure_test_bin
    export LUMBERJACK_BIN="${LUMBERJACK_BIN:-$TEST_BIN}"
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

echo "test.sh: the fast tier passed in ${SECONDS} s"
