# hexmesh on Kubernetes: the base. Render with `kubectl kustomize deploy/k8s/overlays/example`
# (an overlay sets the image, namespace, replicas and budgets); tests/deploy checks the
# rendering against the Kubernetes schemas, unknown fields rejected.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization

labels:
  - pairs:
      app.kubernetes.io/name: hexmesh
      app.kubernetes.io/component: mesh-server
    includeSelectors: true

resources:
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml

# The server's flags (see deployment.yaml's args). The name gets a hash suffix, so a change
# rolls the pods. Budgets and resources go together: see the comment in deployment.yaml.
configMapGenerator:
  - name: hexmesh-server-flags
    literals:
      - HEXMESH_MAX_CONCURRENT=2
      - HEXMESH_MAX_QUEUED=2
      - HEXMESH_MAX_ELEMENTS=5000000
      - HEXMESH_MAX_REQUEST_BYTES=67108864
      - HEXMESH_GRACE_SECONDS=120
      - HEXMESH_LOG_LEVEL=info
      # 5 minutes; the grace is at least the longest call (HEXMESH_GRACE_SECONDS' 120 s).
      - HEXMESH_MAX_CONNECTION_AGE_SECONDS=300
      - HEXMESH_MAX_CONNECTION_AGE_GRACE_SECONDS=150
