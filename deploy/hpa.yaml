# Scales on CPU against the 2-CPU request: solves are CPU-bound for their whole deadline.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: lumberjack
  labels:
    app.kubernetes.io/name: lumberjack
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: lumberjack
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
