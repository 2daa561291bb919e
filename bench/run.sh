#!/bin/bash
# hexmesh benchmark: ~1M-hex model, hexmesh vs Gmsh's automatic all-hex meshing.
#
#   bench/run.sh [--runs N] [--no-gmsh] [--no-hxt] [--keep] [--out FILE.md]
#
# Writes bench/models/bench_1m.json, times N runs of each tool (interleaved) as separate
# processes under /usr/bin/time -v, counts the hexes of the written .msh files, prints the
# table and writes bench/results/latest.md (+ latest.json). See bench/README.md.
#   --runs N    timed runs per tool (default 3; the median wall time is reported)
#   --no-gmsh   hexmesh only
#   --no-hxt    skip the extra Gmsh row with Mesh.Algorithm3D = 10 (HXT, parallel Delaunay)
#   --keep      keep the run directory (meshes, /usr/bin/time output) and print its path
#   --out F     the results file (default bench/results/latest.md)
# Exit status: 0 done, 1 a check failed (see PROBLEM lines), 2 usage or setup error.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
PY=/usr/bin/python3           # Debian's, with python3-gmsh and numpy
TIME=/usr/bin/time
HEXMESH=${HEXMESH:-build/client/hexmesh}
MODEL=bench/models/bench_1m.json
TET_FACTOR=2.0                # gmsh size = 2 x hexmesh edge (tet -> 4 hexes halves edges)
GMSH_THREADS=2
RUNS=3
GMSH=1
HXT=1
KEEP=0
OUT=bench/results/latest.md

while [ $# -gt 0 ]; do
  case "$1" in
    --runs) RUNS=${2:?--runs needs a number}; shift 2 ;;
    --no-gmsh) GMSH=0; HXT=0; shift ;;
    --no-hxt) HXT=0; shift ;;
    --keep) KEEP=1; shift ;;
    --out) OUT=${2:?--out needs a file}; shift 2 ;;
    -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    *) echo "bench/run.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$RUNS" in ''|*[!0-9]*|0) echo "bench/run.sh: --runs must be a positive integer" >&2; exit 2 ;; esac
[ -x "$TIME" ] || { echo "bench/run.sh: $TIME missing (apt-get install time)" >&2; exit 2; }
if [ "$GMSH" = 1 ] && ! "$PY" -c 'import gmsh' 2>/dev/null; then
  echo "bench/run.sh: $PY cannot import gmsh (apt-get install python3-gmsh)" >&2; exit 2
fi

if [ ! -x "$HEXMESH" ]; then
  echo "== $HEXMESH missing: make build"
  make build
fi

RUN_DIR=$(mktemp -d /tmp/hexmesh-bench.XXXXXX)
if [ "$KEEP" = 1 ]; then
  trap 'echo "run directory kept: $RUN_DIR"' EXIT
else
  trap 'rm -rf "$RUN_DIR"' EXIT
fi

echo "== model"
"$PY" bench/make_model.py "$MODEL"

# The machine, for the results file.
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
"$PY" - "$RUN_DIR/env.json" "$MODEL" "$HEXMESH" "$RUNS" "$LOAD_BEFORE" <<'EOF'
import datetime, json, os, platform, re, subprocess, sys
out, model, hexmesh, runs, load = sys.argv[1:]
def sh(*cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"
cpu = re.search(r"^model name\s*:\s*(.+)$", open("/proc/cpuinfo").read(), re.M)
mem = int(re.search(r"^MemTotal:\s*(\d+)", open("/proc/meminfo").read(), re.M).group(1))
lscpu = sh("lscpu")
virt = re.search(r"^Hypervisor vendor:\s*(.+)$", lscpu, re.M)
cache = {}
if os.path.exists("build/CMakeCache.txt"):
    for line in open("build/CMakeCache.txt"):
        m = re.match(r"(CMAKE_BUILD_TYPE|CMAKE_CXX_COMPILER):\w+=(.*)", line)
        if m: cache[m.group(1)] = m.group(2)
compiler = cache.get("CMAKE_CXX_COMPILER", "c++")
commit = sh("git", "rev-parse", "--short", "HEAD")
if sh("git", "status", "--porcelain", "--untracked-files=no", "--", "core", "io", "client", "proto", "convert"):
    commit += " (with uncommitted changes in core/io/client/proto/convert)"
m = json.load(open(model))
d = m["density"]; b = d["bubbles"][0]
def box(x): return "[{0[x]:g},{0[y]:g},{0[z]:g}]-[{1[x]:g},{1[y]:g},{1[z]:g}]".format(x["box"]["min"], x["box"]["max"])
summary = (f"domain {box(m['domain'])} ({m['domain']['name']}, material {m['domain']['material']}); "
           + "; ".join(f"{x['name']} (material {x['material']}) {box(x)}" for x in m["bodies"])
           + f"; baseSize {d['baseSize']:g}; bubble centre ({b['center']['x']:g},{b['center']['y']:g},{b['center']['z']:g})"
           f" radius {b['radius']:g} size {b['size']:g}")
json.dump({
    "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    "cpu": cpu.group(1) if cpu else platform.processor(), "nproc": os.cpu_count(),
    "virt": ("virtual machine, " + virt.group(1) + " hypervisor") if virt else "bare metal or unknown",
    "mem_gib": mem / 2**20, "kernel": platform.release(),
    "debian": open("/etc/debian_version").read().strip() if os.path.exists("/etc/debian_version") else "?",
    "hexmesh_version": sh(hexmesh, "--version"), "commit": commit,
    "binary": hexmesh + " built " + datetime.datetime.fromtimestamp(
        os.path.getmtime(hexmesh), datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    "build_type": cache.get("CMAKE_BUILD_TYPE", "?"),
    "compiler": sh(compiler, "--version").splitlines()[0] if compiler else "?",
    "runs": int(runs), "load_before": load, "model": model, "model_summary": summary,
}, open(out, "w"), indent=1)
EOF

# One timed run: TOOL INDEX COMMAND...; /proc/stat before and after, for the CPU time the
# rest of the machine used meanwhile.
timed() {
  local tool=$1 i=$2; shift 2
  head -1 /proc/stat > "$RUN_DIR/$tool.$i.stat0"
  if ! "$TIME" -v -o "$RUN_DIR/$tool.$i.time" "$@" > "$RUN_DIR/$tool.$i.out" 2> "$RUN_DIR/$tool.$i.err"; then
    echo "bench/run.sh: $tool run $i failed:" >&2
    tail -n 20 "$RUN_DIR/$tool.$i.err" "$RUN_DIR/$tool.$i.out" >&2
    exit 1
  fi
  head -1 /proc/stat > "$RUN_DIR/$tool.$i.stat1"
  printf '   %-9s run %d: %s s wall, %s kB peak RSS\n' "$tool" "$i" \
    "$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$RUN_DIR/$tool.$i.time")" \
    "$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$RUN_DIR/$tool.$i.time")"
}

echo "== timed runs ($RUNS per tool, interleaved; load average before: $LOAD_BEFORE)"
for i in $(seq 1 "$RUNS"); do
  # Each run starts from no output file; the previous run's is removed untimed.
  rm -f "$RUN_DIR/hexmesh.msh"
  timed hexmesh "$i" "$HEXMESH" mesh "$MODEL" --local -q \
    -o "$RUN_DIR/hexmesh.msh" --stats-json "$RUN_DIR/hexmesh.stats.json"
  if [ "$GMSH" = 1 ]; then
    rm -f "$RUN_DIR/gmsh.msh"
    timed gmsh "$i" "$PY" bench/gmsh_mesh.py "$MODEL" "$RUN_DIR/gmsh.msh" \
      --tet-factor "$TET_FACTOR" --threads "$GMSH_THREADS" --result "$RUN_DIR/gmsh.result.$i.json"
  fi
  if [ "$HXT" = 1 ]; then
    rm -f "$RUN_DIR/gmsh-hxt.msh"
    timed gmsh-hxt "$i" "$PY" bench/gmsh_mesh.py "$MODEL" "$RUN_DIR/gmsh-hxt.msh" --algorithm3d 10 \
      --tet-factor "$TET_FACTOR" --threads "$GMSH_THREADS" --result "$RUN_DIR/gmsh-hxt.result.$i.json"
  fi
done

echo "== counting hexes in the .msh files (bench/msh_stats.py)"
"$PY" bench/msh_stats.py "$RUN_DIR/hexmesh.msh" > "$RUN_DIR/hexmesh.msh.json"
[ "$GMSH" = 0 ] || "$PY" bench/msh_stats.py "$RUN_DIR/gmsh.msh" > "$RUN_DIR/gmsh.msh.json"
[ "$HXT" = 0 ] || "$PY" bench/msh_stats.py "$RUN_DIR/gmsh-hxt.msh" > "$RUN_DIR/gmsh-hxt.msh.json"

"$PY" - "$RUN_DIR/env.json" "$(cut -d' ' -f1-3 /proc/loadavg)" <<'EOF'
import json, sys
p, load = sys.argv[1:]
e = json.load(open(p)); e["load_after"] = load; json.dump(e, open(p, "w"), indent=1)
EOF

echo "== results"
mkdir -p "$(dirname "$OUT")"
status=0
"$PY" bench/report.py "$RUN_DIR" "$OUT" --json "${OUT%.md}.json" || status=$?
echo "written: $OUT, ${OUT%.md}.json"
exit $status
