// ExactMaterialVolumes: the exact volumes fitted meshes are measured against, on models whose
// volumes are known in closed form (racetracks with arcs, boxes), and the cases it must not
// claim to know (a non-convex container, a body the domain cuts).
#include <cmath>
#include <gtest/gtest.h>

#include "core/exact_volumes.h"
#include "core/solids.h"
#include "test_surfaces.h"

namespace hexmesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

using testing::Racetrack;

Model Domain(Eigen::Vector3d lo, Eigen::Vector3d hi) {
  Model m;
  m.domain.box.min = lo;
  m.domain.box.max = hi;
  m.domain.material = 1;
  m.density.base_size = 5;
  return m;
}

const ExactVolume& Of(const std::vector<ExactVolume>& v, int material) {
  for (const ExactVolume& e : v)
    if (e.material == material) return e;
  static const ExactVolume none{};
  ADD_FAILURE() << "no material " << material;
  return none;
}

std::vector<ExactVolume> Volumes(const Model& m) {
  auto solids = PrepareSolids(m, {}, {});
  EXPECT_TRUE(solids.ok()) << solids.error().message;
  return ExactMaterialVolumes(m, solids.value());
}

TEST(ExactMaterialVolumes, TeamSevenNesting) {
  // Plate with a hole (boxes), the racetrack coil and the air inside it (arc prisms).
  Model m = Domain({-200, -200, -150}, {500, 500, 300});
  Box plate{{0, 0, 0}, {294, 294, 19}}, hole{{18, 18, 0}, {126, 126, 19}};
  m.bodies.push_back({"aluminium", 2, plate});
  m.bodies.push_back({"air", 1, hole});
  m.bodies.push_back({"coil", 3, Racetrack(94, 294, 0, 200, 50, 49, 149)});
  m.bodies.push_back({"air", 1, Racetrack(119, 269, 25, 175, 25, 49, 149)});
  const auto v = Volumes(m);
  const double coil = 100 * ((200.0 * 200 - 150.0 * 150) - (4 - kPi) * (50.0 * 50 - 25.0 * 25));
  const double plate_v = 294.0 * 294 * 19 - 108.0 * 108 * 19;
  ASSERT_TRUE(Of(v, 2).known && Of(v, 3).known && Of(v, 1).known);
  EXPECT_NEAR(Of(v, 2).volume, plate_v, 1e-9 * plate_v);
  EXPECT_NEAR(Of(v, 3).volume, coil, 1e-9 * coil);
  EXPECT_NEAR(Of(v, 1).volume, 700.0 * 700 * 450 - plate_v - coil, 1e-9 * 700.0 * 700 * 450);
}

TEST(ExactMaterialVolumes, DisjointAndHiddenBoxes) {
  Model m = Domain({0, 0, 0}, {10, 10, 10});
  m.bodies.push_back({"a", 2, Box{{1, 1, 1}, {3, 3, 3}}});
  m.bodies.push_back({"b", 3, Box{{5, 5, 5}, {6, 7, 8}}});
  m.bodies.push_back({"a2", 2, Box{{1, 1, 1}, {3, 3, 3}}});  // covers the first one whole
  const auto v = Volumes(m);
  EXPECT_TRUE(Of(v, 2).known);
  EXPECT_NEAR(Of(v, 2).volume, 8, 1e-12);
  EXPECT_NEAR(Of(v, 3).volume, 6, 1e-12);
  EXPECT_NEAR(Of(v, 1).volume, 1000 - 14, 1e-9);
}

TEST(ExactMaterialVolumes, NotClaimedForANonConvexContainer) {
  // A U-shaped prism (a slanted edge makes it a solid) with a bar spanning its gap: every
  // corner of the bar lies in the U, but the bar is not inside it.
  Model m = Domain({-5, -5, -5}, {35, 25, 15});
  Prism u;
  u.axis = Axis::kZ;
  u.low = 0;
  u.high = 10;
  u.outline = {{0, 0}, {30, 0}, {30, 20}, {20, 20}, {20, 5}, {10, 5}, {10, 20}, {1, 20}};
  m.bodies.push_back({"u", 2, u});
  m.bodies.push_back({"bar", 3, Box{{5, 15, 2}, {25, 18, 8}}});
  const auto v = Volumes(m);
  EXPECT_FALSE(Of(v, 2).known);
  EXPECT_FALSE(Of(v, 1).known);
}

TEST(ExactMaterialVolumes, NotClaimedForABodyTheDomainCuts) {
  Model m = Domain({-16, -16, -16}, {16, 16, 16});
  Cylinder c;
  c.base = {0, 0, -20};
  c.axis = {0, 0, 40};
  c.radius = 7;
  m.bodies.push_back({"iron", 2, c});
  const auto v = Volumes(m);
  EXPECT_FALSE(Of(v, 2).known);
  EXPECT_FALSE(Of(v, 1).known);
}

}  // namespace
}  // namespace hexmesh
