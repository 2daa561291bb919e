// The worst scaled Jacobian kept between one node's evaluations (NodeWorstJacobian) against
// ScaledJacobian of every hex at the node, to the bit, and its value on ideal cubes.
#include "core/node_worst_jacobian.h"

#include <algorithm>
#include <array>
#include <random>

#include <gtest/gtest.h>

#include "core/quality.h"
#include "unit_cube_block.h"

namespace hexmesh {
namespace {

using Block = testing::UnitCubeBlock;

// The definition: min(1, ScaledJacobian of each listed hex).
double FullWorst(const Block& b) {
  double worst = 1.0;
  for (std::uint32_t h : b.at_middle) {
    std::array<Eigen::Vector3d, 8> p;
    for (int c = 0; c < 8; ++c) p[c] = b.Node(b.hexes[8 * h + c]);
    worst = std::min(worst, ScaledJacobian(p));
  }
  return worst;
}

TEST(NodeWorstJacobian, IdealCubesGiveOneAndALiftedNodeTheHandComputedValue) {
  Block b;
  NodeWorstJacobian w(b.xyz, b.hexes);
  EXPECT_EQ(w.Start(Block::kMiddle, b.at_middle.data(), b.at_middle.data() + b.at_middle.size()), 1.0);
  EXPECT_EQ(w.Moved(), 1.0);
  // The middle node 0.5 up. The worst corner is the lifted node's own: in the hex below it at
  // (0..1)^3 its edges are (0, -1, -0.5), (-1, 0, -0.5) and (0, 0, -1.5), whose unit vectors'
  // determinant is ((0, -1, -0.5) . (0, -1, 0)) / 1.25 = 0.8 (and as much in the hexes above;
  // the corners beside it get 1 / sqrt(1.25)).
  b.Put(Block::kMiddle, {1, 1, 1.5});
  EXPECT_NEAR(w.Moved(), 0.8, 1e-15);
  EXPECT_EQ(w.Moved(), FullWorst(b));
}

TEST(NodeWorstJacobian, AMovedNodesWorstIsTheFullMinimumToTheBit) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3), far(-1.0, 1.0);
  Block b;
  for (double& x : b.xyz) x += jitter(rng);
  NodeWorstJacobian w(b.xyz, b.hexes);
  EXPECT_EQ(w.Start(Block::kMiddle, b.at_middle.data(), b.at_middle.data() + b.at_middle.size()), FullWorst(b));
  const Eigen::Vector3d home = b.Node(Block::kMiddle);
  struct Row {
    double reach;
    const char* what;
  };
  for (const Row& row : {Row{1e-6, "tiny"}, Row{0.1, "small"}, Row{1.0, "inverting"}, Row{30.0, "far"}}) {
    for (int trial = 0; trial < 50; ++trial) {
      b.Put(Block::kMiddle, home + row.reach * Eigen::Vector3d(far(rng), far(rng), far(rng)));
      EXPECT_EQ(w.Moved(), FullWorst(b)) << row.what << " trial " << trial;
    }
  }
  // Onto a neighbour: a collapsed edge at the node, every hex with it at 0.
  b.Put(Block::kMiddle, b.Node(12));
  EXPECT_EQ(w.Moved(), FullWorst(b));
  EXPECT_EQ(w.Moved(), 0.0);
}

TEST(NodeWorstJacobian, ACollapsedEdgeAwayFromTheNodeAndANodeAtTwoCornersAreHandled) {
  // Node 0 onto node 1: hex 0's edge away from the middle node has collapsed (its value 0).
  // Then hex 0's corner 0 is the middle node too (it is at two corners: evaluated in full).
  for (int variant = 0; variant < 2; ++variant) {
    Block b;
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> jitter(-0.2, 0.2);
    if (variant == 0) b.Put(0, b.Node(1));
    std::vector<std::uint32_t> at = b.at_middle;
    if (variant == 1) {
      b.hexes[0] = Block::kMiddle;
      at.insert(at.begin(), 0);  // listed once per corner at the node, as the fit's incidence does
    }
    b.at_middle = at;
    NodeWorstJacobian w(b.xyz, b.hexes);
    EXPECT_EQ(w.Start(Block::kMiddle, at.data(), at.data() + at.size()), FullWorst(b)) << "variant " << variant;
    EXPECT_LE(FullWorst(b), 0.0) << "variant " << variant;
    for (int trial = 0; trial < 30; ++trial) {
      b.Put(Block::kMiddle, b.Node(Block::kMiddle) + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng)));
      EXPECT_EQ(w.Moved(), FullWorst(b)) << "variant " << variant << " trial " << trial;
    }
  }
}

}  // namespace
}  // namespace hexmesh
