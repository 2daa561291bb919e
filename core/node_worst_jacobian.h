// The worst scaled Jacobian of the hexes at one node, evaluated again and again while only
// that node moves (the untangling's line search, fit_untangle.cpp, checks each trial step with
// it). A move changes only the node's three edges of each hex and the four corners on them:
// the other edges and corners are kept from Start, so an evaluation costs about half of
// ScaledJacobian on every hex. The value is min(1, ScaledJacobian of each hex) to the bit (the
// same operations on the same operands: scaled_jacobian_parts.h; min is exact), but for the
// sign of a zero minimum (the corners are taken in another order, and std::min keeps the first
// of +0 and -0), which no comparison sees; so a caller's result does not depend on this saving.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/hex_numbering.h"

namespace hexmesh {

class NodeWorstJacobian {
 public:
  // `xyz`: 3 coordinates per node; `hexes`: 8 node ids per hex (canonical numbering). Both are
  // read, not copied: they must outlive this object.
  NodeWorstJacobian(const std::vector<double>& xyz, const std::vector<std::uint32_t>& hexes)
      : xyz_(xyz), hexes_(hexes) {}

  // The least of 1 and the scaled Jacobians (quality.h) of the hexes [first, last) (ids into
  // `hexes`; each holds v), which are remembered for Moved. Postcondition: Moved() is valid
  // until Start is called again; only v's coordinates may change in between.
  double Start(std::uint32_t v, const std::uint32_t* first, const std::uint32_t* last);
  // The same at v's present position.
  double Moved();

 private:
  struct Hex {
    const std::uint32_t* hv = nullptr;
    int corner = -1;      // v's corner; -1 when v is at several (the hex evaluated in full)
    bool zero = false;    // an edge away from v has collapsed: the hex's value is 0 whatever v does
    double rest = 1.0;    // min(1, the Jacobians of the four corners v does not change)
    std::array<Eigen::Vector3d, 8> p;          // its corners (v's updated by Moved)
    Eigen::Vector3d unit[hex::kEdges];         // the edges' unit vectors (sj_parts::EdgeUnit)
    double length[hex::kEdges] = {};
  };
  double ValueOf(Hex& h, const Eigen::Vector3d& at_v) const;

  const std::vector<double>& xyz_;
  const std::vector<std::uint32_t>& hexes_;
  std::uint32_t v_ = 0;
  std::vector<Hex> at_;
};

}  // namespace hexmesh
