# Sourced by the test scripts (scripts/test.sh, scripts/test-slow.sh, scripts/schemathesis.sh,
# scripts/closed-loop.sh): one build profile, one binary, one way to run the Rust tests.
#
#   PROFILE          the cargo profile every test build uses (Cargo.toml: release, no LTO)
#   TARGET_DIR       cargo's target directory (target/ unless CARGO_TARGET_DIR moves it)
#   TEST_BIN         the service binary of that profile, built by the test run itself
#   ensure_test_bin  builds TEST_BIN when it is not there yet
#   nextest ARGS     cargo nextest run with the profile, then the slowest ten tests
#   service_url LOG PID  the address a background `lumberjack serve` printed in LOG

# 2-core machine: keep cargo from oversubscribing it.
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"
export RUST_BACKTRACE="${RUST_BACKTRACE:-1}"

PROFILE=test-release
TARGET_DIR="$(cargo metadata --format-version 1 --no-deps \
    | python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
TEST_BIN="$TARGET_DIR/$PROFILE/lumberjack"

ensure_test_bin() {
    if [ ! -x "$TEST_BIN" ]; then
        echo "cargo build --profile $PROFILE --bin lumberjack"
        cargo build --profile "$PROFILE" --bin lumberjack
    fi
}

# cargo-nextest comes with the machine's toolchain; a machine without it gets it once.
ensure_nextest() {
    if ! cargo nextest --version >/dev/null 2>&1; then
        echo "cargo install cargo-nextest --locked"
        cargo install cargo-nextest --locked
    fi
}

# `nextest NEXTEST_PROFILE [ARGS...]`: the Rust tests of one tier (.config/nextest.toml), then
# the slowest ten of them from the run's JUnit report, whether the run passed or not.
nextest() {
    local profile="$1"
    shift
    ensure_nextest
    local status=0
    cargo nextest run --workspace --cargo-profile "$PROFILE" --profile "$profile" "$@" || status=$?
    python3 "$(dirname "${BASH_SOURCE[0]}")/slowest-tests.py" \
        "$TARGET_DIR/nextest/$profile/junit.xml" 10 || true
    return "$status"
}

# The address a `lumberjack serve` started in the background (process PID) prints in LOG,
# waited for up to 10 s; fails, with LOG on stderr, when the service dies or prints none.
service_url() {
    local log_file="$1" pid="$2" url=""
    for _ in $(seq 1 100); do
        url="$(sed -n 's/^listening on \(http:\/\/127\.0\.0\.1:[0-9]*\).*/\1/p' "$log_file" | head -n 1)"
        if [ -n "$url" ]; then
            echo "$url"
            return 0
        fi
        if ! kill -0 "$pid" 2>/dev/null; then
            cat "$log_file" >&2
            echo "the service did not start" >&2
            return 1
        fi
        sleep 0.1
    done
    echo "the service printed no address" >&2
    return 1
}
