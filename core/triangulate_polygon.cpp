// Ear clipping: see core/triangulate_polygon.h.
#include "core/triangulate_polygon.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <functional>
#include <queue>
#include <utility>

#include "core/exact_predicates.h"

namespace hexmesh {

double PolygonSignedArea(const std::vector<Eigen::Vector2d>& poly) {
  double a = 0;
  const std::size_t n = poly.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = poly[i];
    const auto& q = poly[(i + 1) % n];
    a += p.x() * q.y() - p.y() * q.x();
  }
  return 0.5 * a;
}

bool TriangulatePolygon(const std::vector<Eigen::Vector2d>& poly, std::vector<std::array<std::uint32_t, 3>>& out) {
  const std::size_t n = poly.size();
  if (n < 3) return false;
  const auto fan = [&] {
    for (std::size_t i = 1; i + 1 < n; ++i)
      out.push_back({0u, static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i + 1)});
  };
  if (n == 3) {
    out.push_back({0u, 1u, 2u});
    return true;
  }
  const bool ccw = PolygonSignedArea(poly) > 0;
  // Orientation relative to the polygon's: > 0 convex.
  const auto orient = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    const int s = hexmesh::detail::Orient2d(poly[a].data(), poly[b].data(), poly[c].data());
    return ccw ? s : -s;
  };
  std::vector<std::uint32_t> prev(n), next(n);
  for (std::size_t i = 0; i < n; ++i) {
    prev[i] = static_cast<std::uint32_t>((i + n - 1) % n);
    next[i] = static_cast<std::uint32_t>((i + 1) % n);
  }
  std::vector<char> alive(n, 1), reflex(n, 0);
  std::vector<std::uint32_t> reflex_list;
  for (std::uint32_t i = 0; i < n; ++i)
    if (orient(prev[i], i, next[i]) <= 0) {
      reflex[i] = 1;
      reflex_list.push_back(i);
    }
  const auto is_ear = [&](std::uint32_t i) {
    const std::uint32_t a = prev[i], c = next[i];
    if (orient(a, i, c) <= 0) return false;
    for (std::uint32_t r : reflex_list) {
      if (!alive[r] || !reflex[r] || r == a || r == i || r == c) continue;
      const auto& p = poly[r];
      if (p == poly[a] || p == poly[i] || p == poly[c]) continue;
      if (orient(a, i, r) >= 0 && orient(i, c, r) >= 0 && orient(c, a, r) >= 0) return false;
    }
    return true;
  };
  // Clip the ear with the shortest new diagonal first: well-shaped, local triangles (a
  // convex n-gon is cut ring by ring, not into a fan of slivers from one vertex, which
  // keeps CheckSurface's bounding-box search near linear). A vertex's ear status changes
  // when a neighbour is clipped (it is then queued again); when the queue runs dry every
  // vertex is queued once more, and only a pass that clips nothing is a failure.
  std::size_t remaining = n;
  std::vector<std::uint32_t> stamp(n, 0);
  using Item = std::pair<double, std::pair<std::uint32_t, std::uint32_t>>;  // (diag^2, (vertex, stamp))
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  const auto push = [&](std::uint32_t v) {
    queue.push({(poly[next[v]] - poly[prev[v]]).squaredNorm(), {v, stamp[v]}});
  };
  for (std::uint32_t i = 0; i < n; ++i) push(i);
  std::vector<std::array<std::uint32_t, 3>> tris;
  tris.reserve(n - 2);
  bool clipped_since_refill = true;
  while (remaining > 3) {
    if (queue.empty()) {
      if (!clipped_since_refill) {
        fan();
        return false;
      }
      clipped_since_refill = false;
      for (std::uint32_t i = 0; i < n; ++i)
        if (alive[i]) push(i);
      continue;
    }
    const auto [d2, vs] = queue.top();
    (void)d2;
    queue.pop();
    const std::uint32_t cur = vs.first;
    if (!alive[cur] || vs.second != stamp[cur] || !is_ear(cur)) continue;
    const std::uint32_t a = prev[cur], c = next[cur];
    tris.push_back({a, cur, c});
    alive[cur] = 0;
    next[a] = c;
    prev[c] = a;
    --remaining;
    clipped_since_refill = true;
    for (std::uint32_t v : {a, c}) {
      const bool r = orient(prev[v], v, next[v]) <= 0;
      if (r && !reflex[v]) reflex_list.push_back(v);
      reflex[v] = r;
      ++stamp[v];
      push(v);
    }
    if (reflex_list.size() > 2 * remaining + 16) {  // drop dead entries now and then
      reflex_list.erase(std::remove_if(reflex_list.begin(), reflex_list.end(),
                                       [&](std::uint32_t v) { return !alive[v] || !reflex[v]; }),
                        reflex_list.end());
    }
  }
  std::uint32_t cur = 0;
  while (!alive[cur]) ++cur;
  tris.push_back({prev[cur], cur, next[cur]});
  out.insert(out.end(), tris.begin(), tris.end());
  return true;
}

// Triangulates a 3D polygon (vertex ids into `surface`) by ear clipping in the plane of
// its Newell normal; returns false when it fell back to a fan.
bool AddPolygon(TriangleSurface& s, const std::vector<std::uint32_t>& ids) {
  if (ids.size() == 3) {
    s.add_triangle(ids[0], ids[1], ids[2]);
    return true;
  }
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const Eigen::Vector3d p = s.vertex(ids[i]), q = s.vertex(ids[(i + 1) % ids.size()]);
    normal += Eigen::Vector3d((p.y() - q.y()) * (p.z() + q.z()), (p.z() - q.z()) * (p.x() + q.x()),
                              (p.x() - q.x()) * (p.y() + q.y()));
  }
  std::vector<Eigen::Vector2d> poly;
  poly.reserve(ids.size());
  int drop = 2;
  normal.cwiseAbs().maxCoeff(&drop);
  // Keep the 2D polygon's orientation equal to the 3D one seen from the normal's side.
  const int u = (drop + 1) % 3, v = (drop + 2) % 3;
  for (std::uint32_t id : ids) {
    const Eigen::Vector3d p = s.vertex(id);
    poly.emplace_back(p[u], p[v]);
  }
  std::vector<std::array<std::uint32_t, 3>> tris;
  const bool ok = normal.squaredNorm() > 0 && TriangulatePolygon(poly, tris);
  if (!ok) {
    tris.clear();
    for (std::size_t i = 1; i + 1 < ids.size(); ++i)
      tris.push_back({0u, static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i + 1)});
  }
  for (const auto& t : tris) s.add_triangle(ids[t[0]], ids[t[1]], ids[t[2]]);
  return ok;
}

}  // namespace hexmesh
