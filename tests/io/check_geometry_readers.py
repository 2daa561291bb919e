#!/usr/bin/python3
"""The geometry readers on files made by ezdxf (DXF) and gmsh (STL), checked against exact
volumes computed here. Runs tests/io/read_geometry_tool.cpp on each file (it reads, runs
CheckSurface and prints JSON figures).

  check_geometry_readers.py --tool build/tests/io/hexmesh_read_geometry_tool --out DIR
"""
import argparse
import json
import math
import os
import subprocess
import sys

import ezdxf
import gmsh

FAILURES = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        FAILURES.append(what)
    return cond


def run(tool, fmt, path, *flags):
    p = subprocess.run([tool, fmt, path, *flags], capture_output=True, text=True, timeout=120)
    try:
        out = json.loads(p.stdout)
    except json.JSONDecodeError:
        raise SystemExit(f"{path}: tool printed no JSON (exit {p.returncode}): {p.stdout!r} {p.stderr!r}")
    return p.returncode, out


def body(out, name):
    for b in out["bodies"]:
        if b["name"].upper() == name.upper():
            return b
    raise SystemExit(f"no body {name} in {out}")


# ---------------------------------------------------------------- DXF files

def cube_faces(msp, lo, hi, layer):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = [(x0, y0, z0), (x1, y0, z0), (x0, y1, z0), (x1, y1, z0),
         (x0, y0, z1), (x1, y0, z1), (x0, y1, z1), (x1, y1, z1)]
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    for q in quads:
        msp.add_3dface([v[i] for i in q], dxfattribs={"layer": layer})
    return v, quads


def racetrack(x0, y0, x1, y1, r):
    b = math.tan(math.pi / 8)  # a quarter circle: bulge = tan(90 deg / 4)
    return [(x0 + r, y0, 0), (x1 - r, y0, b), (x1, y0 + r, 0), (x1, y1 - r, b),
            (x1 - r, y1, 0), (x0 + r, y1, b), (x0, y1 - r, 0), (x0, y0 + r, b)]


def mm_document():
    """A new R2010 document in millimetres."""
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    return doc


def make_dxfs(out):
    files = {}
    # 1. a 3DFACE box, 2 x 3 x 4 m, with a TEXT and a LINE that are not bodies.
    for units, name in ((6, "box_m"), (4, "box_mm")):
        doc = ezdxf.new("R2010")
        doc.header["$INSUNITS"] = units
        msp = doc.modelspace()
        cube_faces(msp, (1, 2, 3), (3, 5, 7), "BOX")
        msp.add_text("not a body", dxfattribs={"layer": "BOX"})
        msp.add_line((0, 0, 0), (1, 1, 1), dxfattribs={"layer": "BOX"})
        path = os.path.join(out, name + ".dxf")
        doc.saveas(path)
        files[name] = path
    # 2. 2.5D bodies: a racetrack-ish LWPOLYLINE (one half-circle end, bulge 1) with
    # thickness and elevation, a CIRCLE with thickness, and one along +X.
    doc = mm_document()
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0, 0, 0, 0), (20, 0, 0, 0, 1), (20, 10, 0, 0, 0), (0, 10, 0, 0, 0)],
                       format="xyseb", close=True,
                       dxfattribs={"layer": "COIL", "thickness": 5, "elevation": 2})
    msp.add_circle((1, 2, 3), radius=4, dxfattribs={"layer": "CORE", "thickness": 10})
    msp.add_circle((0, 0, 0), radius=1, dxfattribs={"layer": "ROD", "thickness": 6, "extrusion": (1, 0, 0)})
    msp.add_text("label", dxfattribs={"layer": "NOTES"})
    path = os.path.join(out, "prisms.dxf")
    doc.saveas(path)
    files["prisms"] = path
    path = os.path.join(out, "prisms_binary.dxf")
    doc.saveas(path, fmt="bin")
    files["prisms_binary"] = path
    # 2b. TEAM 7-like layers: a plate with a hole (nested outlines on one layer = holes) and
    # a racetrack coil (rounded corners by bulges) with its inner opening.
    doc = mm_document()
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (294, 0), (294, 294), (0, 294)], close=True,
                       dxfattribs={"layer": "PLATE", "thickness": 19})
    msp.add_lwpolyline([(18, 18), (126, 18), (126, 126), (18, 126)], close=True,
                       dxfattribs={"layer": "PLATE", "thickness": 19})
    for (x0, y0, x1, y1, r) in ((94, 0, 244, 150, 50), (119, 25, 219, 125, 25)):
        msp.add_lwpolyline(racetrack(x0, y0, x1, y1, r), format="xyb", close=True,
                           dxfattribs={"layer": "COIL", "thickness": 100, "elevation": 49})
    path = os.path.join(out, "team7_like.dxf")
    doc.saveas(path)
    files["team7_like"] = path
    # 2c. R12 (binary with 1-byte group codes, and ASCII): CIRCLE and 2D POLYLINE with thickness.
    doc = ezdxf.new("R12")
    msp = doc.modelspace()
    msp.add_circle((0, 0, 0), radius=2, dxfattribs={"thickness": 3, "layer": "C"})
    msp.add_polyline2d([(0, 0), (4, 0), (4, 4), (0, 4)], close=True, dxfattribs={"thickness": 1, "layer": "P"})
    for fmt, name in (("bin", "r12_binary"), ("asc", "r12_ascii")):
        path = os.path.join(out, name + ".dxf")
        doc.saveas(path, fmt=fmt)
        files[name] = path
    # 3. MESH and a POLYFACE, each a unit cube (ezdxf's new documents say metres: mm here).
    doc = mm_document()
    msp = doc.modelspace()
    v = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1), (1, 1, 1)]
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    mesh = msp.add_mesh(dxfattribs={"layer": "MESHCUBE"})
    with mesh.edit_data() as data:
        data.vertices = v
        data.faces = quads
    pface = msp.add_polyface(dxfattribs={"layer": "PFACE"})
    pface.append_faces([[(x + 5, y, z) for (x, y, z) in (v[i] for i in q)] for q in quads])
    pface.optimize()
    path = os.path.join(out, "meshes.dxf")
    doc.saveas(path)
    files["meshes"] = path
    # 3b. Blocks and INSERTs. Block B (base point (5, 0, 0)): a 10 x 4 rectangle with a
    # circle of radius 1 inside (a hole), both closed with thickness 3 on layer 0, so the
    # INSERT's layer; a TEXT. Inserted: scaled 2 and turned 90 degrees (BIG), as a MINSERT
    # of 2 rows x 3 columns mirrored in y (COIL), along +X (SIDE), and twice through block
    # PAIR (NEST). LOOP inserts itself; NOPE is not defined.
    doc = mm_document()
    blk = doc.blocks.new(name="B", base_point=(5, 0, 0))
    blk.add_lwpolyline([(0, 0), (10, 0), (10, 4), (0, 4)], close=True, dxfattribs={"layer": "0", "thickness": 3})
    blk.add_circle((5, 2), radius=1, dxfattribs={"layer": "0", "thickness": 3})
    blk.add_text("in the block", dxfattribs={"layer": "0"})
    pair = doc.blocks.new(name="PAIR")
    pair.add_blockref("B", (0, 0, 0))
    pair.add_blockref("B", (30, 0, 0))
    msp = doc.modelspace()
    msp.add_blockref("B", (100, 0, 0), dxfattribs={"layer": "BIG", "xscale": 2, "yscale": 2, "zscale": 2, "rotation": 90})
    grid = msp.add_blockref("B", (0, 100, 0), dxfattribs={"layer": "COIL", "yscale": -1})
    grid.grid(size=(2, 3), spacing=(40, 50))
    msp.add_blockref("B", (0, 0, 200), dxfattribs={"layer": "SIDE", "extrusion": (1, 0, 0)})
    msp.add_blockref("PAIR", (0, -100, 0), dxfattribs={"layer": "NEST"})
    path = os.path.join(out, "inserts.dxf")
    doc.saveas(path)
    files["inserts"] = path
    # Any placement: non-uniform scales, a turn, a tilted extrusion, a base point off the
    # origin; compared with ezdxf's own expansion (Insert.virtual_entities).
    doc = mm_document()
    blk = doc.blocks.new(name="B", base_point=(5, 1, 2))
    blk.add_lwpolyline([(0, 0), (10, 0), (10, 4), (0, 4)], close=True,
                       dxfattribs={"layer": "0", "thickness": 3, "elevation": 1})
    doc.modelspace().add_blockref("B", (10, 20, 30), dxfattribs={
        "layer": "T", "xscale": 2, "yscale": 3, "zscale": 1.5, "rotation": 30, "extrusion": (0.3, 0.2, 1)})
    files["insert_any"] = os.path.join(out, "insert_any.dxf")
    doc.saveas(files["insert_any"])
    loop = ezdxf.new("R2010")
    loop.blocks.new(name="LOOP").add_blockref("LOOP", (1, 0, 0))
    loop.modelspace().add_blockref("LOOP", (0, 0, 0))
    files["insert_loop"] = os.path.join(out, "insert_loop.dxf")
    loop.saveas(files["insert_loop"])
    nope = ezdxf.new("R2010")
    nope.modelspace().add_blockref("NOPE", (0, 0, 0))
    files["insert_nope"] = os.path.join(out, "insert_nope.dxf")
    nope.saveas(files["insert_nope"])
    # 4. nothing supported at all.
    doc = ezdxf.new("R2010")
    doc.modelspace().add_text("only text")
    doc.modelspace().add_line((0, 0), (1, 1))
    path = os.path.join(out, "nothing.dxf")
    doc.saveas(path)
    files["nothing"] = path
    return files


def check_dxf(tool, files, chord):
    for name, scale in (("box_m", 1e9), ("box_mm", 1.0)):
        rc, out = run(tool, "dxf", files[name])
        check(rc == 0, f"{name}: read and checked ({out.get('error', '')})")
        if rc:
            continue
        b = body(out, "BOX")
        check(abs(b["volume"] - 24 * scale) <= 1e-9 * 24 * scale, f"{name}: volume {b['volume']} == {24 * scale}")
        check(b["triangles"] == 12, f"{name}: 12 triangles ({b['triangles']})")
        lin = 1000.0 if name == "box_m" else 1.0
        check(b["bbox"] == [1 * lin, 2 * lin, 3 * lin, 3 * lin, 5 * lin, 7 * lin], f"{name}: bbox {b['bbox']}")
        w = " ".join(out["warnings"])
        check("TEXT x1" in w and "LINE x1" in w, f"{name}: TEXT and LINE counted in the warnings: {out['warnings']}")
    # metres out: the m file gives 24, the mm one 24e-9.
    rc, out = run(tool, "dxf", files["box_m"], "--unit-mm", "1000")
    check(rc == 0 and abs(body(out, "BOX")["volume"] - 24) < 1e-12, "box_m with output unit m: volume 24")
    rc, out = run(tool, "dxf", files["box_mm"], "--scale", "0.5")
    check(rc == 0 and abs(body(out, "BOX")["volume"] - 3) < 1e-12, "box_mm with scale 0.5: volume 3")

    for name in ("prisms", "prisms_binary"):
        rc, out = run(tool, "dxf", files[name], "--chord", str(chord))
        check(rc == 0, f"{name}: read and checked ({out.get('error', '')})")
        if rc:
            continue
        coil = body(out, "COIL")
        exact = 5 * (20 * 10 + math.pi * 5 ** 2 / 2)
        slack = 5 * (math.pi * 5) * chord  # height x arc length x chord tolerance
        check(exact - slack <= coil["volume"] <= exact,
              f"{name}: LWPOLYLINE prism volume {coil['volume']} within [{exact - slack}, {exact}]")
        check(coil["bbox"][2] == 2 and coil["bbox"][5] == 7, f"{name}: elevation 2, thickness 5: z {coil['bbox'][2::3]}")
        check(abs(coil["bbox"][3] - 25) < chord, f"{name}: the arc reaches x = 25 ({coil['bbox'][3]})")
        core = body(out, "CORE")
        exact = 10 * math.pi * 16
        slack = 10 * (2 * math.pi * 4) * chord
        check(exact - slack <= core["volume"] <= exact,
              f"{name}: CIRCLE cylinder volume {core['volume']} within [{exact - slack}, {exact}]")
        check(core["bbox"][2] == 3 and core["bbox"][5] == 13, f"{name}: cylinder z from 3 to 13 ({core['bbox']})")
        rod = body(out, "ROD")
        check(abs(rod["bbox"][0]) < 1e-12 and abs(rod["bbox"][3] - 6) < 1e-12,
              f"{name}: the +X cylinder runs along x from 0 to 6 ({rod['bbox']})")
        w = " ".join(out["warnings"])
        check("TEXT x1" in w, f"{name}: the TEXT is counted: {out['warnings']}")
        check(out["insunits"] == 4 and out["scale"] == 1, f"{name}: $INSUNITS 4 (mm), scale 1")
    rc, out = run(tool, "dxf", files["prisms"], "--layer", "core")
    check(rc == 0 and [b["name"] for b in out["bodies"]] == ["CORE"], "layer filter: only CORE")
    rc, out = run(tool, "dxf", files["prisms"], "--layer", "nope")
    check(rc == 1 and "on layer 'nope'" in out["error"], f"unknown layer: {out.get('error')}")

    rc, out = run(tool, "dxf", files["team7_like"], "--chord", str(chord))
    check(rc == 0, f"team7_like: read and checked ({out.get('error', '')})")
    if rc == 0:
        plate = body(out, "PLATE")
        exact = 19 * (294 ** 2 - 108 ** 2)
        check(abs(plate["volume"] - exact) <= 1e-9 * exact, f"plate with a hole: volume {plate['volume']} == {exact}")
        coil = body(out, "COIL")
        exact = 100 * ((150 ** 2 - (4 - math.pi) * 50 ** 2) - (100 ** 2 - (4 - math.pi) * 25 ** 2))
        slack = 100 * chord * 2 * math.pi * (50 + 25)
        check(abs(coil["volume"] - exact) <= slack, f"racetrack coil: volume {coil['volume']} ~ {exact} (+-{slack})")
        check(coil["bbox"] == [94, 0, 49, 244, 150, 149], f"racetrack coil: bbox {coil['bbox']}")
    for name in ("r12_binary", "r12_ascii"):
        rc, out = run(tool, "dxf", files[name], "--chord", str(chord))
        check(rc == 0, f"{name}: read and checked ({out.get('error', '')})")
        if rc == 0:
            v, exact = body(out, "C")["volume"], 3 * math.pi * 4
            check(exact - 3 * 2 * math.pi * 2 * chord <= v <= exact, f"{name}: CIRCLE volume {v} ~ {exact}")
            check(body(out, "P")["volume"] == 16, f"{name}: 2D POLYLINE prism volume 16")
    rc, out = run(tool, "dxf", files["meshes"])
    check(rc == 0, f"meshes: read and checked ({out.get('error', '')})")
    if rc == 0:
        check(abs(body(out, "MESHCUBE")["volume"] - 1) < 1e-12, "MESH cube: volume 1")
        check(abs(body(out, "PFACE")["volume"] - 1) < 1e-12, "POLYFACE cube: volume 1")
    check_inserts(tool, files, chord)
    rc, out = run(tool, "dxf", files["nothing"])
    check(rc == 1 and "no supported entity" in out["error"] and "TEXT x1" in out["error"],
          f"DXF without bodies: {out.get('error')}")


def check_inserts(tool, files, chord):
    rc, out = run(tool, "dxf", files["inserts"], "--chord", str(chord))
    check(rc == 0, f"inserts: read and checked ({out.get('error', '')})")
    if rc:
        return
    # Block B: the rectangle less the circle, 3 high; the circle's chords lie inside it, so
    # the hole is smaller: within the perimeter x height x chord above the exact volume.
    exact = 3 * (40 - math.pi)
    slack = 3 * 2 * math.pi * chord
    def near(body_name, copies, linear, what):
        b = body(out, body_name)
        v = copies * linear ** 3 * exact
        ok = v <= b["volume"] <= v + copies * linear ** 2 * slack and not b["flipped"]
        check(ok, f"inserts {body_name}: {what}: volume {b['volume']} in [{v}, {v + copies * linear ** 2 * slack}], "
                  f"flipped {b['flipped']}")
        return b
    def box_is(b, want, what):
        check(all(abs(x - y) <= 1e-9 for x, y in zip(b["bbox"], want)), f"inserts {b['name']}: {what}: bbox {b['bbox']} == {want}")
    # (x, y, z) -> (x - 5, y, z) * 2, turned 90 degrees, + (100, 0, 0): x 92..100, y -10..10, z 0..6.
    box_is(near("BIG", 1, 2, "scaled 2, turned 90 degrees"), [92, -10, 0, 100, 10, 6], "scaled and turned")
    # Mirrored in y (the triangles turned, not flipped by the check), 3 columns 50 apart along
    # x, 2 rows 40 apart along y from (0, 100): x -5..105, y 96..140.
    box_is(near("COIL", 6, 1, "MINSERT 2 x 3, mirrored"), [-5, 96, 0, 105, 140, 3], "the MINSERT grid")
    # OCS along +X: OCS x -> y, y -> z, z -> x; the point (0, 0, 200) -> x = 200.
    box_is(near("SIDE", 1, 1, "along +X"), [200, -5, 0, 203, 5, 4], "along +X")
    # Through PAIR (its INSERTs and B's entities on layer 0: NEST): x -5..35, y -100..-96.
    box_is(near("NEST", 2, 1, "nested"), [-5, -100, 0, 35, -96, 3], "nested")
    w = " ".join(out["warnings"])
    check("TEXT x" in w and "INSERT" not in w, f"inserts: the block's TEXT counted, INSERT not unsupported: {out['warnings']}")
    rc, out = run(tool, "dxf", files["inserts"], "--chord", str(chord), "--layer", "nest")
    check(rc == 0 and [b["name"] for b in out["bodies"]] == ["NEST"], f"inserts, layer NEST only: {out}")
    # ezdxf's expansion: the LWPOLYLINE in place, its corners at the bottom and the top.
    insert = ezdxf.readfile(files["insert_any"]).modelspace().query("INSERT")[0]
    corners = []
    for e in insert.virtual_entities():
        up = ezdxf.math.Vec3(e.dxf.extrusion).normalize() * e.dxf.thickness
        for x, y in e.get_points("xy"):
            w = e.ocs().to_wcs((x, y, e.dxf.elevation))
            corners += [w, w + up]
    want = [min(p[i] for p in corners) for i in range(3)] + [max(p[i] for p in corners) for i in range(3)]
    rc, out = run(tool, "dxf", files["insert_any"])
    if check(rc == 0, f"insert_any: read and checked ({out.get('error', '')})"):
        b = body(out, "T")
        box_is(b, want, "any placement, against ezdxf's expansion")
        # The volume scales by 2 x 3 x 1.5.
        check(abs(b["volume"] - 9 * 120) <= 1e-9 * 1080, f"insert_any: volume {b['volume']} == 1080")
    rc, out = run(tool, "dxf", files["insert_loop"])
    check(rc == 1 and "block 'LOOP' inserts itself" in out.get("error", ""), f"a block inserting itself: {out.get('error')}")
    rc, out = run(tool, "dxf", files["insert_nope"])
    check(rc == 1 and "block 'NOPE' is not defined" in out.get("error", ""), f"an undefined block: {out.get('error')}")


# ---------------------------------------------------------------- STL files (gmsh)

def make_stls(out):
    gmsh.initialize(["gmsh", "-v", "0"])
    files = {}
    shapes = {
        "box": lambda: gmsh.model.occ.addBox(0, 0, 0, 2, 3, 4),
        "cylinder": lambda: gmsh.model.occ.addCylinder(0, 0, 0, 0, 0, 10, 3),
        "sphere": lambda: gmsh.model.occ.addSphere(1, 1, 1, 2),
    }
    for name, make in shapes.items():
        for binary in (0, 1):
            gmsh.model.add(name)
            make()
            gmsh.model.occ.synchronize()
            gmsh.option.setNumber("Mesh.MeshSizeMax", 0.4)
            gmsh.model.mesh.generate(2)
            gmsh.option.setNumber("Mesh.Binary", binary)
            path = os.path.join(out, f"{name}_{'bin' if binary else 'ascii'}.stl")
            gmsh.write(path)
            files[(name, binary)] = path
            gmsh.model.remove()
    gmsh.finalize()
    return files


def check_stl(tool, files):
    exact = {"box": 24.0, "cylinder": math.pi * 9 * 10, "sphere": 4 / 3 * math.pi * 8}
    for (name, binary), path in files.items():
        rc, out = run(tool, "stl", path)
        check(rc == 0, f"{os.path.basename(path)}: read and checked ({out.get('error', '')})")
        if rc:
            continue
        v = out["bodies"][0]["volume"]
        rel = 1e-6 if name == "box" else 0.02  # gmsh's float32 STL; the round ones are faceted
        check(abs(v - exact[name]) <= rel * exact[name], f"{os.path.basename(path)}: volume {v} ~ {exact[name]}")
    # A truncated binary STL.
    data = open(files[("box", 1)], "rb").read()
    path = os.path.join(os.path.dirname(files[("box", 1)]), "truncated.stl")
    open(path, "wb").write(data[:-10])
    rc, out = run(tool, "stl", path)
    check(rc == 1 and f"but the input has {len(data) - 10} bytes" in out["error"], f"truncated STL: {out.get('error')}")
    open(path, "wb").write(b"")
    rc, out = run(tool, "stl", path)
    check(rc == 1 and "empty input" in out["error"], f"empty STL: {out.get('error')}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tool", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--chord", type=float, default=0.01)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    check_dxf(a.tool, make_dxfs(a.out), a.chord)
    check_stl(a.tool, make_stls(a.out))
    if FAILURES:
        print(f"{len(FAILURES)} check(s) failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
