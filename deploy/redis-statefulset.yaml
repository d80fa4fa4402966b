# The shared event store: one Redis with append-only persistence on a PersistentVolume, so
# that a restart of the store loses nothing the replicas wrote (fsync every second; the
# replicas keep what the store has not confirmed and write it again once it is back).
# Every key expires --retain-s after its solve's deadline, so the data stays small
# (maxmemory bounds it anyway). For high availability use a managed Redis or Sentinel
# (deploy/README.md); Redis Cluster is not supported (the scripts span a solve's keys and
# one shared set).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: lumberjack-redis
  labels:
    app.kubernetes.io/name: lumberjack-redis
    app.kubernetes.io/part-of: lumberjack
spec:
  serviceName: lumberjack-redis
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lumberjack-redis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lumberjack-redis
        app.kubernetes.io/part-of: lumberjack
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: redis
          image: redis:7.2-bookworm
          imagePullPolicy: IfNotPresent
          args:
            - --appendonly
            - "yes"
            - --appendfsync
            - everysec
            - --save
            - ""
            - --maxmemory
            - 512mb
            - --maxmemory-policy
            - noeviction
            - --requirepass
            - $(REDIS_PASSWORD)
          env:
            - name: REDIS_PASSWORD
              valueFrom:
                secretKeyRef:
                  name: lumberjack-event-store
                  key: password
            - name: REDISCLI_AUTH
              valueFrom:
                secretKeyRef:
                  name: lumberjack-event-store
                  key: password
          ports:
            - name: redis
              containerPort: 6379
              protocol: TCP
          readinessProbe:
            exec:
              command: ["redis-cli", "ping"]
            periodSeconds: 2
            timeoutSeconds: 1
            failureThreshold: 2
          livenessProbe:
            exec:
              command: ["redis-cli", "ping"]
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          resources:
            requests:
              cpu: 250m
              memory: 256Mi
            limits:
              cpu: "1"
              memory: 768Mi
          securityContext:
            runAsNonRoot: true
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 2Gi
