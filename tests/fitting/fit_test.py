#!/usr/bin/python3
"""End-to-end tests of boundary fitting (issue 4: curved, slanted and CAD bodies), one case
per ctest test (label `fitting`):

    fit_test.py --cli build/client/hexmesh [--server build/server/hexmesh-server] --work DIR CASE

Meshing cases (TEAM 7 from primitives, DXF and STL; a cylinder along y and one along
(1, 1, 2), a sphere-like STL, a wedge pole tip, a thin slanted plate) run `hexmesh mesh MODEL --local` to .msh and .vtu
with --stats-json and check the files with tests/tools/verify_mesh.py --fit-spec: all
hexahedra, conforming, min scaled Jacobian >= 0.3, every material volume within 0.5 % of
the exact one, every interface node within 1 % of its local size from the true surface,
the report's fit block equal to that recomputation, and the .msh read back by Gmsh with
the same counts. The DXF and STL files are made here, in the work folder, by
examples/team7/make_team7_*.py and gmsh.

Bad-geometry cases (bad_*) feed an open surface, a self-intersecting one, NaN and huge
coordinates, a DXF without a supported entity, a truncated binary STL and an empty file:
exit 65, a message with the expected keyword on stderr, no output file. inverted_surface
must succeed and report the turned surface. server_invalid_argument sends a few of them to
a real hexmesh-server on loopback (the CLI with --server, and a Python gRPC client):
INVALID_ARGUMENT.

Each meshing case prints a FIGURES line (hexes, min SJ, volume errors, distances, seconds)
and writes figures.json in its work folder. Prints "N passed, M failed".
"""
import base64
import contextlib
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
MODELS = os.path.join(HERE, "models")
TEAM7 = os.path.join(REPO, "examples", "team7")
VERIFY = os.path.join(REPO, "tests", "tools", "verify_mesh.py")
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(REPO, "tests", "tools"))
sys.path.insert(0, TEAM7)
from cli_runner import run_cli  # noqa: E402
from e2e_case import CaseBase, run_cases  # noqa: E402

EX_DATAERR = 65
CALL = 64  # + the gRPC status code
INVALID_ARGUMENT = 3

MIN_SJ = 0.3
MAX_VOLUME_ERROR = 0.005
MAX_DISTANCE_RELATIVE = 0.01

# TEAM 7 (/work/shared/benchmarks/team7.md), mm
TEAM7_PLATE = 294 * 294 * 19 - 108 * 108 * 19                                       # 1,420,668
TEAM7_COIL = 100 * ((200 ** 2 - 150 ** 2) - (4 - math.pi) * (50 ** 2 - 25 ** 2))   # 1,589,048.6
TEAM7_AIR_BOX = 700 * 700 * 450
BULGE = math.tan(math.pi / 8)


class Case(CaseBase):
    def __init__(self, cli, server, work):
        super().__init__(work)
        self.cli = cli
        self.server_bin = server
        self.figures = {}

    def run(self, args, timeout=300):
        return run_cli(self.cli, args, timeout=timeout, stderr_tail=3000, digits=2)

    def listing(self):
        return sorted(os.listdir(self.work))


def pt(x, y, z):
    return {"x": x, "y": y, "z": z}


def box(lo, hi):
    return {"min": pt(*lo), "max": pt(*hi)}


def racetrack(x0, y0, x1, y1, r):
    return [{"u": x0 + r, "v": y0}, {"u": x1 - r, "v": y0, "bulge": BULGE}, {"u": x1, "v": y0 + r},
            {"u": x1, "v": y1 - r, "bulge": BULGE}, {"u": x1 - r, "v": y1}, {"u": x0 + r, "v": y1, "bulge": BULGE},
            {"u": x0, "v": y1 - r}, {"u": x0, "v": y0 + r, "bulge": BULGE}]


def team7_surfaces():
    """The true TEAM 7 surfaces: the plate, its hole and the coil's two racetracks."""
    return [{"kind": "box", "name": "plate", "min": pt(0, 0, 0), "max": pt(294, 294, 19), "materials": [2]},
            {"kind": "box", "name": "hole", "min": pt(18, 18, 0), "max": pt(126, 126, 19), "materials": [2]},
            {"kind": "prism", "name": "coil outer", "axis": "Z", "low": 49, "high": 149,
             "outline": racetrack(94, 0, 294, 200, 50), "materials": [3]},
            {"kind": "prism", "name": "coil inner", "axis": "Z", "low": 49, "high": 149,
             "outline": racetrack(119, 25, 269, 175, 25), "materials": [3]}]


def team7_volumes():
    return {"1": TEAM7_AIR_BOX - TEAM7_PLATE - TEAM7_COIL, "2": TEAM7_PLATE, "3": TEAM7_COIL}


# ----------------------------------------------------------------------------- meshing

def with_bars(spec):
    """A fit spec with the issue's bars (volume error, interface-node distance) added."""
    return dict({"maxVolumeError": MAX_VOLUME_ERROR, "maxDistanceRelative": MAX_DISTANCE_RELATIVE}, **spec)


def run_verify(c, args, what="verify_mesh.py failed", timeout=900):
    """Runs verify_mesh.py with `args`, prints its output, checks that it passed."""
    v = subprocess.run([sys.executable, VERIFY, *args], capture_output=True, text=True, timeout=timeout)
    print(v.stdout.rstrip(), flush=True)
    if v.returncode != 0:
        print(v.stderr.rstrip(), flush=True)
    c.check(v.returncode == 0, f"{what}:\n{v.stderr.strip()[-4000:]}")
    return v


def mesh_and_verify(c, model_path, spec, timeout=300, extra_verify=()):
    """Meshes to .msh + .vtu with --stats-json and runs verify_mesh.py --fit-spec on both."""
    name = os.path.splitext(os.path.basename(model_path))[0]
    msh, vtu, stats = c.path(f"{name}.msh"), c.path(f"{name}.vtu"), c.path(f"{name}.stats.json")
    spec = with_bars(spec)
    spec_path = c.write_json(f"{name}.fit.json", spec)
    r = c.run(["mesh", model_path, "--local", "-q", "-o", msh, "-o", vtu, "--stats-json", stats], timeout=timeout)
    c.figures["mesh_seconds"] = round(r.seconds, 2)
    if not c.check(r.returncode == 0, f"hexmesh mesh {name} exited {r.returncode}: {r.stderr.strip()[-2000:]}"):
        return None
    for o in (msh, vtu, stats):
        c.check(os.path.isfile(o) and os.path.getsize(o) > 0, f"{os.path.basename(o)} not written")
    c.check(not [f for f in c.listing() if ".tmp." in f], "temporary files left behind")
    s = json.load(open(stats))
    cmd = [sys.executable, VERIFY, msh, vtu, "--model", model_path, "--stats-json", stats,
           "--fit-spec", spec_path, "--min-sj", str(MIN_SJ), *extra_verify]
    print("$ verify_mesh.py " + " ".join(os.path.relpath(x, c.work) if x.startswith(c.work) else x
                                          for x in cmd[2:]), flush=True)
    t0 = time.time()
    v = run_verify(c, cmd[2:])
    figures(c, name, s, v.stdout, time.time() - t0)
    return s


def figures(c, name, stats, verify_out, verify_seconds):
    """The case's measured figures: from the report, and from verify_mesh's recomputation."""
    fit = stats.get("fit", {}) or {}
    st = {x.get("stage"): x.get("seconds") for x in stats.get("stage_seconds", [])}
    st.setdefault("total", round(sum(v for k, v in st.items() if k not in ("total", "wall")), 6))
    mine = re.findall(r"distance from the true surfaces max (\S+) \((\S+)% of the local size", verify_out)
    vol = re.findall(r"fit: material (\d+) .*?relative error (\S+)%", verify_out)
    c.figures.update({
        "case": name, "hexes": stats.get("hexes"), "min_sj": stats.get("scaled_jacobian", {}).get("min"),
        "fit_min_sj_after_fit": fit.get("min_sj_after_fit"), "padding_hexes": fit.get("padding_hexes"),
        "report_max_distance_relative": fit.get("max_distance_relative"),
        "recomputed_max_distance_relative": float(mine[0][1]) / 100 if mine else None,
        "recomputed_max_distance": float(mine[0][0]) if mine else None,
        "recomputed_volume_errors": {m: float(e) / 100 for m, e in vol[:len(vol) // 2 or len(vol)]},
        "report_volume_errors": {str(v.get("material")): v.get("relative_error") for v in fit.get("volumes", [])},
        "stage_seconds": st, "verify_seconds": round(verify_seconds, 1)})
    c.write_json("figures.json", c.figures)
    print("FIGURES " + json.dumps(c.figures), flush=True)


def case_team7_primitives(c):
    model = os.path.join(TEAM7, "team7_primitives.json")
    s = mesh_and_verify(c, model, {"fromModel": True, "volumes": team7_volumes()})
    if s:
        c.check(s.get("fit", {}).get("solids", 0) == 2, f"fit.solids {s.get('fit', {}).get('solids')}, expected 2 "
                                                         "(the coil and its opening)")
        team7_density(c, s)


def team7_density(c, s):
    """The coil's 25 mm width has >= 3 cells: its hexes are at most ~8.4 mm (level 1). And the
    examples ask for quality.targetMinSj 0.45 and the polish towards 0.5 (issue 4: aim at
    0.5): the report says the polish ran, and the minimum, which the verifier has recomputed
    from the file, is within 0.005 of 0.5 and no hex is below 0.45."""
    im = s.get("improve", {})
    target = im.get("target_min_sj", 0)
    c.check(target >= 0.45 and im.get("polished") and abs(im.get("polish_target", 0) - 0.5) < 1e-12,
            f"improve figures {im}: expected the target 0.45 and the polish to 0.5")
    c.check(s["scaled_jacobian"]["min"] >= 0.495 and im.get("hexes_below_target_after", 1) == 0,
            f"min scaled Jacobian {s['scaled_jacobian']['min']} ({im.get('hexes_below_target_after')} below "
            f"{target}) at quality target {target}, polished towards {im.get('polish_target')}")
    hexes = {m["material"]: m["hexes"] for m in s.get("materials", [])}
    # 25 mm x 25 mm cross-section at <= 6.67 mm cells: >= 14 hexes per 100 mm of length...
    # simpler and stronger: the coil has at least (volume / 6.67^3) hexes
    c.check(hexes.get(3, 0) >= TEAM7_COIL / 6.67 ** 3, f"coil hexes {hexes.get(3)}: coarser than 6.67 mm")
    c.check(hexes.get(2, 0) >= TEAM7_PLATE / 6.67 ** 3, f"plate hexes {hexes.get(2)}: coarser than 6.67 mm")


def make_team7_file(c, script, timeout):
    """Runs examples/team7/<script> --out WORK (the DXF or STL files of TEAM 7 and their
    model); False, with the failure recorded, when it fails."""
    r = subprocess.run([sys.executable, os.path.join(TEAM7, script), "--out", c.work],
                       capture_output=True, text=True, timeout=timeout)
    print(r.stdout.strip(), r.stderr.strip(), flush=True)
    return c.check(r.returncode == 0, f"{script} failed: {r.stderr}")


def team7_file_case(c, script, timeout, model, exact_tolerance, distance_tolerance):
    """TEAM 7 from files: the files are checked against the analytic surfaces and volumes; the
    report measures against the file's own chords (hexmesh's DXF reader turns the bulge arcs
    into chords within 0.01 mm, the STL's are within 0.008 mm), so it is compared more loosely."""
    if not make_team7_file(c, script, timeout):
        return
    s = mesh_and_verify(c, c.path(model), team7_spec(exact_tolerance, distance_tolerance))
    if s:
        team7_density(c, s)


DXF_EXACT_TOLERANCE, DXF_DISTANCE_TOLERANCE = 1.5e-4, 0.005  # exact volumes 6e-5 below the analytic coil (the chords)


def case_team7_dxf(c):
    team7_file_case(c, "make_team7_dxf.py", 120, "team7_dxf.json", DXF_EXACT_TOLERANCE, DXF_DISTANCE_TOLERANCE)


def case_team7_stl(c):
    # the STL triangles' volumes: 7.5e-5 below the analytic coil
    team7_file_case(c, "make_team7_stl.py", 300, "team7_stl.json", 2e-4, 0.003)


def case_cylinder(c):
    model = os.path.join(MODELS, "cylinder.json")
    m = json.load(open(model))
    cyl = m["bodies"][0]["cylinder"]
    a = cyl["axis"]
    exact = math.pi * cyl["radius"] ** 2 * math.sqrt(a["x"] ** 2 + a["y"] ** 2 + a["z"] ** 2)
    mesh_and_verify(c, model, {"fromModel": True, "volumes": {"1": 80 ** 3 - exact, "2": exact}})


def rim_gaps(msh, cyl, tolerance=2e-3):
    """For each rim circle of cylinder `cyl` (the model's dict): the interface nodes of the
    .msh (nodes of hexes of both materials, read by meshio) within `tolerance` of it, and the
    largest arc between two of them that follow each other around it."""
    import meshio
    import numpy as np
    m = meshio.read(msh)
    hexes = np.concatenate([b.data for b in m.cells if b.type == "hexahedron"])
    mats = np.concatenate([m.cell_data["gmsh:physical"][i] for i, b in enumerate(m.cells) if b.type == "hexahedron"])
    seen = {}
    for mat in set(mats.tolist()):
        seen[mat] = np.zeros(len(m.points), bool)
        seen[mat][hexes[mats == mat].ravel()] = True
    both = np.logical_and(*[seen[k] for k in sorted(seen)[:2]])
    p = m.points[both]
    base = np.array([cyl["base"][k] for k in "xyz"], float)
    axis = np.array([cyl["axis"][k] for k in "xyz"], float)
    length = np.linalg.norm(axis)
    u = axis / length
    e1 = np.cross(u, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    out = []
    for t_rim in (0.0, length):
        d = p - base - t_rim * u
        t = d @ u
        radial = d - np.outer(t, u)
        r = np.linalg.norm(radial, axis=1)
        on = np.hypot(t, r - cyl["radius"]) <= tolerance
        angles = np.sort(np.arctan2(radial[on] @ e2, radial[on] @ e1))
        if len(angles) < 2:
            out.append((int(on.sum()), float("inf")))
            continue
        gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * math.pi]))
        out.append((int(on.sum()), float(gaps.max() * cyl["radius"])))
    return out


def case_tilted_cylinder(c):
    """A cylinder along (1, 1, 2): the 3D method with its rims met obliquely by the lattice.
    The bars as for the others and no inverted hex. The rims: when the report says the
    sharp edges were held (fit.features_held), each rim circle has interface nodes on it
    (within the tessellation's 1e-3) at most 2 bubble sizes apart around it; when it says
    they were not, a warning must say they are rounded (this case: rounded, README), and when
    only some rim nodes were let go (fit.feature_nodes_released) no arc without a node is
    longer than that many more spacings."""
    model = os.path.join(MODELS, "tilted_cylinder.json")
    m = json.load(open(model))
    cyl = m["bodies"][0]["cylinder"]
    a = cyl["axis"]
    exact = math.pi * cyl["radius"] ** 2 * math.sqrt(a["x"] ** 2 + a["y"] ** 2 + a["z"] ** 2)
    s = mesh_and_verify(c, model, {"fromModel": True, "volumes": {"1": 80 ** 3 - exact, "2": exact}})
    if not s:
        return
    c.check(s.get("scaled_jacobian", {}).get("below_0", 1) == 0, f"inverted hexes: {s.get('scaled_jacobian')}")
    size = m["density"]["bubbles"][0]["size"]
    held = s.get("fit", {}).get("features_held", False)
    rounded = [w for w in s.get("warnings", []) if "sharp edges" in w and "rounded" in w]
    released = s.get("fit", {}).get("feature_nodes_released", 0)
    c.figures["features_held"], c.figures["attempts"] = held, s.get("fit", {}).get("attempts")
    c.figures["feature_nodes_released"] = released
    c.check(held or rounded, "the report says the sharp edges were not held, but no warning says they are rounded")
    for k, (n, gap) in enumerate(rim_gaps(c.path("tilted_cylinder.msh"), cyl)):
        print(f"rim {k}: {n} interface nodes on it, largest arc between them {gap:.3f} (bubble size {size}; "
              f"edges {'held' if held else 'rounded'})")
        c.figures[f"rim{k}_nodes"], c.figures[f"rim{k}_largest_gap"] = n, round(gap, 4)
        if held:
            c.check(gap <= 2 * size, f"rim {k}: the report says the edges were held, but its nodes leave an arc of "
                                     f"{gap:.3f} > {2 * size} uncovered")
        elif released > 0:
            # Only `released` rim nodes were let go: an arc between held nodes spans at most
            # released + 1 of their spacings.
            c.check(gap <= 2 * size * (released + 1),
                    f"rim {k}: the report says {released} rim nodes were let go, but its nodes leave an arc of "
                    f"{gap:.3f} > {2 * size * (released + 1):.2f} uncovered")
    c.write_json("figures.json", c.figures)


def write_sphere_stl(path, radius=20.0, size=2.0):
    """A closed sphere surface of gmsh (OpenCASCADE), triangles turned outward, binary STL."""
    import gmsh
    import make_team7_stl as mk
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("sphere")
        v = gmsh.model.occ.addSphere(0, 0, 0, radius)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeMin", size / 2)
        gmsh.model.mesh.generate(2)
        return mk.mesh_to_stl(gmsh, v, path, "sphere")
    finally:
        gmsh.finalize()


def case_sphere_stl(c):
    import verify_mesh as vm
    shutil.copy(os.path.join(MODELS, "sphere_stl.json"), c.path("sphere_stl.json"))
    n, _ = write_sphere_stl(c.path("sphere.stl"))
    exact = vm.triangles_volume(vm.read_stl_triangles(c.path("sphere.stl")))  # the STL's own solid
    print(f"sphere.stl: {n} triangles, enclosed volume {exact:.6f} (analytic sphere {4 / 3 * math.pi * 8000:.6f})")
    mesh_and_verify(c, c.path("sphere_stl.json"),
                    {"surfaces": [{"kind": "stl", "path": "sphere.stl", "materials": [2]}],
                     "volumes": {"1": 80 ** 3 - exact, "2": exact}})


def case_wedge(c):
    model = os.path.join(MODELS, "wedge.json")
    area = (48 + 20) / 2 * 30
    mesh_and_verify(c, model, {"fromModel": True, "volumes": {"1": 80 ** 3 - area * 40, "2": area * 40}})


def case_dxf_inserts(c):
    """Two wedge pole tips from one DXF block (ezdxf), inserted facing each other: one scaled
    (0.8, 0.5), the other also mirrored in y (its triangles turned by the reader). The DXF
    reader expands the INSERTs; the fit and the verifier see two slanted prisms, whose
    exact outlines the verifier measures against."""
    import ezdxf
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    tip = [(-24, -15), (24, -15), (10, 15), (-10, 15)]
    doc.blocks.new(name="TIP").add_lwpolyline(tip, close=True,
                                              dxfattribs={"layer": "0", "thickness": 20, "elevation": -10})
    msp = doc.modelspace()
    msp.add_blockref("TIP", (0, -22, 0), dxfattribs={"layer": "IRON", "xscale": 0.8, "yscale": 0.5})
    msp.add_blockref("TIP", (0, 22, 0), dxfattribs={"layer": "IRON", "xscale": 0.8, "yscale": -0.5})
    doc.saveas(c.path("tips.dxf"))
    model = {"name": "two wedge pole tips from a DXF block",
             "domain": {"box": box((-40, -40, -40), (40, 40, 40)), "material": 1, "name": "air"},
             "bodies": [{"name": "iron", "material": 2, "file": {"format": "dxf", "path": "tips.dxf", "layer": "IRON"}}],
             "density": {"baseSize": 8, "bubbles": [{"center": pt(0, 0, 0), "radius": 36, "size": 2.67}],
                         "maxElements": 2000000}}
    path = c.write_json("tips.json", model)
    below = [{"u": 0.8 * u, "v": -22 + 0.5 * v} for u, v in tip]
    above = [{"u": 0.8 * u, "v": 22 - 0.5 * v} for u, v in reversed(tip)]  # counter-clockwise again
    exact = 2 * 20 * (0.8 * 0.5) * (48 + 20) / 2 * 30
    s = mesh_and_verify(c, path, {
        "surfaces": [{"kind": "prism", "name": name, "axis": "Z", "low": -10, "high": 10, "outline": outline,
                      "materials": [2]} for name, outline in (("tip below", below), ("tip above", above))],
        "volumes": {"1": 80 ** 3 - exact, "2": exact}})
    if s:
        c.check(s.get("fit", {}).get("solids", 0) == 1, f"fit.solids {s.get('fit', {}).get('solids')}, expected 1 "
                                                         "(one body of two shells)")
        c.check(not any("INSERT" in w for w in s.get("warnings", [])), f"warnings {s.get('warnings')}")


def case_thin_layer(c):
    import verify_mesh as vm
    model = os.path.join(MODELS, "thin_layer.json")
    p = json.load(open(model))["bodies"][0]["prism"]
    area = vm.outline_area([(q["u"], q["v"]) for q in p["outline"]], [0.0] * len(p["outline"]))
    exact = area * (p["high"] - p["low"])
    mesh_and_verify(c, model, {"fromModel": True, "volumes": {"1": 80 ** 3 - exact, "2": exact}})


# ----------------------------------------------------------------------------- bad geometry

CUBE_V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
CUBE_Q = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]  # outward


def cube(lo, hi, inward=False):
    """(vertices, triangles) of an axis-aligned cube surface, outward unless inward."""
    verts = [[lo[k] + (hi[k] - lo[k]) * v[k] for k in range(3)] for v in CUBE_V]
    tris = []
    for a, b, cc, d in CUBE_Q:
        tris += [[a, b, cc], [a, cc, d]] if not inward else [[a, cc, b], [a, d, cc]]
    return verts, tris


def surface(verts, tris):
    return {"vertices": [x for v in verts for x in v], "triangles": [i for t in tris for i in t]}


def small_model(body, name="bad geometry"):
    return {"name": name, "domain": {"box": box((0, 0, 0), (40, 40, 40)), "material": 1, "name": "air"},
            "bodies": [dict({"name": "iron", "material": 2}, **body)],
            "density": {"baseSize": 5}}


def binary_stl(verts, tris):
    out = bytearray(b"hexmesh test".ljust(80, b" ") + struct.pack("<I", len(tris)))
    for t in tris:
        out += struct.pack("<12fH", 0, 0, 0, *[x for i in t for x in verts[i]], 0)
    return bytes(out)


def dxf_without_bodies(path):
    import ezdxf
    doc = ezdxf.new("R2010")
    msp = doc.modelspace()
    msp.add_line((0, 0), (10, 10), dxfattribs={"layer": "COIL"})
    msp.add_text("TEAM 7", dxfattribs={"layer": "COIL"})
    msp.add_circle((20, 20), 5, dxfattribs={"layer": "COIL"})  # no thickness: not a body
    doc.saveas(path)


def two_cubes():
    v1, t1 = cube((10, 10, 10), (25, 25, 25))
    v2, t2 = cube((18, 18, 18), (32, 32, 32))
    return v1 + v2, t1 + [[i + 8 for i in t] for t in t2]


def open_cube():
    v, t = cube((10, 10, 10), (30, 30, 30))
    return v, t[:-2]  # the -x face's two triangles missing


def bad_inputs(c):
    """name -> (model dict, {file name: bytes} written beside it, stderr keyword regexes)."""
    v, t = cube((10, 10, 10), (30, 30, 30))
    nan_v = [list(p) for p in v]
    nan_v[6][2] = "NaN"
    # a cube reaching 1e12 out of the domain (it overlaps the domain: only the size is wrong)
    huge_v, _ = cube((10, 10, 10), (1e12, 30, 30))
    stl = binary_stl(v, t)
    stl_nan = binary_stl([[float("nan") if (i, k) == (6, 2) else x for k, x in enumerate(p)]
                          for i, p in enumerate(v)], t)

    def file_body(fmt, name, **kw):
        return {"file": dict({"format": fmt, "path": name}, **kw)}
    return {
        "open_surface": (small_model({"surface": surface(*open_cube())}), {},
                         [r"bodies\[0\]", r"(?i)open|not closed|watertight|boundary edge|unmatched"]),
        "self_intersecting": (small_model({"surface": surface(*two_cubes())}), {},
                              [r"bodies\[0\]", r"(?i)intersect"]),
        "nan": (small_model({"surface": surface(nan_v, t)}), {}, [r"bodies\[0\]", r"(?i)nan|finite"]),
        "nan_stl": (small_model(file_body("stl", "nan.stl")), {"nan.stl": stl_nan},
                    [r"(?i)nan|finite", r"nan\.stl"]),
        "huge": (small_model({"surface": surface(huge_v, t)}), {},
                 [r"bodies\[0\]", r"(?i)beyond|bound|huge|too large|magnitude|exceed"]),
        "huge_cylinder": (small_model({"cylinder": {"base": pt(20, 20, 5), "axis": pt(0, 0, 30), "radius": 1e12}}), {},
                          [r"bodies\[0\]", r"(?i)beyond|bound|huge|too large|magnitude|exceed"]),
        "dxf_no_entities": (small_model(file_body("dxf", "empty_layer.dxf", layer="COIL")), {"empty_layer.dxf": None},
                            [r"(?i)no supported|nothing|no (body|bodies|solid)", r"(?i)LINE|TEXT|CIRCLE"]),
        "truncated_stl": (small_model(file_body("stl", "cut.stl")), {"cut.stl": stl[:84 + 50 * 5 + 17]},
                          [r"cut\.stl", r"(?i)truncat|size|bytes|expected|short|end of"]),
        "empty_file": (small_model(file_body("stl", "empty.stl")), {"empty.stl": b""},
                       [r"empty\.stl", r"(?i)empty|no triangles|0 bytes|nothing"]),
    }


def write_inputs(c, key):
    model, files, patterns = bad_inputs(c)[key]
    for name, data in files.items():
        if data is None:
            dxf_without_bodies(c.path(name))
        else:
            with open(c.path(name), "wb") as f:
                f.write(data)
    return c.write_json(f"bad_{key}.json", model), model, patterns


def bad_case(key):
    def run(c):
        path, _, patterns = write_inputs(c, key)
        before = c.listing()
        outs = [c.path("out.msh"), c.path("out.vtu")]
        r = c.run(["mesh", path, "--local", *sum((["-o", o] for o in outs), []), "--stats-json", c.path("out.stats.json")])
        c.check(r.returncode == EX_DATAERR, f"exit {r.returncode}, expected {EX_DATAERR}")
        for p in patterns:
            c.check(re.search(p, r.stderr) is not None, f"stderr does not match {p!r}: {r.stderr.strip()!r}")
        c.check("Traceback" not in r.stderr and "terminate" not in r.stderr, "a crash, not a message")
        c.check(c.listing() == before, f"files left behind: {sorted(set(c.listing()) - set(before))}")
        r = c.run(["recognize", path, "--local", "-o", c.path("out.drm.json")])
        c.check(r.returncode == EX_DATAERR, f"recognize: exit {r.returncode}, expected {EX_DATAERR}")
        c.check(c.listing() == before, "recognize left files behind")
    return run


def case_inverted_surface(c):
    """An inward cube surface: turned, reported, and meshed exactly (its faces are axis
    planes, so its volume is exact)."""
    v, t = cube((10, 10, 10), (30, 30, 30), inward=True)
    path = c.write_json("inverted.json", small_model({"surface": surface(v, t)}, "cube, triangles clockwise"))
    msh, stats = c.path("inverted.msh"), c.path("inverted.stats.json")
    r = c.run(["mesh", path, "--local", "-o", msh, "--stats-json", stats])
    if not c.check(r.returncode == 0, f"exit {r.returncode}, expected 0: {r.stderr.strip()}"):
        return
    s = json.load(open(stats))
    said = " ".join(s.get("warnings", []))
    c.check(re.search(r"(?i)(flip|invert|turn|inward|reorient|revers)", said) is not None,
            f"the turned surface is not reported in the report's warnings: {s.get('warnings')}")
    c.check(re.search(r"(?i)(flip|invert|turn|inward|reorient|revers)", r.stdout.split("warnings", 1)[-1])
            is not None, f"the turned surface is not in the table's warnings: {r.stdout.strip()[-800:]!r}")
    c.check(re.search(r"bodies\[0\]|iron", said) is not None, f"the report does not name the body: {s.get('warnings')}")
    spec = c.write_json("inverted.fit.json", {"surfaces": [{"kind": "box", "min": pt(10, 10, 10), "max": pt(30, 30, 30)}],
                                              "volumes": {"1": 40 ** 3 - 20 ** 3, "2": 20 ** 3},
                                              "maxVolumeError": 1e-9})
    run_verify(c, [msh, "--model", path, "--fit-spec", spec, "--stats-json", stats], timeout=300)


# ----------------------------------------------------------------------------- server

SERVER_KEYS = ("open_surface", "nan", "truncated_stl", "empty_file", "dxf_no_entities")


@contextlib.contextmanager
def loopback_server(c):
    """A hexmesh-server on 127.0.0.1:0 for the case, its log in the work folder: yields its
    address and process (address None, recorded as a failure, when it did not start) and stops
    it afterwards."""
    sys.path.insert(0, os.path.join(REPO, "tests", "server"))
    from server_banner import read_banner
    log = open(c.path("server.log"), "w")
    proc = subprocess.Popen([c.server_bin, "--listen", "127.0.0.1:0"], stdout=subprocess.PIPE, stderr=log,
                            text=True, stdin=subprocess.DEVNULL)
    try:
        addr = read_banner(proc, timeout=15)["listening"]
        c.check(addr is not None, "the server did not start")
        yield addr, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


def team7_spec(exact_tolerance, distance_tolerance):
    """The fit spec of a TEAM 7 model from files: analytic surfaces and volumes, and how far
    the report (measured against the file's chords) may differ from them."""
    return {"surfaces": team7_surfaces(), "volumes": team7_volumes(),
            "statsExactTolerance": exact_tolerance, "statsDistanceTolerance": distance_tolerance}


def case_team7_dxf_server(c):
    """TEAM 7 from the DXF through a real hexmesh-server on loopback: the CLI reads the DXF
    beside the model and sends its bytes, the server meshes and streams the mesh back; the
    written .msh is checked like the local one and must equal, byte for byte, the .msh of
    the same model meshed --local (the service adds nothing and loses nothing)."""
    if not c.check(c.server_bin and os.path.exists(c.server_bin), f"no server binary {c.server_bin!r}"):
        return
    if not make_team7_file(c, "make_team7_dxf.py", 120):
        return
    model = c.path("team7_dxf.json")
    remote, stats = c.path("remote.msh"), c.path("remote.stats.json")
    with loopback_server(c) as (addr, _):
        if addr is None:
            return
        r = c.run(["mesh", model, "--server", addr, "-q", "-o", remote, "--stats-json", stats], timeout=300)
        if not c.check(r.returncode == 0, f"hexmesh mesh --server exited {r.returncode}: {r.stderr.strip()[-2000:]}"):
            return
    local = c.path("local.msh")
    r = c.run(["mesh", model, "--local", "-q", "-o", local], timeout=300)
    if not c.check(r.returncode == 0, f"hexmesh mesh --local exited {r.returncode}"):
        return
    c.check(open(remote, "rb").read() == open(local, "rb").read(), "the .msh from the server differs from the local one")
    spec_path = c.write_json("team7_dxf_server.fit.json",
                             with_bars(team7_spec(DXF_EXACT_TOLERANCE, DXF_DISTANCE_TOLERANCE)))
    run_verify(c, [remote, "--model", model, "--stats-json", stats, "--fit-spec", spec_path, "--min-sj", str(MIN_SJ)],
               what="verify_mesh.py failed on the server's mesh")
    s = json.load(open(stats))
    c.figures.update({"case": "team7_dxf_server", "hexes": s.get("hexes"), "min_sj": s.get("scaled_jacobian", {}).get("min")})


def case_server_invalid_argument(c):
    """A few bad inputs through a real hexmesh-server on loopback: the CLI (which sends the
    files' bytes) gets INVALID_ARGUMENT (exit 67) or refuses the file itself (65); a Python
    client sending the same request gets INVALID_ARGUMENT with the message."""
    if not c.check(c.server_bin and os.path.exists(c.server_bin), f"no server binary {c.server_bin!r}"):
        return
    with loopback_server(c) as (addr, proc):
        if addr is None:
            return
        print(f"  server at {addr}, pid {proc.pid}", flush=True)
        import grpc
        from google.protobuf import json_format
        from server_test import proto_stubs
        mesh_pb2, _, stubs = proto_stubs(c)
        with grpc.insecure_channel(addr) as channel:
            stub = stubs.MeshServiceStub(channel)
            for key in SERVER_KEYS:
                path, model, patterns = write_inputs(c, key)
                r = c.run(["mesh", path, "--server", addr, "-q", "-o", c.path("out.msh")], timeout=60)
                c.check(r.returncode in (CALL + INVALID_ARGUMENT, EX_DATAERR),
                        f"{key}: CLI --server exit {r.returncode}, expected 67 (or 65)")
                c.check(r.returncode != CALL + INVALID_ARGUMENT or "INVALID_ARGUMENT" in r.stderr,
                        f"{key}: stderr does not name the status: {r.stderr.strip()}")
                for p in patterns:
                    c.check(re.search(p, r.stderr) is not None, f"{key}: CLI stderr does not match {p!r}")
                c.check(not os.path.exists(c.path("out.msh")), f"{key}: out.msh written")
                # the same request, files sent inline as `data`
                req = json.loads(json.dumps(model))
                for b in req["bodies"]:
                    if "file" in b:
                        with open(c.path(b["file"]["path"]), "rb") as f:
                            b["file"]["data"] = base64.b64encode(f.read()).decode()
                request = json_format.Parse(json.dumps(req), mesh_pb2.MeshRequest())
                try:
                    list(stub.Generate(request, timeout=30))
                    c.check(False, f"{key}: Generate accepted it")
                except grpc.RpcError as e:
                    print(f"  {key}: {e.code().name}: {e.details()}", flush=True)
                    c.check(e.code() == grpc.StatusCode.INVALID_ARGUMENT, f"{key}: Generate returned {e.code()}")
                    for p in patterns:
                        if "path" in p or r"\." in p:
                            continue  # the file's name: the Python client sends only bytes and path
                        c.check(re.search(p, e.details() or "") is not None, f"{key}: details do not match {p!r}")
            # a file body with its path but no bytes: the server never opens files
            req = small_model({"file": {"format": "stl", "path": "coil.stl"}})
            try:
                list(stub.Generate(json_format.Parse(json.dumps(req), mesh_pb2.MeshRequest()), timeout=30))
                c.check(False, "path without data: Generate accepted it")
            except grpc.RpcError as e:
                print(f"  path without data: {e.code().name}: {e.details()}", flush=True)
                c.check(e.code() == grpc.StatusCode.INVALID_ARGUMENT, f"path without data: Generate returned {e.code()}")
                c.check(re.search(r"bodies\[0\]\.file: path .*coil\.stl.* is not read by the server", e.details() or "")
                        is not None, f"path without data: details {e.details()!r}")
            # and a good curved body through the same server
            v, t = cube((10, 10, 10), (30, 30, 30), inward=True)
            request = json_format.Parse(json.dumps(small_model({"surface": surface(v, t)})), mesh_pb2.MeshRequest())
            try:
                msgs = list(stub.Generate(request, timeout=60))
                c.check(len(msgs) > 0, "the good request returned nothing")
            except grpc.RpcError as e:
                c.check(False, f"a good inline surface (inward cube): {e.code().name}: {e.details()}")
        c.check(proc.poll() is None, "the server died")


CASES = {
    "team7_primitives": case_team7_primitives,
    "team7_dxf": case_team7_dxf,
    "team7_stl": case_team7_stl,
    "cylinder": case_cylinder,
    "tilted_cylinder": case_tilted_cylinder,
    "sphere_stl": case_sphere_stl,
    "wedge": case_wedge,
    "dxf_inserts": case_dxf_inserts,
    "thin_layer": case_thin_layer,
    "inverted_surface": case_inverted_surface,
    "team7_dxf_server": case_team7_dxf_server,
    "server_invalid_argument": case_server_invalid_argument,
}
for _k in ("open_surface", "self_intersecting", "nan", "nan_stl", "huge", "huge_cylinder", "dxf_no_entities",
           "truncated_stl", "empty_file"):
    CASES["bad_" + _k] = bad_case(_k)


def main():
    return run_cases(CASES, Case, server_help="the hexmesh-server executable (server cases)")


if __name__ == "__main__":
    sys.exit(main())
