#!/usr/bin/env bash
# Builds the hexmesh image (deploy/Dockerfile) with podman and tests it for real:
#   1. the base image docker.io/library/debian:bookworm-slim: reused when present, else made
#      here with debootstrap (no image registry is needed, only a Debian mirror);
#   2. podman build (layers cached: a second run with unchanged sources takes seconds);
#   3. the container started as the image's non-root user, read-only root filesystem, all
#      capabilities dropped, on free loopback ports (--network host);
#   4. from outside, with the host's CLI: `hexmesh health --server` says SERVING, and
#      examples/plate_hole.json meshed through the container has the same hexes as a --local
#      run (counted in the .msh file and in the quality report); the metrics port answers;
#   5. SIGTERM: the server drains and the container exits 0.
# Exits non-zero with a message naming the step on any failure; 77 (a ctest skip) when the
# repository has no server yet.
#
# Usage: deploy/test-container.sh [--cli PATH] [--image NAME] [--keep] [--allow-no-server]
#   --cli PATH         the host CLI (default build/client/hexmesh)
#   --image NAME       the tag to build (default localhost/hexmesh:test)
#   --keep             leave the container running and the work folder in place at the end
#   --allow-no-server  while server/ does not exist: build a CLI-only image and check the CLI
#                      in it instead of skipping
# Environment: HEXMESH_DEBIAN_MIRROR (default: the host's Debian mirror from
#   /etc/apt/sources.list*), HEXMESH_CTEST_ARGS (the build stage's tests, see the Dockerfile),
#   TMPDIR.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cli=$repo/build/client/hexmesh
image=localhost/hexmesh:test
keep=0
allow_no_server=0
while [[ $# -gt 0 ]]; do
  case $1 in
    --cli) cli=$2; shift 2 ;;
    --image) image=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    --allow-no-server) allow_no_server=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "test-container: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done

base=docker.io/library/debian:bookworm-slim
# podman's default OCI runtime on this kind of machine fails; runc works. Its default
# rlimits (nofile 1048576, nproc = the host's maximum) cannot be set without
# CAP_SYS_RESOURCE, so the container gets limits at or below the host's.
podman=(podman --runtime runc)
nofile=$(ulimit -Hn)
[[ $nofile == unlimited || $nofile -gt 65536 ]] && nofile=65536
ulimits=(--ulimit "nofile=$nofile:$nofile" --ulimit nproc=4096:4096)

t_start=$SECONDS
step=setup
fail() { echo "test-container: FAIL [$step]: $*" >&2; exit 1; }
log() { printf 'test-container: [%4ss] %s\n' "$((SECONDS - t_start))" "$*"; }

for tool in podman runc python3; do
  command -v "$tool" >/dev/null || fail "$tool is not installed (scripts/install-deps.sh installs it)"
done

has_server=0
[[ -f $repo/server/CMakeLists.txt ]] && has_server=1
if [[ $has_server == 0 && $allow_no_server == 0 ]]; then
  echo "test-container: SKIP: the repository has no server/ yet (--allow-no-server builds a CLI-only image)"
  exit 77
fi
# The host CLI as the client, once it has --server and health (until then the server is
# checked without it: up, metrics, tini, uid, SIGTERM; and the run ends in a skip).
cli_remote=0
if [[ $has_server == 1 ]]; then
  [[ -x $cli ]] || fail "no host CLI at $cli (make build first, or --cli PATH)"
  if "$cli" mesh --help 2>/dev/null | grep -q -- '--server' && "$cli" health --help >/dev/null 2>&1; then
    cli_remote=1
  fi
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/hexmesh-container-test.XXXXXX")
container=
cleanup() {
  local rc=$?
  if [[ -n $container && $keep == 0 ]]; then
    "${podman[@]}" rm -f -t 5 "$container" >/dev/null 2>&1 || true
  fi
  if [[ $keep == 0 ]]; then rm -rf "$work"; else echo "test-container: kept $work ${container:+and container $container}"; fi
  exit $rc
}
trap cleanup EXIT

# One run at a time on a machine (they share the image tag and podman's storage).
exec 9>"${TMPDIR:-/tmp}/hexmesh-container-test.lock"
if ! flock -w 3600 9; then fail "another test-container.sh run holds the lock for over an hour"; fi

# ---------------------------------------------------------------- 1. the base image
step=base-image
debian_mirror() {  # the host's Debian mirror and security mirror, from its apt sources
  local main sec
  main=$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources 2>/dev/null |
    grep -oE '(https?://[^ ]+/debian)/?( |$)' | sed 's,/\? *$,,' | head -1 || true)
  sec=$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources 2>/dev/null |
    grep -oE '(https?://[^ ]+/debian-security)/?( |$)' | sed 's,/\? *$,,' | head -1 || true)
  echo "${HEXMESH_DEBIAN_MIRROR:-${main:-http://deb.debian.org/debian}} ${sec:-http://deb.debian.org/debian-security}"
}
if "${podman[@]}" image exists "$base"; then
  log "base image $base present, reused"
else
  command -v debootstrap >/dev/null || fail "debootstrap is not installed (scripts/install-deps.sh installs it)"
  read -r mirror security < <(debian_mirror)
  log "making $base with debootstrap --variant=minbase bookworm from $mirror"
  rootfs=$work/rootfs
  ok=0
  for attempt in 1 2 3; do
    rm -rf "$rootfs"
    if debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$work/debootstrap.log" 2>&1; then
      ok=1; break
    fi
    log "debootstrap attempt $attempt failed: $(tail -1 "$work/debootstrap.log")"
    sleep $((attempt * 10))
  done
  [[ $ok == 1 ]] || { tail -20 "$work/debootstrap.log" >&2; fail "debootstrap failed 3 times"; }
  # Like the published slim image: Debian's three suites, no docs/man/locales, no apt cache.
  rm -f "$rootfs/etc/apt/sources.list"
  cat >"$rootfs/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: $security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  cat >"$rootfs/etc/apt/apt.conf.d/90hexmesh-base" <<'EOF'
Acquire::Retries "5";
Acquire::Languages "none";
APT::Install-Recommends "false";
EOF
  cat >"$rootfs/etc/dpkg/dpkg.cfg.d/90hexmesh-slim" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-exclude /usr/share/lintian/*
EOF
  find "$rootfs/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete 2>/dev/null || true
  rm -rf "$rootfs"/usr/share/man/* "$rootfs"/usr/share/info/* "$rootfs"/usr/share/locale/* \
         "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin "$rootfs"/var/cache/apt/archives/*.deb \
         "$rootfs"/var/log/*.log "$rootfs"/var/log/apt/*
  tar -C "$rootfs" --numeric-owner -c . | "${podman[@]}" import \
      --change 'CMD ["bash"]' - "$base" >"$work/import.log" 2>&1 ||
    { cat "$work/import.log" >&2; fail "podman import failed"; }
  rm -rf "$rootfs"
  log "base image made"
fi

# ---------------------------------------------------------------- 2. the image
# The build stage is tagged too (IMAGE-build), so that pruning the previous builds' layers
# keeps the current ones: a second run with unchanged sources is all cache hits.
step=build
[[ $image == *:* ]] || image=$image:latest
build_image=${image%:*}-build:${image##*:}
build_args=(--pull=never --network host --layers
            --ignorefile "$repo/deploy/Dockerfile.dockerignore" -f "$repo/deploy/Dockerfile"
            # The build stage runs the unit tests; not the end-to-end ones (labels cli, server,
            # load, fuzz: minutes, and make test runs them on the host anyway).
            --build-arg "CTEST_ARGS=${HEXMESH_CTEST_ARGS:--LE container|k8s|cli|server|load|fuzz}")
[[ $has_server == 0 ]] && build_args+=(--build-arg HEXMESH_ALLOW_NO_SERVER=1)
log "podman build $image (log: $work/build.log)"
if ! { "${podman[@]}" build "${build_args[@]}" --target build -t "$build_image" "$repo" &&
       "${podman[@]}" build "${build_args[@]}" -t "$image" "$repo"; } >"$work/build.log" 2>&1; then
  tail -60 "$work/build.log" >&2
  fail "podman build failed (last lines above)"
fi
grep -E '^(collect-runtime: runtime packages|Dockerfile: )' "$work/build.log" | sed 's/^/test-container: /' || true
# Earlier builds of this Dockerfile: every image with its label that is not on the parent
# chain of the two current tags (the layer cache of a warm run) goes. Keeps the disk bounded.
chain() {
  local id
  id=$("${podman[@]}" image inspect --format '{{.Id}}' "$1" 2>/dev/null) || return 0
  while [[ -n $id ]]; do
    echo "${id#sha256:}"
    id=$("${podman[@]}" image inspect --format '{{.Parent}}' "$id" 2>/dev/null) || return 0
  done
}
keep_ids=$({ chain "$image"; chain "$build_image"; } | sort -u)
for _ in 1 2 3; do  # children first: an image with children cannot go yet
  for id in $("${podman[@]}" images -a -q --no-trunc --filter label=org.hexmesh.image | sed 's/^sha256://' | sort -u); do
    grep -qx "$id" <<<"$keep_ids" || "${podman[@]}" rmi "$id" >/dev/null 2>&1 || true
  done
done
log "image built: $("${podman[@]}" image inspect --format '{{.Size}}' "$image" |
  awk '{printf "%.0f MB", $1 / 1e6}'), user $("${podman[@]}" image inspect --format '{{.Config.User}}' "$image")"

run=("${podman[@]}" run "${ulimits[@]}" --network host --read-only --cap-drop ALL
     --security-opt no-new-privileges)

step=image-cli
"${run[@]}" --rm --entrypoint hexmesh "$image" --version >"$work/version.txt" 2>&1 ||
  { cat "$work/version.txt" >&2; fail "hexmesh --version in the image failed"; }
log "CLI in the image: $(head -1 "$work/version.txt")"

if [[ $has_server == 0 ]]; then
  step=image-cli-mesh
  cp "$repo/examples/plate_hole.json" "$work/"
  chmod 0777 "$work"
  "${run[@]}" --rm -v "$work:/work:z" --entrypoint hexmesh "$image" \
    mesh /work/plate_hole.json --local -q -o /work/in-image.msh --stats-json /work/in-image.json \
    >/dev/null || fail "meshing in the image failed"
  log "meshed plate_hole.json inside the image: $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["hexes"])' "$work/in-image.json") hexes"
  log "PASS (CLI-only image: no server in the repository yet; the remote steps were not run)"
  exit 0
fi

# ---------------------------------------------------------------- 3. the container
step=start
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
started=0
for attempt in 1 2 3; do
  port=$(free_port); mport=$(free_port)
  [[ $port == "$mport" ]] && continue
  container=hexmesh-test-$$-$attempt
  "${run[@]}" -d --name "$container" "$image" \
    --listen "127.0.0.1:$port" --metrics-listen "127.0.0.1:$mport" --log-level info \
    >/dev/null || fail "podman run failed"
  # SERVING within 60 s, or the container died (a port taken meanwhile: try others).
  for _ in $(seq 120); do
    if [[ $("${podman[@]}" inspect --format '{{.State.Running}}' "$container") != true ]]; then break; fi
    if [[ $cli_remote == 1 ]]; then
      if "$cli" health --server "127.0.0.1:$port" >"$work/health.txt" 2>&1; then started=1; break; fi
    elif python3 -c 'import sys, urllib.request; urllib.request.urlopen(sys.argv[1], timeout=2)' \
           "http://127.0.0.1:$mport/metrics" 2>/dev/null; then
      started=1; break
    fi
    sleep 0.5
  done
  [[ $started == 1 ]] && break
  log "container did not become healthy (attempt $attempt); its log:"
  "${podman[@]}" logs "$container" 2>&1 | tail -20 >&2
  "${podman[@]}" rm -f -t 2 "$container" >/dev/null 2>&1 || true
  container=
done
[[ $started == 1 ]] || fail "the server in the container never answered health checks"
log "container $container up: gRPC 127.0.0.1:$port, metrics 127.0.0.1:$mport"

step=health
if [[ $cli_remote == 1 ]]; then
grep -qw SERVING "$work/health.txt" && ! grep -q NOT_SERVING "$work/health.txt" ||
  fail "hexmesh health --server 127.0.0.1:$port did not say SERVING: $(cat "$work/health.txt")"
log "health: $(tr '\n' ' ' < "$work/health.txt")"
fi

step=identity
pid1=$("${podman[@]}" exec "$container" cat /proc/1/comm) || fail "podman exec failed"
uid=$("${podman[@]}" exec "$container" id -u)
[[ $pid1 == tini ]] || fail "PID 1 in the container is '$pid1', not tini"
[[ $uid == 10001 ]] || fail "the container runs as uid $uid, not 10001"
log "PID 1 is tini, uid $uid, read-only root filesystem, no capabilities"

# ---------------------------------------------------------------- 4. a mesh through it
if [[ $cli_remote == 1 ]]; then
step=mesh-remote
t0=$SECONDS
"$cli" mesh "$repo/examples/plate_hole.json" --server "127.0.0.1:$port" -q \
  -o "$work/remote.msh" --stats-json "$work/remote.json" >"$work/remote.txt" 2>&1 ||
  { rc=$?; cat "$work/remote.txt" >&2; fail "hexmesh mesh --server 127.0.0.1:$port failed (exit $rc)"; }
t_remote=$((SECONDS - t0))
step=mesh-local
"$cli" mesh "$repo/examples/plate_hole.json" --local -q \
  -o "$work/local.msh" --stats-json "$work/local.json" >"$work/local.txt" 2>&1 ||
  { cat "$work/local.txt" >&2; fail "hexmesh mesh --local failed"; }

step=compare
python3 - "$work" <<'EOF' || fail "the mesh made in the container differs from the --local one"
import json, sys
work = sys.argv[1]

def msh_hexes(path):
    """Number of 8-node hexahedra (element type 5) in a Gmsh 4.1 ASCII file."""
    hexes = 0
    with open(path) as f:
        for line in f:
            if line.startswith("$Elements"):
                blocks = int(f.readline().split()[0])
                for _ in range(blocks):
                    _, _, etype, n = map(int, f.readline().split())
                    for _ in range(n):
                        f.readline()
                    if etype == 5:
                        hexes += n
                return hexes
    raise SystemExit(f"{path}: no $Elements section")

remote, local = (json.load(open(f"{work}/{k}.json")) for k in ("remote", "local"))
mr, ml = msh_hexes(f"{work}/remote.msh"), msh_hexes(f"{work}/local.msh")
print(f"test-container: hexes: remote .msh {mr}, local .msh {ml}; "
      f"quality report remote {remote['hexes']}, local {local['hexes']}; "
      f"nodes remote {remote['nodes']}, local {local['nodes']}")
if not (mr == ml == int(remote["hexes"]) == int(local["hexes"]) and mr > 0):
    sys.exit("hex counts differ")
if int(remote["nodes"]) != int(local["nodes"]):
    sys.exit("node counts differ")
EOF
if cmp -s "$work/remote.msh" "$work/local.msh"; then same="byte-identical .msh"; else same=".msh files differ in bytes"; fi
log "plate_hole.json through the container in ${t_remote}s: same hex and node counts as --local ($same)"
fi

step=metrics
python3 - "$mport" <<'EOF' || fail "the metrics endpoint 127.0.0.1:$mport/metrics did not answer"
import sys, urllib.request
body = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=10).read().decode()
lines = [l for l in body.splitlines() if l and not l.startswith("#")]
if not lines:
    sys.exit("no samples")
print(f"test-container: metrics: {len(lines)} samples")
EOF

# ---------------------------------------------------------------- 5. SIGTERM
step=stop
[[ $keep == 1 ]] && { log "PASS (container left running: --keep)"; exit 0; }
"${podman[@]}" stop -t 30 "$container" >/dev/null || fail "podman stop failed"
code=$("${podman[@]}" inspect --format '{{.State.ExitCode}}' "$container")
if [[ $code != 0 ]]; then
  "${podman[@]}" logs "$container" 2>&1 | tail -20 >&2
  fail "after SIGTERM the container exited $code, not 0"
fi
"${podman[@]}" logs "$container" >"$work/server.log" 2>&1 || true
log "SIGTERM: drained and exited 0 ($(wc -l < "$work/server.log") log lines)"
if [[ $cli_remote == 0 ]]; then
  echo "test-container: SKIP: $cli has no --server/health yet: the server image was checked (up, metrics, tini, uid, SIGTERM), not a mesh through it"
  exit 77
fi
log "PASS"
