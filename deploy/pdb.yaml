apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: lumberjack
  labels:
    app.kubernetes.io/name: lumberjack
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lumberjack
