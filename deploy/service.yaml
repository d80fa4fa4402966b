apiVersion: v1
kind: Service
metadata:
  name: lumberjack
  labels:
    app.kubernetes.io/name: lumberjack
spec:
  type: ClusterIP
  # No client affinity: with the event store any pod serves any solve and any stream.
  sessionAffinity: None
  selector:
    app.kubernetes.io/name: lumberjack
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
