// Boundary fitting on curved and slanted bodies, checked by analytic geometry independent of the
// core: every material volume against the exact one, every interface node against the true
// surface (closed-form distances), conformity, positive Jacobians, tagged boundary quads.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "core/edge_slide.h"
#include "core/hex_numbering.h"
#include "core/pipeline.h"
#include "core/quality.h"
#include "mesh_checks.h"
#include "test_surfaces.h"

namespace hexmesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Distance of p from the surface of the cylinder (base, axis, radius): closed form.
double CylinderDistance(const Cylinder& c, const Eigen::Vector3d& p) {
  const double len = c.axis.norm();
  const Eigen::Vector3d u = c.axis / len;
  const double t = (p - c.base).dot(u);
  const double r = ((p - c.base) - t * u).norm();
  const double dr = r - c.radius;           // > 0 outside the mantle
  const double dz = std::abs(t - 0.5 * len) - 0.5 * len;  // > 0 beyond a cap
  if (dr <= 0 && dz <= 0) return std::min(-dr, -dz);
  return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
}

// Distance of a 2D point from a racetrack outline (a rounded rectangle: x0..x1, y0..y1, corner
// radius rad), negative inside.
double RacetrackSigned(double x0, double x1, double y0, double y1, double rad, double x, double y) {
  const double cx = std::clamp(x, x0 + rad, x1 - rad), cy = std::clamp(y, y0 + rad, y1 - rad);
  const double dx = std::abs(x - cx), dy = std::abs(y - cy);
  const bool in_core = x >= x0 + rad && x <= x1 - rad && y >= y0 + rad && y <= y1 - rad;
  if (in_core) return -(rad + std::min({x - x0 - rad, x1 - rad - x, y - y0 - rad, y1 - rad - y}));
  return std::hypot(dx, dy) - rad;
}

// Distance from a racetrack prism (z0..z1) surface.
double RacetrackPrismDistance(double x0, double x1, double y0, double y1, double rad, double z0, double z1,
                              const Eigen::Vector3d& p) {
  const double d2 = RacetrackSigned(x0, x1, y0, y1, rad, p.x(), p.y());
  const double dz = std::abs(p.z() - 0.5 * (z0 + z1)) - 0.5 * (z1 - z0);
  if (d2 <= 0 && dz <= 0) return std::min(-d2, -dz);
  return std::hypot(std::max(d2, 0.0), std::max(dz, 0.0));
}

using testing::Icosphere;
using testing::Racetrack;

Model Domain(double lo, double hi, double base_size) {
  Model m;
  m.name = "fit";
  m.domain.box.min = Eigen::Vector3d::Constant(lo);
  m.domain.box.max = Eigen::Vector3d::Constant(hi);
  m.domain.material = 1;
  m.domain.name = "air";
  m.density.base_size = base_size;
  return m;
}

// A Z prism of the outline from low to high in the 40^3 box of base size 4 with one bubble of
// size 1.5 (the prisms of bench/extruded_prisms.py).
Model ZPrismInSmallBubble(const std::vector<Eigen::Vector2d>& outline, double low, double high) {
  Model m = Domain(-20, 20, 4);
  m.density.bubbles.push_back({{0, 0, 0}, 16, 1.5});
  Prism p;
  p.axis = Axis::kZ;
  p.low = low;
  p.high = high;
  p.outline = outline;
  m.bodies.push_back({"iron", 2, p});
  return m;
}

// Mean length of the hex edges at every node.
std::vector<double> LocalSizes(const HexMesh& mesh) {
  std::vector<double> sum(mesh.node_count(), 0.0);
  std::vector<int> count(mesh.node_count(), 0);
  static const int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6}, {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  for (std::size_t h = 0; h < mesh.hex_count(); ++h)
    for (const auto& e : kEdges) {
      const std::uint32_t a = mesh.hexes[8 * h + e[0]], b = mesh.hexes[8 * h + e[1]];
      const double l = (mesh.node(a) - mesh.node(b)).norm();
      sum[a] += l;
      sum[b] += l;
      ++count[a];
      ++count[b];
    }
  for (std::size_t v = 0; v < sum.size(); ++v) sum[v] = count[v] ? sum[v] / count[v] : 0.0;
  return sum;
}

// Distance from p to the segment ab.
double PointSegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + t * d - p).norm();
}

// Distance from p to the triangle abc: to its plane when the foot lies inside (barycentric
// coordinates), else to the nearest edge.
double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const Eigen::Vector3d foot = p - n * ((p - a).dot(n) / n.squaredNorm());
  const double wa = (c - b).cross(foot - b).dot(n), wb = (a - c).cross(foot - c).dot(n), wc = (b - a).cross(foot - a).dot(n);
  if (wa >= 0 && wb >= 0 && wc >= 0) return (foot - p).norm();
  return std::min({PointSegmentDistance(p, a, b), PointSegmentDistance(p, b, c), PointSegmentDistance(p, c, a)});
}

// Volume enclosed by a closed outward triangle surface (divergence theorem).
double EnclosedVolume(const TriangleSurface& s) {
  double v = 0;
  for (std::size_t t = 0; t < s.triangle_count(); ++t)
    v += s.vertex(s.triangles[3 * t]).dot(s.vertex(s.triangles[3 * t + 1]).cross(s.vertex(s.triangles[3 * t + 2]))) / 6.0;
  return std::abs(v);
}

struct FitCase {
  const char* name;
  std::function<Model()> model;
  int fitted_material;  // the material whose interface nodes are checked
  // The exact volume of that material and the distance of a point from its true surface.
  double exact_volume;
  std::function<double(const Eigen::Vector3d&)> distance;
  double min_sj;  // the bar the issue sets: 0.3
};

std::vector<FitCase> Cases() {
  std::vector<FitCase> out;
  {
    Cylinder c;
    c.base = {0, 0, -10};
    c.axis = {0, 0, 20};
    c.radius = 8;
    out.push_back({"upright_cylinder",
                   [c] {
                     Model m = Domain(-20, 20, 4);
                     m.density.bubbles.push_back({{0, 0, 0}, 14, 2});
                     m.bodies.push_back({"iron", 2, c});
                     return m;
                   },
                   2, kPi * 64 * 20, [c](const Eigen::Vector3d& p) { return CylinderDistance(c, p); }, 0.3});
  }
  {
    // A cylinder along -x (its caps on x planes, the mantle curved in y and z).
    Cylinder c;
    c.base = {12, 1, -1};
    c.axis = {-24, 0, 0};
    c.radius = 7;
    out.push_back({"cylinder_along_x",
                   [c] {
                     Model m = Domain(-20, 20, 4);
                     m.density.bubbles.push_back({{0, 0, 0}, 18, 1.5});
                     m.bodies.push_back({"iron", 2, c});
                     return m;
                   },
                   2, kPi * 49 * 24, [c](const Eigen::Vector3d& p) { return CylinderDistance(c, p); }, 0.3});
  }
  {
    // A racetrack coil (TEAM 7's shape, scaled): outer outline with arcs of radius 10, an air
    // prism with arcs of radius 5 inside it.
    out.push_back({"racetrack_coil",
                   [] {
                     Model m = Domain(-10, 60, 5);
                     m.density.bubbles.push_back({{20, 20, 10}, 30, 2});
                     m.bodies.push_back({"coil", 3, Racetrack(0, 40, 0, 40, 10, 5, 15)});
                     m.bodies.push_back({"air", 1, Racetrack(5, 35, 5, 35, 5, 5, 15)});
                     return m;
                   },
                   3, 10 * ((1600 - (4 - kPi) * 100) - (900 - (4 - kPi) * 25)),
                   [](const Eigen::Vector3d& p) {
                     return std::min(RacetrackPrismDistance(0, 40, 0, 40, 10, 5, 15, p),
                                     RacetrackPrismDistance(5, 35, 5, 35, 5, 5, 15, p));
                   },
                   0.3});
  }
  {
    // A wedge pole tip: a prism (axis Y) whose outline has a slanted edge.
    out.push_back({"wedge",
                   [] {
                     Model m = Domain(0, 40, 4);
                     m.density.bubbles.push_back({{20, 20, 20}, 20, 2});
                     Prism p;
                     p.axis = Axis::kY;
                     p.low = 10;
                     p.high = 30;
                     // (u, v) = (z, x): a trapezoid, narrower at the top.
                     p.outline = {{8, 8}, {24, 14}, {24, 26}, {8, 32}};  // counter-clockwise
                     m.bodies.push_back({"iron", 2, p});
                     return m;
                   },
                   2, 20 * 0.5 * (24 + 12) * 16,
                   [](const Eigen::Vector3d& p) {
                     // Signed distances to the four side planes and the two caps of the wedge.
                     auto plane = [&](Eigen::Vector2d a, Eigen::Vector2d b) {  // (z, x) edge a->b, inside on the left
                       const Eigen::Vector2d d = (b - a).normalized(), q(p.z() - a.x(), p.x() - a.y());
                       return -(d.x() * q.y() - d.y() * q.x());
                     };
                     std::vector<double> s = {plane({8, 8}, {24, 14}), plane({24, 14}, {24, 26}), plane({24, 26}, {8, 32}),
                                              plane({8, 32}, {8, 8}), 10 - p.y(), p.y() - 30};
                     double inside = -1e300;
                     for (double v : s) inside = std::max(inside, v);
                     if (inside <= 0) return -inside;
                     return inside;  // only used on nodes near the surface: good enough outside
                   },
                   0.3});
  }
  {
    // A prism with a slanted quadrilateral outline (no edge on an axis, so none of its
    // corners on a DRM plane) through the box, both caps on domain sides: the 2.5D method's
    // wall nodes nearest the corners go onto them (projected alone they cut the corners off:
    // -1.2 % of the volume), the padding copies of hexes flat at a node on a straight wall
    // are set off (they stayed on the wall, and the hexes flat), and the lattice at the
    // sides has no transition within the footprint (CapsOnSides).
    const std::vector<Eigen::Vector2d> quad = {{-6.7, -4.3}, {6.3, -2.3}, {4.3, 6.7}, {-4.7, 4.7}};  // counter-clockwise
    double area = 0;
    for (std::size_t i = 0; i < quad.size(); ++i) {
      const Eigen::Vector2d& a = quad[i];
      const Eigen::Vector2d& b = quad[(i + 1) % quad.size()];
      area += 0.5 * (a.x() * b.y() - a.y() * b.x());
    }
    out.push_back({"slanted_quadrilateral_prism",
                   [quad] { return ZPrismInSmallBubble(quad, -20, 20); },
                   2, area * 40,
                   [quad](const Eigen::Vector3d& p) {
                     // Convex: the largest signed distance to the side lines (outward positive).
                     double inside = -1e300;
                     for (std::size_t i = 0; i < quad.size(); ++i) {
                       const Eigen::Vector2d a = quad[i], d = (quad[(i + 1) % quad.size()] - a).normalized();
                       const Eigen::Vector2d q(p.x() - a.x(), p.y() - a.y());
                       inside = std::max(inside, -(d.x() * q.y() - d.y() * q.x()));
                     }
                     return std::abs(inside);  // only used on nodes near the walls
                   },
                   0.3});
  }
  {
    // A closed triangle surface that is no extrusion (the general 3D fitting): a sphere-like
    // icosphere of 1280 triangles. Its true surface is the triangles themselves.
    const SurfaceSolid ball = Icosphere({0.5, -0.3, 0.2}, 11, 3, false);
    out.push_back({"icosphere_surface",
                   [ball] {
                     Model m = Domain(-16, 16, 3);  // cells of 1: 11 across the radius
                     m.density.bubbles.push_back({{0, 0, 0}, 15, 1.01});
                     m.bodies.push_back({"iron", 2, ball});
                     return m;
                   },
                   2, EnclosedVolume(ball.surface),
                   [ball](const Eigen::Vector3d& p) {
                     double best = 1e300;  // brute force over the triangles: independent of SolidIndex
                     const TriangleSurface& s = ball.surface;
                     for (std::size_t t = 0; t < s.triangle_count(); ++t) {
                       const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                                             c = s.vertex(s.triangles[3 * t + 2]);
                       best = std::min(best, PointTriangleDistance(p, a, b, c));
                     }
                     return best;
                   },
                   0.3});
  }
  return out;
}

class FitBoundariesCase : public ::testing::TestWithParam<FitCase> {};

TEST_P(FitBoundariesCase, MeetsTheIssueBars) {
  const FitCase& c = GetParam();
  const Model m = c.model();
  const auto r = GenerateMesh(m, {}, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  const HexMesh& mesh = r->mesh;
  EXPECT_EQ(testing::CheckConformity(mesh, m.domain.box), "");
  // Positive Jacobians and the scaled-Jacobian bar, recomputed here.
  double min_sj = 1.0;
  for (double sj : ScaledJacobians(mesh)) min_sj = std::min(min_sj, sj);
  EXPECT_GE(min_sj, c.min_sj) << c.name;
  EXPECT_NEAR(min_sj, r->quality.scaled_jacobian.min, 1e-12);
  // Volumes: the fitted material within 0.5 % of the exact volume; all materials add up to the
  // domain (no gaps, no overlaps).
  const auto vol = testing::MeshMaterialVolumes(mesh);
  EXPECT_NEAR(vol.at(c.fitted_material), c.exact_volume, 0.005 * c.exact_volume) << c.name;
  double total = 0;
  for (const auto& [mat, v] : vol) total += v;
  EXPECT_NEAR(total, (m.domain.box.max - m.domain.box.min).prod(), 1e-9 * total);
  // The report's volume error agrees with the independent one.
  bool reported = false;
  for (const MaterialVolumeError& e : r->fit.volumes)
    if (e.material == c.fitted_material) {
      reported = true;
      EXPECT_TRUE(e.exact_known);
      EXPECT_NEAR(e.exact_volume, c.exact_volume, 1e-3 * c.exact_volume);
      EXPECT_NEAR(e.mesh_volume, vol.at(c.fitted_material), 1e-9 * e.mesh_volume);
    }
  EXPECT_TRUE(reported);
  // Interface nodes (shared by a hex of the fitted material and one of another) lie on the true
  // surface within 1 % of the local size.
  std::vector<char> in_mat(mesh.node_count(), 0), in_other(mesh.node_count(), 0);
  for (std::size_t h = 0; h < mesh.hex_count(); ++h)
    for (int k = 0; k < 8; ++k) (mesh.hex_material[h] == c.fitted_material ? in_mat : in_other)[mesh.hexes[8 * h + k]] = 1;
  const std::vector<double> size = LocalSizes(mesh);
  double worst = 0;
  std::size_t interface_nodes = 0;
  for (std::size_t v = 0; v < mesh.node_count(); ++v) {
    if (!in_mat[v] || !in_other[v]) continue;
    const Eigen::Vector3d p = mesh.node(v);
    bool on_domain = false;
    for (int a = 0; a < 3; ++a) on_domain |= p[a] == m.domain.box.min[a] || p[a] == m.domain.box.max[a];
    if (on_domain) continue;
    ++interface_nodes;
    const double rel = c.distance(p) / size[v];
    if (rel > 0.01 && std::getenv("FIT_TEST_VERBOSE"))
      std::printf("far node %zu (%g %g %g) rel %g\n", v, p.x(), p.y(), p.z(), rel);
    worst = std::max(worst, rel);
  }
  EXPECT_GT(interface_nodes, 50u);
  EXPECT_LE(worst, 0.01) << c.name;
  EXPECT_LE(r->fit.max_distance_relative, 0.01);
  EXPECT_GT(r->fit.interface_nodes, 0u);
  EXPECT_GT(r->fit.padding_hexes, 0u);
  // Every interface quad's nodes are interface nodes; the tags name both materials.
  for (std::size_t q = 0; q < mesh.quad_count(); ++q) {
    const int tag = mesh.quad_tag[q];
    const auto t = std::find_if(mesh.boundary_tags.begin(), mesh.boundary_tags.end(),
                                [&](const BoundaryTag& b) { return b.id == tag; });
    ASSERT_NE(t, mesh.boundary_tags.end());
    if (t->side >= 0 || (t->material_a != c.fitted_material && t->material_b != c.fitted_material)) continue;
    for (int k = 0; k < 4; ++k) {
      const std::uint32_t v = mesh.quads[4 * q + k];
      EXPECT_TRUE(in_mat[v] && in_other[v]) << "quad " << q;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, FitBoundariesCase, ::testing::ValuesIn(Cases()),
                         [](const ::testing::TestParamInfo<FitCase>& i) { return std::string(i.param.name); });

// Prisms whose outline corners lie on no DRM plane: the slanted quadrilateral of Cases()
// (through the box) and a triangle with corners of 56 degrees (inside the box; with the
// soft-min ascent alone it needs the second fit, whose untangling keeps the corner nodes, and
// by default its first fit is kept). With the corners kept their walls
// are planes through wall nodes, so the volume is exact up to round-off (a cut corner loses
// volume), every corner line carries nodes all along the prism, and no hex is inverted.
// The triangle is no thin part (normals 124 degrees apart at its corners): it is meshed at
// the bubble's size, not refined to the tree's deepest level along its edges (1.9M hexes).
TEST(FitBoundaries, TheCornersOfAnExtrusionsOutlineAreKept) {
  const std::vector<FitCase> cases = Cases();
  const auto it = std::find_if(cases.begin(), cases.end(),
                               [](const FitCase& c) { return std::string(c.name) == "slanted_quadrilateral_prism"; });
  ASSERT_NE(it, cases.end());
  const Model triangle = ZPrismInSmallBubble({{-6.3, -5.1}, {7.2, -3.3}, {-1.1, 8.4}}, -8, 8);
  const double tri_area = 0.5 * std::abs((7.2 + 6.3) * (8.4 + 5.1) - (-1.1 + 6.3) * (-3.3 + 5.1));
  struct Run {
    Model m;
    double exact;
    bool refitted;  // the case needs the second fit
    GenerateOptions options;
  };
  // The triangle needs the second fit when the improvement stage climbs by the soft-min alone
  // (its first fit, improved with the active set too, ends at 0.347 and is kept).
  GenerateOptions soft_min_only;
  soft_min_only.improve.ascent = Ascent::kSoftMin;
  soft_min_only.improve.polish = Polish::kOff;  // the polish would take the first fit past the bar
  for (const Run& k : {Run{it->model(), it->exact_volume, false, {}}, Run{triangle, tri_area * 16, true, soft_min_only},
                       Run{triangle, tri_area * 16, false, {}}}) {
    const Prism& p = std::get<Prism>(k.m.bodies[0].shape);
    const auto r = GenerateMesh(k.m, k.options, {});
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_NEAR(testing::MeshMaterialVolumes(r->mesh).at(2), k.exact, 1e-9 * k.exact) << p.outline.size();
    EXPECT_EQ(r->fit.extruded_untangled, k.refitted) << p.outline.size();
    double worst = 1.0;
    for (double sj : ScaledJacobians(r->mesh)) worst = std::min(worst, sj);
    EXPECT_GT(worst, 0.0) << p.outline.size();
    EXPECT_LT(r->mesh.hex_count(), 100000u) << p.outline.size();
    EXPECT_EQ(testing::CheckConformity(r->mesh, k.m.domain.box), "");
    for (const Eigen::Vector2d& corner : p.outline) {
      std::set<double> levels;
      for (std::size_t v = 0; v < r->mesh.node_count(); ++v) {
        const Eigen::Vector3d q = r->mesh.node(v);
        if (std::hypot(q.x() - corner.x(), q.y() - corner.y()) < 1e-9) levels.insert(q.z());
      }
      EXPECT_GE(levels.size(), (p.high - p.low) / 1.5) << corner.transpose();  // cells of 4/3 and less
      EXPECT_TRUE(levels.count(p.low) && levels.count(p.high)) << corner.transpose();  // on both caps
    }
  }
}

TEST(FitBoundaries, RectilinearModelsAreLeftBitIdentical) {
  const Model m = testing::ECoreModel(false);
  GenerateOptions opt;
  opt.improve.mode = ImproveMode::kOff;
  const auto r = GenerateMesh(m, opt, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->fit.solids, 0u);
  HexMesh copy = r->mesh;
  auto fit = FitBoundaries(copy, m, r->recognition.solids, {}, {});
  ASSERT_TRUE(fit.ok());
  EXPECT_EQ(copy.xyz, r->mesh.xyz);
  EXPECT_EQ(copy.hexes, r->mesh.hexes);
  EXPECT_EQ(copy.quads, r->mesh.quads);
}

TEST(FitBoundaries, BadSurfacesAreRejectedNamingTheBody) {
  Model m = Domain(-16, 16, 4);
  SurfaceSolid s;
  s.source = "inline tetrahedron";
  s.surface.add_vertex(0, 0, 0);
  s.surface.add_vertex(5, 0, 0);
  s.surface.add_vertex(0, 5, 0);
  s.surface.add_vertex(0, 0, 5);
  s.surface.add_triangle(0, 2, 1);
  s.surface.add_triangle(0, 1, 3);
  s.surface.add_triangle(1, 2, 3);  // one face missing: open
  m.bodies.push_back({"iron", 2, s});
  const auto r = GenerateMesh(m, {}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("bodies[0] (iron)"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("open edge"), std::string::npos) << r.error().message;
}

// An octahedron (sharp edges: the 3D method's feature snapping) that the domain box cuts: the
// nodes on the box stay on it (every face used once lies on the box, and gets a quad), and the
// clipped body's volume is not claimed as known.
// An octahedron centred on the domain side x = 16 (one vertex on the side, its cut with the
// side a square).
Model OctahedronThroughTheDomain() {
  Model m = Domain(-16, 16, 2);
  SurfaceSolid s;
  s.source = "inline octahedron";
  const Eigen::Vector3d c(16, 0.3, 0.1);
  const double r = 9;
  const Eigen::Vector3d v[6] = {c + Eigen::Vector3d(r, 0, 0), c - Eigen::Vector3d(r, 0, 0), c + Eigen::Vector3d(0, r, 0),
                                c - Eigen::Vector3d(0, r, 0), c + Eigen::Vector3d(0, 0, r), c - Eigen::Vector3d(0, 0, r)};
  for (const auto& p : v) s.surface.add_vertex(p);
  const int tri[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (const auto& t : tri) s.surface.add_triangle(t[0], t[1], t[2]);
  m.bodies.push_back({"iron", 2, s});
  return m;
}

TEST(FitBoundaries, ASharpSolidCutByTheDomainKeepsTheBoxAndMakesNoVolumeClaim) {
  const Model m = OctahedronThroughTheDomain();
  const auto out = GenerateMesh(m, {}, {});
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_EQ(testing::CheckConformity(out->mesh, m.domain.box), "");
  // Every face used once (on the box) has a domain-side quad.
  std::map<std::array<std::uint32_t, 4>, int> faces;
  static const int kFaces[6][4] = {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 3, 2, 1}, {4, 5, 6, 7}};
  for (std::size_t h = 0; h < out->mesh.hex_count(); ++h)
    for (const auto& f : kFaces) {
      std::array<std::uint32_t, 4> k;
      for (int i = 0; i < 4; ++i) k[i] = out->mesh.hexes[8 * h + f[i]];
      std::sort(k.begin(), k.end());
      ++faces[k];
    }
  std::set<std::array<std::uint32_t, 4>> quads;
  for (std::size_t q = 0; q < out->mesh.quad_count(); ++q) {
    std::array<std::uint32_t, 4> k;
    for (int i = 0; i < 4; ++i) k[i] = out->mesh.quads[4 * q + i];
    std::sort(k.begin(), k.end());
    quads.insert(k);
  }
  std::size_t missing = 0;
  for (const auto& [k, n] : faces) missing += n == 1 && !quads.count(k);
  EXPECT_EQ(missing, 0u);
  for (const MaterialVolumeError& e : out->fit.volumes) EXPECT_FALSE(e.exact_known) << "material " << e.material;
}

TEST(FitBoundaries, AnInwardSurfaceIsTurnedAndMeshed) {
  Model m = Domain(-16, 16, 3);
  m.density.bubbles.push_back({{0, 0, 0}, 14, 1.01});
  const SurfaceSolid ball = Icosphere({0, 0, 0}, 11, 3, true);  // inward
  m.bodies.push_back({"iron", 2, ball});
  const auto out = GenerateMesh(m, {}, {});
  ASSERT_TRUE(out.ok()) << out.error().message;
  ASSERT_TRUE(out->recognition.solids.by_body[0]);
  EXPECT_TRUE(out->recognition.solids.by_body[0]->report.flipped);
  bool warned = false;
  for (const std::string& w : out->quality.warnings) warned = warned || w.find("inverted") != std::string::npos;
  EXPECT_TRUE(warned);
  const double exact = EnclosedVolume(ball.surface);
  EXPECT_NEAR(testing::MeshMaterialVolumes(out->mesh).at(2), exact, 0.005 * exact);
}

Cylinder MakeCylinder(const Eigen::Vector3d& base, const Eigen::Vector3d& axis, double radius) {
  Cylinder c;
  c.base = base;
  c.axis = axis;
  c.radius = radius;
  return c;
}

// An iron cylinder in an 80^3 air box of base size 4 with one bubble of size 1.34 (the
// tilted cylinders of bench/tilted_cylinders.py).
Model CylinderInBubble(const Cylinder& c) {
  Model m = Domain(-40, 40, 4);
  m.density.bubbles.push_back({{0, 0, 0}, 36, 1.34});
  m.bodies.push_back({"iron", 2, c});
  return m;
}

// An iron cylinder in a 40^3 air box of base size 4 with one bubble of size 1.5 (the
// cylinders of bench/tilted_cylinders.py --along-z).
Model CylinderInSmallBubble(const Cylinder& c) {
  Model m = Domain(-20, 20, 4);
  m.density.bubbles.push_back({{0, 0, 0}, 16, 1.5});
  m.bodies.push_back({"iron", 2, c});
  return m;
}

// Nodes where the hexes of `material` (or the others) fall into two groups or more, joined
// across the faces at the node: a pinched interface (computed here, apart from the core).
std::size_t PinchedNodes(const HexMesh& mesh, int material) {
  std::vector<std::vector<std::uint32_t>> at(mesh.node_count());
  for (std::uint32_t h = 0; h < mesh.hex_count(); ++h)
    for (int k = 0; k < 8; ++k) at[mesh.hexes[8 * h + k]].push_back(h);
  std::map<std::array<std::uint32_t, 4>, std::vector<std::uint32_t>> face_hexes;
  for (std::uint32_t h = 0; h < mesh.hex_count(); ++h)
    for (int f = 0; f < 6; ++f) {
      std::array<std::uint32_t, 4> k;
      for (int i = 0; i < 4; ++i) k[i] = mesh.hexes[8 * h + hex::kFaceCorners[f][i]];
      std::sort(k.begin(), k.end());
      face_hexes[k].push_back(h);
    }
  std::size_t pinched = 0;
  for (std::uint32_t v = 0; v < mesh.node_count(); ++v) {
    const auto& hs = at[v];
    bool mixed = false;
    for (std::uint32_t h : hs) mixed = mixed || (mesh.hex_material[h] == material) != (mesh.hex_material[hs[0]] == material);
    if (!mixed) continue;
    std::map<std::uint32_t, std::uint32_t> parent;
    for (std::uint32_t h : hs) parent[h] = h;
    std::function<std::uint32_t(std::uint32_t)> find = [&](std::uint32_t x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
    for (std::uint32_t h : hs)
      for (int f = 0; f < 6; ++f) {
        std::array<std::uint32_t, 4> k;
        for (int i = 0; i < 4; ++i) k[i] = mesh.hexes[8 * h + hex::kFaceCorners[f][i]];
        if (std::find(k.begin(), k.end(), v) == k.end()) continue;
        std::sort(k.begin(), k.end());
        for (std::uint32_t o : face_hexes[k])
          if (o != h && (mesh.hex_material[o] == material) == (mesh.hex_material[h] == material)) parent[find(o)] = find(h);
      }
    std::set<std::uint32_t> roots;
    for (std::uint32_t h : hs) roots.insert(find(h));
    pinched += roots.size() > 2;
  }
  return pinched;
}

// The largest distance of an iron/air node from the cylinder, relative to its local size.
double FarthestInterfaceNode(const HexMesh& mesh, const Cylinder& c) {
  std::vector<char> in_iron(mesh.node_count(), 0), in_air(mesh.node_count(), 0);
  for (std::size_t h = 0; h < mesh.hex_count(); ++h)
    for (int k = 0; k < 8; ++k) (mesh.hex_material[h] == 2 ? in_iron : in_air)[mesh.hexes[8 * h + k]] = 1;
  const std::vector<double> size = LocalSizes(mesh);
  double far = 0.0;
  for (std::size_t v = 0; v < mesh.node_count(); ++v)
    if (in_iron[v] && in_air[v]) far = std::max(far, CylinderDistance(c, mesh.node(v)) / size[v]);
  return far;
}

std::size_t Inverted(const HexMesh& mesh, double* worst) {
  std::size_t n = 0;
  *worst = 1.0;
  for (double sj : ScaledJacobians(mesh)) {
    n += sj <= 0.0;
    *worst = std::min(*worst, sj);
  }
  return n;
}

// GenerateMesh with one attempt (no retries) of these pillows.
Result<MeshResult> OneAttempt(const Model& m, PatchPillows pillows,
                              LocalPillowsAt at = LocalPillowsAt::kReleasedNodesAndCutTurns) {
  GenerateOptions o;
  o.fit.retries.clear();
  o.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  o.fit.patch_pillows = pillows;
  o.fit.local_pillows_at = at;
  auto out = GenerateMesh(m, o, {});
  EXPECT_TRUE(out.ok()) << out.error().message;
  return out;
}

// The defaults with no pillows in any attempt (PatchPillows::kNone, and only those retries).
GenerateOptions WithoutPillows() {
  GenerateOptions o;
  o.fit.patch_pillows = PatchPillows::kNone;
  auto& retries = o.fit.retries;
  retries.erase(std::remove_if(retries.begin(), retries.end(),
                               [](const FitAttempt& a) { return a.patch_pillows != PatchPillows::kNone; }),
                retries.end());
  return o;
}

// Case 5 of the README's 117 (the sixth of bench/tilted_cylinders.py's fixed cases): a small
// tilted cylinder in a 40^3 air box of base size 4, in a bubble of size 1.5 off the centre.
Cylinder CaseFivesCylinder() { return MakeCylinder({-6, -6, -9}, {6, 6, 12}, 5); }
Model CaseFivesModel(const Cylinder& c) {
  Model m = Domain(-20, 20, 4);
  m.density.bubbles.push_back({{-3, -3, -3}, 16, 1.5});
  m.bodies.push_back({"iron", 2, c});
  return m;
}

// A small tilted cylinder whose staircase meets itself across edges at its rims: the 3D
// method's labels are made manifold before padding, so no node of the mesh pinches the
// iron/air interface (checked here with an independent count).
TEST(FitBoundaries, ATiltedCylindersLabelsAreMadeManifold) {
  const Cylinder c = CaseFivesCylinder();
  const Model m = CaseFivesModel(c);
  const auto out = GenerateMesh(m, {}, {});
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_GT(out->fit.hexes_unpinched, 0u);  // the case has pinches to remove
  EXPECT_EQ(PinchedNodes(out->mesh, 2), 0u);
  EXPECT_EQ(testing::CheckConformity(out->mesh, m.domain.box), "");
  EXPECT_LE(FarthestInterfaceNode(out->mesh, c), 0.01);
}

// A cylinder whose axis is no coordinate axis: the 3D method, whose rims the lattice meets
// obliquely (the README's tilted cylinder, 224k hexes). With its labels made manifold and its
// poor hexes untangled no hex is inverted and the issue's bars hold (scaled Jacobian >= 0.3,
// volume within 0.5 %, interface nodes within 1 % of the local size from the cylinder);
// without untangling hexes stay inverted (the step matters), and ImproveQuality adds none.
TEST(FitBoundaries, UntanglingATiltedCylinderLeavesNoInvertedHex) {
  const Cylinder c = MakeCylinder({-10, -10, -20}, {20, 20, 40}, 12);
  const Model m = CylinderInBubble(c);
  GenerateOptions without;
  without.fit.untangling = Untangling::kOff;
  const auto off = GenerateMesh(m, without, {});
  const auto on = GenerateMesh(m, {}, {});
  ASSERT_TRUE(off.ok()) << off.error().message;
  ASSERT_TRUE(on.ok()) << on.error().message;
  EXPECT_EQ(testing::CheckConformity(on->mesh, m.domain.box), "");
  double worst_off = 1.0, worst_on = 1.0;
  const std::size_t n_off = Inverted(off->mesh, &worst_off), n_on = Inverted(on->mesh, &worst_on);
  EXPECT_GT(n_off, 0u) << "without untangling, worst " << worst_off;
  EXPECT_EQ(n_on, 0u) << "with untangling, worst " << worst_on;
  EXPECT_GE(worst_on, 0.3);
  EXPECT_LE(n_on, on->fit.inverted_after_fit);
  EXPECT_LE(n_off, off->fit.inverted_after_fit);
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  EXPECT_NEAR(testing::MeshMaterialVolumes(on->mesh).at(2), exact, 0.005 * exact);
  EXPECT_LE(FarthestInterfaceNode(on->mesh, c), 0.01);
}

// A tilted cylinder whose first attempt (the default settings alone, without the pillows)
// leaves hexes inverted
// at a pinch of its rim: the retries make it again with other settings and keep the best
// attempt, here one without an inverted hex (counted here, apart from the fit's figures).
TEST(FitBoundaries, RetriesKeepTheBestAttempt) {
  const Cylinder c = MakeCylinder({-2.98, -2.87, 0.56}, {11.96, 20.9, 8.64}, 11.67);
  const Model m = CylinderInBubble(c);
  GenerateOptions once;
  once.fit.retries.clear();
  once.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  once.fit.patch_pillows = PatchPillows::kNone;  // (the case is one without the pillows)
  GenerateOptions all = once;
  all.fit.retries = GenerateOptions().fit.retries;
  all.fit_attempt_choice = FitAttemptChoice::kByFittedMesh;  // the fit's own retries
  all.lattice_retry = LatticeRetry::kOff;                     // on this lattice
  const auto first = GenerateMesh(m, once, {});
  const auto best = GenerateMesh(m, all, {});
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_TRUE(best.ok()) << best.error().message;
  EXPECT_EQ(first->fit.attempts, 1u);
  double worst_first = 1.0, worst_best = 1.0;
  // The case needs a retry: the one attempt's fit leaves hexes below the bar (that the
  // improvement stage may still raise afterwards).
  EXPECT_LT(first->fit.min_sj_after_fit, 0.3);
  Inverted(first->mesh, &worst_first);
  EXPECT_GT(best->fit.attempts, 1u);
  EXPECT_LE(best->fit.attempts, 1 + GenerateOptions().fit.retries.size());
  EXPECT_EQ(Inverted(best->mesh, &worst_best), 0u) << "worst " << worst_best;
  EXPECT_GE(worst_best, 0.3);
  EXPECT_EQ(testing::CheckConformity(best->mesh, m.domain.box), "");
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  EXPECT_NEAR(testing::MeshMaterialVolumes(best->mesh).at(2), exact, 0.005 * exact);
  EXPECT_LE(FarthestInterfaceNode(best->mesh, c), 0.01);
}

// The fit's own retries (FitAttemptChoice::kByFittedMesh) stop where GenerateMesh's do: case 5
// of the 117 (small, without the patch-wide pillows) meets the bar at its first attempt with
// every rim node held but turns cut; with LocalPillowsAt::kReleasedEdgeNodes the local-pillow
// retry is not made (it would leave the cuts), and the retry after it lets every edge node
// go, which cannot hold more: both loops stop after the one attempt. (Before, the fit's own
// loop asked whether it was done only after an attempt it made, and made the free one too.)
TEST(FitBoundaries, TheFitsOwnRetriesStopAfterSkippedOnesAsTheJudgesLoopDoes) {
  Model m = Domain(-20, 20, 4);
  m.density.bubbles.push_back({{-3, -3, -3}, 16, 1.5});
  m.bodies.push_back({"iron", 2, MakeCylinder({-6, -6, -9}, {6, 6, 12}, 5)});
  GenerateOptions o;
  o.fit.patch_pillows = PatchPillows::kNone;
  o.fit.local_pillows_at = LocalPillowsAt::kReleasedEdgeNodes;
  FitAttempt local;
  local.feature_nodes = FeatureNodes::kReleaseWherePoor;
  local.patch_pillows = PatchPillows::kAtReleasedEdgeNodes;
  FitAttempt free_nodes;
  free_nodes.feature_nodes = FeatureNodes::kFree;
  free_nodes.patch_pillows = PatchPillows::kNone;
  o.fit.retries = {local, free_nodes};
  o.lattice_retry = LatticeRetry::kOff;  // the attempts on this lattice (it keeps turns cut)
  for (const FitAttemptChoice choice : {FitAttemptChoice::kByFittedMesh, FitAttemptChoice::kByImprovedMesh}) {
    o.fit_attempt_choice = choice;
    const auto r = GenerateMesh(m, o, {});
    ASSERT_TRUE(r.ok()) << r.error().message;
    const bool by_fit = choice == FitAttemptChoice::kByFittedMesh;
    // The premise: at the bar, nothing let go, turns cut (so not done before the local retry).
    EXPECT_GE(by_fit ? r->fit.min_sj_after_fit : r->improve.min_sj_after, 0.3) << "by fit " << by_fit;
    EXPECT_EQ(r->fit.feature_nodes_released, 0u) << "by fit " << by_fit;
    EXPECT_GT(r->fit.feature_corners_cut, 0u) << "by fit " << by_fit;
    EXPECT_EQ(r->fit.attempts, 1u) << "by fit " << by_fit;
    double worst = 1.0;
    EXPECT_EQ(Inverted(r->mesh, &worst), 0u) << "by fit " << by_fit << ", worst " << worst;
  }
}

// The largest arc of the rim circle at axial position t_rim (0 or the length) between two
// interface nodes on it (within `tolerance`) that follow each other around it; infinity
// with fewer than two.
double LargestRimGap(const HexMesh& mesh, const Cylinder& c, double t_rim, double tolerance = 2e-3) {
  std::vector<char> in_iron(mesh.node_count(), 0), in_air(mesh.node_count(), 0);
  for (std::size_t h = 0; h < mesh.hex_count(); ++h)
    for (int k = 0; k < 8; ++k) (mesh.hex_material[h] == 2 ? in_iron : in_air)[mesh.hexes[8 * h + k]] = 1;
  const Eigen::Vector3d u = c.axis.normalized();
  const Eigen::Vector3d e1 = u.cross(Eigen::Vector3d::UnitX()).normalized(), e2 = u.cross(e1);
  std::vector<double> angles;
  for (std::size_t v = 0; v < mesh.node_count(); ++v) {
    if (!in_iron[v] || !in_air[v]) continue;
    const Eigen::Vector3d d = mesh.node(v) - c.base - t_rim * u;
    const double t = d.dot(u);
    const Eigen::Vector3d radial = d - t * u;
    if (std::hypot(t, radial.norm() - c.radius) <= tolerance) angles.push_back(std::atan2(radial.dot(e2), radial.dot(e1)));
  }
  if (angles.size() < 2) return std::numeric_limits<double>::infinity();
  std::sort(angles.begin(), angles.end());
  double gap = angles.front() + 2 * kPi - angles.back();
  for (std::size_t i = 1; i < angles.size(); ++i) gap = std::max(gap, angles[i] - angles[i - 1]);
  return gap * c.radius;
}

// The rim circle at axial position t_rim as the mesh follows it: its interface nodes (within
// `tolerance`) and the hex edges joining two of them. A rim that runs along mesh edges all
// around is one piece in which every node has two such edges; where it runs across a quad (a
// staircase turn cut) the two nodes beside the turn have one each, and the rim falls apart.
struct RimAlongEdges {
  std::size_t nodes = 0;
  std::size_t broken = 0;  // rim nodes not joined to exactly two others along the rim
  std::size_t pieces = 0;  // connected pieces of the rim's nodes and edges
};
RimAlongEdges FollowRim(const HexMesh& mesh, const Cylinder& c, double t_rim, double tolerance = 2e-3) {
  std::vector<char> in_iron(mesh.node_count(), 0), in_air(mesh.node_count(), 0), on_rim(mesh.node_count(), 0);
  for (std::size_t h = 0; h < mesh.hex_count(); ++h)
    for (int k = 0; k < 8; ++k) (mesh.hex_material[h] == 2 ? in_iron : in_air)[mesh.hexes[8 * h + k]] = 1;
  const Eigen::Vector3d u = c.axis.normalized();
  RimAlongEdges out;
  std::map<std::uint32_t, std::uint32_t> parent;  // union-find over the rim's nodes
  for (std::uint32_t v = 0; v < mesh.node_count(); ++v) {
    if (!in_iron[v] || !in_air[v]) continue;
    const Eigen::Vector3d d = mesh.node(v) - c.base - t_rim * u;
    const double t = d.dot(u);
    if (std::hypot(t, (d - t * u).norm() - c.radius) > tolerance) continue;
    on_rim[v] = 1;
    parent[v] = v;
    ++out.nodes;
  }
  auto root = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (std::size_t h = 0; h < mesh.hex_count(); ++h)
    for (const auto& e : hex::kEdgeCorners) {
      const std::uint32_t a = mesh.hexes[8 * h + e[0]], b = mesh.hexes[8 * h + e[1]];
      if (on_rim[a] && on_rim[b]) edges.insert(std::minmax(a, b));
    }
  std::map<std::uint32_t, int> degree;
  for (const auto& [a, b] : edges) {
    ++degree[a];
    ++degree[b];
    parent[root(a)] = root(b);
  }
  for (const auto& [v, p] : parent) {
    out.broken += degree[v] != 2;
    out.pieces += root(v) == v;
  }
  return out;
}

// The issue's bars for a cylinder fitted in `m`, measured here from the mesh: conforming,
// no inverted hex, min scaled Jacobian >= 0.3, the iron's volume within 0.5 % of the exact
// one, every interface node within 1 % of the local size from the cylinder.
void ExpectTheIssuesBars(const HexMesh& mesh, const Model& m, const Cylinder& c) {
  EXPECT_EQ(testing::CheckConformity(mesh, m.domain.box), "");
  double worst = 1.0;
  EXPECT_EQ(Inverted(mesh, &worst), 0u) << "worst " << worst;
  EXPECT_GE(worst, 0.3);
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  EXPECT_NEAR(testing::MeshMaterialVolumes(mesh).at(2), exact, 0.005 * exact);
  EXPECT_LE(FarthestInterfaceNode(mesh, c), 0.01);
}

// A tilted cylinder whose first attempt keeps the nodes on its sharp rims and its hexes above
// the bar: the report says the edges were held, and both rims carry interface nodes all
// around (at most two bubble sizes apart).
TEST(FitBoundaries, ATiltedCylindersRimsAreHeld) {
  const Cylinder c = MakeCylinder({-5, -10, -20}, {10, 20, 40}, 9);
  const Model m = CylinderInBubble(c);
  const auto out = GenerateMesh(m, {}, {});
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_TRUE(out->fit.features_held);
  double worst = 1.0;
  EXPECT_EQ(Inverted(out->mesh, &worst), 0u);
  EXPECT_GE(worst, 0.3);
  EXPECT_LE(LargestRimGap(out->mesh, c, 0.0), 2 * 1.34);
  EXPECT_LE(LargestRimGap(out->mesh, c, c.axis.norm()), 2 * 1.34);
  // Letting the nodes leave the edges instead (one attempt) loses the rims somewhere.
  GenerateOptions free_nodes;
  free_nodes.fit.feature_nodes = FeatureNodes::kFree;
  free_nodes.fit.retries.clear();
  free_nodes.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  free_nodes.restore_features = RestoreFeatures::kOff;  // the fit's own result
  const auto loose = GenerateMesh(m, free_nodes, {});
  ASSERT_TRUE(loose.ok()) << loose.error().message;
  EXPECT_FALSE(loose->fit.features_held);
  EXPECT_GT(std::max(LargestRimGap(loose->mesh, c, 0.0), LargestRimGap(loose->mesh, c, c.axis.norm())), 2 * 1.34);
  // The warning says so, and what gives another lattice.
  const auto& w = loose->quality.warnings;
  EXPECT_TRUE(std::any_of(w.begin(), w.end(), [](const std::string& s) {
    return s.find("sharp edges of the curved bodies are rounded") != std::string::npos &&
           s.find("the body moved by a fraction of a cell, or a slightly different density.baseSize") != std::string::npos;
  }));
}

// Where the kept attempt leaves places off the sharp edges, GenerateMesh meshes once more on a
// lattice with one more base cell per interval (LatticeRetry): case 5 of the 117 with one
// attempt (no retries) lets 3 rim nodes go and inverts hexes on its 10 x 10 x 10 base cells;
// on 11 x 11 x 11 its one attempt holds every rim node at the bar, so that mesh is kept, and
// it is the one the hook sees. Without the retry the first stays.
TEST(FitBoundaries, PlacesLeftOffTheSharpEdgesAreMeshedAgainOnAFinerLattice) {
  Model m = Domain(-20, 20, 4);
  m.density.bubbles.push_back({{-3, -3, -3}, 16, 1.5});
  const Cylinder c = MakeCylinder({-6, -6, -9}, {6, 6, 12}, 5);
  m.bodies.push_back({"iron", 2, c});
  GenerateOptions o;
  o.fit.retries.clear();
  GenerateOptions off = o;
  off.lattice_retry = LatticeRetry::kOff;
  const auto first = GenerateMesh(m, off, {});
  ASSERT_TRUE(first.ok()) << first.error().message;
  double worst = 1.0;
  EXPECT_GT(first->fit.feature_nodes_released, 0u);  // the premise
  EXPECT_GT(Inverted(first->mesh, &worst), 0u);
  EXPECT_EQ(first->recognition.drm.axes[0].divisions, std::vector<int>{10});
  std::size_t hook_hexes = 0;
  o.on_mesh_built = [&](const HexMesh& mesh) {
    hook_hexes = mesh.hex_count();
    return Status();
  };
  const auto again = GenerateMesh(m, o, {});
  ASSERT_TRUE(again.ok()) << again.error().message;
  for (int a = 0; a < 3; ++a) EXPECT_EQ(again->recognition.drm.axes[a].divisions, std::vector<int>{11}) << "axis " << a;
  EXPECT_EQ(again->fit.attempts, 2u);  // one on each lattice
  EXPECT_EQ(again->fit.feature_nodes_released, 0u);
  EXPECT_EQ(again->fit.feature_corners_cut, 0u);
  EXPECT_EQ(Inverted(again->mesh, &worst), 0u);
  EXPECT_GE(worst, 0.3);
  EXPECT_EQ(hook_hexes, again->mesh.hex_count());
  EXPECT_NE(hook_hexes, first->mesh.hex_count());
  EXPECT_EQ(testing::CheckConformity(again->mesh, m.domain.box), "");
  EXPECT_LE(LargestRimGap(again->mesh, c, 0.0), 2 * 1.5);
  EXPECT_LE(LargestRimGap(again->mesh, c, c.axis.norm()), 2 * 1.5);
  const auto& w = again->quality.warnings;
  ASSERT_FALSE(w.empty());
  EXPECT_NE(w.front().find("meshed on a finer lattice"), std::string::npos) << w.front();
  EXPECT_NE(w.front().find("left 3 nodes off"), std::string::npos) << w.front();
}

// A tilted cylinder whose pillowed first attempt the fit judges poor but the improvement
// stage raises above the bar with every rim node on its rim. Judged by the fitted mesh
// (FitAttemptChoice::kByFittedMesh, the control) the retries before the local pillows
// (PatchPillows::kAtReleasedEdgeNodes, which hold this case's rims too, later; left out of the
// control) end in an attempt that keeps rim nodes off the rims even after
// RestoreFeatureNodes; judged by the improved mesh (the default) an earlier attempt is kept,
// with every rim node held (both rims covered all around, measured here from the mesh).
TEST(FitBoundaries, AttemptsJudgedByTheImprovedMeshHoldTheRims) {
  const Cylinder c = MakeCylinder({24.55, 3.69, 10.49}, {-44.04, -3.5, -5.91}, 10.12);
  const Model m = CylinderInBubble(c);
  GenerateOptions by_fit;
  by_fit.fit_attempt_choice = FitAttemptChoice::kByFittedMesh;
  by_fit.lattice_retry = LatticeRetry::kOff;  // the control's attempts on this lattice
  auto& retries = by_fit.fit.retries;
  retries.erase(std::remove_if(retries.begin(), retries.end(),
                               [](const FitAttempt& a) { return a.patch_pillows == PatchPillows::kAtReleasedEdgeNodes; }),
                retries.end());
  const auto control = GenerateMesh(m, by_fit, {});
  const auto out = GenerateMesh(m, {}, {});
  ASSERT_TRUE(control.ok()) << control.error().message;
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_GT(control->fit.attempts, 1u);
  EXPECT_GT(control->fit.feature_nodes_released, 0u);
  EXPECT_LT(out->fit.attempts, control->fit.attempts);
  EXPECT_TRUE(out->fit.features_held);
  EXPECT_EQ(out->fit.feature_nodes_released, 0u);
  EXPECT_LE(LargestRimGap(out->mesh, c, 0.0), 2 * 1.34);
  EXPECT_LE(LargestRimGap(out->mesh, c, c.axis.norm()), 2 * 1.34);
  ExpectTheIssuesBars(out->mesh, m, c);
}

// A small tilted cylinder (case 5 of the README's 117) where the attempts without the
// patch-wide pillows reach a higher minimum (0.455 against 0.345) but cut staircase turns,
// so that the rims run across quads there. The attempts are judged by the nodes let go plus
// the turns cut (AttemptJudge), so a pillowed attempt is kept: both rims run along mesh edges
// all around (measured here from the mesh), at the bar. With only the attempts without
// pillows, the same measure finds the rims in as many pieces as the report counts cuts.
TEST(FitBoundaries, ATiltedCylindersRimsRunAlongMeshEdgesWhereAttemptsWithoutPillowsCutThem) {
  const Cylinder c = CaseFivesCylinder();
  const Model m = CaseFivesModel(c);
  const auto plain = GenerateMesh(m, WithoutPillows(), {});
  const auto out = GenerateMesh(m, {}, {});
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  ASSERT_TRUE(out.ok()) << out.error().message;
  std::size_t plain_pieces = 0;
  for (const double t : {0.0, c.axis.norm()}) {
    const RimAlongEdges rim = FollowRim(out->mesh, c, t);
    EXPECT_GT(rim.nodes, 20u) << "rim " << t;
    EXPECT_EQ(rim.broken, 0u) << "rim " << t;
    EXPECT_EQ(rim.pieces, 1u) << "rim " << t;
    const RimAlongEdges cut = FollowRim(plain->mesh, c, t);
    EXPECT_GT(cut.broken, 0u) << "rim " << t;
    EXPECT_GT(cut.pieces, 1u) << "rim " << t;
    plain_pieces += cut.pieces;
  }
  EXPECT_EQ(out->fit.feature_corners_cut, 0u);
  EXPECT_EQ(out->fit.feature_nodes_released, 0u);
  // Without pillows the higher minimum (the choice before the cuts were judged) ...
  EXPECT_GT(plain->quality.scaled_jacobian.min, out->quality.scaled_jacobian.min);
  EXPECT_GT(plain->fit.feature_corners_cut, 0u);
  // ... and each cut turn (or node let go) takes one node out of the rim's loop, so a rim
  // cut k times falls into k pieces (each rim is cut here, and no two cuts are neighbours):
  // the report's counts, read back from the mesh.
  EXPECT_EQ(plain_pieces, plain->fit.feature_corners_cut + plain->fit.feature_nodes_released);
  EXPECT_EQ(testing::CheckConformity(out->mesh, m.domain.box), "");
  double worst = 1.0;
  EXPECT_EQ(Inverted(out->mesh, &worst), 0u) << "worst " << worst;
  EXPECT_GE(worst, 0.3);
  EXPECT_LE(FarthestInterfaceNode(out->mesh, c), 0.01);
}

// The pillows' copies on a domain side stay on it, on the solid's cut with the side, and the
// border's nodes there are not moved along a sharp edge that leaves the side: every attempt
// with pillows (patch-wide and local) keeps the octahedron through the side conforming.
// (Before 2026-12-21 the copies went to the patch's closest point, off the side, and a local
// pillows' attempt left 32 faces used once inside the domain.)
TEST(FitBoundaries, PillowsOnASolidThroughTheDomainKeepItsSideClosed) {
  const Model m = OctahedronThroughTheDomain();
  const auto rec = RecognizeShapes(m, {}, {});
  ASSERT_TRUE(rec.ok()) << rec.error().message;
  const auto plan = PlanRefinement(m, *rec, {}, 0, {});
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  const auto built = BuildMesh(m, *plan, {});
  ASSERT_TRUE(built.ok()) << built.error().message;
  const FitOptions defaults;
  std::vector<FitAttempt> tried = {{}};  // the first attempt: patch-wide pillows
  for (const FitAttempt& a : defaults.retries)
    if (a.patch_pillows == PatchPillows::kAtReleasedEdgeNodes) tried.push_back(a);
  ASSERT_GT(tried.size(), 3u);
  for (std::size_t i = 0; i < tried.size(); ++i) {
    SCOPED_TRACE("attempt setting " + std::to_string(i));
    HexMesh mesh = *built;
    const auto fit = FitBoundaries(mesh, m, rec->solids, WithAttempt(defaults, tried[i]), {});
    ASSERT_TRUE(fit.ok()) << fit.error().message;
    EXPECT_EQ(testing::CheckConformity(mesh, m.domain.box), "");
  }
}

// The improvement stage's polish (ImproveOptions::polish) on a tilted cylinder: the fit's
// attempts stop the ascent near the bar (its pillow hexes raised just to the target hold
// their neighbours), and the second run towards 0.5 raises the worst of them. Checked against
// the same run without it: higher, from the minimum the first run ends at (the report's,
// recounted here), with the rims still held and fewer attempts (each is judged polished, so
// an earlier one reaches the target holding the rims).
TEST(FitBoundaries, ThePolishRaisesATiltedCylindersWorstHexesAndTakesFewerAttempts) {
  const Cylinder c = CaseFivesCylinder();
  const Model m = CaseFivesModel(c);
  GenerateOptions unpolished;
  unpolished.improve.polish = Polish::kOff;
  const auto plain = GenerateMesh(m, unpolished, {});
  const auto out = GenerateMesh(m, {}, {});
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  ASSERT_TRUE(out.ok()) << out.error().message;
  double worst_plain = 1.0, worst = 1.0;
  EXPECT_EQ(Inverted(plain->mesh, &worst_plain), 0u);
  EXPECT_EQ(Inverted(out->mesh, &worst), 0u);
  EXPECT_FALSE(plain->improve.polished);
  EXPECT_TRUE(out->improve.polished);
  EXPECT_NEAR(out->improve.min_sj_after, worst, 1e-12);
  EXPECT_LT(out->improve.min_sj_before_polish, worst);
  EXPECT_GT(worst, worst_plain + 0.02) << "polished " << worst << ", not " << worst_plain;
  EXPECT_GE(worst, 0.35);
  EXPECT_LT(out->fit.attempts, plain->fit.attempts);
  // The rims: held all around, each one loop of hex edges.
  EXPECT_EQ(out->fit.feature_corners_cut + out->fit.feature_nodes_released, 0u);
  for (const double t : {0.0, c.axis.norm()}) {
    const RimAlongEdges rim = FollowRim(out->mesh, c, t);
    EXPECT_GT(rim.nodes, 20u) << "rim " << t;
    EXPECT_EQ(rim.pieces, 1u) << "rim " << t;
  }
  // The geometry: conforming, the interface on the surface, the iron's volume as close as
  // without the polish (the surface nodes slide along the chords' surface: second order; this
  // small cylinder's cells, 1.5 at radius 5, keep it about 1 % off either way).
  EXPECT_EQ(testing::CheckConformity(out->mesh, m.domain.box), "");
  EXPECT_LE(FarthestInterfaceNode(out->mesh, c), 0.01);
  const double exact = M_PI * c.radius * c.radius * c.axis.norm();
  const double error = std::abs(testing::MeshMaterialVolumes(out->mesh).at(2) - exact) / exact;
  const double plain_error = std::abs(testing::MeshMaterialVolumes(plain->mesh).at(2) - exact) / exact;
  EXPECT_LE(error, plain_error + 0.001) << "polished " << error << ", not " << plain_error;
}

// The README's tilted cylinder. Without the pillows around its patches (PatchPillows::kNone)
// the lattice's staircase turns leave quads with three corners on a rim, and the fit keeps
// its hexes above the bar only by letting some rim nodes go: the rims are rounded there.
// With them (the default) every border edge gets a ring quad on each side: every rim node
// is held, and both rims carry interface nodes all around, closer than without (measured
// here from the mesh, apart from the report).
TEST(FitBoundaries, PillowsAroundThePatchesHoldATiltedCylindersRims) {
  const Cylinder c = MakeCylinder({-10, -10, -20}, {20, 20, 40}, 12);
  const Model m = CylinderInBubble(c);
  GenerateOptions without = WithoutPillows();
  without.restore_features = RestoreFeatures::kOff;  // the fit's own result
  const auto plain = GenerateMesh(m, without, {});
  const auto pillowed = GenerateMesh(m, {}, {});
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  ASSERT_TRUE(pillowed.ok()) << pillowed.error().message;
  auto widest_gap = [&](const HexMesh& mesh) {
    return std::max(LargestRimGap(mesh, c, 0.0), LargestRimGap(mesh, c, c.axis.norm()));
  };
  EXPECT_FALSE(plain->fit.features_held);
  EXPECT_GT(plain->fit.feature_nodes_released, 0u);
  EXPECT_TRUE(pillowed->fit.features_held);
  EXPECT_EQ(pillowed->fit.feature_nodes_released, 0u);
  // The turns without the pillows: cut across, and counted apart from the nodes let go.
  EXPECT_GT(plain->fit.feature_corners_cut, 0u);
  EXPECT_EQ(pillowed->fit.feature_corners_cut, 0u);
  // Held before the local pillows' retries: those are passed over (AttemptJudge::Makes), and
  // the patch-wide pillows' ring quads kept.
  const auto& defaults = GenerateOptions().fit.retries;
  const std::size_t first_local = static_cast<std::size_t>(
      std::find_if(defaults.begin(), defaults.end(),
                   [](const FitAttempt& a) { return a.patch_pillows == PatchPillows::kAtReleasedEdgeNodes; }) -
      defaults.begin());
  EXPECT_LE(pillowed->fit.attempts, 1 + first_local);
  EXPECT_LT(widest_gap(pillowed->mesh), widest_gap(plain->mesh));
  EXPECT_LE(widest_gap(pillowed->mesh), 1.5 * 1.34);
  ExpectTheIssuesBars(pillowed->mesh, m, c);
}

// A tilted cylinder (bench/tilted_cylinders.py --random 12 --seed 71, its case 10; case 103 of
// the README's 117 in bench/results/2026-12-21-local-pillows.txt) whose attempt
// without pillows (PatchPillows::kNone, one attempt) keeps a rim node off its rim even after
// RestoreFeatureNodes: a quad where the staircase turns. The same attempt with a pillow around
// the padding of the quads at the nodes its untangling let go (kAtReleasedEdgeNodes) holds
// every rim node, with a few more hexes only (the pillow is local), and meets the bars;
// both rims are covered all around, measured here from the mesh.
TEST(FitBoundaries, LocalPillowsAtReleasedNodesHoldTheRims) {
  const Cylinder c = MakeCylinder({22.1, -4.27, -0.88}, {-38.7, 1.84, -13.8}, 9.51);
  const Model m = CylinderInBubble(c);
  const auto plain = OneAttempt(m, PatchPillows::kNone);
  // (Around the cut turns too: below.)
  const auto local = OneAttempt(m, PatchPillows::kAtReleasedEdgeNodes, LocalPillowsAt::kReleasedEdgeNodes);
  ASSERT_TRUE(plain.ok() && local.ok());
  EXPECT_FALSE(plain->fit.features_held);
  EXPECT_GT(plain->fit.feature_nodes_released, 0u);
  EXPECT_TRUE(local->fit.features_held);
  EXPECT_EQ(local->fit.feature_nodes_released, 0u);
  EXPECT_GT(local->mesh.hex_count(), plain->mesh.hex_count());
  EXPECT_LT(local->mesh.hex_count(), plain->mesh.hex_count() + plain->mesh.hex_count() / 1000);
  EXPECT_LE(LargestRimGap(local->mesh, c, 0.0), 2 * 1.34);
  EXPECT_LE(LargestRimGap(local->mesh, c, c.axis.norm()), 2 * 1.34);
  ExpectTheIssuesBars(local->mesh, m, c);
}

// The local pillows two rings wide with the other settings (FitOptions::retries, four of the
// six last local-pillow retries): case 74 of the 117 tilted cylinders kept 2 rim nodes off
// after the 17 attempts before them (bench/results/2026-12-22-rings-2.txt); the first of them
// (untangling 0.6), made alone, holds every rim node at the bar, counted from the mesh, where
// the same settings one ring wide, alone, do not.
TEST(FitBoundaries, LocalPillowsTwoRingsWideHoldRimsWhereOneRingDoesNot) {
  const Cylinder c = MakeCylinder({-6.92, 5.78, -19.26}, {19.06, -11.77, 35.16}, 8.85);
  const Model m = CylinderInBubble(c);
  const std::vector<FitAttempt> defaults = GenerateOptions().fit.retries;
  // Where it is in the defaults: after the same settings one ring wide (made first: they
  // cost less), before the free ones.
  std::size_t wide = defaults.size(), narrow = defaults.size(), first_free = defaults.size();
  for (std::size_t i = 0; i < defaults.size(); ++i) {
    const FitAttempt& a = defaults[i];
    if (a.feature_nodes == FeatureNodes::kFree && first_free == defaults.size()) first_free = i;
    if (a.patch_pillows != PatchPillows::kAtReleasedEdgeNodes || a.untangle_below != 0.6 ||
        a.unpinch != UnpinchBy::kSmallestGroup)
      continue;
    if (a.released_pillow_rings == 2 && wide == defaults.size()) wide = i;
    if (a.released_pillow_rings == 1 && narrow == defaults.size()) narrow = i;
  }
  ASSERT_LT(wide, defaults.size());
  EXPECT_GT(wide, narrow);
  EXPECT_LT(wide, first_free);
  GenerateOptions o;
  o.fit = WithAttempt(o.fit, defaults[wide]);
  o.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  const auto out = GenerateMesh(m, o, {});
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_TRUE(out->fit.features_held);
  EXPECT_EQ(out->fit.feature_nodes_released, 0u);
  EXPECT_EQ(out->fit.feature_corners_cut, 0u);
  for (const double t : {0.0, c.axis.norm()}) EXPECT_LE(LargestRimGap(out->mesh, c, t), 2 * 1.34) << "rim " << t;
  ExpectTheIssuesBars(out->mesh, m, c);
  // One ring wide: inverted, below the bar, or with places off the rims.
  GenerateOptions one_ring;
  one_ring.fit = WithAttempt(one_ring.fit, defaults[narrow]);
  one_ring.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  const auto narrower = GenerateMesh(m, one_ring, {});
  ASSERT_TRUE(narrower.ok()) << narrower.error().message;
  double worst = 1.0;
  const bool holds = Inverted(narrower->mesh, &worst) == 0 && worst >= 0.3 &&
                     narrower->fit.feature_nodes_released + narrower->fit.feature_corners_cut == 0;
  EXPECT_FALSE(holds);
}

// A tilted cylinder (case 10 of the README's 117, bench/results/2026-12-21-judged-by-cuts.txt)
// whose patch-wide pillowed attempts all miss the bar, and whose attempts without them cut 62
// staircase turns. One attempt with the local pillows around the released nodes only leaves
// the turns cut; around the cut turns too (LocalPillowsAt's default) the pillow's border puts
// every such corner back onto its rim: both rims run along mesh edges all around (measured
// here from the mesh), and the issue's bars hold.
TEST(FitBoundaries, LocalPillowsAtCutTurnsPutTheRimsBackOnMeshEdges) {
  const Cylinder c = MakeCylinder({19.42, 7.99, -13.24}, {-32.79, -11.67, 21.29}, 12.26);
  const Model m = CylinderInBubble(c);
  const auto released_only = OneAttempt(m, PatchPillows::kAtReleasedEdgeNodes, LocalPillowsAt::kReleasedEdgeNodes);
  const auto with_turns = OneAttempt(m, PatchPillows::kAtReleasedEdgeNodes, LocalPillowsAt::kReleasedNodesAndCutTurns);
  ASSERT_TRUE(released_only.ok() && with_turns.ok());
  EXPECT_GT(released_only->fit.feature_corners_cut, 0u);
  EXPECT_EQ(with_turns->fit.feature_corners_cut, 0u);
  EXPECT_EQ(with_turns->fit.feature_nodes_released, 0u);
  for (const double t : {0.0, c.axis.norm()}) {
    EXPECT_GT(FollowRim(released_only->mesh, c, t).pieces, 1u) << "rim " << t;
    const RimAlongEdges rim = FollowRim(with_turns->mesh, c, t);
    EXPECT_GT(rim.nodes, 50u) << "rim " << t;
    EXPECT_EQ(rim.broken, 0u) << "rim " << t;
    EXPECT_EQ(rim.pieces, 1u) << "rim " << t;
  }
  ExpectTheIssuesBars(with_turns->mesh, m, c);
}

// The local-pillow retry with untangling 0.6 and UnpinchBy::kNearestSurface at ring 1 (the
// fifth of the six last): case 24 of the 117 tilted cylinders (radius 7.27), whose best
// attempt before those six cut 45 staircase turns across quads (and let 2 rim nodes go), made
// alone: no turn cut, each rim one piece broken only at the few nodes let go (counted from the
// mesh), and the bars met, its volume within 0.5 % included (-0.51 % before).
TEST(FitBoundaries, LocalPillowsWithTheOtherUnpinchingFollowAThinCylindersRimsAlongMeshEdges) {
  const Cylinder c = MakeCylinder({12.17, -12.5, -15.48}, {-21.73, 29.44, 26.88}, 7.27);
  const Model m = CylinderInBubble(c);
  const std::vector<FitAttempt> defaults = GenerateOptions().fit.retries;
  std::size_t retry = defaults.size();  // untangling 0.6, nearest surface, ring 1
  for (std::size_t i = 0; i < defaults.size(); ++i)
    if (defaults[i].patch_pillows == PatchPillows::kAtReleasedEdgeNodes && defaults[i].untangle_below == 0.6 &&
        defaults[i].unpinch == UnpinchBy::kNearestSurface && defaults[i].released_pillow_rings == 1)
      retry = i;
  ASSERT_LT(retry, defaults.size());
  GenerateOptions o;
  o.fit = WithAttempt(o.fit, defaults[retry]);
  o.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  const auto out = GenerateMesh(m, o, {});
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_EQ(out->fit.feature_corners_cut, 0u);
  EXPECT_LE(out->fit.feature_nodes_released, 6u);
  // Counted from the mesh: the two rims break at 6 places at most in all (a rim held all
  // round is one piece; each gap, a node let go or a turn cut, leaves the two rim nodes beside
  // it with one rim edge each). The 45 cut turns of the attempt kept before broke them at 45.
  std::size_t pieces = 0, broken = 0;
  for (const double t : {0.0, c.axis.norm()}) {
    const RimAlongEdges rim = FollowRim(out->mesh, c, t);
    EXPECT_GT(rim.nodes, 20u) << "rim " << t;
    pieces += rim.pieces;
    broken += rim.broken;
  }
  EXPECT_LE(pieces, 2u + 6u);
  EXPECT_LE(broken, 2u * 6u);
  ExpectTheIssuesBars(out->mesh, m, c);
}

// A cylinder's mesh meets the fit's bars, counted here from the mesh: no hex inverted, none
// below 0.3 (and the report's minimum the mesh's), conforming, the interface on the surface.
void ExpectTheFitsBars(const MeshResult& r, const Model& m, const Cylinder& c) {
  double worst = 1.0;
  EXPECT_EQ(Inverted(r.mesh, &worst), 0u);
  EXPECT_GE(worst, 0.3);
  EXPECT_NEAR(r.quality.scaled_jacobian.min, worst, 1e-12);
  EXPECT_NEAR(r.improve.min_sj_after, worst, 1e-12);  // the figures the polishes were given
  EXPECT_EQ(testing::CheckConformity(r.mesh, m.domain.box), "");
  EXPECT_LE(FarthestInterfaceNode(r.mesh, c), 0.01);
}

// The README's tilted cylinder with the attempt GenerateMesh keeps of all its retries (the
// tenth retry, after the first attempt): after the improvement stage and RestoreFeatureNodes
// some rim nodes stay off their rims. The polish raises their hexes, and restoring them once
// more after it (RestoreFeatures::kAfterImproveAndPolish, the default) puts more of them back,
// with the same bars (counted here from the mesh).
TEST(FitBoundaries, RimNodesStillOffAfterThePolishAreRestoredOnceMore) {
  const Cylinder c = MakeCylinder({-2.98, -2.87, 0.56}, {11.96, 20.9, 8.64}, 11.67);
  const Model m = CylinderInBubble(c);
  GenerateOptions again;
  ASSERT_GT(again.fit.retries.size(), 9u);
  again.fit.retries = {GenerateOptions().fit.retries[9]};
  again.edge_sliding = EdgeSliding::kNever;  // the restorings alone (RimNodesSlideAlongTheRims)
  again.lattice_retry = LatticeRetry::kOff;   // on this lattice
  GenerateOptions once = again;
  once.restore_features = RestoreFeatures::kAfterImprove;
  const auto before = GenerateMesh(m, once, {});
  const auto after = GenerateMesh(m, again, {});
  ASSERT_TRUE(before.ok()) << before.error().message;
  ASSERT_TRUE(after.ok()) << after.error().message;
  EXPECT_TRUE(before->improve.polished && after->improve.polished);
  // The same attempt kept, the same nodes released by its fit.
  EXPECT_EQ(before->fit.attempts, after->fit.attempts);
  EXPECT_EQ(before->fit.min_sj_after_fit, after->fit.min_sj_after_fit);
  EXPECT_EQ(before->fit.padding_hexes, after->fit.padding_hexes);
  EXPECT_EQ(before->restore.tried, after->restore.tried);
  EXPECT_GT(before->fit.feature_nodes_released, 0u);
  EXPECT_LT(after->fit.feature_nodes_released, before->fit.feature_nodes_released);
  EXPECT_EQ(after->fit.feature_nodes_released + after->restore.restored,
            before->fit.feature_nodes_released + before->restore.restored);
  // Counted from the mesh: the rims' nodes closer together (no wider gap).
  for (const double t : {0.0, c.axis.norm()})
    EXPECT_LE(LargestRimGap(after->mesh, c, t), LargestRimGap(before->mesh, c, t) + 1e-9) << "rim " << t;
  ExpectTheFitsBars(*after, m, c);
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  EXPECT_NEAR(testing::MeshMaterialVolumes(after->mesh).at(2), exact, 0.005 * exact);
}

// A tilted cylinder (case 19 of bench/fit3d_speed.py's 117) with the first attempt alone:
// with its rim nodes held where the fit put them (EdgeSliding::kNever), the improvement stage
// and both restorings leave some off the rims; one more restoring with the rims' nodes sliding
// along the rims (kLastRestoring, the default) puts more back. Counted from the mesh: every
// rim node of the mesh before is still on its rim after (the true circle, within the
// tessellation's chords), some moved along it, the rims' gaps stay those of held rims, and
// the fit's bars are met.
TEST(FitBoundaries, RimNodesSlideAlongTheRims) {
  const Cylinder c = MakeCylinder({1.23, -23.59, 18.07}, {0.45, 34.06, -32.99}, 12.69);
  const Model m = CylinderInBubble(c);
  GenerateOptions sliding;
  sliding.fit.retries.clear();
  sliding.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  GenerateOptions held = sliding;
  held.edge_sliding = EdgeSliding::kNever;
  const auto before = GenerateMesh(m, held, {});
  const auto after = GenerateMesh(m, sliding, {});
  ASSERT_TRUE(before.ok()) << before.error().message;
  ASSERT_TRUE(after.ok()) << after.error().message;
  EXPECT_GT(before->fit.feature_nodes_released, 0u);
  EXPECT_LT(after->fit.feature_nodes_released, before->fit.feature_nodes_released);
  EXPECT_EQ(after->restore.tried, before->restore.tried);  // the same fit's released nodes
  EXPECT_EQ(after->fit.feature_nodes_released + after->restore.restored,
            before->fit.feature_nodes_released + before->restore.restored);
  // The rim nodes: those on the rim circles (within 2e-3) in the mesh before; after, every
  // one of them is still within the tessellation's deviation of a rim, and some moved.
  auto off_rims = [&](const Eigen::Vector3d& p) { return testing::DistanceFromRims(c, p); };
  std::size_t on_rims = 0, moved = 0;
  double farthest = 0.0;
  for (std::size_t v = 0; v < before->mesh.node_count(); ++v) {
    if (off_rims(before->mesh.node(v)) > 2e-3) continue;
    ++on_rims;
    moved += (after->mesh.node(v) - before->mesh.node(v)).norm() > 1e-6;
    farthest = std::max(farthest, off_rims(after->mesh.node(v)));
  }
  EXPECT_GT(on_rims, 100u);
  EXPECT_GT(moved, 0u);
  EXPECT_LE(farthest, after->fit.max_tessellation_deviation + 1e-9);
  // And the rim nodes of the mesh after, the ones put back included: each edge node of the fit
  // that is not among those still released is on a rim.
  std::set<std::uint32_t> still_off;
  for (const ReleasedFeatureNode& r : after->fit.released_nodes) still_off.insert(r.node);
  double farthest_after = 0.0;
  for (const EdgeSlide& e : after->fit.edge_slides)
    if (!still_off.count(e.node)) farthest_after = std::max(farthest_after, off_rims(after->mesh.node(e.node)));
  EXPECT_GT(after->fit.edge_slides.size(), 100u);
  EXPECT_LE(farthest_after, after->fit.max_tessellation_deviation + 1e-9);
  // Held rims leave about one and a half bubble sizes (1.34) between nodes at most
  // (bench/tilted_cylinders.py --rims); a node off a rim leaves about twice the spacing.
  for (const double t : {0.0, c.axis.norm()}) EXPECT_LE(LargestRimGap(after->mesh, c, t), 1.5 * 1.34) << "rim " << t;
  ExpectTheFitsBars(*after, m, c);
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  EXPECT_NEAR(testing::MeshMaterialVolumes(after->mesh).at(2), exact, 0.005 * exact);
}

// A tilted cube whose faces are split into n x n squares (two triangles each): its 12 sharp
// edges have n segments each, joined at vertices that are not corners, and its 8 corners end
// them. Outward, watertight (the vertices of neighbouring faces are shared).
struct GridCube {
  Eigen::Vector3d centre;
  Eigen::Matrix3d rotation;  // its columns: the cube's edge directions
  double side;
  // The point at u in the cube's own frame (each coordinate in [-0.5, 0.5]).
  Eigen::Vector3d At(const Eigen::Vector3d& u) const { return centre + rotation * (side * u); }
  Eigen::Vector3d Corner(int k) const { return At({(k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5}); }
};

SurfaceSolid GridCubeSurface(const GridCube& cube, int n) {
  SurfaceSolid solid;
  solid.source = "grid cube";
  TriangleSurface& s = solid.surface;
  std::map<std::array<int, 3>, std::uint32_t> index;
  auto vertex = [&](int i, int j, int k) {
    const auto [it, fresh] = index.try_emplace({i, j, k}, static_cast<std::uint32_t>(s.vertex_count()));
    if (fresh) {
      const Eigen::Vector3d p = cube.At({double(i) / n - 0.5, double(j) / n - 0.5, double(k) / n - 0.5});
      s.add_vertex(p.x(), p.y(), p.z());
    }
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int end = 0; end <= n; end += n) {
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      for (int p = 0; p < n; ++p)
        for (int q = 0; q < n; ++q) {
          std::array<std::uint32_t, 4> v;
          const int dp[4] = {0, 1, 1, 0}, dq[4] = {0, 0, 1, 1};
          for (int c = 0; c < 4; ++c) {
            std::array<int, 3> ijk{};
            ijk[axis] = end;
            ijk[a1] = p + dp[c];
            ijk[a2] = q + dq[c];
            v[c] = vertex(ijk[0], ijk[1], ijk[2]);
          }
          // (a1, a2, axis) is right-handed: the quad's order 0-1-2-3 faces +axis.
          if (end == 0) std::swap(v[1], v[3]);
          s.add_triangle(v[0], v[1], v[2]);
          s.add_triangle(v[0], v[2], v[3]);
        }
    }
  return solid;
}

// The edge slides on a body with corners (a tilted cube, FitFigures::edge_slides): each slide
// carries only its own edge (the segments of the one cube edge its anchor lies on, every one
// of them within the window, joined across the edge's inner vertices; the other edges at its
// corners border other faces, so the patch pair already keeps them out), and reaches at most
// half way to the nearer corner of that edge, so a node cannot slide round a corner or onto
// it; nodes that near a corner get no slide. Where the slides leave the nodes: those on their
// edge within their reach of the anchor.
TEST(FitBoundaries, EdgeSlidesOnABodyWithCornersStopShortOfTheCorners) {
  const int n = 4;
  const GridCube cube{{0.31, -0.22, 0.13}, Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                      13.0};
  Model m = Domain(-20, 20, 4);
  m.density.bubbles.push_back({{0, 0, 0}, 16, 1.5});
  m.bodies.push_back({"iron", 2, GridCubeSurface(cube, n)});
  GenerateOptions options;
  options.fit.retries.clear();
  options.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
  const auto out = GenerateMesh(m, options, {});
  ASSERT_TRUE(out.ok()) << out.error().message;
  // The 12 cube edges: corner pairs that differ in one bit.
  std::vector<std::pair<int, int>> edges;
  for (int a = 0; a < 8; ++a)
    for (int bit = 1; bit < 8; bit <<= 1)
      if (!(a & bit)) edges.push_back({a, a | bit});
  ASSERT_EQ(edges.size(), 12u);
  const double tol = 1e-9 * cube.side;
  auto on_edge = [&](const std::pair<int, int>& e, const Eigen::Vector3d& p) {
    return PointSegmentDistance(p, cube.Corner(e.first), cube.Corner(e.second)) <= tol;
  };
  ASSERT_GT(out->fit.edge_slides.size(), 50u);
  std::size_t held_back = 0;  // slides whose reach the nearer corner set
  for (const EdgeSlide& s : out->fit.edge_slides) {
    SCOPED_TRACE("node " + std::to_string(s.node));
    // The anchor lies on exactly one cube edge, and not at its corners.
    std::vector<std::pair<int, int>> its;
    for (const auto& e : edges)
      if (on_edge(e, s.anchor)) its.push_back(e);
    ASSERT_EQ(its.size(), 1u);
    const Eigen::Vector3d a = cube.Corner(its[0].first), b = cube.Corner(its[0].second);
    const double to_corner = std::min((s.anchor - a).norm(), (s.anchor - b).norm());
    EXPECT_GT(s.reach, 0.0);
    EXPECT_LE(s.reach, 0.5 * to_corner + tol);
    held_back += std::abs(s.reach - 0.5 * to_corner) <= tol;
    // Its segments: all on that edge, and every segment of the edge within 2.5 reaches of the
    // anchor among them (the piece is joined across the edge's inner vertices).
    ASSERT_FALSE(s.segments.empty());
    std::set<int> pieces;  // the edge's segments (k of n) carried
    for (std::size_t k = 0; k + 1 < s.segments.size(); k += 2) {
      EXPECT_TRUE(on_edge(its[0], s.segments[k]) && on_edge(its[0], s.segments[k + 1]));
      const double t = ((0.5 * (s.segments[k] + s.segments[k + 1]) - a).dot(b - a)) / (b - a).squaredNorm();
      pieces.insert(static_cast<int>(std::floor(t * n)));
    }
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d p0 = a + (b - a) * (double(k) / n), p1 = a + (b - a) * (double(k + 1) / n);
      if (PointSegmentDistance(s.anchor, p0, p1) <= kEdgeWindow * s.reach) {
        EXPECT_TRUE(pieces.count(k)) << "segment " << k;
      }
    }
    // Where the edge slides put the node: on its edge within the reach of the anchor (a node
    // still released is not checked here).
    bool released = false;
    for (const ReleasedFeatureNode& r : out->fit.released_nodes) released |= r.node == s.node;
    if (!released) {
      EXPECT_TRUE(on_edge(its[0], out->mesh.node(s.node)));
      EXPECT_LE((out->mesh.node(s.node) - s.anchor).norm(), s.reach + tol);
    }
  }
  EXPECT_GT(held_back, 0u) << "no slide came near enough to a corner for the test to mean anything";
}

// The README's tilted cylinder without the pillows (PatchPillows::kNone), one attempt each:
// holding every rim node on the rims leaves hexes below the bar; letting go of only the rim nodes of those hexes (kReleaseWherePoor)
// reaches it with few nodes let go, and leaves the rims covered better than letting every
// rim node go (kFree). Rim gaps are measured here, from the mesh, apart from the figures.
TEST(FitBoundaries, ReleasingOnlyThePoorHexesRimNodesKeepsTheRestOfTheRims) {
  const Cylinder c = MakeCylinder({-10, -10, -20}, {20, 20, 40}, 12);
  const Model m = CylinderInBubble(c);
  auto once = [&](FeatureNodes f, RestoreFeatures restore = RestoreFeatures::kOff) {
    GenerateOptions o;
    o.fit.feature_nodes = f;
    o.fit.retries.clear();
    o.lattice_retry = LatticeRetry::kOff;  // this attempt on this lattice
    o.fit.patch_pillows = PatchPillows::kNone;  // (with them, every node is held: above)
    o.restore_features = restore;  // kOff: the fit's own result
    o.edge_sliding = EdgeSliding::kNever;  // the restorings alone (RimNodesSlideAlongTheRims)
    auto out = GenerateMesh(m, o, {});
    EXPECT_TRUE(out.ok()) << out.error().message;
    return out;
  };
  auto widest_gap = [&](const HexMesh& mesh) {
    return std::max(LargestRimGap(mesh, c, 0.0), LargestRimGap(mesh, c, c.axis.norm()));
  };
  const auto held = once(FeatureNodes::kStayOnFeatures);
  const auto released = once(FeatureNodes::kReleaseWherePoor);
  const auto free_nodes = once(FeatureNodes::kFree);
  ASSERT_TRUE(held.ok() && released.ok() && free_nodes.ok());
  double worst_held = 1.0, worst_released = 1.0;
  Inverted(held->mesh, &worst_held);
  EXPECT_LT(worst_held, 0.3);  // the case needs nodes let go
  EXPECT_TRUE(held->fit.features_held);
  EXPECT_EQ(held->fit.feature_nodes_released, 0u);
  EXPECT_EQ(Inverted(released->mesh, &worst_released), 0u) << "worst " << worst_released;
  EXPECT_GE(worst_released, 0.3);
  EXPECT_FALSE(released->fit.features_held);
  EXPECT_GT(released->fit.feature_nodes_released, 0u);
  EXPECT_LE(released->fit.feature_nodes_released * 10, released->fit.feature_nodes);  // at most a tenth
  EXPECT_FALSE(free_nodes->fit.features_held);
  EXPECT_LT(widest_gap(released->mesh), widest_gap(free_nodes->mesh));
  EXPECT_LE(FarthestInterfaceNode(released->mesh, c), 0.01);
  // With RestoreFeatureNodes after the improvement stage the released nodes go
  // back onto the rims where the hexes then stay at the bar: no more of them left off, the
  // rims covered at least as closely, and the bars still met.
  const auto restored = once(FeatureNodes::kReleaseWherePoor, RestoreFeatures::kAfterImprove);
  ASSERT_TRUE(restored.ok());
  EXPECT_EQ(restored->restore.tried, released->fit.feature_nodes_released);
  EXPECT_GT(restored->restore.restored, 0u) << "of " << restored->restore.tried;
  EXPECT_EQ(restored->fit.feature_nodes_released + restored->restore.restored, released->fit.feature_nodes_released);
  EXPECT_LE(widest_gap(restored->mesh), widest_gap(released->mesh) + 1e-9);
  double worst_restored = 1.0;
  EXPECT_EQ(Inverted(restored->mesh, &worst_restored), 0u);
  EXPECT_GE(worst_restored, 0.3);
  EXPECT_NEAR(restored->quality.scaled_jacobian.min, worst_restored, 1e-12);
  EXPECT_NEAR(restored->improve.min_sj_after, worst_restored, 1e-12);
  EXPECT_EQ(testing::CheckConformity(restored->mesh, m.domain.box), "");
  EXPECT_LE(FarthestInterfaceNode(restored->mesh, c), 0.01);
  // And once more after the polish (the default), for the nodes still off (none more here: see
  // RimNodesStillOffAfterThePolishAreRestoredOnceMore): the same bars.
  const auto repolished = once(FeatureNodes::kReleaseWherePoor, RestoreFeatures::kAfterImproveAndPolish);
  ASSERT_TRUE(repolished.ok());
  EXPECT_TRUE(repolished->improve.polished);
  EXPECT_EQ(repolished->restore.tried, released->fit.feature_nodes_released);
  EXPECT_EQ(repolished->fit.feature_nodes_released + repolished->restore.restored, released->fit.feature_nodes_released);
  EXPECT_LE(widest_gap(repolished->mesh), widest_gap(restored->mesh) + 1e-9);
  ExpectTheFitsBars(*repolished, m, c);
}

// An axis-aligned cylinder (the 2.5D method) whose fitted hexes ImproveQuality alone leaves
// inverted (radius 8, base off the lattice by (0.7, 0.1)): GenerateMesh fits it again with
// the 2.5D hexes untangled first and keeps the better mesh, here one without an inverted hex
// that meets the bars (counted here, apart from the report).
// (With the sheet's old way past the caps, SheetPastCaps::kAllProjected, and no depth limit
// on the padding copies, which leaves this case inverted: the defaults leave none.)
TEST(FitBoundaries, AnExtrudedSolidLeftInvertedIsFittedAgainWithUntangling) {
  const Cylinder c = MakeCylinder({0.7, 0.1, -7.5}, {0, 0, 15}, 8);
  Model m = CylinderInSmallBubble(c);
  GenerateOptions no_refit, with_refit;
  no_refit.fit.sheet_past_caps = with_refit.fit.sheet_past_caps = SheetPastCaps::kAllProjected;
  no_refit.fit.extruded_padding_depth = with_refit.fit.extruded_padding_depth = 0;
  no_refit.extruded_refit = ExtrudedRefit::kOff;
  const auto once = GenerateMesh(m, no_refit, {});
  const auto refit = GenerateMesh(m, with_refit, {});
  ASSERT_TRUE(once.ok()) << once.error().message;
  ASSERT_TRUE(refit.ok()) << refit.error().message;
  double worst_once = 1.0, worst = 1.0;
  EXPECT_GT(Inverted(once->mesh, &worst_once), 0u);  // the case needs it
  EXPECT_FALSE(once->fit.extruded_untangled);
  EXPECT_EQ(once->fit.attempts, 1u);
  EXPECT_EQ(Inverted(refit->mesh, &worst), 0u) << "worst " << worst;
  EXPECT_GE(worst, 0.3);
  EXPECT_TRUE(refit->fit.extruded_untangled);
  EXPECT_EQ(refit->fit.attempts, 2u);
  EXPECT_EQ(testing::CheckConformity(refit->mesh, m.domain.box), "");
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  EXPECT_NEAR(testing::MeshMaterialVolumes(refit->mesh).at(2), exact, 0.005 * exact);
  EXPECT_LE(FarthestInterfaceNode(refit->mesh, c), 0.01);
  // A mesh that ImproveQuality leaves valid is not fitted again.
  const Model fine = CylinderInBubble(MakeCylinder({-5, -10, -20}, {0, 0, 40}, 9));
  const auto plain = GenerateMesh(fine, {}, {});
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  ASSERT_GT(plain->quality.scaled_jacobian.min, 0.0);
  EXPECT_FALSE(plain->fit.extruded_untangled);
  EXPECT_EQ(plain->fit.attempts, 1u);
}

// Cylinders along an axis (the 2.5D method) whose sheet past a cap ran through the 27-tree's
// transition templates (a cap outside the bubble, in the graded region) or made fins of the
// hexes with three corners on the walls' extension: the old way leaves hexes inverted, the
// default (SheetPastCaps::kTapered) none, and the meshes meet the issue's bars.
TEST(FitBoundaries, AnExtrudedSolidsSheetPastItsCapsLeavesNoHexInverted) {
  struct Case {
    Cylinder c;
    bool volume_bar;  // r 3 at bubble size 1.5 is too coarse for the 0.5 % (without curvatureSize)
  };
  const std::vector<Case> cases = {
      {MakeCylinder({-3.52, 16.43, 2.08}, {0, -26.49, 0}, 9.61), true},   // cap at y 16.43, graded
      {MakeCylinder({-1.63, -16.47, -0.09}, {0, 28.64, 0}, 8.85), true},  // cap at y -16.47, graded
      {MakeCylinder({1.1, 0.9, -7.5}, {0, 0, 15}, 3), false},             // fins past both caps
  };
  for (const Case& k : cases) {
    Model m = CylinderInSmallBubble(k.c);
    GenerateOptions old_way;
    old_way.fit.sheet_past_caps = SheetPastCaps::kAllProjected;
    old_way.fit.extruded_padding_depth = 0;  // no limit (the default limit alone mends some of them)
    const auto before = GenerateMesh(m, old_way, {});
    const auto after = GenerateMesh(m, {}, {});
    ASSERT_TRUE(before.ok()) << before.error().message;
    ASSERT_TRUE(after.ok()) << after.error().message;
    double worst = 1.0;
    // The case needs it: the old way's fit leaves hexes inverted (which the improvement stage
    // may still mend afterwards).
    EXPECT_GT(before->fit.inverted_after_fit, 0u) << k.c.base.transpose();
    EXPECT_EQ(Inverted(after->mesh, &worst), 0u) << k.c.base.transpose() << ": worst " << worst;
    EXPECT_GE(worst, 0.3) << k.c.base.transpose();
    EXPECT_EQ(after->fit.attempts, 1u) << k.c.base.transpose();  // no second fit needed
    EXPECT_EQ(testing::CheckConformity(after->mesh, m.domain.box), "");
    const double exact = kPi * k.c.radius * k.c.radius * k.c.axis.norm();
    if (k.volume_bar) {
      EXPECT_NEAR(testing::MeshMaterialVolumes(after->mesh).at(2), exact, 0.005 * exact) << k.c.base.transpose();
    }
    EXPECT_LE(FarthestInterfaceNode(after->mesh, k.c), 0.01) << k.c.base.transpose();
  }
}

// A cylinder along z from the domain side z = -20 (outside the bubble, where the 27-tree
// grades on stretched base cells) to z = 5, with the lattice graded at the side as the
// bubbles plan it (CapsOnSides::kAsPlanned; by default the side gets no transition, and the
// first fit leaves nothing inverted): the first fit leaves hexes inverted next to the side;
// the second fit's untangling slides the wall nodes along the wall and leaves none, with
// every wall node still on the wall. (Its volume is 1.1 % short at this size: the wall's
// chords in the coarse cells near the side; the 0.5 % bar needs curvatureSize there.) Both
// with the wall nodes fixed in the improvement stage (CurvedNodes::kFixed): sliding them
// there where hexes stay poor (the default), the first fit's mesh is already valid, which the
// test checks too.
TEST(FitBoundaries, TheSecondFitSlidesWallNodesAlongTheWall) {
  const Cylinder c = MakeCylinder({0.3, 0.2, -20}, {0, 0, 25}, 5.09);
  Model m = CylinderInSmallBubble(c);
  GenerateOptions no_refit, with_refit;
  no_refit.refine.caps_on_sides = with_refit.refine.caps_on_sides = CapsOnSides::kAsPlanned;
  no_refit.improve.curved_nodes = with_refit.improve.curved_nodes = CurvedNodes::kFixed;
  no_refit.extruded_refit = ExtrudedRefit::kOff;
  GenerateOptions sliding = no_refit;
  sliding.improve.curved_nodes = CurvedNodes::kSlideWherePoor;
  const auto once = GenerateMesh(m, no_refit, {});
  const auto refit = GenerateMesh(m, with_refit, {});
  const auto slid = GenerateMesh(m, sliding, {});
  ASSERT_TRUE(once.ok()) << once.error().message;
  ASSERT_TRUE(refit.ok()) << refit.error().message;
  ASSERT_TRUE(slid.ok()) << slid.error().message;
  double worst_once = 1.0, worst = 1.0, worst_slid = 1.0;
  EXPECT_GT(Inverted(once->mesh, &worst_once), 0u);  // the case needs it
  EXPECT_EQ(Inverted(slid->mesh, &worst_slid), 0u) << "worst " << worst_slid;
  EXPECT_LE(FarthestInterfaceNode(slid->mesh, c), 0.01);
  EXPECT_EQ(Inverted(refit->mesh, &worst), 0u) << "worst " << worst;
  EXPECT_GE(worst, 0.3);
  EXPECT_TRUE(refit->fit.extruded_untangled);
  EXPECT_EQ(testing::CheckConformity(refit->mesh, m.domain.box), "");
  EXPECT_LE(FarthestInterfaceNode(refit->mesh, c), 0.01);
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  EXPECT_NEAR(testing::MeshMaterialVolumes(refit->mesh).at(2), exact, 0.02 * exact);
  // The second fit's time is the fit stage's (with the first's), each stage listed once.
  std::vector<std::string> stages;
  double fit_stage = 0.0;
  for (const auto& [stage, seconds] : refit->quality.stage_seconds) {
    stages.push_back(stage);
    if (stage == "fit") fit_stage = seconds;
  }
  EXPECT_EQ(stages, (std::vector<std::string>{"recognize", "refine", "build", "fit", "improve", "quality"}));
  EXPECT_GE(fit_stage, refit->fit.seconds - 1e-9);
}

// Cylinders along an axis (the 2.5D method) with a cap on a domain side, which the bubble
// ends short of. As the bubbles plan it, the 27-tree grades along the axis in the leaves at
// the side: a coarse face on the side and finer cross-sections just inside, and the wall
// quads between nodes held on the side's rim and the next cross-section's nodes at other
// angles are slivers, inverted even after the second fit. By default
// (CapsOnSides::kUngraded) those leaves are refined until none is a transition template:
// the hexes on the side that the rim crosses are axis-aligned boxes as built, no hex ends
// inverted, none needs the second fit, and the bars are met (counted here, apart from the
// report).
TEST(FitBoundaries, ACapOnADomainSideGetsNoTransitionThere) {
  struct Case {
    Cylinder c;
    bool graded_as_planned;  // kAsPlanned grades the side and leaves hexes inverted there
  };
  const std::vector<Case> cases = {
      {MakeCylinder({-20, 0.52, -2.96}, {31.44, 0, 0}, 5.09), true},  // cap at x = -20 (the README's)
      {MakeCylinder({0.44, 3.53, 20}, {0, 0, -22.03}, 5.55), true},   // cap at z = 20
      {MakeCylinder({2.29, -20, 0.8}, {0, 40, 0}, 6.78), false},      // through the box, ungraded as planned
  };
  for (const Case& k : cases) {
    const Model m = CylinderInSmallBubble(k.c);
    const int axis = k.c.axis.x() != 0 ? 0 : (k.c.axis.y() != 0 ? 1 : 2);
    // The built lattice: every hex with a node on a side a cap lies on, whose extent the
    // rim crosses there, is an axis-aligned box.
    const auto rec = RecognizeShapes(m, {}, {});
    ASSERT_TRUE(rec.ok()) << rec.error().message;
    const auto plan = PlanRefinement(m, *rec, {}, 0, {});
    ASSERT_TRUE(plan.ok()) << plan.error().message;
    EXPECT_EQ(plan->figures.cap_side_refinements > 0, k.graded_as_planned) << k.c.base.transpose();
    const auto built = BuildMesh(m, *plan, {});
    ASSERT_TRUE(built.ok()) << built.error().message;
    std::vector<double> sides;  // the coordinates of the sides with a cap on them
    for (double cap : {k.c.base[axis], k.c.base[axis] + k.c.axis[axis]})
      if (std::abs(std::abs(cap) - 20) < 1e-9) sides.push_back(cap);
    ASSERT_FALSE(sides.empty());
    std::size_t on_side = 0;
    for (std::size_t h = 0; h < built->hex_count(); ++h) {
      Eigen::Vector3d lo = built->node(built->hexes[8 * h]), hi = lo;
      bool touches = false;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d p = built->node(built->hexes[8 * h + c]);
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
        for (double side : sides) touches = touches || std::abs(p[axis] - side) < 1e-9;
      }
      // Crossed by the rim: the nearest point of its extent across the axis lies within the
      // radius of the axis, the farthest beyond it.
      double near2 = 0.0, far2 = 0.0;
      for (int b = 0; b < 3; ++b) {
        if (b == axis) continue;
        const double c = k.c.base[b];
        const double dn = c < lo[b] ? lo[b] - c : (c > hi[b] ? c - hi[b] : 0.0);
        const double df = std::max(std::abs(lo[b] - c), std::abs(hi[b] - c));
        near2 += dn * dn;
        far2 += df * df;
      }
      const double r2 = k.c.radius * k.c.radius;
      if (!touches || near2 > r2 || far2 < r2) continue;
      ++on_side;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d p = built->node(built->hexes[8 * h + c]);
        for (int b = 0; b < 3; ++b)
          ASSERT_TRUE(p[b] == lo[b] || p[b] == hi[b]) << k.c.base.transpose() << ": hex " << h << " is no box: " << lo.transpose() << " / " << hi.transpose();
      }
    }
    EXPECT_GT(on_side, 0u);
    GenerateOptions as_planned;
    as_planned.refine.caps_on_sides = CapsOnSides::kAsPlanned;
    const auto before = GenerateMesh(m, as_planned, {});
    const auto after = GenerateMesh(m, {}, {});
    ASSERT_TRUE(before.ok()) << before.error().message;
    ASSERT_TRUE(after.ok()) << after.error().message;
    double worst_before = 1.0, worst = 1.0;
    if (k.graded_as_planned) {
      EXPECT_GT(Inverted(before->mesh, &worst_before), 0u) << k.c.base.transpose();
    }
    EXPECT_EQ(Inverted(after->mesh, &worst), 0u) << k.c.base.transpose() << ": worst " << worst;
    EXPECT_GE(worst, 0.3) << k.c.base.transpose();
    EXPECT_FALSE(after->fit.extruded_untangled) << k.c.base.transpose();
    EXPECT_EQ(testing::CheckConformity(after->mesh, m.domain.box), "");
    EXPECT_LE(FarthestInterfaceNode(after->mesh, k.c), 0.01) << k.c.base.transpose();
    // 0.5-0.9 % short: the wall's chords in the coarse cells outside the bubble (the 0.5 %
    // bar needs curvatureSize there, as in the test above).
    const double exact = kPi * k.c.radius * k.c.radius * k.c.axis.norm();
    EXPECT_NEAR(testing::MeshMaterialVolumes(after->mesh).at(2), exact, 0.015 * exact) << k.c.base.transpose();
  }
}

// A cylinder along x whose cap lies half a unit from the domain side, outside the bubble:
// the cells between them are thinner than the padding offset. With the copies' depth limit
// (FitOptions::extruded_padding_depth) no hex is inverted; without it the padding copies
// land past the thin cells' far sides. Both with the thin cells' templates as planned
// (ThinCells::kAsPlanned: where their refinement is refused over its growth limit); with the
// defaults the cells are refined, the sheet runs on to the side, and the minimum reaches
// the improvement target (0.08 before both).
TEST(FitBoundaries, TheExtrudedPaddingStaysInsideThinCells) {
  const Cylinder c = MakeCylinder({-19.5, 0.52, -2.96}, {30.94, 0, 0}, 5.09);
  Model m = CylinderInSmallBubble(c);
  GenerateOptions unlimited, limited;
  unlimited.refine.thin_cells = limited.refine.thin_cells = ThinCells::kAsPlanned;
  unlimited.fit.extruded_padding_depth = 0;
  const auto before = GenerateMesh(m, unlimited, {});
  const auto after = GenerateMesh(m, limited, {});
  const auto defaults = GenerateMesh(m, {}, {});
  ASSERT_TRUE(before.ok()) << before.error().message;
  ASSERT_TRUE(after.ok()) << after.error().message;
  ASSERT_TRUE(defaults.ok()) << defaults.error().message;
  double worst_before = 1.0, worst = 1.0;
  EXPECT_GT(Inverted(before->mesh, &worst_before), 0u);  // the case needs it
  EXPECT_EQ(Inverted(after->mesh, &worst), 0u) << "worst " << worst;
  EXPECT_EQ(testing::CheckConformity(after->mesh, m.domain.box), "");
  EXPECT_LE(FarthestInterfaceNode(after->mesh, c), 0.01);
  EXPECT_GE(defaults->quality.scaled_jacobian.min, ImproveOptions{}.target_min_sj - 1e-9);
  EXPECT_GT(defaults->refinement.thin_cell_refinements, 0u);
  EXPECT_EQ(testing::CheckConformity(defaults->mesh, m.domain.box), "");
  EXPECT_LE(FarthestInterfaceNode(defaults->mesh, c), 0.01);
  for (double bad : {-0.1, 1.0, std::nan("")}) {
    GenerateOptions o;
    o.fit.extruded_padding_depth = bad;
    const auto r = GenerateMesh(m, o, {});
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find("extruded padding depth"), std::string::npos) << r.error().message;
  }
}

// The improvement stage slides the fitted nodes inside a curved surface along it
// (CurvedNodes::kSlideOnSurface): a cylinder from the domain side z = -20 with a fine bubble
// (size 0.4) at its rim there keeps two wall hexes at 0.16 when those nodes stay put; sliding,
// every hex reaches the target, and the nodes stay on the surface (within the tessellation's
// deviation of the true cylinder) with the volume as before to 0.1 %.
TEST(FitBoundaries, SurfaceNodesSlideOnTheirSurfaceInTheImprovement) {
  const Cylinder c = MakeCylinder({0.3, 0.2, -20}, {0, 0, 20}, 5.09);
  Model m = CylinderInSmallBubble(c);
  m.density.bubbles.push_back({{5.39, 0.2, -20}, 1.5, 0.4});
  GenerateOptions fixed;
  fixed.improve.curved_nodes = CurvedNodes::kFixed;
  const auto still = GenerateMesh(m, fixed, {});
  const auto slid = GenerateMesh(m, {}, {});
  ASSERT_TRUE(still.ok()) << still.error().message;
  ASSERT_TRUE(slid.ok()) << slid.error().message;
  ASSERT_LT(still->quality.scaled_jacobian.min, 0.3) << "the case must need it";
  EXPECT_EQ(still->improve.surface_nodes, 0u);
  EXPECT_GT(slid->improve.surface_nodes, 0u);
  EXPECT_FALSE(slid->fit.surface_nodes.empty());
  EXPECT_GE(slid->quality.scaled_jacobian.min, ImproveOptions{}.target_min_sj - 1e-9);
  EXPECT_EQ(slid->mesh.hexes, still->mesh.hexes);
  EXPECT_EQ(testing::CheckConformity(slid->mesh, m.domain.box), "");
  // On the surface: no farther from the true cylinder than the nodes left in place.
  EXPECT_LE(FarthestInterfaceNode(slid->mesh, c), std::max(0.01, FarthestInterfaceNode(still->mesh, c)));
  const double v0 = testing::MeshMaterialVolumes(still->mesh).at(2), v1 = testing::MeshMaterialVolumes(slid->mesh).at(2);
  EXPECT_NEAR(v1, v0, 1e-3 * v0);
  // Some of the surface's nodes moved (the fit is deterministic: the same nodes in both).
  std::size_t moved_on_surface = 0;
  for (const SurfaceNode& n : slid->fit.surface_nodes) moved_on_surface += slid->mesh.node(n.node) != still->mesh.node(n.node);
  EXPECT_GT(moved_on_surface, 0u);
}

// The order of the attempts, on made-up scores (FitOptions' default retries, bar 0.3).
TEST(AttemptJudge, OrdersAttemptsByInvertedThenBarThenPlacesOffTheEdgesThenMinimum) {
  const FitOptions options;
  const AttemptJudge judge(options, 0.35);
  struct Row {
    AttemptScore r, b;
    bool better;
    const char* why;
  };
  const Row rows[] = {
      {{0, -0.1, 9, 9}, {1, 0.9, 0, 0}, true, "fewer inverted hexes first"},
      {{0, 0.31, 5, 9}, {0, 0.29, 0, 0}, true, "then meeting the bar"},
      {{0, 0.31, 0, 0}, {0, 0.60, 1, 0}, true, "then, both past the bar, fewer released nodes"},
      {{0, 0.31, 0, 0}, {0, 0.60, 0, 1}, true, "or fewer turns cut"},
      {{0, 0.31, 2, 0}, {0, 0.60, 0, 26}, true, "counted together: 2 nodes off beat 26 turns cut"},
      {{0, 0.31, 1, 2}, {0, 0.60, 2, 0}, false, "3 places off lose to 2"},
      {{0, 0.40, 2, 1}, {0, 0.35, 1, 2}, true, "as many places off: then the higher minimum"},
      {{0, 0.20, 0, 0}, {0, 0.25, 3, 9}, false, "below the bar the places off do not count"},
      {{0, 0.35, 1, 1}, {0, 0.35, 1, 1}, false, "a tie keeps the earlier one"},
  };
  for (const Row& row : rows) EXPECT_EQ(judge.Better(row.r, row.b), row.better) << row.why;
}

TEST(AttemptJudge, StopsWhenTheRimsAreHeldAtTheTargetOrOnlyFreeAttemptsAreLeft) {
  const FitOptions options;
  const std::size_t n = options.retries.size();
  std::size_t first_free = n;
  for (std::size_t i = 0; i < n && first_free == n; ++i)
    if (options.retries[i].feature_nodes == FeatureNodes::kFree) first_free = i;
  ASSERT_LT(first_free, n);
  ASSERT_GT(first_free, 0u);
  const AttemptJudge judge(options, 0.35);
  EXPECT_TRUE(judge.Done({0, 0.36, 0}, 0));            // held at the target
  EXPECT_FALSE(judge.Done({0, 0.34, 0}, 0));           // held below it: a later one may hold them higher
  EXPECT_FALSE(judge.Done({0, 0.60, 1}, 0));           // a node off
  EXPECT_FALSE(judge.Done({0, 0.60, 0, 1}, 0));        // a turn cut
  EXPECT_TRUE(judge.Done({0, 0.60, 1}, first_free));   // the rest let every node go
  EXPECT_FALSE(judge.Done({1, 0.60, 1}, first_free));  // but not before one meets the bar
  EXPECT_TRUE(judge.Done({0, 0.31, 4}, n));            // none left
  const AttemptJudge fit_own(options, options.retry_below);  // FitBoundaries': the bar
  EXPECT_TRUE(fit_own.Done({0, 0.31, 0}, 0));
}

TEST(AttemptJudge, LocalPillowsAreMadeOnlyWhereTheAttemptsBeforeThemLeaveNodesOff) {
  const FitOptions options;
  std::size_t first_local = options.retries.size();
  for (std::size_t i = 0; i < options.retries.size() && first_local == options.retries.size(); ++i)
    if (options.retries[i].patch_pillows == PatchPillows::kAtReleasedEdgeNodes) first_local = i;
  ASSERT_LT(first_local + 1, options.retries.size());
  ASSERT_EQ(options.retries[first_local + 1].patch_pillows, PatchPillows::kAtReleasedEdgeNodes);
  {
    AttemptJudge judge(options, 0.35);
    EXPECT_TRUE(judge.Makes({0, 0.31, 0}, 0));  // not a local one
    EXPECT_FALSE(judge.Makes({0, 0.31, 0}, first_local));      // every node held before them
    EXPECT_FALSE(judge.Makes({0, 0.31, 2}, first_local + 1));  // decided for the group
  }
  {
    AttemptJudge judge(options, 0.35);
    EXPECT_TRUE(judge.Makes({0, 0.50, 1}, first_local));       // a node off before them
    EXPECT_TRUE(judge.Makes({0, 0.31, 0}, first_local + 1));   // the group goes on (held below the target)
  }
  {
    AttemptJudge judge(options, 0.35);
    EXPECT_TRUE(judge.Makes({2, 0.50, 0}, first_local));  // inverted: misses the bar
  }
  {
    // Turns cut, no node let go: the local pillows go around the cut turns ...
    AttemptJudge judge(options, 0.35);
    EXPECT_TRUE(judge.Makes({0, 0.50, 0, 40}, first_local));
  }
  {
    // ... unless they go only around the nodes let go: they would leave the turns cut.
    FitOptions released_only;
    released_only.local_pillows_at = LocalPillowsAt::kReleasedEdgeNodes;
    AttemptJudge judge(released_only, 0.35);
    EXPECT_FALSE(judge.Makes({0, 0.50, 0, 40}, first_local));
    AttemptJudge with_a_node_off(released_only, 0.35);
    EXPECT_TRUE(with_a_node_off.Makes({0, 0.50, 1, 40}, first_local));
  }
}

// A small tilted cylinder (the 3D method) for the option checks.
Model SmallTiltedCylinder() {
  Model m = Domain(-16, 16, 4);
  m.bodies.push_back({"iron", 2, MakeCylinder({-4, -4, -8}, {4, 4, 8}, 4)});
  return m;
}

TEST(FitBoundaries, BadPillowRingsAreRejected) {
  const Model m = SmallTiltedCylinder();
  for (int rings : {-1, 9}) {
    for (int where = 0; where < 2; ++where) {
      GenerateOptions o;
      if (where == 0) o.fit.released_pillow_rings = rings;
      else o.fit.retries.back().released_pillow_rings = rings;
      const auto r = GenerateMesh(m, o, {});
      ASSERT_FALSE(r.ok()) << rings;
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
      EXPECT_NE(r.error().message.find(where == 0 ? "fit pillow rings" : "fit retry pillow rings"), std::string::npos)
          << r.error().message;
    }
  }
}

TEST(FitBoundaries, BadUntanglingThresholdsAreRejected) {
  const Model m = SmallTiltedCylinder();
  for (double t : {0.0, -0.5, 1.5, std::nan("")}) {
    for (int where = 0; where < 2; ++where) {
      GenerateOptions o;
      if (where == 0) o.fit.untangle_below = t;
      else o.fit.retries.back().untangle_below = t;  // the last retry, which a run may never reach
      const auto r = GenerateMesh(m, o, {});
      ASSERT_FALSE(r.ok()) << t;
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
      EXPECT_NE(r.error().message.find(where == 0 ? "fit untangling threshold" : "fit retry untangling threshold"),
                std::string::npos)
          << r.error().message;
    }
  }
}

// A small tilted cylinder's attempts run one by one and with the next one run ahead
// (GenerateOptions::attempt_threads): the same attempts are taken, so the meshes agree to the
// bit, and so do the figures and the messages (their timings aside), in their order. Twice:
// with the improvement target out of reach, so every retry is made (each run ahead of its
// turn; the improvement stage off, which changes nothing in how the attempts are taken), and
// with the defaults, where the retry run ahead of the first attempt is stopped unused.
TEST(FitBoundaries, AttemptsRunAheadGiveTheMeshOfAttemptsInTurn) {
  const Model m = SmallTiltedCylinder();
  struct Run {
    std::vector<std::string> notes;
    std::optional<Result<MeshResult>> out;
  };
  auto run = [&](GenerateOptions o, int threads) {
    Run r;
    RunContext ctx;
    const std::regex timing("[0-9.e+-]+ s\\b");
    ctx.log = [&r, &timing](LogLevel, std::string_view message) {
      r.notes.push_back(std::regex_replace(std::string(message), timing, "T s"));
    };
    o.attempt_threads = threads;
    r.out = GenerateMesh(m, o, ctx);
    return r;
  };
  GenerateOptions every_retry;
  every_retry.improve.mode = ImproveMode::kOff;
  every_retry.improve.target_min_sj = 0.95;
  every_retry.fit.retries.resize(4);
  every_retry.lattice_retry = LatticeRetry::kOff;  // the five attempts on one lattice
  struct Row {
    const char* name;
    GenerateOptions options;
    std::uint64_t attempts;  // 0: not pinned
  };
  for (const Row& row : {Row{"every retry", every_retry, 5}, Row{"defaults", GenerateOptions{}, 0}}) {
    const Run in_turn = run(row.options, 1), ahead = run(row.options, 2);
    ASSERT_TRUE(in_turn.out->ok()) << in_turn.out->error().message;
    ASSERT_TRUE(ahead.out->ok()) << ahead.out->error().message;
    const MeshResult& a = in_turn.out->value();
    const MeshResult& b = ahead.out->value();
    if (row.attempts != 0) {
      EXPECT_EQ(a.fit.attempts, row.attempts) << row.name;
    }
    EXPECT_EQ(a.fit.attempts, b.fit.attempts) << row.name;
    EXPECT_EQ(a.mesh.xyz, b.mesh.xyz) << row.name;
    EXPECT_EQ(a.mesh.hexes, b.mesh.hexes) << row.name;
    EXPECT_EQ(a.mesh.hex_material, b.mesh.hex_material) << row.name;
    EXPECT_EQ(a.improve.min_sj_after, b.improve.min_sj_after) << row.name;
    EXPECT_EQ(a.fit.feature_nodes_released, b.fit.feature_nodes_released) << row.name;
    EXPECT_EQ(in_turn.notes, ahead.notes) << row.name;
  }
}

TEST(FitBoundaries, BadAttemptThreadsAreRejected) {
  const Model m = SmallTiltedCylinder();
  for (int threads : {0, -1, kMaxAttemptThreads + 1}) {
    GenerateOptions o;
    o.attempt_threads = threads;
    const auto r = GenerateMesh(m, o, {});
    ASSERT_FALSE(r.ok()) << threads;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find("attempt threads"), std::string::npos) << r.error().message;
  }
}

}  // namespace
}  // namespace hexmesh
