#!/usr/bin/python3
"""Writes the benchmark model, bench/models/bench_1m.json (or the path given).

    make_model.py [OUT.json]

A 200 x 200 x 160 mm air box (material 1) holding an iron block (material 2, 50 x 50 x 40)
and a copper block (material 3, 40 x 40 x 40) 30 mm apart, with one refinement bubble of
radius 50 around the iron block. baseSize 10 gives a 20 x 20 x 16 base grid (8,000 cells);
the bubble asks for edges <= 1.2, i.e. two 27-tree levels (10 / 9 = 1.11 mm), which makes
hexmesh 0.1.0 produce 988,732 hexes (tuned to be about 1,000,000).
"""

import json
import os
import sys


def pt(x, y, z):
    return {"x": x, "y": y, "z": z}


MODEL = {
    "name": "bench_1m: air box with iron and copper blocks, one bubble",
    "domain": {"box": {"min": pt(0, 0, 0), "max": pt(200, 200, 160)}, "material": 1, "name": "air"},
    "bodies": [
        {"name": "iron", "material": 2, "box": {"min": pt(40, 50, 50), "max": pt(90, 100, 90)}},
        {"name": "copper", "material": 3, "box": {"min": pt(120, 110, 60), "max": pt(160, 150, 100)}},
    ],
    "density": {
        "baseSize": 10,
        "bubbles": [{"center": pt(65, 75, 70), "radius": 50, "size": 1.2}],
        "maxElements": 5000000,
    },
}


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "models", "bench_1m.json")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    text = json.dumps(MODEL, indent=1) + "\n"
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, out)
    print(out)


if __name__ == "__main__":
    main()
