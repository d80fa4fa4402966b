# lumberjack: anytime air-traffic conflict resolution service.
#
#   docker build -t lumberjack:0.1.0 .
#   docker run --rm -p 8080:8080 -e LUMBERJACK_AUTH_TOKENS="ops:admin:$(openssl rand -hex 24)" lumberjack:0.1.0
#
# (It listens on 0.0.0.0: without a token, or LUMBERJACK_INSECURE_NO_AUTH=true, it refuses to
# start.)
#
# The whole context is copied (minus .dockerignore) so that files embedded at compile time
# (API schema, examples, display assets) are always present.

FROM rust:1-bookworm AS builder
WORKDIR /src
COPY . .
# The release profile keeps debug info; drop it from the image but keep the symbol table
# so panic backtraces still name functions.
RUN cargo build --release --locked --bin lumberjack \
    && install -m 0755 target/release/lumberjack /usr/local/bin/lumberjack \
    && strip --strip-debug /usr/local/bin/lumberjack

FROM debian:bookworm-slim AS runtime
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        toulbar2 ca-certificates curl \
    && rm -rf /var/lib/apt/lists/*
RUN groupadd --system --gid 10001 lumberjack \
    && useradd --system --uid 10001 --gid 10001 --home-dir /var/lib/lumberjack \
        --create-home --shell /usr/sbin/nologin lumberjack
COPY --from=builder /usr/local/bin/lumberjack /usr/local/bin/lumberjack

# Solver scratch files go to the working directory or $TMPDIR; both are writable by the
# service user (in Kubernetes they are emptyDir volumes because the root fs is read-only).
WORKDIR /var/lib/lumberjack
ENV LUMBERJACK_LISTEN=0.0.0.0:8080 \
    TMPDIR=/tmp
USER 10001:10001
EXPOSE 8080

# Port must match LUMBERJACK_LISTEN.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1

# The service drains on SIGTERM itself (readiness goes 503, running solves finish by their
# deadline); give it more than the 20 s deadline, e.g. `docker stop -t 45`.
STOPSIGNAL SIGTERM
ENTRYPOINT ["lumberjack"]
CMD ["serve"]
