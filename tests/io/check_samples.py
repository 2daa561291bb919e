#!/usr/bin/python3
"""Loads the sample meshes of hexmesh_io_write_samples in Gmsh (python3-gmsh) and meshio and
checks cell counts, physical tags and names against NAME.expect.json, for ASCII and binary
.msh, .vtu and .inp; then runs verify_mesh.py on every sample.

    check_samples.py --writer PATH --verify verify_mesh.py --out DIR
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--writer", required=True)
    ap.add_argument("--verify", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    shutil.rmtree(args.out, ignore_errors=True)
    os.makedirs(args.out)
    subprocess.run([args.writer, args.out], check=True)

    import gmsh
    import meshio

    failures = []

    def check(ok, msg):
        if not ok:
            failures.append(msg)

    samples = sorted(f[: -len(".expect.json")] for f in os.listdir(args.out) if f.endswith(".expect.json"))
    check(samples == ["distorted", "grid", "two_hex"], f"samples written: {samples}")
    for name in samples:
        with open(os.path.join(args.out, name + ".expect.json")) as f:
            exp = json.load(f)
        mats = {m["material"]: m for m in exp["materials"]}
        tags = {t["id"]: t for t in exp["tags"]}

        for enc in ("ascii", "binary"):
            path = os.path.join(args.out, f"{name}_{enc}.msh")
            where = os.path.basename(path)
            # meshio
            m = meshio.read(path)
            check(len(m.points) == exp["nodes"], f"{where} meshio: {len(m.points)} points")
            phys = m.cell_data["gmsh:physical"]
            hex_count = {}
            quad_count = {}
            for block, tag in zip(m.cells, phys):
                counter = hex_count if block.type == "hexahedron" else quad_count
                check(block.type in ("hexahedron", "quad"), f"{where} meshio: cell type {block.type}")
                for t, n in zip(*np.unique(tag, return_counts=True)):
                    counter[int(t)] = counter.get(int(t), 0) + int(n)
            check(hex_count == {k: v["hexes"] for k, v in mats.items()},
                  f"{where} meshio: hexes per physical {hex_count}")
            check(quad_count == {k: v["quads"] for k, v in tags.items() if v["quads"]},
                  f"{where} meshio: quads per physical {quad_count}")
            names = {(int(d), int(t)): n for n, (t, d) in m.field_data.items()}
            for k, v in mats.items():
                check(names.get((3, k)) == v["name"], f"{where} meshio: volume {k} named {names.get((3, k))}")
            for k, v in tags.items():
                check(names.get((2, k)) == v["name"], f"{where} meshio: surface {k} named {names.get((2, k))}")

            # gmsh
            gmsh.initialize(readConfigFiles=False)
            try:
                gmsh.option.setNumber("General.Terminal", 0)
                gmsh.open(path)
                node_tags, _, _ = gmsh.model.mesh.getNodes()
                check(len(node_tags) == exp["nodes"], f"{where} gmsh: {len(node_tags)} nodes")
                for dim, tag in gmsh.model.getPhysicalGroups():
                    pname = gmsh.model.getPhysicalName(dim, tag)
                    count = 0
                    for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, tag):
                        etags, _ = gmsh.model.mesh.getElementsByType(5 if dim == 3 else 3, int(ent))
                        count += len(etags)
                    if dim == 3:
                        check(tag in mats and mats[tag]["name"] == pname and mats[tag]["hexes"] == count,
                              f"{where} gmsh: physical volume {tag} {pname!r} with {count} hexes")
                    else:
                        check(tag in tags and tags[tag]["name"] == pname and tags[tag]["quads"] == count,
                              f"{where} gmsh: physical surface {tag} {pname!r} with {count} quads")
                groups = gmsh.model.getPhysicalGroups()
                check(len(groups) == len(mats) + len(tags), f"{where} gmsh: {len(groups)} physical groups")
                check(len(gmsh.model.mesh.getElementsByType(5)[0]) == exp["hexes"], f"{where} gmsh: hex count")
                check(len(gmsh.model.mesh.getElementsByType(3)[0]) == exp["quads"], f"{where} gmsh: quad count")
            finally:
                gmsh.finalize()

        # .vtu: hexes only, material and scaled_jacobian cell data.
        path = os.path.join(args.out, name + ".vtu")
        m = meshio.read(path)
        check([b.type for b in m.cells] == ["hexahedron"], f"{name}.vtu: cells {[b.type for b in m.cells]}")
        check(len(m.points) == exp["nodes"], f"{name}.vtu: {len(m.points)} points")
        mat = np.asarray(m.cell_data["material"][0])
        check(mat.dtype == np.int32, f"{name}.vtu: material dtype {mat.dtype}")
        check(m.cell_data["scaled_jacobian"][0].dtype == np.float64, f"{name}.vtu: sj dtype")
        got = {int(t): int(n) for t, n in zip(*np.unique(mat, return_counts=True))}
        check(got == {k: v["hexes"] for k, v in mats.items()}, f"{name}.vtu: hexes per material {got}")

        # .inp: nodes and cells round-trip; element sets per material.
        path = os.path.join(args.out, name + ".inp")
        mi = meshio.read(path)
        mv = meshio.read(os.path.join(args.out, name + "_ascii.msh"))
        check(np.array_equal(mi.points, mv.points), f"{name}.inp: points differ from the .msh's")
        hexes_inp = mi.cells[0].data
        hexes_msh = np.concatenate([b.data for b in mv.cells if b.type == "hexahedron"])
        check(sorted(map(tuple, hexes_inp.tolist())) == sorted(map(tuple, hexes_msh.tolist())),
              f"{name}.inp: hex connectivity differs from the .msh's")
        sets = {k: sum(len(a) for a in v) for k, v in mi.cell_sets.items()}
        want = {v["name"].replace(" ", "_").replace("|", "_"): v["hexes"] for v in mats.values()}
        check(sets == want, f"{name}.inp: element sets {sets}, expected {want}")

    # The independent verifier passes on every sample (no model: the box is the bounding box).
    for name in samples:
        files = [os.path.join(args.out, f) for f in
                 (f"{name}_ascii.msh", f"{name}_binary.msh", f"{name}.vtu", f"{name}.inp")]
        r = subprocess.run([sys.executable, args.verify, "--min-sj", "0.2", *files],
                           capture_output=True, text=True)
        check(r.returncode == 0, f"verify_mesh.py on {name}: exit {r.returncode}\n{r.stdout}\n{r.stderr}")

    if failures:
        print("\n".join("FAIL " + f for f in failures))
        print(f"0 passed, {len(failures)} failed")
        return 1
    print(f"all {len(samples)} samples load in Gmsh and meshio; verify_mesh.py passes on each")
    return 0


if __name__ == "__main__":
    sys.exit(main())
