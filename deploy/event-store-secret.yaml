# The shared event store's URL and password, read by the lumberjack pods
# (LUMBERJACK_EVENT_STORE) and by the Redis StatefulSet (--requirepass). Replace both
# values before applying, keeping the password inside the URL equal to `password`, e.g.
#   kubectl -n lumberjack create secret generic lumberjack-event-store \
#     --from-literal=password="$PW" --from-literal=url="redis://:$PW@lumberjack-redis:6379/0"
# With a managed Redis (deploy/README.md), only `url` is needed: point it at that service.
apiVersion: v1
kind: Secret
metadata:
  name: lumberjack-event-store
  labels:
    app.kubernetes.io/name: lumberjack-redis
    app.kubernetes.io/part-of: lumberjack
type: Opaque
stringData:
  password: "change-me-to-a-long-random-string"
  url: "redis://:change-me-to-a-long-random-string@lumberjack-redis:6379/0"
