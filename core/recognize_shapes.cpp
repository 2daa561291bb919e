// Step 1 of Nagakura et al. 2002: shape recognition into the divided rectangular model.
#include <algorithm>
#include <cmath>

#include "core/body_geometry.h"
#include "core/bubbles.h"
#include "core/format.h"
#include "core/pipeline.h"

namespace hexmesh {
namespace {

// The smallest target size that acts on the plane `axis = c`: the base size, or a bubble
// whose sphere reaches the plane.
double LocalSize(const Model& model, const std::vector<Bubble>& bubbles, int axis, double c) {
  double size = model.density.base_size;
  for (const Bubble& b : bubbles)
    if (std::abs(c - b.center[axis]) <= b.radius) size = std::min(size, b.size);
  return size;
}

int BaseDivisions(double length, double base_size) {
  // A relative slack keeps 24 / 12 at 2 rather than 3 when rounding lifts the quotient.
  const double q = length / base_size;
  return std::max(1, static_cast<int>(std::ceil(q * (1 - 1e-12))));
}

std::vector<int> BlockMaterials(const Model& model, const std::array<std::vector<double>, 3>& planes) {
  const std::size_t nx = planes[0].size() - 1, ny = planes[1].size() - 1, nz = planes[2].size() - 1;
  std::vector<int> mat(nx * ny * nz, model.domain.material);
  std::vector<char> rectilinear(model.bodies.size());  // once per body, not per block
  for (std::size_t b = 0; b < model.bodies.size(); ++b) rectilinear[b] = IsRectilinear(model.bodies[b]);
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t j = 0; j < ny; ++j)
      for (std::size_t i = 0; i < nx; ++i) {
        const Eigen::Vector3d c(0.5 * (planes[0][i] + planes[0][i + 1]),
                                0.5 * (planes[1][j] + planes[1][j + 1]),
                                0.5 * (planes[2][k] + planes[2][k + 1]));
        int m = model.domain.material;
        for (std::size_t b = 0; b < model.bodies.size(); ++b)  // later bodies override earlier ones
          if (rectilinear[b] && BodyContains(model.bodies[b], c)) m = model.bodies[b].material;
        mat[i + nx * (j + ny * k)] = m;
      }
  return mat;
}

}  // namespace

Result<Recognition> RecognizeShapes(const Model& model, const RecognizeOptions& options,
                                    const RunContext& ctx) {
  if (auto s = ValidateModel(model); !s) return s.error();
  if (!(options.merge_tolerance >= 0 && options.merge_tolerance < 0.5))
    return InvalidArgument("merge tolerance must be in [0, 0.5) (got " + detail::Num(options.merge_tolerance) + ")");
  ctx.report("recognize", 0.0, "checking solids");
  auto solids = PrepareSolids(model, options.solids, ctx);
  if (!solids) return solids.error();
  ctx.report("recognize", 0.2, "collecting body faces");
  const Box& dom = model.domain.box;
  const std::vector<Bubble> bubbles = AllBubbles(model);
  Recognition rec;
  rec.solids = std::move(solids.value());
  rec.solid_bubbles = ThinPartBubbles(model, rec.solids, options.thin_parts);
  for (const Bubble& b : CurvatureBubbles(model, rec.solids, options.curvature)) rec.solid_bubbles.push_back(b);
  std::array<std::vector<double>, 3> exact_planes;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> c = {dom.min[a], dom.max[a]};
    for (std::size_t b = 0; b < model.bodies.size(); ++b) {
      if (const PreparedSolid* solid = rec.solids.by_body[b].get()) {
        for (const AxisFacePlane& f : solid->face_planes)
          if (f.axis == a && f.coordinate > dom.min[a] && f.coordinate < dom.max[a]) c.push_back(f.coordinate);
        continue;
      }
      for (double v : BodyFaceCoordinates(model.bodies[b], a))
        if (v > dom.min[a] && v < dom.max[a]) c.push_back(v);
    }
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
    exact_planes[a] = c;
    // Merge planes closer than the tolerance times the local size; domain bounds stay.
    std::vector<double> kept = {c.front()};
    for (std::size_t i = 1; i < c.size(); ++i) {
      const double gap = c[i] - kept.back();
      const double tol = options.merge_tolerance *
                         std::min(LocalSize(model, bubbles, a, kept.back()), LocalSize(model, bubbles, a, c[i]));
      if (gap < tol) {
        ++rec.merged_planes;
        if (i + 1 == c.size()) {
          if (kept.size() > 1) kept.back() = c[i];  // the domain bound wins
          else kept.push_back(c[i]);
        }
        continue;
      }
      kept.push_back(c[i]);
    }
    AxisPlanes& ax = rec.drm.axes[a];
    ax.planes = kept;
    for (std::size_t i = 0; i + 1 < kept.size(); ++i)
      ax.divisions.push_back(BaseDivisions(kept[i + 1] - kept[i], model.density.base_size));
  }
  if (ctx.cancelled()) return Cancelled("cancelled during shape recognition");
  ctx.report("recognize", 0.5, "classifying blocks");
  std::array<std::vector<double>, 3> drm_planes = {rec.drm.axes[0].planes, rec.drm.axes[1].planes,
                                                   rec.drm.axes[2].planes};
  rec.drm.block_material = BlockMaterials(model, drm_planes);
  // Thin-area check (paper Fig. 5a): a body whose planes were merged loses volume.
  for (std::size_t i = 0; i < model.bodies.size(); ++i) {
    const Body& body = model.bodies[i];
    if (rec.solids.by_body[i]) continue;  // solids: FitBoundaries reports their volume error
    std::array<std::vector<double>, 3> own;
    for (int a = 0; a < 3; ++a) {
      own[a] = {dom.min[a], dom.max[a]};
      for (double v : BodyFaceCoordinates(body, a))
        if (v > dom.min[a] && v < dom.max[a]) own[a].push_back(v);
      std::sort(own[a].begin(), own[a].end());
      own[a].erase(std::unique(own[a].begin(), own[a].end()), own[a].end());
    }
    const double exact = BodyVolumeOnPlanes(body, own);
    const double drm = BodyVolumeOnPlanes(body, drm_planes);
    if (std::abs(exact - drm) > 1e-9 * std::max(exact, 1e-300))
      rec.lost.push_back({body.name, static_cast<int>(i), exact, drm});
  }
  ctx.report("recognize", 1.0, "done");
  return rec;
}

Result<Recognition> ApplyDrmEdits(const Model& model, const Recognition& recognized,
                                  const DividedModel& edited) {
  using detail::Num;
  const char* names[3] = {"x", "y", "z"};
  Recognition out;
  out.drm = edited;
  out.solids = recognized.solids;
  out.solid_bubbles = recognized.solid_bubbles;
  for (int a = 0; a < 3; ++a) {
    const auto& want = recognized.drm.axes[a];
    const auto& got = edited.axes[a];
    const std::string f = "drm.axes[" + std::to_string(a) + "]";
    if (got.planes.size() != want.planes.size())
      return InvalidArgument(f + " (" + names[a] + ") has " + std::to_string(got.planes.size()) +
                             " planes; the model's divided rectangular model has " +
                             std::to_string(want.planes.size()));
    if (got.divisions.size() + 1 != got.planes.size())
      return InvalidArgument(f + ".divisions has " + std::to_string(got.divisions.size()) +
                             " entries; it needs one per interval (" +
                             std::to_string(got.planes.size() - 1) + ")");
    for (std::size_t i = 0; i < got.planes.size(); ++i)
      if (!std::isfinite(got.planes[i]))
        return InvalidArgument(f + ".planes[" + std::to_string(i) + "] must be finite (got " + Num(got.planes[i]) + ")");
    if (got.planes.front() != want.planes.front() || got.planes.back() != want.planes.back())
      return InvalidArgument(f + ": the first and last planes are the domain bounds (" +
                             Num(want.planes.front()) + ", " + Num(want.planes.back()) +
                             ") and cannot move (got " + Num(got.planes.front()) + ", " +
                             Num(got.planes.back()) + ")");
    for (std::size_t i = 0; i + 1 < got.planes.size(); ++i)
      if (!(got.planes[i] < got.planes[i + 1]))
        return InvalidArgument(f + ".planes are out of order: planes[" + std::to_string(i) + "] = " +
                               Num(got.planes[i]) + " is not < planes[" + std::to_string(i + 1) +
                               "] = " + Num(got.planes[i + 1]));
    for (std::size_t i = 0; i < got.divisions.size(); ++i)
      if (got.divisions[i] < 1)
        return InvalidArgument(f + ".divisions[" + std::to_string(i) + "] must be >= 1 (got " +
                               std::to_string(got.divisions[i]) + ")");
  }
  if (edited.block_material.size() != recognized.drm.block_material.size())
    return InvalidArgument("drm.blockMaterial has " + std::to_string(edited.block_material.size()) +
                           " entries; the model has " + std::to_string(recognized.drm.block_material.size()) +
                           " blocks");
  for (std::size_t i = 0; i < edited.block_material.size(); ++i) {
    const int m = edited.block_material[i];
    bool known = m == model.domain.material;
    for (const Body& b : model.bodies) known = known || b.material == m;
    if (!known)
      return InvalidArgument("drm.blockMaterial[" + std::to_string(i) + "] = " + std::to_string(m) +
                             " is not a material of the model");
  }
  // Block materials are indexed by block, so body faces on a moved plane move with it.

  // The same planes and materials: the same blocks, so the same volume lost to them.
  bool same = edited.block_material == recognized.drm.block_material;
  for (int a = 0; a < 3; ++a) same = same && edited.axes[a].planes == recognized.drm.axes[a].planes;
  if (same) {
    out.lost = recognized.lost;
    out.merged_planes = recognized.merged_planes;
  }
  return out;
}

}  // namespace hexmesh
