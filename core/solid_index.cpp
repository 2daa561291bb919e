// SolidIndex: see core/solid_index.h.
//
// Acceleration structures:
//   - a 2D uniform grid over xy of the triangles whose xy projection has nonzero area, each
//     listed in every cell its projected bounding box overlaps (Contains);
//   - a bounding volume hierarchy over the triangles (Closest), searched nearer child first;
//   - per axis plane x[axis] = c asked for, the cut of the surface with it (segments) and a
//     2D grid over them, searched ring by ring around the query's cell until the best distance
//     is no larger than the distance to the unvisited cells; built on first use and cached
//     under a mutex (ClosestInPlane, ClosestOnLine).
// Cell indices come from one monotone function of the coordinate (clamped floor of
// (x - origin) * inverse cell size), so a point inside a closed bounding box always maps to a
// cell the box was listed in: the grids never miss a candidate through rounding.
#include "core/solid_index.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <utility>

#include "core/closest_on_segment.h"
#include "core/exact_predicates.h"

namespace hexmesh {

// Closest point of triangle abc to p (Voronoi regions of the vertices, edges and face).
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

namespace {


using detail::Orient2d;
using detail::Orient3d;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Squared distance from p to the box [lo, hi] (per axis; 0 inside).
template <int D>
double BoxDist2(const Eigen::Matrix<double, D, 1>& p, const Eigen::Matrix<double, D, 1>& lo,
                const Eigen::Matrix<double, D, 1>& hi) {
  double s = 0;
  for (int i = 0; i < D; ++i) {
    const double d = p[i] < lo[i] ? lo[i] - p[i] : (p[i] > hi[i] ? p[i] - hi[i] : 0.0);
    s += d * d;
  }
  return s;
}

// A uniform grid in D dimensions with items listed per cell (CSR).
template <int D>
struct Grid {
  using Vec = Eigen::Matrix<double, D, 1>;
  Vec lo = Vec::Zero(), hi = Vec::Zero();  // the bounds the cells cover
  double h = 1.0, inv = 1.0;               // cell size and its inverse
  std::array<int, D> n{};
  std::vector<std::uint32_t> start;  // per cell, offsets into items (size cells + 1)
  std::vector<std::uint32_t> items;

  int Cell(double x, int axis) const {
    const double f = std::floor((x - lo[axis]) * inv);
    if (!(f > 0)) return 0;  // also NaN
    if (f >= n[axis] - 1) return n[axis] - 1;
    return static_cast<int>(f);
  }
  std::size_t Index(const std::array<int, D>& c) const {
    std::size_t i = 0;
    for (int k = D - 1; k >= 0; --k) i = i * static_cast<std::size_t>(n[k]) + static_cast<std::size_t>(c[k]);
    return i;
  }
  std::size_t cells() const {
    std::size_t s = 1;
    for (int k = 0; k < D; ++k) s *= static_cast<std::size_t>(n[k]);
    return s;
  }
  // Chooses the cell size for `count` items spread over [lo, hi] with about `per_cell` cells
  // per item overall (capped so the grid stays O(count)).
  void Size(const Vec& lo_, const Vec& hi_, std::size_t count, double cells_per_item) {
    lo = lo_;
    hi = hi_;
    const Vec ext = hi - lo;
    const double maxe = std::max(ext.maxCoeff(), 1e-300);
    double vol = 1;
    for (int k = 0; k < D; ++k) vol *= std::max(ext[k], 1e-3 * maxe);
    const double target = std::max(1.0, cells_per_item * static_cast<double>(count));
    h = std::pow(vol / target, 1.0 / D);
    if (!(h > 0) || !std::isfinite(h)) h = maxe;
    // Cap each axis at 1024 cells (and keep the total below ~ target * 4 + 64).
    h = std::max(h, maxe / 1024.0);
    for (;;) {
      double total = 1;
      for (int k = 0; k < D; ++k) total *= std::max(1.0, std::ceil(ext[k] / h));
      if (total <= 4 * target + 64) break;
      h *= 1.25;
    }
    inv = 1.0 / h;
    for (int k = 0; k < D; ++k) n[k] = std::max(1, static_cast<int>(std::ceil(ext[k] * inv)));
  }
  // Fills the cells from the items' bounding boxes box(i, blo, bhi), keeping item i in cell c
  // only when keep(i, c) (a conservative overlap test; the box alone when it says true).
  template <class BoxFn, class KeepFn>
  void Fill(std::size_t count, const BoxFn& box, const KeepFn& keep) {
    std::vector<std::array<int, 2 * D>> ranges(count);
    start.assign(cells() + 1, 0);
    for (std::size_t i = 0; i < count; ++i) {
      Vec blo, bhi;
      box(i, blo, bhi);
      for (int k = 0; k < D; ++k) {
        ranges[i][k] = Cell(blo[k], k);
        ranges[i][D + k] = Cell(bhi[k], k);
      }
      ForCells(ranges[i], [&](std::size_t c, const std::array<int, D>& cc) {
        if (keep(i, cc)) ++start[c + 1];
      });
    }
    for (std::size_t c = 0; c < cells(); ++c) start[c + 1] += start[c];
    items.resize(start.back());
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < count; ++i)
      ForCells(ranges[i], [&](std::size_t c, const std::array<int, D>& cc) {
        if (keep(i, cc)) items[fill[c]++] = static_cast<std::uint32_t>(i);
      });
    ComputeEmptyDistance();
  }
  template <class BoxFn>
  void Fill(std::size_t count, const BoxFn& box) {
    Fill(count, box, [](std::size_t, const std::array<int, D>&) { return true; });
  }
  template <class Fn>
  void ForCells(const std::array<int, 2 * D>& r, const Fn& fn) const {
    std::array<int, D> c;
    for (int k = 0; k < D; ++k) c[k] = r[k];
    if (Empty(r)) return;
    for (;;) {
      fn(Index(c), c);
      int k = 0;
      for (; k < D; ++k) {
        if (++c[k] <= r[D + k]) break;
        c[k] = r[k];
      }
      if (k == D) return;
    }
  }
  static bool Empty(const std::array<int, 2 * D>& r) {
    for (int k = 0; k < D; ++k)
      if (r[k] > r[D + k]) return true;
    return false;
  }
  // Per cell, the Chebyshev distance (in cells) to the nearest cell with items: rings closer
  // than that hold nothing, so a search starts there. Multi-source BFS over the neighbours.
  std::vector<std::uint16_t> empty_distance;
  void ComputeEmptyDistance() {
    const std::size_t nc = cells();
    constexpr std::uint16_t kFar = 0xFFFF;
    empty_distance.assign(nc, kFar);
    std::vector<std::size_t> frontier, next;
    for (std::size_t c = 0; c < nc; ++c)
      if (start[c + 1] > start[c]) {
        empty_distance[c] = 0;
        frontier.push_back(c);
      }
    std::uint16_t d = 0;
    while (!frontier.empty() && d < kFar - 1) {
      ++d;
      next.clear();
      for (std::size_t c : frontier) {
        std::array<int, D> cc;
        std::size_t rest = c;
        for (int k = 0; k < D; ++k) {
          cc[k] = static_cast<int>(rest % static_cast<std::size_t>(n[k]));
          rest /= static_cast<std::size_t>(n[k]);
        }
        std::array<int, 2 * D> r;
        for (int k = 0; k < D; ++k) {
          r[k] = std::max(0, cc[k] - 1);
          r[D + k] = std::min(n[k] - 1, cc[k] + 1);
        }
        ForCells(r, [&](std::size_t nb, const std::array<int, D>&) {
          if (empty_distance[nb] == kFar) {
            empty_distance[nb] = d;
            next.push_back(nb);
          }
        });
      }
      frontier.swap(next);
    }
  }
  // Ring search: visits the cells at Chebyshev distance r0, r0 + 1, ... from p's (clamped)
  // cell (r0: the distance to the nearest cell with items), calling visit(item) for each listed
  // item; stops when best2() <= the squared distance from p to every unvisited cell, or when
  // all cells were visited.
  template <class Visit, class Best>
  void Search(const Vec& p, const Visit& visit, const Best& best2) const {
    std::array<int, D> c0;
    for (int k = 0; k < D; ++k) c0[k] = Cell(p[k], k);
    int max_r = 0;
    for (int k = 0; k < D; ++k) max_r = std::max({max_r, c0[k], n[k] - 1 - c0[k]});
    const int r0 = empty_distance.empty() ? 0 : empty_distance[Index(c0)];
    for (int r = r0; r <= max_r; ++r) {
      const auto visit_cell = [&](std::size_t ci, const std::array<int, D>& cc) {
        if (start[ci] == start[ci + 1]) return;
        Vec clo, chi;
        for (int k = 0; k < D; ++k) {
          clo[k] = lo[k] + cc[k] * h;
          chi[k] = clo[k] + h;
        }
        // A cell no nearer than the best so far holds nothing better (with a margin for the
        // rounding of the cell's corners).
        if (BoxDist2<D>(p, clo, chi) * (1 - 1e-9) > best2()) return;
        for (std::uint32_t j = start[ci]; j < start[ci + 1]; ++j) visit(items[j]);
      };
      if (r == 0) {
        visit_cell(Index(c0), c0);
      } else {
        // The shell, once each: for the fixed axis k at c0[k] -/+ r, the axes before k over
        // the open range, the axes after it over the closed one.
        for (int k = 0; k < D; ++k)
          for (int side : {-1, 1}) {
            const int ck = c0[k] + side * r;
            if (ck < 0 || ck >= n[k]) continue;
            std::array<int, 2 * D> face;
            for (int j = 0; j < D; ++j) {
              const int ext = j < k ? r - 1 : r;
              face[j] = std::max(0, c0[j] - ext);
              face[D + j] = std::min(n[j] - 1, c0[j] + ext);
            }
            face[k] = face[D + k] = ck;
            ForCells(face, visit_cell);
          }
      }
      std::array<int, 2 * D> range;
      for (int k = 0; k < D; ++k) {
        range[k] = std::max(0, c0[k] - r);
        range[D + k] = std::min(n[k] - 1, c0[k] + r);
      }
      // Lower bound on the distance to the unvisited cells: the slabs beyond each side of the
      // visited block that is not at the grid's edge.
      double lb2 = kInf;
      for (int k = 0; k < D; ++k) {
        if (range[k] > 0) {
          Vec shi = hi;
          shi[k] = lo[k] + range[k] * h;
          lb2 = std::min(lb2, BoxDist2<D>(p, lo, shi));
        }
        if (range[D + k] < n[k] - 1) {
          Vec slo = lo;
          slo[k] = lo[k] + (range[D + k] + 1) * h;
          lb2 = std::min(lb2, BoxDist2<D>(p, slo, hi));
        }
      }
      if (lb2 == kInf || best2() <= lb2) return;
    }
  }
};

// A bounding volume hierarchy over the triangles for Closest: median splits on the longest
// axis of the centroids' box, leaves of at most 4 triangles; queries descend nearer child
// first and prune boxes no nearer than the best so far.
struct Bvh {
  struct Node {
    Eigen::Vector3d lo, hi;
    std::uint32_t first = 0, count = 0;  // leaf: items[first, first + count)
    std::uint32_t left = 0, right = 0;   // inner (count == 0): child nodes
  };
  std::vector<Node> nodes;
  std::vector<std::uint32_t> items;

  void Build(const std::vector<Eigen::Vector3d>& tlo, const std::vector<Eigen::Vector3d>& thi) {
    const std::size_t n = tlo.size();
    items.resize(n);
    for (std::size_t i = 0; i < n; ++i) items[i] = static_cast<std::uint32_t>(i);
    nodes.clear();
    if (n == 0) return;
    nodes.reserve(2 * n / 4 + 2);
    struct Task {
      std::uint32_t node, first, count;
    };
    std::vector<Task> stack;
    nodes.emplace_back();
    stack.push_back({0, 0, static_cast<std::uint32_t>(n)});
    while (!stack.empty()) {
      const Task t = stack.back();
      stack.pop_back();
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
      Eigen::Vector3d clo = lo, chi = hi;
      for (std::uint32_t i = t.first; i < t.first + t.count; ++i) {
        lo = lo.cwiseMin(tlo[items[i]]);
        hi = hi.cwiseMax(thi[items[i]]);
        const Eigen::Vector3d c = 0.5 * (tlo[items[i]] + thi[items[i]]);
        clo = clo.cwiseMin(c);
        chi = chi.cwiseMax(c);
      }
      nodes[t.node].lo = lo;
      nodes[t.node].hi = hi;
      if (t.count <= 4) {
        nodes[t.node].first = t.first;
        nodes[t.node].count = t.count;
        continue;
      }
      int axis = 0;
      (chi - clo).maxCoeff(&axis);
      const std::uint32_t half = t.count / 2;
      std::nth_element(items.begin() + t.first, items.begin() + t.first + half, items.begin() + t.first + t.count,
                       [&](std::uint32_t a, std::uint32_t b) {
                         return tlo[a][axis] + thi[a][axis] < tlo[b][axis] + thi[b][axis];
                       });
      const auto left = static_cast<std::uint32_t>(nodes.size());
      nodes.emplace_back();
      nodes.emplace_back();
      nodes[t.node].left = left;
      nodes[t.node].right = left + 1;
      stack.push_back({left, t.first, half});
      stack.push_back({left + 1, t.first + half, t.count - half});
    }
  }
  // visit(item) for the items of every leaf whose box is nearer than best2().
  template <class Visit, class Best>
  void Search(const Eigen::Vector3d& p, const Visit& visit, const Best& best2) const {
    if (nodes.empty()) return;
    std::uint32_t stack[128];  // median splits: depth <= log2(n), one pending sibling per level
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& nd = nodes[stack[--top]];
      if (BoxDist2<3>(p, nd.lo, nd.hi) >= best2()) continue;
      if (nd.count > 0) {
        for (std::uint32_t i = nd.first; i < nd.first + nd.count; ++i) visit(items[i]);
        continue;
      }
      const double dl = BoxDist2<3>(p, nodes[nd.left].lo, nodes[nd.left].hi);
      const double dr = BoxDist2<3>(p, nodes[nd.right].lo, nodes[nd.right].hi);
      // Push the farther child first so the nearer one is searched first.
      if (dl < dr) {
        stack[top++] = nd.right;
        stack[top++] = nd.left;
      } else {
        stack[top++] = nd.left;
        stack[top++] = nd.right;
      }
    }
  }
};

// One triangle for the inside test: its vertices, the sign of its xy projection's
// orientation (never 0: zero-area projections are left out) and its top z.
struct RayTriangle {
  double a[3], b[3], c[3];
  double max_z;
  int orient;
};

// Sign of orient2d(a, b, p + delta) for delta = (e^2, e^3), e -> 0 (a != b in xy).
inline int PerturbedOrient(const double* a, const double* b, const double* p) {
  const int s = Orient2d(a, b, p);
  if (s != 0) return s;
  // orient2d(a, b, p + d) = orient2d(a, b, p) + d.x (a.y - b.y) + d.y (b.x - a.x)
  if (b[1] != a[1]) return a[1] > b[1] ? 1 : -1;
  return b[0] > a[0] ? 1 : -1;
}

struct Segment {
  Eigen::Vector3d a, b;
  std::uint32_t triangle;
};

// The cut of the surface with one axis plane.
struct Cut {
  std::vector<Segment> segments;
  Grid<2> grid;  // over (x[(axis+1)%3], x[(axis+2)%3])
};

}  // namespace

struct SolidIndex::Impl {
  TriangleSurface surface;
  Box bounds;
  double volume = 0.0, area = 0.0;
  std::vector<Eigen::Vector3d> v;                 // vertex positions
  std::vector<std::array<std::uint32_t, 3>> tri;  // vertex ids
  std::vector<Eigen::Vector3d> normal;            // unit outward (zero for a zero-area triangle)
  std::vector<double> tri_area;
  std::vector<RayTriangle> ray;  // the triangles with a nonzero xy projection
  Grid<2> ray_grid;
  Bvh bvh;                                    // over pieces of the triangles
  std::vector<std::uint32_t> piece_triangle;  // the triangle of each piece

  mutable std::mutex cut_mutex;
  mutable std::map<std::pair<int, double>, std::shared_ptr<const Cut>> cuts;

  Eigen::Vector3d V(std::uint32_t t, int k) const { return v[tri[t][k]]; }
  std::shared_ptr<const Cut> GetCut(int axis, double c) const;
  SurfacePoint Make(std::uint32_t t, const Eigen::Vector3d& q, const Eigen::Vector3d& p) const {
    SurfacePoint s;
    s.point = q;
    s.normal = normal[t];
    s.distance = (q - p).norm();
    s.triangle = t;
    return s;
  }
};

SolidIndex::SolidIndex(TriangleSurface surface) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.surface = std::move(surface);
  const TriangleSurface& s = m.surface;
  const std::size_t nv = s.vertex_count(), nt = s.triangle_count();
  m.v.resize(nv);
  for (std::size_t i = 0; i < nv; ++i) m.v[i] = s.vertex(i);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  for (const auto& p : m.v) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (nv == 0) lo = hi = Eigen::Vector3d::Zero();
  m.bounds.min = lo;
  m.bounds.max = hi;
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  m.tri.resize(nt);
  m.normal.resize(nt);
  m.tri_area.resize(nt);
  double vol6 = 0;
  for (std::size_t t = 0; t < nt; ++t) {
    m.tri[t] = {s.triangles[3 * t], s.triangles[3 * t + 1], s.triangles[3 * t + 2]};
    const Eigen::Vector3d a = m.V(t, 0), b = m.V(t, 1), c = m.V(t, 2);
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    m.tri_area[t] = 0.5 * len;
    m.area += 0.5 * len;
    m.normal[t] = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
    vol6 += (a - centre).dot((b - centre).cross(c - centre));
    const int o = Orient2d(a.data(), b.data(), c.data());
    if (o != 0) {
      RayTriangle r;
      for (int k = 0; k < 3; ++k) {
        r.a[k] = a[k];
        r.b[k] = b[k];
        r.c[k] = c[k];
      }
      r.max_z = std::max({a.z(), b.z(), c.z()});
      r.orient = o;
      m.ray.push_back(r);
    }
  }
  m.volume = vol6 / 6.0;

  m.ray_grid.Size(lo.head<2>(), hi.head<2>(), m.ray.size(), 1.0);
  m.ray_grid.Fill(m.ray.size(), [&](std::size_t i, Eigen::Vector2d& blo, Eigen::Vector2d& bhi) {
    const RayTriangle& r = m.ray[i];
    blo = Eigen::Vector2d(std::min({r.a[0], r.b[0], r.c[0]}), std::min({r.a[1], r.b[1], r.c[1]}));
    bhi = Eigen::Vector2d(std::max({r.a[0], r.b[0], r.c[0]}), std::max({r.a[1], r.b[1], r.c[1]}));
  });
  // The hierarchy's items are pieces of triangles: a long triangle (the slivers of a
  // tessellated cylinder's wall) is cut into slabs across its longest edge, each with the
  // bounding box of its part, so a query near it meets a few small boxes instead of one box
  // that spans the whole sliver's diagonal. Pieces name their triangle (m.piece_triangle).
  std::vector<Eigen::Vector3d> tlo, thi;
  {
    std::vector<double> edges;
    edges.reserve(nt);
    for (std::size_t t = 0; t < nt; ++t)
      edges.push_back(std::max({(m.V(t, 1) - m.V(t, 0)).norm(), (m.V(t, 2) - m.V(t, 1)).norm(),
                                (m.V(t, 0) - m.V(t, 2)).norm()}));
    const double diag = (hi - lo).norm();
    // Pieces of about the size of a well-shaped triangle of the same mean area, at most ~8
    // pieces per triangle overall.
    double size = std::max(2.0 * std::sqrt(m.area / std::max<std::size_t>(nt, 1)), 1e-6 * diag);
    for (;;) {
      double pieces = 0;
      for (double e : edges) pieces += std::min(64.0, std::ceil(e / size));
      if (pieces <= 8.0 * static_cast<double>(nt) + 64 || !(size < diag)) break;
      size *= 1.5;
    }
    const double pad = 1e-12 * diag;
    for (std::size_t t = 0; t < nt; ++t) {
      const Eigen::Vector3d q[3] = {m.V(t, 0), m.V(t, 1), m.V(t, 2)};
      const int k = std::max(1, static_cast<int>(std::min(64.0, std::ceil(edges[t] / size))));
      if (k == 1 || !(edges[t] > 0)) {
        tlo.push_back(q[0].cwiseMin(q[1]).cwiseMin(q[2]));
        thi.push_back(q[0].cwiseMax(q[1]).cwiseMax(q[2]));
        m.piece_triangle.push_back(static_cast<std::uint32_t>(t));
        continue;
      }
      int e0 = 0;  // the longest edge q[e0] -> q[e0 + 1]
      for (int e = 1; e < 3; ++e)
        if ((q[(e + 1) % 3] - q[e]).norm() > (q[(e0 + 1) % 3] - q[e0]).norm()) e0 = e;
      const Eigen::Vector3d d = (q[(e0 + 1) % 3] - q[e0]).normalized();
      const double s0 = std::min({d.dot(q[0]), d.dot(q[1]), d.dot(q[2])});
      const double s1 = std::max({d.dot(q[0]), d.dot(q[1]), d.dot(q[2])});
      for (int i = 0; i < k; ++i) {
        const double a0 = i == 0 ? -kInf : s0 + (s1 - s0) * i / k;
        const double a1 = i == k - 1 ? kInf : s0 + (s1 - s0) * (i + 1) / k;
        // The triangle clipped to a0 <= d.x <= a1 (Sutherland-Hodgman on two planes).
        std::vector<Eigen::Vector3d> poly(q, q + 3), next;
        for (int side = 0; side < 2; ++side) {
          const double lim = side == 0 ? a0 : a1;
          const auto keep = [&](const Eigen::Vector3d& x) { return side == 0 ? d.dot(x) >= lim : d.dot(x) <= lim; };
          next.clear();
          for (std::size_t j = 0; j < poly.size(); ++j) {
            const Eigen::Vector3d& x = poly[j];
            const Eigen::Vector3d& y = poly[(j + 1) % poly.size()];
            if (keep(x)) next.push_back(x);
            if (keep(x) != keep(y)) {
              const double tx = d.dot(x), ty = d.dot(y);
              next.push_back(x + (y - x) * ((lim - tx) / (ty - tx)));
            }
          }
          poly.swap(next);
        }
        if (poly.empty()) continue;
        Eigen::Vector3d plo = poly[0], phi = poly[0];
        for (const auto& x : poly) {
          plo = plo.cwiseMin(x);
          phi = phi.cwiseMax(x);
        }
        // Never beyond the triangle's own box; padded against the rounding of the clipping.
        const Eigen::Vector3d blo = q[0].cwiseMin(q[1]).cwiseMin(q[2]), bhi = q[0].cwiseMax(q[1]).cwiseMax(q[2]);
        tlo.push_back((plo - Eigen::Vector3d::Constant(pad)).cwiseMax(blo));
        thi.push_back((phi + Eigen::Vector3d::Constant(pad)).cwiseMin(bhi));
        m.piece_triangle.push_back(static_cast<std::uint32_t>(t));
      }
    }
  }
  m.bvh.Build(tlo, thi);
}

SolidIndex::~SolidIndex() = default;

const TriangleSurface& SolidIndex::surface() const { return impl_->surface; }
const Box& SolidIndex::bounds() const { return impl_->bounds; }
double SolidIndex::volume() const { return impl_->volume; }
double SolidIndex::area() const { return impl_->area; }

bool SolidIndex::Contains(const Eigen::Vector3d& p) const {
  const Impl& m = *impl_;
  if (m.ray.empty()) return false;
  // p + delta (delta = (e^2, e^3, e)) lies in a triangle's closed xy box only if p does.
  if (!(p.x() >= m.bounds.min.x() && p.x() <= m.bounds.max.x() && p.y() >= m.bounds.min.y() &&
        p.y() <= m.bounds.max.y()))
    return false;
  const Grid<2>& g = m.ray_grid;
  const std::size_t cell = g.Index({g.Cell(p.x(), 0), g.Cell(p.y(), 1)});
  const double* q = p.data();
  bool inside = false;
  for (std::uint32_t j = g.start[cell]; j < g.start[cell + 1]; ++j) {
    const RayTriangle& r = m.ray[g.items[j]];
    if (r.max_z <= p.z()) continue;  // at or below p: the hit (if any) is not above p + delta
    if (PerturbedOrient(r.a, r.b, q) != r.orient) continue;
    if (PerturbedOrient(r.b, r.c, q) != r.orient) continue;
    if (PerturbedOrient(r.c, r.a, q) != r.orient) continue;
    // The vertical line through p + delta crosses the triangle; the hit counts when it is
    // above p + delta. Orient3d > 0: p below the plane of a, b, c seen counter-clockwise,
    // i.e. below it when the projection is counter-clockwise. 0 (p on the plane): the
    // perturbation e in z dominates, p + delta is above the plane: no crossing.
    const int o3 = Orient3d(r.a, r.b, r.c, q);
    if (o3 * r.orient > 0) inside = !inside;
  }
  return inside;
}

SurfacePoint SolidIndex::Closest(const Eigen::Vector3d& p) const {
  const Impl& m = *impl_;
  SurfacePoint best;
  double best2 = kInf;
  if (m.tri.empty()) return best;
  std::uint32_t best_t = 0;
  Eigen::Vector3d best_q = Eigen::Vector3d::Zero();
  m.bvh.Search(
      p,
      [&](std::uint32_t piece) {
        const std::uint32_t t = m.piece_triangle[piece];
        if (t == best_t && best2 < kInf) return;  // another piece of the best triangle
        const Eigen::Vector3d a = m.V(t, 0), b = m.V(t, 1), c = m.V(t, 2);
        if (BoxDist2<3>(p, a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c)) >= best2) return;
        const Eigen::Vector3d q = ClosestPointOnTriangle(p, a, b, c);
        const double d2 = (q - p).squaredNorm();
        if (d2 < best2 || (d2 == best2 && t < best_t)) {
          best2 = d2;
          best_t = t;
          best_q = q;
        }
      },
      [&] { return best2; });
  return m.Make(best_t, best_q, p);
}

std::shared_ptr<const Cut> SolidIndex::Impl::GetCut(int axis, double c) const {
  const std::pair<int, double> key(axis, c);
  {
    std::lock_guard<std::mutex> lock(cut_mutex);
    auto it = cuts.find(key);
    if (it != cuts.end()) return it->second;
  }
  auto cut = std::make_shared<Cut>();
  const int u = (axis + 1) % 3, w = (axis + 2) % 3;
  // The crossing point of edge (a, b) (on opposite sides) with the plane, computed from the
  // end with the lower coordinate so both triangles of the edge get the same point.
  const auto cross = [&](Eigen::Vector3d a, Eigen::Vector3d b) {
    if (a[axis] > b[axis]) std::swap(a, b);
    const double t = (c - a[axis]) / (b[axis] - a[axis]);
    Eigen::Vector3d q = a + t * (b - a);
    q[axis] = c;
    return q;
  };
  const std::size_t nt = tri.size();
  for (std::size_t t = 0; t < nt; ++t) {
    const Eigen::Vector3d p[3] = {V(t, 0), V(t, 1), V(t, 2)};
    int s[3];
    int zeros = 0, pos = 0, neg = 0;
    for (int k = 0; k < 3; ++k) {
      s[k] = p[k][axis] > c ? 1 : (p[k][axis] < c ? -1 : 0);
      zeros += s[k] == 0;
      pos += s[k] > 0;
      neg += s[k] < 0;
    }
    if (zeros == 3 || (zeros == 0 && (pos == 0 || neg == 0))) continue;
    const auto id = static_cast<std::uint32_t>(t);
    if (zeros == 2) {
      const int k = s[0] != 0 ? 0 : (s[1] != 0 ? 1 : 2);  // the vertex off the plane
      cut->segments.push_back({p[(k + 1) % 3], p[(k + 2) % 3], id});
    } else if (zeros == 1) {
      const int k = s[0] == 0 ? 0 : (s[1] == 0 ? 1 : 2);
      const int i = (k + 1) % 3, j = (k + 2) % 3;
      if (s[i] == s[j]) {
        cut->segments.push_back({p[k], p[k], id});
      } else {
        cut->segments.push_back({p[k], cross(p[i], p[j]), id});
      }
    } else {
      // One vertex alone on its side: the two edges from it cross.
      const int k = pos == 1 ? (s[0] > 0 ? 0 : (s[1] > 0 ? 1 : 2)) : (s[0] < 0 ? 0 : (s[1] < 0 ? 1 : 2));
      cut->segments.push_back({cross(p[k], p[(k + 1) % 3]), cross(p[k], p[(k + 2) % 3]), id});
    }
  }
  if (!cut->segments.empty()) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(kInf), hi = Eigen::Vector2d::Constant(-kInf);
    for (const auto& sg : cut->segments)
      for (const Eigen::Vector3d* q : {&sg.a, &sg.b}) {
        const Eigen::Vector2d q2((*q)[u], (*q)[w]);
        lo = lo.cwiseMin(q2);
        hi = hi.cwiseMax(q2);
      }
    // Segments lie along a curve: ~ 4 cells per segment over the box keeps a few per cell.
    cut->grid.Size(lo, hi, cut->segments.size(), 4.0);
    cut->grid.Fill(cut->segments.size(), [&](std::size_t i, Eigen::Vector2d& blo, Eigen::Vector2d& bhi) {
      const Segment& sg = cut->segments[i];
      blo = Eigen::Vector2d(std::min(sg.a[u], sg.b[u]), std::min(sg.a[w], sg.b[w]));
      bhi = Eigen::Vector2d(std::max(sg.a[u], sg.b[u]), std::max(sg.a[w], sg.b[w]));
    });
  }
  std::lock_guard<std::mutex> lock(cut_mutex);
  if (cuts.size() >= 4096) cuts.clear();  // callers ask for a few planes; bound the memory anyway
  auto [it, inserted] = cuts.emplace(key, std::move(cut));
  (void)inserted;
  return it->second;
}

std::optional<SurfacePoint> SolidIndex::ClosestInPlane(const Eigen::Vector3d& p, int axis, double c) const {
  if (axis < 0 || axis > 2 || !std::isfinite(c)) return std::nullopt;
  const Impl& m = *impl_;
  const auto cut = m.GetCut(axis, c);
  if (cut->segments.empty()) return std::nullopt;
  const int u = (axis + 1) % 3, w = (axis + 2) % 3;
  double best2 = kInf;
  std::uint32_t best_i = 0;
  Eigen::Vector3d best_q = Eigen::Vector3d::Zero();
  Eigen::Vector3d pp = p;  // p projected onto the plane: same closest point, planar distances
  pp[axis] = c;
  cut->grid.Search(
      Eigen::Vector2d(p[u], p[w]),
      [&](std::uint32_t i) {
        const Segment& sg = cut->segments[i];
        Eigen::Vector3d q = ClosestOnSegment(pp, sg.a, sg.b);
        q[axis] = c;
        const double d2 = (q - pp).squaredNorm();
        if (d2 < best2 || (d2 == best2 && i < best_i)) {
          best2 = d2;
          best_i = i;
          best_q = q;
        }
      },
      [&] { return best2; });
  return m.Make(cut->segments[best_i].triangle, best_q, p);
}

std::optional<SurfacePoint> SolidIndex::ClosestOnLine(const Eigen::Vector3d& p, int axis0, double c0, int axis1,
                                                      double c1) const {
  if (axis0 < 0 || axis0 > 2 || axis1 < 0 || axis1 > 2 || axis0 == axis1) return std::nullopt;
  if (!std::isfinite(c0) || !std::isfinite(c1)) return std::nullopt;
  const Impl& m = *impl_;
  double best2 = kInf;
  std::uint32_t best_t = 0;
  Eigen::Vector3d best_q = Eigen::Vector3d::Zero();
  // The line meets a triangle not lying in plane 0 where the triangle's cut with plane 0
  // meets it, and a triangle lying in plane 0 (so not in plane 1) where its cut with plane 1
  // does: the two cuts together give every point.
  for (int pass = 0; pass < 2; ++pass) {
    const int pa = pass == 0 ? axis0 : axis1, pb = pass == 0 ? axis1 : axis0;  // plane axis, line axis in it
    const double ca = pass == 0 ? c0 : c1, cb = pass == 0 ? c1 : c0;
    const auto cut = m.GetCut(pa, ca);
    if (cut->segments.empty()) continue;
    const int u = (pa + 1) % 3;
    const int gk = pb == u ? 0 : 1;  // the grid axis of pb
    const Grid<2>& g = cut->grid;
    if (cb < g.lo[gk] || cb > g.hi[gk]) continue;
    const int col = g.Cell(cb, gk);
    const auto consider = [&](std::uint32_t i) {
      const Segment& sg = cut->segments[i];
      const double a = sg.a[pb], b = sg.b[pb];
      Eigen::Vector3d q;
      if (a == cb && b == cb) {
        q = ClosestOnSegment(p, sg.a, sg.b);
      } else if (a == cb) {
        q = sg.a;
      } else if (b == cb) {
        q = sg.b;
      } else if ((a < cb) != (b < cb)) {
        const bool swap = a > b;  // from the lower end, like the cut's crossing points
        const Eigen::Vector3d& s0 = swap ? sg.b : sg.a;
        const Eigen::Vector3d& s1 = swap ? sg.a : sg.b;
        const double t = (cb - s0[pb]) / (s1[pb] - s0[pb]);
        q = s0 + t * (s1 - s0);
      } else {
        return;
      }
      q[pa] = ca;
      q[pb] = cb;
      const double d2 = (q - p).squaredNorm();
      if (d2 < best2 || (d2 == best2 && sg.triangle < best_t)) {
        best2 = d2;
        best_t = sg.triangle;
        best_q = q;
      }
    };
    const int other = 1 - gk;
    std::array<int, 2> cc;
    cc[gk] = col;
    for (int r = 0; r < g.n[other]; ++r) {
      cc[other] = r;
      const std::size_t ci = g.Index(cc);
      for (std::uint32_t j = g.start[ci]; j < g.start[ci + 1]; ++j) consider(g.items[j]);
    }
  }
  if (best2 == kInf) return std::nullopt;
  return m.Make(best_t, best_q, p);
}

std::vector<AxisFacePlane> SolidIndex::AxisFacePlanes(double tolerance_deg, double min_area_fraction) const {
  const Impl& m = *impl_;
  std::vector<AxisFacePlane> out;
  if (m.tri.empty()) return out;
  const double cos_tol = std::cos(std::clamp(tolerance_deg, 0.0, 90.0) * 3.14159265358979323846 / 180.0);
  const double diag = (m.bounds.max - m.bounds.min).norm();
  const double near = 1e-9 * diag;
  struct Item {
    double coordinate;
    double area;
    bool exact;
  };
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<Item> items;
    for (std::size_t t = 0; t < m.tri.size(); ++t) {
      const double a = m.V(t, 0)[axis], b = m.V(t, 1)[axis], c = m.V(t, 2)[axis];
      if (a == b && b == c) {
        if (m.tri_area[t] > 0) items.push_back({a, m.tri_area[t], true});
        continue;
      }
      if (!(std::fabs(m.normal[t][axis]) >= cos_tol)) continue;
      if (std::max({a, b, c}) - std::min({a, b, c}) > near) continue;  // not on one plane
      items.push_back({(a + b + c) / 3.0, m.tri_area[t], false});
    }
    std::sort(items.begin(), items.end(), [](const Item& x, const Item& y) { return x.coordinate < y.coordinate; });
    for (std::size_t i = 0; i < items.size();) {
      std::size_t j = i + 1;
      while (j < items.size() && items[j].coordinate - items[j - 1].coordinate <= near) ++j;
      AxisFacePlane f;
      f.axis = axis;
      bool exact = true;
      double weighted = 0;
      for (std::size_t k = i; k < j; ++k) {
        exact = exact && items[k].exact && items[k].coordinate == items[i].coordinate;
        f.area += items[k].area;
        weighted += items[k].area * items[k].coordinate;
      }
      f.exact = exact;
      f.coordinate = exact ? items[i].coordinate : weighted / f.area;
      if (f.area >= min_area_fraction * m.area) out.push_back(f);
      i = j;
    }
  }
  return out;
}

}  // namespace hexmesh
