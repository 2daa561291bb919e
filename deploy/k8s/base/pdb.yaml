# Voluntary disruptions (node drains, upgrades) take one pod at a time; each drains its
# calls in flight before it exits.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: hexmesh
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: hexmesh
      app.kubernetes.io/component: mesh-server
