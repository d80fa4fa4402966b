#!/usr/bin/env bash
# The slow tier (README): what needs long real-time streams, load, or several processes under
# load, each bounded in time and on 127.0.0.1 only. .ci/run runs it after the fast tier.
#
#   1. the Rust tests named slow_ (.config/nextest.toml, profile slow: one at a time): full
#      20 s streams, the minute of load on one server and through three replicas on Redis
#   2. schemathesis: the API against api/openapi.yaml
#   3. BlueSky in closed loop (scripts/closed-loop.sh --vertical), then the Monte Carlo's seeded
#      sample (scripts/monte-carlo.sh --sample: ten lumberjack runs with noise, wind error, late
#      and slow pilots; no loss in a run inside the assumptions)
#   4. the fuel tables against OpenAP on the examples' advisories (scripts/fuel-check.sh)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source scripts/lib.sh

echo "test-slow.sh: installing dependencies"
LUMBERJACK_INSTALL_SCHEMATHESIS=1 bash scripts/install-deps.sh
bash scripts/store.sh install

step() {
    local t0=$SECONDS
    echo "test-slow.sh: $*"
    "$@"
    echo "test-slow.sh: $1 took $((SECONDS - t0)) s"
}

step nextest slow
ensure_test_bin
export LUMBERJACK_BIN="${LUMBERJACK_BIN:-$TEST_BIN}"
step scripts/schemathesis.sh
# One BlueSky process at a time in CI: with two, the service's 2 s solves get less of the two
# cores, and one such run (climb-crossing, orders 10 s late) passed at 4.999 NM / 999 ft
# (issue 23's note). Two at once stays a local option (LUMBERJACK_CLOSED_LOOP_JOBS=2).
LUMBERJACK_CLOSED_LOOP_JOBS="${LUMBERJACK_CLOSED_LOOP_JOBS:-1}" step scripts/closed-loop.sh --vertical
step scripts/monte-carlo.sh --sample
step scripts/fuel-check.sh

echo "test-slow.sh: the slow tier passed in ${SECONDS} s"
