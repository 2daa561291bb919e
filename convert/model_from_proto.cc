#include "convert/model_from_proto.h"

#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

namespace hexmesh::convert {
namespace {

std::string Indexed(const std::string& path, int i) { return path + "[" + std::to_string(i) + "]"; }

std::string Num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

Eigen::Vector3d PointFromProto(const v1::Point3& p) { return {p.x(), p.y(), p.z()}; }

Result<Box> BoxFromProto(const v1::Box& box, const std::string& path) {
  if (!box.has_min()) return InvalidArgument(path + ".min: not set");
  if (!box.has_max()) return InvalidArgument(path + ".max: not set");
  Box out;
  out.min = PointFromProto(box.min());
  out.max = PointFromProto(box.max());
  return out;
}

Result<Prism> PrismFromProto(const v1::Prism& prism, const std::string& path) {
  Prism out;
  switch (prism.axis()) {
    case v1::Prism::X: out.axis = Axis::kX; break;
    case v1::Prism::Y: out.axis = Axis::kY; break;
    case v1::Prism::Z: out.axis = Axis::kZ; break;
    default: {
      const std::string got = prism.axis() == v1::Prism::AXIS_UNSPECIFIED
                                  ? std::string("not set (AXIS_UNSPECIFIED)")
                                  : "invalid value " + std::to_string(static_cast<int>(prism.axis()));
      return InvalidArgument(path + ".axis: " + got + "; must be \"X\", \"Y\" or \"Z\" (the extrusion axis)");
    }
  }
  out.low = prism.low();
  out.high = prism.high();
  out.outline.reserve(static_cast<std::size_t>(prism.outline_size()));
  for (int i = 0; i < prism.outline_size(); ++i) {
    const v1::OutlinePoint& p = prism.outline(i);
    if (p.bulge() != 0.0) {
      return InvalidArgument(Indexed(path + ".outline", i) + ".bulge: " + Num(p.bulge()) +
                             " is not supported yet, only straight edges (bulge 0); arcs come "
                             "with the CAD-geometry work");
    }
    out.outline.emplace_back(p.u(), p.v());
  }
  return out;
}

Result<Body> BodyFromProto(const v1::Body& body, const std::string& path) {
  Body out;
  out.name = body.name();
  out.material = body.material();
  switch (body.shape_case()) {
    case v1::Body::kBox: {
      auto box = BoxFromProto(body.box(), path + ".box");
      if (!box) return box.error();
      out.shape = std::move(*box);
      break;
    }
    case v1::Body::kPrism: {
      auto prism = PrismFromProto(body.prism(), path + ".prism");
      if (!prism) return prism.error();
      out.shape = std::move(*prism);
      break;
    }
    case v1::Body::SHAPE_NOT_SET:
    default:
      return InvalidArgument(path + ": no shape; set exactly one of \"box\", \"prism\"");
  }
  return out;
}

}  // namespace

Result<Model> ModelFromProto(const v1::MeshRequest& request) {
  Model model;
  model.name = request.name();

  if (!request.has_domain()) return InvalidArgument("domain: not set");
  const v1::Domain& domain = request.domain();
  if (!domain.has_box()) return InvalidArgument("domain.box: not set");
  auto box = BoxFromProto(domain.box(), "domain.box");
  if (!box) return box.error();
  model.domain.box = *box;
  model.domain.material = domain.material();
  model.domain.name = domain.name();

  model.bodies.reserve(static_cast<std::size_t>(request.bodies_size()));
  for (int i = 0; i < request.bodies_size(); ++i) {
    auto body = BodyFromProto(request.bodies(i), Indexed("bodies", i));
    if (!body) return body.error();
    model.bodies.push_back(std::move(*body));
  }

  if (!request.has_density()) return InvalidArgument("density: not set (density.baseSize is required)");
  const v1::Density& density = request.density();
  model.density.base_size = density.base_size();
  model.density.bubbles.reserve(static_cast<std::size_t>(density.bubbles_size()));
  for (int i = 0; i < density.bubbles_size(); ++i) {
    const v1::Bubble& b = density.bubbles(i);
    if (!b.has_center()) return InvalidArgument(Indexed("density.bubbles", i) + ".center: not set");
    Bubble bubble;
    bubble.center = PointFromProto(b.center());
    bubble.radius = b.radius();
    bubble.size = b.size();
    model.density.bubbles.push_back(bubble);
  }
  model.density.vertex_bubbles.radius = density.vertex_bubbles().radius();
  model.density.vertex_bubbles.size = density.vertex_bubbles().size();
  model.density.max_elements = density.max_elements();
  return model;
}

Result<DividedModel> DrmFromProto(const v1::DividedModel& drm, const std::string& path) {
  if (drm.axes_size() != 3) {
    return InvalidArgument(path + ".axes: expected 3 axes (x, y, z), got " + std::to_string(drm.axes_size()));
  }
  DividedModel out;
  for (int a = 0; a < 3; ++a) {
    const v1::AxisPlanes& axis = drm.axes(a);
    AxisPlanes& planes = out.axes[static_cast<std::size_t>(a)];
    planes.planes.assign(axis.planes().begin(), axis.planes().end());
    planes.divisions.reserve(static_cast<std::size_t>(axis.divisions_size()));
    for (int i = 0; i < axis.divisions_size(); ++i) {
      const std::uint32_t d = axis.divisions(i);
      if (d > static_cast<std::uint32_t>(std::numeric_limits<int>::max())) {
        return InvalidArgument(Indexed(Indexed(path + ".axes", a) + ".divisions", i) + ": " +
                               std::to_string(d) + " is out of range");
      }
      planes.divisions.push_back(static_cast<int>(d));
    }
  }
  out.block_material.assign(drm.block_material().begin(), drm.block_material().end());
  return out;
}

v1::DividedModel DrmToProto(const DividedModel& drm) {
  v1::DividedModel out;
  for (const AxisPlanes& axis : drm.axes) {
    v1::AxisPlanes* a = out.add_axes();
    a->mutable_planes()->Add(axis.planes.begin(), axis.planes.end());
    for (int d : axis.divisions) a->add_divisions(d < 0 ? 0u : static_cast<std::uint32_t>(d));
  }
  out.mutable_block_material()->Add(drm.block_material.begin(), drm.block_material.end());
  return out;
}

}  // namespace hexmesh::convert
