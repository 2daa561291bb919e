// CheckSurface: see core/check_surface.h. Exact predicates in core/exact_predicates.h.
#include "core/check_surface.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "core/exact_predicates.h"
#include "core/format.h"

namespace hexmesh {
namespace {

using detail::Num;
using detail::Orient2d;
using detail::SegmentsMeet2d;
using detail::Orient3d;

constexpr std::string_view kStage = "check_surface";

std::string Pos(const double* p) { return "(" + Num(p[0]) + ", " + Num(p[1]) + ", " + Num(p[2]) + ")"; }

std::string Prefix(const TriangleSurface& s) { return s.name.empty() ? "surface: " : "surface '" + s.name + "': "; }

// ---- exact geometric tests ---------------------------------------------------------------

// 2D coordinates of a point after dropping axis `drop`.
struct P2 {
  double c[2];
};
P2 Project(const double* p, int drop) {
  if (drop == 0) return {{p[1], p[2]}};
  if (drop == 1) return {{p[2], p[0]}};
  return {{p[0], p[1]}};
}

// An axis to drop so that the triangle stays non-degenerate in 2D (exists for a
// non-degenerate triangle).
int DropAxis(const double* a, const double* b, const double* c) {
  for (int drop : {2, 0, 1}) {
    P2 pa = Project(a, drop), pb = Project(b, drop), pc = Project(c, drop);
    if (Orient2d(pa.c, pb.c, pc.c) != 0) return drop;
  }
  return 2;
}

bool SegmentsMeet2(const P2& p, const P2& q, const P2& a, const P2& b) {  // closed segments
  return SegmentsMeet2d(p.c, q.c, a.c, b.c);
}

bool InTriangle2(const P2& p, const P2& a, const P2& b, const P2& c) {  // abc counterclockwise
  return Orient2d(a.c, b.c, p.c) >= 0 && Orient2d(b.c, c.c, p.c) >= 0 && Orient2d(c.c, a.c, p.c) >= 0;
}

// Closed segment pq against the closed triangle abc, all in one plane.
bool SegmentMeetsTriangleCoplanar(const double* p, const double* q, const double* a, const double* b,
                                  const double* c) {
  const int drop = DropAxis(a, b, c);
  P2 pa = Project(a, drop), pb = Project(b, drop), pc = Project(c, drop);
  if (Orient2d(pa.c, pb.c, pc.c) < 0) std::swap(pb, pc);
  const P2 pp = Project(p, drop), pq = Project(q, drop);
  if (InTriangle2(pp, pa, pb, pc) || InTriangle2(pq, pa, pb, pc)) return true;
  return SegmentsMeet2(pp, pq, pa, pb) || SegmentsMeet2(pp, pq, pb, pc) || SegmentsMeet2(pp, pq, pc, pa);
}

// Closed segment pq against the closed (non-degenerate) triangle abc.
bool SegmentMeetsTriangle(const double* p, const double* q, const double* a, const double* b,
                          const double* c) {
  const int sp = Orient3d(a, b, c, p), sq = Orient3d(a, b, c, q);
  if (sp == 0 && sq == 0) return SegmentMeetsTriangleCoplanar(p, q, a, b, c);
  if (sp * sq > 0) return false;
  const int s1 = Orient3d(p, q, a, b), s2 = Orient3d(p, q, b, c), s3 = Orient3d(p, q, c, a);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

// Two closed triangles meet iff an edge of one meets the other (in the non-coplanar case
// the intersection is a segment whose ends lie on edges; in the coplanar case the
// boundaries cross or one triangle contains the other).
bool AllSameStrictSide(int a, int b, int c) { return (a > 0 && b > 0 && c > 0) || (a < 0 && b < 0 && c < 0); }

bool TrianglesMeet(const double* const t[3], const double* const u[3]) {
  // Quick exits: one triangle strictly on one side of the other's plane.
  const int su[3] = {Orient3d(t[0], t[1], t[2], u[0]), Orient3d(t[0], t[1], t[2], u[1]),
                     Orient3d(t[0], t[1], t[2], u[2])};
  if (AllSameStrictSide(su[0], su[1], su[2])) return false;
  if (su[0] == 0 && su[1] == 0 && su[2] == 0) {  // coplanar: in 2D
    const int drop = DropAxis(t[0], t[1], t[2]);
    P2 a[3], b[3];
    for (int k = 0; k < 3; ++k) a[k] = Project(t[k], drop), b[k] = Project(u[k], drop);
    if (Orient2d(a[0].c, a[1].c, a[2].c) < 0) std::swap(a[1], a[2]);
    if (Orient2d(b[0].c, b[1].c, b[2].c) < 0) std::swap(b[1], b[2]);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (SegmentsMeet2(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3])) return true;
    return InTriangle2(a[0], b[0], b[1], b[2]) || InTriangle2(b[0], a[0], a[1], a[2]);
  }
  if (AllSameStrictSide(Orient3d(u[0], u[1], u[2], t[0]), Orient3d(u[0], u[1], u[2], t[1]),
                        Orient3d(u[0], u[1], u[2], t[2])))
    return false;
  for (int i = 0; i < 3; ++i) {
    if (SegmentMeetsTriangle(t[i], t[(i + 1) % 3], u[0], u[1], u[2])) return true;
    if (SegmentMeetsTriangle(u[i], u[(i + 1) % 3], t[0], t[1], t[2])) return true;
  }
  return false;
}

bool Collinear(const double* a, const double* b, const double* c) {
  for (int drop = 0; drop < 3; ++drop) {
    P2 pa = Project(a, drop), pb = Project(b, drop), pc = Project(c, drop);
    if (Orient2d(pa.c, pb.c, pc.c) != 0) return false;
  }
  return true;
}

struct Work {
  TriangleSurface& s;
  std::vector<std::size_t> input_index;  // of each kept triangle
  const RunContext& ctx;

  const double* V(std::uint32_t v) const { return &s.vertices[3 * std::size_t{v}]; }
  const std::uint32_t* T(std::size_t t) const { return &s.triangles[3 * t]; }
  std::string TriText(std::size_t t) const {
    const std::uint32_t* v = T(t);
    return "triangle " + std::to_string(input_index[t]) + " " + Pos(V(v[0])) + " " + Pos(V(v[1])) + " " +
           Pos(V(v[2]));
  }
};

// Improper contact between triangles t and u (adjacency by shared vertex indices).
bool BadContact(const Work& w, std::size_t t, std::size_t u) {
  const std::uint32_t* a = w.T(t);
  const std::uint32_t* b = w.T(u);
  int shared = 0, ia = -1, ib = -1, ja = -1, jb = -1;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (a[i] == b[j]) {
        ++shared;
        if (ia < 0) { ia = i; ib = j; } else { ja = i; jb = j; }
      }
  const double* pa[3] = {w.V(a[0]), w.V(a[1]), w.V(a[2])};
  const double* pb[3] = {w.V(b[0]), w.V(b[1]), w.V(b[2])};
  if (shared == 0) return TrianglesMeet(pa, pb);
  if (shared >= 3) return true;
  if (shared == 1) {
    // Only the edges opposite the shared vertex can reach into the other triangle (each
    // tested only if its bounding box reaches the other triangle's).
    const auto boxes_meet = [](const double* p, const double* q, const double* const tri[3]) {
      for (int k = 0; k < 3; ++k) {
        const double lo = std::min(p[k], q[k]), hi = std::max(p[k], q[k]);
        if (hi < std::min({tri[0][k], tri[1][k], tri[2][k]}) || lo > std::max({tri[0][k], tri[1][k], tri[2][k]}))
          return false;
      }
      return true;
    };
    const double* a1 = pa[(ia + 1) % 3];
    const double* a2 = pa[(ia + 2) % 3];
    const double* b1 = pb[(ib + 1) % 3];
    const double* b2 = pb[(ib + 2) % 3];
    return (boxes_meet(a1, a2, pb) && SegmentMeetsTriangle(a1, a2, pb[0], pb[1], pb[2])) ||
           (boxes_meet(b1, b2, pa) && SegmentMeetsTriangle(b1, b2, pa[0], pa[1], pa[2]));
  }
  // shared == 2: an edge. Improper only if coplanar with both apexes on the same side.
  const int ka = 3 - ia - ja, kb = 3 - ib - jb;
  const double* e0 = pa[ia];
  const double* e1 = pa[ja];
  if (Orient3d(e0, e1, pa[ka], pb[kb]) != 0) return false;
  const int drop = DropAxis(e0, e1, pa[ka]);
  const P2 q0 = Project(e0, drop), q1 = Project(e1, drop), qa = Project(pa[ka], drop), qb = Project(pb[kb], drop);
  return Orient2d(q0.c, q1.c, qa.c) * Orient2d(q0.c, q1.c, qb.c) > 0;
}

Status CheckSelfIntersection(Work& w) {
  const std::size_t n = w.s.triangle_count();
  std::vector<Eigen::Vector3d> lo(n), hi(n);
  Eigen::Vector3d gmin = Eigen::Vector3d::Constant(HUGE_VAL), gmax = -gmin;
  double extent_sum = 0;
  for (std::size_t t = 0; t < n; ++t) {
    const std::uint32_t* v = w.T(t);
    lo[t] = hi[t] = w.s.vertex(v[0]);
    for (int k = 1; k < 3; ++k) {
      lo[t] = lo[t].cwiseMin(w.s.vertex(v[k]));
      hi[t] = hi[t].cwiseMax(w.s.vertex(v[k]));
    }
    gmin = gmin.cwiseMin(lo[t]);
    gmax = gmax.cwiseMax(hi[t]);
    extent_sum += (hi[t] - lo[t]).maxCoeff();
  }
  const Eigen::Vector3d size = gmax - gmin;
  double h = std::max(extent_sum / static_cast<double>(n), size.maxCoeff() / 1024.0);
  if (!(h > 0)) return {};
  std::array<std::int64_t, 3> dims{};
  std::vector<std::array<std::int64_t, 3>> clo(n), chi(n);
  const auto cell_of = [&](double x, int a) {
    const double c = std::floor((x - gmin[a]) / h);
    return std::min<std::int64_t>(std::max<std::int64_t>(static_cast<std::int64_t>(c), 0), dims[a] - 1);
  };
  std::uint64_t total = 0;
  for (int attempt = 0;; ++attempt) {
    for (int a = 0; a < 3; ++a) dims[a] = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(size[a] / h)));
    const double cells = static_cast<double>(dims[0]) * static_cast<double>(dims[1]) * static_cast<double>(dims[2]);
    total = 0;
    if (cells <= 8.0 * static_cast<double>(n) + 64) {
      for (std::size_t t = 0; t < n; ++t) {
        std::uint64_t c = 1;
        for (int a = 0; a < 3; ++a) {
          clo[t][a] = cell_of(lo[t][a], a);
          chi[t][a] = cell_of(hi[t][a], a);
          c *= static_cast<std::uint64_t>(chi[t][a] - clo[t][a] + 1);
        }
        total += c;
      }
      if (total <= 32 * std::uint64_t{n} + 1'000'000 || attempt > 60) break;
    }
    h *= 2;
  }
  const auto cell_id = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    return static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x);
  };
  const std::size_t ncells = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]);
  std::vector<std::uint32_t> start(ncells + 1, 0);
  for (std::size_t t = 0; t < n; ++t)
    for (auto z = clo[t][2]; z <= chi[t][2]; ++z)
      for (auto y = clo[t][1]; y <= chi[t][1]; ++y)
        for (auto x = clo[t][0]; x <= chi[t][0]; ++x) ++start[cell_id(x, y, z) + 1];
  for (std::size_t c = 0; c < ncells; ++c) start[c + 1] += start[c];
  std::vector<std::uint32_t> items(start[ncells]);
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t t = 0; t < n; ++t)
      for (auto z = clo[t][2]; z <= chi[t][2]; ++z)
        for (auto y = clo[t][1]; y <= chi[t][1]; ++y)
          for (auto x = clo[t][0]; x <= chi[t][0]; ++x) items[fill[cell_id(x, y, z)]++] = static_cast<std::uint32_t>(t);
  }
  std::size_t checked_cells = 0;
  for (std::int64_t z = 0; z < dims[2]; ++z)
    for (std::int64_t y = 0; y < dims[1]; ++y)
      for (std::int64_t x = 0; x < dims[0]; ++x) {
        const std::size_t c = cell_id(x, y, z);
        if ((++checked_cells & 1023) == 0) {
          if (w.ctx.cancelled()) return Cancelled("surface check cancelled");
          w.ctx.report(kStage, 0.5 + 0.5 * static_cast<double>(checked_cells) / static_cast<double>(ncells));
        }
        for (std::uint32_t i = start[c]; i < start[c + 1]; ++i) {
          if ((i & 255) == 255 && w.ctx.cancelled()) return Cancelled("surface check cancelled");
          for (std::uint32_t j = i + 1; j < start[c + 1]; ++j) {
            const std::uint32_t t = items[i], u = items[j];
            // Test each pair once: in the first cell both boxes cover.
            if (std::max(clo[t][0], clo[u][0]) != x || std::max(clo[t][1], clo[u][1]) != y ||
                std::max(clo[t][2], clo[u][2]) != z)
              continue;
            if ((lo[t].array() > hi[u].array()).any() || (lo[u].array() > hi[t].array()).any()) continue;
            if (BadContact(w, t, u)) {
              const std::size_t first = std::min(w.input_index[t], w.input_index[u]) == w.input_index[t] ? t : u;
              const std::size_t second = first == t ? u : t;
              return InvalidArgument(Prefix(w.s) + "the surface intersects itself: " + w.TriText(first) + " and " +
                                     w.TriText(second) + " meet (they share no edge, or meet beyond it)");
            }
          }
        }
      }
  return {};
}

}  // namespace

Result<SurfaceReport> CheckSurface(TriangleSurface& s, const SurfaceCheckOptions& options, const RunContext& ctx) {
  SurfaceReport rep;
  const std::string pre = Prefix(s);
  if (s.vertices.size() % 3 != 0)
    return InvalidArgument(pre + "the vertex array holds " + std::to_string(s.vertices.size()) +
                           " numbers, not a multiple of 3");
  if (s.triangles.size() % 3 != 0)
    return InvalidArgument(pre + "the triangle array holds " + std::to_string(s.triangles.size()) +
                           " indices, not a multiple of 3");
  const std::size_t nv = s.vertex_count();
  const std::size_t nt_in = s.triangle_count();
  rep.input_triangles = nt_in;
  if (nt_in == 0) return InvalidArgument(pre + "the surface has no triangles");
  if (nt_in > options.max_triangles)
    return ResourceExhausted(pre + "the surface has " + std::to_string(nt_in) + " triangles, more than the limit of " +
                             std::to_string(options.max_triangles));
  if (nv > 0xFFFFFFFFu) return ResourceExhausted(pre + "more than 2^32 - 1 vertices");
  for (std::size_t t = 0; t < nt_in; ++t)
    for (int k = 0; k < 3; ++k)
      if (s.triangles[3 * t + k] >= nv)
        return InvalidArgument(pre + "triangle " + std::to_string(t) + " refers to vertex " +
                               std::to_string(s.triangles[3 * t + k]) + ", but there are only " + std::to_string(nv) +
                               " vertices");
  for (std::size_t v = 0; v < nv; ++v) {
    const double* p = &s.vertices[3 * v];
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(p[a]))
        return InvalidArgument(pre + "vertex " + std::to_string(v) + " " + Pos(p) + " has a coordinate that is not finite");
      if (std::fabs(p[a]) > options.max_abs_coordinate)
        return InvalidArgument(pre + "vertex " + std::to_string(v) + " " + Pos(p) + " is beyond the coordinate bound " +
                               Num(options.max_abs_coordinate) + " (check the unit or scale)");
    }
  }
  if (ctx.cancelled()) return Cancelled("surface check cancelled");
  ctx.report(kStage, 0.0, "merging vertices");

  // ---- 3. merge coincident vertices, drop unreferenced ones and degenerate triangles ----
  std::vector<char> used(nv, 0);
  for (std::uint32_t v : s.triangles) used[v] = 1;
  std::vector<std::uint32_t> order;
  order.reserve(nv);
  for (std::size_t v = 0; v < nv; ++v)
    if (used[v]) order.push_back(static_cast<std::uint32_t>(v));
  const auto less = [&](std::uint32_t a, std::uint32_t b) {
    const double* p = &s.vertices[3 * std::size_t{a}];
    const double* q = &s.vertices[3 * std::size_t{b}];
    if (p[0] != q[0]) return p[0] < q[0];
    if (p[1] != q[1]) return p[1] < q[1];
    if (p[2] != q[2]) return p[2] < q[2];
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<std::uint32_t> remap(nv, 0);
  std::vector<double> verts;
  verts.reserve(order.size() * 3);
  for (std::size_t i = 0; i < order.size(); ++i) {
    const double* p = &s.vertices[3 * std::size_t{order[i]}];
    const bool same = i > 0 && [&] {
      const double* q = &s.vertices[3 * std::size_t{order[i - 1]}];
      return p[0] == q[0] && p[1] == q[1] && p[2] == q[2];
    }();
    if (!same) verts.insert(verts.end(), p, p + 3);
    remap[order[i]] = static_cast<std::uint32_t>(verts.size() / 3 - 1);
  }
  rep.merged_vertices = order.size() - verts.size() / 3;
  const std::size_t unreferenced = nv - order.size();
  s.vertices = std::move(verts);
  Work w{s, {}, ctx};
  {
    std::vector<std::uint32_t> tris;
    tris.reserve(s.triangles.size());
    std::size_t first_dropped = 0;
    for (std::size_t t = 0; t < nt_in; ++t) {
      const std::uint32_t a = remap[s.triangles[3 * t]], b = remap[s.triangles[3 * t + 1]],
                          c = remap[s.triangles[3 * t + 2]];
      if (a == b || b == c || a == c || Collinear(w.V(a), w.V(b), w.V(c))) {
        if (rep.dropped_degenerate++ == 0) first_dropped = t;
        continue;
      }
      tris.push_back(a);
      tris.push_back(b);
      tris.push_back(c);
      w.input_index.push_back(t);
    }
    s.triangles = std::move(tris);
    if (rep.dropped_degenerate > 0) {
      // Vertices used only by dropped triangles go too (keeping the sorted order).
      std::vector<std::uint32_t> keep(s.vertex_count(), 0);
      for (std::uint32_t v : s.triangles) keep[v] = 1;
      std::uint32_t next = 0;
      for (std::size_t v = 0; v < keep.size(); ++v) {
        const std::uint32_t id = next;
        if (keep[v]) {
          for (int a = 0; a < 3; ++a) s.vertices[3 * std::size_t{id} + a] = s.vertices[3 * v + a];
          ++next;
        }
        keep[v] = id;
      }
      s.vertices.resize(3 * std::size_t{next});
      for (std::uint32_t& v : s.triangles) v = keep[v];
    }
    if (rep.merged_vertices > 0)
      rep.notes.push_back("merged " + std::to_string(rep.merged_vertices) + " coincident vertices");
    if (unreferenced > 0) rep.notes.push_back("removed " + std::to_string(unreferenced) + " unreferenced vertices");
    if (rep.dropped_degenerate > 0)
      rep.notes.push_back("dropped " + std::to_string(rep.dropped_degenerate) +
                          " degenerate (zero-area) triangles, the first is triangle " + std::to_string(first_dropped));
  }
  const std::size_t nt = s.triangle_count();
  if (nt == 0) return InvalidArgument(pre + "every triangle is degenerate (zero area)");

  // ---- 4./5. closed and consistently oriented ----
  struct HalfEdge {
    std::uint64_t key;  // min << 32 | max
    std::uint32_t tri;
    bool forward;       // traversed from min to max
  };
  std::vector<HalfEdge> edges;
  edges.reserve(3 * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t* v = w.T(t);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = v[k], b = v[(k + 1) % 3];
      const std::uint32_t mn = std::min(a, b), mx = std::max(a, b);
      edges.push_back({(std::uint64_t{mn} << 32) | mx, static_cast<std::uint32_t>(t), a < b});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.key != y.key ? x.key < y.key : x.tri < y.tri;
  });
  if (ctx.cancelled()) return Cancelled("surface check cancelled");
  std::size_t open = 0, nonmanifold = 0, misoriented = 0;
  std::string open_msg, nonmanifold_msg, misoriented_msg;
  const auto edge_text = [&](std::uint64_t key) {
    return Pos(w.V(static_cast<std::uint32_t>(key >> 32))) + " to " + Pos(w.V(static_cast<std::uint32_t>(key & 0xFFFFFFFFu)));
  };
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].key == edges[i].key) ++j;
    const std::size_t count = j - i;
    if (count == 1) {
      if (open++ == 0)
        open_msg = "triangle " + std::to_string(w.input_index[edges[i].tri]) + "'s edge from " + edge_text(edges[i].key) +
                   " is used by no other triangle";
    } else if (count > 2) {
      if (nonmanifold++ == 0) {
        nonmanifold_msg = "the edge from " + edge_text(edges[i].key) + " is used by " + std::to_string(count) +
                          " triangles (";
        for (std::size_t k = i; k < j && k < i + 4; ++k)
          nonmanifold_msg += (k > i ? ", " : "") + std::to_string(w.input_index[edges[k].tri]);
        nonmanifold_msg += count > 4 ? ", ...)" : ")";
      }
    } else if (edges[i].forward == edges[i + 1].forward) {
      if (misoriented++ == 0)
        misoriented_msg = "triangles " + std::to_string(w.input_index[edges[i].tri]) + " and " +
                          std::to_string(w.input_index[edges[i + 1].tri]) + " both traverse their shared edge from " +
                          edge_text(edges[i].key) + " in the same direction";
    }
    i = j;
  }
  if (open > 0)
    return InvalidArgument(pre + "the surface is not closed: " + open_msg + " (" + std::to_string(open) +
                           " open edges in all)");
  if (nonmanifold > 0)
    return InvalidArgument(pre + "non-manifold edge: " + nonmanifold_msg + " (" + std::to_string(nonmanifold) +
                           " such edges in all)");
  if (misoriented > 0)
    return InvalidArgument(pre + "the surface is not consistently oriented: " + misoriented_msg + " (" +
                           std::to_string(misoriented) + " such edges in all)");

  // ---- 6. manifold vertices: the link of every vertex is one cycle ----
  {
    const std::size_t nvv = s.vertex_count();
    std::vector<std::uint32_t> first(nvv + 1, 0);
    for (std::uint32_t v : s.triangles) ++first[v + 1];
    for (std::size_t v = 0; v < nvv; ++v) first[v + 1] += first[v];
    std::vector<std::uint32_t> inc(first[nvv]);
    {
      std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
      for (std::size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) inc[fill[s.triangles[3 * t + k]]++] = static_cast<std::uint32_t>(t);
    }
    // Union-find on the link vertices (local ids by sorting).
    std::vector<std::uint32_t> link, parent, ids;
    for (std::size_t v = 0; v < nvv; ++v) {
      link.clear();
      for (std::uint32_t i = first[v]; i < first[v + 1]; ++i) {
        const std::uint32_t* tv = w.T(inc[i]);
        for (int k = 0; k < 3; ++k)
          if (tv[k] != v) link.push_back(tv[k]);
      }
      ids.assign(link.begin(), link.end());
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      parent.resize(ids.size());
      std::iota(parent.begin(), parent.end(), 0u);
      const auto find = [&](std::uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
      };
      const auto local = [&](std::uint32_t g) {
        return static_cast<std::uint32_t>(std::lower_bound(ids.begin(), ids.end(), g) - ids.begin());
      };
      std::size_t components = ids.size();
      for (std::size_t i = 0; i + 1 < link.size(); i += 2) {
        const std::uint32_t a = find(local(link[i])), b = find(local(link[i + 1]));
        if (a != b) {
          parent[a] = b;
          --components;
        }
      }
      if (components > 1)
        return InvalidArgument(pre + "non-manifold vertex " + Pos(w.V(static_cast<std::uint32_t>(v))) +
                               ": the surface touches itself there (" + std::to_string(components) +
                               " separate fans of triangles meet in it, e.g. triangle " +
                               std::to_string(w.input_index[inc[first[v]]]) + ")");
      if ((v & 4095) == 0 && ctx.cancelled()) return Cancelled("surface check cancelled");
    }
  }

  // ---- 7. signed volume, bounding box, orientation ----
  Eigen::Vector3d bmin = s.vertex(0), bmax = bmin;
  for (std::size_t v = 1; v < s.vertex_count(); ++v) {
    bmin = bmin.cwiseMin(s.vertex(v));
    bmax = bmax.cwiseMax(s.vertex(v));
  }
  const Eigen::Vector3d center = 0.5 * (bmin + bmax);
  double volume = 0;
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t* v = w.T(t);
    const Eigen::Vector3d a = s.vertex(v[0]) - center, b = s.vertex(v[1]) - center, c = s.vertex(v[2]) - center;
    volume += a.dot(b.cross(c));
  }
  volume /= 6.0;
  const double diag = (bmax - bmin).norm();
  if (!(std::fabs(volume) > 1e-12 * diag * diag * diag))
    return InvalidArgument(pre + "the surface encloses no volume (signed volume " + Num(volume) + ")");
  if (volume < 0) {
    for (std::size_t t = 0; t < nt; ++t) std::swap(s.triangles[3 * t + 1], s.triangles[3 * t + 2]);
    volume = -volume;
    rep.flipped = true;
    rep.notes.push_back("the surface was inverted (normals pointing inward, signed volume " + Num(-volume) +
                        "): every triangle was flipped");
  }
  rep.signed_volume = volume;
  rep.bbox_min = bmin;
  rep.bbox_max = bmax;
  rep.triangles = nt;
  rep.vertices = s.vertex_count();
  ctx.report(kStage, 0.5, "self-intersection test");

  // ---- 8. self-intersection ----
  if (options.check_self_intersection) {
    if (auto st = CheckSelfIntersection(w); !st) return st.error();
  }
  ctx.report(kStage, 1.0);
  return rep;
}

}  // namespace hexmesh
