// The untangling energy kept between one node's evaluations (NodeEnergy) against the full sum
// of every corner term, to the bit (also where it skips terms a small move cannot change), and
// its value on ideal cubes.
#include "core/untangle_energy.h"

#include <algorithm>
#include <random>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include "core/hex_numbering.h"
#include "unit_cube_block.h"

namespace hexmesh {
namespace {

using Block = testing::UnitCubeBlock;

// The energy as the definition says: every corner term of every hex, in order.
double FullSum(const Block& b, double below) {
  double e = 0.0;
  for (std::uint32_t h : b.at_middle)
    for (int c = 0; c < 8; ++c) e += UntangleCornerTerm(b.xyz, &b.hexes[8 * h], c, below);
  return e;
}

TEST(NodeEnergy, IdealCubesHaveEnergyOnlyAboveOne) {
  // Every corner of a unit cube has a normalized Jacobian of exactly 1.
  struct Row {
    double below, energy;
  };
  for (const Row& r : {Row{0.5, 0.0}, Row{1.0, 0.0}, Row{1.5, 64 * 0.25}}) {
    Block b;
    NodeEnergy e(b.xyz, b.hexes, r.below);
    EXPECT_DOUBLE_EQ(e.Start(b.middle(), b.at_middle.data(), b.at_middle.data() + b.at_middle.size()), r.energy)
        << "below " << r.below;
    EXPECT_DOUBLE_EQ(e.Moved(), r.energy) << "below " << r.below;
  }
}

TEST(NodeEnergy, AMovedNodesEnergyIsTheFullSumToTheBit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3), far(-1.5, 1.5);
  for (double below : {0.5, 1.2}) {
    Block b;
    for (double& x : b.xyz) x += jitter(rng);
    NodeEnergy e(b.xyz, b.hexes, below);
    const double start = e.Start(b.middle(), b.at_middle.data(), b.at_middle.data() + b.at_middle.size());
    EXPECT_EQ(start, FullSum(b, below));
    const std::uint32_t m = b.middle();
    const Eigen::Vector3d home(b.xyz[3 * m], b.xyz[3 * m + 1], b.xyz[3 * m + 2]);
    for (int trial = 0; trial < 200; ++trial) {
      // Small moves, large ones (they invert hexes), very far ones (the node's edges so long
      // that a neighbour's kept edges fall below a tenth of its mean edge: the short-edge clamp
      // decides their divisor) and onto a neighbour (a collapsed edge at the node).
      const double reach = trial % 4 == 0 ? 0.01 : trial % 4 == 1 ? 1.5 : 40.0;
      for (int a = 0; a < 3; ++a) b.xyz[3 * m + a] = home[a] + reach * far(rng) / 1.5;
      if (trial % 10 == 9)
        for (int a = 0; a < 3; ++a) b.xyz[3 * m + a] = b.xyz[3 * 12 + a];
      const double full = FullSum(b, below);
      EXPECT_EQ(e.Moved(), full) << "below " << below << " trial " << trial;
    }
  }
}

TEST(NodeEnergy, ANodeAtTwoCornersOfAHexIsEvaluatedInFull) {
  // Hex 0 collapsed along one edge: its corner 1 is the middle node too, so the middle node is
  // at corners 1 and 6 (hex 0 is the block's cube at the origin).
  Block b;
  b.hexes[1] = b.middle();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2);
  NodeEnergy e(b.xyz, b.hexes, 0.5);
  std::vector<std::uint32_t> at = b.at_middle;
  at.insert(at.begin(), 0);  // listed once per corner at the node, as Incidence does
  auto full = [&] {
    double s = 0.0;
    for (std::uint32_t h : at)
      for (int c = 0; c < 8; ++c) s += UntangleCornerTerm(b.xyz, &b.hexes[8 * h], c, 0.5);
    return s;
  };
  EXPECT_EQ(e.Start(b.middle(), at.data(), at.data() + at.size()), full());
  for (int trial = 0; trial < 50; ++trial) {
    for (int a = 0; a < 3; ++a) b.xyz[3 * b.middle() + a] += jitter(rng);
    EXPECT_EQ(e.Moved(), full()) << "trial " << trial;
  }
}

// The normalized corner Jacobian of the terms (no short-edge clamp: the block's edges are
// within 0.4 and 1.6 of each other, far from a tenth of their mean).
double CornerJacobian(const Block& b, const std::uint32_t* hv, int c) {
  auto at = [&](int k) { return Eigen::Vector3d(b.xyz[3 * hv[k]], b.xyz[3 * hv[k] + 1], b.xyz[3 * hv[k] + 2]); };
  Eigen::Vector3d e[3];
  for (int k = 0; k < 3; ++k) e[k] = (at(hex::kCornerFrame[c][k]) - at(c)).normalized();
  return e[0].dot(e[1].cross(e[2]));
}

TEST(NodeEnergy, TermsAtZeroAreSkippedOnlyWhileTheMoveCannotLiftThem) {
  // The bar just under the least Jacobian the middle node changes: every term it changes is 0
  // at Start, the tightest 1e-7 from becoming positive (the other corners' terms stay as they
  // are). Moves far too small to reach it may keep those terms at 0 unevaluated; larger ones
  // must not (a bound 1000 times too loose fails here).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3), dir(-1.0, 1.0);
  Block b;
  for (double& x : b.xyz) x += jitter(rng);
  const std::uint32_t m = b.middle();
  double least = 1.0;
  for (std::uint32_t h : b.at_middle)
    for (int c = 0; c < 8; ++c) {
      const std::uint32_t* hv = &b.hexes[8 * h];
      bool changes = hv[c] == m;
      for (int k = 0; k < 3; ++k) changes = changes || hv[hex::kCornerFrame[c][k]] == m;
      if (changes) least = std::min(least, CornerJacobian(b, hv, c));
    }
  ASSERT_GT(least, 0.2);
  const double below = least - 1e-7;
  NodeEnergy e(b.xyz, b.hexes, below);
  const double start = e.Start(m, b.at_middle.data(), b.at_middle.data() + b.at_middle.size());
  ASSERT_EQ(start, FullSum(b, below));
  const Eigen::Vector3d home(b.xyz[3 * m], b.xyz[3 * m + 1], b.xyz[3 * m + 2]);
  struct Row {
    double reach;
    bool some_lifted;  // whether some of the 40 directions lift a term above 0
  };
  for (const Row& row : {Row{1e-10, false}, Row{1e-9, false}, Row{1e-6, true}, Row{1e-4, true}, Row{1e-2, true}}) {
    int lifted = 0;
    for (int trial = 0; trial < 40; ++trial) {
      Eigen::Vector3d d(dir(rng), dir(rng), dir(rng));
      d *= row.reach / d.norm();
      for (int a = 0; a < 3; ++a) b.xyz[3 * m + a] = home[a] + d[a];
      const double moved = e.Moved();
      EXPECT_EQ(moved, FullSum(b, below)) << "reach " << row.reach << " trial " << trial;
      lifted += moved != start;
    }
    EXPECT_EQ(lifted > 0, row.some_lifted) << "reach " << row.reach;
  }
}

}  // namespace
}  // namespace hexmesh
