// Tessellation of prisms with arcs and of cylinders: closed, outward, self-intersection free
// (CheckSurface), exact planar faces where the shape has them, volumes within the chord
// deviation of the exact ones, and the exact outline area.
#include "core/tessellate.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "core/check_surface.h"
#include "core/triangulate_polygon.h"
#include "test_surfaces.h"

namespace hexmesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

double SignedVolume(const TriangleSurface& s) {
  double v = 0;
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                          c = s.vertex(s.triangles[3 * t + 2]);
    v += a.dot(b.cross(c));
  }
  return v / 6.0;
}

// The outer outline of the TEAM 7 coil: x 94..294, y 0..200, corner radius 50.
Prism Team7Coil(Axis axis = Axis::kZ, bool clockwise = false) {
  Prism p = testing::Racetrack(94, 294, 0, 200, 50, 100, 200);
  p.axis = axis;
  if (clockwise) {  // the same outline traversed the other way: edge i+1 -> i gets -bulge[i]
    Prism r = p;
    const std::size_t n = p.outline.size();
    for (std::size_t i = 0; i < n; ++i) {
      r.outline[i] = p.outline[n - 1 - i];
      r.bulge[i] = -p.bulge[(2 * n - 2 - i) % n];
    }
    return r;
  }
  return p;
}

double Team7Area() { return 200.0 * 200.0 - (4.0 - kPi) * 50.0 * 50.0; }

TEST(OutlineArea, Team7CoilExact) {
  for (bool cw : {false, true}) {
    const double a = OutlineArea(Team7Coil(Axis::kZ, cw));
    EXPECT_NEAR(a, Team7Area(), 1e-9 * Team7Area()) << (cw ? "clockwise" : "counter-clockwise");
  }
}

TEST(OutlineArea, Table) {
  struct Case {
    std::string name;
    std::vector<Eigen::Vector2d> outline;
    std::vector<double> bulge;
    double area;
  };
  const std::vector<Case> cases = {
      {"unit square", {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {}, 1.0},
      {"square clockwise", {{0, 0}, {0, 1}, {1, 1}, {1, 0}}, {}, 1.0},
      {"circle from two half arcs", {{-1, 0}, {1, 0}}, {1, 1}, kPi},
      {"circle clockwise", {{-1, 0}, {1, 0}}, {-1, -1}, kPi},
      // Square 2x2 with a half disc of radius 1 cut out of its bottom edge (concave arc:
      // clockwise seen from inside a counter-clockwise outline).
      {"square with a bite", {{-1, 0}, {1, 0}, {1, 2}, {-1, 2}}, {-1, 0, 0, 0}, 4.0 - kPi / 2},
      {"D shape", {{0, -1}, {0, 1}}, {0, 1}, kPi / 2},
  };
  for (const auto& c : cases) {
    Prism p;
    p.outline = c.outline;
    p.bulge = c.bulge;
    EXPECT_NEAR(OutlineArea(p), c.area, 1e-12 * c.area) << c.name;
  }
}

struct PrismCase {
  std::string name;
  Prism prism;
  double arc_length;  // total length of the arcs (for the volume bound)
};

std::vector<PrismCase> PrismCases() {
  std::vector<PrismCase> out;
  for (Axis a : {Axis::kZ, Axis::kX, Axis::kY})
    out.push_back({"team7 axis " + std::to_string(static_cast<int>(a)), Team7Coil(a), 4 * 0.5 * kPi * 50});
  out.push_back({"team7 clockwise", Team7Coil(Axis::kZ, true), 4 * 0.5 * kPi * 50});
  {
    Prism p;  // L with a slanted edge
    p.axis = Axis::kZ;
    p.low = -1;
    p.high = 0.5;
    p.outline = {{0, 0}, {2, 0}, {2, 1}, {1, 1.5}, {1, 2}, {0, 2}};
    out.push_back({"L slanted", p, 0});
  }
  {
    Prism p;  // a disc
    p.axis = Axis::kX;
    p.low = 0;
    p.high = 3;
    p.outline = {{-1, 0}, {1, 0}};
    p.bulge = {1, 1};
    out.push_back({"disc", p, 2 * kPi});
  }
  {
    Prism p;  // a square with a concave bite
    p.axis = Axis::kY;
    p.low = 0;
    p.high = 1;
    p.outline = {{-1, 0}, {1, 0}, {1, 2}, {-1, 2}};
    p.bulge = {-1, 0, 0, 0};
    out.push_back({"bite", p, kPi});
  }
  return out;
}

TEST(TessellatePrism, ClosedOutwardExactCapsAndVolume) {
  TessellateOptions opt;
  opt.chord_tolerance = 1e-2;
  for (const auto& c : PrismCases()) {
    SCOPED_TRACE(c.name);
    auto t = TessellatePrism(c.prism, opt);
    ASSERT_TRUE(t.ok()) << t.error().message;
    EXPECT_LE(t->max_deviation, opt.chord_tolerance);
    if (c.arc_length == 0) {
      EXPECT_EQ(t->max_deviation, 0.0);
    }
    EXPECT_NEAR(t->exact_volume, OutlineArea(c.prism) * (c.prism.high - c.prism.low), 1e-12 * t->exact_volume);
    // Caps exactly on their planes.
    const int k = static_cast<int>(c.prism.axis);
    for (std::size_t v = 0; v < t->surface.vertex_count(); ++v) {
      const double w = t->surface.vertex(v)[k];
      EXPECT_TRUE(w == c.prism.low || w == c.prism.high) << "vertex " << v;
    }
    TriangleSurface s = t->surface;
    auto report = CheckSurface(s, SurfaceCheckOptions{}, RunContext{});
    ASSERT_TRUE(report.ok()) << report.error().message;
    EXPECT_FALSE(report->flipped);
    EXPECT_EQ(report->dropped_degenerate, 0u);
    EXPECT_EQ(report->merged_vertices, 0u);
    // The chords cut off at most (arc length) x (deviation) of outline area per arc side.
    const double v = SignedVolume(t->surface);
    const double bound = c.arc_length * t->max_deviation * (c.prism.high - c.prism.low) + 1e-9 * t->exact_volume;
    EXPECT_NEAR(v, t->exact_volume, bound);
    EXPECT_GT(v, 0);
  }
}

TEST(OutlinePolygon, CounterClockwiseAndChordCounts) {
  TessellateOptions opt;
  opt.chord_tolerance = 1e-3;
  for (bool cw : {false, true}) {
    auto poly = OutlinePolygon(Team7Coil(Axis::kZ, cw), opt);
    ASSERT_TRUE(poly.ok()) << poly.error().message;
    EXPECT_GT(PolygonSignedArea(*poly), 0);
    // Every chord point lies on its arc (within rounding) and every chord's sagitta is
    // within the tolerance: check the chord midpoints' distance from the corner centres.
    const std::vector<Eigen::Vector2d> centres = {{244, 50}, {244, 150}, {144, 150}, {144, 50}};
    for (std::size_t i = 0; i < poly->size(); ++i) {
      const Eigen::Vector2d a = (*poly)[i], b = (*poly)[(i + 1) % poly->size()];
      for (const auto& c : centres) {
        if (std::fabs((a - c).norm() - 50) < 1e-9 && std::fabs((b - c).norm() - 50) < 1e-9 && (a - b).norm() < 50) {
          const double sag = 50 - (0.5 * (a + b) - c).norm();
          EXPECT_LE(sag, opt.chord_tolerance * (1 + 1e-9));
          EXPECT_GT(sag, 0);
        }
      }
    }
  }
  // A full circle of radius 1: 16 chords at least, max_segments at most.
  Prism disc;
  disc.outline = {{-1, 0}, {1, 0}};
  disc.bulge = {1, 1};
  opt.chord_tolerance = 10;
  EXPECT_EQ(OutlinePolygon(disc, opt)->size(), 16u);
  opt.chord_tolerance = 1e-12;
  opt.max_segments = 100;
  EXPECT_EQ(OutlinePolygon(disc, opt)->size(), 100u);
  opt.chord_tolerance = 1e-3;
  opt.max_segments = 4096;
  // r (1 - cos(pi / n)) <= 1e-3  <=>  n >= pi / acos(1 - 1e-3) = 70.2...
  EXPECT_EQ(OutlinePolygon(disc, opt)->size(), 72u);  // 36 per half circle
}

TEST(TessellateCylinder, ClosedOutwardVolumeAndExactCaps) {
  struct Case {
    std::string name;
    Cylinder cyl;
    int axis;  // coordinate axis, or -1
  };
  const std::vector<Case> cases = {
      {"z", {{0, 0, 0}, {0, 0, 2}, 1.0}, 2},
      {"-x", {{1, 2, 3}, {-5, 0, 0}, 0.5}, 0},
      {"y offset", {{0.1, -3.3, 7.7}, {0, 0.3, 0}, 2.5}, 1},
      {"oblique", {{1, 1, 1}, {1, 2, 3}, 0.7}, -1},
  };
  TessellateOptions opt;
  opt.chord_tolerance = 1e-3;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    auto t = TessellateCylinder(c.cyl, opt);
    ASSERT_TRUE(t.ok()) << t.error().message;
    const double r = c.cyl.radius, len = c.cyl.axis.norm();
    EXPECT_LE(t->max_deviation, opt.chord_tolerance);
    EXPECT_DOUBLE_EQ(t->exact_volume, kPi * r * r * len);
    const std::size_t ring = (t->surface.vertex_count()) / 2;
    EXPECT_GE(ring, 16u);
    EXPECT_NEAR(t->max_deviation, r * (1 - std::cos(kPi / ring)), 1e-15);
    // The inscribed polygon prism's volume exactly, and the bound from the deviation.
    const double poly_volume = 0.5 * ring * r * r * std::sin(2 * kPi / ring) * len;
    const double v = SignedVolume(t->surface);
    EXPECT_NEAR(v, poly_volume, 1e-9 * poly_volume);
    EXPECT_LE(t->exact_volume - v, 2 * kPi * r * t->max_deviation * len);
    EXPECT_GE(t->exact_volume - v, 0);
    // Ring vertices at the radius, caps exactly planar on coordinate axes.
    const Eigen::Vector3d dir = c.cyl.axis / len;
    for (std::size_t i = 0; i < t->surface.vertex_count(); ++i) {
      const Eigen::Vector3d p = t->surface.vertex(i) - c.cyl.base;
      const double along = p.dot(dir);
      EXPECT_NEAR((p - along * dir).norm(), r, 1e-12 * (1 + c.cyl.base.norm()));
      if (c.axis >= 0) {
        const double w = t->surface.vertex(i)[c.axis];
        EXPECT_TRUE(w == c.cyl.base[c.axis] || w == c.cyl.base[c.axis] + c.cyl.axis[c.axis]) << i;
      }
    }
    TriangleSurface s = t->surface;
    auto report = CheckSurface(s, SurfaceCheckOptions{}, RunContext{});
    ASSERT_TRUE(report.ok()) << report.error().message;
    EXPECT_FALSE(report->flipped);
    EXPECT_EQ(report->dropped_degenerate, 0u);
  }
}

TEST(Tessellate, InvalidInput) {
  TessellateOptions opt;
  Cylinder good{{0, 0, 0}, {0, 0, 1}, 1};
  struct CylCase {
    std::string name;
    Cylinder cyl;
    TessellateOptions opt;
    std::string needle;
  };
  TessellateOptions zero_tol;
  zero_tol.chord_tolerance = 0;
  TessellateOptions nan_tol;
  nan_tol.chord_tolerance = std::nan("");
  TessellateOptions few;
  few.max_segments = 8;
  const std::vector<CylCase> cyls = {
      {"radius 0", {{0, 0, 0}, {0, 0, 1}, 0}, opt, "radius"},
      {"radius NaN", {{0, 0, 0}, {0, 0, 1}, std::nan("")}, opt, "radius"},
      {"axis 0", {{0, 0, 0}, {0, 0, 0}, 1}, opt, "axis"},
      {"axis inf", {{0, 0, 0}, {0, 0, HUGE_VAL}, 1}, opt, "axis"},
      {"base NaN", {{std::nan(""), 0, 0}, {0, 0, 1}, 1}, opt, "base"},
      {"tolerance 0", good, zero_tol, "chord_tolerance"},
      {"tolerance NaN", good, nan_tol, "chord_tolerance"},
      {"max_segments", good, few, "max_segments"},
  };
  for (const auto& c : cyls) {
    auto t = TessellateCylinder(c.cyl, c.opt);
    ASSERT_FALSE(t.ok()) << c.name;
    EXPECT_EQ(t.error().code, ErrorCode::kInvalidArgument) << c.name;
    EXPECT_NE(t.error().message.find(c.needle), std::string::npos) << c.name << ": " << t.error().message;
  }
  struct PrismBad {
    std::string name;
    std::vector<Eigen::Vector2d> outline;
    std::vector<double> bulge;
    double low, high;
    std::string needle;
  };
  const std::vector<PrismBad> prisms = {
      {"zero-length edge", {{0, 0}, {1, 0}, {1, 0}, {0, 1}}, {}, 0, 1, "zero length"},
      {"bow tie", {{0, 0}, {1, 1}, {1, 0}, {0, 1}}, {}, 0, 1, "intersects itself"},
      {"bulge count", {{0, 0}, {1, 0}, {0, 1}}, {0.5}, 0, 1, "bulge"},
      {"huge bulge", {{0, 0}, {1, 0}, {0, 1}}, {0, 0, 2e3}, 0, 1, "bulge"},
      {"low >= high", {{0, 0}, {1, 0}, {0, 1}}, {}, 1, 1, "low < high"},
      {"two points", {{0, 0}, {1, 0}}, {}, 0, 1, "3 points"},
      // A near-full circle (radius ~0.25) on the short left edge of a thin rectangle, bulging
      // into it: it crosses the bottom and top edges.
      {"arc through the outline", {{0, 0}, {2, 0}, {2, 0.1}, {0, 0.1}}, {0, 0, 0, -10}, 0, 1, "intersects itself"},
  };
  for (const auto& c : prisms) {
    Prism p;
    p.outline = c.outline;
    p.bulge = c.bulge;
    p.low = c.low;
    p.high = c.high;
    auto t = TessellatePrism(p, opt);
    ASSERT_FALSE(t.ok()) << c.name;
    EXPECT_EQ(t.error().code, ErrorCode::kInvalidArgument) << c.name;
    EXPECT_NE(t.error().message.find(c.needle), std::string::npos) << c.name << ": " << t.error().message;
  }
}

}  // namespace
}  // namespace hexmesh
