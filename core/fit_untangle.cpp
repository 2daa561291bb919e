// The untangling of boundary fitting (fit_boundaries.h): descent on the nodes of the poor
// fitted hexes, the release of sharp-edge nodes where holding them leaves hexes poor, and their
// return onto their edges.
#include "core/closest_on_segment.h"
#include "core/fitter.h"
#include "core/node_worst_jacobian.h"
#include "core/untangle_energy.h"

namespace hexmesh::fit_detail {

void Fitter::Untangle3D(const std::vector<int>& general) {
  UntangleRounds(general);
  if (options_.feature_nodes == FeatureNodes::kFree) ReturnToEdges();
  if (options_.feature_nodes != FeatureNodes::kReleaseWherePoor) return;
  const Incidence inc(mesh_.hexes, mesh_.node_count());
  auto release = [&](std::uint32_t v) {
    const auto on = on_patches_.find(v);
    return on != on_patches_.end() && on->second.size() >= 2 && projected_.count(v) && released_.insert(v).second;
  };
  for (int stage = 0; stage < kReleaseStages && !ctx_.cancelled(); ++stage) {
    std::vector<std::uint32_t> poor;
    for (std::uint32_t h = 0; h < mesh_.hex_count(); ++h)
      if (Touched(h) && HexSJ(h) < options_.retry_below) poor.push_back(h);
    std::size_t let_go = 0;
    for (std::uint32_t h : poor)
      for (int c = 0; c < 8; ++c) let_go += release(mesh_.hexes[8 * h + c]);
    if (let_go == 0)
      for (std::uint32_t h : poor)
        for (int c = 0; c < 8; ++c) {
          const std::uint32_t v = mesh_.hexes[8 * h + c];
          for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it)
            for (int k = 0; k < 8; ++k) let_go += release(mesh_.hexes[8 * *it + k]);
        }
    if (let_go == 0) break;
    UntangleRounds(general);
  }
  ReturnToEdges();
}

void Fitter::ReturnToEdges() {
  const Incidence inc(mesh_.hexes, mesh_.node_count());
  std::vector<std::uint32_t> edge_nodes;
  for (const auto& [v, ps] : on_patches_)
    if (ps.size() == 2 && projected_.count(v)) edge_nodes.push_back(v);
  std::sort(edge_nodes.begin(), edge_nodes.end());
  auto off_edge = [&](std::uint32_t v, Eigen::Vector3d* onto) {
    const std::vector<int>& ps = on_patches_.at(v);
    const Eigen::Vector3d p = Pos(mesh_.xyz, v);
    *onto = ClosestOnFeature(projected_.at(v), ps[0], ps[1], p);
    return (*onto - p).norm() > 1e-9 * LocalSize(v);
  };
  for (int pass = 0; pass < 2; ++pass)
    for (std::uint32_t v : edge_nodes) {
      Eigen::Vector3d q;
      if (!off_edge(v, &q)) continue;
      const Eigen::Vector3d p = Pos(mesh_.xyz, v);
      const double before = WorstAt(inc, v);
      for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = q[a];
      if (WorstAt(inc, v) >= std::min(options_.retry_below, before)) moved_node_[v] = 1;
      else
        for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = p[a];
    }
  fig_.feature_nodes_released = 0;
  fig_.released_nodes.clear();
  for (std::uint32_t v : edge_nodes) {
    Eigen::Vector3d q;
    if (!off_edge(v, &q)) continue;
    ++fig_.feature_nodes_released;
    fig_.released_nodes.push_back({v, q});
  }
}

void Fitter::UntangleRounds(const std::vector<int>& sliding) {
  const double kUntangleBelow = options_.untangle_below;
  const Incidence inc(mesh_.hexes, mesh_.node_count());
  std::vector<char> slides(model_.bodies.size(), 0);
  for (int b : sliding) slides[b] = 1;
  // Untangling energy of the hexes at v: the squared shortfall of every corner's scaled
  // Jacobian below kUntangleBelow (0 for a hex whose corners all reach it), kept between the
  // evaluations of one node's move (NodeEnergy; to the bit what a full evaluation gives).
  NodeEnergy energy_at(mesh_.xyz, mesh_.hexes, kUntangleBelow);
  // And their worst scaled Jacobian, kept the same way (to the bit WorstAt's).
  NodeWorstJacobian worst_at(mesh_.xyz, mesh_.hexes);
  enum class Freedom { kFixed, kFree, kOnSurface };
  std::unordered_map<std::uint32_t, Freedom> freedom;
  auto classify = [&](std::uint32_t v) {
    if (OnDomainSides(model_.domain.box, Pos(mesh_.xyz, v)).count > 0) return Freedom::kFixed;
    bool one = true;
    for (const std::uint32_t* it = inc.begin(v); it != inc.end(v) && one; ++it)
      one = mesh_.hex_material[*it] == mesh_.hex_material[*inc.begin(v)];
    if (one) return Freedom::kFree;
    auto pr = projected_.find(v);
    if (pr == projected_.end() || !slides[pr->second]) return Freedom::kFixed;
    return OnlyOnSurfaceOf(inc, v, pr->second) ? Freedom::kOnSurface : Freedom::kFixed;
  };
  for (int round = 0; round < 2; ++round) {
    std::vector<std::uint32_t> work;
    for (std::uint32_t h = 0; h < mesh_.hex_count(); ++h)
      if (Touched(h) && HexSJ(h) < kUntangleBelow)
        for (int c = 0; c < 8; ++c) work.push_back(mesh_.hexes[8 * h + c]);
    std::sort(work.begin(), work.end());
    work.erase(std::unique(work.begin(), work.end()), work.end());
    if (work.empty()) return;
    bool gained_any = false;
    // A sweep visits the nodes that moved in the last one and their neighbours.
    std::vector<char> active(work.size(), 1), next(work.size(), 0);
    for (int sweep = 0; sweep < 20; ++sweep) {
      if (ctx_.cancelled()) return;  // Run returns kCancelled (an attempt run ahead, stopped)
      bool gained = false;
      double energy = 0.0, drop = 0.0;  // over the sweep's nodes: before their move, and its fall
      std::fill(next.begin(), next.end(), 0);
      for (std::size_t wi = 0; wi < work.size(); ++wi) {
        if (!active[wi]) continue;
        const std::uint32_t v = work[wi];
        auto fr = freedom.find(v);
        if (fr == freedom.end()) fr = freedom.emplace(v, classify(v)).first;
        if (fr->second == Freedom::kFixed) continue;
        const double e0 = energy_at.Start(v, inc.begin(v), inc.end(v));
        if (e0 == 0.0) continue;  // every corner of its hexes reaches kUntangleBelow
        energy += e0;
        const double worst0 = worst_at.Start(v, inc.begin(v), inc.end(v));
        const Eigen::Vector3d start = Pos(mesh_.xyz, v);
        const double size = std::max(LocalSize(v), 1e-300);
        const SolidIndex* surface = fr->second == Freedom::kOnSurface ? SolidOf(projected_.at(v))->index.get() : nullptr;
        // A node on a sharp edge slides along it (a corner stays): the edge is kept.
        const std::vector<int>* edge = nullptr;
        if (surface && options_.feature_nodes != FeatureNodes::kFree && !released_.count(v))
          if (const auto on = on_patches_.find(v); on != on_patches_.end() && on->second.size() >= 2) edge = &on->second;
        auto place = [&](Eigen::Vector3d q) {
          if (edge != nullptr)
            q = edge->size() == 2 ? ClosestOnFeature(projected_.at(v), (*edge)[0], (*edge)[1], q) : start;
          else if (surface)
            q = surface->Closest(q).point;
          for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = q[a];
          return q;
        };
        Eigen::Vector3d g;
        const double dh = 1e-4 * size;
        for (int a = 0; a < 3; ++a) {
          mesh_.xyz[3 * v + a] = start[a] + dh;
          const double ep = energy_at.Moved();
          mesh_.xyz[3 * v + a] = start[a] - dh;
          const double em = energy_at.Moved();
          mesh_.xyz[3 * v + a] = start[a];
          g[a] = (ep - em) / (2 * dh);
        }
        // On a surface, along its tangent plane (a step off it would be projected straight
        // back, onto the feature edge when the node lies near one).
        if (surface) {
          const Eigen::Vector3d n = surface->Closest(start).normal;
          g -= g.dot(n) * n;
        }
        Eigen::Vector3d best_p = start;
        if (g.norm() > 0) {
          double t = 0.3 * size / g.norm();
          for (int k = 0; k < 10; ++k, t *= 0.5) {
            const Eigen::Vector3d q = place(start - t * g);
            const double e1 = energy_at.Moved();
            if (e1 < e0 - 1e-12 && worst_at.Moved() >= worst0) {
              best_p = q;
              drop += e0 - e1;
              break;
            }
          }
        }
        for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = best_p[a];
        if (best_p != start) {
          gained = true;
          moved_node_[v] = 1;
          for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it)
            for (int c = 0; c < 8; ++c) {
              const auto w = std::lower_bound(work.begin(), work.end(), mesh_.hexes[8 * *it + c]);
              if (w != work.end() && *w == mesh_.hexes[8 * *it + c]) next[w - work.begin()] = 1;
            }
        }
      }
      active.swap(next);
      gained_any = gained_any || gained;
      if (!gained || drop < 1e-3 * energy) break;  // converged
    }
    if (!gained_any) break;
  }
}

bool Fitter::OnlyOnSurfaceOf(const Incidence& inc, std::uint32_t v, int solid) const {
  if (outline_corner_nodes_.count(v)) return false;  // the 2.5D outline's corners are kept
  if (Constraints(inc, v, nullptr).count > 0) return false;
  for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it)
    for (int f = 0; f < 6; ++f) {
      const FaceKey q = FaceNodes(mesh_.hexes, *it, f);
      if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
      const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, *it, f);
      if (o == kNone || mesh_.hex_material[o] == mesh_.hex_material[*it]) continue;
      if (std::max(OwnerConst(*it), OwnerConst(o)) != solid) return false;
    }
  return true;
}

void Fitter::CollectSurfaceNodes(const Incidence& inc) {
  fig_.surface_nodes.clear();
  for (const auto& [v, solid] : projected_) {
    if (released_.count(v)) continue;  // the domain sides are OnlyOnSurfaceOf's Constraints
    if (const auto on = on_patches_.find(v); on != on_patches_.end() && on->second.size() >= 2) continue;
    if (MixedAt(inc, v) && OnlyOnSurfaceOf(inc, v, solid)) fig_.surface_nodes.push_back({v, solid});
  }
  std::sort(fig_.surface_nodes.begin(), fig_.surface_nodes.end(),
            [](const SurfaceNode& a, const SurfaceNode& b) { return a.node < b.node; });
  CollectEdgeSlides(inc);
}

void Fitter::CollectEdgeSlides(const Incidence& inc) {
  fig_.edge_slides.clear();
  std::unordered_map<std::uint32_t, Eigen::Vector3d> released_at;
  for (const ReleasedFeatureNode& r : fig_.released_nodes) released_at.emplace(r.node, r.on_edge);
  // Per solid, the corners of its feature edges: vertices where edges of two patch pairs meet
  // or where an edge ends (not two edges of its pair). A slide stops short of them.
  std::unordered_map<int, std::unordered_set<std::uint32_t>> corners_of;
  auto corners = [&](int solid) -> const std::unordered_set<std::uint32_t>& {
    auto it = corners_of.find(solid);
    if (it != corners_of.end()) return it->second;
    std::unordered_map<std::uint32_t, std::pair<std::uint64_t, int>> seen;  // vertex -> first pair, edges
    std::unordered_set<std::uint32_t> out;
    for (const SurfaceFeatures::Edge& se : FeaturesOf(solid).sharp) {
      const std::uint64_t pair = (std::uint64_t(std::uint32_t(se.pa)) << 32) | std::uint32_t(se.pb);
      for (const std::uint32_t x : {se.a, se.b}) {
        auto [at, fresh] = seen.try_emplace(x, pair, 0);
        if (at->second.first != pair) out.insert(x);
        ++at->second.second;
      }
    }
    for (const auto& [x, pe] : seen)
      if (pe.second != 2) out.insert(x);
    return corners_of.emplace(solid, std::move(out)).first->second;
  };
  for (const auto& [v, ps] : on_patches_) {
    if (ps.size() != 2) continue;
    const auto pr = projected_.find(v);
    if (pr == projected_.end()) continue;
    if (!MixedAt(inc, v) || !OnlyOnSurfaceOf(inc, v, pr->second)) continue;
    EdgeSlide e;
    e.node = v;
    const auto rel = released_at.find(v);
    e.anchor = rel != released_at.end() ? rel->second : ClosestOnFeature(pr->second, ps[0], ps[1], Pos(mesh_.xyz, v));
    const double size = LocalSize(v);
    if (!(size > 0) || !std::isfinite(size)) continue;
    const SurfaceFeatures& f = FeaturesOf(pr->second);
    const TriangleSurface& s = SolidOf(pr->second)->index->surface();
    const std::unordered_set<std::uint32_t>& corner = corners(pr->second);
    // The edge's segments within the window, then only the piece through the anchor's segment
    // (joined at vertices that are not corners): another piece of the same two patches' edge
    // nearby (a thin rib) is not this node's.
    const double window = kEdgeWindow * size;
    std::vector<std::uint32_t> near;  // indices into f.sharp
    std::uint32_t nearest = 0;
    double best = std::numeric_limits<double>::infinity();
    for (std::uint32_t k = 0; k < f.sharp.size(); ++k) {
      const SurfaceFeatures::Edge& se = f.sharp[k];
      if (!se.Between(ps[0], ps[1])) continue;
      if (!((s.vertex(se.b) - s.vertex(se.a)).squaredNorm() > 0)) continue;
      const double dist = (ClosestOnSegment(e.anchor, s.vertex(se.a), s.vertex(se.b)) - e.anchor).norm();
      if (dist > window) continue;
      if (dist < best) best = dist, nearest = static_cast<std::uint32_t>(near.size());
      near.push_back(k);
    }
    if (near.empty()) continue;
    std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> at_vertex;  // -> positions in `near`
    for (std::uint32_t i = 0; i < near.size(); ++i)
      for (const std::uint32_t x : {f.sharp[near[i]].a, f.sharp[near[i]].b}) at_vertex[x].push_back(i);
    std::vector<char> kept(near.size(), 0);
    std::vector<std::uint32_t> todo = {nearest};
    kept[nearest] = 1;
    while (!todo.empty()) {
      const SurfaceFeatures::Edge& se = f.sharp[near[todo.back()]];
      todo.pop_back();
      for (const std::uint32_t x : {se.a, se.b}) {
        if (corner.count(x)) continue;
        for (const std::uint32_t j : at_vertex[x])
          if (!kept[j]) kept[j] = 1, todo.push_back(j);
      }
    }
    // Reach: the local size, but at most half way to a corner of the kept piece (a node at a
    // corner gets no slide: it stays).
    double to_corner = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < near.size(); ++i) {
      if (!kept[i]) continue;
      const SurfaceFeatures::Edge& se = f.sharp[near[i]];
      e.segments.push_back(s.vertex(se.a));
      e.segments.push_back(s.vertex(se.b));
      for (const std::uint32_t x : {se.a, se.b})
        if (corner.count(x)) to_corner = std::min(to_corner, (s.vertex(x) - e.anchor).norm());
    }
    e.reach = std::min(size, 0.5 * to_corner);
    if (e.reach < 1e-3 * size) continue;
    fig_.edge_slides.push_back(std::move(e));
  }
  std::sort(fig_.edge_slides.begin(), fig_.edge_slides.end(),
            [](const EdgeSlide& a, const EdgeSlide& b) { return a.node < b.node; });
}

}  // namespace hexmesh::fit_detail
