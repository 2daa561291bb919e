// The untangling energy kept between one node's evaluations (NodeEnergy) against the full sum
// of every corner term, to the bit, and its value on ideal cubes.
#include "core/untangle_energy.h"

#include <random>

#include <gtest/gtest.h>

namespace hexmesh {
namespace {

// A 2 x 2 x 2 block of unit cubes (27 nodes, 8 hexes in canonical numbering); node 13 is the
// middle one, at (1, 1, 1), a corner of every hex.
struct Block {
  std::vector<double> xyz;
  std::vector<std::uint32_t> hexes;
  std::vector<std::uint32_t> at_middle;  // the hexes at node 13

  Block() {
    for (int z = 0; z < 3; ++z)
      for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 3; ++x) xyz.insert(xyz.end(), {double(x), double(y), double(z)});
    auto id = [](int x, int y, int z) { return static_cast<std::uint32_t>(x + 3 * y + 9 * z); };
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 2; ++x) {
          at_middle.push_back(static_cast<std::uint32_t>(hexes.size() / 8));
          hexes.insert(hexes.end(), {id(x, y, z), id(x + 1, y, z), id(x + 1, y + 1, z), id(x, y + 1, z),
                                     id(x, y, z + 1), id(x + 1, y, z + 1), id(x + 1, y + 1, z + 1), id(x, y + 1, z + 1)});
        }
  }
  std::uint32_t middle() const { return 13; }
};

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

}  // namespace
}  // namespace hexmesh
