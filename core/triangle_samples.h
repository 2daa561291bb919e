// Sample points over a triangle's interior about `spacing` apart, for the sizing passes that
// look at a solid's surface (thin parts, curvature).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace hexmesh::detail {

// Calls f(p) for interior points of triangle (a, b, c) about `spacing` apart: steps along
// its longest edge and across it towards the opposite vertex (a sliver gets one row; at most
// 4000 steps each way). Points lie strictly inside or on the longest edge's interior.
template <class F>
void ForTriangleSamples(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, double spacing,
                        F&& f) {
  const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  Eigen::Vector3d e0 = a, e1 = b, apex = c;
  if ((c - b).norm() == longest) e0 = b, e1 = c, apex = a;
  else if ((a - c).norm() == longest) e0 = c, e1 = a, apex = b;
  if (!(longest > 0)) return;
  const double height = (b - a).cross(c - a).norm() / longest;
  const int ns = std::clamp(static_cast<int>(std::ceil(longest / spacing)), 1, 4000);
  const int nt = std::clamp(static_cast<int>(std::ceil(height / spacing)), 1, 4000);
  for (int j = 0; j < nt; ++j) {
    const double t = (j + 0.5) / nt;  // towards the apex
    for (int i = 0; i < ns; ++i) {
      const double u = (i + 0.5) / ns;
      const Eigen::Vector3d base = e0 + u * (e1 - e0);
      f(base + t * (apex - base));
    }
  }
}

}  // namespace hexmesh::detail
