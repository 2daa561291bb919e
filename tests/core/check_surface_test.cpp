// CheckSurface: closed, oriented, manifold, self-intersection-free surfaces; repairs and
// their notes; and the exact predicates it rests on.
#include "core/check_surface.h"
#include "test_surfaces.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/exact_predicates.h"

namespace hexmesh {
namespace {

using testing::AddBox;

TriangleSurface Box(Eigen::Vector3d lo = {0, 0, 0}, Eigen::Vector3d hi = {1, 1, 1}) { return testing::BoxSurface(lo, hi); }

// A closed outward tetrahedron.
void AddTetra(TriangleSurface& s, Eigen::Vector3d a, Eigen::Vector3d b, Eigen::Vector3d c, Eigen::Vector3d d) {
  const std::uint32_t base = static_cast<std::uint32_t>(s.vertex_count());
  const bool positive = (b - a).cross(c - a).dot(d - a) > 0;
  for (const auto& p : {a, b, c, d}) s.add_vertex(p);
  const std::uint32_t f[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  for (const auto& t : f) {
    if (positive)
      s.add_triangle(base + t[0], base + t[1], base + t[2]);
    else
      s.add_triangle(base + t[0], base + t[2], base + t[1]);
  }
}

// A subdivided octahedron pushed onto the unit sphere: many small, non-axis triangles.
TriangleSurface Sphere(int levels) {
  TriangleSurface s;
  const Eigen::Vector3d p[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const int f[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::function<void(Eigen::Vector3d, Eigen::Vector3d, Eigen::Vector3d, int)> rec =
      [&](Eigen::Vector3d a, Eigen::Vector3d b, Eigen::Vector3d c, int l) {
        if (l == 0) {
          s.add_triangle(s.add_vertex(a), s.add_vertex(b), s.add_vertex(c));  // merged by the check
          return;
        }
        const Eigen::Vector3d ab = (a + b).normalized(), bc = (b + c).normalized(), ca = (c + a).normalized();
        rec(a, ab, ca, l - 1);
        rec(ab, b, bc, l - 1);
        rec(ca, bc, c, l - 1);
        rec(ab, bc, ca, l - 1);
      };
  for (const auto& t : f) rec(p[t[0]], p[t[1]], p[t[2]], levels);
  return s;
}

struct Case {
  std::string name;
  std::function<TriangleSurface()> make;
  bool ok;
  std::string error_part;  // a substring of the error message, or of a note when ok
  double volume;           // when ok
  bool flipped;
  std::size_t dropped;
};

std::vector<Case> Cases() {
  std::vector<Case> c;
  c.push_back({"unit_cube", [] { return Box(); }, true, "", 1.0, false, 0});
  c.push_back({"inverted_cube", [] { TriangleSurface s; AddBox(s, {0, 0, 0}, {1, 1, 1}, true); return s; }, true,
               "inverted", 1.0, true, 0});
  c.push_back({"cube_missing_a_face",
               [] {
                 TriangleSurface s = Box();
                 s.triangles.resize(s.triangles.size() - 6);
                 return s;
               },
               false, "not closed: triangle", 0, false, 0});
  c.push_back({"one_triangle_flipped",
               [] {
                 TriangleSurface s = Box();
                 std::swap(s.triangles[1], s.triangles[2]);
                 return s;
               },
               false, "not consistently oriented: triangles", 0, false, 0});
  c.push_back({"two_overlapping_boxes",
               [] {
                 TriangleSurface s = Box();
                 AddBox(s, {0.5, 0.5, 0.5}, {1.5, 1.5, 1.5});
                 return s;
               },
               false, "intersects itself", 0, false, 0});
  c.push_back({"two_intersecting_tetrahedra",
               [] {
                 TriangleSurface s;
                 AddTetra(s, {0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 2});
                 AddTetra(s, {0.3, 0.3, 0.3}, {3, 0.2, 0.1}, {0.2, 3, 0.1}, {0.1, 0.2, 3});
                 return s;
               },
               false, "intersects itself", 0, false, 0});
  // Decision: a vertex of one shell touching another shell's face (no shared vertex) is a
  // self-intersection error: the inside is ambiguous there and fitting would pinch.
  c.push_back({"tetra_vertex_touching_cube_face",
               [] {
                 TriangleSurface s = Box();
                 AddTetra(s, {0.5, 0.5, 1.0}, {0.2, 0.2, 2}, {0.8, 0.2, 2}, {0.5, 0.8, 2});
                 return s;
               },
               false, "intersects itself", 0, false, 0});
  // Two cubes touching at a corner: the corners merge into one vertex, a pinch.
  c.push_back({"two_cubes_sharing_a_corner",
               [] {
                 TriangleSurface s = Box();
                 AddBox(s, {1, 1, 1}, {2, 2, 2});
                 return s;
               },
               false, "non-manifold vertex (1, 1, 1)", 0, false, 0});
  c.push_back({"two_cubes_sharing_an_edge",
               [] {
                 TriangleSurface s = Box();
                 AddBox(s, {1, 1, 0}, {2, 2, 1});
                 return s;
               },
               false, "non-manifold edge", 0, false, 0});
  c.push_back({"two_disjoint_cubes", [] { TriangleSurface s = Box(); AddBox(s, {2, 0, 0}, {3, 1, 1}); return s; },
               true, "", 2.0, false, 0});
  c.push_back({"cube_with_a_cavity",
               [] {
                 TriangleSurface s = Box({0, 0, 0}, {2, 2, 2});
                 AddBox(s, {0.5, 0.5, 0.5}, {1.5, 1.5, 1.5}, /*inward=*/true);
                 return s;
               },
               true, "", 7.0, false, 0});
  c.push_back({"nan_vertex",
               [] {
                 TriangleSurface s = Box();
                 s.vertices[3 * 5 + 1] = std::numeric_limits<double>::quiet_NaN();
                 return s;
               },
               false, "vertex 5 (1, NaN, 1) has a coordinate that is not finite", 0, false, 0});
  c.push_back({"infinite_vertex",
               [] {
                 TriangleSurface s = Box();
                 s.vertices[0] = -HUGE_VAL;
                 return s;
               },
               false, "vertex 0 (-Infinity, 0, 0)", 0, false, 0});
  c.push_back({"huge_coordinates", [] { return Box({0, 0, 0}, {1e10, 1, 1}); }, false, "beyond the coordinate bound",
               0, false, 0});
  c.push_back({"degenerate_triangle_dropped",
               [] {
                 TriangleSurface s = Box();
                 s.add_triangle(0, 0, 1);  // repeated vertex
                 s.add_triangle(1, 3, 1);
                 return s;
               },
               true, "dropped 2 degenerate", 1.0, false, 2});
  c.push_back({"unmerged_vertices_and_a_sphere", [] { return Sphere(4); }, true, "merged", 0, false, 0});
  c.push_back({"rotated_box",
               [] {
                 TriangleSurface s = Box({-1, -2, -3}, {1, 2, 3});
                 const double a = 0.3, b = 1.1;
                 for (std::size_t v = 0; v < s.vertex_count(); ++v) {
                   double* p = &s.vertices[3 * v];
                   const double x = std::cos(a) * p[0] - std::sin(a) * p[1], y = std::sin(a) * p[0] + std::cos(a) * p[1];
                   const double y2 = std::cos(b) * y - std::sin(b) * p[2], z2 = std::sin(b) * y + std::cos(b) * p[2];
                   p[0] = x + 100;
                   p[1] = y2;
                   p[2] = z2;
                 }
                 return s;
               },
               true, "", 48.0, false, 0});
  c.push_back({"index_out_of_range",
               [] {
                 TriangleSurface s = Box();
                 s.triangles[7] = 8;
                 return s;
               },
               false, "triangle 2 refers to vertex 8, but there are only 8 vertices", 0, false, 0});
  c.push_back({"empty", [] { return TriangleSurface{}; }, false, "no triangles", 0, false, 0});
  c.push_back({"duplicated_triangle_pair",
               [] {
                 TriangleSurface s;
                 s.add_vertex(0, 0, 0);
                 s.add_vertex(1, 0, 0);
                 s.add_vertex(0, 1, 0);
                 s.add_triangle(0, 1, 2);
                 s.add_triangle(0, 2, 1);
                 return s;
               },
               false, "encloses no volume", 0, false, 0});
  return c;
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class CheckSurfaceTable : public ::testing::TestWithParam<Case> {};

TEST_P(CheckSurfaceTable, Case) {
  const Case& c = GetParam();
  TriangleSurface s = c.make();
  auto r = CheckSurface(s, SurfaceCheckOptions{}, RunContext{});
  if (!c.ok) {
    ASSERT_FALSE(r.ok()) << "volume " << r->signed_volume;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find(c.error_part), std::string::npos) << r.error().message;
    return;
  }
  ASSERT_TRUE(r.ok()) << r.error().message;
  if (c.volume > 0) {
    EXPECT_NEAR(r->signed_volume, c.volume, 1e-9 * c.volume);
  } else {
    EXPECT_GT(r->signed_volume, 4.0);  // the sphere: inscribed, close to 4.19
    EXPECT_LT(r->signed_volume, 4.19);
  }
  EXPECT_EQ(r->flipped, c.flipped);
  EXPECT_EQ(r->dropped_degenerate, c.dropped);
  EXPECT_EQ(r->triangles, s.triangle_count());
  if (!c.error_part.empty()) {
    bool found = false;
    for (const auto& n : r->notes) found |= n.find(c.error_part) != std::string::npos;
    EXPECT_TRUE(found) << c.error_part;
  }
  // The returned surface is outward and passes again unchanged.
  TriangleSurface again = s;
  auto r2 = CheckSurface(again, SurfaceCheckOptions{}, RunContext{});
  ASSERT_TRUE(r2.ok()) << r2.error().message;
  EXPECT_FALSE(r2->flipped);
  EXPECT_EQ(r2->merged_vertices, 0u);
  EXPECT_EQ(again.triangles, s.triangles);
}

INSTANTIATE_TEST_SUITE_P(Surfaces, CheckSurfaceTable, ::testing::ValuesIn(Cases()),
                         [](const auto& info) { return info.param.name; });

TEST(CheckSurface, FiguresOfTheUnitCube) {
  TriangleSurface s = Box({1, 2, 3}, {2, 4, 6});
  auto r = CheckSurface(s, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->triangles, 12u);
  EXPECT_EQ(r->vertices, 8u);
  EXPECT_DOUBLE_EQ(r->signed_volume, 6.0);
  EXPECT_EQ(r->bbox_min, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(r->bbox_max, Eigen::Vector3d(2, 4, 6));
}

TEST(CheckSurface, OpenEdgeMessageNamesThePositions) {
  TriangleSurface s = Box();
  s.triangles.erase(s.triangles.begin(), s.triangles.begin() + 3);  // triangle (0, 2, 3) gone
  auto r = CheckSurface(s, {}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("(0, 0, 0)"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("3 open edges in all"), std::string::npos) << r.error().message;
}

TEST(CheckSurface, SelfIntersectionCheckCanBeTurnedOff) {
  TriangleSurface s = Box();
  AddBox(s, {0.5, 0.5, 0.5}, {1.5, 1.5, 1.5});
  SurfaceCheckOptions o;
  o.check_self_intersection = false;
  EXPECT_TRUE(CheckSurface(s, o, {}).ok());
}

TEST(CheckSurface, Cancelled) {
  std::atomic<bool> cancel{true};
  RunContext ctx;
  ctx.cancel = &cancel;
  TriangleSurface s = Box();
  auto r = CheckSurface(s, {}, ctx);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCancelled);
}

TEST(CheckSurface, ManyDisjointCubesStayFast) {
  TriangleSurface s;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j)
      for (int k = 0; k < 20; ++k) AddBox(s, {2.0 * i, 2.0 * j, 2.0 * k}, {2.0 * i + 1, 2.0 * j + 1, 2.0 * k + 1});
  auto r = CheckSurface(s, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(r->signed_volume, 8000.0, 1e-6);
}

// ---- the exact predicates ----

TEST(ExactPredicates, Orient3dMatchesIntegerArithmetic) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> d(-1000, 1000);
  for (int i = 0; i < 20000; ++i) {
    double p[4][3];
    std::int64_t q[4][3];
    for (int k = 0; k < 4; ++k)
      for (int a = 0; a < 3; ++a) q[k][a] = d(rng), p[k][a] = static_cast<double>(q[k][a]);
    if (i % 3 == 0)  // make d coplanar with a, b, c: d = a + (b - a) + (c - a)
      for (int a = 0; a < 3; ++a) q[3][a] = q[1][a] + q[2][a] - q[0][a], p[3][a] = static_cast<double>(q[3][a]);
    std::int64_t m[3][3];
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) m[k][a] = q[k][a] - q[3][a];
    const std::int64_t det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                             m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                             m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    const int expect = det > 0 ? 1 : (det < 0 ? -1 : 0);
    ASSERT_EQ(detail::Orient3dExact(p[0], p[1], p[2], p[3]), expect);
    ASSERT_EQ(detail::Orient3dLeibniz(p[0], p[1], p[2], p[3]), expect);
    const std::int64_t det2 = (q[0][0] - q[2][0]) * (q[1][1] - q[2][1]) - (q[0][1] - q[2][1]) * (q[1][0] - q[2][0]);
    ASSERT_EQ(detail::Orient2dLeibniz(p[0], p[1], p[2]), det2 > 0 ? 1 : (det2 < 0 ? -1 : 0));
    ASSERT_EQ(detail::Orient2dExact(p[0], p[1], p[2]), det2 > 0 ? 1 : (det2 < 0 ? -1 : 0));
    ASSERT_EQ(detail::Orient3d(p[0], p[1], p[2], p[3]), expect);
  }
}

TEST(ExactPredicates, NearlyCollinearPointsWhereDoublesFail) {
  // b and c on the line through a with direction (1, 1) up to rounding: the naive double
  // determinant is rounding noise; the exact one decides by the true coordinates.
  const double a[2] = {0.5, 0.5};
  for (int i = 0; i < 200; ++i) {
    const double x = 12.0 + i * std::ldexp(1.0, -50);
    const double b[2] = {x, x};
    const double c[2] = {24.0, std::nextafter(24.0, 25.0)};  // just above the line
    const double e[2] = {24.0, 24.0};                          // on it
    EXPECT_EQ(detail::Orient2d(a, c, b), detail::Orient2dExact(a, c, b));
    EXPECT_EQ(detail::Orient2d(a, b, e), 0);
    EXPECT_EQ(detail::Orient2d(a, e, c), 1);
  }
  // Points offset by one unit in the last place from a plane.
  const double p0[3] = {0.1, 0.2, 0.3}, p1[3] = {1.1, 0.2, 0.3}, p2[3] = {0.1, 1.2, 0.3};
  const double above[3] = {0.7, 0.7, std::nextafter(0.3, 1.0)}, on[3] = {0.7, 0.7, 0.3};
  EXPECT_EQ(detail::Orient3d(p0, p1, p2, on), 0);
  EXPECT_EQ(detail::Orient3d(p0, p1, p2, above), -detail::Orient3d(p0, p2, p1, above));
  EXPECT_NE(detail::Orient3d(p0, p1, p2, above), 0);
}

}  // namespace
}  // namespace hexmesh

namespace hexmesh {
namespace {

// Found by fuzz_check_surface: a vertex used only by a dropped degenerate triangle stayed
// in the output, so a second check renumbered the vertices.
TEST(CheckSurface, VerticesOfDroppedTrianglesAreRemoved) {
  TriangleSurface s;
  AddBox(s, {0, 0, 0}, {1, 1, 1});
  const std::uint32_t far = s.add_vertex(2, 0, 0);  // collinear with vertices 0 and 1
  s.add_triangle(0, 1, far);
  auto r = CheckSurface(s, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->dropped_degenerate, 1u);
  EXPECT_EQ(s.vertex_count(), 8u);
  TriangleSurface again = s;
  ASSERT_TRUE(CheckSurface(again, {}, {}).ok());
  EXPECT_EQ(again.triangles, s.triangles);
  EXPECT_EQ(again.vertices, s.vertices);
}

}  // namespace
}  // namespace hexmesh
