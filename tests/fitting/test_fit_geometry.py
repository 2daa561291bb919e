#!/usr/bin/python3
"""Self-tests of verify_mesh.py's fitted-geometry code (the true-surface distances, areas
and volumes that tests/fitting checks hexmesh's fitted meshes with) against values worked
out by hand."""
import math
import os
import struct
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
import verify_mesh as vm  # noqa: E402

B = math.tan(math.pi / 8)  # a quarter-circle arc


def racetrack(x0, y0, x1, y1, r):
    """Counter-clockwise racetrack outline with quarter-arc corners (as in the TEAM 7 coil)."""
    return [{"u": x0 + r, "v": y0}, {"u": x1 - r, "v": y0, "bulge": B}, {"u": x1, "v": y0 + r},
            {"u": x1, "v": y1 - r, "bulge": B}, {"u": x1 - r, "v": y1}, {"u": x0 + r, "v": y1, "bulge": B},
            {"u": x0, "v": y1 - r}, {"u": x0, "v": y0 + r, "bulge": B}]


def coil_surface():
    return vm.AnalyticSurface({"kind": "prism", "axis": "Z", "low": 49, "high": 149,
                               "outline": racetrack(94, 0, 294, 200, 50)})


class Arcs(unittest.TestCase):
    def test_bulge_arc(self):
        c, r, start, theta = vm.bulge_arc((244, 0), (294, 50), B)
        np.testing.assert_allclose(c, [244, 50], atol=1e-9)
        self.assertAlmostEqual(r, 50, places=9)
        self.assertAlmostEqual(theta, math.pi / 2, places=12)
        self.assertAlmostEqual(start, -math.pi / 2, places=12)
        # clockwise: the centre on the other side
        c, r, _, theta = vm.bulge_arc((294, 50), (244, 0), -B)
        np.testing.assert_allclose(c, [244, 50], atol=1e-9)
        self.assertLess(theta, 0)

    def test_team7_areas_and_volume(self):
        outer = vm.AnalyticSurface({"kind": "prism", "axis": "Z", "low": 49, "high": 149,
                                    "outline": racetrack(94, 0, 294, 200, 50)})
        inner = vm.AnalyticSurface({"kind": "prism", "axis": "Z", "low": 49, "high": 149,
                                    "outline": racetrack(119, 25, 269, 175, 25)})
        self.assertAlmostEqual(outer.volume() / 100, 200 ** 2 - (4 - math.pi) * 50 ** 2, places=6)
        self.assertAlmostEqual(outer.volume() - inner.volume(), 1589048.6, delta=0.1)
        # clockwise outline: the same area
        cw = racetrack(94, 0, 294, 200, 50)[::-1]
        pts = [(q["u"], q["v"]) for q in cw]
        bul = [-racetrack(94, 0, 294, 200, 50)[::-1][(i + 1) % 8].get("bulge", 0.0) for i in range(8)]
        self.assertAlmostEqual(vm.outline_area(pts, bul), 200 ** 2 - (4 - math.pi) * 2500, places=6)

    def test_outline_signed_distance(self):
        o = racetrack(94, 0, 294, 200, 50)
        pts = [(q["u"], q["v"]) for q in o]
        bul = [q.get("bulge", 0.0) for q in o]
        uv = np.array([[194, 100],                 # the centre: 100 from every straight side
                       [244 + 60 / math.sqrt(2), 50 - 60 / math.sqrt(2)],   # 10 outside the arc
                       [244 + 40 / math.sqrt(2), 50 - 40 / math.sqrt(2)],   # 10 inside the arc
                       [300, 100],                 # 6 outside the straight x = 294 side
                       [96, 1],                    # in the cut-off corner: outside, nearest the arc
                       [194, -3]])                 # 3 below the bottom edge
        s = vm.outline_signed_distance(uv, pts, bul)
        r96 = math.hypot(96 - 144, 1 - 50)
        np.testing.assert_allclose(s, [-100, 10, -10, 6, r96 - 50, 3],
                                   atol=1e-9)

    def test_inside_on_chords_and_joints(self):
        o = racetrack(94, 0, 294, 200, 50)
        pts = [(q["u"], q["v"]) for q in o]
        bul = [q.get("bulge", 0.0) for q in o]
        # (269, 25) is the midpoint of the chord of the arc (244, 0)-(294, 50): inside the
        # true outline; v = 50 and v = 150 are the arcs' ends (joints with the straight sides)
        uv = np.array([[269, 25], [200, 50], [293, 50], [295, 50], [200, 150], [96, 150], [93, 150], [144, 0.5]])
        s = vm.outline_signed_distance(uv, pts, bul)
        np.testing.assert_array_equal(s < 0, [True, True, True, False, True, True, False, True])
        self.assertAlmostEqual(s[0], -(50 - math.hypot(25, 25)), places=9)
        # a circle of two half-circle arcs (bulge 1), either orientation; points at its top,
        # bottom and beside the centre
        for sign in (1, -1):
            circle = [(10, 0), (-10, 0)] if sign > 0 else [(-10, 0), (10, 0)]
            q = np.array([[0, 9.5], [0, -9.5], [0, 10.5], [0, -10.5], [9.9, 0], [0, 0], [-10.1, 0]])
            s = vm.outline_signed_distance(q, circle, [sign * 1.0, sign * 1.0])
            np.testing.assert_allclose(s, [-0.5, -0.5, 0.5, 0.5, -0.1, -10, 0.1], atol=1e-9)

    def test_against_a_fine_polygon(self):
        # a concave outline with arcs both ways (bulges of both signs, one over a half
        # circle): inside test and distance against the arcs tessellated into 2000 chords
        outline = [(0, 0), (40, 0), (40, 30), (20, 30), (0, 30)]
        bulges = [0.0, -0.6, 1.3, 0.0, 0.4]
        fine = []
        for i, p0 in enumerate(outline):
            p1 = outline[(i + 1) % len(outline)]
            if bulges[i] == 0:
                fine.append(p0)
                continue
            c, r, a0, th = vm.bulge_arc(p0, p1, bulges[i])
            for t in np.linspace(0, 1, 2000, endpoint=False):
                fine.append((c[0] + r * math.cos(a0 + t * th), c[1] + r * math.sin(a0 + t * th)))
        fine = np.array(fine)
        rng = np.random.default_rng(3)
        uv = rng.uniform([-25, -25], [65, 55], size=(4000, 2))
        s = vm.outline_signed_distance(uv, outline, bulges)
        # even-odd against the fine polygon, point by point
        crossings = np.zeros(len(uv), dtype=bool)
        for i in range(len(fine)):
            (u1, v1), (u2, v2) = fine[i], fine[(i + 1) % len(fine)]
            if v1 == v2:
                continue
            cr = (v1 > uv[:, 1]) != (v2 > uv[:, 1])
            crossings ^= cr & (uv[:, 0] < u1 + (u2 - u1) * (uv[:, 1] - v1) / (v2 - v1))
        seg = np.min(np.stack([vm._segment_distance(uv, fine[i], fine[(i + 1) % len(fine)])
                               for i in range(len(fine))]), axis=0)
        far = seg > 0.05  # the chords are within ~0.002 of the arcs
        np.testing.assert_array_equal((s < 0)[far], crossings[far])
        np.testing.assert_allclose(np.abs(s), seg, atol=0.01)
        area_fine = 0.5 * abs(np.sum(fine[:, 0] * np.roll(fine[:, 1], -1) - np.roll(fine[:, 0], -1) * fine[:, 1]))
        self.assertAlmostEqual(vm.outline_area(outline, bulges), area_fine, delta=0.02)
        self.assertAlmostEqual(vm.outline_area([(10, 0), (-10, 0)], [1.0, 1.0]), math.pi * 100, places=9)

    def test_prism_boundary_distance(self):
        s = coil_surface()
        P = np.array([[194, 10, 99],     # inside, 10 from the y = 0 wall
                      [194, 100, 50],    # inside, 1 above the bottom cap
                      [194, -3, 45],     # outside: 3 below y = 0 and 4 below the bottom cap
                      [194, 100, 149]])  # on the top cap
        np.testing.assert_allclose(s.distance(P), [10, 1, 5, 0], atol=1e-9)


class Solids(unittest.TestCase):
    def test_box(self):
        s = vm.AnalyticSurface({"kind": "box", "min": {"x": 0, "y": 0, "z": 0}, "max": {"x": 10, "y": 20, "z": 30}})
        np.testing.assert_allclose(s.distance(np.array([[5, 5, 5], [5, 10, 15], [13, 24, 15], [-1, 10, 15]])),
                                   [5, 5, 5, 1], atol=1e-12)
        self.assertEqual(s.volume(), 6000)

    def test_tilted_cylinder(self):
        a = np.array([1.0, 1.0, 2.0])
        e = a / np.linalg.norm(a)
        n = np.cross(e, [1.0, 0, 0])
        n /= np.linalg.norm(n)
        s = vm.AnalyticSurface({"kind": "cylinder", "base": {"x": 1, "y": 2, "z": 3},
                                "axis": {"x": 10, "y": 10, "z": 20}, "radius": 5})
        L = np.linalg.norm(10 * a)
        base = np.array([1.0, 2, 3])
        P = np.array([base + 0.5 * L * e + 7 * n,       # 2 outside the side
                      base + 0.5 * L * e + 1 * n,       # 4 inside from the side, far from the caps
                      base + 1.0 * e + 4.5 * n,         # inside: 0.5 from the side, 1 from the base cap
                      base - 3.0 * e + 8 * n,           # outside both: hypot(3, 3)
                      base + (L + 2) * e])              # 2 beyond the far cap on the axis
        np.testing.assert_allclose(s.distance(P), [2, 4, 0.5, math.hypot(3, 3), 2], atol=1e-9)
        self.assertAlmostEqual(s.volume(), math.pi * 25 * L, places=9)

    def test_sphere_and_plane(self):
        s = vm.AnalyticSurface({"kind": "sphere", "center": {"x": 1, "y": 0, "z": 0}, "radius": 2})
        np.testing.assert_allclose(s.distance(np.array([[1, 0, 0], [4, 0, 0], [1, 0, 1.5]])), [2, 1, 0.5])
        p = vm.AnalyticSurface({"kind": "plane", "point": {"x": 0, "y": 0, "z": 1}, "normal": {"x": 0, "y": 3, "z": 4}})
        np.testing.assert_allclose(p.distance(np.array([[0, 0, 1], [7, 3, 5]])), [0, (9 + 16) / 5])


def cube_triangles(lo=0.0, hi=1.0):
    c = np.array([[lo + (hi - lo) * r for r in row] for row in vm.CORNER_REF])
    quads = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    tris = []
    for a, b, cc, d in quads:
        tris += [[a, b, cc], [a, cc, d]]
    return c[np.array(tris)]


class Triangles(unittest.TestCase):
    def test_cube_distance_and_volume(self):
        T = cube_triangles()
        self.assertAlmostEqual(vm.triangles_volume(T), 1.0, places=12)
        P = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 1.25], [1.5, 1.5, 0.5], [2, 2, 2], [0.5, 0.2, 0.5]])
        np.testing.assert_allclose(vm.triangle_set_distance(P, T), [0.5, 0.25, math.sqrt(0.5), math.sqrt(3), 0.2],
                                   atol=1e-12)
        # with a search radius: the far point is reported as inf (farther than it)
        d = vm.triangle_set_distance(P, T, search_radius=0.3)
        self.assertTrue(np.isinf(d[3]) and np.isinf(d[2]))
        np.testing.assert_allclose(d[[1, 4]], [0.25, 0.2], atol=1e-12)

    def test_many_points_against_brute_force(self):
        rng = np.random.default_rng(7)
        T = cube_triangles(-1, 1) + rng.normal(scale=0.01, size=(12, 3, 3))
        P = rng.uniform(-1.5, 1.5, size=(3000, 3))
        brute = np.min(np.stack([vm._point_triangle_distance(P, *(np.repeat(t[None, k], len(P), 0) for k in range(3)))
                                 for t in T]), axis=0)
        np.testing.assert_allclose(vm.triangle_set_distance(P, T), brute, atol=1e-12)
        d = vm.triangle_set_distance(P, T, search_radius=0.1)
        near = brute <= 0.1
        np.testing.assert_allclose(d[near], brute[near], atol=1e-12)
        self.assertTrue(np.all(np.isinf(d[~near])))

    def test_read_stl_ascii_and_binary(self):
        T = cube_triangles()
        with tempfile.TemporaryDirectory() as tmp:
            b = os.path.join(tmp, "b.stl")
            with open(b, "wb") as f:
                f.write(b"solid but binary".ljust(80, b" ") + struct.pack("<I", len(T)))
                for t in T:
                    f.write(struct.pack("<12fH", 0, 0, 0, *t.ravel(), 0))
            a = os.path.join(tmp, "a.stl")
            with open(a, "w") as f:
                f.write("solid cube\n")
                for t in T:
                    f.write(" facet normal 0 0 0\n  outer loop\n")
                    for v in t:
                        f.write(f"   vertex {v[0]} {v[1]} {v[2]}\n")
                    f.write("  endloop\n endfacet\n")
                f.write("endsolid cube\n")
            for p in (a, b):
                np.testing.assert_allclose(vm.read_stl_triangles(p), T)


class Interfaces(unittest.TestCase):
    def test_interface_nodes_and_local_size(self):
        import test_verify_mesh as tv  # the grid builder of verify_mesh's own self-tests
        pts, hexes, mats = tv.grid([0, 1, 2, 4], [0, 1], [0, 1], lambda i, j, k: 2 if i == 0 else 1)
        iface, has = vm.interface_nodes(hexes, mats, len(pts))
        np.testing.assert_array_equal(np.flatnonzero(iface), np.flatnonzero(pts[:, 0] == 1))
        size = vm.node_local_size(pts, hexes, len(pts))
        # node (1, 0, 0): edges to (0,0,0), (2,0,0), (1,1,0), (1,0,1): all length 1
        self.assertAlmostEqual(size[np.flatnonzero((pts == [1, 0, 0]).all(axis=1))[0]], 1.0)
        # node (4, 0, 0): edges 2, 1, 1
        self.assertAlmostEqual(size[np.flatnonzero((pts == [4, 0, 0]).all(axis=1))[0]], 4 / 3)


if __name__ == "__main__":
    unittest.main()
