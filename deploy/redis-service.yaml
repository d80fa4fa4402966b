# The event store's address inside the cluster: lumberjack-redis:6379 (the Secret's URL).
# Headless: it also names the StatefulSet's pod (lumberjack-redis-0.lumberjack-redis).
apiVersion: v1
kind: Service
metadata:
  name: lumberjack-redis
  labels:
    app.kubernetes.io/name: lumberjack-redis
    app.kubernetes.io/part-of: lumberjack
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: lumberjack-redis
  ports:
    - name: redis
      port: 6379
      targetPort: redis
      protocol: TCP
