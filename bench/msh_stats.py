#!/usr/bin/python3
"""Counts the elements of a Gmsh MSH 4.1 ASCII file and the hexes' minimum scaled Jacobian.

    msh_stats.py FILE.msh [--no-quality]

Independent of both mesh generators: reads the $Nodes and $Elements sections directly and
prints a JSON object {"file", "bytes", "nodes", "elements": {type name: count}, "hexes",
"scaled_jacobian_min", "scaled_jacobian_below_0"}. The scaled Jacobian is Verdict's corner
definition (the one hexmesh reports): for each of the 8 corners the determinant of its three
unit edge vectors, the minimum over the corners; 1 for a cube, <= 0 for an inverted corner.
"""

import argparse
import itertools
import json
import os
import sys

import numpy as np

TYPE_NAMES = {1: "line2", 2: "tri3", 3: "quad4", 4: "tet4", 5: "hex8", 6: "prism6", 7: "pyramid5", 15: "point"}
NODES_PER_TYPE = {1: 2, 2: 3, 3: 4, 4: 4, 5: 8, 6: 6, 7: 5, 15: 1}
# Corner c's three edge neighbours, right-handed (Gmsh/VTK hex numbering).
CORNER_FRAMES = [(1, 3, 4), (2, 0, 5), (3, 1, 6), (0, 2, 7), (7, 5, 0), (4, 6, 1), (5, 7, 2), (6, 4, 3)]


def numbers(lines, dtype):
    return np.fromstring(b"".join(lines).decode(), dtype=dtype, sep=" ")


def read_msh(path):
    coords = {}
    hex_blocks = []
    counts = {}
    with open(path, "rb") as f:
        line = f.readline()
        while line:
            s = line.strip()
            if s == b"$MeshFormat":
                version, ftype, _ = f.readline().split()
                if not version.startswith(b"4.") or ftype != b"0":
                    sys.exit(f"msh_stats.py: {path}: only MSH 4.x ASCII is supported")
            elif s == b"$Nodes":
                nblocks, _, _, _ = map(int, f.readline().split())
                for _ in range(nblocks):
                    _, _, parametric, n = map(int, f.readline().split())
                    if parametric:
                        sys.exit(f"msh_stats.py: {path}: parametric nodes are not supported")
                    if n == 0:
                        continue
                    tags = numbers(itertools.islice(f, n), np.int64)
                    xyz = numbers(itertools.islice(f, n), np.float64).reshape(n, 3)
                    coords[len(coords)] = (tags, xyz)
            elif s == b"$Elements":
                nblocks, _, _, _ = map(int, f.readline().split())
                for _ in range(nblocks):
                    _, _, etype, n = map(int, f.readline().split())
                    counts[etype] = counts.get(etype, 0) + n
                    rows = itertools.islice(f, n)
                    if etype == 5 and n:
                        hex_blocks.append(numbers(rows, np.int64).reshape(n, 9)[:, 1:])
                    else:
                        for _ in rows:
                            pass
            line = f.readline()
    return coords, counts, hex_blocks


def min_scaled_jacobian(points, hexes, chunk=200000):
    worst, below0 = np.inf, 0
    for start in range(0, len(hexes), chunk):
        h = hexes[start:start + chunk]
        P = points[h]  # (n, 8, 3)
        sj = np.full(len(h), np.inf)
        for c, (a, b, d) in enumerate(CORNER_FRAMES):
            e = [P[:, k] - P[:, c] for k in (a, b, d)]
            n = [np.linalg.norm(v, axis=1) for v in e]
            zero = (n[0] == 0) | (n[1] == 0) | (n[2] == 0)
            u = [v / np.where(m > 0, m, 1.0)[:, None] for v, m in zip(e, n)]
            det = np.einsum("ij,ij->i", u[0], np.cross(u[1], u[2]))
            sj = np.minimum(sj, np.where(zero, 0.0, det))
        worst = min(worst, float(sj.min()))
        below0 += int((sj <= 0).sum())
    return worst, below0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("msh")
    ap.add_argument("--no-quality", action="store_true")
    args = ap.parse_args()
    coords, counts, hex_blocks = read_msh(args.msh)
    n_nodes = sum(len(t) for t, _ in coords.values())
    out = {"file": args.msh, "bytes": os.path.getsize(args.msh), "nodes": n_nodes,
           "elements": {TYPE_NAMES.get(k, str(k)): v for k, v in sorted(counts.items())},
           "hexes": counts.get(5, 0)}
    if not args.no_quality and hex_blocks:
        max_tag = max(int(t.max()) for t, _ in coords.values())
        points = np.full((max_tag + 1, 3), np.nan)
        for tags, xyz in coords.values():
            points[tags] = xyz
        hexes = np.concatenate(hex_blocks)
        if np.isnan(points[hexes]).any():
            sys.exit(f"msh_stats.py: {args.msh}: a hex uses an undefined node")
        out["scaled_jacobian_min"], out["scaled_jacobian_below_0"] = min_scaled_jacobian(points, hexes)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
