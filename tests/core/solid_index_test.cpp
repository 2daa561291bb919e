// SolidIndex: the exact inside test (lattice points on edges, vertices and faces, rays along
// vertical faces, several shells), closest points against brute force and analytic
// distances, the plane and line cuts, and the axis face planes.
#include "core/solid_index.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/check_surface.h"
#include "test_surfaces.h"
#include "core/tessellate.h"
#include "core/triangulate_polygon.h"

namespace hexmesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

using testing::AddBox;
using testing::BoxSurface;

// |x| + |y| + |z| <= 1, subdivided `levels` times; with `sphere` the vertices are pushed
// onto the unit sphere.
TriangleSurface Octahedron(int levels = 0, bool sphere = false) {
  std::vector<Eigen::Vector3d> v = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::vector<std::array<std::uint32_t, 3>> t;
  for (int sx : {0, 1})
    for (int sy : {2, 3})
      for (int sz : {4, 5}) {
        const bool odd = (sx + sy + sz) % 2 == 1;  // keep outward
        if (odd)
          t.push_back({static_cast<std::uint32_t>(sx), static_cast<std::uint32_t>(sz), static_cast<std::uint32_t>(sy)});
        else
          t.push_back({static_cast<std::uint32_t>(sx), static_cast<std::uint32_t>(sy), static_cast<std::uint32_t>(sz)});
      }
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    const auto m = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(0.5 * (v[a] + v[b]));
      return mid[key] = static_cast<std::uint32_t>(v.size() - 1);
    };
    std::vector<std::array<std::uint32_t, 3>> next;
    for (const auto& f : t) {
      const std::uint32_t ab = m(f[0], f[1]), bc = m(f[1], f[2]), ca = m(f[2], f[0]);
      next.push_back({f[0], ab, ca});
      next.push_back({ab, f[1], bc});
      next.push_back({ca, bc, f[2]});
      next.push_back({ab, bc, ca});
    }
    t = next;
  }
  TriangleSurface s;
  for (auto p : v) s.add_vertex(sphere ? Eigen::Vector3d(p.normalized()) : p);
  for (const auto& f : t) s.add_triangle(f[0], f[1], f[2]);
  return s;
}

// Checked (closed, outward, no self-intersection) or the test fails.
TriangleSurface Checked(TriangleSurface s) {
  auto r = CheckSurface(s, SurfaceCheckOptions{}, RunContext{});
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  if (r.ok()) {
    EXPECT_FALSE(r->flipped);
  }
  return s;
}

Prism LPrism() {
  Prism p;
  p.axis = Axis::kZ;
  p.low = 0;
  p.high = 1;
  p.outline = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  return p;
}

TriangleSurface Tessellated(const Result<Tessellation>& t) {
  EXPECT_TRUE(t.ok()) << (t.ok() ? "" : t.error().message);
  return t.ok() ? t->surface : TriangleSurface{};
}

// The answer for p moved by (e^2, e^3, e): z first, then x, then y. The offsets are far below
// the lattice spacing and keep that order for the faces of the test shapes.
Eigen::Vector3d Perturbed(const Eigen::Vector3d& p) { return p + Eigen::Vector3d(1e-7, 1e-10, 1e-4); }

bool InBox(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (p.array() > lo.array()).all() && (p.array() < hi.array()).all();
}

struct ContainsCase {
  std::string name;
  TriangleSurface surface;
  std::function<bool(const Eigen::Vector3d&)> inside;  // analytic, at a point off the surface
  Eigen::Vector3d lo, hi;                              // the lattice
  double step;
};

std::vector<ContainsCase> ContainsCases() {
  std::vector<ContainsCase> c;
  c.push_back({"unit cube", BoxSurface({0, 0, 0}, {1, 1, 1}),
               [](const Eigen::Vector3d& p) { return InBox(p, {0, 0, 0}, {1, 1, 1}); }, {-0.25, -0.25, -0.25},
               {1.25, 1.25, 1.25}, 0.25});
  c.push_back({"octahedron", Octahedron(),
               [](const Eigen::Vector3d& p) { return p.cwiseAbs().sum() < 1; }, {-1.25, -1.25, -1.25},
               {1.25, 1.25, 1.25}, 0.25});
  c.push_back({"octahedron subdivided", Octahedron(2),
               [](const Eigen::Vector3d& p) { return p.cwiseAbs().sum() < 1; }, {-1.25, -1.25, -1.25},
               {1.25, 1.25, 1.25}, 0.125});
  c.push_back({"L prism (concave)", Tessellated(TessellatePrism(LPrism(), {})),
               [](const Eigen::Vector3d& p) {
                 return p.z() > 0 && p.z() < 1 && ((p.x() > 0 && p.x() < 2 && p.y() > 0 && p.y() < 1) ||
                                                   (p.x() > 0 && p.x() < 1 && p.y() > 0 && p.y() < 2));
               },
               {-0.25, -0.25, -0.25}, {2.25, 2.25, 1.25}, 0.25});
  {
    TriangleSurface s;
    AddBox(s, {0, 0, 0}, {4, 4, 4});
    AddBox(s, {1, 1, 1}, {3, 3, 3}, true);
    c.push_back({"box with a cavity", s,
                 [](const Eigen::Vector3d& p) { return InBox(p, {0, 0, 0}, {4, 4, 4}) && !InBox(p, {1, 1, 1}, {3, 3, 3}); },
                 {-0.5, -0.5, -0.5}, {4.5, 4.5, 4.5}, 0.5});
  }
  {
    TriangleSurface s;  // two disjoint boxes stacked in z, touching nothing
    AddBox(s, {0, 0, 0}, {1, 1, 1});
    AddBox(s, {0, 0, 2}, {1, 1, 3});
    c.push_back({"two boxes on one vertical line", s,
                 [](const Eigen::Vector3d& p) { return InBox(p, {0, 0, 0}, {1, 1, 1}) || InBox(p, {0, 0, 2}, {1, 1, 3}); },
                 {-0.5, -0.5, -0.5}, {1.5, 1.5, 3.5}, 0.25});
  }
  return c;
}

TEST(SolidIndexContains, LatticePointsOnFacesEdgesAndVertices) {
  for (auto& c : ContainsCases()) {
    SCOPED_TRACE(c.name);
    const SolidIndex index(Checked(c.surface));
    int checked = 0, inside = 0;
    for (double x = c.lo.x(); x <= c.hi.x(); x += c.step)
      for (double y = c.lo.y(); y <= c.hi.y(); y += c.step)
        for (double z = c.lo.z(); z <= c.hi.z(); z += c.step) {
          const Eigen::Vector3d p(x, y, z);
          const bool expected = c.inside(Perturbed(p));
          ASSERT_EQ(index.Contains(p), expected) << "p = " << p.transpose();
          ++checked;
          inside += expected;
        }
    EXPECT_GT(inside, 0);
    EXPECT_LT(inside, checked);
  }
}

TEST(SolidIndexContains, RandomAndJustInsideOutside) {
  std::mt19937_64 rng(7);
  for (auto& c : ContainsCases()) {
    SCOPED_TRACE(c.name);
    const SolidIndex index(Checked(c.surface));
    const Eigen::Vector3d lo = index.bounds().min, hi = index.bounds().max, ext = hi - lo;
    std::uniform_real_distribution<double> u(-0.1, 1.1);
    for (int i = 0; i < 20000; ++i) {
      const Eigen::Vector3d p = lo + Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(ext);
      // Skip points within 1e-9 of the surface for the analytic test.
      const Eigen::Vector3d d(1e-9, 1e-9, 1e-9);
      bool same = true;
      const bool a = c.inside(p);
      for (int k = 0; k < 8 && same; ++k) {
        const Eigen::Vector3d q = p + Eigen::Vector3d(k & 1 ? d.x() : -d.x(), k & 2 ? d.y() : -d.y(), k & 4 ? d.z() : -d.z());
        same = c.inside(q) == a;
      }
      if (!same) continue;
      ASSERT_EQ(index.Contains(p), a) << "p = " << p.transpose();
    }
    // Points 1e-9 off the surface along the normal, at random spots of random triangles.
    const TriangleSurface& s = index.surface();
    std::uniform_real_distribution<double> w(0.05, 0.95);
    for (int i = 0; i < 5000; ++i) {
      const std::size_t t = rng() % s.triangle_count();
      const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                            cc = s.vertex(s.triangles[3 * t + 2]);
      double r1 = w(rng), r2 = w(rng);
      if (r1 + r2 > 1) {
        r1 = 1 - r1;
        r2 = 1 - r2;
      }
      const Eigen::Vector3d on = a + r1 * (b - a) + r2 * (cc - a);
      const Eigen::Vector3d n = (b - a).cross(cc - a).normalized();
      for (double off : {-1e-9, 1e-9}) {
        const Eigen::Vector3d p = on + off * n;
        ASSERT_EQ(index.Contains(p), off < 0) << "triangle " << t << " p = " << p.transpose();
        if (c.name == "unit cube") {
          EXPECT_EQ(c.inside(p), off < 0);
        }
      }
    }
  }
}

TEST(SolidIndexContains, TessellatedCylinders) {
  TessellateOptions opt;
  opt.chord_tolerance = 1e-3;
  // Along z: vertical walls (rays along them), ring vertices hit exactly.
  {
    auto t = TessellateCylinder({{0, 0, 0}, {0, 0, 2}, 1.0}, opt);
    ASSERT_TRUE(t.ok());
    const SolidIndex index(Checked(t->surface));
    const double dev = t->max_deviation;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1.3, 1.3), z(-0.5, 2.5);
    for (int i = 0; i < 20000; ++i) {
      const Eigen::Vector3d p(u(rng), u(rng), z(rng));
      const double rho = p.head<2>().norm();
      if (p.z() > 1e-9 && p.z() < 2 - 1e-9 && rho < 1 - dev - 1e-9) {
        ASSERT_TRUE(index.Contains(p)) << p.transpose();
      } else if (p.z() < -1e-9 || p.z() > 2 + 1e-9 || rho > 1 + 1e-9) {
        ASSERT_FALSE(index.Contains(p)) << p.transpose();
      }
    }
    // On the caps: the bottom one counts as inside, the top one not (p moved up).
    for (double a = 0; a < 2 * kPi; a += 0.1) {
      const Eigen::Vector3d b(0.9 * std::cos(a), 0.9 * std::sin(a), 0.0), top(b.x(), b.y(), 2.0);
      EXPECT_TRUE(index.Contains(b)) << b.transpose();
      EXPECT_FALSE(index.Contains(top)) << top.transpose();
    }
    // On the ring vertices, mid-height: moved by +x first, inside iff +x points into the
    // polygon's corner there: the ring (counter-clockwise) descends through the vertex.
    const std::size_t ring = t->surface.vertex_count() / 2;
    int in = 0;
    for (std::size_t i = 0; i < ring; ++i) {
      Eigen::Vector3d p = t->surface.vertex(i);
      p.z() = 1.0;
      const double prev_y = t->surface.vertex((i + ring - 1) % ring).y(), next_y = t->surface.vertex((i + 1) % ring).y();
      const bool expected = next_y < p.y() && p.y() < prev_y;
      EXPECT_EQ(index.Contains(p), expected) << "vertex " << i << " at " << p.transpose();
      in += expected;
    }
    EXPECT_GT(in, 10);
  }
  // Along x: vertical caps, the walls crossed by the rays.
  {
    auto t = TessellateCylinder({{0, 0, 0}, {2, 0, 0}, 1.0}, opt);
    ASSERT_TRUE(t.ok());
    const SolidIndex index(Checked(t->surface));
    for (double a = 0; a < 2 * kPi; a += 0.1) {
      const Eigen::Vector3d b(0.0, 0.9 * std::cos(a), 0.9 * std::sin(a)), top(2.0, b.y(), b.z());
      EXPECT_TRUE(index.Contains(b)) << b.transpose();  // moved by +x: into the solid
      EXPECT_FALSE(index.Contains(top)) << top.transpose();
    }
    EXPECT_TRUE(index.Contains({1, 0, 0}));
    EXPECT_TRUE(index.Contains({1, 0, 0.99}));
    EXPECT_FALSE(index.Contains({1, 0, 1.01}));
  }
}

double BruteDistance(const TriangleSurface& s, const Eigen::Vector3d& p) {
  // Sampled-free exact reference: the closest point on each triangle by projection and
  // edge clamping, written independently of the index (barycentric minimisation).
  double best = HUGE_VAL;
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                          c = s.vertex(s.triangles[3 * t + 2]);
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const Eigen::Vector3d q = p - n * (n.dot(p - a) / n.squaredNorm());
    const bool in = n.dot((b - a).cross(q - a)) >= 0 && n.dot((c - b).cross(q - b)) >= 0 &&
                    n.dot((a - c).cross(q - c)) >= 0;
    double d = in ? (p - q).norm() : HUGE_VAL;
    for (const auto& [e0, e1] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
      const double u = std::clamp((p - e0).dot(e1 - e0) / (e1 - e0).squaredNorm(), 0.0, 1.0);
      d = std::min(d, (p - (e0 + u * (e1 - e0))).norm());
    }
    best = std::min(best, d);
  }
  return best;
}

TEST(SolidIndexClosest, AgreesWithBruteForce) {
  TessellateOptions opt;
  opt.chord_tolerance = 1e-2;
  std::vector<std::pair<std::string, TriangleSurface>> cases = {
      {"sphere", Octahedron(3, true)},
      {"L prism", Tessellated(TessellatePrism(LPrism(), opt))},
      {"cylinder", Tessellated(TessellateCylinder({{1, 2, 3}, {0.5, -1, 2}, 0.4}, opt))},
  };
  {
    TriangleSurface s;
    AddBox(s, {0, 0, 0}, {4, 4, 4});
    AddBox(s, {1, 1, 1}, {3, 3, 3}, true);
    cases.push_back({"box with a cavity", s});
  }
  std::mt19937_64 rng(11);
  for (auto& [name, surface] : cases) {
    SCOPED_TRACE(name);
    const SolidIndex index(Checked(surface));
    const Eigen::Vector3d lo = index.bounds().min, hi = index.bounds().max, ext = hi - lo;
    for (double spread : {1.2, 5.0}) {
      std::uniform_real_distribution<double> u(0.5 - spread / 2, 0.5 + spread / 2);
      for (int i = 0; i < 1500; ++i) {
        const Eigen::Vector3d p = lo + Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(ext);
        const SurfacePoint sp = index.Closest(p);
        const double ref = BruteDistance(index.surface(), p);
        ASSERT_NEAR(sp.distance, ref, 1e-12 * (1 + ref)) << p.transpose();
        EXPECT_NEAR((sp.point - p).norm(), sp.distance, 1e-12 * (1 + ref));
        EXPECT_NEAR(sp.normal.norm(), 1.0, 1e-12);
        // The point lies on its triangle.
        const TriangleSurface& s = index.surface();
        const Eigen::Vector3d a = s.vertex(s.triangles[3 * sp.triangle]);
        EXPECT_NEAR(sp.normal.dot(sp.point - a), 0.0, 1e-12 * (1 + ext.norm()));
      }
    }
  }
}

TEST(SolidIndexClosest, AnalyticDistances) {
  {  // cube: exact
    const SolidIndex index(Checked(BoxSurface({0, 0, 0}, {1, 1, 1})));
    struct Case {
      Eigen::Vector3d p;
      double distance;
      Eigen::Vector3d point;
      Eigen::Vector3d normal;
    };
    const std::vector<Case> cases = {
        {{0.5, 0.5, 2.0}, 1.0, {0.5, 0.5, 1.0}, {0, 0, 1}},
        {{0.25, 0.5, 0.5}, 0.25, {0.0, 0.5, 0.5}, {-1, 0, 0}},
        {{0.5, -3.0, 0.5}, 3.0, {0.5, 0.0, 0.5}, {0, -1, 0}},
        {{2.0, 2.0, 2.0}, std::sqrt(3.0), {1, 1, 1}, {0, 0, 0}},  // a corner: any of its normals
        {{0.5, 0.5, 0.9}, 0.1, {0.5, 0.5, 1.0}, {0, 0, 1}},
    };
    for (const auto& c : cases) {
      const SurfacePoint sp = index.Closest(c.p);
      EXPECT_NEAR(sp.distance, c.distance, 1e-15) << c.p.transpose();
      EXPECT_NEAR((sp.point - c.point).norm(), 0.0, 1e-15) << c.p.transpose();
      if (c.normal.squaredNorm() > 0) {
        EXPECT_NEAR((sp.normal - c.normal).norm(), 0.0, 1e-15) << c.p.transpose();
      }
    }
  }
  {  // sphere-ish: the facets lie between the unit sphere and the in-radius
    const TriangleSurface s = Checked(Octahedron(4, true));
    const SolidIndex index(s);
    double inner = 1.0;  // the smallest distance of a facet plane from the centre
    for (std::size_t t = 0; t < s.triangle_count(); ++t) {
      const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                            c = s.vertex(s.triangles[3 * t + 2]);
      inner = std::min(inner, std::fabs((b - a).cross(c - a).normalized().dot(a)));
    }
    const double dev = 1 - inner;
    std::mt19937_64 rng(5);
    std::normal_distribution<double> g;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      const double r = 1.05 + 2.0 * (i % 10) / 10.0;
      const SurfacePoint sp = index.Closest(r * dir);
      EXPECT_GE(sp.distance, r - 1 - 1e-12);
      EXPECT_LE(sp.distance, r - 1 + dev + 1e-12);
      EXPECT_GT(sp.normal.dot(dir), 0.9);
    }
  }
  {  // cylinder: radial distance within the tessellation deviation
    TessellateOptions opt;
    opt.chord_tolerance = 1e-3;
    auto t = TessellateCylinder({{0, 0, -1}, {0, 0, 2}, 1.0}, opt);
    ASSERT_TRUE(t.ok());
    const SolidIndex index(Checked(t->surface));
    for (double a = 0; a < 2 * kPi; a += 0.05)
      for (double rho : {0.5, 1.5, 3.0}) {
        const Eigen::Vector3d p(rho * std::cos(a), rho * std::sin(a), 0.3);
        const SurfacePoint sp = index.Closest(p);
        const double d = std::fabs(rho - 1);
        EXPECT_GE(sp.distance, d - (rho < 1 ? t->max_deviation : 0) - 1e-12) << p.transpose();
        EXPECT_LE(sp.distance, d + (rho > 1 ? t->max_deviation : 0) + 1e-12) << p.transpose();
      }
  }
}

TEST(SolidIndexClosestInPlane, BoxRimsAndCuts) {
  const SolidIndex box(Checked(BoxSurface({0, 0, 0}, {2, 1, 3})));
  struct Case {
    std::string name;
    Eigen::Vector3d p;
    int axis;
    double c;
    double distance;          // < 0: nullopt
    Eigen::Vector3d point;    // NaN x: not checked
  };
  const double nan = std::nan("");
  const std::vector<Case> cases = {
      {"top rim from inside the face", {0.2, 0.5, 3}, 2, 3.0, 0.2, {0, 0.5, 3}},
      {"top rim from above", {0.3, 0.5, 5}, 2, 3.0, std::sqrt(0.09 + 4), {0, 0.5, 3}},
      {"top rim near a corner", {2.5, 1.5, 3}, 2, 3.0, std::sqrt(0.5), {2, 1, 3}},
      {"mid cut", {1, 0.4, 1.5}, 2, 1.5, 0.4, {1, 0, 1.5}},
      {"side face plane x = 2", {3, 0.5, 1}, 0, 2.0, std::sqrt(1 + 0.25), {nan, 0, 0}},
      {"bottom", {1.0, 0.5, 0}, 2, 0.0, 0.5, {nan, 0, 0}},
      {"plane above", {0, 0, 0}, 2, 10.0, -1, {nan, 0, 0}},
      {"plane beside", {0, 0, 0}, 0, -1e-300, -1, {nan, 0, 0}},
      {"NaN plane", {0, 0, 0}, 1, nan, -1, {nan, 0, 0}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto sp = box.ClosestInPlane(c.p, c.axis, c.c);
    if (c.distance < 0) {
      EXPECT_FALSE(sp.has_value());
      continue;
    }
    ASSERT_TRUE(sp.has_value());
    EXPECT_NEAR(sp->distance, c.distance, 1e-15);
    EXPECT_EQ(sp->point[c.axis], c.c);
    if (!std::isnan(c.point.x())) {
      EXPECT_NEAR((sp->point - c.point).norm(), 0.0, 1e-15);
    }
  }
  // Octahedron cut by x = 0.5: the square |y| + |z| = 0.5.
  const SolidIndex oct(Checked(Octahedron(1)));
  for (double x : {0.5, 0.25, -0.75}) {
    const auto sp = oct.ClosestInPlane({x, 0, 0}, 0, x);
    ASSERT_TRUE(sp.has_value());
    EXPECT_NEAR(sp->distance, (1 - std::fabs(x)) / std::sqrt(2.0), 1e-14);
    EXPECT_EQ(sp->point.x(), x);
  }
  // Through the vertex (1, 0, 0) only: a single point.
  const auto tip = oct.ClosestInPlane({1, 3, 4}, 0, 1.0);
  ASSERT_TRUE(tip.has_value());
  EXPECT_EQ(tip->point, Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(tip->distance, 5.0, 1e-15);
  // Property on a sphere: the cut point is on the plane, no closer than the free closest
  // point, and lies on its triangle.
  const SolidIndex sphere(Checked(Octahedron(3, true)));
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  const TriangleSurface& s = sphere.surface();
  for (int i = 0; i < 3000; ++i) {
    const int axis = i % 3;
    // Half the planes through vertex coordinates exactly (vertices on the plane).
    const double c = i % 2 ? s.vertex(rng() % s.vertex_count())[axis] : u(rng) / 1.6;
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const auto sp = sphere.ClosestInPlane(p, axis, c);
    ASSERT_TRUE(sp.has_value());
    EXPECT_EQ(sp->point[axis], c);
    EXPECT_GE(sp->distance, sphere.Closest(p).distance - 1e-12);
    const Eigen::Vector3d a = s.vertex(s.triangles[3 * sp->triangle]);
    EXPECT_NEAR(sp->normal.dot(sp->point - a), 0.0, 1e-12);
  }
}

TEST(SolidIndexClosestOnLine, BoxAndOctahedron) {
  const SolidIndex box(Checked(BoxSurface({0, 0, 0}, {2, 1, 3})));
  const SolidIndex oct(Checked(Octahedron()));
  struct Case {
    std::string name;
    const SolidIndex* index;
    Eigen::Vector3d p;
    int a0;
    double c0;
    int a1;
    double c1;
    double distance;  // < 0: nullopt
    Eigen::Vector3d point;
  };
  const std::vector<Case> cases = {
      {"through the box, to the bottom", &box, {1, 0.5, 1}, 0, 1.0, 1, 0.5, 1.0, {1, 0.5, 0}},
      {"through the box, to the top", &box, {1, 0.5, 2.5}, 1, 0.5, 0, 1.0, 0.5, {1, 0.5, 3}},
      {"in the face x = 0", &box, {-1, 0.5, 1.2}, 0, 0.0, 1, 0.5, 1.0, {0, 0.5, 1.2}},
      {"in the face y = 1, along x", &box, {0.7, 2, 2}, 1, 1.0, 2, 2.0, 1.0, {0.7, 1, 2}},
      {"along an edge", &box, {-1, -1, 1.2}, 0, 0.0, 1, 0.0, std::sqrt(2.0), {0, 0, 1.2}},
      {"beyond an edge's end", &box, {0, 0, 5}, 0, 0.0, 1, 0.0, 2.0, {0, 0, 3}},
      {"missing", &box, {0, 0, 0}, 0, 5.0, 1, 5.0, -1, {0, 0, 0}},
      {"same axis twice", &box, {0, 0, 0}, 0, 1.0, 0, 1.0, -1, {0, 0, 0}},
      {"NaN coordinate", &box, {0, 0, 0}, 0, std::nan(""), 1, 0.5, -1, {0, 0, 0}},
      {"octahedron axis", &oct, {0.3, 0, 0}, 1, 0.0, 2, 0.0, 0.7, {1, 0, 0}},
      {"octahedron face", &oct, {0.25, 0.25, 0.1}, 0, 0.25, 1, 0.25, 0.4, {0.25, 0.25, 0.5}},
      {"octahedron edge point", &oct, {0.5, 0.1, 0}, 0, 0.5, 2, 0.0, 0.4, {0.5, 0.5, 0}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto sp = c.index->ClosestOnLine(c.p, c.a0, c.c0, c.a1, c.c1);
    if (c.distance < 0) {
      EXPECT_FALSE(sp.has_value());
      continue;
    }
    ASSERT_TRUE(sp.has_value());
    EXPECT_NEAR(sp->distance, c.distance, 1e-15);
    EXPECT_NEAR((sp->point - c.point).norm(), 0.0, 1e-15) << sp->point.transpose();
    EXPECT_EQ(sp->point[c.a0], c.c0);
    EXPECT_EQ(sp->point[c.a1], c.c1);
  }
}

TEST(SolidIndexAxisFacePlanes, PrismWithArcsAndNearPlanes) {
  {
    const Prism p = testing::Racetrack(94, 294, 0, 200, 50, 100, 200);  // the TEAM 7 coil's outer outline
    TessellateOptions opt;
    opt.chord_tolerance = 1e-3;
    auto t = TessellatePrism(p, opt);
    ASSERT_TRUE(t.ok());
    const SolidIndex index(Checked(t->surface));
    EXPECT_NEAR(index.volume(), t->exact_volume, 4 * 0.5 * kPi * 50 * t->max_deviation * 100);
    const auto planes = index.AxisFacePlanes();
    const std::vector<std::pair<int, double>> expected = {{0, 94}, {0, 294}, {1, 0}, {1, 200}, {2, 100}, {2, 200}};
    ASSERT_EQ(planes.size(), expected.size());
    const double cap_area = PolygonSignedArea(OutlinePolygon(p, opt).value());  // the polygon's area
    for (std::size_t i = 0; i < planes.size(); ++i) {
      EXPECT_EQ(planes[i].axis, expected[i].first) << i;
      EXPECT_EQ(planes[i].coordinate, expected[i].second) << i;
      EXPECT_TRUE(planes[i].exact) << i;
      EXPECT_NEAR(planes[i].area, planes[i].axis == 2 ? cap_area : 100.0 * 100.0, 1e-9 * cap_area) << i;
    }
  }
  {
    // A box whose top has one vertex raised by 1e-12: a near plane, not exact.
    TriangleSurface s = BoxSurface({0, 0, 0}, {1, 1, 1});
    s.vertices[3 * 5 + 2] += 1e-12;
    const SolidIndex index(Checked(s));
    const auto planes = index.AxisFacePlanes();
    ASSERT_EQ(planes.size(), 6u);
    EXPECT_EQ(planes[5].axis, 2);
    EXPECT_FALSE(planes[5].exact);
    EXPECT_NEAR(planes[5].coordinate, 1.0, 1e-12);
    EXPECT_NEAR(planes[5].area, 1.0, 1e-9);
    for (int i = 0; i < 5; ++i) EXPECT_TRUE(planes[i].exact) << i;
    EXPECT_TRUE(planes[4].exact);
  }
  {
    // A thin plate: its rim faces drop out below the area fraction.
    const SolidIndex index(Checked(BoxSurface({0, 0, 0}, {1, 1, 1e-3})));
    EXPECT_EQ(index.AxisFacePlanes(0.5, 1e-4).size(), 6u);
    const auto big = index.AxisFacePlanes(0.5, 1e-3);
    ASSERT_EQ(big.size(), 2u);
    EXPECT_EQ(big[0].coordinate, 0.0);
    EXPECT_EQ(big[1].coordinate, 1e-3);
    EXPECT_NEAR(index.area(), 2 + 4e-3, 1e-12);
    EXPECT_NEAR(index.volume(), 1e-3, 1e-15);
  }
  {
    // A tessellated oblique cylinder has no axis planes at all.
    TessellateOptions opt;
    auto t = TessellateCylinder({{0, 0, 0}, {1, 1, 1}, 0.5}, opt);
    ASSERT_TRUE(t.ok());
    const SolidIndex index(Checked(t->surface));
    EXPECT_TRUE(index.AxisFacePlanes().empty());
  }
}

TEST(SolidIndex, ConcurrentQueriesMatchSequential) {
  const SolidIndex index(Checked(Octahedron(4, true)));
  std::vector<Eigen::Vector3d> pts;
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-1.3, 1.3);
  for (int i = 0; i < 4000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  const auto run = [&](std::size_t i) {
    const int axis = static_cast<int>(i % 3);
    const double c = 0.125 * static_cast<double>(i % 5);
    const auto cut = index.ClosestInPlane(pts[i], axis, c);
    const auto line = index.ClosestOnLine(pts[i], axis, c, (axis + 1) % 3, 0.25);
    return std::tuple<bool, double, double, double>(index.Contains(pts[i]), index.Closest(pts[i]).distance,
                                                    cut ? cut->distance : -1.0, line ? line->distance : -1.0);
  };
  std::vector<std::tuple<bool, double, double, double>> seq(pts.size()), par(pts.size());
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (std::size_t i = static_cast<std::size_t>(t); i < pts.size(); i += 4) par[i] = run(i);
    });
  for (auto& th : threads) th.join();
  for (std::size_t i = 0; i < pts.size(); ++i) seq[i] = run(i);
  EXPECT_EQ(seq, par);
}

// Timings (not run by default): --gtest_also_run_disabled_tests --gtest_filter=*Timing*
TEST(SolidIndex, DISABLED_Timing) {
  using Clock = std::chrono::steady_clock;
  const auto seconds = [](Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); };
  TessellateOptions opt;
  opt.chord_tolerance = 1e-9;
  std::vector<std::pair<std::string, TriangleSurface>> cases = {{"sphere", Octahedron(5, true)}};
  for (int segments : {2500, 5000}) {  // 10,000 and 20,000 triangles, walls of 1:800 slivers
    opt.max_segments = segments;
    cases.push_back({"oblique cylinder", Tessellated(TessellateCylinder({{0, 0, 0}, {0.3, 0.2, 1.0}, 0.5}, opt))});
  }
  for (const auto& [name, surface] : cases) {
    auto start = Clock::now();
    const SolidIndex index(surface);
    const double build = seconds(start);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(-0.1, 1.1);
    const Eigen::Vector3d lo = index.bounds().min, ext = index.bounds().max - lo;
    std::vector<Eigen::Vector3d> pts(1'000'000), near(100'000);
    for (auto& p : pts) p = lo + Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(ext);
    for (std::size_t i = 0; i < near.size(); ++i) {  // within 2% of the size from the surface
      const SurfacePoint sp = index.Closest(pts[i]);
      near[i] = sp.point + 0.02 * ext.norm() * (u(rng) - 0.5) * sp.normal;
    }
    start = Clock::now();
    std::size_t in = 0;
    for (const auto& p : pts) in += index.Contains(p);
    const double contains = seconds(start);
    start = Clock::now();
    double sum = 0;
    for (std::size_t i = 0; i < 100'000; ++i) sum += index.Closest(pts[i]).distance;
    const double closest = seconds(start);
    start = Clock::now();
    for (const auto& p : near) sum += index.Closest(p).distance;
    const double closest_near = seconds(start);
    start = Clock::now();
    for (std::size_t i = 0; i < 50'000; ++i) {
      const auto sp = index.ClosestInPlane(pts[i], 2, lo.z() + 0.25 * ext.z() * static_cast<double>(i % 4));
      sum += sp ? sp->distance : 0.0;
    }
    const double in_plane = seconds(start);
    std::printf("%s, %zu triangles: build %.3f s; 1M Contains %.3f s (%zu inside); 100k Closest %.3f s "
                "(box-uniform), 100k Closest near the surface %.3f s; 50k ClosestInPlane on 4 planes %.3f s "
                "(checksum %g)\n",
                name.c_str(), index.surface().triangle_count(), build, contains, in, closest, closest_near, in_plane,
                sum);
  }
}

}  // namespace
}  // namespace hexmesh
