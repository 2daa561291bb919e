#!/usr/bin/python3
"""Writes team7.dxf, the TEAM Workshop Problem 7 geometry as 2.5D DXF bodies (ezdxf):

    make_team7_dxf.py [--out DIR]      (default: this script's folder)

  layer PLATE  a closed LWPOLYLINE, the 294 x 294 outline, with the 108 x 108 hole as a
               nested closed outline (a hole, even-odd), thickness 19 at elevation 0:
               the aluminium plate x 0..294, y 0..294, z 0..19;
  layer COIL   the racetrack coil's outer outline (x 94..294, y 0..200, corner radius 50)
               and inner outline (x 119..269, y 25..175, radius 25), counter-clockwise
               LWPOLYLINEs with bulge tan(pi/8) on the four corner arcs, thickness 100 at
               elevation 49: the coil z 49..149 with its opening;
  $INSUNITS 4 (mm).

With --out DIR, team7_dxf.json (the model that reads it, by layer) is copied beside it so
that its relative "path" resolves. Geometry: /work/shared/benchmarks/team7.md.
"""
import argparse
import math
import os
import shutil

import ezdxf

HERE = os.path.dirname(os.path.abspath(__file__))
BULGE = math.tan(math.pi / 8)  # a quarter-circle arc


def racetrack(x0, y0, x1, y1, r):
    """(x, y, bulge) points, counter-clockwise; the bulge curves the edge to the next point."""
    return [(x0 + r, y0, 0), (x1 - r, y0, BULGE), (x1, y0 + r, 0), (x1, y1 - r, BULGE),
            (x1 - r, y1, 0), (x0 + r, y1, BULGE), (x0, y1 - r, 0), (x0, y0 + r, BULGE)]


def square(x0, y0, x1, y1):
    return [(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)]


def write(path):
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4  # millimetres
    doc.layers.add("PLATE", color=3)
    doc.layers.add("COIL", color=1)
    msp = doc.modelspace()
    for outline in (square(0, 0, 294, 294), square(18, 18, 126, 126)):
        msp.add_lwpolyline(outline, format="xyb", close=True,
                           dxfattribs={"layer": "PLATE", "thickness": 19, "elevation": 0})
    for outline in (racetrack(94, 0, 294, 200, 50), racetrack(119, 25, 269, 175, 25)):
        msp.add_lwpolyline(outline, format="xyb", close=True,
                           dxfattribs={"layer": "COIL", "thickness": 100, "elevation": 49})
    doc.saveas(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=HERE, help="output folder (default: beside this script)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "team7.dxf")
    write(path)
    model = os.path.join(HERE, "team7_dxf.json")
    if os.path.abspath(args.out) != HERE:
        shutil.copy(model, os.path.join(args.out, "team7_dxf.json"))
    print(f"wrote {path} ({os.path.getsize(path)} bytes)")


if __name__ == "__main__":
    main()
