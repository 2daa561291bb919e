#!/usr/bin/python3
"""Self-tests of verify_mesh.py: its kernels against hand-computed values, and whole runs
on small meshes built here (written with meshio) that must pass -- or fail for the right
reason when broken on purpose."""
import contextlib
import io
import json
import math
import os
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import verify_mesh as vm  # noqa: E402


def grid(xs, ys, zs, material_of=lambda i, j, k: 1):
    """Structured hex grid in canonical corner order, with per-cell materials."""
    xs, ys, zs = map(np.asarray, (xs, ys, zs))
    nx, ny, nz = len(xs) - 1, len(ys) - 1, len(zs) - 1
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    points = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)

    def node(i, j, k):
        return i + (nx + 1) * (j + (ny + 1) * k)
    hexes, mats = [], []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                hexes.append([node(i + r[0], j + r[1], k + r[2]) for r in vm.CORNER_REF.astype(int)])
                mats.append(material_of(i, j, k))
    return points, np.array(hexes), np.array(mats)


def sj_of(points, hexes):
    return vm.HexGeometry(points, hexes).scaled_jacobians()


def write_vtu(path, points, hexes, mats, sj=None):
    import meshio
    if sj is None:
        sj = sj_of(points, hexes)
    meshio.write(path, meshio.Mesh(points, [("hexahedron", hexes)],
                                   cell_data={"material": [mats.astype(np.int32)],
                                              "scaled_jacobian": [np.asarray(sj, dtype=float)]}),
                 binary=True)


def run(args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = vm.main(args)
    return code, err.getvalue()


UNIT = np.array(vm.CORNER_REF)


class Kernels(unittest.TestCase):
    def geo(self, corners):
        return vm.HexGeometry(np.asarray(corners, dtype=float), np.arange(8)[None, :])

    def test_unit_cube(self):
        g = self.geo(UNIT)
        self.assertAlmostEqual(g.volumes()[0], 1.0, places=14)
        self.assertAlmostEqual(g.scaled_jacobians()[0], 1.0, places=14)
        self.assertAlmostEqual(vm.geometric_irregularity(g.edge_lengths())[0], 0.0, places=14)

    def test_stretched_box(self):
        # 1 x 2 x 1: faces normal to x and z have edges 1, 2 (ratio 1/2), faces normal to y
        # have edges 1, 1: g = 1 - (4 * 0.5 + 2 * 1) / 6 = 1/3.
        g = self.geo(UNIT * [1, 2, 1])
        self.assertAlmostEqual(vm.geometric_irregularity(g.edge_lengths())[0], 1 / 3, places=14)
        self.assertAlmostEqual(g.volumes()[0], 2.0, places=14)
        self.assertAlmostEqual(g.scaled_jacobians()[0], 1.0, places=14)

    def test_sheared_hex(self):
        # Top face shifted by (1, 0, 0): a parallelepiped of volume 1; at corner 0 the edges
        # are x, y and (1, 0, 1) / sqrt 2, so the scaled Jacobian is 1 / sqrt 2.
        c = UNIT.copy()
        c[4:, 0] += 1
        g = self.geo(c)
        self.assertAlmostEqual(g.volumes()[0], 1.0, places=14)
        self.assertAlmostEqual(g.scaled_jacobians()[0], 1 / math.sqrt(2), places=14)

    def test_inverted_hex_is_negative(self):
        c = UNIT[[4, 5, 6, 7, 0, 1, 2, 3]]  # top and bottom swapped
        g = self.geo(c)
        self.assertLess(g.scaled_jacobians()[0], 0)
        self.assertLess(g.volumes()[0], 0)

    def test_trilinear_volume_is_exact(self):
        # A warped hex (non-planar faces): 2x2x2 Gauss must equal a 6x6x6 Gauss rule.
        rng = np.random.default_rng(7)
        c = UNIT + rng.uniform(-0.2, 0.2, size=(8, 3))
        g2 = self.geo(c).volumes()[0]
        x, w = np.polynomial.legendre.leggauss(6)
        x, w = 0.5 * (x + 1), 0.5 * w
        ref = 0.0
        for a, wa in zip(x, w):
            for b, wb in zip(x, w):
                for d, wd in zip(x, w):
                    J = np.zeros((3, 3))
                    for k, r in enumerate(UNIT):
                        f = [r[i] * t + (1 - r[i]) * (1 - t) for i, t in enumerate((a, b, d))]
                        df = [2 * r[i] - 1 for i in range(3)]
                        grad = [df[0] * f[1] * f[2], f[0] * df[1] * f[2], f[0] * f[1] * df[2]]
                        J += np.outer(c[k], grad)
                    ref += wa * wb * wd * np.linalg.det(J)
        self.assertAlmostEqual(g2, ref, places=13)

    def test_histogram_bounds(self):
        certain, maybe = vm.histogram_bounds(np.array([1.0, 0.95, 0.5, -1.0, 0.123]))
        self.assertEqual(certain[19], 2)
        self.assertEqual(certain[0], 1)
        self.assertEqual(certain[11], 1)
        self.assertEqual(maybe[14] + maybe[15], 2)   # 0.5 is on the edge of bins 14 and 15

    def test_point_in_concave_polygon(self):
        L = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 4], [0, 4]], dtype=float)
        inside = vm.point_in_polygon(np.array([0.5, 2.0, 3.5]), np.array([0.5, 2.0, 3.5]), L)
        self.assertEqual(inside.tolist(), [[True, True, True], [True, False, False], [True, False, False]])


class ModelVolumes(unittest.TestCase):
    MODEL = {
        "domain": {"box": {"min": {"x": 0, "y": 0, "z": 0}, "max": {"x": 10, "y": 10, "z": 10}},
                   "material": 1, "name": "air"},
        "bodies": [
            {"name": "cube", "material": 2, "box": {"min": {"x": 2, "y": 2, "z": 2}, "max": {"x": 4, "y": 4, "z": 4}}},
            # L along X: (y, z) outline of area 6*2 + 2*4 = 20, x in [5, 8]: volume 60.
            {"name": "ell", "material": 3, "prism": {"axis": "X", "low": 5, "high": 8, "outline": [
                {"u": 0, "v": 0}, {"u": 6, "v": 0}, {"u": 6, "v": 2}, {"u": 2, "v": 2}, {"u": 2, "v": 6}, {"u": 0, "v": 6}]}},
            # Overrides 1 of the L and adds to material 2.
            {"name": "cube", "material": 2, "box": {"min": {"x": 5, "y": 0}, "max": {"x": 6, "y": 1, "z": 1}}},
        ],
        "density": {"baseSize": 1}}

    def test_exact_volumes_by_hand(self):
        model = vm.Model(self.MODEL)
        planes = model.planes()
        vols = vm.block_volumes(planes, model.block_materials(planes))
        self.assertAlmostEqual(vols[2], 9.0, places=12)
        self.assertAlmostEqual(vols[3], 59.0, places=12)
        self.assertAlmostEqual(vols[1], 1000.0 - 68.0, places=12)

    def test_prism_along_y_uses_z_x(self):
        m = vm.Model({"domain": {"box": {"min": {}, "max": {"x": 10, "y": 10, "z": 10}}, "material": 1},
                      "bodies": [{"name": "p", "material": 2, "prism": {"axis": "Y", "low": 1, "high": 2, "outline": [
                          {"u": 0, "v": 0}, {"u": 4, "v": 0}, {"u": 4, "v": 1}, {"u": 0, "v": 1}]}}],
                      "density": {"baseSize": 1}})
        planes = m.planes()
        mat = m.block_materials(planes)
        # u = z in [0, 4], v = x in [0, 1], y in [1, 2]
        self.assertEqual(planes[0].tolist(), [0, 1, 10])
        self.assertEqual(planes[2].tolist(), [0, 4, 10])
        self.assertEqual(mat[0, 1, 0], 2)
        self.assertEqual(int((mat == 2).sum()), 1)
        self.assertAlmostEqual(vm.block_volumes(planes, mat)[2], 4.0)


class WholeRuns(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.addCleanup(self.dir.cleanup)
        # The model of ModelVolumes, meshed as a grid on its planes refined to unit cells.
        self.model = ModelVolumes.MODEL
        self.model_path = self.file("model.json", self.model)
        model = vm.Model(self.model)
        coords = np.arange(0, 11, 1.0)
        centres = 0.5 * (coords[1:] + coords[:-1])
        ref = model.block_materials([coords, coords, coords])
        self.points, self.hexes, self.mats = grid(coords, coords, coords, lambda i, j, k: ref[i, j, k])
        del centres

    def file(self, name, data):
        p = os.path.join(self.dir.name, name)
        with open(p, "w") as f:
            json.dump(data, f)
        return p

    def stats(self, **overrides):
        sj = sj_of(self.points, self.hexes)
        mats = []
        for m, name in ((1, "air"), (2, "cube"), (3, "ell")):
            sel = self.mats == m
            mats.append({"material": m, "name": name, "hexes": int(sel.sum()), "volume": float(sel.sum())})
        s = {"nodes": len(self.points), "hexes": len(self.hexes), "inner_nodes": 9 ** 3, "eps_t": 0,
             "eps_g": 0, "scaled_jacobian": {"min": 1, "mean": 1, "histogram": [0] * 19 + [len(self.hexes)]},
             "materials": mats}
        s.update(overrides)
        return s

    def vtu(self, name="m.vtu", points=None, hexes=None, mats=None, sj=None):
        p = os.path.join(self.dir.name, name)
        write_vtu(p, self.points if points is None else points, self.hexes if hexes is None else hexes,
                  self.mats if mats is None else mats, sj)
        return p

    def test_good_mesh_passes_every_check(self):
        code, err = run([self.vtu(), "--model", self.model_path, "--stats-json", self.file("s.json", self.stats()),
                         "--no-refine-far", "0"])
        self.assertEqual(code, 0, err)

    def test_wrong_stats_fail(self):
        s = self.stats(hexes=999, eps_g=0.01)
        s["materials"][1]["volume"] = 9.5
        code, err = run([self.vtu(), "--stats-json", self.file("s.json", s)])
        self.assertEqual(code, 1)
        self.assertIn("stats hexes 999 != 1000", err)
        self.assertIn("stats eps_g", err)
        self.assertIn("material 2 'cube': stats volume 9.5", err)

    def test_wrong_material_fails_exact_volume(self):
        mats = self.mats.copy()
        mats[np.flatnonzero(mats == 3)[0]] = 1
        code, err = run([self.vtu(mats=mats), "--model", self.model_path])
        self.assertEqual(code, 1)
        self.assertIn("material 3 'ell'", err)
        self.assertIn("!= exact 59.0", err)

    def test_hole_is_not_conforming(self):
        keep = np.ones(len(self.hexes), dtype=bool)
        keep[555] = False
        code, err = run([self.vtu(hexes=self.hexes[keep], mats=self.mats[keep]), "--model", self.model_path])
        self.assertEqual(code, 1)
        self.assertIn("faces used by one hex lie inside the domain", err)

    def test_hanging_face_is_not_conforming(self):
        # Two hexes [0,2]^2 x [0,1] next to four [2,3] x [0,1]^2-size hexes split in y and z:
        # the big hex's +x face is not shared face to face.
        pts, hx, mt = grid([0, 2], [0, 2], [0, 2])
        p2, h2, m2 = grid([2, 3], [0, 1, 2], [0, 1, 2])
        points = np.concatenate([pts, p2])
        hexes = np.concatenate([hx, h2 + len(pts)])
        # merge coincident nodes
        uniq, inv = np.unique(points, axis=0, return_inverse=True)
        code, err = run([self.vtu(points=uniq, hexes=inv[hexes], mats=np.concatenate([mt, m2])), "--min-sj", "0.1"])
        self.assertEqual(code, 1)
        self.assertIn("faces used by one hex lie inside the domain", err)

    def test_inverted_hex_fails(self):
        hexes = self.hexes.copy()
        hexes[3] = hexes[3][[4, 5, 6, 7, 0, 1, 2, 3]]
        code, err = run([self.vtu(hexes=hexes)])
        self.assertEqual(code, 1)
        self.assertIn("scaled Jacobian <= 0", err)

    def test_threshold_and_file_jacobians(self):
        pts = self.points.copy()
        inner = np.flatnonzero(np.all((pts > 0) & (pts < 10), axis=1))
        pts[inner[0]] += [0.45, 0.45, 0.45]
        code, err = run([self.vtu(points=pts), "--min-sj", "0.9"])
        self.assertEqual(code, 1)
        self.assertIn("< threshold 0.9", err)
        code, err = run([self.vtu(points=pts, sj=np.ones(len(self.hexes)))])
        self.assertEqual(code, 1)
        self.assertIn("file scaled_jacobian differs", err)

    def test_bubble_not_honoured(self):
        model = dict(self.model)
        model["density"] = {"baseSize": 1, "bubbles": [{"center": {"x": 5, "y": 5, "z": 5}, "radius": 2, "size": 0.5}]}
        code, err = run([self.vtu(), "--model", self.file("bubble.json", model)])
        self.assertEqual(code, 1)
        self.assertIn("bubble at [5.0, 5.0, 5.0]", err)
        model["density"] = {"baseSize": 1, "vertexBubbles": {"radius": 1, "size": 0.5}}
        code, err = run([self.vtu(), "--model", self.file("vb.json", model)])
        self.assertEqual(code, 1)
        self.assertIn("vertex bubbles", err)

    def test_refined_far_away_fails(self):
        model = {"domain": self.model["domain"], "density": {"baseSize": 5}}   # base cells of 5; the grid is 1
        code, err = run([self.vtu(mats=np.ones(len(self.hexes), dtype=int)), "--model",
                         self.file("coarse.json", model), "--no-refine-far", "0"])
        self.assertEqual(code, 1)
        self.assertIn("refined more than one level", err)

    def test_drm_materials_and_volumes(self):
        model = vm.Model(self.model)
        planes = model.planes()
        mat = model.block_materials(planes)
        nx, ny, nz = mat.shape
        drm = {"axes": [{"planes": p.tolist(), "divisions": [int(d) for d in np.diff(p)]} for p in planes],
               "blockMaterial": mat.transpose(2, 1, 0).ravel().tolist()}
        code, err = run([self.vtu(), "--model", self.model_path, "--drm", self.file("d.json", drm)])
        self.assertEqual(code, 0, err)
        drm["blockMaterial"][0] = 3
        code, err = run([self.vtu(), "--model", self.model_path, "--drm", self.file("d2.json", drm)])
        self.assertEqual(code, 1)
        self.assertIn("do not have their DRM block's material", err)

    def test_inp_surfaces_are_checked(self):
        pts, hx, mt = grid([0, 1, 2], [0, 1], [0, 1], lambda i, j, k: i + 1)
        lines = ["*HEADING", "t", "*NODE"] + [f"{i + 1}, {x}, {y}, {z}" for i, (x, y, z) in enumerate(pts)]
        lines += ["*ELEMENT, TYPE=C3D8"] + [f"{e + 1}, " + ", ".join(str(n + 1) for n in h) for e, h in enumerate(hx)]
        lines += ["*ELSET, ELSET=a", "1", "*ELSET, ELSET=b", "2"]
        surfaces = {"xmin": ["1, S6"], "xmax": ["2, S4"], "ymin": ["1, S3", "2, S3"], "ymax": ["1, S5", "2, S5"],
                    "zmin": ["1, S1", "2, S1"], "zmax": ["1, S2", "2, S2"], "a_b": ["1, S4"]}
        good = list(lines)
        for name, entries in surfaces.items():
            good += [f"*SURFACE, TYPE=ELEMENT, NAME={name}"] + entries
        p = os.path.join(self.dir.name, "two.inp")
        with open(p, "w") as f:
            f.write("\n".join(good) + "\n")
        stats = {"nodes": 12, "hexes": 2, "boundary_quads": 11, "scaled_jacobian": {"min": 1, "mean": 1,
                 "histogram": [0] * 19 + [2]}, "materials": [{"material": 1, "name": "a", "hexes": 1, "volume": 1},
                                                            {"material": 2, "name": "b", "hexes": 1, "volume": 1}]}
        code, err = run([p, "--stats-json", self.file("s.json", stats)])
        self.assertEqual(code, 0, err)
        # S5 instead of S3: a face that is not on the box side of its tag, and ymin left open.
        bad = list(lines)
        for name, entries in surfaces.items():
            if name == "ymin":
                entries = ["1, S5", "2, S3"]
            if name == "a_b":
                entries = ["2, S6"]   # the interface on the hex of the higher material
            bad += [f"*SURFACE, TYPE=ELEMENT, NAME={name}"] + entries
        with open(p, "w") as f:
            f.write("\n".join(bad) + "\n")
        code, err = run([p, "--stats-json", self.file("s.json", stats)])
        self.assertEqual(code, 1)
        self.assertIn("domain-box faces are not tagged exactly once", err)
        self.assertIn("not on the hex of the lower material id", err)


if __name__ == "__main__":
    unittest.main()
