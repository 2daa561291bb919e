#include "core/body_geometry.h"

#include <algorithm>
#include <array>
#include <limits>

namespace hexmesh {
namespace {

// Even-odd rule with half-open edges: crossing counted when the edge spans v in [v0, v1).
bool OutlineContains(const std::vector<Eigen::Vector2d>& poly, double u, double v) {
  bool inside = false;
  const std::size_t n = poly.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > v) != (b.y() > v)) {
      const double ux = a.x() + (v - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (u < ux) inside = !inside;
    }
  }
  return inside;
}

}  // namespace

Box BodyBounds(const Body& body) {
  if (const Box* b = std::get_if<Box>(&body.shape)) return *b;
  const Prism& p = std::get<Prism>(body.shape);
  const int a = static_cast<int>(p.axis), ua = PrismUAxis(p.axis), va = PrismVAxis(p.axis);
  Box box;
  box.min[a] = p.low;
  box.max[a] = p.high;
  box.min[ua] = box.min[va] = std::numeric_limits<double>::infinity();
  box.max[ua] = box.max[va] = -std::numeric_limits<double>::infinity();
  for (const auto& q : p.outline) {
    box.min[ua] = std::min(box.min[ua], q.x());
    box.max[ua] = std::max(box.max[ua], q.x());
    box.min[va] = std::min(box.min[va], q.y());
    box.max[va] = std::max(box.max[va], q.y());
  }
  return box;
}

std::vector<double> BodyFaceCoordinates(const Body& body, int axis) {
  if (const Box* b = std::get_if<Box>(&body.shape)) return {b->min[axis], b->max[axis]};
  const Prism& p = std::get<Prism>(body.shape);
  if (axis == static_cast<int>(p.axis)) return {p.low, p.high};
  const bool is_u = axis == PrismUAxis(p.axis);
  std::vector<double> out;
  out.reserve(p.outline.size());
  for (const auto& q : p.outline) out.push_back(is_u ? q.x() : q.y());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<Eigen::Vector3d> BodyVertices(const Body& body) {
  std::vector<Eigen::Vector3d> out;
  if (const Box* b = std::get_if<Box>(&body.shape)) {
    for (int c = 0; c < 8; ++c)
      out.emplace_back(c & 1 ? b->max.x() : b->min.x(), c & 2 ? b->max.y() : b->min.y(),
                       c & 4 ? b->max.z() : b->min.z());
    return out;
  }
  const Prism& p = std::get<Prism>(body.shape);
  const int a = static_cast<int>(p.axis), ua = PrismUAxis(p.axis), va = PrismVAxis(p.axis);
  for (double w : {p.low, p.high}) {
    for (const auto& q : p.outline) {
      Eigen::Vector3d v;
      v[a] = w;
      v[ua] = q.x();
      v[va] = q.y();
      out.push_back(v);
    }
  }
  return out;
}

bool BodyContains(const Body& body, const Eigen::Vector3d& p) {
  if (const Box* b = std::get_if<Box>(&body.shape)) {
    for (int a = 0; a < 3; ++a)
      if (!(b->min[a] <= p[a] && p[a] < b->max[a])) return false;
    return true;
  }
  const Prism& pr = std::get<Prism>(body.shape);
  const int a = static_cast<int>(pr.axis);
  if (!(pr.low <= p[a] && p[a] < pr.high)) return false;
  return OutlineContains(pr.outline, p[PrismUAxis(pr.axis)], p[PrismVAxis(pr.axis)]);
}

double BodyVolumeOnPlanes(const Body& body, const std::array<std::vector<double>, 3>& planes) {
  double volume = 0.0;
  const auto& px = planes[0];
  const auto& py = planes[1];
  const auto& pz = planes[2];
  for (std::size_t k = 0; k + 1 < pz.size(); ++k)
    for (std::size_t j = 0; j + 1 < py.size(); ++j)
      for (std::size_t i = 0; i + 1 < px.size(); ++i) {
        const Eigen::Vector3d c(0.5 * (px[i] + px[i + 1]), 0.5 * (py[j] + py[j + 1]),
                                0.5 * (pz[k] + pz[k + 1]));
        if (BodyContains(body, c))
          volume += (px[i + 1] - px[i]) * (py[j + 1] - py[j]) * (pz[k + 1] - pz[k]);
      }
  return volume;
}

}  // namespace hexmesh
