#!/usr/bin/env bash
# Offline checks of deploy/k8s: `kubectl kustomize` renders the base and every overlay, and
# tests/deploy/validate-k8s.mjs validates the output (schemas with unknown fields rejected,
# plus deploy/k8s's own promises). No cluster is needed.
#
# Usage: tests/deploy/check-k8s.sh --work DIR install    npm ci of tests/deploy/npm into DIR
#        tests/deploy/check-k8s.sh --work DIR render     render and validate base and overlays
#        tests/deploy/check-k8s.sh --work DIR negative   typo'd overlays must be rejected
# Exit 0 pass, 1 fail, 77 skip (no kubectl or node on the machine).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
work=
mode=
while [[ $# -gt 0 ]]; do
  case $1 in
    --work) work=$2; shift 2 ;;
    install|render|negative) mode=$1; shift ;;
    *) echo "check-k8s: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ -n $work && -n $mode ]] || { echo "usage: check-k8s.sh --work DIR install|render|negative" >&2; exit 2; }
mkdir -p "$work"
work=$(cd "$work" && pwd)
modules=$work/npm/node_modules

for tool in kubectl node npm; do
  if ! command -v "$tool" >/dev/null; then
    echo "check-k8s: SKIP: $tool is not installed"
    exit 77
  fi
done

if [[ $mode == install ]]; then
  # Reinstalled only when the committed lock file changed.
  if [[ -d $modules ]] && cmp -s "$here/npm/package-lock.json" "$work/npm/package-lock.json"; then
    echo "check-k8s: node modules in $work/npm are up to date"
    exit 0
  fi
  rm -rf "$work/npm"
  mkdir -p "$work/npm"
  cp "$here/npm/package.json" "$here/npm/package-lock.json" "$work/npm/"
  for attempt in 1 2 3; do
    if (cd "$work/npm" && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error); then
      echo "check-k8s: installed $(cd "$work/npm" && npm ls --depth=0 --parseable 2>/dev/null | tail -n +2 | xargs -n1 basename | tr '\n' ' ')"
      exit 0
    fi
    echo "check-k8s: npm ci failed (attempt $attempt)" >&2
    sleep $((attempt * 5))
  done
  rm -rf "$work/npm"
  echo "check-k8s: FAIL: npm ci of tests/deploy/npm failed 3 times (is the npm registry reachable?)" >&2
  exit 1
fi

[[ -d $modules ]] || { echo "check-k8s: FAIL: no $modules (run the install step first)" >&2; exit 1; }
validate=(node "$here/validate-k8s.mjs" --modules "$modules" --policy)

if [[ $mode == render ]]; then
  status=0
  for dir in "$repo/deploy/k8s/base" "$repo"/deploy/k8s/overlays/*/; do
    dir=${dir%/}
    name=${dir#"$repo/"}
    out=$work/$(echo "$name" | tr / _).yaml
    if ! kubectl kustomize "$dir" >"$out" 2>"$out.err"; then
      echo "check-k8s: FAIL: kubectl kustomize $name: $(cat "$out.err")"
      status=1
      continue
    fi
    if "${validate[@]}" "$out"; then
      echo "check-k8s: ok $name"
    else
      echo "check-k8s: FAIL: $name (rendered: $out)"
      status=1
    fi
  done
  exit $status
fi

# negative: each case is an overlay over the base with one mistake; the validator must
# reject it, naming the mistake. The unchanged overlay must pass (the harness is sound).
cases=$work/negative
rm -rf "$cases"
mkdir -p "$cases"
status=0
# make_case NAME EXPECTED-MESSAGE-REGEX [PATCH-YAML]: an overlay with a strategic-merge patch
make_case() {
  local name=$1 expect=$2 patch=${3:-}
  mkdir -p "$cases/$name"
  {
    echo "apiVersion: kustomize.config.k8s.io/v1beta1"
    echo "kind: Kustomization"
    echo "resources:"
    echo "  - $(realpath --relative-to="$cases/$name" "$repo/deploy/k8s/base")"
    if [[ -n $patch ]]; then
      echo "patches:"
      echo "  - path: patch.yaml"
    fi
  } >"$cases/$name/kustomization.yaml"
  [[ -n $patch ]] && printf '%s\n' "$patch" >"$cases/$name/patch.yaml"
  local out=$cases/$name/rendered.yaml
  if ! kubectl kustomize "$cases/$name" >"$out" 2>"$out.err"; then
    echo "check-k8s: FAIL: case $name: kubectl kustomize failed: $(cat "$out.err")"
    status=1
    return
  fi
  local result rc=0
  result=$("${validate[@]}" "$out" 2>&1) || rc=$?
  if [[ -z $expect ]]; then
    if [[ $rc == 0 ]]; then echo "check-k8s: ok: $name passes"; else
      echo "check-k8s: FAIL: $name should pass:"; echo "$result"; status=1; fi
  elif [[ $rc == 0 ]]; then
    echo "check-k8s: FAIL: $name was accepted; expected a rejection matching: $expect"
    status=1
  elif ! grep -qE -- "$expect" <<<"$result"; then
    echo "check-k8s: FAIL: $name was rejected, but not for the expected reason ($expect):"
    echo "$result"
    status=1
  else
    echo "check-k8s: ok: $name rejected: $(grep -E -- "$expect" <<<"$result" | head -1 | sed 's/^validate-k8s: //')"
  fi
}
deployment_patch() {  # a patch of the Deployment with the given spec lines
  printf 'apiVersion: apps/v1\nkind: Deployment\nmetadata:\n  name: hexmesh\nspec:\n%s\n' "$1"
}

make_case unchanged ""
make_case typo_replicaz 'Deployment/hexmesh\.spec\.replicaz: unknown field' \
  "$(deployment_patch '  replicaz: 3')"
make_case typo_container_field 'containers\[0\]\.imagePullPolicyy: unknown field' \
  "$(deployment_patch '  template:
    spec:
      containers:
        - name: hexmesh-server
          imagePullPolicyy: Always')"
make_case typo_probe_field 'readinessProbe\.grpc\.prot: unknown field' \
  "$(deployment_patch '  template:
    spec:
      containers:
        - name: hexmesh-server
          readinessProbe:
            grpc:
              prot: 50051')"
make_case typo_security_context 'securityContext\.readOnlyRootFileSystem: unknown field' \
  "$(deployment_patch '  template:
    spec:
      containers:
        - name: hexmesh-server
          securityContext:
            readOnlyRootFileSystem: true')"
make_case wrong_type_replicas 'spec/replicas must be integer' \
  "$(deployment_patch '  replicas: "3"')"
make_case typo_hpa_field 'HorizontalPodAutoscaler/hexmesh\.spec\.minReplica: unknown field' \
  'apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: hexmesh
spec:
  minReplica: 3'
make_case typo_service_field 'Service/hexmesh\.spec\.clusterIp: unknown field' \
  'apiVersion: v1
kind: Service
metadata:
  name: hexmesh
spec:
  clusterIp: None'
make_case budget_without_memory 'policy: memory limit .* < ' \
  "$(deployment_patch '  template:
    spec:
      containers:
        - name: hexmesh-server
          resources:
            limits:
              memory: 512Mi
            requests:
              memory: 512Mi')"
make_case writable_root 'policy: readOnlyRootFilesystem is not true' \
  "$(deployment_patch '  template:
    spec:
      containers:
        - name: hexmesh-server
          securityContext:
            readOnlyRootFilesystem: false')"
make_case short_grace 'policy: terminationGracePeriodSeconds 30 <' \
  "$(deployment_patch '  template:
    spec:
      terminationGracePeriodSeconds: 30')"
make_case tls_probe_on_grpc_port 'policy: livenessProbe is a plaintext gRPC probe on the TLS port' \
  "$(deployment_patch '  template:
    spec:
      containers:
        - name: hexmesh-server
          args: [--listen, 0.0.0.0:50051, --max-concurrent, "2", --max-elements, "5000000",
                 --grace-seconds, "120", --tls-cert, /etc/hexmesh/tls/tls.crt,
                 --tls-key, /etc/hexmesh/tls/tls.key]
          livenessProbe:
            grpc:
              port: 50051')"
make_case token_secret_optional 'policy: --auth-token-file reads Secret volume auth, which is optional' \
  "$(deployment_patch '  template:
    spec:
      containers:
        - name: hexmesh-server
          args: [--listen, 0.0.0.0:50051, --max-concurrent, "2", --max-elements, "5000000",
                 --grace-seconds, "120", --health-listen, 0.0.0.0:8081,
                 --auth-token-file, /etc/hexmesh/auth/token]')"
exit $status
