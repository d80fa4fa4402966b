#!/usr/bin/env bash
# Issue 26's check against the reference: flies the advisories of examples/*.json and of a
# few benchmark instances through OpenAP 2.6.2 (scripts/fuel-compare.py) and fails when a
# plan's extra fuel by the fuel tables differs from OpenAP's by more than max(1 kg, 5 %).
# About 15 s once built; the virtual environment is made on first use (PyPI).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source scripts/lib.sh

VENV="$TARGET_DIR/openap-venv"
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c 'import openap' 2>/dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet openap==2.6.2
fi
ensure_test_bin
"$VENV/bin/python" scripts/fuel-compare.py --check --bin "$TEST_BIN"
