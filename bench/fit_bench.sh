#!/bin/bash
# Fitting benchmark (issue 4): on the TEAM 7 model, boundary fitting and smoothing may cost
# at most 3x the axis-aligned pipeline per hex.
#
#   bench/fit_bench.sh [--runs N] [--write] [--model FILE] [--limit X] [--keep]
#
# Times `hexmesh mesh MODEL --local --stats-json` on examples/team7/team7_primitives.json
# (the racetrack coil with bulge arcs and its air opening: fitted) and on the same model made
# rectilinear (the coil's and the opening's arc corners squared off: bulge 0 and the corner
# points at the bounding rectangles' corners, so nothing is fitted), N runs of each,
# interleaved, as separate processes. Per run: seconds per hex = the sum of the report's
# stage_seconds (recognize, refine, build, fit, improve, quality, and write with --write) /
# hexes, and the wall time of the process / hexes. Prints the median of each per model, the ratio fitted /
# rectilinear, and the fitted run's stage breakdown.
#   --runs N    timed runs per model (default 3; medians are reported)
#   --write     also write a binary .msh in both (default: no mesh file for either)
#   --model F   the curved model (default examples/team7/team7_primitives.json)
#   --limit X   the largest allowed ratio (default 3)
#   --keep      keep the run directory and print its path
# Environment: HEXMESH (default build/client/hexmesh).
# Exit status: 0 ratio <= limit, 1 above it or a run failed, 2 usage or setup error.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
PY=/usr/bin/python3
HEXMESH=${HEXMESH:-build/client/hexmesh}
MODEL=examples/team7/team7_primitives.json
RUNS=3
WRITE=0
LIMIT=3
KEEP=0

while [ $# -gt 0 ]; do
  case "$1" in
    --runs) RUNS=${2:?--runs needs a number}; shift 2 ;;
    --write) WRITE=1; shift ;;
    --model) MODEL=${2:?--model needs a file}; shift 2 ;;
    --limit) LIMIT=${2:?--limit needs a number}; shift 2 ;;
    --keep) KEEP=1; shift ;;
    -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    *) echo "bench/fit_bench.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -x "$HEXMESH" ] || { echo "bench/fit_bench.sh: no hexmesh at $HEXMESH (build first, or set HEXMESH)" >&2; exit 2; }
[ -f "$MODEL" ] || { echo "bench/fit_bench.sh: no model $MODEL" >&2; exit 2; }

DIR=$(mktemp -d /tmp/fit_bench.XXXXXX)
[ "$KEEP" = 1 ] || trap 'rm -rf "$DIR"' EXIT

# The rectilinear twin: every prism outline with arcs becomes its bounding rectangle (for
# the TEAM 7 racetracks: the square-cornered coil x 94..294, y 0..200 and opening x 119..269,
# y 25..175); everything else, density included, is the same.
$PY - "$MODEL" "$DIR/rectilinear.json" <<'EOF'
import json, sys
m = json.load(open(sys.argv[1]))
for b in m["bodies"]:
    p = b.get("prism")
    if p and any(q.get("bulge", 0) for q in p["outline"]):
        us = [q["u"] for q in p["outline"]]
        vs = [q["v"] for q in p["outline"]]
        p["outline"] = [{"u": min(us), "v": min(vs)}, {"u": max(us), "v": min(vs)},
                        {"u": max(us), "v": max(vs)}, {"u": min(us), "v": max(vs)}]
m["name"] = m.get("name", "") + " (rectilinear twin)"
json.dump(m, open(sys.argv[2], "w"), indent=1)
EOF
cp "$MODEL" "$DIR/fitted.json"

run_one() {  # model-name run-index
  local name=$1 i=$2 out=() t0 t1
  [ "$WRITE" = 1 ] && out=(-o "$DIR/$name.$i.msh" --binary)
  t0=$(date +%s.%N)
  if ! "$HEXMESH" mesh "$DIR/$name.json" --local -q "${out[@]}" --stats-json "$DIR/$name.$i.stats.json" \
      > "$DIR/$name.$i.out" 2> "$DIR/$name.$i.err"; then
    echo "PROBLEM: $name run $i failed: $(tail -3 "$DIR/$name.$i.err")" >&2
    return 1
  fi
  t1=$(date +%s.%N)
  echo "$t0 $t1" > "$DIR/$name.$i.wall"
  rm -f "$DIR/$name.$i.msh"
}

echo "fitting benchmark: $MODEL vs its rectilinear twin, $RUNS interleaved runs each, file writing $([ "$WRITE" = 1 ] && echo on || echo off)"
echo "hexmesh $("$HEXMESH" --version 2>/dev/null | head -1), $(nproc) cores, commit $(git rev-parse --short HEAD 2>/dev/null || echo '?')"
status=0
for i in $(seq 1 "$RUNS"); do
  run_one rectilinear "$i" || status=1
  run_one fitted "$i" || status=1
done
[ "$status" = 0 ] || exit 1

rc=0
$PY - "$DIR" "$RUNS" "$LIMIT" <<'EOF' || rc=$?
import json, statistics, sys
d, runs, limit = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
res = {}
for name in ("rectilinear", "fitted"):
    rows = []
    for i in range(1, runs + 1):
        s = json.load(open(f"{d}/{name}.{i}.stats.json"))
        st = {x["stage"]: x["seconds"] for x in s.get("stage_seconds", [])}
        t0, t1 = map(float, open(f"{d}/{name}.{i}.wall").read().split())
        total = st.get("total", sum(v for k, v in st.items() if k not in ("total", "wall")))
        rows.append({"hexes": s["hexes"], "total": total, "wall": t1 - t0, "stages": st,
                     "fit": s.get("fit", {}), "min_sj": s.get("scaled_jacobian", {}).get("min")})
    med = lambda k: statistics.median(r[k] for r in rows)
    res[name] = {"hexes": rows[0]["hexes"], "total": med("total"), "wall": med("wall"), "rows": rows,
                 "per_hex_us": statistics.median(1e6 * r["total"] / r["hexes"] for r in rows),
                 "wall_per_hex_us": statistics.median(1e6 * r["wall"] / r["hexes"] for r in rows)}
    print(f"{name:12s} {res[name]['hexes']:>9,} hexes  stages {res[name]['total']:7.3f} s  "
          f"wall {res[name]['wall']:7.3f} s  {res[name]['per_hex_us']:7.3f} us/hex "
          f"({res[name]['wall_per_hex_us']:.3f} us/hex by wall)  min SJ {rows[0]['min_sj']:.3f}")
f, r = res["fitted"], res["rectilinear"]
ratio = f["per_hex_us"] / r["per_hex_us"]
ratio_wall = f["wall_per_hex_us"] / r["wall_per_hex_us"]
def stage_medians(rows):
    stages = {}
    for row in rows:
        for k, v in row["stages"].items():
            stages.setdefault(k, []).append(v)
    return {k: statistics.median(v) for k, v in stages.items()}
fs = stage_medians(f["rows"])
print("fitted stages (median s): " + ", ".join(f"{k} {v:.3f}" for k, v in fs.items()))
print("rectilinear stages (median s): " + ", ".join(f"{k} {v:.3f}" for k, v in stage_medians(r["rows"]).items()))
fit = f["rows"][0]["fit"]
if fit:
    print(f"fit: {fit.get('solids', 0)} solids, {fit.get('interface_nodes', 0)} interface nodes, "
          f"{fit.get('padding_hexes', 0)} padding hexes, max distance {fit.get('max_distance_relative', 0):.3%} of the local size")
extra = (fs.get("fit", 0.0) + fs.get("improve", 0.0)) / f["hexes"] * 1e6
print(f"fitted fit + improve stages alone: {extra:.3f} us/hex = {extra / r['per_hex_us']:.2f}x the rectilinear "
      f"pipeline per hex")
passed = ratio <= limit
verdict = "PASS" if passed else "FAIL"
print(f"ratio fitted / rectilinear per hex: {ratio:.2f}x by the report's stages ({ratio_wall:.2f}x by wall); "
      f"limit {limit:g}x: {verdict}")
json.dump({"fitted": {k: v for k, v in f.items() if k != "rows"},
           "rectilinear": {k: v for k, v in r.items() if k != "rows"},
           "ratio": ratio, "ratio_wall": ratio_wall, "limit": limit,
           "fitted_stage_medians": fs},
          open(f"{d}/fit_bench.json", "w"), indent=1)
sys.exit(0 if passed else 1)
EOF
[ "$KEEP" = 1 ] && echo "run directory: $DIR"
exit $rc
