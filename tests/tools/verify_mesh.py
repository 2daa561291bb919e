#!/usr/bin/python3
"""Independent verification of hexmesh output files.

    verify_mesh.py MESH... [--model MODEL.json] [--stats-json STATS.json] [--drm DRM.json]
                   [--min-sj 0.3] [--no-refine-far D] [--fit-spec SPEC.json] [--bubble-slack F]
                   [--no-gmsh] [--quiet]

Reads each mesh (.msh, .vtu, .inp) with meshio -- and a .msh with Gmsh's own reader too --
and checks it with numpy code written from the definitions, not from hexmesh's C++:

  * every cell is an 8-node hexahedron (a .msh may also carry 4-node boundary quads);
  * conformity: every quad face (sorted node tuple) is shared by at most 2 hexes, and every
    face used once lies on the domain box (MODEL's domain.box, else the points' bounding
    box); no unused or duplicate nodes;
  * Verdict's hex scaled Jacobian > 0 everywhere and its minimum >= --min-sj;
  * .msh / .inp boundary: every boundary quad / element-face surface entry is a hex face,
    every domain-box face is tagged exactly once, every face between two materials is
    tagged exactly once;
  * with --stats-json: node / hex / boundary-quad / inner-node counts, eps_t, eps_g, the
    scaled Jacobian min / mean / histogram and per-material hex counts and volumes
    (exact trilinear volume: 2x2x2 Gauss of det J), 1e-9 relative for counts and volumes,
    1e-6 for the qualities;
  * with --model: the exact volume of every material from the model (axis-aligned bodies,
    later bodies override earlier ones; exact rasterization on all body-face planes), 1e-9
    relative; the bubbles (every hex whose centroid is within a bubble's radius has all
    edges <= its size; body-vertex bubbles too);
  * with --drm (a DRM JSON as `hexmesh recognize` writes and `hexmesh mesh --drm` reads):
    each hex lies inside one DRM block and has that block's material, and the material
    volumes are those of the DRM blocks (instead of the model's bodies);
  * with --no-refine-far D: a hex whose centroid is farther than D from every bubble and
    every body vertex is refined at most one level: max edge >= base edge / 3.0001, the base
    edge being (interval length / divisions) of the DRM interval holding the centroid,
    smallest over the three axes (divisions = ceil(length / baseSize) without --drm).
  * with --fit-spec SPEC.json (meshes fitted to curved or slanted bodies; see "fitted
    geometry" below for the format): every interface node (shared by hexes of two
    materials) lies within maxDistanceRelative (1 %) of its local size (mean incident hex
    edge length) from the true surfaces (analytic: box, prism with bulge arcs, cylinder,
    sphere, plane; or an STL's triangles), every listed material volume is within
    maxVolumeError (0.5 %) of its exact value, and with --stats-json the report's `fit`
    block (max_distance_relative, volumes[]) agrees with that recomputation.

A model with bodies other than boxes and rectilinear prisms (bulge arcs, slanted edges,
cylinders, surfaces, files) is "fitted": its exact volumes and DRM planes are not derived
here (give --fit-spec), the far-refinement check is skipped, vertex bubbles are checked at
the box and prism vertices only, and bubble sizes may be exceeded: by --bubble-slack
(1.5, i.e. edges up to 2.5 x the size) in the hexes within three layers of a material
interface (whose nodes fitting moves: projection, padding and pillows), by at most 1.0
elsewhere (smoothing and improvement).

Several meshes of one run are also compared with each other. Exits 0 when every check
passes, 1 with a list of failures otherwise, 2 on bad usage or unreadable files.
"""

import argparse
import json
import math
import os
import re
import sys
import time

import numpy as np

# Canonical hexahedron numbering (Gmsh's and VTK's, and Abaqus C3D8's): corners 0-3 on the
# bottom counter-clockwise seen from +z, 4-7 above them.
CORNER_REF = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                       [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=float)
# Gmsh's edge table for the hexahedron.
HEX_EDGES = np.array([[0, 1], [0, 3], [0, 4], [1, 2], [1, 5], [2, 3],
                      [2, 6], [3, 7], [4, 5], [4, 7], [5, 6], [6, 7]])
# The six faces as corner cycles (-x, +x, -y, +y, -z, +z).
HEX_FACES = np.array([[0, 4, 7, 3], [1, 2, 6, 5], [0, 1, 5, 4],
                      [2, 3, 7, 6], [0, 3, 2, 1], [4, 5, 6, 7]])
# Verdict's corner frames: the three edge neighbours of each corner, right-handed.
CORNER_FRAMES = np.array([[1, 3, 4], [2, 0, 5], [3, 1, 6], [0, 2, 7],
                          [7, 5, 0], [4, 6, 1], [5, 7, 2], [6, 4, 3]])
# Abaqus C3D8 faces S1..S6, 1-based node numbers as in the Abaqus manual.
ABAQUS_FACES = np.array([[1, 2, 3, 4], [5, 8, 7, 6], [1, 5, 6, 2],
                         [2, 6, 7, 3], [3, 7, 8, 4], [4, 8, 5, 1]]) - 1

REL_COUNT_VOLUME = 1e-9
ABS_QUALITY = 1e-6


class Failures:
    def __init__(self):
        self.items = []

    def add(self, where, message):
        self.items.append(f"{where}: {message}")

    def check(self, ok, where, message):
        if not ok:
            self.add(where, message)
        return ok


def close(a, b, rel):
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)


# ----------------------------------------------------------------------------- model

def get(obj, *names, default=None):
    """obj[name] for the first of `names` present (protobuf JSON accepts both spellings)."""
    for n in names:
        if isinstance(obj, dict) and n in obj:
            return obj[n]
    return default


def field(obj, name, default=None):
    """obj[name] or its camelCase spelling (protobuf JSON accepts both), else default."""
    return get(obj, name, re.sub(r"_(\w)", lambda m: m.group(1).upper(), name), default=default)


def num(v, default=0.0):
    return default if v is None else float(v)


def point(p):
    p = p or {}
    return np.array([num(p.get("x")), num(p.get("y")), num(p.get("z"))])


AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
# (u, v) plane axes per prism axis: (x, y) for Z, (y, z) for X, (z, x) for Y.
UV_AXES = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


class Model:
    def __init__(self, data):
        dom = data.get("domain", {})
        box = dom.get("box", {})
        self.lo = point(box.get("min"))
        self.hi = point(box.get("max"))
        self.domain_material = int(dom.get("material", 0))
        self.domain_name = dom.get("name", "")
        self.bodies = []
        self.rectilinear = True  # boxes and axis-parallel straight prisms only
        for b in data.get("bodies", []):
            body = {"name": b.get("name", ""), "material": int(b.get("material", 0))}
            if "box" in b:
                body["kind"] = "box"
                body["lo"] = point(b["box"].get("min"))
                body["hi"] = point(b["box"].get("max"))
            elif "prism" in b:
                p = b["prism"]
                body["kind"] = "prism"
                body["axis"] = AXIS_INDEX[p["axis"]]
                body["low"] = num(p.get("low"))
                body["high"] = num(p.get("high"))
                body["outline"] = np.array([[num(q.get("u")), num(q.get("v"))]
                                            for q in p.get("outline", [])])
            elif "cylinder" in b or "surface" in b or "file" in b:
                body["kind"] = next(k for k in ("cylinder", "surface", "file") if k in b)
                self.rectilinear = False
            else:
                raise ValueError(f"body {body['name']!r} has no shape")
            if body["kind"] == "prism":
                pts = list(b["prism"].get("outline", []))
                bulged = any(num(q.get("bulge")) != 0 for q in pts)
                o = body["outline"]
                slanted = any(o[i][0] != o[(i + 1) % len(o)][0] and o[i][1] != o[(i + 1) % len(o)][1]
                              for i in range(len(o)))
                if bulged or slanted:
                    self.rectilinear = False
            self.bodies.append(body)
        den = data.get("density", {})
        self.base_size = num(get(den, "baseSize", "base_size"))
        self.bubbles = []
        for bb in den.get("bubbles", []):
            self.bubbles.append((point(bb.get("center")), num(bb.get("radius")), num(bb.get("size"))))
        vb = get(den, "vertexBubbles", "vertex_bubbles", default={}) or {}
        self.vertex_radius = num(vb.get("radius"))
        self.vertex_size = num(vb.get("size"))

    def names(self):
        """material id -> name (the domain's, then the first body of that material)."""
        out = {self.domain_material: self.domain_name}
        for b in self.bodies:
            out.setdefault(b["material"], b["name"])
        return out

    def body_vertices(self):
        verts = []
        for b in self.bodies:
            if b["kind"] not in ("box", "prism"):
                continue  # cylinders, surfaces, files: no outline vertices here
            if b["kind"] == "box":
                for r in CORNER_REF:
                    verts.append(b["lo"] + r * (b["hi"] - b["lo"]))
            else:
                a = b["axis"]
                ua, va = UV_AXES[a]
                for u, v in b["outline"]:
                    for w in (b["low"], b["high"]):
                        p = np.zeros(3)
                        p[a], p[ua], p[va] = w, u, v
                        verts.append(p)
        return np.array(verts).reshape(-1, 3)

    def all_bubbles(self):
        out = list(self.bubbles)
        if self.vertex_radius > 0:
            for v in self.body_vertices():
                out.append((v, self.vertex_radius, self.vertex_size))
        return out

    def planes(self):
        """Per axis, the sorted distinct body-face coordinates inside the domain."""
        coords = [[self.lo[a], self.hi[a]] for a in range(3)]
        for b in self.bodies:
            if b["kind"] == "box":
                for a in range(3):
                    coords[a] += [b["lo"][a], b["hi"][a]]
            else:
                a = b["axis"]
                ua, va = UV_AXES[a]
                coords[a] += [b["low"], b["high"]]
                coords[ua] += list(b["outline"][:, 0])
                coords[va] += list(b["outline"][:, 1])
        out = []
        for a in range(3):
            c = np.unique(np.array(coords[a], dtype=float))
            out.append(c[(c >= self.lo[a]) & (c <= self.hi[a])])
        return out

    def block_materials(self, planes):
        """Material of every block of the plane grid (override rule), shape (nx, ny, nz)."""
        centres = [0.5 * (p[1:] + p[:-1]) for p in planes]
        mat = np.full([len(c) for c in centres], self.domain_material, dtype=np.int64)
        for b in self.bodies:
            if b["kind"] == "box":
                m = [(centres[a] > b["lo"][a]) & (centres[a] < b["hi"][a]) for a in range(3)]
                mask = m[0][:, None, None] & m[1][None, :, None] & m[2][None, None, :]
            else:
                a = b["axis"]
                ua, va = UV_AXES[a]
                along = (centres[a] > b["low"]) & (centres[a] < b["high"])
                inside = point_in_polygon(centres[ua], centres[va], b["outline"])  # (nu, nv)
                if ua > va:
                    inside = inside.T
                inside = np.expand_dims(inside, a)
                shape = [1, 1, 1]
                shape[a] = len(along)
                mask = inside & along.reshape(shape)
            mat[np.broadcast_to(mask, mat.shape)] = b["material"]
        return mat


def point_in_polygon(us, vs, outline):
    """Even-odd rule for every (u, v) of the grid us x vs; no point lies on an edge."""
    pu = us[:, None]
    pv = vs[None, :]
    inside = np.zeros((len(us), len(vs)), dtype=bool)
    n = len(outline)
    for i in range(n):
        u1, v1 = outline[i]
        u2, v2 = outline[(i + 1) % n]
        if v1 == v2:
            continue
        crosses = (v1 > pv) != (v2 > pv)
        u_at = u1 + (u2 - u1) * (pv - v1) / (v2 - v1)
        inside ^= crosses & (pu < u_at)
    return inside


def block_volumes(planes, mat):
    w = [np.diff(p) for p in planes]
    vol = w[0][:, None, None] * w[1][None, :, None] * w[2][None, None, :]
    out = {}
    for m in np.unique(mat):
        out[int(m)] = float(vol[mat == m].sum())
    return out


class Drm:
    def __init__(self, data):
        axes = data["axes"]
        self.planes = [np.array([float(x) for x in ax.get("planes", [])]) for ax in axes]
        self.divisions = [np.array([int(x) for x in ax.get("divisions", [])]) for ax in axes]
        nx, ny, nz = (len(p) - 1 for p in self.planes)
        bm = np.array(get(data, "blockMaterial", "block_material", default=[]), dtype=np.int64)
        # x fastest: index = i + nx * (j + ny * k)
        self.mat = bm.reshape(nz, ny, nx).transpose(2, 1, 0)


# ----------------------------------------------------------------------------- reading

class MeshData:
    """A mesh as read from one file: points, hexes (H, 8), hex materials and names."""

    def __init__(self, path):
        self.path = path
        self.points = None
        self.hexes = None
        self.material = None
        self.material_names = {}     # material -> name, as the file names it
        self.quads = None            # (Q, 4) boundary quads (.msh) or surface faces (.inp)
        self.quad_tag = None
        self.tag_names = {}          # tag -> name
        self.file_sj = None          # .vtu scaled_jacobian cell data
        self.face_based = False      # .inp: quads are (hex, face) based


def read_mesh(path, fails, material_of_name):
    import contextlib
    import io
    import meshio
    with contextlib.redirect_stdout(io.StringIO()):  # meshio's .msh reader prints a blank line
        mesh = meshio.read(path)
    d = MeshData(path)
    d.points = np.asarray(mesh.points, dtype=float)
    if d.points.ndim != 2 or d.points.shape[1] != 3:
        fails.add(path, f"points have shape {d.points.shape}, not (N, 3)")
    ext = os.path.splitext(path)[1].lower()
    hex_blocks, quad_blocks = [], []
    for i, block in enumerate(mesh.cells):
        if block.type == "hexahedron":
            hex_blocks.append(i)
        elif block.type == "quad" and ext == ".msh":
            quad_blocks.append(i)
        else:
            fails.add(path, f"cell block {i} has {len(block.data)} cells of type {block.type!r}; "
                            "only 8-node hexahedra (and .msh boundary quads) are allowed")
    if not hex_blocks:
        fails.add(path, "no hexahedra")
        d.hexes = np.zeros((0, 8), dtype=np.int64)
    else:
        d.hexes = np.concatenate([np.asarray(mesh.cells[i].data, dtype=np.int64) for i in hex_blocks])

    if ext == ".msh":
        phys = mesh.cell_data.get("gmsh:physical")
        if phys is None:
            fails.add(path, "no physical tags")
            d.material = np.zeros(len(d.hexes), dtype=np.int64)
        else:
            d.material = np.concatenate([np.asarray(phys[i], dtype=np.int64) for i in hex_blocks]) \
                if hex_blocks else np.zeros(0, dtype=np.int64)
            if quad_blocks:
                d.quads = np.concatenate([np.asarray(mesh.cells[i].data, dtype=np.int64) for i in quad_blocks])
                d.quad_tag = np.concatenate([np.asarray(phys[i], dtype=np.int64) for i in quad_blocks])
            else:
                d.quads = np.zeros((0, 4), dtype=np.int64)
                d.quad_tag = np.zeros(0, dtype=np.int64)
        for name, (tag, dim) in mesh.field_data.items():
            if dim == 3:
                d.material_names[int(tag)] = name
            elif dim == 2:
                d.tag_names[int(tag)] = name
    elif ext == ".vtu":
        if "material" not in mesh.cell_data:
            fails.add(path, "no 'material' cell data")
            d.material = np.zeros(len(d.hexes), dtype=np.int64)
        else:
            d.material = np.concatenate([np.asarray(mesh.cell_data["material"][i], dtype=np.int64)
                                         for i in hex_blocks])
        if "scaled_jacobian" not in mesh.cell_data:
            fails.add(path, "no 'scaled_jacobian' cell data")
        else:
            d.file_sj = np.concatenate([np.asarray(mesh.cell_data["scaled_jacobian"][i], dtype=float)
                                        for i in hex_blocks])
    elif ext == ".inp":
        read_inp_sets(path, mesh, hex_blocks, d, fails, material_of_name)
    else:
        raise ValueError(f"{path}: unknown mesh extension")
    return d


def abaqus_name(name):
    """The Abaqus label rule of hexmesh's writer: [A-Za-z0-9_] kept, else '_'; 'N_' before
    a name that does not start with a letter; at most 80 characters."""
    out = "".join(c if (c.isascii() and c.isalnum()) else "_" for c in name)
    if not out or not out[0].isalpha():
        out = "N_" + out
    return out[:80]


def read_inp_sets(path, mesh, hex_blocks, d, fails, material_of_name):
    # Element sets -> materials (by name), cells of the hex blocks in file order.
    n = len(d.hexes)
    offsets = np.cumsum([0] + [len(mesh.cells[i].data) for i in hex_blocks])
    d.material = np.full(n, -1, dtype=np.int64)
    label_to_material = {}
    for name, m in material_of_name.items():
        label_to_material.setdefault(abaqus_name(name).lower(), m)
    next_synthetic = -2
    for set_name, per_block in mesh.cell_sets.items():
        m = label_to_material.get(set_name.lower())
        if m is None:
            base = re.sub(r"_(\d+)$", "", set_name)
            if base != set_name and base.lower() in label_to_material:
                m = int(set_name.rsplit("_", 1)[1])
        if m is None:
            if material_of_name:
                fails.add(path, f"ELSET {set_name!r} matches no material name of the model/stats")
            m = next_synthetic
            next_synthetic -= 1
        d.material_names[m] = set_name
        for k, bi in enumerate(hex_blocks):
            ids = np.asarray(per_block[bi], dtype=np.int64) if bi < len(per_block) else np.zeros(0, np.int64)
            idx = ids + offsets[k]
            if np.any(d.material[idx] != -1):
                fails.add(path, f"ELSET {set_name!r} overlaps another element set")
            d.material[idx] = m
    missing = int(np.count_nonzero(d.material == -1))
    fails.check(missing == 0, path, f"{missing} elements are in no ELSET")

    # Element-face surfaces, which meshio does not read: parse them here.
    faces, tags, names = [], [], {}
    current = None
    elem_index = None
    with open(path) as f:
        for line in f:
            if line.startswith("**"):
                continue
            if line.startswith("*"):
                current = None
                kw = line.upper()
                if kw.startswith("*SURFACE"):
                    params = dict((p.split("=", 1) + [""])[:2] for p in
                                  (q.strip() for q in line.strip().split(",")[1:]))
                    params = {k.upper(): v for k, v in params.items()}
                    if params.get("TYPE", "ELEMENT").upper() != "ELEMENT":
                        fails.add(path, f"surface {line.strip()!r} is not element based")
                        continue
                    current = len(names) + 1
                    names[current] = params.get("NAME", f"surface{current}")
                continue
            if current is not None and line.strip():
                e, s = (x.strip() for x in line.split(","))
                faces.append((int(e), int(s.upper().lstrip("S"))))
                tags.append(current)
    if faces:
        if elem_index is None:
            # meshio keeps the file's element order: element number -> row.
            elem_numbers = read_inp_element_numbers(path)
            elem_index = {num_: i for i, num_ in enumerate(elem_numbers)}
        fa = np.array(faces, dtype=np.int64)
        rows = np.array([elem_index.get(e, -1) for e in fa[:, 0]], dtype=np.int64)
        bad = (rows < 0) | (fa[:, 1] < 1) | (fa[:, 1] > 6)
        if np.any(bad):
            fails.add(path, f"{int(bad.sum())} surface entries name unknown elements or faces")
        rows, fa, tag_arr = rows[~bad], fa[~bad], np.array(tags, dtype=np.int64)[~bad]
        d.quads = d.hexes[rows[:, None], ABAQUS_FACES[fa[:, 1] - 1]]
        d.quad_tag = tag_arr
        d.quad_owner = rows
    else:
        d.quads = np.zeros((0, 4), dtype=np.int64)
        d.quad_tag = np.zeros(0, dtype=np.int64)
        d.quad_owner = np.zeros(0, dtype=np.int64)
    d.tag_names = names
    d.face_based = True


def read_inp_element_numbers(path):
    numbers = []
    in_elements = False
    with open(path) as f:
        for line in f:
            if line.startswith("*"):
                in_elements = line.upper().startswith("*ELEMENT") and not line.startswith("**")
                continue
            if in_elements and line.strip():
                numbers.append(int(line.split(",", 1)[0]))
    return numbers


# ----------------------------------------------------------------------------- geometry

class HexGeometry:
    """Corner coordinates of every hex as three (8, H) arrays (one contiguous row per
    corner), and per-hex figures computed with plain elementwise numpy arithmetic."""

    def __init__(self, points, hexes):
        ht = np.ascontiguousarray(hexes.T)
        self.X = points[:, 0][ht]
        self.Y = points[:, 1][ht]
        self.Z = points[:, 2][ht]
        self.count = hexes.shape[0]

    def centroids(self):
        return np.stack([self.X.mean(axis=0), self.Y.mean(axis=0), self.Z.mean(axis=0)], axis=1)

    def volumes(self):
        """Exact volume of each trilinear hex: 2x2x2 Gauss points of det J on [0,1]^3."""
        g = np.array([0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0)])
        vol = np.zeros(self.count)
        for gx in g:
            for gy in g:
                for gz in g:
                    xi = np.array([gx, gy, gz])
                    # N_c = prod_a (r_ca xi_a + (1 - r_ca)(1 - xi_a)); dN_c / dxi_a:
                    f = CORNER_REF * xi + (1 - CORNER_REF) * (1 - xi)    # (8, 3)
                    dfa = 2 * CORNER_REF - 1
                    dN = np.stack([dfa[:, 0] * f[:, 1] * f[:, 2], f[:, 0] * dfa[:, 1] * f[:, 2],
                                   f[:, 0] * f[:, 1] * dfa[:, 2]])     # (3, 8)
                    # J[r][a] = d(x, y, z)_r / dxi_a
                    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = (dN @ self.X, dN @ self.Y, dN @ self.Z)
                    vol += (j00 * (j11 * j22 - j12 * j21) - j01 * (j10 * j22 - j12 * j20)
                            + j02 * (j10 * j21 - j11 * j20))
        return vol / 8.0

    def scaled_jacobians(self):
        """Verdict's hex scaled Jacobian: min over corners of det(normalized corner edges)."""
        sj = np.full(self.count, np.inf)
        for c in range(8):
            e = []
            ok = np.ones(self.count, dtype=bool)
            for k in CORNER_FRAMES[c]:
                dx = self.X[k] - self.X[c]
                dy = self.Y[k] - self.Y[c]
                dz = self.Z[k] - self.Z[c]
                n = np.sqrt(dx * dx + dy * dy + dz * dz)
                ok &= n > 0
                n = np.where(n > 0, n, 1.0)
                e.append((dx / n, dy / n, dz / n))
            (ax, ay, az), (bx, by, bz), (cx, cy, cz) = e
            det = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
            sj = np.minimum(sj, np.where(ok, det, 0.0))
        return sj

    def edge_lengths(self):
        """(12, H): the length of every hex edge."""
        out = np.empty((len(HEX_EDGES), self.count))
        for i, (a, b) in enumerate(HEX_EDGES):
            dx = self.X[b] - self.X[a]
            dy = self.Y[b] - self.Y[a]
            dz = self.Z[b] - self.Z[a]
            out[i] = np.sqrt(dx * dx + dy * dy + dz * dz)
        return out


def face_edge_indices():
    """For each face, the indices into HEX_EDGES of its four edges."""
    lookup = {tuple(sorted(e)): i for i, e in enumerate(HEX_EDGES.tolist())}
    return np.array([[lookup[tuple(sorted((f[i], f[(i + 1) % 4])))] for i in range(4)]
                     for f in HEX_FACES.tolist()])


def geometric_irregularity(edge_len):
    """g_i = 1 - (1/6) sum over faces of l_min / l_max of the face's four edges."""
    total = np.zeros(edge_len.shape[1])
    for fe in face_edge_indices():
        l = edge_len[fe]
        with np.errstate(invalid="ignore", divide="ignore"):
            total += l.min(axis=0) / l.max(axis=0)
    return 1.0 - total / 6.0


def sort4(a, b, c, d):
    """Sorting network for four columns (elementwise)."""
    a, b = np.minimum(a, b), np.maximum(a, b)
    c, d = np.minimum(c, d), np.maximum(c, d)
    a, c = np.minimum(a, c), np.maximum(a, c)
    b, d = np.minimum(b, d), np.maximum(b, d)
    b, c = np.minimum(b, c), np.maximum(b, c)
    return a, b, c, d


def face_keys(faces, n):
    """Two uint64 keys per face from its sorted node tuple."""
    f = faces.astype(np.uint64)
    a, b, c, d = sort4(f[:, 0], f[:, 1], f[:, 2], f[:, 3])
    n = np.uint64(n)
    return a * n + b, c * n + d


def group_faces(k1, k2):
    """Sort order and, per distinct key, the first position and the count."""
    order = np.lexsort((k2, k1))
    a, b = k1[order], k2[order]
    new = np.ones(len(a), dtype=bool)
    new[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
    starts = np.flatnonzero(new)
    counts = np.diff(np.append(starts, len(a)))
    return order, starts, counts


def on_box(pts, lo, hi, tol):
    """(N, 3) bool: coordinate a of point i equals lo[a] or hi[a] (within tol)."""
    return (np.abs(pts - lo) <= tol) | (np.abs(pts - hi) <= tol)


def histogram_bounds(sj, tol=1e-9):
    """Per bin: (certain count, count of values within tol of an edge that may fall in it)."""
    def bins(v):
        return np.clip(np.floor((v + 1.0) * 10.0).astype(np.int64), 0, 19)
    lo, hi = bins(sj - tol), bins(sj + tol)
    certain = np.bincount(lo[lo == hi], minlength=20)[:20]
    maybe = np.bincount(lo[lo != hi], minlength=20)[:20] + np.bincount(hi[lo != hi], minlength=20)[:20]
    return certain, maybe


def count_below(sj, t, tol=1e-9):
    return int(np.count_nonzero(sj < t - tol)), int(np.count_nonzero(sj < t + tol))


# ----------------------------------------------------------------------------- checks

class Verified:
    """Figures of one mesh, for the comparison between files."""

    def __init__(self):
        self.nodes = 0
        self.hexes = 0
        self.volume = {}
        self.counts = {}


def verify(d, args, model, stats, drm, fails, log):
    t0 = time.time()
    where = os.path.basename(d.path)
    out = Verified()
    P_all = d.points
    H = d.hexes
    N = len(P_all)
    out.nodes, out.hexes = N, len(H)
    if len(H) == 0:
        fails.add(where, "the mesh has no hexes")
        return out
    if H.min() < 0 or H.max() >= N:
        fails.add(where, "hex node index out of range")
        return out
    # Nodes: all used, none duplicated.
    used = np.zeros(N, dtype=bool)
    used[H.ravel()] = True
    fails.check(used.all(), where, f"{int((~used).sum())} nodes are used by no hex")
    po = np.lexsort((P_all[:, 2], P_all[:, 1], P_all[:, 0]))
    ps = P_all[po]
    dup = int(np.count_nonzero(np.all(ps[1:] == ps[:-1], axis=1)))
    fails.check(dup == 0, where, f"{dup} duplicate node positions (unmerged nodes)")
    rows_distinct = np.sort(H, axis=1)
    degenerate = np.any(rows_distinct[:, 1:] == rows_distinct[:, :-1], axis=1)
    fails.check(not degenerate.any(), where, f"{int(degenerate.sum())} hexes repeat a node")

    geo = HexGeometry(P_all, H)
    if model is not None:
        lo, hi = model.lo, model.hi
    else:
        lo, hi = P_all.min(axis=0), P_all.max(axis=0)
    scale = float(np.max(hi - lo))
    tol = 1e-12 * max(scale, 1.0)
    if model is not None:
        outside = np.any((P_all < lo - 1e-9 * scale) | (P_all > hi + 1e-9 * scale), axis=1)
        fails.check(not outside.any(), where, f"{int(outside.sum())} nodes lie outside the domain box")

    # Conformity: faces shared by <= 2 hexes, faces used once lie on the box.
    faces = H[:, HEX_FACES].reshape(-1, 4)
    k1, k2 = face_keys(faces, N)
    order, starts, counts = group_faces(k1, k2)
    over = counts > 2
    fails.check(not over.any(), where, f"{int(over.sum())} faces are shared by more than 2 hexes")
    nb_box = on_box(P_all, lo, hi, tol)
    once = order[starts[counts == 1]]             # face rows used once
    fnodes = faces[once]
    on_some_plane = np.zeros(len(once), dtype=bool)
    for a in range(3):
        c = P_all[fnodes, a]
        on_some_plane |= np.all(np.abs(c - lo[a]) <= tol, axis=1) | np.all(np.abs(c - hi[a]) <= tol, axis=1)
    bad = ~on_some_plane
    if bad.any():
        example = P_all[fnodes[np.flatnonzero(bad)[0]]].mean(axis=0)
        fails.add(where, f"{int(bad.sum())} faces used by one hex lie inside the domain "
                         f"(non-conforming or a hole), e.g. around {example.tolist()}")
    box_area = 2 * ((hi[0] - lo[0]) * (hi[1] - lo[1]) + (hi[1] - lo[1]) * (hi[2] - lo[2])
                    + (hi[2] - lo[2]) * (hi[0] - lo[0]))

    # Scaled Jacobian and volume.
    sj = geo.scaled_jacobians()
    vol = geo.volumes()
    nonpos = int(np.count_nonzero(sj <= 0))
    fails.check(nonpos == 0, where, f"{nonpos} hexes have a scaled Jacobian <= 0 (inverted or degenerate)")
    fails.check(sj.min() >= args.min_sj, where,
                f"min scaled Jacobian {sj.min():.6g} < threshold {args.min_sj}")
    fails.check(np.all(vol > 0), where, f"{int((vol <= 0).sum())} hexes have volume <= 0")
    if d.file_sj is not None:
        if len(d.file_sj) != len(H):
            fails.add(where, f"scaled_jacobian has {len(d.file_sj)} values for {len(H)} hexes")
        else:
            err = np.abs(d.file_sj - sj)
            fails.check(err.max() <= ABS_QUALITY, where,
                        f"file scaled_jacobian differs from the recomputed one by up to {err.max():.3g}")
    total_volume = float(vol.sum())
    if model is not None:
        box_volume = float(np.prod(hi - lo))
        fails.check(close(total_volume, box_volume, REL_COUNT_VOLUME), where,
                    f"total hex volume {total_volume!r} != domain box volume {box_volume!r}")

    # Per material.
    mats = np.unique(d.material)
    for m in mats:
        sel = d.material == m
        out.counts[int(m)] = int(sel.sum())
        out.volume[int(m)] = float(vol[sel].sum())

    # Boundary tags (.msh quads / .inp surfaces).
    if d.quads is not None:
        check_boundary(d, where, faces, order, starts, counts, P_all, lo, hi, tol, fails)

    # eps_t, eps_g.
    e0 = H[:, HEX_EDGES[:, 0]].ravel().astype(np.uint64)
    e1 = H[:, HEX_EDGES[:, 1]].ravel().astype(np.uint64)
    ekeys = np.unique(np.minimum(e0, e1) * np.uint64(N) + np.maximum(e0, e1))
    ea, eb = (ekeys // np.uint64(N)).astype(np.int64), (ekeys % np.uint64(N)).astype(np.int64)
    degree = np.bincount(ea, minlength=N) + np.bincount(eb, minlength=N)
    inner = ~np.any(nb_box, axis=1)
    n_inner = int(inner.sum())
    eps_t = float(np.abs(degree[inner] - 6).mean()) if n_inner else 0.0
    le = geo.edge_lengths()
    eps_g = float(geometric_irregularity(le).mean())
    max_edge = le.max(axis=0)
    centroid = geo.centroids()

    log(f"{where}: {N} nodes, {len(H)} hexes, "
        f"{0 if d.quads is None else len(d.quads)} boundary faces; sj min {sj.min():.4f} "
        f"mean {sj.mean():.4f}; eps_t {eps_t:.4f} eps_g {eps_g:.4f}; volume {total_volume:.6g}")
    for m in mats:
        log(f"  material {int(m)} {d.material_names.get(int(m), '?')!r}: "
            f"{out.counts[int(m)]} hexes, volume {out.volume[int(m)]:.10g}")

    if stats is not None:
        compare_stats(d, where, stats, N, len(H), n_inner, eps_t, eps_g, sj, out, fails)

    if drm is not None:
        check_drm(d, where, drm, geo, centroid, out, fails)
    elif model is not None and model.rectilinear:
        check_exact_volumes(d, where, model, out, fails)

    fit_spec = getattr(args, "fit", None)
    iface = has = None
    if fit_spec is not None or (model is not None and not model.rectilinear):
        iface, has = interface_nodes(H, d.material, N)
    if fit_spec is not None:
        check_fit(d, where, fit_spec, out, stats, fails, log, iface, has, (ea, eb))

    if model is not None:
        near = None
        if not model.rectilinear:
            # The hexes within three layers of the interface: the padding layer, the 3D
            # method's pillows around it, and the layer whose nodes those push (the README's
            # tilted cylinder with its first attempt: up to 2.37 x the bubble size in that third
            # layer, at most 1.80 beyond it).
            ring = iface.copy()
            for _ in range(NEAR_LAYERS):
                grown = np.zeros(N, dtype=bool)
                grown[H[ring[H].any(axis=1)].ravel()] = True
                ring = grown
            near = ring[H].any(axis=1)
        check_bubbles(where, model, centroid, max_edge, fails, getattr(args, "bubble_slack", None), near)
        if args.no_refine_far is not None and model.rectilinear:
            check_far(where, model, drm, args.no_refine_far, centroid, max_edge, fails)
    log(f"  checked in {time.time() - t0:.1f} s")
    return out


def check_boundary(d, where, faces, order, starts, counts, P_all, lo, hi, tol, fails):
    N = len(P_all)
    q = d.quads
    if len(q) and (q.min() < 0 or q.max() >= N):
        fails.add(where, "boundary quad node index out of range")
        return
    # Which hex faces the tagged quads are.
    qk1, qk2 = face_keys(q, N)
    k1, k2 = face_keys(faces, N)
    fkeys = np.stack([k1[order[starts]], k2[order[starts]]], axis=1)   # distinct faces, sorted
    qkeys = np.stack([qk1, qk2], axis=1)
    # Position of each quad key among the distinct face keys (lexicographic search).
    pos = lex_search(fkeys, qkeys)
    found = pos >= 0
    fails.check(found.all(), where, f"{int((~found).sum())} boundary quads are no hex face")
    hex_of_face = order[starts] // 6                        # first hex of each distinct face
    second = np.full(len(starts), -1, dtype=np.int64)
    two = counts == 2
    second[two] = order[starts[two] + 1] // 6
    mat_first = d.material[hex_of_face]
    mat_second = np.where(second >= 0, d.material[np.maximum(second, 0)], -1)
    is_interface = two & (mat_first != mat_second)
    is_boundary = counts == 1
    is_inner_same = two & (mat_first == mat_second)
    # Tag counts per distinct face.
    tagged = np.bincount(pos[found], minlength=len(starts))
    bad_boundary = is_boundary & (tagged != 1)
    bad_interface = is_interface & (tagged != 1)
    bad_inner = is_inner_same & (tagged != 0)
    fails.check(not bad_boundary.any(), where,
                f"{int(bad_boundary.sum())} domain-box faces are not tagged exactly once")
    fails.check(not bad_interface.any(), where,
                f"{int(bad_interface.sum())} faces between two materials are not tagged exactly once")
    fails.check(not bad_inner.any(), where,
                f"{int(bad_inner.sum())} faces inside one material are tagged")
    # A tag is all domain-side or all interface.
    qf = np.where(found, pos, 0)
    for t in np.unique(d.quad_tag):
        sel = (d.quad_tag == t) & found
        kinds = set()
        if np.any(is_boundary[qf[sel]]):
            kinds.add("domain side")
        if np.any(two[qf[sel]]):
            kinds.add("interface")
        fails.check(len(kinds) <= 1, where,
                    f"boundary tag {int(t)} {d.tag_names.get(int(t), '')!r} mixes {sorted(kinds)} faces")
        # A domain-side tag lies on a single side of the box.
        if kinds == {"domain side"}:
            pts = P_all[q[sel]]
            sides = []
            for a in range(3):
                for s, v in ((0, lo[a]), (1, hi[a])):
                    if np.all(np.abs(pts[:, :, a] - v) <= tol):
                        sides.append(2 * a + s)
            fails.check(len(sides) == 1, where,
                        f"boundary tag {int(t)} {d.tag_names.get(int(t), '')!r} is not on one box side")
        # Interface faces of an .inp surface belong to one material pair.
    if getattr(d, "face_based", False) and hasattr(d, "quad_owner"):
        # The owner of an interface entry: hex of the smaller material (material_a).
        sel = found & two[qf]
        if sel.any() and d.material.min() > 0:  # material ids known (not synthetic)
            f_idx = qf[sel]
            lower = np.minimum(mat_first[f_idx], mat_second[f_idx])
            fails.check(np.all(d.material[d.quad_owner[sel]] == lower), where,
                        "interface surface entries are not on the hex of the lower material id")


def lex_search(sorted_keys, queries):
    """Row index of each query (k1, k2) in the lexicographically sorted unique rows, or -1."""
    # Combine into a structured view for searchsorted.
    dt = np.dtype([("a", np.uint64), ("b", np.uint64)])
    s = np.ascontiguousarray(sorted_keys).view(dt).ravel()
    q = np.ascontiguousarray(queries).view(dt).ravel()
    pos = np.searchsorted(s, q)
    pos = np.minimum(pos, len(s) - 1)
    hit = (s[pos] == q)
    return np.where(hit, pos, -1)


def compare_stats(d, where, stats, N, Hn, n_inner, eps_t, eps_g, sj, out, fails):
    def st(*names, default=0):
        return get(stats, *names, default=default)

    fails.check(int(st("nodes")) == N, where, f"stats nodes {st('nodes')} != {N}")
    fails.check(int(st("hexes")) == Hn, where, f"stats hexes {st('hexes')} != {Hn}")
    if d.quads is not None and not d.face_based:
        bq = int(st("boundary_quads", "boundaryQuads"))
        fails.check(bq == len(d.quads), where, f"stats boundary_quads {bq} != {len(d.quads)}")
    if d.quads is not None and d.face_based:
        bq = int(st("boundary_quads", "boundaryQuads"))
        fails.check(bq == len(d.quads), where, f"stats boundary_quads {bq} != {len(d.quads)} surface entries")
    si = st("inner_nodes", "innerNodes", default=None)
    if si is not None or n_inner == 0:
        fails.check(int(si or 0) == n_inner, where, f"stats inner_nodes {si} != {n_inner}")
    for key, mine in (("eps_t", eps_t), ("eps_g", eps_g)):
        theirs = float(st(key, key.replace("_t", "T").replace("_g", "G")))
        fails.check(abs(theirs - mine) <= ABS_QUALITY, where, f"stats {key} {theirs!r} != recomputed {mine!r}")
    sjs = st("scaled_jacobian", "scaledJacobian", default={}) or {}
    for key, mine in (("min", float(sj.min())), ("mean", float(sj.mean()))):
        theirs = float(sjs.get(key, 0.0))
        fails.check(abs(theirs - mine) <= ABS_QUALITY, where,
                    f"stats scaled_jacobian.{key} {theirs!r} != recomputed {mine!r}")
    hist = [int(x) for x in sjs.get("histogram", [])]
    if len(hist) != 20:
        fails.add(where, f"stats scaled_jacobian.histogram has {len(hist)} bins, not 20")
    else:
        certain, maybe = histogram_bounds(sj)
        h = np.array(hist)
        ok = np.all(h >= certain) and np.all(h <= certain + maybe) and h.sum() == len(sj)
        fails.check(ok, where, f"stats scaled_jacobian.histogram {hist} != recomputed {certain.tolist()}")
    for key, t in (("below_0", 0.0), ("below_0_2", 0.2), ("below_0_5", 0.5)):
        theirs = int(field(sjs, key, 0))
        a, b = count_below(sj, t)
        fails.check(a <= theirs <= b, where, f"stats scaled_jacobian.{key} {theirs} != recomputed {a}")
    # The improvement stage's counts at its end: below its target, and below the polish's
    # target when it ran.
    im = st("improve", default={}) or {}
    if im:
        counts = [("hexes_below_target_after", "target_min_sj")]
        if field(im, "polished", False):
            counts.append(("hexes_below_polish_target_after", "polish_target"))
        for key, tkey in counts:
            t = float(field(im, tkey, 0.0))
            theirs = int(field(im, key, 0))
            a, b = count_below(sj, t)
            fails.check(a <= theirs <= b, where, f"stats improve.{key} {theirs} != recomputed {a} (below {t})")
    smats = st("materials", default=[]) or []
    seen = set()
    for sm in smats:
        m = int(sm.get("material", 0))
        seen.add(m)
        name = sm.get("name", "")
        hexes = int(sm.get("hexes", 0))
        volume = float(sm.get("volume", 0.0))
        mine_m = m
        if d.face_based:  # .inp: materials are known by ELSET name
            mine_m = next((k for k, v in d.material_names.items()
                           if k == m or v.lower() == abaqus_name(name).lower()), m)
        fails.check(out.counts.get(mine_m, 0) == hexes, where,
                    f"material {m} {name!r}: stats {hexes} hexes, file {out.counts.get(mine_m, 0)}")
        fails.check(close(out.volume.get(mine_m, 0.0), volume, REL_COUNT_VOLUME), where,
                    f"material {m} {name!r}: stats volume {volume!r}, file {out.volume.get(mine_m, 0.0)!r}")
        fname = d.material_names.get(mine_m)
        if fname is not None and getattr(d, "names_from_file", True):
            expected = abaqus_name(name) if d.face_based else name
            fails.check(fname.lower().startswith(expected.lower()), where,
                        f"material {m}: file names it {fname!r}, stats {name!r}")
    for m in out.counts:
        if not d.face_based:
            fails.check(m in seen, where, f"material {m} has hexes but is not in the stats")


def check_exact_volumes(d, where, model, out, fails):
    planes = model.planes()
    exact = block_volumes(planes, model.block_materials(planes))
    compare_volumes(d, where, exact, out, fails, "model")


def compare_volumes(d, where, exact, out, fails, source):
    names = d.material_names
    mesh_vol = dict(out.volume)
    if d.face_based:
        # Map ELSET-named materials: already mapped to ids when names matched.
        pass
    total = sum(exact.values())
    for m, v in exact.items():
        if v <= 0:
            continue
        mine = mesh_vol.get(m, 0.0)
        fails.check(abs(mine - v) <= REL_COUNT_VOLUME * max(v, 1e-6 * total), where,
                    f"material {m} {names.get(m, '')!r}: volume {mine!r} != exact {v!r} ({source}), "
                    f"relative error {abs(mine - v) / v:.3g}")
    for m, v in mesh_vol.items():
        fails.check(exact.get(m, 0.0) > 0, where,
                    f"material {m} {names.get(m, '')!r} has hexes (volume {v!r}) but no volume in the {source}")


def check_drm(d, where, drm, geo, centroid, out, fails):
    planes = drm.planes
    idx = []
    for a in range(3):
        p = planes[a]
        i = np.searchsorted(p, centroid[:, a]) - 1
        bad = (i < 0) | (i >= len(p) - 1)
        if bad.any():
            fails.add(where, f"{int(bad.sum())} hex centroids lie outside the DRM planes on axis {'xyz'[a]}")
        i = np.clip(i, 0, len(p) - 2)
        lo, hi = p[i], p[i + 1]
        span = p[-1] - p[0]
        tol = 1e-9 * span
        C = (geo.X, geo.Y, geo.Z)[a]
        inside = np.all((C >= lo[None, :] - tol) & (C <= hi[None, :] + tol), axis=0)
        fails.check(inside.all(), where,
                    f"{int((~inside).sum())} hexes cross a DRM plane on axis {'xyz'[a]}")
        idx.append(i)
    block_mat = drm.mat[idx[0], idx[1], idx[2]]
    wrong = block_mat != d.material
    if d.face_based:
        wrong = np.zeros(len(wrong), dtype=bool)  # ELSET materials are names: compare volumes only
    fails.check(not wrong.any(), where, f"{int(wrong.sum())} hexes do not have their DRM block's material")
    compare_volumes(d, where, block_volumes(planes, drm.mat), out, fails, "DRM")


# Fitted meshes away from the material interfaces: the padding sheets of extruded solids run
# on 1.5 to 2.5 layers beyond the caps (air on both sides) and their copies are set off by
# 0.35 of the local size, so hexes there may reach about 1.7 x the bubble size.
FAR_BUBBLE_SLACK = 1.0
# Fitted meshes: "near" the interface is this many node rings out from the interface nodes
# (hexes with a node there), three hex layers (check_bubbles).
NEAR_LAYERS = 2


def check_bubbles(where, model, centroid, max_edge, fails, slack=None, near=None):
    """Bubble sizes honoured: max edge <= size (1e-9 relative). Fitted meshes (near given):
    <= size * (1 + slack) for the hexes marked `near` (within three hex layers of a material
    interface, whose nodes projection, padding and pillows move), <= size * (1 + min(slack, 1.0)) for
    the others (padding sheets beyond the caps, smoothing and quality improvement move nodes
    there too)."""
    slack = 1e-9 if slack is None else slack
    factor = np.full(len(max_edge), 1 + 1e-9)
    if near is not None:
        factor[:] = 1 + min(slack, FAR_BUBBLE_SLACK)  # smoothing and improvement move these
        factor[near] = 1 + slack
    for center, radius, size in model.bubbles:
        d2 = np.sum((centroid - center) ** 2, axis=1)
        sel = d2 < (radius * (1 - 1e-12)) ** 2
        big = sel & (max_edge > size * factor)
        fails.check(not big.any(), where,
                    f"bubble at {center.tolist()} r={radius} size={size}: {int(big.sum())} of "
                    f"{int(sel.sum())} hexes inside have an edge longer than the size "
                    f"(up to {max_edge[big].max() if big.any() else 0:.6g})")
    if model.vertex_radius > 0:
        r2 = (model.vertex_radius * (1 - 1e-12)) ** 2
        bad_vertices = []
        verts = model.body_vertices()
        candidates = max_edge > model.vertex_size * factor
        C = centroid[candidates]
        for v in verts:
            if len(C) == 0:
                break
            if np.any(np.sum((C - v) ** 2, axis=1) < r2):
                bad_vertices.append(v.tolist())
        fails.check(not bad_vertices, where,
                    f"vertex bubbles (r={model.vertex_radius}, size={model.vertex_size}) not honoured at "
                    f"{len(bad_vertices)} body vertices, e.g. {bad_vertices[:3]}")


def check_far(where, model, drm, D, centroid, max_edge, fails):
    far = np.ones(len(centroid), dtype=bool)
    for center, radius, _ in model.bubbles:
        far &= np.linalg.norm(centroid - center, axis=1) - radius > D
    for v in model.body_vertices():
        r = model.vertex_radius if model.vertex_radius > 0 else 0.0
        far &= np.linalg.norm(centroid - v, axis=1) - r > D
    if drm is not None:
        planes, divisions = drm.planes, drm.divisions
    else:
        planes = model.planes()
        divisions = [np.maximum(1, np.ceil(np.diff(p) / model.base_size - 1e-12)).astype(np.int64)
                     for p in planes]
    # A level-1 hex has edges base_a / 3 along each axis a; a transition hex between
    # levels 1 and 2 keeps at least one such edge. So max edge >= min_a base_a / 3.
    base = np.full(len(centroid), np.inf)
    for a in range(3):
        p = planes[a]
        i = np.clip(np.searchsorted(p, centroid[:, a]) - 1, 0, len(p) - 2)
        base = np.minimum(base, np.diff(p)[i] / divisions[a][i])
    small = far & (max_edge < base / 3.0001)
    if small.any():
        i = np.flatnonzero(small)[0]
        fails.add(where, f"{int(small.sum())} of {int(far.sum())} hexes farther than {D} from every "
                         f"bubble and body vertex are refined more than one level (max edge < base "
                         f"edge / 3), e.g. centroid {centroid[i].tolist()}: max edge {max_edge[i]:.6g}, "
                         f"base edge {base[i]:.6g}")


# ----------------------------------------------------------------------------- fitted geometry
#
# Checks of meshes fitted to curved or slanted bodies (--fit-spec SPEC.json): the distance
# of every interface node (a node shared by hexes of two different materials) from the
# true surfaces, relative to the node's local size (the mean length of its incident hex
# edges), and every material's volume against its exact value. The surfaces are analytic
# (written here from their definitions) or a triangle surface read from an STL file:
#
#   {"surfaces": [
#      {"kind": "box", "min": {x,y,z}, "max": {x,y,z}},
#      {"kind": "prism", "axis": "Z", "low": 49, "high": 149,
#       "outline": [{"u": .., "v": .., "bulge": ..}, ...]},      # bulge arcs as in the model
#      {"kind": "cylinder", "base": {x,y,z}, "axis": {x,y,z}, "radius": r},
#      {"kind": "sphere", "center": {x,y,z}, "radius": r},
#      {"kind": "plane", "point": {x,y,z}, "normal": {x,y,z}},
#      {"kind": "stl", "path": "sphere.stl", "scale": 1}],        # path relative to the spec
#    "fromModel": true,            # also every box / prism / cylinder body of --model
#    "volumes": {"2": 1420668.0},  # exact volume per material id
#    "maxVolumeError": 0.005, "maxDistanceRelative": 0.01,
#    "statsExactTolerance": 1e-6,  # fit.volumes[].exact_volume vs "volumes" (relative)
#    "statsDistanceTolerance": 0.002}  # |fit.max_distance_relative - recomputed| (absolute)
#
# Each surface may carry "materials": [a, b]: it is then measured only for the nodes that
# touch hexes of all those materials (a node touching none of the listed surfaces' material
# sets is measured against all surfaces). A solid's surface is its whole boundary: a prism's
# or cylinder's side and both caps, with the distance to the nearest of them.

def bulge_arc(p0, p1, b):
    """Centre, radius, start angle and signed sweep of the DXF bulge arc from p0 to p1."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    d = p1 - p0
    c = math.hypot(d[0], d[1])
    theta = 4.0 * math.atan(b)                     # included angle, > 0 counter-clockwise
    left = np.array([-d[1], d[0]]) / c
    centre = 0.5 * (p0 + p1) + left * (c / 2.0) * (1.0 - b * b) / (2.0 * b)
    radius = c * (1.0 + b * b) / (4.0 * abs(b))
    start = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    return centre, radius, start, theta


def outline_area(outline, bulges):
    """Area enclosed by an outline with bulge arcs (chord polygon plus the arc segments)."""
    n = len(outline)
    area = 0.0
    for i in range(n):
        (u0, v0), (u1, v1) = outline[i], outline[(i + 1) % n]
        area += 0.5 * (u0 * v1 - u1 * v0)
        b = bulges[i]
        if b != 0.0:
            _, r, _, theta = bulge_arc(outline[i], outline[(i + 1) % n], b)
            # the circular segment between chord and arc, on the arc's side (signed with theta)
            area += 0.5 * r * r * (theta - math.sin(theta))
    return abs(area)


def _segment_distance(P, a, b):
    """Distance of every row of P (N, k) from the segment a-b."""
    ab = b - a
    L2 = float(ab @ ab)
    t = np.clip(((P - a) @ ab) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(P))
    return np.linalg.norm(P - (a + t[:, None] * ab), axis=1)


def outline_signed_distance(uv, outline, bulges):
    """Signed distance of every (u, v) row from an outline with arcs: < 0 inside. Inside is
    even-odd along +u rays against the true edges (arcs split where v turns, so that every
    piece is v-monotone and the half-open crossing rule holds at every joint)."""
    n = len(outline)
    dist = np.full(len(uv), np.inf)
    inside = np.zeros(len(uv), dtype=bool)
    pu, pv = uv[:, 0], uv[:, 1]

    def cross_straight(a, b):
        nonlocal inside
        (u1, v1), (u2, v2) = a, b
        if v1 == v2:
            return
        crosses = (v1 > pv) != (v2 > pv)
        u_at = u1 + (u2 - u1) * (pv - v1) / (v2 - v1)
        inside ^= crosses & (pu < u_at)

    for i in range(n):
        p0, p1 = np.asarray(outline[i], float), np.asarray(outline[(i + 1) % n], float)
        b = bulges[i]
        if b == 0.0:
            dist = np.minimum(dist, _segment_distance(uv, p0, p1))
            cross_straight(p0, p1)
            continue
        centre, r, start, theta = bulge_arc(p0, p1, b)
        rel = uv - centre
        rad = np.hypot(rel[:, 0], rel[:, 1])
        ang = np.arctan2(rel[:, 1], rel[:, 0]) - start
        # angle from the start along the arc's direction, in [0, 2 pi)
        ang = np.mod(ang if theta > 0 else -ang, 2 * math.pi)
        on_span = ang <= abs(theta)
        d_arc = np.where(on_span, np.abs(rad - r),
                         np.minimum(np.linalg.norm(uv - p0, axis=1), np.linalg.norm(uv - p1, axis=1)))
        dist = np.minimum(dist, d_arc)
        # v-monotone pieces: split at the circle's top and bottom (angles pi/2 + k pi)
        sgn = 1.0 if theta > 0 else -1.0
        cuts = [0.0]
        k0 = math.ceil((sgn * start - math.pi / 2) / math.pi - 1e-15)
        while True:
            phi = (math.pi / 2 + k0 * math.pi) * sgn  # an extremum, as an absolute angle
            t = (phi - start) * sgn                   # how far along the arc
            if t >= abs(theta):
                break
            if t > 1e-12:
                cuts.append(t)
            k0 += 1
        cuts.append(abs(theta))
        pts = [p0]
        for t in cuts[1:-1]:
            a = start + sgn * t
            pts.append(np.array([centre[0] + r * math.cos(a), centre[1] + r * math.sin(a)]))
            pts[-1][1] = centre[1] + (r if math.sin(a) > 0 else -r)  # exactly the top / bottom
        pts.append(p1)
        for j in range(len(pts) - 1):
            a, bb = pts[j], pts[j + 1]
            if a[1] == bb[1]:
                continue
            mid = start + sgn * 0.5 * (cuts[j] + cuts[j + 1])
            side = 1.0 if math.cos(mid) > 0 else -1.0
            crosses = (a[1] > pv) != (bb[1] > pv)
            u_at = centre[0] + side * np.sqrt(np.maximum(r * r - (pv - centre[1]) ** 2, 0.0))
            inside ^= crosses & (pu < u_at)
    return np.where(inside, -dist, dist)


def _extrusion_distance(s, w):
    """Distance from the boundary of {s <= 0} x {w <= 0} given the signed distances s (in
    the section) and w (along the extrusion)."""
    out = np.hypot(np.maximum(s, 0.0), np.maximum(w, 0.0))
    inn = np.minimum(-s, -w)
    return np.where((s <= 0) & (w <= 0), inn, out)


def _vec(p):
    if isinstance(p, dict):
        return point(p)
    return np.asarray(p, dtype=float)


class AnalyticSurface:
    """One true surface of the fit spec; distance(P) is the unsigned distance of (N, 3) P."""

    def __init__(self, spec, base_dir="."):
        self.kind = spec.get("kind")
        self.materials = [int(m) for m in spec.get("materials", [])]
        k = self.kind
        if k == "box":
            self.lo, self.hi = _vec(spec["min"]), _vec(spec["max"])
        elif k == "prism":
            self.axis = AXIS_INDEX[spec["axis"]] if isinstance(spec["axis"], str) else int(spec["axis"])
            self.low, self.high = num(spec.get("low")), num(spec.get("high"))
            self.outline = [(num(q.get("u")), num(q.get("v"))) for q in spec["outline"]]
            self.bulges = [num(q.get("bulge")) for q in spec["outline"]]
        elif k == "cylinder":
            self.base, self.axis_vec = _vec(spec["base"]), _vec(spec["axis"])
            self.radius = num(spec["radius"])
        elif k == "sphere":
            self.center, self.radius = _vec(spec["center"]), num(spec["radius"])
        elif k == "plane":
            n = _vec(spec["normal"])
            self.normal = n / np.linalg.norm(n)
            self.offset = float(self.normal @ _vec(spec["point"]))
        elif k == "stl":
            path = spec["path"]
            if not os.path.isabs(path):
                path = os.path.join(base_dir, path)
            self.triangles = read_stl_triangles(path) * float(spec.get("scale", 1.0))
        else:
            raise ValueError(f"unknown surface kind {k!r}")

    def volume(self):
        k = self.kind
        if k == "box":
            return float(np.prod(self.hi - self.lo))
        if k == "prism":
            return outline_area(self.outline, self.bulges) * (self.high - self.low)
        if k == "cylinder":
            return math.pi * self.radius ** 2 * float(np.linalg.norm(self.axis_vec))
        if k == "sphere":
            return 4.0 / 3.0 * math.pi * self.radius ** 3
        if k == "stl":
            return triangles_volume(self.triangles)
        return None

    def distance(self, P, search_radius=None):
        k = self.kind
        if k == "box":
            c, h = 0.5 * (self.lo + self.hi), 0.5 * (self.hi - self.lo)
            q = np.abs(P - c) - h
            out = np.linalg.norm(np.maximum(q, 0.0), axis=1)
            inn = -np.max(q, axis=1)
            return np.where(np.all(q <= 0, axis=1), inn, out)
        if k == "prism":
            a = self.axis
            ua, va = UV_AXES[a]
            s = outline_signed_distance(P[:, [ua, va]], self.outline, self.bulges)
            w = np.maximum(self.low - P[:, a], P[:, a] - self.high)
            return _extrusion_distance(s, w)
        if k == "cylinder":
            L = float(np.linalg.norm(self.axis_vec))
            e = self.axis_vec / L
            rel = P - self.base
            t = rel @ e
            r = np.linalg.norm(rel - t[:, None] * e, axis=1)
            return _extrusion_distance(r - self.radius, np.maximum(-t, t - L))
        if k == "sphere":
            return np.abs(np.linalg.norm(P - self.center, axis=1) - self.radius)
        if k == "plane":
            return np.abs(P @ self.normal - self.offset)
        return triangle_set_distance(P, self.triangles, search_radius)


def read_stl_triangles(path):
    """(T, 3, 3) triangles of an ASCII or binary STL (binary told by its size)."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) >= 84:
        n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        if len(data) == 84 + 50 * n:
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=n, offset=84)
            return rec["v"].astype(float)
    verts = [tuple(float(x) for x in line.split()[1:4])
             for line in data.decode("ascii", "replace").splitlines() if line.strip().startswith("vertex")]
    if not verts or len(verts) % 3:
        raise ValueError(f"{path}: not an STL file with whole triangles")
    return np.array(verts, dtype=float).reshape(-1, 3, 3)


def triangles_volume(T):
    """Signed volume enclosed by triangles (divergence theorem; > 0 for outward ones)."""
    return float(np.einsum("ij,ij->i", T[:, 0], np.cross(T[:, 1], T[:, 2])).sum() / 6.0)


def _point_triangle_distance(P, A, B, C):
    """Row-wise distance of points P from triangles ABC (all (K, 3))."""
    n = np.cross(B - A, C - A)
    nn = np.einsum("ij,ij->i", n, n)
    good = nn > 0
    nn = np.where(good, nn, 1.0)
    # barycentric coordinates of the projection
    ap = P - A
    d_plane = np.einsum("ij,ij->i", ap, n) / np.sqrt(nn)
    proj = P - (d_plane / np.sqrt(nn))[:, None] * n
    def edge_side(X, Y):
        return np.einsum("ij,ij->i", np.cross(Y - X, proj - X), n)
    inside = good & (edge_side(A, B) >= 0) & (edge_side(B, C) >= 0) & (edge_side(C, A) >= 0)
    def seg(X, Y):
        xy = Y - X
        L2 = np.einsum("ij,ij->i", xy, xy)
        t = np.clip(np.einsum("ij,ij->i", P - X, xy) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
        return np.linalg.norm(P - (X + t[:, None] * xy), axis=1)
    d_edges = np.minimum(np.minimum(seg(A, B), seg(B, C)), seg(C, A))
    return np.where(inside, np.abs(d_plane), d_edges)


def triangle_set_distance(P, T, search_radius=None):
    """Unsigned distance of every point from a set of triangles (T, 3, 3). Exact for the
    points within search_radius of the set (every triangle whose box, grown by the radius,
    holds the point is tried); inf for the others. search_radius None: the largest triangle
    extent (then every point that close is exact)."""
    lo_t, hi_t = T.min(axis=1), T.max(axis=1)
    ext = float(np.max(hi_t - lo_t)) if len(T) else 0.0
    r = ext if search_radius is None else float(search_radius)
    lo_t, hi_t = lo_t - r, hi_t + r
    cell = max(float(np.median(np.max(hi_t - lo_t, axis=1))), 1e-12)
    origin = lo_t.min(axis=0)
    i0 = np.floor((lo_t - origin) / cell).astype(np.int64)
    i1 = np.floor((hi_t - origin) / cell).astype(np.int64)
    dims = np.maximum(np.floor((hi_t.max(axis=0) - origin) / cell).astype(np.int64) + 1, 1)
    span = i1 - i0 + 1
    counts = np.prod(span, axis=1)
    tri = np.repeat(np.arange(len(T)), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    sx, sy = span[tri, 0], span[tri, 1]
    ci = i0[tri] + np.stack([local % sx, (local // sx) % sy, local // (sx * sy)], axis=1)
    keys = (ci[:, 2] * dims[1] + ci[:, 1]) * dims[0] + ci[:, 0]
    order = np.argsort(keys, kind="stable")
    keys, tri = keys[order], tri[order]
    out = np.full(len(P), np.inf)
    pc = np.floor((P - origin) / cell).astype(np.int64)
    ok = np.all((pc >= 0) & (pc < dims), axis=1)
    pk = (pc[:, 2] * dims[1] + pc[:, 1]) * dims[0] + pc[:, 0]
    start = np.searchsorted(keys, pk, side="left")
    stop = np.searchsorted(keys, pk, side="right")
    n_cand = np.where(ok, stop - start, 0)
    # in chunks of about a million point-triangle pairs
    idx = np.flatnonzero(n_cand > 0)
    cum = np.cumsum(n_cand[idx])
    begin = 0
    while begin < len(idx):
        done = int(cum[begin - 1]) if begin else 0
        end = max(int(np.searchsorted(cum, done + 1_000_000, side="right")), begin + 1)
        sel = idx[begin:end]
        c = n_cand[sel]
        pts = np.repeat(sel, c)
        loc = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        tris = tri[np.repeat(start[sel], c) + loc]
        d = _point_triangle_distance(P[pts], T[tris, 0], T[tris, 1], T[tris, 2])
        np.minimum.at(out, pts, d)
        begin = end
    if search_radius is not None:
        out[out > r] = np.inf
    return out


class FitSpec:
    def __init__(self, data, base_dir, model_data=None):
        self.surfaces = [AnalyticSurface(s, base_dir) for s in data.get("surfaces", [])]
        if get(data, "fromModel", "from_model", default=False) and model_data is not None:
            self.surfaces += surfaces_of_model(model_data)
        self.volumes = {int(k): float(v) for k, v in (data.get("volumes") or {}).items()}
        self.max_volume_error = float(get(data, "maxVolumeError", "max_volume_error", default=0.005))
        self.max_distance_relative = float(get(data, "maxDistanceRelative", "max_distance_relative",
                                               default=0.01))
        self.stats_exact_tolerance = float(get(data, "statsExactTolerance", "stats_exact_tolerance",
                                               default=1e-6))
        self.stats_distance_tolerance = float(get(data, "statsDistanceTolerance", "stats_distance_tolerance",
                                                  default=0.002))


def surfaces_of_model(model_data):
    """The true surface of every box, prism and cylinder body of a model JSON."""
    out = []
    for b in model_data.get("bodies", []):
        mat = int(b.get("material", 0))
        for kind in ("box", "prism", "cylinder"):
            if kind in b:
                spec = dict(b[kind], kind=kind, name=b.get("name", kind), materials=[mat])
                out.append(AnalyticSurface(spec))
    return out


def interface_nodes(H, material, N):
    """Bool mask of the nodes shared by hexes of two different materials, and per material
    the mask of the nodes its hexes use."""
    has = {}
    for m in np.unique(material):
        mask = np.zeros(N, dtype=bool)
        mask[H[material == m].ravel()] = True
        has[int(m)] = mask
    count = np.zeros(N, dtype=np.int64)
    for mask in has.values():
        count += mask
    return count >= 2, has


def node_local_size(P, H, N, edges=None):
    """Mean length of the distinct hex edges at every node (`edges`: their end nodes (a, b),
    when the caller has them)."""
    if edges is None:
        e0 = H[:, HEX_EDGES[:, 0]].ravel().astype(np.int64)
        e1 = H[:, HEX_EDGES[:, 1]].ravel().astype(np.int64)
        k = np.unique(np.minimum(e0, e1) * N + np.maximum(e0, e1))
        edges = (k // N, k % N)
    a, b = edges
    length = np.linalg.norm(P[a] - P[b], axis=1)
    total = np.bincount(a, weights=length, minlength=N) + np.bincount(b, weights=length, minlength=N)
    deg = np.bincount(a, minlength=N) + np.bincount(b, minlength=N)
    return total / np.maximum(deg, 1)


def check_fit(d, where, spec, out, stats, fails, log, iface, has, edges):
    """Interface-node distances and material volumes of a fitted mesh. iface, has: from
    interface_nodes; edges: the mesh's distinct edges (for the local sizes)."""
    P, H = d.points, d.hexes
    N = len(P)
    max_distance_relative = 0.0
    smallest_size = 0.0
    idx = np.flatnonzero(iface)
    if spec.surfaces and len(idx):
        size = node_local_size(P, H, N, edges)[idx]
        smallest_size = float(size.min())
        Q = P[idx]
        best = np.full(len(idx), np.inf)
        measured = np.zeros(len(idx), dtype=bool)
        dists = []
        for s in spec.surfaces:
            radius = 2.0 * spec.max_distance_relative * float(size.max()) + 1e-9
            dist = s.distance(Q, search_radius=radius) if s.kind == "stl" else s.distance(Q)
            sel = np.ones(len(idx), dtype=bool)
            for m in s.materials:
                sel &= has.get(m, np.zeros(N, dtype=bool))[idx]
            dists.append(dist)
            best = np.where(sel, np.minimum(best, dist), best)
            measured |= sel
        if not measured.all():
            every = np.min(np.stack(dists), axis=0)
            best = np.where(measured, best, every)
        rel = best / size
        i = int(np.argmax(rel))
        max_distance_relative = float(rel[i])
        bad = rel > spec.max_distance_relative
        log(f"  fit: {len(idx)} interface nodes; distance from the true surfaces max "
            f"{float(best.max()):.4g} ({max_distance_relative:.4%} of the local size, at "
            f"{np.round(Q[i], 4).tolist()}, size {size[i]:.4g}); mean {float(rel.mean()):.3%}")
        fails.check(not bad.any(), where,
                    f"{int(bad.sum())} of {len(idx)} interface nodes are farther than "
                    f"{spec.max_distance_relative:.3%} of the local size from the true surfaces: up to "
                    f"{max_distance_relative:.4%} (distance {float(best[i]):.4g}) at {Q[i].tolist()}")
    for m, exact in sorted(spec.volumes.items()):
        mine = out.volume.get(m, 0.0)
        err = (mine - exact) / exact
        log(f"  fit: material {m} {d.material_names.get(m, '')!r}: volume {mine:.10g}, exact {exact:.10g}, "
            f"relative error {err:+.4%}")
        fails.check(abs(err) <= spec.max_volume_error, where,
                    f"material {m} {d.material_names.get(m, '')!r}: volume {mine!r} differs from the exact "
                    f"{exact!r} by {err:+.4%} (limit {spec.max_volume_error:.3%})")
    if stats is not None:
        compare_fit_stats(where, stats, spec, max_distance_relative, smallest_size, out, fails)


def compare_fit_stats(where, stats, spec, max_distance_relative, smallest_size, out, fails):
    """The report's fit block against the recomputation from the file (max_distance_relative:
    the recomputed largest interface-node distance relative to the local size, smallest_size
    the smallest local size of an interface node here). The report measures the distance to
    the tessellated surface and gives the tessellation's own deviation from the analytic one
    apart (max_tessellation_deviation); this recomputation measures to the analytic surface,
    so the two may differ by that deviation over a node's local size besides the tolerance."""
    fit = stats.get("fit")
    if fit is None:
        fails.add(where, "the stats have no 'fit' block")
        return
    theirs = float(field(fit, "max_distance_relative", 0.0))
    if spec.surfaces:
        fails.check(theirs <= spec.max_distance_relative, where,
                    f"stats fit.max_distance_relative {theirs!r} > {spec.max_distance_relative}")
        chords = float(field(fit, "max_tessellation_deviation", 0.0))
        tolerance = spec.stats_distance_tolerance + (chords / smallest_size if smallest_size > 0 else 0.0)
        fails.check(abs(theirs - max_distance_relative) <= tolerance, where,
                    f"stats fit.max_distance_relative {theirs!r} != recomputed {max_distance_relative!r} "
                    f"(tolerance {tolerance:.4g}: {spec.stats_distance_tolerance} and the tessellation's "
                    f"deviation {chords:.3g} over the smallest local size {smallest_size:.4g})")
    vols = field(fit, "volumes", []) or []
    seen = set()
    for v in vols:
        m = int(v.get("material", 0))
        seen.add(m)
        mesh_v, exact_v = float(field(v, "mesh_volume", 0.0)), float(field(v, "exact_volume", 0.0))
        rel_v = float(field(v, "relative_error", 0.0))
        known = bool(field(v, "exact_known", True))
        fails.check(close(mesh_v, out.volume.get(m, 0.0), 1e-6), where,
                    f"stats fit.volumes material {m}: mesh_volume {mesh_v!r}, file {out.volume.get(m, 0.0)!r}")
        if known and exact_v > 0:
            fails.check(abs(rel_v - (mesh_v - exact_v) / exact_v) <= 1e-9, where,
                        f"stats fit.volumes material {m}: relative_error {rel_v!r} != "
                        f"(mesh - exact) / exact {(mesh_v - exact_v) / exact_v!r}")
        if m in spec.volumes:
            fails.check(known, where, f"stats fit.volumes material {m}: exact_known is false")
            fails.check(close(exact_v, spec.volumes[m], spec.stats_exact_tolerance), where,
                        f"stats fit.volumes material {m}: exact_volume {exact_v!r} != {spec.volumes[m]!r} "
                        f"(tolerance {spec.stats_exact_tolerance:g})")
    for m in spec.volumes:
        fails.check(m in seen, where, f"stats fit.volumes has no entry for material {m}")


# ----------------------------------------------------------------------------- gmsh

def check_with_gmsh(path, d, out, fails, log):
    """Read the .msh with Gmsh's own reader and compare with meshio's reading."""
    import gmsh
    where = os.path.basename(path) + " (gmsh)"
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        try:
            gmsh.open(path)
        except Exception as e:  # noqa: BLE001 -- gmsh raises a bare Exception
            fails.add(where, f"Gmsh cannot read it: {e}")
            return
        node_tags, coords, _ = gmsh.model.mesh.getNodes()
        fails.check(len(node_tags) == out.nodes, where, f"{len(node_tags)} nodes, meshio read {out.nodes}")
        xyz = np.zeros((int(node_tags.max()) + 1 if len(node_tags) else 1, 3))
        xyz[node_tags.astype(np.int64)] = coords.reshape(-1, 3)
        types = gmsh.model.mesh.getElementTypes()
        for t in types:
            name = gmsh.model.mesh.getElementProperties(t)[0]
            fails.check(t in (5, 3), where, f"element type {t} ({name}) is not a hex or quad")
        for dim, tag in gmsh.model.getPhysicalGroups():
            name = gmsh.model.getPhysicalName(dim, tag)
            etype = 5 if dim == 3 else 3
            count, vol = 0, 0.0
            for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, tag):
                _, nodes = gmsh.model.mesh.getElementsByType(etype, int(ent))
                if len(nodes) == 0:
                    continue
                conn = nodes.astype(np.int64).reshape(-1, 8 if dim == 3 else 4)
                count += len(conn)
                if dim == 3:
                    vol += float(HexGeometry(xyz, conn).volumes().sum())
            if dim == 3:
                fails.check(count == out.counts.get(tag, 0), where,
                            f"physical volume {tag} {name!r}: {count} hexes, meshio read {out.counts.get(tag, 0)}")
                fails.check(close(vol, out.volume.get(tag, 0.0), 1e-12), where,
                            f"physical volume {tag} {name!r}: volume {vol!r}, meshio read {out.volume.get(tag)!r}")
                fails.check(d.material_names.get(tag) == name, where,
                            f"physical volume {tag} is named {name!r}, meshio read {d.material_names.get(tag)!r}")
            elif dim == 2:
                mine = int(np.count_nonzero(d.quad_tag == tag)) if d.quad_tag is not None else 0
                fails.check(count == mine, where, f"physical surface {tag} {name!r}: {count} quads, meshio read {mine}")
                fails.check(d.tag_names.get(tag) == name, where,
                            f"physical surface {tag} is named {name!r}, meshio read {d.tag_names.get(tag)!r}")
        hex_total = len(gmsh.model.mesh.getElementsByType(5)[0])
        fails.check(hex_total == out.hexes, where, f"{hex_total} hexes, meshio read {out.hexes}")
        log(f"{where}: read by Gmsh {gmsh.__version__}: {len(node_tags)} nodes, {hex_total} hexes, "
            f"{len(gmsh.model.getPhysicalGroups())} physical groups")
    finally:
        gmsh.finalize()


# ----------------------------------------------------------------------------- main

def load_json(path, what):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        print(f"verify_mesh: cannot read {what} {path}: {e}", file=sys.stderr)
        sys.exit(2)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("meshes", nargs="+", help=".msh, .vtu or .inp files")
    ap.add_argument("--model", help="the model JSON the meshes were made from")
    ap.add_argument("--stats-json", "--stats", dest="stats", help="hexmesh mesh --stats-json output")
    ap.add_argument("--drm", help="the DRM JSON the meshes were made with (hexmesh mesh --drm)")
    ap.add_argument("--min-sj", type=float, default=0.3, help="lowest allowed scaled Jacobian (0.3)")
    ap.add_argument("--no-refine-far", type=float, default=None, metavar="D",
                    help="hexes farther than D from every bubble and body vertex are refined <= 1 level")
    ap.add_argument("--fit-spec", help="true surfaces and exact volumes of a fitted mesh (JSON)")
    ap.add_argument("--bubble-slack", type=float, default=None, metavar="F",
                    help="fitted models: the hexes within three layers of a material interface "
                         "may exceed the bubble size by this fraction (default 1.5; the others by at "
                         "most 1.0)")
    ap.add_argument("--no-gmsh", action="store_true", help="do not read .msh files with Gmsh too")
    ap.add_argument("--quiet", action="store_true", help="print failures only")
    args = ap.parse_args(argv)

    log = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    model_data = load_json(args.model, "model") if args.model else None
    model = Model(model_data) if args.model else None
    args.fit = None
    if args.fit_spec:
        try:
            args.fit = FitSpec(load_json(args.fit_spec, "fit spec"),
                               os.path.dirname(os.path.abspath(args.fit_spec)), model_data)
        except (KeyError, ValueError, OSError) as e:
            print(f"verify_mesh: bad fit spec {args.fit_spec}: {type(e).__name__}: {e}", file=sys.stderr)
            return 2
    if args.bubble_slack is None and model is not None and not model.rectilinear:
        args.bubble_slack = 1.5
    stats = load_json(args.stats, "stats") if args.stats else None
    drm = Drm(load_json(args.drm, "DRM")) if args.drm else None

    material_of_name = {}
    if stats is not None:
        for sm in stats.get("materials", []) or []:
            material_of_name.setdefault(sm.get("name", ""), int(sm.get("material", 0)))
    if model is not None:
        for m, n in model.names().items():
            material_of_name.setdefault(n, m)

    fails = Failures()
    results = []
    display_names = {m: n for n, m in material_of_name.items()}
    for path in args.meshes:
        if not os.path.exists(path):
            fails.add(path, "file does not exist")
            continue
        ext = os.path.splitext(path)[1].lower()
        if ext not in (".msh", ".vtu", ".inp"):
            fails.add(path, f"unknown mesh extension {ext!r}")
            continue
        t0 = time.time()
        try:
            d = read_mesh(path, fails, material_of_name)
        except Exception as e:  # noqa: BLE001 -- any reader error is a failure of the file
            fails.add(path, f"meshio cannot read it: {type(e).__name__}: {e}")
            continue
        log(f"{os.path.basename(path)}: read by meshio in {time.time() - t0:.1f} s")
        d.names_from_file = bool(d.material_names)
        if not d.material_names:  # .vtu: names from the stats / model, for the messages only
            d.material_names = {int(m): display_names.get(int(m), "") for m in np.unique(d.material)}
        v = verify(d, args, model, stats, drm, fails, log)
        results.append((path, v))
        if ext == ".msh" and not args.no_gmsh:
            check_with_gmsh(path, d, v, fails, log)

    # The files of one run agree with each other.
    for (p1, a), (p2, b) in zip(results, results[1:]):
        w = f"{os.path.basename(p1)} vs {os.path.basename(p2)}"
        fails.check(a.nodes == b.nodes and a.hexes == b.hexes, w,
                    f"{a.nodes}/{a.hexes} vs {b.nodes}/{b.hexes} nodes/hexes")
        va, vb = sorted(a.volume.values()), sorted(b.volume.values())
        fails.check(len(va) == len(vb) and all(close(x, y, 1e-12) for x, y in zip(va, vb)), w,
                    "material volumes differ")

    if fails.items:
        print(f"verify_mesh: {len(fails.items)} failure(s):", file=sys.stderr)
        for f in fails.items:
            print(f"  FAIL {f}", file=sys.stderr)
        return 1
    log(f"verify_mesh: OK ({len(results)} file(s))")
    return 0


if __name__ == "__main__":
    sys.exit(main())
