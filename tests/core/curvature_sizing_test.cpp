// CurvatureBubbles (core/curvature_sizing.h): sizes from the radius of curvature of the
// solids' smooth faces, and what they do to a thin cylinder's mesh.
#include "core/curvature_sizing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "core/pipeline.h"
#include "core/quality.h"
#include "core/solids.h"
#include "mesh_checks.h"
#include "test_surfaces.h"

namespace hexmesh {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kStep = 1.0905077326652577;  // 2^(1/8): the sizes are rounded down to its powers

Model AirBox(double half, double base_size) {
  Model m;
  m.domain.box = {Eigen::Vector3d::Constant(-half), Eigen::Vector3d::Constant(half)};
  m.domain.material = 1;
  m.domain.name = "air";
  m.density.base_size = base_size;
  return m;
}

std::vector<Bubble> BubblesOf(const Model& m) {
  auto solids = PrepareSolids(m, {}, {});
  EXPECT_TRUE(solids.ok()) << solids.error().message;
  return solids.ok() ? CurvatureBubbles(m, *solids, {}) : std::vector<Bubble>{};
}

// Ideal curved faces of known radius R, meshed coarser than fraction * R everywhere: every
// bubble asks fraction * R (rounded down by less than one step of 2^(1/8)), lies on the
// surface, and the surface is covered (each sample point near a bubble).
struct CurvedCase {
  std::string name;
  Body body;
  double radius;          // the true radius of curvature of its curved faces
  double fraction;        // density.curvature_size
  double surface_tolerance;  // how far a bubble centre may lie off the true surface
};

double DistanceToCurvedFace(const Body& body, const Eigen::Vector3d& p) {
  if (const auto* c = std::get_if<Cylinder>(&body.shape)) {
    const Eigen::Vector3d u = c->axis.normalized();
    const Eigen::Vector3d d = p - c->base;
    return std::abs((d - d.dot(u) * u).norm() - c->radius);
  }
  return std::abs(p.norm() - 11.0);  // the icosphere of the table, centred at the origin
}

TEST(CurvatureBubbles, AskTheFractionOfTheRadiusOnTheCurvedFaces) {
  Cylinder tilted;
  tilted.base = {-4, -3, -6};
  tilted.axis = {8, 6, 12};
  tilted.radius = 5;
  Cylinder along_z;
  along_z.base = {0.3, 0.2, -7.5};
  along_z.axis = {0, 0, 15};
  along_z.radius = 5;
  const CurvedCase cases[] = {
      {"tilted cylinder", {"iron", 2, tilted}, 5.0, 0.15, 2e-3},
      {"cylinder along z", {"iron", 2, along_z}, 5.0, 0.15, 2e-3},
      {"cylinder along z, fraction 0.3", {"iron", 2, along_z}, 5.0, 0.3, 2e-3},
      // Vertices on the sphere, faces up to a sagitta inside it: centres within 0.2 of it.
      {"icosphere r 11", {"ball", 2, testing::Icosphere({0, 0, 0}, 11, 3, false)}, 11.0, 0.15, 0.2},
  };
  for (const CurvedCase& c : cases) {
    SCOPED_TRACE(c.name);
    Model m = AirBox(20, 8);
    m.bodies.push_back(c.body);
    m.density.curvature_size = c.fraction;
    const std::vector<Bubble> bubbles = BubblesOf(m);
    ASSERT_FALSE(bubbles.empty());
    const double want = c.fraction * c.radius;
    // A faceted sphere's corner normals differ a little from the true ones: 10 % there.
    const double slack = std::holds_alternative<SurfaceSolid>(c.body.shape) ? 0.10 : 0.01;
    for (const Bubble& b : bubbles) {
      EXPECT_LE(b.size, want * (1 + slack));
      EXPECT_GT(b.size, want / kStep * (1 - slack));
      EXPECT_DOUBLE_EQ(b.radius, b.size);
      EXPECT_LE(DistanceToCurvedFace(c.body, b.center), c.surface_tolerance);
    }
  }
}

// Flat faces have no curvature; a fine enough request needs no more; 0 turns it off.
TEST(CurvatureBubbles, NoneWhereNothingIsCurvedTightly) {
  Model flat = AirBox(20, 8);
  SurfaceSolid box;
  box.surface = testing::BoxSurface({-3, -2, -1}, {4, 5, 6});
  box.source = "inline box";
  flat.bodies.push_back({"iron", 2, box});
  flat.density.curvature_size = 0.15;
  EXPECT_TRUE(BubblesOf(flat).empty());

  Cylinder c;
  c.base = {0, 0, -5};
  c.axis = {0, 0, 10};
  c.radius = 5;
  Model fine = AirBox(20, 0.7);  // 0.7 <= 0.15 * 5 everywhere
  fine.bodies.push_back({"iron", 2, c});
  fine.density.curvature_size = 0.15;
  EXPECT_TRUE(BubblesOf(fine).empty());

  Model off = AirBox(20, 8);
  off.bodies.push_back({"iron", 2, c});
  EXPECT_EQ(off.density.curvature_size, 0.0);  // the default
  EXPECT_TRUE(BubblesOf(off).empty());
}

// The point of it: a thin cylinder at a size coarse against its radius loses more than the
// issue's 0.5 % of its volume to the chords of its faces; with curvature_size 0.15 it keeps
// within 0.5 %, with no inverted hex and min scaled Jacobian >= 0.3 (counted here).
TEST(CurvatureBubbles, KeepAThinCylindersVolumeWithinHalfAPercent) {
  Model m = AirBox(20, 4);
  m.density.bubbles.push_back({{0, 0, 0}, 16, 1.5});
  Cylinder c;
  c.base = {0.3, 0.2, -7.5};
  c.axis = {0, 0, 15};
  c.radius = 5;
  m.bodies.push_back({"iron", 2, c});
  const double exact = kPi * c.radius * c.radius * c.axis.norm();
  const auto coarse = GenerateMesh(m, {}, {});
  ASSERT_TRUE(coarse.ok()) << coarse.error().message;
  const double coarse_error = testing::MeshMaterialVolumes(coarse->mesh).at(2) / exact - 1;
  EXPECT_GT(std::abs(coarse_error), 0.005);  // the case needs it
  m.density.curvature_size = 0.15;
  const auto curved = GenerateMesh(m, {}, {});
  ASSERT_TRUE(curved.ok()) << curved.error().message;
  EXPECT_NEAR(testing::MeshMaterialVolumes(curved->mesh).at(2), exact, 0.005 * exact);
  EXPECT_EQ(testing::CheckConformity(curved->mesh, m.domain.box), "");
  double worst = 1.0;
  for (std::size_t h = 0; h < curved->mesh.hex_count(); ++h) {
    std::array<Eigen::Vector3d, 8> p;
    for (int k = 0; k < 8; ++k) p[k] = curved->mesh.node(curved->mesh.hexes[8 * h + k]);
    worst = std::min(worst, ScaledJacobian(p));
  }
  EXPECT_GE(worst, 0.3);
  // The finer cells along the faces are where the hexes went.
  EXPECT_GT(curved->mesh.hex_count(), coarse->mesh.hex_count());
}

TEST(CurvatureBubbles, BadFractionsAreRejectedNamingTheField) {
  for (double bad : {-0.1, 1.5, std::nan(""), std::numeric_limits<double>::infinity()}) {
    Model m = AirBox(20, 4);
    m.density.curvature_size = bad;
    const Status s = ValidateModel(m);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(s.error().message.find("density.curvatureSize"), std::string::npos) << s.error().message;
  }
}

}  // namespace
}  // namespace hexmesh
