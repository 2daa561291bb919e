#!/usr/bin/python3
"""Prisms with corners (issue 4: slanted edges, sharp corners on no DRM plane; the 2.5D method).

    /usr/bin/python3 bench/extruded_prisms.py [--hexmesh build/client/hexmesh]

Meshes six outlines (a triangle with 56-degree corners, a slanted L with a reflex corner, a
hexagon, a D shape of two straight edges and an arc, a thin slanted bar 3.3-4.5 wide, a slanted
quadrilateral) as Z prisms in a 40^3 air box of base size 4 with one bubble (centre 0, radius
16, size 1.5), each at four placements along z: inside the bubble (-8..8), from the side z = -20
to 6.3, through the box (both caps on sides) and from -13.7 to the side z = 20, with
`hexmesh mesh MODEL --local --stats-json`. Prints per case: hexes, fit attempts, whether the
2.5D hexes were fitted a second time with untangling, inverted hexes after fitting and at the
end, the minimum scaled Jacobian and the iron's volume error. The last line counts the cases
with inverted hexes and below 0.3. Exit status 0 when none has an inverted hex, 1 otherwise,
2 on a failed run.
"""
import argparse
import os
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "bench"))
from tilted_cylinders import run_hexmesh  # noqa: E402

OUTLINES = {
    "triangle": [(-6.3, -5.1), (7.2, -3.3), (-1.1, 8.4)],
    "slanted_L": [(-7.3, -6.2), (5.1, -4.9), (4.6, -0.7), (-1.9, -1.3), (-2.6, 7.1), (-7.9, 6.6)],
    "hexagon": [(8.1, 0.3), (4.2, 7.2), (-3.9, 7.1), (-8.2, -0.2), (-4.1, -7.1), (3.8, -7.2)],
    "D_shape": [(-5.3, -6.1, 0), (5.2, -6.3, 0.8), (-5.1, 6.2, 0)],
    "thin_bar": [(-7.3, -1.1), (6.6, -2.9), (7.4, 0.4), (-6.8, 2.2)],
    "quadrilateral": [(-6.7, -4.3), (6.3, -2.3), (4.3, 6.7), (-4.7, 4.7)],
}
PLACEMENTS = [(-8, 8), (-20, 6.3), (-20, 20), (-13.7, 20)]


def model(outline, low, high):
    points = []
    for p in outline:
        q = {"u": p[0], "v": p[1]}
        if len(p) > 2 and p[2]:
            q["bulge"] = p[2]
        points.append(q)
    return {"name": "prism",
            "domain": {"box": {"min": {"x": -20, "y": -20, "z": -20}, "max": {"x": 20, "y": 20, "z": 20}},
                       "material": 1, "name": "air"},
            "bodies": [{"name": "iron", "material": 2, "prism": {"axis": "Z", "low": low, "high": high, "outline": points}}],
            "density": {"baseSize": 4, "bubbles": [{"center": {"x": 0, "y": 0, "z": 0}, "radius": 16, "size": 1.5}],
                        "maxElements": 2000000}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hexmesh", default=os.path.join(ROOT, "build", "client", "hexmesh"))
    a = ap.parse_args()
    inverted_cases, poor_cases = 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, outline in OUTLINES.items():
            for low, high in PLACEMENTS:
                s, err = run_hexmesh(a.hexmesh, model(outline, low, high), os.path.join(tmp, "m.json"))
                if err:
                    print(f"{name} z {low}..{high}: {err}")
                    return 2
                fit, sj = s["fit"], s["scaled_jacobian"]
                iron = [v for v in fit["volumes"] if v["material"] == 2][0]
                inverted = sj.get("below_0", 0)
                inverted_cases += inverted > 0
                poor_cases += sj["min"] < 0.3
                print(f"{name} z {low}..{high}: hexes {s['hexes']} attempts {fit.get('attempts', 1)} "
                      f"refitted {'yes' if fit.get('extruded_untangled', False) else 'no'} "
                      f"inverted after fit {fit.get('inverted_after_fit', 0)} final {inverted} min SJ {sj['min']:.3f} "
                      f"iron volume {100 * iron['relative_error']:+.4f} %", flush=True)
    print(f"cases with inverted hexes {inverted_cases}, below 0.3 {poor_cases}")
    return 0 if inverted_cases == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
