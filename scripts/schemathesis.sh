#!/usr/bin/env bash
# Schemathesis (property-based API testing, from PyPI) against api/openapi.yaml and the
# test suites' binary (target/test-release/lumberjack), started here on 127.0.0.1 with a free
# port and stopped at the end.
#
#   scripts/schemathesis.sh            # bounded: 100 examples per operation, 300 s at most
#
# Knobs (environment): SCHEMATHESIS_MAX_EXAMPLES (100), SCHEMATHESIS_TIMEOUT_S (300: a hard
# bound on the whole run; the examples bound it well before that),
# SCHEMATHESIS_SEED (1), LUMBERJACK_BIN (test-release/lumberjack in cargo's target directory, built
# when missing).
# Installs schemathesis through scripts/install-deps.sh when it is not there.
#
# The server runs with --deadline-max-s 1, so that every solve schemathesis manages to start
# (and every event stream it asks for) ends within a second. Checks: not_a_server_error,
# status_code_conformance, content_type_conformance and response_schema_conformance. The
# event streams (text/event-stream) have no JSON body to hold against a schema; schemathesis
# checks their status and content type only (their events are checked against the schemas
# by tests/it/openapi_contract.rs). See docs/reliability.md.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

MAX_EXAMPLES="${SCHEMATHESIS_MAX_EXAMPLES:-100}"
TIMEOUT_S="${SCHEMATHESIS_TIMEOUT_S:-300}"
SEED="${SCHEMATHESIS_SEED:-1}"
source scripts/lib.sh
BIN="${LUMBERJACK_BIN:-$TEST_BIN}"

log() { printf 'schemathesis.sh: %s\n' "$*"; }

if ! python3 -c 'import schemathesis' >/dev/null 2>&1; then
    LUMBERJACK_INSTALL_SCHEMATHESIS=1 bash scripts/install-deps.sh
fi
if [ -z "${LUMBERJACK_BIN:-}" ]; then
    ensure_test_bin
fi

work="$(mktemp -d)"
"$BIN" serve --listen 127.0.0.1:0 --deadline-max-s 1 --max-concurrent-solves 2 --workers 1 \
    >"$work/stdout" 2>"$work/stderr" &
server=$!
stop() {
    if kill -0 "$server" 2>/dev/null; then
        kill -TERM "$server" 2>/dev/null || true
        # Draining waits for running solves (1 s at most here); then it must be gone.
        for _ in $(seq 50); do kill -0 "$server" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$server" 2>/dev/null || true
    fi
    wait "$server" 2>/dev/null || true
    rm -rf "$work"
}
trap stop EXIT

addr=""
for _ in $(seq 100); do
    addr="$(sed -n 's|^listening on http://||p' "$work/stdout")"
    [ -n "$addr" ] && break
    kill -0 "$server" 2>/dev/null || { cat "$work/stderr" >&2; log "the server did not start"; exit 1; }
    sleep 0.1
done
[ -n "$addr" ] || { log "no 'listening on' line"; exit 1; }
log "server on http://$addr (pid $server)"

status=0
# From the scratch directory, so that schemathesis's own cache (.schemathesis/) goes with it.
(cd "$work" && timeout "$TIMEOUT_S" python3 -m schemathesis.cli \
    --config-file "$ROOT/scripts/schemathesis.toml" run "$ROOT/api/openapi.yaml" \
    --url "http://$addr" \
    --checks not_a_server_error,status_code_conformance,content_type_conformance,response_headers_conformance,response_schema_conformance \
    --max-examples "$MAX_EXAMPLES" \
    --seed "$SEED" \
    --request-timeout 10 \
    --workers 1 \
    --generation-database none \
    --no-color \
    --warnings off) || status=$?

if grep -q 'panicked' "$work/stderr"; then
    log "the server panicked:"
    grep -A3 'panicked' "$work/stderr" >&2
    status=1
fi
if ! kill -0 "$server" 2>/dev/null; then
    log "the server died during the run"
    status=1
fi
[ "$status" -eq 0 ] && log "passed" || log "failed ($status)"
exit "$status"
