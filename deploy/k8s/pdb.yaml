# Voluntary disruptions (node drains, upgrades) take one pod at a time: its sessions move while
# the others serve.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: marrt-server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: marrt-server
