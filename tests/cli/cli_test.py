#!/usr/bin/python3
"""End-to-end tests of the `hexmesh` CLI, one case per ctest test:

    cli_test.py --cli build/client/hexmesh --work DIR CASE

Cases (see CASES below): mesh_<model> meshes a model to .msh (ASCII and --binary), .vtu,
.inp and --stats-json and runs tests/tools/verify_mesh.py on all of them; bad_<what> feeds
an invalid model and checks exit 65, a message naming the field/value on stderr and that no
output (nor temporary) is left; budget_*, unwritable_* check exits 72 and 74; drm_* run
`hexmesh recognize`, edit the DRM JSON and mesh with --drm; file_path_resolution and
bad_file_* check how file bodies (file.path) are read by the CLI and how bad CAD files fail.
Prints "N passed, M failed" and exits non-zero when a check fails.
"""
import copy
import json
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
MODELS = os.path.join(HERE, "models")
VERIFY = os.path.join(REPO, "tests", "tools", "verify_mesh.py")
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(REPO, "tests", "tools"))
from cli_runner import run_cli  # noqa: E402
from e2e_case import CaseBase, run_cases  # noqa: E402

EX_DATAERR, EX_BUDGET, EX_IOERR = 65, 72, 74


class Case(CaseBase):
    def __init__(self, cli, work):
        super().__init__(work)
        self.cli = cli

    def run(self, args, timeout=600, cwd=None):
        return run_cli(self.cli, args, timeout=timeout, cwd=cwd)

    def listing(self):
        return sorted(os.listdir(self.work))

    def no_temporaries(self):
        temps = [f for f in self.listing() if ".tmp." in f]
        self.check(not temps, f"temporary files left behind: {temps}")

    def verify(self, files, model, stats=None, drm=None, extra=()):
        cmd = [sys.executable, VERIFY, *files, "--model", model]
        if stats:
            cmd += ["--stats-json", stats]
        if drm:
            cmd += ["--drm", drm]
        cmd += list(extra)
        print("$ " + " ".join(os.path.relpath(c, self.work) if c.startswith(self.work) else c for c in cmd[1:]),
              flush=True)
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        print(r.stdout.rstrip(), flush=True)
        if r.returncode != 0:
            print(r.stderr, flush=True)
        self.check(r.returncode == 0, f"verify_mesh.py failed on {[os.path.basename(f) for f in files]}:\n"
                                      f"{r.stderr.strip()}")
        return r


def load(name):
    with open(os.path.join(MODELS, name + ".json") if not os.path.isabs(name) else name) as f:
        return json.load(f)


# ----------------------------------------------------------------------------- meshing

def mesh_and_verify(c, model_path, extra_verify=(), timeout=600, verify_only=None):
    name = os.path.splitext(os.path.basename(model_path))[0]
    outs = [c.path(f"{name}.msh"), c.path(f"{name}.vtu"), c.path(f"{name}.inp")]
    stats = c.path(f"{name}.stats.json")
    r = c.run(["mesh", model_path, "--local", "-q", *sum((["-o", o] for o in outs), []),
               "--stats-json", stats], timeout=timeout)
    if not c.check(r.returncode == 0, f"hexmesh mesh {name} exited {r.returncode}: {r.stderr.strip()}"):
        return
    for o in outs + [stats]:
        c.check(os.path.isfile(o) and os.path.getsize(o) > 0, f"{os.path.basename(o)} not written")
    c.check("hexes" in r.stdout and name in r.stdout.replace(c.work + "/", ""), "quality table on stdout")
    # Binary .msh, with a second stats file: the run is deterministic.
    bin_msh = c.path(f"{name}_binary.msh")
    stats2 = c.path(f"{name}.stats2.json")
    r2 = c.run(["mesh", model_path, "-q", "--binary", "-o", bin_msh, "--stats-json", stats2], timeout=timeout)
    if c.check(r2.returncode == 0, f"hexmesh mesh --binary exited {r2.returncode}"):
        with open(bin_msh, "rb") as f:
            c.check(f.read(64).startswith(b"$MeshFormat\n4.1 1 8\n"), "--binary writes a binary MSH 4.1")
        s1, s2 = json.load(open(stats)), json.load(open(stats2))
        for s in (s1, s2):
            s.pop("stage_seconds", None)
        c.check(s1 == s2, "two runs of the same model give different quality reports")
    with open(outs[0], "rb") as f:
        c.check(f.read(64).startswith(b"$MeshFormat\n4.1 0 8\n"), "default .msh is ASCII MSH 4.1")
    c.no_temporaries()
    written = outs + [bin_msh]
    if verify_only is not None:
        written = [p for p in written if os.path.basename(p) in verify_only]
    c.verify(written, model_path, stats, extra=extra_verify)


def case_mesh_ecore(c):
    # 2.9M hexes: every format is still written (and checked for presence and determinism), but
    # only the binary .msh and the .vtu are read back here; the smaller models read back all
    # four. The e-core's base cells are up to 1.9:1 (a 6 mm gap beside 12 mm cells), where the
    # transition templates reach 0.27 (0.476 on cubic cells) as built; ImproveQuality lifts them
    # to 0.35, so the bar is issue 2's 0.3.
    mesh_and_verify(c, os.path.join(REPO, "examples", "ecore.json"), ["--min-sj", "0.3"], timeout=1200,
                    verify_only=["ecore_binary.msh", "ecore.vtu"])
    # The improvement stage's figures agree with the report (whose minimum verify_mesh.py has
    # just recomputed from the files) and it did work here: the as-built minimum is below the bar.
    stats = json.load(open(c.path("ecore.stats.json")))
    im, sj = stats.get("improve", {}), stats["scaled_jacobian"]
    c.check(abs(im.get("min_sj_after", -1) - sj["min"]) < 1e-12, f"improve.min_sj_after {im} != min {sj['min']}")
    c.check(im.get("min_sj_before", 1) < 0.3 <= sj["min"], f"as built {im.get('min_sj_before')}, after {sj['min']}")
    c.check(im.get("hexes_below_target_after", 0) <= im.get("hexes_below_target_before", 0), f"improve {im}")


def case_mesh_single_box(c):
    mesh_and_verify(c, os.path.join(MODELS, "single_box.json"), ["--no-refine-far", "0"])


def case_mesh_l_prism_x(c):
    mesh_and_verify(c, os.path.join(MODELS, "l_prism_x.json"), ["--no-refine-far", "10"])


def case_mesh_overlap(c):
    mesh_and_verify(c, os.path.join(MODELS, "overlap.json"))
    # The override order, by hand (see models/overlap.json): steel 21500, copper 16500.
    stats = json.load(open(c.path("overlap.stats.json")))
    vol = {m["material"]: m["volume"] for m in stats["materials"]}
    c.check(abs(vol.get(2, 0) - 21500) < 1e-6 and abs(vol.get(3, 0) - 16500) < 1e-6
            and abs(vol.get(1, 0) - (216000 - 38000)) < 1e-6, f"overlap volumes {vol}")


def case_mesh_bubble_only(c):
    mesh_and_verify(c, os.path.join(MODELS, "bubble_only.json"), ["--no-refine-far", "15"])
    stats = json.load(open(c.path("bubble_only.stats.json")))
    c.check(stats["hexes"] > 72 * 10 * 6 / 6, "the bubble refined the grid")


# ----------------------------------------------------------------------------- bad input

def box(x0, y0, z0, x1, y1, z1):
    return {"min": {"x": x0, "y": y0, "z": z0}, "max": {"x": x1, "y": y1, "z": z1}}


BASE = {"name": "bad input",
        "domain": {"box": box(0, 0, 0, 40, 40, 40), "material": 1, "name": "air"},
        "bodies": [{"name": "iron", "material": 2, "box": box(10, 10, 10, 30, 30, 30)}],
        "density": {"baseSize": 10}}


def edited(fn):
    m = copy.deepcopy(BASE)
    fn(m)
    return m


def prism(outline, axis="Z", low=5, high=25):
    return {"axis": axis, "low": low, "high": high, "outline": [{"u": u, "v": v} for u, v in outline]}


# name -> (model JSON (dict or raw text), stderr regexes that must all match)
BAD_INPUTS = {
    "base_size_negative": (edited(lambda m: m["density"].update(baseSize=-2.5)),
                           [r"(?i)base_?size", r"-2\.5"]),
    "base_size_zero": (edited(lambda m: m["density"].update(baseSize=0)), [r"(?i)base_?size"]),
    "nan": (edited(lambda m: m["density"].update(baseSize="NaN")), [r"(?i)base_?size", r"(?i)nan"]),
    "inverted_box": (edited(lambda m: m["domain"].update(box=box(0, 0, 40, 40, 40, 0))),
                     [r"domain\.box", r"min\.z", r"40"]),
    "empty_box": (edited(lambda m: m["bodies"][0].update(box=box(10, 10, 20, 30, 30, 20))),
                  [r"bodies\[0\]", r"min\.z", r"20"]),
    "body_outside": (edited(lambda m: m["bodies"][0].update(box=box(50, 50, 50, 60, 60, 60))),
                     [r"bodies\[0\]", r"(?i)outside|does not (intersect|overlap)|no overlap"]),
    "unknown_field": (edited(lambda m: m["density"].update(bassSize=3)), [r"bassSize"]),
    "bowtie_outline": (edited(lambda m: m["bodies"].append(
        {"name": "bowtie", "material": 3,
         "prism": prism([(5, 20), (30, 20), (30, 30), (15, 30), (15, 5), (5, 5)])})),
        [r"bodies\[1\]\.prism\.outline", r"(?i)intersect|cross|simple"]),
    # Slanted edges are valid since issue 4; a slanted outline that crosses itself is not.
    "slanted_crossing": (edited(lambda m: m["bodies"].append(
        {"name": "wedge", "material": 3, "prism": prism([(5, 5), (30, 30), (30, 5), (5, 30)])})),
        [r"bodies\[1\]\.prism\.outline", r"(?i)self-intersecting", r"\(5, 5\) -> \(30, 30\)"]),
    "cylinder_radius": (edited(lambda m: m["bodies"].append(
        {"name": "rod", "material": 3, "cylinder": {"base": {"x": 20, "y": 20, "z": 5},
                                                    "axis": {"z": 20}, "radius": -1}})),
        [r"bodies\[1\]\.cylinder\.radius", r"-1"]),
    "surface_index": (edited(lambda m: m["bodies"].append(
        {"name": "tet", "material": 3, "surface": {"vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
                                                   "triangles": [0, 2, 1, 0, 1, 3, 0, 3, 9, 1, 2, 3]}})),
        [r"bodies\[1\]\.surface\.triangles\[8\]: vertex index 9 is out of range \(4 vertices\)"]),
    "surface_nan": (edited(lambda m: m["bodies"].append(
        {"name": "tet", "material": 3, "surface": {"vertices": [0, 0, 0, 1, 0, 0, 0, "NaN", 0, 0, 0, 1],
                                                   "triangles": [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]}})),
        [r"bodies\[1\]\.surface\.vertices\[7\]", r"NaN"]),

    "material_zero": (edited(lambda m: m["bodies"][0].update(material=0)), [r"bodies\[0\]\.material", r"\b0\b"]),
    "unreadable_json": ('{"name": "truncated", "domain": {"box": ', [r"bad_unreadable_json\.json"]),
}


def bad_input_case(key):
    model, patterns = BAD_INPUTS[key]

    def run(c):
        path = c.write_json(f"bad_{key}.json", model)
        before = c.listing()
        outs = [c.path("out.msh"), c.path("out.vtu"), c.path("out.inp")]
        r = c.run(["mesh", path, *sum((["-o", o] for o in outs), []), "--stats-json", c.path("out.stats.json")])
        c.check(r.returncode == EX_DATAERR, f"exit {r.returncode}, expected {EX_DATAERR}")
        for p in patterns:
            c.check(re.search(p, r.stderr) is not None, f"stderr does not match {p!r}: {r.stderr.strip()!r}")
        c.check(c.listing() == before, f"files left behind: {sorted(set(c.listing()) - set(before))}")
        # `recognize` rejects it the same way.
        r = c.run(["recognize", path, "-o", c.path("out.drm.json")])
        c.check(r.returncode == EX_DATAERR, f"recognize: exit {r.returncode}, expected {EX_DATAERR}")
        c.check(c.listing() == before, "recognize left files behind")
    return run


def case_bad_missing_file(c):
    missing = c.path("no_such_model.json")
    r = c.run(["mesh", missing, "-o", c.path("out.msh")])
    c.check(r.returncode == EX_DATAERR, f"exit {r.returncode}, expected {EX_DATAERR}")
    c.check("no_such_model.json" in r.stderr, f"stderr does not name the file: {r.stderr.strip()!r}")
    c.check(c.listing() == [], f"files left behind: {c.listing()}")


# ----------------------------------------------------------------------------- CAD files

TET_TRIANGLES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def tet_stl_binary(origin=(0, 0, 0), size=10.0):
    import struct
    corners = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    pts = [tuple(o + size * c for o, c in zip(origin, p)) for p in corners]
    out = b"binary tet".ljust(80, b" ") + struct.pack("<I", len(TET_TRIANGLES))
    for t in TET_TRIANGLES:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *pts[i]) for i in t) + b"\0\0"
    return out


def tet_obj(origin=(0, 0, 0), size=10.0):
    corners = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    lines = ["v %g %g %g" % tuple(o + size * c for o, c in zip(origin, p)) for p in corners]
    lines += ["f %d %d %d" % tuple(i + 1 for i in t) for t in TET_TRIANGLES]
    lines += ["l 1 2"]  # not a surface element: the reader warns about it
    return ("\n".join(lines) + "\n").encode()


def dxf(entities):
    return ("0\nSECTION\n2\nHEADER\n9\n$INSUNITS\n70\n4\n0\nENDSEC\n0\nSECTION\n2\nENTITIES\n" + entities +
            "0\nENDSEC\n0\nEOF\n").encode()


def with_file_body(file_spec, name="part"):
    return edited(lambda m: m["bodies"].append({"name": name, "material": 3, "file": file_spec}))


def write_bytes(c, rel, data):
    p = c.path(rel)
    os.makedirs(os.path.dirname(p), exist_ok=True)
    with open(p, "wb") as f:
        f.write(data)
    return p


def case_file_path_resolution(c):
    # file.path is read by the CLI relative to the model file's directory (not the working
    # directory); absolute paths as they are. The OBJ lies outside the domain on purpose: the
    # core's check names its x range, which shows that the file was found, read and parsed
    # (and scaled), without depending on the meshing of curved bodies.
    write_bytes(c, "models/parts/tet.obj", tet_obj(origin=(100, 10, 10)))
    model = with_file_body({"format": "obj", "path": "parts/tet.obj", "scale": 2})
    os.makedirs(c.path("models"), exist_ok=True)
    path = c.write_json("models/m.json", model)
    absolute = copy.deepcopy(model)
    absolute["bodies"][1]["file"]["path"] = c.path("models/parts/tet.obj")
    abs_path = c.write_json("abs.json", absolute)
    os.makedirs(c.path("elsewhere"), exist_ok=True)
    for cwd, model_arg in ((c.work, "models/m.json"), (c.path("elsewhere"), path), (c.path("models"), "m.json"),
                           (c.path("elsewhere"), abs_path)):
        for command in (["recognize", model_arg, "-o", c.path("out.drm.json")],
                        ["mesh", model_arg, "-o", c.path("out.msh")]):
            before = c.listing()
            r = c.run(command, cwd=cwd)
            what = f"{command[0]} {model_arg} in {os.path.relpath(cwd, c.work)}"
            c.check(r.returncode == EX_DATAERR, f"{what}: exit {r.returncode}, expected {EX_DATAERR}")
            c.check(re.search(r'bodies\[1\] \("part"\) lies wholly outside', r.stderr) is not None,
                    f"{what}: stderr {r.stderr.strip()!r}")
            c.check("x range [200, 220]" in r.stderr, f"{what}: the scaled OBJ's x range not named: {r.stderr.strip()!r}")
            c.check("cannot read" not in r.stderr, f"{what}: the file was not found: {r.stderr.strip()!r}")
            c.check(c.listing() == before, f"{what}: files left behind")
            # The reader's warning (the OBJ's 'l' line) reaches the user, naming body and file:
            # `recognize` prints it, and `mesh` too when it stops before its report.
            c.check(re.search(r"hexmesh: warning: bodies\[1\] \(part\): OBJ file .*tet\.obj: .*\bl\b",
                              r.stderr) is not None, f"{what}: no reader warning: {r.stderr.strip()!r}")


def bad_file_case(file_spec, files, patterns):
    """A model whose file body (bodies[1], "part") is unreadable or invalid: exit 65, the
    message matches every pattern, and nothing is written, for both mesh and recognize."""
    def run(c):
        for rel, data in files.items():
            write_bytes(c, rel, data)
        path = c.write_json("m.json", with_file_body(file_spec))
        before = c.listing()
        outs = [c.path("out.msh"), c.path("out.vtu")]
        for command in (["mesh", path, *sum((["-o", o] for o in outs), []), "--stats-json", c.path("s.json")],
                        ["recognize", path, "-o", c.path("out.drm.json")]):
            r = c.run(command)
            c.check(r.returncode == EX_DATAERR, f"{command[0]}: exit {r.returncode}, expected {EX_DATAERR}")
            for p in patterns:
                c.check(re.search(p, r.stderr) is not None, f"{command[0]}: stderr does not match {p!r}: "
                                                             f"{r.stderr.strip()!r}")
            c.check(c.listing() == before, f"{command[0]}: files left behind: "
                                           f"{sorted(set(c.listing()) - set(before))}")
    return run


BAD_FILES = {
    "format": ({"format": "step", "path": "coil.step"}, {"coil.step": b"ISO-10303-21;\n"},
               [r"bodies\[1\]\.file\.format", r'"step"', r'"dxf", "stl" or "obj"']),
    "missing": ({"format": "stl", "path": "parts/none.stl"}, {},
                [r"m\.json: bodies\[1\] \(part\): file\.path \"parts/none\.stl\": cannot read '[^']*/parts/none\.stl'",
                 r"(?i)no such file"]),
    "empty": ({"format": "stl", "path": "empty.stl"}, {"empty.stl": b""},
              [r"bodies\[1\] \(part\): file\.path \"empty\.stl\"", r"is empty \(0 bytes\)"]),
    "truncated_stl": ({"format": "stl", "path": "cut.stl"}, {"cut.stl": tet_stl_binary()[:150]},
                      [r"bodies\[1\] \(part\): STL file cut\.stl: truncated or corrupt binary STL", r"150 bytes"]),
    "dxf_no_entities": ({"format": "dxf", "path": "lines.dxf"},
                        {"lines.dxf": dxf("0\nLINE\n8\nA\n10\n0\n20\n0\n11\n1\n21\n1\n0\nTEXT\n8\nA\n1\nx\n")},
                        [r"bodies\[1\] \(part\): DXF file lines\.dxf: no supported entity", r"LINE x1", r"TEXT x1"]),
    "dxf_layer": ({"format": "dxf", "path": "two.dxf", "layer": "COILS"},
                  {"two.dxf": dxf("0\n3DFACE\n8\nCOIL\n10\n0\n20\n0\n30\n0\n11\n1\n21\n0\n31\n0\n12\n0\n22\n1\n32\n0\n"
                                  "13\n0\n23\n1\n33\n0\n")},
                  [r"layer 'COILS'", r'the layers with supported entities are "COIL" \(1 entity\)']),
    "garbage_obj": ({"format": "obj", "path": "bad.obj"}, {"bad.obj": b"v 0 0 x\n"},
                    [r"bodies\[1\] \(part\): OBJ file bad\.obj: line 1"]),
}


# ----------------------------------------------------------------------------- budget, output

def case_budget_tiny(c):
    model = copy.deepcopy(load("bubble_only"))
    model["density"]["maxElements"] = 50
    path = c.write_json("budget.json", model)
    r = c.run(["mesh", path, "-o", c.path("out.msh"), "--stats-json", c.path("out.stats.json")], timeout=60)
    c.check(r.returncode == EX_BUDGET, f"exit {r.returncode}, expected {EX_BUDGET}")
    c.check(r.seconds < 10, f"refusal took {r.seconds:.1f} s")
    c.check(re.search(r"(?i)budget|maxElements|max_elements", r.stderr) is not None,
            f"stderr does not mention the budget: {r.stderr.strip()!r}")
    c.check(c.listing() == ["budget.json"], f"files left behind: {c.listing()}")


def case_budget_ecore_small(c):
    # The example with a budget below its base grid: refused before meshing, quickly.
    model = copy.deepcopy(load(os.path.join(REPO, "examples", "ecore.json")))
    model["density"]["maxElements"] = 1000
    path = c.write_json("ecore_budget.json", model)
    r = c.run(["mesh", path, "-o", c.path("out.vtu")], timeout=120)
    c.check(r.returncode == EX_BUDGET, f"exit {r.returncode}, expected {EX_BUDGET}")
    c.check(r.seconds < 30, f"refusal took {r.seconds:.1f} s")
    c.check(c.listing() == ["ecore_budget.json"], f"files left behind: {c.listing()}")


def case_quality_target(c):
    """MeshRequest.quality.targetMinSj: TEAM 7 from primitives (whose example asks for 0.45)
    meshed as it is and without the target. Both meshes are read back by the verifier, which
    recomputes every hex's scaled Jacobian and each material's volume from the file and checks
    the reports against them. The higher target moves only nodes inside a material, within a
    planar boundary or along the coil's curved walls: the same hexes, the plate's volume to
    rounding and the others' to 1e-4, a higher minimum."""
    example = os.path.join(REPO, "examples", "team7", "team7_primitives.json")
    asked = load(example).get("quality", {}).get("targetMinSj", 0)
    c.check(asked >= 0.45, f"the TEAM 7 example asks for quality.targetMinSj {asked}")
    plain = copy.deepcopy(load(example))
    plain.pop("quality", None)
    runs = {}
    for name, model in (("default", plain), ("target", load(example))):
        path = c.write_json(f"team7_{name}.json", model)
        msh, stats = c.path(f"team7_{name}.msh"), c.path(f"team7_{name}.stats.json")
        r = c.run(["mesh", path, "--local", "-q", "-o", msh, "--stats-json", stats], timeout=300)
        if not c.check(r.returncode == 0, f"{name}: exit {r.returncode}: {r.stderr.strip()}"):
            return
        c.verify([msh], path, stats, extra=["--min-sj", "0.3"])
        runs[name] = json.load(open(stats))
    d, t = runs["default"], runs["target"]
    c.check(abs(d["improve"]["target_min_sj"] - 0.35) < 1e-12 and abs(t["improve"]["target_min_sj"] - asked) < 1e-12,
            f"targets reported {d['improve']['target_min_sj']}, {t['improve']['target_min_sj']}")
    dm, tm = d["scaled_jacobian"]["min"], t["scaled_jacobian"]["min"]
    # Most of the way to the target, and above the default's minimum.
    c.check(tm >= asked - 0.05 and tm > dm, f"min scaled Jacobian {tm} at target {asked}, {dm} by default")
    c.check(d["hexes"] == t["hexes"], f"hexes {d['hexes']} vs {t['hexes']}")
    dv = {m["material"]: m["volume"] for m in d["materials"]}
    tv = {m["material"]: m["volume"] for m in t["materials"]}
    # The plate (a box) exactly; the coil and the air around it to the chords' second order:
    # the nodes on the coil's curved walls slide along them.
    plate = next(m["material"] for m in d["materials"] if m["name"] == "aluminium")
    c.check(dv.keys() == tv.keys() and abs(dv[plate] - tv[plate]) <= 1e-9 * dv[plate] and
            all(abs(dv[k] - tv[k]) <= 1e-4 * dv[k] for k in dv),
            f"material volumes moved: {dv} vs {tv}")


def case_thin_interval(c):
    """A box whose face lies 0.5 from a domain side of the 40^3 air box at base size 4: its DRM
    interval makes base cells of 0.5 x 3.6 x 3.9, whose transition templates stayed at scaled
    Jacobian 0.095 after improvement. The refinement splits them until none is left there
    (core RefineOptions::thin_cells): the verifier recomputes every hex's scaled Jacobian and
    the materials' volumes from the .msh and checks them against the model and the report."""
    model = {"name": "box near a side",
             "domain": {"box": {"min": {"x": -20, "y": -20, "z": -20}, "max": {"x": 20, "y": 20, "z": 20}},
                        "material": 1, "name": "air"},
             "bodies": [{"name": "iron", "material": 2,
                         "box": {"min": {"x": -19.5, "y": -4.3, "z": -3.7}, "max": {"x": 5.2, "y": 4.1, "z": 4.4}}}],
             "density": {"baseSize": 4, "bubbles": [{"center": {"x": 0, "y": 0, "z": 0}, "radius": 16, "size": 1.5}]}}
    path = c.write_json("thin.json", model)
    msh, stats = c.path("thin.msh"), c.path("thin.stats.json")
    r = c.run(["mesh", path, "--local", "-q", "-o", msh, "--stats-json", stats])
    if not c.check(r.returncode == 0, f"exit {r.returncode}: {r.stderr.strip()}"):
        return
    c.verify([msh], path, stats, extra=["--min-sj", "0.3"])
    s = json.load(open(stats))
    ref = s.get("refinement", {})
    c.check(ref.get("thin_cell_refinements", 0) > 0 and ref.get("thin_templates_kept", 0) == 0,
            f"refinement figures {ref}")
    c.check(not any("stretch" in w for w in s.get("warnings", [])), f"warnings {s.get('warnings')}")


def case_bad_quality_target(c):
    """A quality target outside [0.05, 0.6], a polish target outside it or not above the
    target, an unknown polish: exit 65 naming the field, before any meshing, and no file
    written."""
    bad = [({"targetMinSj": v}, "targetMinSj", v) for v in (0.9, -0.2, 0.01)]
    bad += [({"polishTargetMinSj": 0.9}, "polishTargetMinSj", 0.9),
            ({"targetMinSj": 0.45, "polishTargetMinSj": 0.4}, "polishTargetMinSj", 0.4),
            ({"polish": "POLISH_SOMETIMES"}, "polish", "")]
    for quality, field, value in bad:
        model = copy.deepcopy(BASE)
        model["quality"] = quality
        path = c.write_json("bad_quality.json", model)
        before = c.listing()
        r = c.run(["mesh", path, "-o", c.path("out.msh"), "--stats-json", c.path("out.stats.json")])
        c.check(r.returncode == EX_DATAERR, f"{quality}: exit {r.returncode}, expected {EX_DATAERR}")
        c.check(re.search(r"quality\." + field + r"\b.*" + re.escape(str(value)), r.stderr) is not None,
                f"{quality}: stderr does not name the field and value: {r.stderr.strip()!r}")
        c.check(c.listing() == before, f"files left behind: {sorted(set(c.listing()) - set(before))}")


def case_bad_attempt_threads(c):
    """--attempt-threads outside 1-2, or with --server (a server sets its own): exit 2 (usage)
    naming the option, before any meshing, and no file written; 1 meshes."""
    model = os.path.join(MODELS, "single_box.json")
    runs = [(["--attempt-threads", "0"], r"--attempt-threads: Value 0 not in range 1 to 2"),
            (["--attempt-threads", "3"], r"--attempt-threads: Value 3 not in range 1 to 2"),
            (["--attempt-threads", "2", "--server", "127.0.0.1:1"], r"--attempt-threads applies to local runs")]
    for extra, pattern in runs:
        before = c.listing()
        r = c.run(["mesh", model, "-o", c.path("out.msh"), *extra])
        c.check(r.returncode == 2, f"{extra}: exit {r.returncode}, expected 2")
        c.check(re.search(pattern, r.stderr) is not None, f"{extra}: stderr {r.stderr.strip()!r}")
        c.check(c.listing() == before, f"{extra}: files left behind: {sorted(set(c.listing()) - set(before))}")
    r = c.run(["mesh", model, "-o", c.path("one.msh"), "--attempt-threads", "1"])
    c.check(r.returncode == 0 and os.path.exists(c.path("one.msh")), f"--attempt-threads 1: exit {r.returncode}")


def case_unwritable_dir(c):
    model = os.path.join(MODELS, "single_box.json")
    for out in (c.path("missing/dir/out.msh"), c.path("missing/out.vtu")):
        r = c.run(["mesh", model, "-o", out])
        c.check(r.returncode == EX_IOERR, f"-o {out}: exit {r.returncode}, expected {EX_IOERR}")
        c.check(out in r.stderr, f"stderr does not name {out}: {r.stderr.strip()!r}")
    # The good output is not written either when another is unwritable.
    r = c.run(["mesh", model, "-o", c.path("good.msh"), "-o", c.path("missing/bad.inp")])
    c.check(r.returncode == EX_IOERR, f"exit {r.returncode}, expected {EX_IOERR}")
    r = c.run(["mesh", model, "-o", c.path("good.msh"), "--stats-json", c.path("missing/s.json")])
    c.check(r.returncode == EX_IOERR, f"--stats-json in a missing dir: exit {r.returncode}, expected {EX_IOERR}")
    # The target is a directory.
    os.makedirs(c.path("taken.msh"))
    r = c.run(["mesh", model, "-o", c.path("taken.msh")])
    c.check(r.returncode == EX_IOERR, f"-o DIRECTORY: exit {r.returncode}, expected {EX_IOERR}")
    c.check(c.listing() == ["taken.msh"], f"files left behind: {c.listing()}")
    c.check(os.listdir(c.path("taken.msh")) == [], "files left in the directory")
    r = c.run(["recognize", model, "-o", c.path("missing/m.drm.json")])
    c.check(r.returncode == EX_IOERR, f"recognize -o in a missing dir: exit {r.returncode}, expected {EX_IOERR}")


# ----------------------------------------------------------------------------- DRM round trip

def recognize(c, model_path):
    drm_path = c.path("m.drm.json")
    r = c.run(["recognize", model_path, "--local", "-o", drm_path])
    c.check(r.returncode == 0, f"recognize exited {r.returncode}")
    c.check("planes" in r.stdout, "recognize prints the planes")
    return json.load(open(drm_path))


def msh_nodes_and_tags(path):
    import meshio
    m = meshio.read(path)
    names = {(int(d), int(t)): n for n, (t, d) in m.field_data.items()}
    quads = []
    for block, tag in zip(m.cells, m.cell_data["gmsh:physical"]):
        if block.type == "quad":
            quads += [(names.get((2, int(t)), ""), q) for q, t in zip(block.data, tag)]
    return m, quads


def case_drm_roundtrip(c):
    import numpy as np
    model = os.path.join(MODELS, "single_box.json")
    drm = recognize(c, model)
    # single_box: planes x 0 20 60 100, y 0 20 50 80, z 0 10 40 60; the iron body is
    # [20,60] x [20,50] x [10,40].
    c.check([ax["planes"] for ax in drm["axes"]] ==
            [[0, 20, 60, 100], [0, 20, 50, 80], [0, 10, 40, 60]], f"recognized planes {drm['axes']}")
    if c.failed:
        return
    # Unedited: mesh with the DRM as recognized, for reference.
    r = c.run(["mesh", model, "--drm", c.path("m.drm.json"), "-o", c.path("plain.msh"),
               "--stats-json", c.path("plain.stats.json")])
    c.check(r.returncode == 0, f"mesh --drm (unedited) exited {r.returncode}")

    edited_drm = copy.deepcopy(drm)
    x = edited_drm["axes"][0]
    old_div = x["divisions"][1]
    x["divisions"][1] = old_div * 2            # twice the cells across x in [20, 60]
    edited_drm["axes"][1]["planes"][2] = 55    # move the iron's y = 50 face to y = 55
    drm_path = c.write_json("edited.drm.json", edited_drm)
    out = c.path("edited.msh")
    r = c.run(["mesh", model, "--drm", drm_path, "-o", out, "-o", c.path("edited.vtu"),
               "--stats-json", c.path("edited.stats.json")])
    if not c.check(r.returncode == 0, f"mesh --drm (edited) exited {r.returncode}: {r.stderr.strip()}"):
        return
    c.verify([out, c.path("edited.vtu")], model, c.path("edited.stats.json"), drm_path)

    plain, _ = msh_nodes_and_tags(c.path("plain.msh"))
    mesh, quads = msh_nodes_and_tags(out)

    def xs_in(m, lo, hi):
        xs = np.unique(m.points[:, 0])
        return int(np.count_nonzero((xs > lo) & (xs < hi)))
    n_plain, n_edit = xs_in(plain, 20, 60), xs_in(mesh, 20, 60)
    c.check(n_plain == old_div - 1, f"unedited: {n_plain} node planes strictly inside x (20, 60), expected {old_div - 1}")
    c.check(n_edit == 2 * old_div - 1, f"edited: {n_edit} node planes strictly inside x (20, 60), "
                                       f"expected {2 * old_div - 1}")
    # The moved plane carries the material interface: iron|air quads at y = 55, none at 50.
    iface_y = set()
    for name, q in quads:
        if "|" in name:
            ys = mesh.points[q, 1]
            if np.all(ys == ys[0]):
                iface_y.add(float(ys[0]))
    c.check(iface_y == {20.0, 55.0}, f"y of the y-normal interface quads: {sorted(iface_y)}, expected [20, 55]")
    stats = json.load(open(c.path("edited.stats.json")))
    iron = [m for m in stats["materials"] if m["material"] == 2]
    c.check(bool(iron) and abs(iron[0]["volume"] - 40 * 35 * 30) < 1e-6,
            f"iron volume after the move: {iron[0]['volume'] if iron else None}, expected {40 * 35 * 30}")
    c.no_temporaries()


def drm_bad_case(kind):
    def edit(drm):
        if kind == "plane_count":
            drm["axes"][0]["planes"].pop(1)
            drm["axes"][0]["divisions"].pop(1)
        elif kind == "division_zero":
            drm["axes"][2]["divisions"][1] = 0
        elif kind == "planes_out_of_order":
            p = drm["axes"][1]["planes"]
            p[1], p[2] = p[2], p[1]
        elif kind == "bounds_moved":
            drm["axes"][0]["planes"][0] = -5
        elif kind == "unknown_material":
            drm["blockMaterial"][0] = 99
    patterns = {
        "plane_count": [r"drm", r"(?i)planes|blocks|blockMaterial|block_material"],
        "division_zero": [r"drm\.axes\[2\]\.divisions\[1\]", r"\b0\b"],
        "planes_out_of_order": [r"drm\.axes\[1\]\.planes", r"(?i)increas|order"],
        "bounds_moved": [r"drm\.axes\[0\]", r"-5"],
        "unknown_material": [r"(?i)block_?material", r"99"],
    }[kind]

    def run(c):
        model = os.path.join(MODELS, "single_box.json")
        drm = recognize(c, model)
        edit(drm)
        path = c.write_json("bad.drm.json", drm)
        before = c.listing()
        r = c.run(["mesh", model, "--drm", path, "-o", c.path("out.msh"), "--stats-json", c.path("s.json")])
        c.check(r.returncode == EX_DATAERR, f"exit {r.returncode}, expected {EX_DATAERR}")
        for p in patterns:
            c.check(re.search(p, r.stderr) is not None, f"stderr does not match {p!r}: {r.stderr.strip()!r}")
        c.check(c.listing() == before, f"files left behind: {sorted(set(c.listing()) - set(before))}")
    return run


CASES = {
    "mesh_ecore": case_mesh_ecore,
    "mesh_single_box": case_mesh_single_box,
    "mesh_l_prism_x": case_mesh_l_prism_x,
    "mesh_overlap": case_mesh_overlap,
    "mesh_bubble_only": case_mesh_bubble_only,
    "bad_missing_file": case_bad_missing_file,
    "budget_tiny": case_budget_tiny,
    "budget_ecore_small": case_budget_ecore_small,
    "unwritable_dir": case_unwritable_dir,
    "quality_target": case_quality_target,
    "bad_quality_target": case_bad_quality_target,
    "bad_attempt_threads": case_bad_attempt_threads,
    "thin_interval": case_thin_interval,
    "drm_roundtrip": case_drm_roundtrip,
    "file_path_resolution": case_file_path_resolution,
}
for _k, (_spec, _files, _patterns) in BAD_FILES.items():
    CASES["bad_file_" + _k] = bad_file_case(_spec, _files, _patterns)
for _k in BAD_INPUTS:
    CASES["bad_" + _k] = bad_input_case(_k)
for _k in ("plane_count", "division_zero", "planes_out_of_order", "bounds_moved", "unknown_material"):
    CASES["drm_bad_" + _k] = drm_bad_case(_k)


def main():
    return run_cases(CASES, lambda cli, server, work: Case(cli, work))


if __name__ == "__main__":
    sys.exit(main())
