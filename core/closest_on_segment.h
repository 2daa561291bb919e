// The point of a straight segment closest to a point: the one formula that the sharp-edge
// searches (feature snapping, edge slides) and the solid index's planar cuts share.
#pragma once

#include <Eigen/Core>
#include <algorithm>

namespace hexmesh {

// The point of segment [a, b] closest to p (length units, any frame): a + t (b - a) with
// t = (p - a).(b - a) / |b - a|^2 clamped to [0, 1]. At either clamp the end point itself is
// returned, bit for bit, so a polyline's closest point at a vertex is that vertex whichever
// of its two segments gives it. A segment of no length, or whose squared length is NaN, gives
// a (callers that want such a segment ignored skip it themselves); with an infinite end point
// or a NaN p the answer is not finite.
inline Eigen::Vector3d ClosestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double dd = d.squaredNorm();
  if (!(dd > 0)) return a;
  const double t = std::clamp((p - a).dot(d) / dd, 0.0, 1.0);
  if (t == 0.0) return a;
  if (t == 1.0) return b;
  return a + t * d;
}

}  // namespace hexmesh
