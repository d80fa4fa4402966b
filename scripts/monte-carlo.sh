#!/usr/bin/env bash
# The closed loop's Monte Carlo (issue 23): seeded BlueSky runs where the world differs from
# the requests' picture (NOISE ON, the actual wind up to 20 kt and 20 degrees off the stated
# one, each order executed late by a delay drawn in 0-20 s, climbs and descents at 70-100 % of
# the ordered rate), lumberjack, BlueSky's MVP and no resolution on the same seeds
# (clients/bluesky/monte_carlo.py says how each seed is drawn and judged).
#
#   scripts/monte-carlo.sh                    # seeds 1-200, the table and plot in docs/closed-loop.md
#   scripts/monte-carlo.sh --seeds 1-60       # some seeds (results already in the directory are kept)
#   scripts/monte-carlo.sh --sample           # the slow tier's sample: ten seeds, lumberjack only,
#                                             # exits 1 if a run inside the assumptions loses separation
#
# Results: target/monte-carlo/results/seed-NNNN-METHOD.json (kept between invocations, so an
# interrupted run resumes; --fresh starts over), the sample in target/monte-carlo/sample/.
# Environment: LUMBERJACK_MONTE_CARLO_JOBS (2: BlueSky processes at once), LUMBERJACK_MONTE_CARLO_DT_S (0.5: BlueSky's time step; the CI closed loop's is
# 0.05), LUMBERJACK_MONTE_CARLO_TIMEOUT_S (the sample's bound, 1500: a hung BlueSky or service
# fails the sample instead of stalling CI; about 3 minutes quiet, 6 under load),
# LUMBERJACK_CLOSED_LOOP_DEADLINE_S (2), LUMBERJACK_BIN (the test build).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source scripts/lib.sh

VENV="$ROOT/target/closed-loop-venv"
PY="$VENV/bin/python"
CLIENT="$ROOT/clients/bluesky"
OUT="$ROOT/target/monte-carlo"
JOBS="${LUMBERJACK_MONTE_CARLO_JOBS:-2}"
DT_S="${LUMBERJACK_MONTE_CARLO_DT_S:-0.5}"
DEADLINE_S="${LUMBERJACK_CLOSED_LOOP_DEADLINE_S:-2}"
# The sample: small scenarios (monte_carlo.py's CYCLE), seven seeds inside the assumptions
# (1, 3, 7, 8, 13, 14, 21) and three outside (2, 9, 22).
SAMPLE_SEEDS="1,2,3,7,8,9,13,14,21,22"

seeds="1-200"
sample=0
fresh=0
while [ $# -gt 0 ]; do
    case "$1" in
        --seeds) seeds="$2"; shift ;;
        --sample) sample=1 ;;
        --fresh) fresh=1 ;;
        -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        *) echo "monte-carlo.sh: unknown argument $1" >&2; exit 2 ;;
    esac
    shift
done

log() { printf 'monte-carlo: %s\n' "$*"; }

if [ "$sample" -eq 1 ]; then
    seeds="$SAMPLE_SEEDS"
    RESULTS="$OUT/sample"
    methods="lumberjack"
    fresh=1
else
    RESULTS="$OUT/results"
    methods="lumberjack,mvp,none"
fi

# BlueSky and OpenAP come with the closed loop's environment.
if ! "$PY" -c 'import bluesky, openap' >/dev/null 2>&1; then
    log "no BlueSky in $VENV: scripts/closed-loop.sh installs it"
    exit 1
fi
BIN="${LUMBERJACK_BIN:-$TEST_BIN}"
[ -n "${LUMBERJACK_BIN:-}" ] || ensure_test_bin
[ "$fresh" -eq 1 ] && rm -rf "$RESULTS"
# Claims of an interrupted run are stale: its unfinished seeds are flown again.
rm -rf "$RESULTS/claims"
mkdir -p "$RESULTS"

SERVER_LOG="$OUT/server.log"
"$BIN" serve --listen 127.0.0.1:0 >"$SERVER_LOG" 2>&1 &
SERVER_PID=$!
pids=()
cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    kill "$SERVER_PID" 2>/dev/null || true
    wait 2>/dev/null || true
}
trap cleanup EXIT
URL="$(service_url "$SERVER_LOG" "$SERVER_PID")" || exit 1
log "lumberjack at $URL; seeds $seeds, $JOBS BlueSky processes, time step $DT_S s"

bound=()
[ "$sample" -eq 1 ] && bound=(timeout "${LUMBERJACK_MONTE_CARLO_TIMEOUT_S:-1500}")
t0=$SECONDS
for worker in $(seq 0 $((JOBS - 1))); do
    work="$OUT/work/slot$worker"
    mkdir -p "$work/cache"
    nav="$ROOT/target/closed-loop/work/cache/navdata.p"
    if [ -f "$nav" ] && [ ! -f "$work/cache/navdata.p" ]; then cp "$nav" "$work/cache/"; fi
    "${bound[@]}" "$PY" "$CLIENT/monte_carlo.py" run --seeds "$seeds" --methods "$methods" --url "$URL" \
        --out-dir "$RESULTS" --workdir "$work" \
        --deadline-s "$DEADLINE_S" --dt-s "$DT_S" &
    pids+=($!)
done
failed=0
for pid in "${pids[@]}"; do
    wait "$pid" || failed=1
done
pids=()
log "seeds flown in $((SECONDS - t0)) s"
[ "$failed" -eq 0 ] || { log "a BlueSky process failed"; exit 1; }

if [ "$sample" -eq 1 ]; then
    "$PY" "$CLIENT/monte_carlo.py" table "$RESULTS" --require-inside
    exit $?
fi
"$PY" "$CLIENT/monte_carlo.py" table "$RESULTS" --out "$ROOT/docs/closed-loop.md" \
    --json "$OUT/summary.json" --command "scripts/monte-carlo.sh --seeds $seeds"
PLOT_PY="$ROOT/target/plot-venv/bin/python"
if "$PLOT_PY" -c 'import matplotlib' >/dev/null 2>&1; then
    "$PLOT_PY" scripts/plot_monte_carlo.py "$RESULTS" docs/monte-carlo.svg
else
    log "no matplotlib in target/plot-venv (scripts/plot_density.py says how): no plot"
fi
