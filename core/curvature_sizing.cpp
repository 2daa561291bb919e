// CurvatureBubbles: a size from the curvature of the solids' smooth faces (see curvature_sizing.h).
#include "core/curvature_sizing.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>

#include "core/bubbles.h"
#include "core/triangle_samples.h"

namespace hexmesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Per triangle of the surface: its smallest radius of curvature across its edges
// (infinity where flat; see curvature_sizing.h).
std::vector<double> TriangleRadii(const TriangleSurface& s, double smooth_angle_deg) {
  const std::size_t nt = s.triangle_count(), nv = s.vertex_count();
  std::vector<Eigen::Vector3d> area_normal(nt);  // twice the area times the unit normal
  for (std::size_t t = 0; t < nt; ++t) {
    const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                          c = s.vertex(s.triangles[3 * t + 2]);
    area_normal[t] = (b - a).cross(c - a);
  }
  std::vector<std::uint32_t> offset(nv + 1, 0), at;  // vertex -> its triangles
  for (std::uint32_t v : s.triangles) ++offset[v + 1];
  for (std::size_t v = 0; v < nv; ++v) offset[v + 1] += offset[v];
  at.resize(offset[nv]);
  std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
  for (std::size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) at[fill[s.triangles[3 * t + k]]++] = static_cast<std::uint32_t>(t);
  const double cos_smooth = std::cos(smooth_angle_deg * kPi / 180.0);
  std::vector<double> radius(nt, std::numeric_limits<double>::infinity());
  for (std::size_t t = 0; t < nt; ++t) {
    const double len_t = area_normal[t].norm();
    if (!(len_t > 0)) continue;
    const Eigen::Vector3d n_t = area_normal[t] / len_t;
    std::array<Eigen::Vector3d, 3> corner;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = s.triangles[3 * t + k];
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (std::uint32_t i = offset[v]; i < offset[v + 1]; ++i) {
        const Eigen::Vector3d& an = area_normal[at[i]];
        const double len = an.norm();
        if (len > 0 && an.dot(n_t) >= cos_smooth * len) sum += an;
      }
      corner[k] = sum.normalized();
    }
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d &ni = corner[k], &nj = corner[(k + 1) % 3];
      const double angle = std::atan2(ni.cross(nj).norm(), ni.dot(nj));
      if (!(angle > 1e-9)) continue;
      const double length = (s.vertex(s.triangles[3 * t + (k + 1) % 3]) - s.vertex(s.triangles[3 * t + k])).norm();
      radius[t] = std::min(radius[t], length / angle);
    }
  }
  return radius;
}

}  // namespace

std::vector<Bubble> CurvatureBubbles(const Model& model, const PreparedSolids& solids, const CurvatureOptions& options) {
  std::vector<Bubble> out;
  const double fraction = model.density.curvature_size;
  if (!(fraction > 0)) return out;
  const std::vector<Bubble> density = AllBubbles(model);
  std::set<std::array<std::int64_t, 4>> seen;  // one bubble per cell of a grid of its size
  for (const auto& solid : solids.by_body) {
    if (!solid) continue;
    const TriangleSurface& s = solid->index->surface();
    const std::vector<double> radius = TriangleRadii(s, options.smooth_angle_deg);
    for (std::size_t t = 0; t < s.triangle_count(); ++t) {
      if (!std::isfinite(radius[t])) continue;
      // Sizes rounded down to steps of 2^(1/8), so that nearby triangles share bubbles.
      const double size = std::exp2(std::floor(std::log2(fraction * radius[t]) * 8) / 8);
      const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                            c = s.vertex(s.triangles[3 * t + 2]);
      detail::ForTriangleSamples(a, b, c, size, [&](const Eigen::Vector3d& p) {
        if (RequestedSizeAt(model, density, p) <= size) return;
        // One bubble per cell of a grid of this size (sizes of their own keep their own grids).
        const auto q = [&](int axis) { return static_cast<std::int64_t>(std::floor(p[axis] / size)); };
        const std::array<std::int64_t, 4> key = {q(0), q(1), q(2), static_cast<std::int64_t>(std::llround(std::log2(size) * 8))};
        if (seen.insert(key).second) out.push_back({p, size, size});
      });
    }
  }
  return EveryKthBubble(std::move(out), options.max_bubbles);
}

}  // namespace hexmesh
