apiVersion: v1
kind: Service
metadata:
  name: lumberjack
  labels:
    app.kubernetes.io/name: lumberjack
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: lumberjack
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
