// ThinPartBubbles: bubbles where solids are thinner than a few cells (see thin_parts.h).
#include "core/thin_parts.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <array>
#include <set>

#include "core/bubbles.h"

namespace hexmesh {
namespace {

double LocalSize(const Model& model, const std::vector<Bubble>& bubbles, const Eigen::Vector3d& p) {
  double h = model.density.base_size;
  for (const Bubble& b : bubbles)
    if ((p - b.center).norm() <= b.radius) h = std::min(h, b.size);
  return h;
}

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
        if (index.Closest(p - t * n).normal.dot(n) > -0.5) return probe;
        return t;
      };
      // Interior sample points of the triangle about `spacing` apart: steps along its longest
      // edge and across it towards the opposite vertex (a sliver gets one row).
      Eigen::Vector3d e0 = a, e1 = b, apex = c;
      if ((c - b).norm() == longest) e0 = b, e1 = c, apex = a;
      else if ((a - c).norm() == longest) e0 = c, e1 = a, apex = b;
      const double height = len / longest;
      auto for_samples = [&](double spacing, auto&& f) {
        const int ns = std::clamp(static_cast<int>(std::ceil(longest / spacing)), 1, 4000);
        const int nt = std::clamp(static_cast<int>(std::ceil(height / spacing)), 1, 4000);
        for (int j = 0; j < nt; ++j) {
          const double t = (j + 0.5) / nt;  // towards the apex
          for (int i = 0; i < ns; ++i) {
            const double u = (i + 0.5) / ns;
            const Eigen::Vector3d base = e0 + u * (e1 - e0);
            const Eigen::Vector3d p = base + t * (apex - base);
            // Keep points strictly inside: t < 1 always, and base lies on the edge.
            f(p);
          }
        }
      };
      // A coarse pass at half the local size finds whether and how thin the solid is here.
      const double h0 = LocalSize(model, density, (a + b + c) / 3.0);
      double thinnest = std::numeric_limits<double>::infinity();
      for_samples(0.5 * h0, [&](const Eigen::Vector3d& p) {
        const double h = LocalSize(model, density, p);
        const double t = thickness_at(p, h);
        if (h > t / cells) thinnest = std::min(thinnest, t);
      });
      if (!std::isfinite(thinnest)) continue;
      // The fine pass: samples one target cell apart, a bubble at each thin one.
      const double spacing = std::max(thinnest / cells, longest / 4000);
      for_samples(spacing, [&](const Eigen::Vector3d& p) {
        const double h = LocalSize(model, density, p);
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
  if (out.size() > options.max_bubbles) {
    const std::size_t step = (out.size() + options.max_bubbles - 1) / options.max_bubbles;
    std::vector<Bubble> thinned;
    for (std::size_t i = 0; i < out.size(); i += step) thinned.push_back(out[i]);
    out = std::move(thinned);
  }
  return out;
}

}  // namespace hexmesh
