#!/usr/bin/env bash
# Install the system and test dependencies of lumberjack.
#
# Idempotent: every step is skipped when already done, so running it again is quick.
# Meant to run as root on Debian 12 (bookworm); as another user it uses sudo for apt.
#
#   toulbar2   exact WCSP solver the service shells out to
#   chromium   headless browser for the controller-display tests (tests/browser/)
#   node, npm  only when tests/browser/package.json exists
#   npm deps   `npm ci` (or `npm install` without a lockfile) in tests/browser/
#   schemathesis  only when LUMBERJACK_INSTALL_SCHEMATHESIS=1 (off by default; .ci/run sets it)
#   cargo-deny    only when LUMBERJACK_INSTALL_CARGO_DENY=1 (off by default; .ci/run sets it),
#                 and only when missing: it compiles once (a few minutes without LTO)
#   cargo-fuzz    only when LUMBERJACK_INSTALL_CARGO_FUZZ=1 (scripts/fuzz.sh sets it)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BROWSER_DIR="$ROOT/tests/browser"

log() { printf 'install-deps: %s\n' "$*"; }

as_root() {
    if [ "$(id -u)" -eq 0 ]; then
        "$@"
    elif command -v sudo >/dev/null 2>&1; then
        sudo "$@"
    else
        log "need root to run: $*" >&2
        exit 1
    fi
}

# --- Debian packages -------------------------------------------------------------------------
missing=()
command -v toulbar2 >/dev/null 2>&1 || missing+=(toulbar2)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
if [ -f "$BROWSER_DIR/package.json" ]; then
    command -v node >/dev/null 2>&1 || missing+=(nodejs)
    command -v npm >/dev/null 2>&1 || missing+=(npm)
fi
if [ "${LUMBERJACK_INSTALL_SCHEMATHESIS:-0}" = "1" ]; then
    command -v python3 >/dev/null 2>&1 || missing+=(python3)
    if ! python3 -m pip --version >/dev/null 2>&1; then
        missing+=(python3-pip)
    fi
fi

if [ "${#missing[@]}" -gt 0 ]; then
    log "apt-get update"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get update
    log "apt-get install -y --no-install-recommends ${missing[*]}"
    as_root env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y --no-install-recommends "${missing[@]}"
else
    log "toulbar2 and chromium already installed ($(command -v toulbar2), $(command -v chromium))"
fi

# --- Rust toolchain components used by .ci/run --------------------------------------------------
if command -v rustup >/dev/null 2>&1; then
    for component in rustfmt clippy; do
        if ! rustup component list --installed 2>/dev/null | grep -q "^${component}"; then
            log "rustup component add $component"
            rustup component add "$component"
        fi
    done
fi

# --- Browser-test npm dependencies -------------------------------------------------------------
if [ -f "$BROWSER_DIR/package.json" ]; then
    if [ -d "$BROWSER_DIR/node_modules" ]; then
        log "tests/browser/node_modules already present"
    else
        # The system chromium is used; never let a package fetch its own browser build.
        export PUPPETEER_SKIP_DOWNLOAD="${PUPPETEER_SKIP_DOWNLOAD:-true}"
        export PUPPETEER_SKIP_CHROMIUM_DOWNLOAD="${PUPPETEER_SKIP_CHROMIUM_DOWNLOAD:-true}"
        export PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD="${PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD:-1}"
        if [ -f "$BROWSER_DIR/package-lock.json" ] || [ -f "$BROWSER_DIR/npm-shrinkwrap.json" ]; then
            log "npm ci in tests/browser"
            (cd "$BROWSER_DIR" && npm ci --no-audit --no-fund)
        else
            log "npm install in tests/browser (no lockfile)"
            (cd "$BROWSER_DIR" && npm install --no-audit --no-fund)
        fi
    fi
fi

# --- schemathesis (opt-in) ---------------------------------------------------------------------
if [ "${LUMBERJACK_INSTALL_SCHEMATHESIS:-0}" = "1" ]; then
    if python3 -c 'import schemathesis' >/dev/null 2>&1; then
        log "schemathesis already installed"
    else
        pip_args=(install --quiet schemathesis)
        # Debian's own python3 is "externally managed" (PEP 668).
        if python3 -c 'import os, sys, sysconfig; sys.exit(0 if os.path.exists(os.path.join(sysconfig.get_path("stdlib"), "EXTERNALLY-MANAGED")) else 1)'; then
            pip_args+=(--break-system-packages)
        fi
        log "python3 -m pip ${pip_args[*]}"
        python3 -m pip "${pip_args[@]}"
    fi
fi

# --- cargo tools (opt-in) -----------------------------------------------------------------------
cargo_tool() {
    # $1: the cargo subcommand, $2: the crate that provides it.
    if cargo "$1" --version >/dev/null 2>&1; then
        log "cargo $1 already installed ($(cargo "$1" --version 2>/dev/null | head -n 1))"
    else
        # The tools' own release profiles ask for fat LTO and one codegen unit (cargo-deny:
        # most of a CI run's first quarter hour on 2 busy cores); a linter or fuzzer driver
        # needs none of that speed, so the build takes the quick way (these override the
        # manifest's profile).
        log "cargo install --locked $2 (no LTO, 16 codegen units)"
        CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16 \
            CARGO_PROFILE_RELEASE_DEBUG=false cargo install --locked "$2"
    fi
}
if [ "${LUMBERJACK_INSTALL_CARGO_DENY:-0}" = "1" ]; then
    cargo_tool deny cargo-deny
fi
if [ "${LUMBERJACK_INSTALL_CARGO_FUZZ:-0}" = "1" ]; then
    cargo_tool fuzz cargo-fuzz
fi

log "done"
