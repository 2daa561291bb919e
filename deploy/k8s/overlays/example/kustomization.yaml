# An example overlay: its own namespace (Pod Security "restricted" enforced), the image from
# a registry, 3 replicas of 4 workers each, TLS and a bearer token. Copy it for a real cluster and change the image,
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
  # TLS and the bearer token on 50051, from the Secrets hexmesh-tls (tls.crt, tls.key) and
  # hexmesh-auth (token), which deployment-patch.yaml makes required. For mutual TLS add
  # ca.crt to hexmesh-tls and "--tls-client-ca /etc/hexmesh/tls/ca.crt" here. The probes stay
  # on the plaintext health port 8081.
  - target:
      kind: Deployment
      name: hexmesh
    patch: |-
      - op: add
        path: /spec/template/spec/containers/0/args/-
        value: --tls-cert
      - op: add
        path: /spec/template/spec/containers/0/args/-
        value: /etc/hexmesh/tls/tls.crt
      - op: add
        path: /spec/template/spec/containers/0/args/-
        value: --tls-key
      - op: add
        path: /spec/template/spec/containers/0/args/-
        value: /etc/hexmesh/tls/tls.key
      - op: add
        path: /spec/template/spec/containers/0/args/-
        value: --auth-token-file
      - op: add
        path: /spec/template/spec/containers/0/args/-
        value: /etc/hexmesh/auth/token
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
