#!/usr/bin/python3
"""The Gmsh side of the hexmesh benchmark: automatic all-hex meshing of a hexmesh model.

    gmsh_mesh.py MODEL.json OUT.msh [--tet-factor F] [--threads N] [--algorithm3d A]
                 [--result FILE.json]

Reads a hexmesh model (MeshRequest JSON; box domain and box bodies only) and meshes the same
geometry with Gmsh's own automatic pipeline, the way a Gmsh user would get an all-hex mesh:

  * OpenCASCADE boxes for the domain and every body, `occ.fragment` so the volumes conform
    (later bodies override earlier ones, as in hexmesh);
  * a physical volume per material and physical surfaces for the six domain faces and the
    material interfaces (hexmesh's .msh carries the same kinds of groups);
  * a mesh size field: a Ball field per bubble (size inside, baseSize outside), the minimum
    of them as background mesh; sizes from points, curvature and boundary switched off;
  * Mesh.Algorithm3D left at its default (1, Delaunay; --algorithm3d to try others, e.g. 10 =
    HXT, not what the benchmark reports), Mesh.SubdivisionAlgorithm = 2: every
    tetrahedron is split into 4 hexahedra (and every boundary triangle into 3 quads);
  * General.NumThreads = N (default 2, the benchmark machine's core count);
  * gmsh.write(OUT.msh), MSH 4.1 ASCII (Gmsh's default, as hexmesh's).

Sizes: hexmesh's hex edges are baseSize-or-less in the base grid and baseSize / 3^k inside a
bubble. Subdividing a tetrahedron halves its edges, so the Gmsh target size is F times the
hexmesh edge length (F = 2 gives hex edges of about hexmesh's; the benchmark tunes F so the
hex counts agree, see README.md).

Prints one JSON object (and writes it to --result): Gmsh version, thread count, sizes used,
hex count (from the model in memory) and the seconds per step measured inside the process.
The benchmark times the whole process from outside with /usr/bin/time -v.
"""

import argparse
import json
import math
import sys
import time

T0 = time.perf_counter()
import gmsh  # noqa: E402  (import time is part of the measured run)


def coord(p):
    return [float(p.get(k, 0.0)) for k in ("x", "y", "z")]


def box_of(body, where):
    if "box" not in body:
        sys.exit(f"gmsh_mesh.py: {where}: only box shapes are supported by the benchmark")
    lo, hi = coord(body["box"]["min"]), coord(body["box"]["max"])
    return lo, hi


def hexmesh_edge(base, target):
    """hexmesh's edge length where `target` is asked: base / 3^k, the first one <= target."""
    e = base
    while e > target * (1 + 1e-12):
        e /= 3.0
    return e


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("out")
    ap.add_argument("--tet-factor", type=float, default=2.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--algorithm3d", type=int,
                    help="Mesh.Algorithm3D (default: Gmsh's default, 1 = Delaunay; 10 = HXT)")
    ap.add_argument("--result")
    args = ap.parse_args()

    with open(args.model) as f:
        model = json.load(f)
    density = model.get("density", {})
    base = float(density.get("baseSize", density.get("base_size")))
    bubbles = density.get("bubbles", [])
    if density.get("vertexBubbles", density.get("vertex_bubbles", {})).get("radius", 0):
        sys.exit("gmsh_mesh.py: vertexBubbles are not supported by the benchmark")

    steps = {}
    t = time.perf_counter()
    steps["import"] = t - T0
    gmsh.initialize(["gmsh_mesh.py"])
    gmsh.option.setNumber("General.Terminal", 1)
    gmsh.option.setNumber("General.Verbosity", 2)  # errors and warnings only
    gmsh.option.setNumber("General.NumThreads", args.threads)
    version = gmsh.option.getString("General.Version")
    gmsh.model.add(model.get("name", "bench"))
    occ = gmsh.model.occ

    # Geometry: domain box, one box per body, fragmented so that all volumes conform.
    dlo, dhi = box_of(model["domain"], "domain")
    dom = occ.addBox(*dlo, *[h - l for l, h in zip(dlo, dhi)])
    body_tags = []
    for i, b in enumerate(model.get("bodies", [])):
        lo, hi = box_of(b, f"bodies[{i}]")
        body_tags.append(occ.addBox(*lo, *[h - l for l, h in zip(lo, hi)]))
    _, parts = occ.fragment([(3, dom)], [(3, t) for t in body_tags])
    occ.synchronize()

    # Material of every fragment: the last body containing it, else the domain's.
    material = {}
    names = {int(model["domain"].get("material", 1)): model["domain"].get("name", "domain")}
    for dt in parts[0]:
        material[dt[1]] = int(model["domain"].get("material", 1))
    for b, piece in zip(model.get("bodies", []), parts[1:]):
        names.setdefault(int(b["material"]), b.get("name", f"material {b['material']}"))
        for dt in piece:
            material[dt[1]] = int(b["material"])
    for m in sorted(set(material.values())):
        vols = [v for v, mm in material.items() if mm == m]
        gmsh.model.setPhysicalName(3, gmsh.model.addPhysicalGroup(3, vols, m), names[m])

    # Surfaces: the six domain faces by position, and the interfaces between materials.
    eps = 1e-6 * max(h - l for l, h in zip(dlo, dhi))
    faces = {n: [] for n in ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")}
    interfaces = {}
    for _, s in gmsh.model.getEntities(2):
        bb = gmsh.model.getBoundingBox(2, s)
        side = None
        for a, ax in enumerate("xyz"):
            if abs(bb[a] - dlo[a]) < eps and abs(bb[a + 3] - dlo[a]) < eps:
                side = ax + "min"
            elif abs(bb[a] - dhi[a]) < eps and abs(bb[a + 3] - dhi[a]) < eps:
                side = ax + "max"
        if side:
            faces[side].append(s)
            continue
        up, _ = gmsh.model.getAdjacencies(2, s)
        mats = sorted({material[v] for v in up})
        if len(mats) == 2:
            key = "|".join(names[m] for m in mats)
            interfaces.setdefault(key, []).append(s)
    tag = 1
    for name, tags in list(faces.items()) + sorted(interfaces.items()):
        if tags:
            gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, tags, tag), name)
            tag += 1

    # Size field: hexmesh's edge lengths times the tet factor, per bubble, min of all.
    out_size = args.tet_factor * base
    fields = []
    sizes = []
    for b in bubbles:
        inside = args.tet_factor * hexmesh_edge(base, float(b["size"]))
        f = gmsh.model.mesh.field.add("Ball")
        c = coord(b["center"])
        gmsh.model.mesh.field.setNumber(f, "XCenter", c[0])
        gmsh.model.mesh.field.setNumber(f, "YCenter", c[1])
        gmsh.model.mesh.field.setNumber(f, "ZCenter", c[2])
        gmsh.model.mesh.field.setNumber(f, "Radius", float(b["radius"]))
        # A transition shell as thick as hexmesh's (one coarser level = 3 x inside ... base);
        # Gmsh interpolates the size linearly across it.
        gmsh.model.mesh.field.setNumber(f, "Thickness", 2.0 * base)
        gmsh.model.mesh.field.setNumber(f, "VIn", inside)
        gmsh.model.mesh.field.setNumber(f, "VOut", out_size)
        fields.append(f)
        sizes.append(inside)
    if fields:
        fmin = gmsh.model.mesh.field.add("Min")
        gmsh.model.mesh.field.setNumbers(fmin, "FieldsList", fields)
        gmsh.model.mesh.field.setAsBackgroundMesh(fmin)
    gmsh.option.setNumber("Mesh.MeshSizeMin", min(sizes + [out_size]))
    gmsh.option.setNumber("Mesh.MeshSizeMax", out_size)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 2)  # all hexes: tet -> 4 hexes
    if args.algorithm3d is not None:
        gmsh.option.setNumber("Mesh.Algorithm3D", args.algorithm3d)
    algo = int(gmsh.option.getNumber("Mesh.Algorithm3D"))
    t1 = time.perf_counter()
    steps["geometry"] = t1 - t

    gmsh.model.mesh.generate(3)
    t2 = time.perf_counter()
    steps["mesh"] = t2 - t1

    gmsh.write(args.out)
    t3 = time.perf_counter()
    steps["write"] = t3 - t2

    counts = {}
    for etype, name in ((5, "hexes"), (4, "tets"), (6, "prisms"), (7, "pyramids")):
        tags, _ = gmsh.model.mesh.getElementsByType(etype)
        counts[name] = int(len(tags))
    node_tags, _, _ = gmsh.model.mesh.getNodes()
    counts["nodes"] = int(len(node_tags))
    gmsh.finalize()
    steps["total"] = time.perf_counter() - T0

    result = {"tool": "gmsh", "version": version, "threads": args.threads,
              "algorithm3d": algo, "subdivision_algorithm": 2,
              "tet_factor": args.tet_factor, "size_outside": out_size, "size_in_bubbles": sizes,
              **counts, "steps_seconds": steps}
    text = json.dumps(result, indent=1)
    print(text)
    if args.result:
        with open(args.result, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
