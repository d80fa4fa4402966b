#!/usr/bin/env bash
# The bounded load test (tests/load.rs): about a minute of 16 clients on 4 solve slots against
# the release binary on 127.0.0.1. Prints the figures recorded in docs/reliability.md.
#
#   scripts/load.sh                       # 60 s
#   LUMBERJACK_LOAD_SECONDS=20 scripts/load.sh
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"
exec cargo test --release --test load -- --ignored --nocapture
