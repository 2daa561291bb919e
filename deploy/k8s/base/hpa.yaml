# Meshing is CPU-bound: scale on CPU against the request (deployment.yaml: one core per
# worker). Scale down slowly, since a pod that goes away drains its calls for up to
# HEXMESH_GRACE_SECONDS.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: hexmesh
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: hexmesh
  minReplicas: 2
  maxReplicas: 8
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Pods
          value: 2
          periodSeconds: 60
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
