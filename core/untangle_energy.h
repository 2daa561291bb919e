// The untangling energy of boundary fitting (fit_untangle.cpp) at one node, evaluated again
// and again while only that node moves (its gradient by central differences, its line search).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace hexmesh {

// One corner's term: the squared shortfall of its normalized corner Jacobian (the scaled
// Jacobian's corner measure, Verdict) below `below`, 0 when it reaches it. `hv`: a hex's 8
// node ids (canonical numbering, hex_numbering.h); `xyz`: 3 coordinates per node. Edges shorter
// than a tenth of the corner's mean edge count as that long, so a collapsed edge (two nodes on
// one point) still has a gradient that parts them.
double UntangleCornerTerm(const std::vector<double>& xyz, const std::uint32_t* hv, int corner, double below);

// The energy of the hexes at a node: the sum over them, in the order given, of every corner's
// UntangleCornerTerm. A move of the node changes only the terms of the corner at it and of its
// three edge neighbours, and of their edges only the three at the node: the other terms and
// edges are kept from Start, so an evaluation after a move costs about a quarter of a full one;
// and a hex whose changing terms are 0 with a margin that the move cannot use up (Hex::margin)
// keeps them at 0 without evaluating them (the gradient's small steps skip about 40 %).
// The sums are those of evaluating every corner anew, to the bit (the same operations on the
// same operands, summed in the same order; a 0 term changes no bit), so the untangling's
// result does not depend on this saving.
class NodeEnergy {
 public:
  NodeEnergy(const std::vector<double>& xyz, const std::vector<std::uint32_t>& hexes, double below)
      : xyz_(xyz), hexes_(hexes), below_(below) {}

  // The energy at node v over the hexes [first, last) (ids into `hexes`, 8 per hex; each
  // holds v), which are remembered for Moved. Postcondition: Moved() is valid until Start is
  // called again; only v's coordinates may change in between.
  double Start(std::uint32_t v, const std::uint32_t* first, const std::uint32_t* last);
  // The energy of Start's hexes at v's present position.
  double Moved();

 private:
  struct Hex {
    const std::uint32_t* hv = nullptr;
    int corner = -1;  // v's corner; -1 when v is at several (every corner at it recomputed)
    // At Start, the least of (normalized corner Jacobian - below) over the four corners v
    // changes (v's and its edge neighbours'), and the least divisor of their edges (D). A move
    // of v by r changes each of their edges' normalized vectors by at most 2r / (D - r) (the
    // edge by at most r, its divisor, a max of the length and a tenth of the mean, too), so
    // each Jacobian by at most 6r / (D - r) (multilinear in vectors of length <= 1). While
    // that stays below the margin (with kSlack for rounding), those terms stay exactly 0 and
    // are not evaluated. -1 when v is at several corners or a term is not 0.
    double margin = -1.0;
    double divisor = 0.0;
    double terms[8] = {};
    // The edges of v's edge neighbour kCornerFrame[corner][k], slot j of its frame (the slot
    // that reaches v unused): the vector, its length and the vector divided by the length.
    Eigen::Vector3d edge[3][3];
    double length[3][3] = {};
    Eigen::Vector3d unit[3][3];
  };
  const std::vector<double>& xyz_;
  const std::vector<std::uint32_t>& hexes_;
  double below_;
  std::uint32_t v_ = 0;
  Eigen::Vector3d start_ = Eigen::Vector3d::Zero();  // v's position at Start
  // Far above the rounding of a Jacobian of vectors of length <= 1 (about 1e-15).
  static constexpr double kSlack = 1e-9;
  std::vector<Hex> at_;
};

}  // namespace hexmesh
