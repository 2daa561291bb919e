#!/usr/bin/python3
"""Stretched base cells (thin DRM intervals): the meshes' quality and size.

    /usr/bin/python3 bench/stretched_cells.py [--hexmesh build/client/hexmesh]

Meshes, in the 40^3 air box of base size 4 with one bubble of size 1.5 (radius 16) at the
centre, the models of tests/core/plan_refinement_test.cpp (StretchedCellsKeepNoPoorTemplate)
and a few more: a box whose face lies 0.5, 1 and 1.5 from the side x = -20, a gap of 0.6
between two blocks, a plate 1.2 thick, and the cylinder of radius 5.09 along x whose cap lies
0.5 and 1 from that side. Each runs `hexmesh mesh MODEL --local -q --stats-json` and prints
hexes, the scaled Jacobian minimum as built and at the end, the hexes left below the
improvement target, the refinement's figures (thin_cell_refinements, thin_templates_kept,
thin_cell_hexes_refused) and the run's seconds. Exit status 0, or 2 on a failed run.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def pt(p):
    return {"x": p[0], "y": p[1], "z": p[2]}


def box(name, material, lo, hi):
    return {"name": name, "material": material, "box": {"min": pt(lo), "max": pt(hi)}}


def cylinder(x0):
    return {"name": "iron", "material": 2,
            "cylinder": {"base": pt((x0, 0.52, -2.96)), "axis": pt((round(11.44 - x0, 2), 0, 0)), "radius": 5.09}}


CASES = [
    ("box 0.5 from a side", [box("iron", 2, (-19.5, -4.3, -3.7), (5.2, 4.1, 4.4))]),
    ("box 1 from a side", [box("iron", 2, (-19, -4.3, -3.7), (5.2, 4.1, 4.4))]),
    ("box 1.5 from a side", [box("iron", 2, (-18.5, -4.3, -3.7), (5.2, 4.1, 4.4))]),
    ("gap of 0.6 between two blocks", [box("iron", 2, (-9, -6, -5), (-0.3, 6, 5)),
                                       box("copper", 3, (0.3, -6, -5), (9, 6, 5))]),
    ("plate 1.2 thick", [box("iron", 2, (-12, -18, -0.6), (14, 8, 0.6))]),
    ("cylinder cap 0.5 from a side", [cylinder(-19.5)]),
    ("cylinder cap 1 from a side", [cylinder(-19)]),
]


def model(name, bodies):
    return {"name": name,
            "domain": {"box": {"min": pt((-20,) * 3), "max": pt((20,) * 3)}, "material": 1, "name": "air"},
            "bodies": bodies,
            "density": {"baseSize": 4, "bubbles": [{"center": pt((0, 0, 0)), "radius": 16, "size": 1.5}]}}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hexmesh", default=os.path.join(ROOT, "build", "client", "hexmesh"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, bodies) in enumerate(CASES):
            path, stats = os.path.join(tmp, f"m{i}.json"), os.path.join(tmp, f"m{i}.stats.json")
            json.dump(model(name, bodies), open(path, "w"))
            t0 = time.monotonic()
            r = subprocess.run([a.hexmesh, "mesh", path, "--local", "-q", "--stats-json", stats],
                               capture_output=True, text=True)
            seconds = time.monotonic() - t0
            if r.returncode != 0:
                print(f"{name}: hexmesh exited {r.returncode}: {r.stderr.strip()[-500:]}")
                return 2
            s = json.load(open(stats))
            imp, ref = s.get("improve", {}), s.get("refinement", {})
            print(f"{name}: hexes {s['hexes']} min SJ built {imp.get('min_sj_before', 0):.3f} "
                  f"final {s['scaled_jacobian']['min']:.3f} below {imp.get('target_min_sj', 0):.2f} "
                  f"{imp.get('hexes_below_target_after', 0)} thin_cell_refinements "
                  f"{ref.get('thin_cell_refinements', 0)} thin_templates_kept {ref.get('thin_templates_kept', 0)} "
                  f"thin_cell_hexes_refused {ref.get('thin_cell_hexes_refused', 0)} run {seconds:.2f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
