#include "core/body_geometry.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace hexmesh {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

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


// Grows [lo, hi] by the edge from a to b with the given bulge: its end points and, for an
// arc, the extreme points (+-u, +-v) of its circle that the arc passes.
void GrowEdgeBounds(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double bulge, Eigen::Vector2d& lo,
                    Eigen::Vector2d& hi) {
  lo = lo.cwiseMin(a).cwiseMin(b);
  hi = hi.cwiseMax(a).cwiseMax(b);
  if (bulge == 0.0 || !std::isfinite(bulge) || a == b) return;
  const Eigen::Vector2d d = b - a;
  const double c = d.norm();
  const Eigen::Vector2d left(-d.y() / c, d.x() / c);
  // The centre is off the chord's midpoint by c (1 - b^2) / (4 b) along the left normal
  // (on the left for a minor counter-clockwise arc); radius c (1 + b^2) / (4 |b|).
  const Eigen::Vector2d centre = 0.5 * (a + b) + left * (c * (1.0 - bulge * bulge) / (4.0 * bulge));
  const double r = c * (1.0 + bulge * bulge) / (4.0 * std::abs(bulge));
  const double sweep = 4.0 * std::atan(bulge);  // signed, counter-clockwise positive
  const double start = std::atan2(a.y() - centre.y(), a.x() - centre.x());
  for (int k = 0; k < 4; ++k) {
    const double phi = k * 0.5 * kPi;
    // Angle from the start to phi in the sweep's direction, in [0, 2 pi).
    double delta = sweep > 0 ? phi - start : start - phi;
    delta = std::fmod(delta, 2.0 * kPi);
    if (delta < 0) delta += 2.0 * kPi;
    if (delta <= std::abs(sweep)) {
      const Eigen::Vector2d q = centre + r * Eigen::Vector2d(std::cos(phi), std::sin(phi));
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  }
}

// Straight and axis-parallel edges only (the rectilinear case of core/solids.h's IsRectilinear).
bool EdgeIsAxisParallelLine(const Prism& p, std::size_t i, int* normal_coordinate) {
  const std::size_t n = p.outline.size();
  const Eigen::Vector2d& a = p.outline[i];
  const Eigen::Vector2d& b = p.outline[(i + 1) % n];
  if (p.bulge_at(i) != 0.0) return false;
  if (a.x() == b.x()) {
    *normal_coordinate = 0;  // a u = const edge: a face normal to u
    return true;
  }
  if (a.y() == b.y()) {
    *normal_coordinate = 1;
    return true;
  }
  return false;
}

bool CylinderContains(const Cylinder& c, const Eigen::Vector3d& p) {
  const double length2 = c.axis.squaredNorm();
  if (!(length2 > 0)) return false;
  const Eigen::Vector3d rel = p - c.base;
  const double t = rel.dot(c.axis) / length2;  // 0 at the base, 1 at the top
  if (!(0.0 <= t && t < 1.0)) return false;
  return (rel - t * c.axis).squaredNorm() < c.radius * c.radius;
}

}  // namespace

Box BodyBounds(const Body& body) {
  if (const Box* b = std::get_if<Box>(&body.shape)) return *b;
  Box box;
  if (const Prism* p = std::get_if<Prism>(&body.shape)) {
    const int a = static_cast<int>(p->axis), ua = PrismUAxis(p->axis), va = PrismVAxis(p->axis);
    Eigen::Vector2d lo(kInf, kInf), hi(-kInf, -kInf);
    const std::size_t n = p->outline.size();
    for (std::size_t i = 0; i < n; ++i) GrowEdgeBounds(p->outline[i], p->outline[(i + 1) % n], p->bulge_at(i), lo, hi);
    box.min[a] = p->low;
    box.max[a] = p->high;
    box.min[ua] = lo.x();
    box.max[ua] = hi.x();
    box.min[va] = lo.y();
    box.max[va] = hi.y();
    return box;
  }
  if (const Cylinder* c = std::get_if<Cylinder>(&body.shape)) {
    // Each end disc spans +-r sqrt(1 - n_i^2) on axis i, n the unit axis.
    const double length = c->axis.norm();
    const Eigen::Vector3d top = c->base + c->axis;
    for (int i = 0; i < 3; ++i) {
      const double ni = length > 0 ? c->axis[i] / length : 0.0;
      const double half = c->radius * std::sqrt(std::max(0.0, 1.0 - ni * ni));
      box.min[i] = std::min(c->base[i], top[i]) - half;
      box.max[i] = std::max(c->base[i], top[i]) + half;
    }
    return box;
  }
  const TriangleSurface& s = std::get<SurfaceSolid>(body.shape).surface;
  box.min = Eigen::Vector3d::Constant(kInf);
  box.max = Eigen::Vector3d::Constant(-kInf);
  for (std::size_t v = 0; v < s.vertex_count(); ++v) {
    const Eigen::Vector3d q = s.vertex(v);
    box.min = box.min.cwiseMin(q);
    box.max = box.max.cwiseMax(q);
  }
  return box;
}

std::vector<double> BodyFaceCoordinates(const Body& body, int axis) {
  if (const Box* b = std::get_if<Box>(&body.shape)) return {b->min[axis], b->max[axis]};
  if (const Prism* p = std::get_if<Prism>(&body.shape)) {
    if (axis == static_cast<int>(p->axis)) return {p->low, p->high};
    const int want = axis == PrismUAxis(p->axis) ? 0 : 1;
    std::vector<double> out;
    out.reserve(p->outline.size());
    // In a rectilinear outline every point lies on an edge normal to u and on one normal to v.
    for (std::size_t i = 0; i < p->outline.size(); ++i) {
      int normal = -1;
      if (EdgeIsAxisParallelLine(*p, i, &normal) && normal == want) out.push_back(p->outline[i][want]);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }
  if (const Cylinder* c = std::get_if<Cylinder>(&body.shape)) {
    const int other1 = (axis + 1) % 3, other2 = (axis + 2) % 3;
    if (c->axis[axis] != 0.0 && c->axis[other1] == 0.0 && c->axis[other2] == 0.0)
      return {c->base[axis], c->base[axis] + c->axis[axis]};
    return {};
  }
  return {};
}

std::vector<Eigen::Vector3d> BodyVertices(const Body& body) {
  std::vector<Eigen::Vector3d> out;
  if (const Box* b = std::get_if<Box>(&body.shape)) {
    for (int c = 0; c < 8; ++c)
      out.emplace_back(c & 1 ? b->max.x() : b->min.x(), c & 2 ? b->max.y() : b->min.y(),
                       c & 4 ? b->max.z() : b->min.z());
    return out;
  }
  const Prism* p = std::get_if<Prism>(&body.shape);
  if (p == nullptr) return out;  // cylinders and surfaces: none
  const int a = static_cast<int>(p->axis), ua = PrismUAxis(p->axis), va = PrismVAxis(p->axis);
  for (double w : {p->low, p->high}) {
    for (const auto& q : p->outline) {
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
  if (const Prism* pr = std::get_if<Prism>(&body.shape)) {
    const int a = static_cast<int>(pr->axis);
    if (!(pr->low <= p[a] && p[a] < pr->high)) return false;
    return OutlineContains(pr->outline, p[PrismUAxis(pr->axis)], p[PrismVAxis(pr->axis)]);
  }
  if (const Cylinder* c = std::get_if<Cylinder>(&body.shape)) return CylinderContains(*c, p);
  return false;  // surfaces: see the precondition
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
