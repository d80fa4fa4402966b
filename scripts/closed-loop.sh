#!/usr/bin/env bash
# lumberjack in closed loop with BlueSky (issue 12): BlueSky flies, detects, and lumberjack
# resolves; every figure comes from BlueSky's own states (clients/bluesky/README.md).
#
#   scripts/closed-loop.sh                 # the CI part: five scenarios, about 10 minutes on 2 busy cores
#   scripts/closed-loop.sh --full          # also the seeded 30-aircraft sector hour with wind (about 40 more minutes)
#   scripts/closed-loop.sh --vertical      # also the level-change scenarios (issue 13: vertical_orders on)
#   scripts/closed-loop.sh --demo          # the crossing alone, with lumberjack, every order printed
#   scripts/closed-loop.sh crossing head-on   # some scenarios (clients/bluesky/scenarios/NAME.scn)
#   scripts/closed-loop.sh --labels --vertical  # the controller's choice (issue 24): each label flown
#
# --labels flies lumberjack once per label on time (the least-fuel advisories, then each of
# LUMBERJACK_CLOSED_LOOP_LABELS: the latest alternative of that label, the advisories when the
# label never came), MVP and no resolution, and writes the per-label table into
# docs/alternatives.md (not docs/closed-loop.md), the JSON into target/closed-loop/labels/.
#
# Installs BlueSky and OpenAP (pinned) in target/closed-loop-venv, builds the release binary if
# it is missing, starts it on a free port of 127.0.0.1, and flies each scenario headless four
# ways in one BlueSky process, LUMBERJACK_CLOSED_LOOP_JOBS (2) such processes at once: lumberjack with its orders executed on time, lumberjack with every
# order executed LUMBERJACK_CLOSED_LOOP_LATE_S (10) late, BlueSky's MVP (ASAS ON, RESO MVP),
# and no resolution; BlueSky's OpenAP performance envelope is on throughout. Writes the table
# into docs/closed-loop.md (between its markers) and the per-run JSON into
# target/closed-loop/results/.
#
# Exits 1 when a lumberjack run loses separation (closer than 5 NM while within 1,000 ft),
# receives an order timed before its advisory's emission + reaction_s, has a request fail or
# an aircraft never reach its exit, or flies no climb/descend order in a vertical scenario
# (one whose .scn asks for `"vertical_orders": true`; their rows go to a table of their own). That is enforced against every service that promises
# orders reaction_s ahead: API v2 (state_time, `at`, `assumptions`) or the v1 that takes
# reaction_s, execution_delay_s and bank_deg (detected from the server, or
# LUMBERJACK_CLOSED_LOOP_API=v2|v1+execution); against a plain v1 the figures are written and
# reported but do not fail (LUMBERJACK_CLOSED_LOOP_STRICT=on to enforce anyway). The
# requests assume reaction 10 s, execution delay 10 s, bank 25 degrees (BlueSky's own).
#
# Environment: LUMBERJACK_CLOSED_LOOP_JOBS (2: BlueSky processes at once; each holds its
# simulation while a solve runs, so a second one uses the core the first leaves idle; not
# niced: on a shared machine a niced BlueSky lost its core to every other build, 4 times
# slower),
# LUMBERJACK_CLOSED_LOOP_DEADLINE_S (2), LUMBERJACK_CLOSED_LOOP_LATE_S (10),
# LUMBERJACK_CLOSED_LOOP_API (auto|v1|v1+execution|v2), LUMBERJACK_CLOSED_LOOP_STRICT (auto|on|off),
# LUMBERJACK_CLOSED_LOOP_TURNS (true: a turn's heading_deg made true with the plan's own
# breakpoints; absolute: heading_deg as it is),
# LUMBERJACK_BIN (target/test-release/lumberjack, the test suites' build).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

VENV="$ROOT/target/closed-loop-venv"
OUT="$ROOT/target/closed-loop"
CLIENT="$ROOT/clients/bluesky"
source scripts/lib.sh
BIN="${LUMBERJACK_BIN:-$TEST_BIN}"
DEADLINE_S="${LUMBERJACK_CLOSED_LOOP_DEADLINE_S:-2}"
LATE_S="${LUMBERJACK_CLOSED_LOOP_LATE_S:-10}"
API="${LUMBERJACK_CLOSED_LOOP_API:-auto}"
STRICT="${LUMBERJACK_CLOSED_LOOP_STRICT:-auto}"
TURNS="${LUMBERJACK_CLOSED_LOOP_TURNS:-true}"
JOBS="${LUMBERJACK_CLOSED_LOOP_JOBS:-2}"
LABELS="${LUMBERJACK_CLOSED_LOOP_LABELS:-fewest-clearances,horizontal-only,vertical-only,speed-only}"
CI_SCENARIOS=(crossing head-on four-way roundabout-8 climb-crossing)
VERTICAL_SCENARIOS=(vertical-head-on vertical-crossing vertical-crossing-pair)

log() { printf 'closed-loop: %s\n' "$*"; }

ARGS="$*"
mode=ci
vertical=()
scenarios=()
labels=off
for arg in "$@"; do
    case "$arg" in
        --labels) labels=on ;;
        --full) mode=full ;;
        --vertical) vertical=("${VERTICAL_SCENARIOS[@]}") ;;
        --demo) mode=demo ;;
        -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        -*) echo "closed-loop.sh: unknown flag $arg" >&2; exit 2 ;;
        *) scenarios+=("$arg") ;;
    esac
done
if [ "${#scenarios[@]}" -eq 0 ]; then
    case "$mode" in
        ci) scenarios=("${CI_SCENARIOS[@]}" "${vertical[@]}") ;;
        full) scenarios=("${CI_SCENARIOS[@]}" "${vertical[@]}" sector-hour) ;;
        demo) scenarios=(crossing) ;;
    esac
fi
for s in "${scenarios[@]}"; do
    [ -f "$CLIENT/scenarios/$s.scn" ] || { echo "closed-loop.sh: no scenario $CLIENT/scenarios/$s.scn" >&2; exit 2; }
done

# --- BlueSky and OpenAP, in a virtual environment of their own ------------------------------
if ! "$VENV/bin/python" -c 'import bluesky, openap' >/dev/null 2>&1; then
    command -v python3 >/dev/null 2>&1 || { log "python3 is needed"; exit 1; }
    if ! python3 -m venv --help >/dev/null 2>&1 || ! python3 -c 'import ensurepip' >/dev/null 2>&1; then
        log "apt-get install -y python3-venv"
        if [ "$(id -u)" -eq 0 ]; then apt_get=(apt-get); else apt_get=(sudo apt-get); fi
        "${apt_get[@]}" update && env DEBIAN_FRONTEND=noninteractive "${apt_get[@]}" install -y --no-install-recommends python3-venv
    fi
    log "python3 -m venv $VENV; pip install bluesky-simulator==1.1.1 openap==2.6.2"
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check bluesky-simulator==1.1.1 openap==2.6.2
fi

# --- the service -------------------------------------------------------------------------------
if [ -z "${LUMBERJACK_BIN:-}" ]; then
    ensure_test_bin
fi
mkdir -p "$OUT/results" "$OUT/work"
SERVER_LOG="$OUT/server.log"
"$BIN" serve --listen 127.0.0.1:0 >"$SERVER_LOG" 2>&1 &
SERVER_PID=$!
trap 'kill "$SERVER_PID" 2>/dev/null || true; wait "$SERVER_PID" 2>/dev/null || true' EXIT
URL="$(service_url "$SERVER_LOG" "$SERVER_PID")" || exit 1
log "lumberjack at $URL (log: $SERVER_LOG)"

# --- the runs: one BlueSky per scenario, four runs in it, JOBS BlueSkys at once -----------------
PY="$VENV/bin/python"
RESULTS="$OUT/results"
runs="lumberjack:0,lumberjack:$LATE_S,mvp,none"
if [ "$labels" = on ]; then
    RESULTS="$OUT/labels"
    runs="lumberjack:0"
    for label in ${LABELS//,/ }; do runs="$runs,lumberjack@$label:0"; done
    runs="$runs,mvp,none"
fi
mkdir -p "$RESULTS"
rm -f "$RESULTS"/*.json
verbose=()
if [ "$mode" = demo ]; then
    runs="lumberjack:0"
    verbose=(--verbose)
    JOBS=1
fi
# Each worker takes the next scenario nobody has claimed (mkdir is atomic), flies it in a
# work directory of its own (BlueSky writes its settings, plugin copy and output there; the
# navigation cache is copied so that it is not parsed again) and prints its lines when the
# scenario is done, so that two scenarios' lines do not interleave.
CLAIMS="$OUT/claims"
rm -rf "$CLAIMS" "$OUT/logs"
mkdir -p "$CLAIMS" "$OUT/logs"
worker() {
    local slot="$1" s status=0
    local work="$OUT/work/slot$slot"
    mkdir -p "$work/cache"
    [ -f "$OUT/work/cache/navdata.p" ] && [ ! -f "$work/cache/navdata.p" ] && cp "$OUT/work/cache/navdata.p" "$work/cache/"
    for s in "${scenarios[@]}"; do
        mkdir "$CLAIMS/$s" 2>/dev/null || continue
        "$PY" "$CLIENT/closed_loop.py" run "$CLIENT/scenarios/$s.scn" --runs "$runs" --url "$URL" --api "$API" \
            --deadline-s "$DEADLINE_S" --turns "$TURNS" --workdir "$work" --out-dir "$RESULTS" "${verbose[@]}" \
            >"$OUT/logs/$s.log" 2>&1 || status=1
        cat "$OUT/logs/$s.log"
        [ "$status" -eq 0 ] || { log "$s: closed_loop.py failed"; return 1; }
    done
}
t0=$SECONDS
pids=()
for slot in $(seq 1 "$JOBS"); do
    worker "$slot" &
    pids+=($!)
done
failed=0
for pid in "${pids[@]}"; do
    wait "$pid" || failed=1
done
log "${#scenarios[@]} scenarios flown in $((SECONDS - t0)) s by $JOBS BlueSky processes at once"
[ "$failed" -eq 0 ] || exit 1

suffix="${ARGS:+ $ARGS}"
if [ "$labels" = on ]; then
    "$PY" "$CLIENT/closed_loop.py" labels "$RESULTS"/*.json --out "$ROOT/docs/alternatives.md" --command-suffix "$suffix"
    exit 0
fi
doc=(--out "$ROOT/docs/closed-loop.md")
[ "$mode" = demo ] && doc=()
"$PY" "$CLIENT/closed_loop.py" table "$RESULTS"/*.json "${doc[@]}" --strict "$STRICT" --command-suffix "$suffix"
