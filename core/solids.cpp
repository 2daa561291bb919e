// PrepareSolids: the non-rectilinear bodies as checked, indexed solids.
#include "core/solids.h"

#include <utility>

#include "core/body_geometry.h"

namespace hexmesh {
namespace {

std::string BodyLabel(const Body& body, std::size_t i) {
  std::string s = "bodies[" + std::to_string(i) + "]";
  if (!body.name.empty()) s += " (" + body.name + ")";
  return s;
}

}  // namespace

bool IsRectilinear(const Body& body) {
  if (std::holds_alternative<Box>(body.shape)) return true;
  const Prism* p = std::get_if<Prism>(&body.shape);
  return p != nullptr && IsRectilinear(*p);
}

bool IsRectilinear(const Prism& prism) {
  for (double b : prism.bulge)
    if (b != 0.0) return false;
  const std::size_t n = prism.outline.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = prism.outline[i];
    const Eigen::Vector2d& b = prism.outline[(i + 1) % n];
    if (a.x() != b.x() && a.y() != b.y()) return false;  // slanted
  }
  return true;
}

Result<PreparedSolids> PrepareSolids(const Model& model, const SolidOptions& options, const RunContext& ctx) {
  PreparedSolids out;
  out.by_body.resize(model.bodies.size());
  for (std::size_t i = 0; i < model.bodies.size(); ++i) {
    const Body& body = model.bodies[i];
    if (IsRectilinear(body)) continue;
    if (ctx.cancelled()) return Cancelled("cancelled while preparing solids");
    const std::string label = BodyLabel(body, i);
    auto solid = std::make_shared<PreparedSolid>();
    TriangleSurface surface;
    if (const Prism* p = std::get_if<Prism>(&body.shape)) {
      auto t = TessellatePrism(*p, options.tessellate);
      if (!t) return InvalidArgument(label + ".prism: " + t.error().message);
      surface = std::move(t->surface);
      solid->exact_volume = t->exact_volume;
      solid->tessellation_deviation = t->max_deviation;
    } else if (const Cylinder* c = std::get_if<Cylinder>(&body.shape)) {
      auto t = TessellateCylinder(*c, options.tessellate);
      if (!t) return InvalidArgument(label + ".cylinder: " + t.error().message);
      surface = std::move(t->surface);
      solid->exact_volume = t->exact_volume;
      solid->tessellation_deviation = t->max_deviation;
    } else {
      const SurfaceSolid& s = std::get<SurfaceSolid>(body.shape);
      surface = s.surface;
      if (surface.name.empty()) surface.name = s.source;
    }
    auto report = CheckSurface(surface, options.check, ctx);
    if (!report) {
      if (report.error().code == ErrorCode::kCancelled) return report.error();
      // The message names the surface by its source already ("surface 'STL file coil.stl': ...").
      return InvalidArgument(label + ": " + report.error().message);
    }
    solid->report = std::move(report.value());
    if (std::holds_alternative<SurfaceSolid>(body.shape)) solid->exact_volume = solid->report.signed_volume;
    auto index = std::make_shared<SolidIndex>(std::move(surface));
    solid->face_planes = index->AxisFacePlanes(options.axis_tolerance_deg, options.min_face_area_fraction);
    solid->on_exact_planes = AllFacesOnExactPlanes(*index, solid->face_planes);
    solid->extrusion = DetectExtrusion(*index);
    solid->index = std::move(index);
    out.by_body[i] = std::move(solid);
  }
  return out;
}

bool BodyOrSolidContains(const Body& body, const PreparedSolid* solid, const Eigen::Vector3d& p) {
  if (solid == nullptr) return BodyContains(body, p);
  const Box& b = solid->index->bounds();
  for (int a = 0; a < 3; ++a)
    if (p[a] < b.min[a] || p[a] > b.max[a]) return false;
  return solid->index->Contains(p);
}

}  // namespace hexmesh
