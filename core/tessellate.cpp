// Tessellation of the analytic body shapes: see core/tessellate.h.
#include "core/tessellate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <vector>

#include "core/exact_predicates.h"
#include "core/format.h"
#include "core/triangulate_polygon.h"

namespace hexmesh {
namespace {

using detail::Num;
using detail::Orient2d;
using detail::SegmentsMeet2d;

constexpr double kPi = 3.14159265358979323846;

Status CheckOptions(const TessellateOptions& o) {
  if (!std::isfinite(o.chord_tolerance) || !(o.chord_tolerance > 0))
    return InvalidArgument("tessellation: chord_tolerance must be finite and > 0, got " + Num(o.chord_tolerance));
  if (o.max_segments < 16)
    return InvalidArgument("tessellation: max_segments must be >= 16, got " + std::to_string(o.max_segments));
  return {};
}

// Chords per full circle of radius r for the chord tolerance: the sagitta of a chord spanning
// the angle phi is r (1 - cos(phi / 2)).
int SegmentsPerCircle(double r, const TessellateOptions& o) {
  double n = 16;
  if (o.chord_tolerance < r) {
    const double phi = 2.0 * std::acos(1.0 - o.chord_tolerance / r);
    n = phi > 0 ? std::ceil(2.0 * kPi / phi) : static_cast<double>(o.max_segments);
  }
  n = std::clamp(n, 16.0, static_cast<double>(o.max_segments));
  return static_cast<int>(n);
}


// The triangles of an extruded ring of n vertices (0..n-1 at the bottom, n..2n-1 at the top,
// counter-clockwise seen from +axis), given the bottom ring's cap triangulation: both caps
// facing outwards, and the walls (outward is to the right of a ccw edge).
void AddCapsAndWalls(const std::vector<std::array<std::uint32_t, 3>>& cap, std::uint32_t n, TriangleSurface& s) {
  for (const auto& c : cap) {
    s.add_triangle(c[0], c[2], c[1]);              // bottom, facing -axis
    s.add_triangle(n + c[0], n + c[1], n + c[2]);  // top, facing +axis
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t j = (i + 1) % n;
    s.add_triangle(i, j, n + j);
    s.add_triangle(i, n + j, n + i);
  }
}

// Whether the closed polygon is simple: consecutive edges meet only in their shared point,
// others not at all. Exact (orientation predicates); edges pruned by a sweep over u.
bool IsSimple(const std::vector<Eigen::Vector2d>& p) {
  const std::size_t n = p.size();
  if (n < 3) return false;
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  const auto lo = [&](std::size_t i) { return std::min(p[i].x(), p[(i + 1) % n].x()); };
  const auto hi = [&](std::size_t i) { return std::max(p[i].x(), p[(i + 1) % n].x()); };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return lo(a) < lo(b); });
  for (std::size_t oi = 0; oi < n; ++oi) {
    const std::size_t i = order[oi];
    const Eigen::Vector2d &a = p[i], &b = p[(i + 1) % n];
    const double ymin = std::min(a.y(), b.y()), ymax = std::max(a.y(), b.y());
    for (std::size_t oj = oi + 1; oj < n && lo(order[oj]) <= hi(i); ++oj) {
      const std::size_t j = order[oj];
      const Eigen::Vector2d &c = p[j], &d = p[(j + 1) % n];
      if (std::max(c.y(), d.y()) < ymin || std::min(c.y(), d.y()) > ymax) continue;
      if ((i + 1) % n == j || (j + 1) % n == i) {
        // Adjacent: a fold-back (the far end of one lying on the other) is the only overlap.
        const bool j_after = (i + 1) % n == j;
        const Eigen::Vector2d& s = j_after ? a : c;  // start of the first edge
        const Eigen::Vector2d& m = j_after ? b : d;  // the shared point
        const Eigen::Vector2d& e = j_after ? d : b;  // end of the second edge
        if (n == 3) continue;
        if (Orient2d(s.data(), m.data(), e.data()) == 0 && (s - m).dot(e - m) > 0) return false;
        continue;
      }
      if (SegmentsMeet2d(a.data(), b.data(), c.data(), d.data())) return false;
    }
  }
  return true;
}

struct Outline {
  std::vector<Eigen::Vector2d> points;  // counter-clockwise
  double max_deviation = 0.0;
};

Result<Outline> MakeOutline(const Prism& prism, const TessellateOptions& options) {
  if (auto s = CheckOptions(options); !s) return s.error();
  const std::size_t n = prism.outline.size();
  bool curved = false;
  for (double b : prism.bulge) curved = curved || b != 0.0;
  if (n < 3 && !(n == 2 && curved))
    return InvalidArgument("prism outline: needs at least 3 points (or 2 with an arc), got " + std::to_string(n));
  if (!prism.bulge.empty() && prism.bulge.size() != n)
    return InvalidArgument("prism outline: bulge has " + std::to_string(prism.bulge.size()) + " values for " +
                           std::to_string(n) + " points (empty or one per point)");
  for (std::size_t i = 0; i < n; ++i) {
    const auto& q = prism.outline[i];
    if (!std::isfinite(q.x()) || !std::isfinite(q.y()))
      return InvalidArgument("prism outline: point " + std::to_string(i) + " is not finite");
    const double b = prism.bulge_at(i);
    if (!std::isfinite(b) || std::fabs(b) > 1e3)
      return InvalidArgument("prism outline: bulge[" + std::to_string(i) + "] = " + Num(b) +
                             " must be finite with |bulge| <= 1e3");
    if (q == prism.outline[(i + 1) % n])
      return InvalidArgument("prism outline: edge " + std::to_string(i) + " -> " + std::to_string((i + 1) % n) +
                             " has zero length at (" + Num(q.x()) + ", " + Num(q.y()) + ")");
  }
  Outline out;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = prism.outline[i], b = prism.outline[(i + 1) % n];
    out.points.push_back(a);
    const double bulge = prism.bulge_at(i);
    if (bulge == 0.0) continue;
    const double theta = 4.0 * std::atan(bulge);  // signed included angle, |theta| < 2 pi
    const Eigen::Vector2d d = b - a;
    const double len = d.norm();
    const double rs = len / (2.0 * std::sin(theta / 2.0));  // signed radius (sign of theta)
    const double r = std::fabs(rs);
    const Eigen::Vector2d left(-d.y() / len, d.x() / len);
    const Eigen::Vector2d centre = 0.5 * (a + b) + left * (rs * std::cos(theta / 2.0));
    const int per_circle = SegmentsPerCircle(r, options);
    const int k = std::max(1, static_cast<int>(std::ceil(per_circle * std::fabs(theta) / (2.0 * kPi) - 1e-9)));
    const double a0 = std::atan2(a.y() - centre.y(), a.x() - centre.x());
    for (int j = 1; j < k; ++j) {
      const double t = a0 + theta * j / k;
      out.points.emplace_back(centre.x() + r * std::cos(t), centre.y() + r * std::sin(t));
    }
    out.max_deviation = std::max(out.max_deviation, r * (1.0 - std::cos(std::fabs(theta) / (2.0 * k))));
  }
  for (std::size_t i = 0; i < out.points.size(); ++i)
    if (out.points[i] == out.points[(i + 1) % out.points.size()])
      return InvalidArgument("prism outline: an arc is too short for its chords (repeated point at (" +
                             Num(out.points[i].x()) + ", " + Num(out.points[i].y()) + "))");
  if (out.points.size() < 3) return InvalidArgument("prism outline: encloses no area");
  if (!IsSimple(out.points)) return InvalidArgument("prism outline: the outline (arcs as chords) intersects itself");
  if (PolygonSignedArea(out.points) < 0) std::reverse(out.points.begin(), out.points.end());
  return out;
}

}  // namespace

Result<std::vector<Eigen::Vector2d>> OutlinePolygon(const Prism& prism, const TessellateOptions& options) {
  auto o = MakeOutline(prism, options);
  if (!o) return o.error();
  return std::move(o->points);
}

double OutlineArea(const Prism& prism) {
  const std::size_t n = prism.outline.size();
  if (n < 2) return 0.0;
  const Eigen::Vector2d o = prism.outline[0];  // origin: less cancellation in the shoelace
  double twice = 0.0, segments = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d p = prism.outline[i] - o, q = prism.outline[(i + 1) % n] - o;
    twice += p.x() * q.y() - p.y() * q.x();
    const double bulge = prism.bulge_at(i);
    if (bulge == 0.0) continue;
    const double theta = 4.0 * std::atan(bulge);
    const double len = (q - p).norm();
    const double r = len / (2.0 * std::fabs(std::sin(theta / 2.0)));
    // The arc instead of the chord adds the circular segment, counter-clockwise positive.
    segments += 0.5 * r * r * (theta - std::sin(theta));
  }
  return std::fabs(0.5 * twice + segments);
}

Result<Tessellation> TessellatePrism(const Prism& prism, const TessellateOptions& options) {
  if (!std::isfinite(prism.low) || !std::isfinite(prism.high) || !(prism.low < prism.high))
    return InvalidArgument("prism: low < high required (finite), got low " + Num(prism.low) + ", high " +
                           Num(prism.high));
  auto outline = MakeOutline(prism, options);
  if (!outline) return outline.error();
  const std::vector<Eigen::Vector2d>& poly = outline->points;
  const int k = static_cast<int>(prism.axis);
  if (k < 0 || k > 2) return InvalidArgument("prism: invalid axis " + std::to_string(k));
  const int u = (k + 1) % 3, v = (k + 2) % 3;  // (u, v, axis) is right-handed
  const auto n = static_cast<std::uint32_t>(poly.size());
  Tessellation t;
  TriangleSurface& s = t.surface;
  s.vertices.reserve(6 * n);
  for (int ring = 0; ring < 2; ++ring)
    for (const auto& q : poly) {
      double c[3];
      c[u] = q.x();
      c[v] = q.y();
      c[k] = ring == 0 ? prism.low : prism.high;
      s.add_vertex(c[0], c[1], c[2]);
    }
  std::vector<std::array<std::uint32_t, 3>> cap;
  if (!TriangulatePolygon(poly, cap))
    return InvalidArgument("prism outline: the cap could not be triangulated (not a simple polygon)");
  s.triangles.reserve(3 * (2 * cap.size() + 2 * n));
  AddCapsAndWalls(cap, n, s);
  t.exact_volume = OutlineArea(prism) * (prism.high - prism.low);
  t.max_deviation = outline->max_deviation;
  return t;
}

Result<Tessellation> TessellateCylinder(const Cylinder& cyl, const TessellateOptions& options) {
  if (auto st = CheckOptions(options); !st) return st.error();
  if (!std::isfinite(cyl.radius) || !(cyl.radius > 0))
    return InvalidArgument("cylinder: radius must be finite and > 0, got " + Num(cyl.radius));
  if (!cyl.base.allFinite())
    return InvalidArgument("cylinder: base (" + Num(cyl.base.x()) + ", " + Num(cyl.base.y()) + ", " +
                           Num(cyl.base.z()) + ") is not finite");
  const double len = cyl.axis.norm();
  if (!cyl.axis.allFinite() || !std::isfinite(len) || !(len > 0))
    return InvalidArgument("cylinder: axis (" + Num(cyl.axis.x()) + ", " + Num(cyl.axis.y()) + ", " +
                           Num(cyl.axis.z()) + ") must be finite with length > 0");
  const double r = cyl.radius;
  const int n = SegmentsPerCircle(r, options);
  // Coordinate axis k when the other two components are exactly 0.
  int k = -1;
  for (int i = 0; i < 3; ++i)
    if (cyl.axis[(i + 1) % 3] == 0.0 && cyl.axis[(i + 2) % 3] == 0.0) k = i;
  Tessellation t;
  TriangleSurface& s = t.surface;
  std::vector<Eigen::Vector2d> circle(n);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    circle[i] = Eigen::Vector2d(r * std::cos(a), r * std::sin(a));
  }
  // Ring vertices: 0..n-1 at the base, n..2n-1 at the top, counter-clockwise seen from +axis.
  if (k >= 0) {
    int u = (k + 1) % 3, v = (k + 2) % 3;
    if (cyl.axis[k] < 0) std::swap(u, v);  // keep (u, v, axis direction) right-handed
    const double w0 = cyl.base[k], w1 = cyl.base[k] + cyl.axis[k];
    for (int ring = 0; ring < 2; ++ring)
      for (const auto& q : circle) {
        double c[3];
        c[u] = cyl.base[u] + q.x();
        c[v] = cyl.base[v] + q.y();
        c[k] = ring == 0 ? w0 : w1;
        s.add_vertex(c[0], c[1], c[2]);
      }
  } else {
    const Eigen::Vector3d a = cyl.axis / len;
    int least = 0;
    a.cwiseAbs().minCoeff(&least);
    const Eigen::Vector3d e1 = a.cross(Eigen::Vector3d::Unit(least)).normalized();
    const Eigen::Vector3d e2 = a.cross(e1);
    for (int ring = 0; ring < 2; ++ring)
      for (const auto& q : circle) {
        const Eigen::Vector3d b = cyl.base + q.x() * e1 + q.y() * e2;
        s.add_vertex(ring == 0 ? b : Eigen::Vector3d(b + cyl.axis));
      }
  }
  // Caps: ear clipping of the regular polygon (shortest diagonals first: ring by ring, no
  // fan of slivers around one vertex).
  std::vector<std::array<std::uint32_t, 3>> cap;
  if (!TriangulatePolygon(circle, cap)) return Internal("cylinder: the cap polygon could not be triangulated");
  AddCapsAndWalls(cap, static_cast<std::uint32_t>(n), s);
  t.exact_volume = kPi * r * r * len;
  t.max_deviation = r * (1.0 - std::cos(kPi / n));
  return t;
}

}  // namespace hexmesh
