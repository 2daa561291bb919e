#!/usr/bin/python3
"""Writes team7_plate.stl and team7_coil.stl, the TEAM Workshop Problem 7 solids as closed
triangle surfaces, made with Gmsh's OpenCASCADE kernel (python3-gmsh):

    make_team7_stl.py [--out DIR] [--per-circle N] [--ascii]

  plate  294 x 294 x 19 box minus the 108 x 108 through hole (x 18..126, y 18..126);
  coil   rounded rectangle x 94..294, y 0..200, corner radius 50, minus the rounded
         rectangle x 119..269, y 25..175, radius 25, extruded z 49..149.

Each section is meshed in 2D and extruded in one layer, so the side walls are one strip of
triangles whose corners lie on the true arcs: the chord error is r (1 - cos(pi / N)) with
N = --per-circle (default 180: 0.0038 mm on the 25 mm arcs, 0.0076 mm on the 50 mm ones,
a tenth of 1 % of the ~8 mm cells there). The triangles are turned consistently outward
here (Gmsh orients each OpenCASCADE face on its own) and written as binary STL (--ascii
for text). With --out DIR, team7_stl.json (the model that reads them) is copied beside
them so that its relative paths resolve. Geometry: /work/shared/benchmarks/team7.md.
"""
import argparse
import math
import os
import shutil
import struct

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def orient_outward(tris):
    """Turns the triangles (T, 3) of one closed surface so that neighbours agree (every
    edge used once in each direction) and the enclosed volume is positive. Returns them
    and the number of triangles turned by the propagation."""
    tris = np.array(tris, dtype=np.int64)
    edge_tris = {}
    for t, (a, b, c) in enumerate(tris):
        for u, v in ((a, b), (b, c), (c, a)):
            edge_tris.setdefault((min(u, v), max(u, v)), []).append(t)
    for e, ts in edge_tris.items():
        if len(ts) != 2:
            raise ValueError(f"edge {e} is used by {len(ts)} triangles: the surface is not closed/manifold")
    done = np.zeros(len(tris), dtype=bool)
    turned = 0
    for seed in range(len(tris)):
        if done[seed]:
            continue
        done[seed] = True
        stack = [seed]
        while stack:
            t = stack.pop()
            a, b, c = tris[t]
            for u, v in ((a, b), (b, c), (c, a)):
                for n in edge_tris[(min(u, v), max(u, v))]:
                    if n == t or done[n]:
                        continue
                    na, nb, nc = tris[n]
                    same = (u, v) in ((na, nb), (nb, nc), (nc, na))  # same direction: flip it
                    if same:
                        tris[n] = [na, nc, nb]
                        turned += 1
                    done[n] = True
                    stack.append(n)
    return tris, turned


def signed_volume(xyz, tris):
    p = xyz[tris]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def write_stl(path, xyz, tris, name="hexmesh", ascii=False):
    p = xyz[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    if ascii:
        with open(path, "w") as f:
            f.write(f"solid {name}\n")
            for nn, t in zip(n, p):
                f.write(f" facet normal {nn[0]:.9g} {nn[1]:.9g} {nn[2]:.9g}\n  outer loop\n")
                for v in t:
                    f.write(f"   vertex {v[0]:.17g} {v[1]:.17g} {v[2]:.17g}\n")
                f.write("  endloop\n endfacet\n")
            f.write(f"endsolid {name}\n")
        return
    rec = np.zeros(len(p), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    rec["n"], rec["v"] = n, p
    with open(path, "wb") as f:
        f.write(name.encode()[:80].ljust(80, b" ") + struct.pack("<I", len(p)))
        f.write(rec.tobytes())


def volume_surface_triangles(gmsh, volume_tag):
    """Node coordinates (indexed by node tag) and the boundary triangles of one volume."""
    tris = []
    for dim, tag in gmsh.model.getBoundary([(3, volume_tag)], combined=False, oriented=False):
        types, _, nodes = gmsh.model.mesh.getElements(2, abs(tag))
        for t, nn in zip(types, nodes):
            if t != 2:
                raise ValueError(f"surface {tag} has elements of type {t}, not triangles")
            tris += nn.astype(np.int64).reshape(-1, 3).tolist()
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    xyz = np.zeros((int(node_tags.max()) + 1, 3))
    xyz[node_tags.astype(np.int64)] = coords.reshape(-1, 3)
    return xyz, np.array(tris, dtype=np.int64)


def mesh_to_stl(gmsh, volume_tag, path, name, ascii=False):
    """Orients the volume's boundary triangles outward and writes them; returns (T, volume)."""
    xyz, tris = volume_surface_triangles(gmsh, volume_tag)
    # compact the node numbering to the nodes used (single precision in binary STL: the
    # coordinates here are exact in float32 to ~1e-5 mm)
    tris, _ = orient_outward(tris)
    if signed_volume(xyz, tris) < 0:
        tris = tris[:, [0, 2, 1]]
    write_stl(path, xyz, tris, name, ascii)
    return len(tris), signed_volume(xyz, tris)


def extruded(gmsh, section, height):
    """Extrudes the 2D entities `section` by `height` along z in one mesh layer; the volume tags."""
    out = gmsh.model.occ.extrude(section, 0, 0, height, numElements=[1])
    return [t for d, t in out if d == 3]


def build(out_dir, per_circle=180, ascii=False, verbose=False):
    import gmsh
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
        occ = gmsh.model.occ
        written = {}
        for name, make, height in (
                ("team7_plate", lambda: occ.cut([(2, occ.addRectangle(0, 0, 0, 294, 294))],
                                                [(2, occ.addRectangle(18, 18, 0, 108, 108))]), 19),
                ("team7_coil", lambda: occ.cut([(2, occ.addRectangle(94, 0, 49, 200, 200, roundedRadius=50))],
                                               [(2, occ.addRectangle(119, 25, 49, 150, 150, roundedRadius=25))]), 100)):
            gmsh.model.add(name)
            section, _ = make()
            vols = extruded(gmsh, section, height)
            occ.synchronize()
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", per_circle)
            gmsh.option.setNumber("Mesh.MeshSizeMax", 30)
            gmsh.option.setNumber("Mesh.MeshSizeMin", 0)
            gmsh.option.setNumber("Mesh.Algorithm", 6)
            gmsh.model.mesh.generate(2)
            path = os.path.join(out_dir, name + ".stl")
            n, vol = mesh_to_stl(gmsh, vols[0], path, name, ascii)
            written[name] = (path, n, vol)
            gmsh.model.remove()
        return written
    finally:
        gmsh.finalize()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=HERE, help="output folder (default: beside this script)")
    ap.add_argument("--per-circle", type=int, default=180, help="arc segments per full circle (180)")
    ap.add_argument("--ascii", action="store_true", help="ASCII STL (default binary)")
    ap.add_argument("-v", action="store_true", help="Gmsh's log on the terminal")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for name, (path, n, vol) in build(args.out, args.per_circle, args.ascii, args.v).items():
        print(f"wrote {path}: {n} triangles, {os.path.getsize(path)} bytes, enclosed volume {vol:.1f} mm^3")
    if os.path.abspath(args.out) != HERE:
        shutil.copy(os.path.join(HERE, "team7_stl.json"), os.path.join(args.out, "team7_stl.json"))
    # exact: plate 1,420,668; coil 100 ((200^2 - 150^2) - (4 - pi)(50^2 - 25^2)) = 1,589,048.6
    print(f"exact volumes: plate {294 * 294 * 19 - 108 * 108 * 19}, "
          f"coil {100 * ((200 ** 2 - 150 ** 2) - (4 - math.pi) * (50 ** 2 - 25 ** 2)):.1f}")


if __name__ == "__main__":
    main()
