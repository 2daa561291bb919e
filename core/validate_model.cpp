// ValidateModel: every rule of the request schema, with the field path and value named.
#include <cmath>
#include <string>

#include "core/body_geometry.h"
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

// Do the closed axis-parallel segments [a0,a1] and [b0,b1] share a point?
bool SegmentsTouch(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1, const Eigen::Vector2d& b0,
                   const Eigen::Vector2d& b1) {
  const double ax0 = std::min(a0.x(), a1.x()), ax1 = std::max(a0.x(), a1.x());
  const double ay0 = std::min(a0.y(), a1.y()), ay1 = std::max(a0.y(), a1.y());
  const double bx0 = std::min(b0.x(), b1.x()), bx1 = std::max(b0.x(), b1.x());
  const double by0 = std::min(b0.y(), b1.y()), by1 = std::max(b0.y(), b1.y());
  return ax0 <= bx1 && bx0 <= ax1 && ay0 <= by1 && by0 <= ay1;
}

Status CheckPrism(const std::string& field, const Prism& p) {
  if (auto s = CheckFinite(field + ".low", p.low); !s) return s;
  if (auto s = CheckFinite(field + ".high", p.high); !s) return s;
  if (!(p.low < p.high))
    return InvalidArgument(field + ": low (" + Num(p.low) + ") must be < high (" + Num(p.high) + ")");
  const auto& o = p.outline;
  const std::size_t n = o.size();
  if (n < 4)
    return InvalidArgument(field + ".outline has " + std::to_string(n) +
                           " points; a closed rectilinear outline needs at least 4");
  for (std::size_t i = 0; i < n; ++i) {
    const std::string f = field + ".outline[" + std::to_string(i) + "]";
    if (auto s = CheckFinite(f + ".u", o[i].x()); !s) return s;
    if (auto s = CheckFinite(f + ".v", o[i].y()); !s) return s;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = o[i];
    const Eigen::Vector2d& b = o[(i + 1) % n];
    const std::string f = field + ".outline[" + std::to_string(i) + "]";
    if (a == b) return InvalidArgument(f + ": repeats the next point " + Point(a));
    if (a.x() != b.x() && a.y() != b.y())
      return InvalidArgument(f + ": the edge " + Point(a) + " -> " + Point(b) +
                             " is slanted; outlines must be rectilinear (axis-parallel edges) until "
                             "slanted edges and arcs are supported");
  }
  // Simple polygon: non-adjacent edges must not touch; adjacent edges must not fold back.
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a0 = o[i];
    const Eigen::Vector2d& a1 = o[(i + 1) % n];
    const Eigen::Vector2d& a2 = o[(i + 2) % n];
    const Eigen::Vector2d d0 = a1 - a0, d1 = a2 - a1;
    if (d0.x() * d1.y() - d0.y() * d1.x() == 0 && d0.dot(d1) < 0)
      return InvalidArgument(field + ".outline[" + std::to_string((i + 1) % n) +
                             "]: the outline folds back on itself at " + Point(a1) +
                             " (self-intersecting)");
    for (std::size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through the closing edge
      const Eigen::Vector2d& b0 = o[j];
      const Eigen::Vector2d& b1 = o[(j + 1) % n];
      if (SegmentsTouch(a0, a1, b0, b1))
        return InvalidArgument(field + ".outline is self-intersecting: edge " + std::to_string(i) +
                               " " + Point(a0) + " -> " + Point(a1) + " meets edge " +
                               std::to_string(j) + " " + Point(b0) + " -> " + Point(b1));
    }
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
  const Box& dom = model.domain.box;
  for (std::size_t i = 0; i < model.bodies.size(); ++i) {
    const Body& b = model.bodies[i];
    const std::string f = "bodies[" + std::to_string(i) + "]";
    const std::string named = f + (b.name.empty() ? "" : " (\"" + b.name + "\")");
    if (b.material < 1)
      return InvalidArgument(f + ".material must be >= 1 (got " + std::to_string(b.material) + ")");
    if (const Box* box = std::get_if<Box>(&b.shape)) {
      if (auto s = CheckBox(f + ".box", *box); !s) return s;
    } else {
      if (auto s = CheckPrism(f + ".prism", std::get<Prism>(b.shape)); !s) return s;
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
