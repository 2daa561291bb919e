// ValidateModel: every rule of the request schema, with the field path and value named.
#include <algorithm>
#include <cmath>
#include <string>

#include "core/body_geometry.h"
#include "core/exact_predicates.h"
#include "core/format.h"
#include "core/pipeline.h"

namespace hexmesh {
namespace {

using detail::Num;

const char* kAxisName[3] = {"x", "y", "z"};

Status CheckFinite(const std::string& field, double v) {
  if (!std::isfinite(v)) return InvalidArgument(field + " must be a finite number (got " + Num(v) + ")");
  return {};
}

Status CheckPositive(const std::string& field, double v) {
  if (!std::isfinite(v) || !(v > 0))
    return InvalidArgument(field + " must be a finite number > 0 (got " + Num(v) + ")");
  return {};
}

Status CheckBox(const std::string& field, const Box& b) {
  for (int a = 0; a < 3; ++a) {
    if (auto s = CheckFinite(field + ".min." + kAxisName[a], b.min[a]); !s) return s;
    if (auto s = CheckFinite(field + ".max." + kAxisName[a], b.max[a]); !s) return s;
  }
  for (int a = 0; a < 3; ++a) {
    if (b.min[a] == b.max[a])
      return InvalidArgument(field + " is empty: min." + kAxisName[a] + " == max." + kAxisName[a] +
                             " (" + Num(b.min[a]) + ")");
    if (b.min[a] > b.max[a])
      return InvalidArgument(field + " is inverted: min." + kAxisName[a] + " (" + Num(b.min[a]) +
                             ") > max." + kAxisName[a] + " (" + Num(b.max[a]) + ")");
  }
  return {};
}

std::string Point(const Eigen::Vector2d& p) { return "(" + Num(p.x()) + ", " + Num(p.y()) + ")"; }

int Orient(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return detail::Orient2d(a.data(), b.data(), c.data());
}

constexpr double kMaxBulge = 1e3;

// Bodies meshed as solids (arcs, slanted edges, cylinders, surfaces) are tessellated and tested
// with exact predicates, which stay exact for coordinates up to this magnitude (the default
// bound of CheckSurface, SurfaceCheckOptions::max_abs_coordinate).
constexpr double kMaxSolidCoordinate = 1e9;

Status CheckSolidMagnitude(const std::string& field, double v) {
  if (std::abs(v) > kMaxSolidCoordinate)
    return InvalidArgument(field + ": " + Num(v) + " is too large for a curved or slanted body (|value| <= " +
                           Num(kMaxSolidCoordinate) + "; scale the model down)");
  return {};
}

Status CheckPrism(const std::string& field, const Prism& p) {
  if (auto s = CheckFinite(field + ".low", p.low); !s) return s;
  if (auto s = CheckFinite(field + ".high", p.high); !s) return s;
  if (!(p.low < p.high))
    return InvalidArgument(field + ": low (" + Num(p.low) + ") must be < high (" + Num(p.high) + ")");
  const auto& o = p.outline;
  const std::size_t n = o.size();
  if (!p.bulge.empty() && p.bulge.size() != n)
    return InvalidArgument(field + ": " + std::to_string(p.bulge.size()) + " bulge values for " +
                           std::to_string(n) + " outline points (give one per point, or none)");
  for (std::size_t i = 0; i < n; ++i) {
    const std::string f = field + ".outline[" + std::to_string(i) + "]";
    if (auto s = CheckFinite(f + ".u", o[i].x()); !s) return s;
    if (auto s = CheckFinite(f + ".v", o[i].y()); !s) return s;
    if (auto s = CheckFinite(f + ".bulge", p.bulge_at(i)); !s) return s;
    if (std::abs(p.bulge_at(i)) > kMaxBulge)
      return InvalidArgument(f + ".bulge: " + Num(p.bulge_at(i)) + " is out of range; |bulge| <= " + Num(kMaxBulge) +
                             " (tan of a quarter of the arc's angle: 1 is a half circle)");
  }
  if (!IsRectilinear(p)) {
    if (auto s = CheckSolidMagnitude(field + ".low", p.low); !s) return s;
    if (auto s = CheckSolidMagnitude(field + ".high", p.high); !s) return s;
    for (std::size_t i = 0; i < n; ++i) {
      const std::string f = field + ".outline[" + std::to_string(i) + "]";
      if (auto s = CheckSolidMagnitude(f + ".u", o[i].x()); !s) return s;
      if (auto s = CheckSolidMagnitude(f + ".v", o[i].y()); !s) return s;
    }
  }
  // Two points close an outline only with an arc: a circle or lens (two arcs on opposite
  // sides of the chord), a half disc (an arc and the chord) or a crescent (two arcs of
  // different curvature on one side). Straight, or the same arc there and back, is flat.
  const bool two_arcs = n == 2 && p.bulge_at(0) + p.bulge_at(1) != 0.0;
  if (n < 3 && !two_arcs)
    return InvalidArgument(field + ".outline has " + std::to_string(n) +
                           " points; a closed outline needs at least 3 (4 when rectilinear), or 2 joined by "
                           "an arc (e.g. a circle: bulge 1 on both)");
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = o[i];
    const Eigen::Vector2d& b = o[(i + 1) % n];
    if (a == b)
      return InvalidArgument(field + ".outline[" + std::to_string(i) + "]: repeats the next point " + Point(a));
  }
  if (two_arcs) return {};
  // Simple polygon (arcs: their chords): non-adjacent edges must not touch; adjacent edges
  // must not fold back. Exact orientation tests, so slanted edges are judged as exactly as
  // axis-parallel ones.
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a0 = o[i];
    const Eigen::Vector2d& a1 = o[(i + 1) % n];
    const Eigen::Vector2d& a2 = o[(i + 2) % n];
    // Two straight edges, collinear, the middle point not between the others: the next edge
    // runs back over this one. (An arc and a straight edge along its chord meet at an angle.)
    if (p.bulge_at(i) == 0.0 && p.bulge_at((i + 1) % n) == 0.0 && Orient(a0, a1, a2) == 0 &&
        !detail::WithinSegment2d(a0.data(), a2.data(), a1.data()))
      return InvalidArgument(field + ".outline[" + std::to_string((i + 1) % n) +
                             "]: the outline folds back on itself at " + Point(a1) +
                             " (self-intersecting)");
    for (std::size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through the closing edge
      const Eigen::Vector2d& b0 = o[j];
      const Eigen::Vector2d& b1 = o[(j + 1) % n];
      if (detail::SegmentsMeet2d(a0.data(), a1.data(), b0.data(), b1.data()))
        return InvalidArgument(field + ".outline is self-intersecting: edge " + std::to_string(i) +
                               " " + Point(a0) + " -> " + Point(a1) + " meets edge " +
                               std::to_string(j) + " " + Point(b0) + " -> " + Point(b1) +
                               (p.bulge_at(i) != 0.0 || p.bulge_at(j) != 0.0 ? " (arcs are checked by their chords)" : ""));
    }
  }
  return {};
}

Status CheckCylinder(const std::string& field, const Cylinder& c) {
  for (int a = 0; a < 3; ++a) {
    if (auto s = CheckFinite(field + ".base." + kAxisName[a], c.base[a]); !s) return s;
    if (auto s = CheckFinite(field + ".axis." + kAxisName[a], c.axis[a]); !s) return s;
  }
  for (int a = 0; a < 3; ++a) {
    if (auto s = CheckSolidMagnitude(field + ".base." + kAxisName[a], c.base[a]); !s) return s;
    if (auto s = CheckSolidMagnitude(field + ".axis." + kAxisName[a], c.axis[a]); !s) return s;
  }
  if (!std::isnan(c.radius))
    if (auto s = CheckSolidMagnitude(field + ".radius", c.radius); !s) return s;
  const double length = c.axis.norm();
  if (!(length > 0) || !std::isfinite(length))
    return InvalidArgument(field + ".axis must have a finite length > 0 (got (" + Num(c.axis.x()) + ", " +
                           Num(c.axis.y()) + ", " + Num(c.axis.z()) + "), length " + Num(length) +
                           "); it runs from the base centre to the top centre");
  if (auto s = CheckPositive(field + ".radius", c.radius); !s) return s;
  return {};
}

// The shape only (sizes, finite coordinates); closed, oriented, not self-intersecting is
// CheckSurface's (PrepareSolids, in the pipeline).
Status CheckSurfaceShape(const std::string& field, const SurfaceSolid& solid) {
  const TriangleSurface& t = solid.surface;
  const std::string named = solid.source.empty() ? field : field + " (" + solid.source + ")";
  if (t.vertices.empty() || t.triangles.empty())
    return InvalidArgument(named + " is empty: " + std::to_string(t.vertices.size() / 3) + " vertices, " +
                           std::to_string(t.triangles.size() / 3) + " triangles; a closed surface is needed");
  if (t.vertices.size() % 3 != 0)
    return InvalidArgument(named + ": vertices has " + std::to_string(t.vertices.size()) +
                           " numbers, not a multiple of 3 (x, y, z per vertex)");
  if (t.triangles.size() % 3 != 0)
    return InvalidArgument(named + ": triangles has " + std::to_string(t.triangles.size()) +
                           " indices, not a multiple of 3 (3 per triangle)");
  for (std::size_t i = 0; i < t.vertices.size(); ++i) {
    // The messages are made only for a bad coordinate (a file surface has millions of them).
    if (std::isfinite(t.vertices[i]) && std::abs(t.vertices[i]) <= kMaxSolidCoordinate) continue;
    const std::string f = field + ".vertices[" + std::to_string(i) + "] (vertex " + std::to_string(i / 3) + ", " +
                          kAxisName[i % 3] + ")";
    const std::string in = solid.source.empty() ? "" : " in " + solid.source;
    if (!std::isfinite(t.vertices[i]))
      return InvalidArgument(f + " must be a finite number (got " + Num(t.vertices[i]) + ")" + in);
    if (auto s = CheckSolidMagnitude(f, t.vertices[i]); !s) return InvalidArgument(s.error().message + in);
  }
  return {};
}

}  // namespace

Status ValidateModel(const Model& model) {
  if (auto s = CheckBox("domain.box", model.domain.box); !s) return s;
  if (model.domain.material < 1)
    return InvalidArgument("domain.material must be >= 1 (got " + std::to_string(model.domain.material) + ")");
  const Density& d = model.density;
  if (auto s = CheckPositive("density.baseSize", d.base_size); !s) return s;
  for (std::size_t i = 0; i < d.bubbles.size(); ++i) {
    const std::string f = "density.bubbles[" + std::to_string(i) + "]";
    for (int a = 0; a < 3; ++a)
      if (auto s = CheckFinite(f + ".center." + kAxisName[a], d.bubbles[i].center[a]); !s) return s;
    if (auto s = CheckPositive(f + ".radius", d.bubbles[i].radius); !s) return s;
    if (auto s = CheckPositive(f + ".size", d.bubbles[i].size); !s) return s;
  }
  const VertexBubbles& vb = d.vertex_bubbles;
  if (!std::isfinite(vb.radius) || vb.radius < 0)
    return InvalidArgument("density.vertexBubbles.radius must be a finite number >= 0 (got " + Num(vb.radius) + ")");
  if (vb.radius > 0)
    if (auto s = CheckPositive("density.vertexBubbles.size", vb.size); !s) return s;
  if (!(d.curvature_size >= 0 && d.curvature_size <= 1))
    return InvalidArgument("density.curvatureSize must be a number in [0, 1] (a fraction of the radius of curvature; got " +
                           Num(d.curvature_size) + ")");
  const Box& dom = model.domain.box;
  for (std::size_t i = 0; i < model.bodies.size(); ++i) {
    const Body& b = model.bodies[i];
    const std::string f = "bodies[" + std::to_string(i) + "]";
    const std::string named = f + (b.name.empty() ? "" : " (\"" + b.name + "\")");
    if (b.material < 1)
      return InvalidArgument(f + ".material must be >= 1 (got " + std::to_string(b.material) + ")");
    if (const Box* box = std::get_if<Box>(&b.shape)) {
      if (auto s = CheckBox(f + ".box", *box); !s) return s;
    } else if (const Prism* prism = std::get_if<Prism>(&b.shape)) {
      if (auto s = CheckPrism(f + ".prism", *prism); !s) return s;
    } else if (const Cylinder* cylinder = std::get_if<Cylinder>(&b.shape)) {
      if (auto s = CheckCylinder(f + ".cylinder", *cylinder); !s) return s;
    } else {
      if (auto s = CheckSurfaceShape(f + ".surface", std::get<SurfaceSolid>(b.shape)); !s) return s;
    }
    const Box bb = BodyBounds(b);
    for (int a = 0; a < 3; ++a) {
      if (bb.max[a] <= dom.min[a] || bb.min[a] >= dom.max[a])
        return InvalidArgument(named + " lies wholly outside the domain: its " + kAxisName[a] +
                               " range [" + Num(bb.min[a]) + ", " + Num(bb.max[a]) +
                               "] does not overlap the domain's [" + Num(dom.min[a]) + ", " +
                               Num(dom.max[a]) + "]");
    }
  }
  return {};
}

}  // namespace hexmesh
