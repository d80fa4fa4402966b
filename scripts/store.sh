#!/usr/bin/env bash
# The shared event store's part of the tests (issue 15): redis-server from Debian's package.
#
#   scripts/store.sh install   # apt-get install redis-server if it is missing (as root, or sudo)
#   scripts/store.sh test      # tests/it/replicas.rs: three replicas on a redis-server of its own
#   scripts/store.sh load      # the bounded load test through three replicas (about 60 s)
#
# `test` runs every replica test, both tiers; `load` the load test alone (it is in the slow
# tier, scripts/test-slow.sh).
#
# The tests start each redis-server themselves on a free port of 127.0.0.1, with a data
# directory of their own, and stop it and remove the directory afterwards: nothing here
# leaves a server running, and nothing listens beyond the loopback.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source scripts/lib.sh

log() { printf 'store.sh: %s\n' "$*"; }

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

install() {
    if command -v redis-server >/dev/null 2>&1; then
        log "redis-server already installed ($(redis-server --version | cut -d' ' -f3))"
        return
    fi
    log "apt-get install -y --no-install-recommends redis-server"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get update
    as_root env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y --no-install-recommends redis-server
    # The package starts a system-wide instance on 6379; the tests use their own, so stop it
    # where a service manager runs (not in a container without one).
    if command -v systemctl >/dev/null 2>&1 && systemctl is-active --quiet redis-server 2>/dev/null; then
        as_root systemctl stop redis-server || true
    fi
}

case "${1:-}" in
    install) install ;;
    test)
        install
        nextest default -E 'test(/^replicas::/)'
        nextest slow -E 'test(/^replicas::/) - test(/load/)'
        ;;
    load)
        install
        nextest slow -E 'test(/^replicas::slow_.*load/)' --no-capture
        ;;
    *)
        echo "usage: scripts/store.sh install|test|load" >&2
        exit 2
        ;;
esac
