# The replicas inside the cluster. gRPC clients reach them through the Ingress (ingress.yaml),
# which hashes on x-marrt-session; the Service's own port is for in-cluster clients that do not
# need a session's cameras to meet (kube-proxy balances connections, not sessions).
apiVersion: v1
kind: Service
metadata:
  name: marrt-server
  labels:
    app.kubernetes.io/name: marrt-server
spec:
  selector:
    app.kubernetes.io/name: marrt-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: kubernetes.io/h2c
    - name: metrics
      port: 9464
      targetPort: metrics
    - name: http
      port: 8080
      targetPort: http
