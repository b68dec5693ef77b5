# More pods as sessions grow: the average of marrt_sessions_active (the server's Prometheus
# gauge) per pod, held at 3, below the 4 one 2-core pod serves within the latency target
# (README, "marrt-load"). Needs the metric in the custom metrics API (prometheus-adapter, with
# the rule in prometheus-adapter-rule.yaml). Scaling down is slow: a removed pod drains its
# sessions, and their clients reconnect.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: marrt-server
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: marrt-server
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Pods
      pods:
        metric:
          name: marrt_sessions_active
        target:
          type: AverageValue
          averageValue: "3"
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 15
      policies:
        - type: Pods
          value: 4
          periodSeconds: 30
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
