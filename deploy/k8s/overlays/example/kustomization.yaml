# An example overlay: its own namespace (Pod Security "restricted" enforced), the image from
# a registry, 3 replicas of 4 workers each. Copy it for a real cluster and change the image,
# the namespace and the budgets (resources follow the budgets: see base/deployment.yaml).
#   kubectl kustomize deploy/k8s/overlays/example | kubectl apply -f -
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization

namespace: hexmesh-example

resources:
  - namespace.yaml
  - ../../base

images:
  - name: hexmesh
    newName: registry.example.com/hexmesh
    newTag: "0.1.0"

configMapGenerator:
  - name: hexmesh-server-flags
    behavior: merge
    literals:
      - HEXMESH_MAX_CONCURRENT=4
      - HEXMESH_MAX_QUEUED=4

patches:
  - path: deployment-patch.yaml
  - target:
      kind: HorizontalPodAutoscaler
      name: hexmesh
    patch: |-
      - op: replace
        path: /spec/minReplicas
        value: 3
      - op: replace
        path: /spec/maxReplicas
        value: 12
