# lumberjack Deployment. Apply the whole directory: kubectl apply -f deploy/
# Namespace-less on purpose: pass -n NAMESPACE to kubectl.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lumberjack
  labels:
    app.kubernetes.io/name: lumberjack
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: lumberjack
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lumberjack
    spec:
      # Longer than the 20 s solve deadline plus margin: on SIGTERM the service turns
      # /readyz to 503, refuses new solves, hands its running solves over to the other
      # replicas through the event store (their streams on this pod follow the store until
      # done) and exits. No preStop hook is needed.
      terminationGracePeriodSeconds: 45
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: lumberjack
      containers:
        - name: lumberjack
          # Replace with your registry's image (built from the repository's Dockerfile).
          image: lumberjack:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          env:
            - name: LUMBERJACK_LISTEN
              value: "0.0.0.0:8080"
            - name: LUMBERJACK_LOG_FORMAT
              value: "json"
            - name: LUMBERJACK_WORKERS
              value: "2"
            - name: LUMBERJACK_MAX_CONCURRENT_SOLVES
              value: "4"
            # The memory all solves share is the pod's own limit (in bytes), less the
            # service's reserve: a rung that does not fit what is left is abandoned and a
            # solve that cannot get its minimum is refused (503), instead of an OOM kill.
            - name: LUMBERJACK_MEMORY_LIMIT
              valueFrom:
                resourceFieldRef:
                  containerName: lumberjack
                  resource: limits.memory
                  divisor: "1"
            # The event store shared by the replicas (deploy/redis-statefulset.yaml, or a
            # managed Redis): any pod serves any solve, and a solve survives its pod.
            - name: LUMBERJACK_EVENT_STORE
              valueFrom:
                secretKeyRef:
                  name: lumberjack-event-store
                  key: url
            # Who may do what (deploy/auth-tokens-secret.yaml): without a token the service
            # refuses to listen on 0.0.0.0.
            - name: LUMBERJACK_AUTH_TOKENS
              valueFrom:
                secretKeyRef:
                  name: lumberjack-auth-tokens
                  key: tokens
            - name: TMPDIR
              value: "/tmp"
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          # Goes 503 as soon as the pod starts draining (SIGTERM), and while the event
          # store cannot be reached (new solves would be refused);
          # one failure takes the pod out of the Service endpoints within ~2 s.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 2
            timeoutSeconds: 1
            failureThreshold: 1
            successThreshold: 1
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 4Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          # The root filesystem is read-only: toulbar2 scratch files (*.wcsp.tmp) go to
          # the working directory or $TMPDIR, both writable emptyDirs.
          volumeMounts:
            - name: tmp
              mountPath: /tmp
            - name: work
              mountPath: /var/lib/lumberjack
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 512Mi
        - name: work
          emptyDir:
            sizeLimit: 512Mi
