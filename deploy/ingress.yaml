# Ingress for ingress-nginx. Advisories are streamed over Server-Sent Events
# (text/event-stream), so the proxy must not buffer responses and must keep idle
# streams open:
#   proxy-buffering "off"     each advisory reaches the client as soon as it is sent
#                             (the service also sends X-Accel-Buffering: no)
#   proxy-read-timeout "60"   > the 20 s solve deadline and > the 15 s keep-alive comments
#   proxy-send-timeout "60"   same, for the client side
#   proxy-http-version "1.1"  chunked streaming upstream (never HTTP/1.0)
# No client affinity (no nginx.ingress.kubernetes.io/affinity): the replicas share the
# event store, so a reconnection with Last-Event-ID may land on any pod.
# See deploy/README.md. Set a host (and TLS) for your cluster; without one the rule
# matches every host handled by the nginx ingress class.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: lumberjack
  labels:
    app.kubernetes.io/name: lumberjack
  annotations:
    nginx.ingress.kubernetes.io/proxy-buffering: "off"
    nginx.ingress.kubernetes.io/proxy-read-timeout: "60"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "60"
    nginx.ingress.kubernetes.io/proxy-http-version: "1.1"
spec:
  ingressClassName: nginx
  rules:
    - http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: lumberjack
                port:
                  name: http
