# Who may call the service (issue 22): LUMBERJACK_AUTH_TOKENS of the lumberjack pods.
# `NAME:SCOPE:TOKEN` entries, one a line (or comma-separated); SCOPE is `read` (GET a conflict
# and its stream: the display's viewers), `write` (also POST, and DELETE or supersede the
# solves that token created: a controller workstation) or `admin` (everything). The pods
# refuse to listen on 0.0.0.0 without a token. Replace every token before applying, e.g.
#   kubectl -n lumberjack create secret generic lumberjack-auth-tokens \
#     --from-literal=tokens="ops:admin:$(openssl rand -hex 24)
#   cwp1:write:$(openssl rand -hex 24)
#   display:read:$(openssl rand -hex 24)"
apiVersion: v1
kind: Secret
metadata:
  name: lumberjack-auth-tokens
  labels:
    app.kubernetes.io/name: lumberjack
    app.kubernetes.io/part-of: lumberjack
type: Opaque
stringData:
  tokens: |
    ops:admin:change-me-admin-token-0123456789
    cwp1:write:change-me-write-token-0123456789
    display:read:change-me-read-token-0123456789
