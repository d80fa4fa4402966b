#!/usr/bin/env bash
# The project's test command (see README): dependencies, Rust tests, then browser tests.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

# The machine has 2 cores; keep cargo from oversubscribing it.
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"
export RUST_BACKTRACE="${RUST_BACKTRACE:-1}"

# The non-null values of `field` in the JSON lines on stdin (cargo's messages), one a line.
# Node parses them: the browser tests below need it anyway.
json_field() {
    node -e '
        const field = process.argv[1];
        let text = "";
        process.stdin.on("data", (d) => (text += d)).on("end", () => {
            for (const line of text.split("\n")) {
                if (!line.startsWith("{")) continue;
                const v = JSON.parse(line)[field];
                if (v !== undefined && v !== null) console.log(v);
            }
        });' "$1"
}

echo "test.sh: installing dependencies"
bash scripts/install-deps.sh
# redis-server, for tests/replicas.rs (several replicas on a shared event store).
bash scripts/store.sh install

echo "test.sh: cargo test --release --workspace --all-targets --no-fail-fast"
# --no-fail-fast: one red binary must not hide the others in the log.
cargo test --release --workspace --all-targets --no-fail-fast

if [ -f tests/browser/package.json ]; then
    # `cargo test` above built the release binary for the integration tests, in cargo's target
    # directory: `target/` unless CARGO_TARGET_DIR or the cargo config moves it, so ask cargo.
    # A separate `cargo build` would rebuild every dependency with other features (minutes on
    # 2 cores): only when the binary is not there, and then cargo says where it put it.
    target_dir="$(cargo metadata --format-version 1 --no-deps | json_field target_directory)"
    bin="$target_dir/release/lumberjack"
    if [ ! -x "$bin" ]; then
        echo "test.sh: cargo build --release --bin lumberjack"
        bin="$(cargo build --release --bin lumberjack --message-format=json-render-diagnostics \
            | json_field executable | tail -n 1)"
    fi

    # For the browser tests: the server binary to spawn and the browser to drive.
    export LUMBERJACK_BIN="${LUMBERJACK_BIN:-$bin}"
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
