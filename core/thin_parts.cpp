// ThinPartBubbles: bubbles where solids are thinner than a few cells (see thin_parts.h).
#include "core/thin_parts.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <array>
#include <set>

#include "core/bubbles.h"
#include "core/triangle_samples.h"

namespace hexmesh {

namespace {
// Walls whose normals are more than 150 degrees apart face each other (cos 150 = -0.866): a
// layer, or a wedge sharper than 30 degrees. (At 120 degrees a 56-degree corner of a
// triangular prism counted as thin all the way to its edge and was refined to the tree's
// deepest level along it: 1.9M hexes where 30k mesh it, and the 2.5D fit keeps the corner.)
constexpr double kFacingCos = -0.8660254037844386;
}  // namespace

std::vector<Bubble> ThinPartBubbles(const Model& model, const PreparedSolids& solids, const ThinPartOptions& options) {
  std::vector<Bubble> out;
  const std::vector<Bubble> density = AllBubbles(model);
  const double cells = std::max(1.0, options.cells_across);
  std::set<std::array<std::int64_t, 4>> seen;  // one bubble per cell of a grid of the sample spacing
  for (const auto& solid : solids.by_body) {
    if (!solid) continue;
    const SolidIndex& index = *solid->index;
    const TriangleSurface& s = index.surface();
    for (std::size_t t = 0; t < s.triangle_count(); ++t) {
      const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                            c = s.vertex(s.triangles[3 * t + 2]);
      Eigen::Vector3d n = (b - a).cross(c - a);
      const double len = n.norm();
      if (!(len > 0)) continue;
      n /= len;
      const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      // Thickness at p (inside along -n), or a value >= the probe length when not thin.
      auto thickness_at = [&](const Eigen::Vector3d& p, double h) {
        const double probe = 2.0 * cells * h, eps = 1e-6 * h;
        if (index.Contains(p - probe * n) || !index.Contains(p - eps * n)) return probe;
        double lo = eps, hi = probe;  // inside at lo, outside at hi
        while (hi - lo > 1e-3 * h) {
          const double mid = 0.5 * (lo + hi);
          (index.Contains(p - mid * n) ? lo : hi) = mid;
        }
        // Thin only between facing walls: where the probe leaves through a face at an angle
        // (near an edge of a wedge, a corner) the solid is not a thin layer.
        const double t = 0.5 * (lo + hi);
        if (index.Closest(p - t * n).normal.dot(n) > kFacingCos) return probe;
        return t;
      };
      auto for_samples = [&](double spacing, auto&& f) { detail::ForTriangleSamples(a, b, c, spacing, f); };
      // A coarse pass at half the local size finds whether and how thin the solid is here.
      const double h0 = RequestedSizeAt(model, density, (a + b + c) / 3.0);
      double thinnest = std::numeric_limits<double>::infinity();
      for_samples(0.5 * h0, [&](const Eigen::Vector3d& p) {
        const double h = RequestedSizeAt(model, density, p);
        const double t = thickness_at(p, h);
        if (h > t / cells) thinnest = std::min(thinnest, t);
      });
      if (!std::isfinite(thinnest)) continue;
      // The fine pass: samples one target cell apart, a bubble at each thin one.
      const double spacing = std::max(thinnest / cells, longest / 4000);
      for_samples(spacing, [&](const Eigen::Vector3d& p) {
        const double h = RequestedSizeAt(model, density, p);
        const double t = thickness_at(p, h);
        const double size = t / cells;
        if (h <= size) return;
        const Eigen::Vector3d centre = p - 0.5 * t * n;
        const double step = spacing;
        // One bubble per cell of a grid of this step (and per step: triangles sample at
        // steps of their own, whose grids must not share keys).
        const auto q = [&](int axis) { return static_cast<std::int64_t>(std::floor(centre[axis] / step)); };
        const std::array<std::int64_t, 4> key = {q(0), q(1), q(2), static_cast<std::int64_t>(std::llround(std::log2(step) * 64))};
        if (!seen.insert(key).second) return;
        // Spheres of this radius around samples `step` apart cover the part's whole
        // thickness between them.
        out.push_back({centre, std::sqrt(0.25 * t * t + 0.5 * step * step) + 0.25 * size, size});
      });
    }
  }
  return EveryKthBubble(std::move(out), options.max_bubbles);
}

}  // namespace hexmesh
