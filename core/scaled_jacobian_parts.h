// The parts of Verdict's hex scaled Jacobian (quality.h's ScaledJacobian; Stimpson et al.,
// SAND2007-1751): the 12 edges' unit vectors, and each corner's normalized Jacobian from them.
// Shared by ScaledJacobian and by callers that keep the parts while one node moves
// (NodeWorstJacobian), so both give the same value to the bit.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/hex_numbering.h"

namespace hexmesh::sj_parts {

// The hex edge (hex::kEdgeCorners) from corner c to its frame neighbour hex::kCornerFrame[c][k],
// and whether it runs from c (else it is seen from its other end).
struct FrameEdge {
  int edge = 0;
  bool from_corner = true;
};
constexpr std::array<std::array<FrameEdge, 3>, 8> MakeFrameEdges() {
  std::array<std::array<FrameEdge, 3>, 8> t{};
  for (int c = 0; c < 8; ++c)
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < hex::kEdges; ++i) {
        const auto& e = hex::kEdgeCorners[i];
        if (e[0] == c && e[1] == hex::kCornerFrame[c][k]) t[c][k] = {i, true};
        if (e[1] == c && e[0] == hex::kCornerFrame[c][k]) t[c][k] = {i, false};
      }
  return t;
}
inline constexpr std::array<std::array<FrameEdge, 3>, 8> kFrameEdges = MakeFrameEdges();

// Edge i's unit vector (from kEdgeCorners[i][0] to [1]) and length; false when the edge has
// collapsed (length 0: the hex's scaled Jacobian is then 0), and `unit` is not set.
inline bool EdgeUnit(const std::array<Eigen::Vector3d, 8>& p, int i, Eigen::Vector3d* unit, double* length) {
  *unit = p[hex::kEdgeCorners[i][1]] - p[hex::kEdgeCorners[i][0]];
  *length = unit->norm();
  if (*length == 0) return false;
  *unit /= *length;
  return true;
}

// Corner c's normalized Jacobian from the edges' unit vectors and lengths (EdgeUnit, none
// collapsed). An edge seen from its other end is the negation (a - b is -(b - a), its length
// the same, its quotient the negated one), so this is the per-corner formula at half the
// square roots and divisions. The one exception is the sign of a zero (x - x is +0 both ways):
// a zero component seen from the other end is computed as the per-corner formula does, so the
// result is the same to the bit, the sign of an exact 0 included.
inline double CornerJacobian(const std::array<Eigen::Vector3d, 8>& p, const Eigen::Vector3d unit[hex::kEdges],
                             const double length[hex::kEdges], int c) {
  Eigen::Vector3d e[3];
  for (int k = 0; k < 3; ++k) {
    const FrameEdge& f = kFrameEdges[c][k];
    if (f.from_corner) {
      e[k] = unit[f.edge];
      continue;
    }
    e[k] = -unit[f.edge];
    for (int a = 0; a < 3; ++a)
      if (unit[f.edge][a] == 0) e[k][a] = (p[hex::kEdgeCorners[f.edge][0]][a] - p[c][a]) / length[f.edge];
  }
  return e[0].dot(e[1].cross(e[2]));
}

}  // namespace hexmesh::sj_parts
