#include "core/extrusion.h"

#include <cmath>

#include <Eigen/Geometry>

namespace hexmesh {

std::optional<Extrusion> DetectExtrusion(const SolidIndex& index, double tolerance_deg) {
  const TriangleSurface& s = index.surface();
  const Box& b = index.bounds();
  const double sin_tol = std::sin(tolerance_deg * 3.14159265358979323846 / 180.0);
  for (int a = 0; a < 3; ++a) {
    const double lo = b.min[a], hi = b.max[a];
    bool ok = true;
    for (std::size_t t = 0; t < s.triangle_count() && ok; ++t) {
      const Eigen::Vector3d p0 = s.vertex(s.triangles[3 * t]), p1 = s.vertex(s.triangles[3 * t + 1]),
                            p2 = s.vertex(s.triangles[3 * t + 2]);
      if ((p0[a] == lo && p1[a] == lo && p2[a] == lo) || (p0[a] == hi && p1[a] == hi && p2[a] == hi)) continue;
      const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
      ok = std::abs(n[a]) <= sin_tol * n.norm();
    }
    if (ok) return Extrusion{a, lo, hi};
  }
  return std::nullopt;
}

bool AllFacesOnExactPlanes(const SolidIndex& index, const std::vector<AxisFacePlane>& face_planes) {
  const TriangleSurface& s = index.surface();
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    bool on = false;
    for (const AxisFacePlane& p : face_planes) {
      if (!p.exact) continue;
      on = s.vertices[3 * s.triangles[3 * t] + p.axis] == p.coordinate &&
           s.vertices[3 * s.triangles[3 * t + 1] + p.axis] == p.coordinate &&
           s.vertices[3 * s.triangles[3 * t + 2] + p.axis] == p.coordinate;
      if (on) break;
    }
    if (!on) return false;
  }
  return true;
}

}  // namespace hexmesh
