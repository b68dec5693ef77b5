# The route from outside with session affinity (ingress-nginx): gRPC to the pods, the upstream
# chosen by a consistent hash of the x-marrt-session header every camera of a session sends
# (proto/marrt/v1/marrt.proto, "Session affinity"), so a session's cameras meet on one pod. Pods
# leave the hash ring as their readiness fails (a drain), so new sessions go to the others.
# gRPC through ingress-nginx needs TLS at the ingress: put your certificate in the secret marrt-tls.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: marrt-server
  annotations:
    nginx.ingress.kubernetes.io/backend-protocol: GRPC
    nginx.ingress.kubernetes.io/upstream-hash-by: $http_x_marrt_session
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-body-size: "0"
spec:
  ingressClassName: nginx
  tls:
    - hosts: [marrt.example.com]
      secretName: marrt-tls
  rules:
    - host: marrt.example.com
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: marrt-server
                port:
                  name: grpc
---
# Browsers (the page and its WebSocket, each pod's --http-listen port): they cannot set headers,
# so a named session's page opens /v1/track?session=ID and the upstream is chosen by a consistent
# hash of that query parameter; a session's browser cameras meet on one pod as gRPC clients do
# (the pod holds the parameter to open.session_id). TLS here too: a phone's browser gives the
# camera only to an https:// page.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: marrt-server-web
  annotations:
    nginx.ingress.kubernetes.io/upstream-hash-by: $arg_session
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-body-size: "0"
spec:
  ingressClassName: nginx
  tls:
    - hosts: [web.marrt.example.com]
      secretName: marrt-tls
  rules:
    - host: web.marrt.example.com
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: marrt-server
                port:
                  name: http
