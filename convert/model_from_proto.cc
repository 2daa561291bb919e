#include "convert/model_from_proto.h"

#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "core/format.h"
#include "io/geometry_readers.h"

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
    out.outline.emplace_back(p.u(), p.v());
  }
  // Bulges only when one is nonzero (an all-straight outline keeps an empty vector); range
  // and finiteness are ValidateModel's.
  bool any_bulge = false;
  for (const v1::OutlinePoint& p : prism.outline()) any_bulge = any_bulge || p.bulge() != 0.0;
  if (any_bulge) {
    out.bulge.reserve(out.outline.size());
    for (const v1::OutlinePoint& p : prism.outline()) out.bulge.push_back(p.bulge());
  }
  return out;
}

Result<Cylinder> CylinderFromProto(const v1::Cylinder& cylinder, const std::string& path) {
  if (!cylinder.has_base()) return InvalidArgument(path + ".base: not set (the centre of the base disc)");
  if (!cylinder.has_axis())
    return InvalidArgument(path + ".axis: not set (from the base centre to the top centre: direction and length)");
  Cylinder out;
  out.base = PointFromProto(cylinder.base());
  out.axis = PointFromProto(cylinder.axis());
  out.radius = cylinder.radius();
  return out;
}

Result<SurfaceSolid> SurfaceFromProto(const v1::Surface& surface, const std::string& path) {
  const int nv = surface.vertices_size();
  const int nt = surface.triangles_size();
  if (nv % 3 != 0)
    return InvalidArgument(path + ".vertices: " + std::to_string(nv) +
                           " numbers, not a multiple of 3 (x, y, z of each vertex)");
  if (nt % 3 != 0)
    return InvalidArgument(path + ".triangles: " + std::to_string(nt) +
                           " indices, not a multiple of 3 (three vertex indices per triangle)");
  const std::uint64_t vertices = static_cast<std::uint64_t>(nv / 3);
  for (int i = 0; i < nt; ++i) {
    const std::uint32_t v = surface.triangles(i);
    if (v >= vertices)
      return InvalidArgument(Indexed(path + ".triangles", i) + ": vertex index " + std::to_string(v) +
                             " is out of range (" + std::to_string(vertices) + " vertices)");
  }
  SurfaceSolid out;
  out.source = "inline surface";
  out.surface.name = out.source;
  out.surface.vertices.assign(surface.vertices().begin(), surface.vertices().end());
  out.surface.triangles.assign(surface.triangles().begin(), surface.triangles().end());
  return out;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

// "bodies[1] (coil)": how errors about a body's contents (not one field) name it.
std::string BodyLabel(const std::string& path, const std::string& name) {
  return name.empty() ? path : path + " (" + name + ")";
}

Result<SurfaceSolid> FileFromProto(const v1::GeometryFile& file, const std::string& path, const std::string& label,
                                   std::vector<std::string>* warnings) {
  const std::string format = Lower(file.format());
  if (format.empty())
    return InvalidArgument(path + ".format: not set; must be \"dxf\", \"stl\" or \"obj\"");
  if (format != "dxf" && format != "stl" && format != "obj")
    return InvalidArgument(path + ".format: " + Quoted(file.format()) +
                           " is not supported; must be \"dxf\", \"stl\" or \"obj\"");
  if (file.data().empty()) {
    if (!file.path().empty())
      return InvalidArgument(path + ": path " + Quoted(file.path()) +
                             " is not read by the server; send the file's bytes in data (the hexmesh CLI does "
                             "this)");
    return InvalidArgument(path + ".data: not set (the file's bytes; base64 in JSON)");
  }
  const double scale = file.scale();
  if (!std::isfinite(scale) || scale < 0)
    return InvalidArgument(path + ".scale: must be a finite number > 0, or 0 for the default (got " + Num(scale) +
                           ")");
  if (format != "dxf" && !file.layer().empty())
    return InvalidArgument(path + ".layer: " + Quoted(file.layer()) + " is set, but only DXF files have layers");

  std::string upper = format;
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  // How the file is named in messages: its path when the client kept it, else its format.
  const std::string source = upper + (file.path().empty() ? std::string(" data") : " file " + file.path());
  const std::string_view bytes = file.data();
  auto body_error = [&label](const Error& e) { return Error{e.code, label + ": " + e.message}; };

  SurfaceSolid out;
  std::vector<std::string> read_warnings;
  if (format == "dxf") {
    io::DxfOptions options;
    options.layer = file.layer();
    options.scale = scale;
    auto read = io::ReadDxf(bytes, options, source);
    if (!read) {
      Error e = read.error();
      if (!file.layer().empty()) {
        // Name the layers there are, so that a misspelt layer is easy to fix.
        auto all = io::ReadDxf(bytes, io::DxfOptions{std::string(), scale}, source);
        if (all) {
          std::string layers;
          for (const io::DxfLayer& l : all->layers)
            layers += (layers.empty() ? "" : ", ") + Quoted(l.name) + " (" + std::to_string(l.entities) +
                      (l.entities == 1 ? " entity)" : " entities)");
          e.message += "; the layers with supported entities are " + layers;
        }
      }
      return body_error(e);
    }
    read_warnings = std::move(read->warnings);
    if (read->layers.size() > 1) {
      std::string names;
      for (const io::DxfLayer& l : read->layers) names += (names.empty() ? "" : ", ") + Quoted(l.name);
      read_warnings.push_back("the layers " + names +
                              " were merged into one body (set file.layer to make a body of one layer)");
    }
    for (const io::DxfLayer& l : read->layers) out.surface.append(l.surface);
    out.source = source + (file.layer().empty() ? std::string() : ", layer " + read->layers.front().name);
  } else {
    auto read = format == "stl" ? io::ReadStl(bytes, source) : io::ReadObj(bytes, source);
    if (!read) return body_error(read.error());
    out.surface = std::move(read->surface);
    read_warnings = std::move(read->warnings);
    if (scale > 0 && scale != 1.0)
      for (double& v : out.surface.vertices) v *= scale;
    out.source = source;
  }
  out.surface.name = out.source;
  if (warnings != nullptr)
    for (const std::string& w : read_warnings) warnings->push_back(label + ": " + source + ": " + w);
  return out;
}

Result<Body> BodyFromProto(const v1::Body& body, const std::string& path, std::vector<std::string>* warnings) {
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
    case v1::Body::kCylinder: {
      auto cylinder = CylinderFromProto(body.cylinder(), path + ".cylinder");
      if (!cylinder) return cylinder.error();
      out.shape = std::move(*cylinder);
      break;
    }
    case v1::Body::kSurface: {
      auto surface = SurfaceFromProto(body.surface(), path + ".surface");
      if (!surface) return surface.error();
      out.shape = std::move(*surface);
      break;
    }
    case v1::Body::kFile: {
      auto file = FileFromProto(body.file(), path + ".file", BodyLabel(path, body.name()), warnings);
      if (!file) return file.error();
      out.shape = std::move(*file);
      break;
    }
    case v1::Body::SHAPE_NOT_SET:
    default:
      return InvalidArgument(path +
                             ": no shape; set exactly one of \"box\", \"prism\", \"cylinder\", \"surface\", "
                             "\"file\"");
  }
  return out;
}

}  // namespace

Result<Model> ModelFromProto(const v1::MeshRequest& request, std::vector<std::string>* warnings) {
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
    auto body = BodyFromProto(request.bodies(i), Indexed("bodies", i), warnings);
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
  model.density.curvature_size = density.curvature_size();
  return model;
}

Result<ImproveOptions> ImproveOptionsFromProto(const v1::MeshRequest& request, const ImproveOptions& defaults) {
  ImproveOptions out = defaults;
  const v1::QualityOptions& q = request.quality();
  auto in_range = [](double v) { return std::isfinite(v) && v >= kLowestTargetMinSj && v <= kHighestTargetMinSj; };
  const double t = q.target_min_sj();
  if (t != 0.0 && !in_range(t)) {
    return InvalidArgument("quality.targetMinSj: " + detail::Num(t) + " is outside [" + detail::Num(kLowestTargetMinSj) +
                           ", " + detail::Num(kHighestTargetMinSj) + "] (0 = the default, " +
                           detail::Num(defaults.target_min_sj) + ")");
  }
  if (t != 0.0) out.target_min_sj = t;
  switch (q.polish()) {
    case v1::QualityOptions::POLISH_DEFAULT: break;
    case v1::QualityOptions::POLISH_OFF: out.polish = Polish::kOff; break;
    case v1::QualityOptions::POLISH_ALWAYS: out.polish = Polish::kAlways; break;
    default:
      return InvalidArgument("quality.polish: unknown value " + std::to_string(static_cast<int>(q.polish())) +
                             " (POLISH_DEFAULT, POLISH_OFF or POLISH_ALWAYS)");
  }
  const double pt = q.polish_target_min_sj();
  if (pt != 0.0) {
    if (!in_range(pt)) {
      return InvalidArgument("quality.polishTargetMinSj: " + detail::Num(pt) + " is outside [" +
                             detail::Num(kLowestTargetMinSj) + ", " + detail::Num(kHighestTargetMinSj) +
                             "] (0 = the default, " + detail::Num(defaults.polish_target) + ")");
    }
    // A polish target at or below the target would silently do nothing: say so instead.
    if (out.polish != Polish::kOff && pt <= out.target_min_sj) {
      return InvalidArgument("quality.polishTargetMinSj: " + detail::Num(pt) + " is not above the target " +
                             detail::Num(out.target_min_sj) + " (quality.targetMinSj; or set quality.polish to POLISH_OFF)");
    }
    out.polish_target = pt;
  } else if (q.polish() == v1::QualityOptions::POLISH_ALWAYS && out.polish_target <= out.target_min_sj) {
    // Asked for, the polish must be able to run: the default target is not above this one.
    return InvalidArgument("quality.polishTargetMinSj: the default " + detail::Num(out.polish_target) +
                           " is not above the target " + detail::Num(out.target_min_sj) +
                           " (quality.targetMinSj) with quality.polish POLISH_ALWAYS: give a polishTargetMinSj above it");
  }
  return out;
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
