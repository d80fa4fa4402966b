#!/usr/bin/env bash
# The bounded load test (tests/it/load.rs): about a minute of 16 clients on 4 solve slots against
# the test suites' binary on 127.0.0.1. Prints the figures recorded in docs/reliability.md. Part
# of the slow tier (scripts/test-slow.sh); this runs it alone.
#
#   scripts/load.sh                       # 60 s
#   LUMBERJACK_LOAD_SECONDS=20 scripts/load.sh
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
source scripts/lib.sh
nextest slow -E 'test(/^load::slow_/)' --no-capture
