#include "core/node_worst_jacobian.h"

#include <algorithm>

#include "core/quality.h"
#include "core/scaled_jacobian_parts.h"

namespace hexmesh {
namespace {

Eigen::Vector3d At(const std::vector<double>& xyz, std::uint32_t v) {
  return {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]};
}

bool EdgeAt(int edge, int corner) {
  return hex::kEdgeCorners[edge][0] == corner || hex::kEdgeCorners[edge][1] == corner;
}

}  // namespace

double NodeWorstJacobian::Start(std::uint32_t v, const std::uint32_t* first, const std::uint32_t* last) {
  v_ = v;
  at_.resize(static_cast<std::size_t>(last - first));
  double worst = 1.0;
  for (std::size_t i = 0; i < at_.size(); ++i) {
    Hex& h = at_[i];
    h.hv = &hexes_[8 * static_cast<std::size_t>(first[i])];
    int at = 0;
    h.corner = -1;
    for (int c = 0; c < 8; ++c) {
      h.p[c] = At(xyz_, h.hv[c]);
      if (h.hv[c] == v) ++at, h.corner = c;
    }
    if (at != 1) h.corner = -1;
    h.zero = false;
    h.rest = 1.0;
    if (h.corner >= 0) {
      for (int e = 0; e < hex::kEdges; ++e)
        if (!EdgeAt(e, h.corner) && !sj_parts::EdgeUnit(h.p, e, &h.unit[e], &h.length[e])) h.zero = true;
      if (!h.zero)
        for (int c = 0; c < 8; ++c) {
          const auto& f = hex::kCornerFrame[h.corner];
          if (c != h.corner && c != f[0] && c != f[1] && c != f[2])
            h.rest = std::min(h.rest, sj_parts::CornerJacobian(h.p, h.unit, h.length, c));
        }
    }
    worst = std::min(worst, ValueOf(h, h.p[h.corner >= 0 ? h.corner : 0]));
  }
  return worst;
}

double NodeWorstJacobian::Moved() {
  const Eigen::Vector3d o = At(xyz_, v_);
  double worst = 1.0;
  for (Hex& h : at_) worst = std::min(worst, ValueOf(h, o));
  return worst;
}

double NodeWorstJacobian::ValueOf(Hex& h, const Eigen::Vector3d& at_v) const {
  if (h.corner < 0) {
    for (int c = 0; c < 8; ++c) h.p[c] = At(xyz_, h.hv[c]);
    return ScaledJacobian(h.p);
  }
  if (h.zero) return 0.0;
  h.p[h.corner] = at_v;
  for (int e = 0; e < hex::kEdges; ++e)
    if (EdgeAt(e, h.corner) && !sj_parts::EdgeUnit(h.p, e, &h.unit[e], &h.length[e])) return 0.0;
  double value = h.rest;
  value = std::min(value, sj_parts::CornerJacobian(h.p, h.unit, h.length, h.corner));
  for (int k = 0; k < 3; ++k)
    value = std::min(value, sj_parts::CornerJacobian(h.p, h.unit, h.length, hex::kCornerFrame[h.corner][k]));
  return value;
}

}  // namespace hexmesh
