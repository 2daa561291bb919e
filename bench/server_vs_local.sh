#!/bin/bash
# hexmesh-server vs --local: the ~1M-hex benchmark model meshed by the CLI writing .msh,
# once in the process (--local) and once through a hexmesh-server on loopback (--server),
# side by side (interleaved runs, the same machine, the same moment).
#
#   bench/server_vs_local.sh [--runs N] [--model FILE.json] [--binary]
#
# Prints the median end-to-end wall time of each (the CLI process, model file to .msh
# written), their ratio, the server's peak resident memory (VmHWM of /proc/<pid>/status,
# over the whole session) and the size of the mesh (in memory: 24 B a node, 36 B a hex,
# 20 B a boundary quad; and the .msh file), and checks that both .msh files are identical.
# Targets (issue 3): remote <= 1.3 x local; server peak memory <= 2 x the mesh.
# Uses bench/models/bench_1m.json (bench/make_model.py), or a similar model of its own
# when that file is absent. Exit status: 0 targets met, 1 a target or check failed, 2 setup.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
HEXMESH=${HEXMESH:-build/client/hexmesh}
SERVER=${HEXMESH_SERVER_BIN:-build/server/hexmesh-server}
TIME=/usr/bin/time
RUNS=3
MODEL=bench/models/bench_1m.json
BINARY=()

while [ $# -gt 0 ]; do
  case "$1" in
    --runs) RUNS=${2:?--runs needs a number}; shift 2 ;;
    --model) MODEL=${2:?--model needs a file}; shift 2 ;;
    --binary) BINARY=(--binary); shift ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "server_vs_local.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$RUNS" in ''|*[!0-9]*|0) echo "server_vs_local.sh: --runs must be a positive integer" >&2; exit 2 ;; esac
[ -x "$TIME" ] || { echo "server_vs_local.sh: $TIME missing (apt-get install time)" >&2; exit 2; }
if [ ! -x "$HEXMESH" ] || [ ! -x "$SERVER" ]; then
  echo "== building"
  make build >/dev/null
fi

RUN_DIR=$(mktemp -d /tmp/hexmesh-server-bench.XXXXXX)
SERVER_PID=
cleanup() {
  if [ -n "$SERVER_PID" ] && kill -0 "$SERVER_PID" 2>/dev/null; then
    kill -TERM "$SERVER_PID" 2>/dev/null || true
    wait "$SERVER_PID" 2>/dev/null || true
  fi
  rm -rf "$RUN_DIR"
}
trap cleanup EXIT

if [ ! -f "$MODEL" ]; then
  # bench_1m.json not made yet: a model of the same kind (air box, two blocks, one bubble).
  MODEL=$RUN_DIR/model_1m.json
  cat > "$MODEL" <<'JSON'
{"name": "server bench: air box with two blocks, one bubble",
 "domain": {"box": {"min": {"x": 0, "y": 0, "z": 0}, "max": {"x": 200, "y": 200, "z": 160}}, "material": 1, "name": "air"},
 "bodies": [
  {"name": "iron", "material": 2, "box": {"min": {"x": 40, "y": 50, "z": 50}, "max": {"x": 90, "y": 100, "z": 90}}},
  {"name": "copper", "material": 3, "box": {"min": {"x": 120, "y": 110, "z": 60}, "max": {"x": 160, "y": 150, "z": 100}}}],
 "density": {"baseSize": 10, "bubbles": [{"center": {"x": 65, "y": 75, "z": 70}, "radius": 50, "size": 1.2}], "maxElements": 5000000}}
JSON
fi

# The server: one worker (one call at a time, like the local run), any free port.
"$SERVER" --listen 127.0.0.1:0 --max-concurrent 1 --log-level warn > "$RUN_DIR/server.out" 2> "$RUN_DIR/server.err" &
SERVER_PID=$!
ADDR=
for _ in $(seq 100); do
  ADDR=$(sed -n 's/^listening on //p' "$RUN_DIR/server.out" 2>/dev/null | head -1)
  [ -n "$ADDR" ] && break
  sleep 0.05
done
[ -n "$ADDR" ] || { echo "server_vs_local.sh: the server did not start:" >&2; cat "$RUN_DIR/server.err" >&2; exit 2; }
IDLE_KB=$(awk '/^VmRSS:/ {print $2}' "/proc/$SERVER_PID/status")

echo "== model   $MODEL"
echo "== server  $ADDR (pid $SERVER_PID, ${IDLE_KB} kB resident when idle)"
echo "== $RUNS interleaved runs each: hexmesh mesh MODEL -o out.msh ${BINARY[*]:-} --local | --server $ADDR"

run() {  # run <label> <out.msh> <backend args...>: prints "<seconds> <client peak kB>"
  local label=$1 out=$2
  shift 2
  "$TIME" -f "%e %M" -o "$RUN_DIR/$label.time" "$HEXMESH" mesh "$MODEL" -o "$out" "${BINARY[@]}" \
    --stats-json "$out.stats.json" -q "$@" > "$RUN_DIR/$label.stdout"
  cat "$RUN_DIR/$label.time"
}

LOCAL_T=()
REMOTE_T=()
for i in $(seq "$RUNS"); do
  read -r t m < <(run "local$i" "$RUN_DIR/local.msh" --local)
  LOCAL_T+=("$t"); LOCAL_KB=$m
  read -r t m < <(run "remote$i" "$RUN_DIR/remote.msh" --server "$ADDR")
  REMOTE_T+=("$t"); REMOTE_KB=$m
  echo "   run $i: local ${LOCAL_T[-1]} s, remote ${REMOTE_T[-1]} s"
done
HWM_KB=$(awk '/^VmHWM:/ {print $2}' "/proc/$SERVER_PID/status")
# The floor: the meshing core alone in a CLI process (--local, no output file), and the CLI's
# own footprint (a 480-hex model), so that the server's share of its peak can be told apart.
"$TIME" -f "%M" -o "$RUN_DIR/core.time" "$HEXMESH" mesh "$MODEL" --local -q > /dev/null
CORE_KB=$(cat "$RUN_DIR/core.time")
cat > "$RUN_DIR/tiny.json" <<'JSON'
{"name": "tiny", "domain": {"box": {"min": {"x": 0, "y": 0, "z": 0}, "max": {"x": 8, "y": 6, "z": 10}}, "material": 1, "name": "air"},
 "density": {"baseSize": 1}}
JSON
"$TIME" -f "%M" -o "$RUN_DIR/tiny.time" "$HEXMESH" mesh "$RUN_DIR/tiny.json" --local -q > /dev/null
CLI_BASE_KB=$(cat "$RUN_DIR/tiny.time")

median() { printf '%s\n' "$@" | sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
LOCAL_MED=$(median "${LOCAL_T[@]}")
REMOTE_MED=$(median "${REMOTE_T[@]}")

read -r NODES HEXES QUADS < <(/usr/bin/python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
print(r["nodes"], r["hexes"], r["boundary_quads"])' "$RUN_DIR/remote.msh.stats.json")
MESH_BYTES=$(( NODES * 24 + HEXES * 36 + QUADS * 20 ))
MSH_BYTES=$(stat -c %s "$RUN_DIR/remote.msh")

PROBLEMS=0
if cmp -s "$RUN_DIR/local.msh" "$RUN_DIR/remote.msh"; then SAME=identical; else SAME=DIFFERENT; PROBLEMS=1; fi

awk -v lt="$LOCAL_MED" -v rt="$REMOTE_MED" -v hwm="$HWM_KB" -v idle="$IDLE_KB" -v mesh="$MESH_BYTES" \
    -v msh="$MSH_BYTES" -v nodes="$NODES" -v hexes="$HEXES" -v quads="$QUADS" -v same="$SAME" \
    -v lkb="$LOCAL_KB" -v rkb="$REMOTE_KB" -v core="$CORE_KB" -v base="$CLI_BASE_KB" 'BEGIN {
  mb = 1024 * 1024
  printf "\nmesh: %d nodes, %d hexes, %d boundary quads; %.1f MB in memory, .msh %.1f MB; .msh files %s\n\n", nodes, hexes, quads, mesh / mb, msh / mb, same
  printf "%-44s %10s %10s %8s\n", "", "local", "remote", "ratio"
  printf "%-44s %10.2f %10.2f %8.2f   (target <= 1.30)\n", "end-to-end seconds (median)", lt, rt, rt / lt
  printf "%-44s %10.1f %10.1f\n", "CLI peak resident MB", lkb / 1024, rkb / 1024
  printf "%-44s %10s %10.1f %8.2f   (target <= 2.00 x mesh in memory)\n", "server peak resident MB (VmHWM)", "", hwm / 1024, hwm * 1024 / mesh
  printf "%-44s %10s %10s %8.2f   (x the .msh file)\n", "", "", "", hwm * 1024 / msh
  printf "%-44s %10s %10.1f\n", "server resident MB when idle", "", idle / 1024
  printf "%-44s %10.1f %10s %8.2f   (x mesh in memory)\n", "core alone: CLI --local, no output, peak MB", core / 1024, "", core * 1024 / mesh
  printf "%-44s %10.1f %10.1f\n", "  less the process baseline (CLI | server)", (core - base) / 1024, (hwm - idle) / 1024
  exit 0
}'
awk -v lt="$LOCAL_MED" -v rt="$REMOTE_MED" 'BEGIN { exit !(rt <= 1.3 * lt) }' || { echo "PROBLEM: remote is more than 1.3 x local"; PROBLEMS=1; }
awk -v hwm="$HWM_KB" -v mesh="$MESH_BYTES" 'BEGIN { exit !(hwm * 1024 <= 2 * mesh) }' || { echo "PROBLEM: server peak memory is more than 2 x the mesh"; PROBLEMS=1; }
[ "$SAME" = identical ] || echo "PROBLEM: the remote and local .msh files differ"
exit $PROBLEMS
