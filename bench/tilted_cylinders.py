#!/usr/bin/python3
"""Tilted cylinders (issue 4: cylinders in any orientation, no inverted hex).

    /usr/bin/python3 bench/tilted_cylinders.py [--hexmesh build/client/hexmesh] [--case N]

Meshes nine cylinders whose axes are no coordinate axis (sizes, positions and directions
chosen so the lattice meets their rims at different angles and phases; case 1 is the README's
tilted cylinder) with `hexmesh mesh MODEL --local --stats-json`, in an 80^3 air box of base
size 4 with one bubble of size 1.34 (case 5: a 40^3 box, bubble size 1.5), and prints per
case: hexes, hexes unpinched, fit seconds, attempts, whether the rims were held and how many
of their nodes were let go, inverted hexes after fitting and at the end, the minimum scaled
Jacobian, the iron's volume error and the largest interface-node distance (relative to the
local size); with --rims also the largest arc of each rim without an interface node on it
(held rims: about 2, one bubble size and a half). The last line sums the inverted hexes and
gives the worst minimum. Exit status 0 when no case has an inverted hex, 1 otherwise, 2 on a failed run.

    --random N --seed S   N random tilted cylinders instead
    --along-z             35 cylinders along z (the 2.5D method), caps inside the bubble
    --along-z --random N --seed S
                          N cylinders along random coordinate axes in the 40^3 box, many with
                          a cap outside the bubble (where the 27-tree grades)
    --on-side [--random N] [--seed S]
                          N (default 30) cylinders along random coordinate axes in the 40^3
                          box with a cap on a domain side (one in five through the box, both
                          caps on sides), where the bubble ends short of the side
"""
import argparse
import contextlib
import io
import json
import math
import os
import random
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (domain half width, bubble centre, bubble radius, bubble size, base, axis, radius)
CASES = [
    (40, (0, 0, 0), 36, 1.34, (-9, -11, -19), (20, 20, 40), 12),
    (40, (0, 0, 0), 36, 1.34, (-10, -10, -20), (20, 20, 40), 12),
    (40, (0, 0, 0), 36, 1.34, (-10, -10, -20), (30, 10, 20), 10),
    (40, (0, 0, 0), 36, 1.34, (-5, -10, -20), (10, 20, 40), 9),
    (40, (0, 0, 0), 36, 1.34, (-13, -7, -11), (25, 15, 22), 8),
    (20, (-3, -3, -3), 16, 1.5, (-6, -6, -9), (6, 6, 12), 5),
    (40, (0, 0, 0), 36, 1.34, (-20, -3, -2), (40, 10, 0), 10),
    (40, (0, 0, 0), 36, 1.34, (-15, -15, -15), (30, 30, 30), 7),
    (40, (0, 0, 0), 36, 1.34, (-8, -9, -21), (3, 5, 40), 11),
]


# Cylinders along z (the 2.5D method): radii 3-10, five offsets of the base from the lattice,
# length 15, in a 40^3 box of base size 4 with a bubble of size 1.5 (`--along-z`).
ALONG_Z = [(20, (0, 0, 0), 16, 1.5, (ox, oy, -7.5), (0, 0, 15), r)
           for r in (3, 4, 5, 6, 7, 8, 10) for ox, oy in ((0, 0), (0.3, 0.2), (0.5, 0.5), (0.7, 0.1), (1.1, 0.9))]


def random_cases(n, seed):
    """n cylinders in the 80^3 box: a random direction, radius 6-13, length 25-50, centred
    within 8 of the origin (so inside the bubble of radius 36), rounded to 0.01."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        while True:
            d = [rng.gauss(0, 1) for _ in range(3)]
            norm = math.sqrt(sum(x * x for x in d))
            if norm > 1e-3:
                break
        length, r = rng.uniform(25, 50), rng.uniform(6, 13)
        axis = tuple(round(x / norm * length, 2) for x in d)
        centre = [rng.uniform(-8, 8) for _ in range(3)]
        base = tuple(round(centre[k] - axis[k] / 2, 2) for k in range(3))
        out.append((40, (0, 0, 0), 36, 1.34, base, axis, round(r, 2)))
    return out


def random_axis_cases(n, seed):
    """n cylinders along a random coordinate axis (either sense; the 2.5D method) in the 40^3
    box of --along-z: radius 3-10, length 10-30, centre within 4 of the origin, rounded to 0.01."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        k, sense = rng.randrange(3), rng.choice((-1, 1))
        length, r = rng.uniform(10, 30), rng.uniform(3, 10)
        axis = tuple(sense * round(length, 2) if j == k else 0 for j in range(3))
        centre = [rng.uniform(-4, 4) for _ in range(3)]
        base = tuple(round(centre[j] - axis[j] / 2, 2) for j in range(3))
        out.append((20, (0, 0, 0), 16, 1.5, base, axis, round(r, 2)))
    return out


def on_side_cases(n, seed):
    """n cylinders along a random coordinate axis of the 40^3 box of --along-z with a cap on
    a random domain side: radius 3-10, length 10-35 (one in five 40: through the box, both
    caps on sides), the axis line within 4 of the box's centre line, rounded to 0.01."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        k, high = rng.randrange(3), rng.random() < 0.5
        length = 40.0 if rng.random() < 0.2 else round(rng.uniform(10, 35), 2)
        r = round(rng.uniform(3, 10), 2)
        base = [round(rng.uniform(-4, 4), 2) for _ in range(3)]
        base[k] = 20.0 if high else -20.0
        axis = tuple((-length if high else length) if j == k else 0 for j in range(3))
        out.append((20, (0, 0, 0), 16, 1.5, tuple(base), axis, r))
    return out


def pt(p):
    return {"x": p[0], "y": p[1], "z": p[2]}


def model(case, curvature=0.0):
    half, centre, br, bs, base, axis, r = case
    return {"name": "tilted cylinder",
            "domain": {"box": {"min": pt((-half,) * 3), "max": pt((half,) * 3)}, "material": 1, "name": "air"},
            "bodies": [{"name": "iron", "material": 2, "cylinder": {"base": pt(base), "axis": pt(axis), "radius": r}}],
            "density": {"baseSize": 4, "bubbles": [{"center": pt(centre), "radius": br, "size": bs}],
                        "maxElements": 2000000 if curvature == 0 else 20000000, "curvatureSize": curvature}}


def run_hexmesh(hexmesh, model_dict, path, extra=()):
    """Writes the model to path, runs `hexmesh mesh path --local -q --stats-json` and returns
    (stats, None), or (None, the error) when hexmesh failed."""
    stats = path[:-len(".json")] + ".stats.json"
    json.dump(model_dict, open(path, "w"))
    r = subprocess.run([hexmesh, "mesh", path, "--local", "-q", "--stats-json", stats] + list(extra),
                       capture_output=True, text=True)
    if r.returncode != 0:
        return None, f"hexmesh exited {r.returncode}: {r.stderr.strip()[-500:]}"
    return json.load(open(stats)), None


def rims(msh, case):
    """' rim gaps G0 G1': the largest arc (length units) of each rim without an interface node."""
    sys.path.insert(0, os.path.join(ROOT, "tests", "fitting"))
    from fit_test import rim_gaps
    cyl = model(case)["bodies"][0]["cylinder"]
    with contextlib.redirect_stdout(io.StringIO()):  # meshio's reader prints a blank line
        gaps = rim_gaps(msh, cyl)
    return " rim gaps " + " ".join(f"{gap:.2f}" for _, gap in gaps)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hexmesh", default=os.path.join(ROOT, "build", "client", "hexmesh"))
    ap.add_argument("--case", type=int, help="only this case (0-based)")
    ap.add_argument("--random", type=int, metavar="N",
                    help="N random cylinders instead (axis, radius 6-13, length 25-50, centre within 8 of the origin)")
    ap.add_argument("--seed", type=int, default=1, help="seed of --random (default 1)")
    ap.add_argument("--along-z", action="store_true",
                    help="the 35 cylinders along z instead (radii 3-10, five offsets; the 2.5D method); "
                         "with --random N: N cylinders along random coordinate axes (radius 3-10, length 10-30)")
    ap.add_argument("--on-side", action="store_true",
                    help="cylinders along random coordinate axes with a cap on a domain side instead "
                         "(--random N, default 30; the 2.5D method)")
    ap.add_argument("--curvature", type=float, default=0.0,
                    help="density.curvatureSize of the requests (default 0: the bubbles alone)")
    ap.add_argument("--rims", action="store_true",
                    help="also write each mesh and print the largest arc of each rim without an interface "
                         "node on it (tests/fitting/fit_test.py's rim_gaps, meshio)")
    a = ap.parse_args()
    cases = CASES if a.random is None else random_cases(a.random, a.seed)
    if a.along_z:
        cases = ALONG_Z if a.random is None else random_axis_cases(a.random, a.seed)
    if a.on_side:
        cases = on_side_cases(30 if a.random is None else a.random, a.seed)
    total, worst = 0, 1.0
    with tempfile.TemporaryDirectory() as tmp:
        for i, case in enumerate(cases):
            if a.case is not None and i != a.case:
                continue
            msh = os.path.join(tmp, f"c{i}.msh")
            s, err = run_hexmesh(a.hexmesh, model(case, a.curvature), os.path.join(tmp, f"c{i}.json"),
                                 ["-o", msh] if a.rims else [])
            if err:
                print(f"case {i}: {err}")
                return 2
            fit, sj = s["fit"], s["scaled_jacobian"]
            iron = [v for v in fit["volumes"] if v["material"] == 2][0]
            inverted = sj.get("below_0", 0)
            total += inverted
            worst = min(worst, sj["min"])
            print(f"case {i}: base {case[4]} axis {case[5]} r {case[6]}: hexes {s['hexes']} unpinched {fit.get('hexes_unpinched', 0)} "
                  f"fit {fit['seconds']:.2f} s attempts {fit.get('attempts', 1)} edges {'held' if fit.get('features_held', True) else 'rounded'} "
                  f"released {fit.get('feature_nodes_released', 0)} of {fit.get('feature_nodes', 0)} inverted after fit {fit.get('inverted_after_fit', 0)} "
                  f"final {inverted} min SJ {sj['min']:.3f} iron volume {100 * iron['relative_error']:+.3f} % "
                  f"distance {fit['max_distance_relative']:.1e}" + (rims(msh, case) if a.rims else ""), flush=True)
    print(f"total inverted {total}, worst min SJ {worst:.3f}")
    return 0 if total == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
