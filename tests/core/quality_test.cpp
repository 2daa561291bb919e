// Quality kernels on ideal and distorted elements, table-driven with explicit tolerances.
#include "core/quality.h"

#include <cstring>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace hexmesh {
namespace {

std::array<Eigen::Vector3d, 8> Box(double a, double b, double c) {
  return {{{0, 0, 0}, {a, 0, 0}, {a, b, 0}, {0, b, 0}, {0, 0, c}, {a, 0, c}, {a, b, c}, {0, b, c}}};
}

struct Case {
  const char* name;
  std::array<Eigen::Vector3d, 8> hex;
  double scaled_jacobian;
  double volume;
  double g;
  bool box;  // IsAxisAlignedBox: the closed-form path
};

std::vector<Case> Cases() {
  auto sheared = Box(1, 1, 1);
  for (int c = 4; c < 8; ++c) sheared[c].x() += 1;  // top shifted by 1 in x: 45 degrees
  auto inverted = Box(1, 1, 1);
  std::swap(inverted[0], inverted[4]);
  std::swap(inverted[1], inverted[5]);
  std::swap(inverted[2], inverted[6]);
  std::swap(inverted[3], inverted[7]);
  return {
      {"unit cube", Box(1, 1, 1), 1.0, 1.0, 0.0, true},
      {"box 2 x 1 x 1", Box(2, 1, 1), 1.0, 2.0, 1.0 - (4 * 0.5 + 1 + 1) / 6.0, true},
      {"box 3 x 2 x 1", Box(3, 2, 1), 1.0, 6.0, 1.0 - (2 * (2.0 / 3) + 2 * (1.0 / 3) + 2 * 0.5) / 6.0, true},
      // Shear by 45 degrees: every corner frame has det = sin 45; the four side faces have edges 1 and sqrt 2.
      {"sheared 45 degrees", sheared, std::sqrt(0.5), 1.0, 1.0 - (2 * 1.0 + 4 * (1 / std::sqrt(2.0))) / 6.0, false},
      {"inverted cube", inverted, -1.0, -1.0, 0.0, false},
  };
}

TEST(Quality, KernelsOnIdealAndDistortedElements) {
  for (const Case& c : Cases()) {
    EXPECT_NEAR(ScaledJacobian(c.hex), c.scaled_jacobian, 1e-12) << c.name;
    EXPECT_NEAR(HexVolume(c.hex), c.volume, 1e-12) << c.name;
    EXPECT_NEAR(GeometricIrregularity(c.hex), c.g, 1e-12) << c.name;
    EXPECT_EQ(IsAxisAlignedBox(c.hex), c.box) << c.name;
  }
}

// Verdict's hex scaled Jacobian written plainly, corner by corner: the worst corner's
// determinant of its three normalized frame edges; 0 when an edge has collapsed.
double ScaledJacobianCornerByCorner(const std::array<Eigen::Vector3d, 8>& p) {
  constexpr int frame[8][3] = {{1, 3, 4}, {2, 0, 5}, {3, 1, 6}, {0, 2, 7}, {7, 5, 0}, {4, 6, 1}, {5, 7, 2}, {6, 4, 3}};
  double worst = 1.0;
  for (int c = 0; c < 8; ++c) {
    Eigen::Vector3d e[3];
    for (int k = 0; k < 3; ++k) {
      e[k] = p[frame[c][k]] - p[c];
      if (e[k].norm() == 0) return 0.0;
      e[k] /= e[k].norm();
    }
    worst = std::min(worst, e[0].dot(e[1].cross(e[2])));
  }
  return worst;
}

TEST(Quality, ScaledJacobianIsTheCornerByCornerFormulaToTheBit) {
  // ScaledJacobian normalizes each of the 12 edges once for the two corners that share it.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.45, 0.45);
  // Bit for bit, the sign of an exact 0 included (EXPECT_EQ would take -0 for +0).
  auto same_bits = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  std::uniform_int_distribution<int> step(-1, 1);
  int zeros = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    auto hex = Box(1, 2, 0.5);
    for (auto& p : hex)
      for (int a = 0; a < 3; ++a)
        if (trial % 4 == 3) p[a] += step(rng);  // on a grid: flat corners, exact zeros
        else p[a] += (trial % 2 ? 3 : 1) * jitter(rng);  // odd trials: tangled
    const double fast = ScaledJacobian(hex), plain = ScaledJacobianCornerByCorner(hex);
    zeros += plain == 0;
    EXPECT_TRUE(same_bits(fast, plain)) << "trial " << trial << ": " << fast << " vs " << plain;
  }
  EXPECT_GT(zeros, 10);  // the grid trials reach exact zeros
  auto collapsed = Box(1, 1, 1);
  collapsed[6] = collapsed[7];
  EXPECT_EQ(ScaledJacobian(collapsed), 0.0);
}

TEST(Quality, TrilinearVolumeIsExactForANonPlanarHex) {
  // Lift one top corner: the exact volume of the trilinear map is 1 + 1/4 (the lift integrates
  // as u v w over the cube, times the lift).
  auto h = Box(1, 1, 1);
  h[6].z() += 1.0;
  EXPECT_NEAR(HexVolume(h), 1.25, 1e-12);
}

// A 2 x 2 x 2 grid of unit cubes: one inner node, degree 6; every cube is ideal.
HexMesh Grid2() {
  HexMesh m;
  auto id = [](int i, int j, int k) { return static_cast<std::uint32_t>(i + 3 * (j + 3 * k)); };
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) m.xyz.insert(m.xyz.end(), {double(i), double(j), double(k)});
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) {
        m.hexes.insert(m.hexes.end(), {id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k),
                                       id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)});
        m.hex_material.push_back(i == 0 ? 1 : 2);
      }
  m.regions = {{1, "left"}, {2, "right"}};
  return m;
}

TEST(Quality, ReportOnAGrid) {
  const HexMesh m = Grid2();
  const QualityReport q = MeasureQuality(m, {0, 0, 0}, {2, 2, 2});
  EXPECT_EQ(q.nodes, 27u);
  EXPECT_EQ(q.hexes, 8u);
  EXPECT_EQ(q.inner_nodes, 1u);
  EXPECT_DOUBLE_EQ(q.eps_t, 0.0);
  EXPECT_DOUBLE_EQ(q.eps_g, 0.0);
  EXPECT_DOUBLE_EQ(q.scaled_jacobian.min, 1.0);
  EXPECT_EQ(q.scaled_jacobian.histogram[19], 8u);
  ASSERT_EQ(q.materials.size(), 2u);
  EXPECT_EQ(q.materials[0].hexes, 4u);
  EXPECT_NEAR(q.materials[1].volume, 4.0, 1e-12);
}

TEST(Quality, EpsTCountsIrregularInnerNodes) {
  // Move the domain bounds outward so that every node is inner: corners of the grid have
  // degree 3, edge midpoints 4, face centres 5, the centre 6.
  const QualityReport q = MeasureQuality(Grid2(), {-1, -1, -1}, {3, 3, 3});
  EXPECT_EQ(q.inner_nodes, 27u);
  const double expected = (8 * 3 + 12 * 2 + 6 * 1 + 0) / 27.0;
  EXPECT_NEAR(q.eps_t, expected, 1e-12);
}

}  // namespace
}  // namespace hexmesh

namespace hexmesh {
namespace {

TEST(Quality, CancelFlagStopsTheMeasurement) {
  std::atomic<bool> cancel{true};
  RunContext ctx;
  ctx.cancel = &cancel;
  const QualityReport q = MeasureQuality(Grid2(), {0, 0, 0}, {2, 2, 2}, &ctx);
  EXPECT_EQ(q.materials[0].hexes + q.materials[1].hexes, 0u);  // stopped before the first hex
  EXPECT_EQ(q.inner_nodes, 0u);
}

}  // namespace
}  // namespace hexmesh
