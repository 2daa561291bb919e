// The 3D method of boundary fitting (fit_boundaries.h, step 3), up to its untangling: manifold
// labels, the interface faces, projection onto the true surface with its sharp edges and
// corners, smoothing along it, and the padding of every material next to it.
#include "core/closest_on_segment.h"
#include "core/fitter.h"

namespace hexmesh::fit_detail {

void Fitter::Unpinch(const std::vector<int>& general) {
  for (int pass = 0; pass < kUnpinchPasses; ++pass) {
    const Incidence inc(mesh_.hexes, mesh_.node_count());
    std::vector<std::uint32_t> nodes;
    for (std::uint32_t h = 0; h < mesh_.hex_count(); ++h)
      if (std::find(general.begin(), general.end(), owner_[h]) != general.end())
        for (int k = 0; k < 8; ++k) nodes.push_back(mesh_.hexes[8 * h + k]);
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    std::uint64_t moved = 0;
    for (std::uint32_t v : nodes) {
      const std::vector<std::uint32_t> hs(inc.begin(v), inc.end(v));
      for (const int s : general) {
        std::vector<char> in(hs.size());
        for (std::size_t i = 0; i < hs.size(); ++i) in[i] = OwnerConst(hs[i]) == s;
        if (std::count(in.begin(), in.end(), 1) == 0 || std::count(in.begin(), in.end(), 0) == 0) continue;
        const std::vector<int> group =
            GroupsAtNode(mesh_.hexes, inc, v, hs, [&](std::size_t i, int, std::size_t j) { return in[i] == in[j]; });
        std::map<int, std::vector<std::size_t>> groups;
        for (std::size_t i = 0; i < hs.size(); ++i) groups[group[i]].push_back(i);
        if (groups.size() <= 2) continue;  // one group each side: a manifold interface at v
        const std::vector<std::size_t>* smallest = nullptr;
        double least = std::numeric_limits<double>::infinity();
        for (const auto& [g, members] : groups) {
          double cost = static_cast<double>(members.size());
          if (options_.unpinch == UnpinchBy::kNearestSurface) {
            cost = 0.0;
            for (std::size_t i : members) cost += SolidOf(s)->index->Closest(Centroid(mesh_, hs[i])).distance;
          }
          if (cost < least) least = cost, smallest = &members;
        }
        int owner = s;
        if (in[smallest->front()])
          for (std::size_t i = 0; i < hs.size(); ++i)
            if (!in[i]) owner = OwnerConst(hs[i]);
        for (std::size_t i : *smallest) {
          owner_[hs[i]] = owner;
          mesh_.hex_material[hs[i]] = MaterialOf(owner);
          changed_hex_[hs[i]] = 1;
        }
        moved += smallest->size();
        break;  // v's hexes changed; the next pass sees it again
      }
    }
    fig_.hexes_unpinched += moved;
    if (moved == 0) return;
  }
}

std::vector<SheetFace> Fitter::FindSolidFaces(const Incidence& inc, const std::vector<int>& solids) {
  std::vector<char> wanted(model_.bodies.size(), 0);
  for (int s : solids) wanted[s] = 1;
  std::vector<SheetFace> out;
  const std::size_t n = mesh_.hex_count();
  for (std::uint32_t h = 0; h < n; ++h) {
    if (owner_[h] == kUnknownOwner) continue;
    for (int f = 0; f < 6; ++f) {
      const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, h, f);
      if (o == kNone || mesh_.hex_material[o] == mesh_.hex_material[h]) continue;
      if (owner_[o] != kUnknownOwner && o < h) continue;  // seen from o
      const int oh = Owner(h), oo = Owner(o);
      const int later = std::max(oh, oo);
      if (later < 0 || !wanted[later]) continue;
      const FaceKey key = Sorted(FaceNodes(mesh_.hexes, h, f));
      if (later == oh) out.push_back({h, f, o, LocalFaceOf(mesh_.hexes, o, key)});
      else out.push_back({o, LocalFaceOf(mesh_.hexes, o, key), h, f});
      solid_of_face_.push_back(later);
    }
  }
  return out;
}

void Fitter::Project3D(const Incidence& inc, const std::vector<SheetFace>& faces) {
  std::unordered_map<std::uint32_t, std::array<int, 3>> node_solids;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    for (std::uint32_t v : FaceNodes(mesh_.hexes, faces[i].in_hex, faces[i].in_face)) {
      auto [it, fresh] = node_solids.try_emplace(v, std::array<int, 3>{-1, -1, -1});
      for (int& s : it->second) {
        if (s == solid_of_face_[i]) break;
        if (s < 0) {
          s = solid_of_face_[i];
          break;
        }
      }
    }
  }
  std::vector<std::uint32_t> nodes;
  for (const auto& [v, list] : node_solids) nodes.push_back(v);
  std::sort(nodes.begin(), nodes.end());
  std::vector<Eigen::Vector3d> target(nodes.size());
  std::vector<char> feature(nodes.size(), 0);
  std::vector<char> constrained(nodes.size(), 0);  // kept on a plane (domain side, rectilinear interface, axis face)
  detail::ParallelChunks(nodes.size(), [&](int, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t v = nodes[i];
      const auto& list = node_solids.at(v);
      const Eigen::Vector3d p = Pos(mesh_.xyz, v);
      bool in_one_plane = false;
      const NodeConstraint con = Constraints(inc, v, &in_one_plane);
      constrained[i] = con.count > 0;
      bool on_face = false;
      if (con.count == 1 && in_one_plane) {
        // Inside a planar face of the solid: already on the true surface, unless the
        // staircase reaches beyond the face's rim there.
        on_face = true;
        for (int s : list) {
          if (s < 0) break;
          const SolidIndex& index = *SolidOf(s)->index;
          const Box& b = index.bounds();
          on_face = on_face && index.Closest(p).distance <= 1e-12 * (b.max - b.min).norm();
        }
      }
      Eigen::Vector3d best = p;
      if (!on_face && con.count < 3) {
        double best_score = std::numeric_limits<double>::infinity();
        for (int s : list) {
          if (s < 0) break;
          const SolidIndex& index = *SolidOf(s)->index;
          std::optional<SurfacePoint> sp;
          if (con.count == 0) sp = index.Closest(p);
          else if (con.count == 1) sp = index.ClosestInPlane(p, con.axis[0], con.coord[0]);
          else sp = index.ClosestOnLine(p, con.axis[0], con.coord[0], con.axis[1], con.coord[1]);
          if (!sp) continue;
          Eigen::Vector3d q = sp->point;
          for (int k = 0; k < con.count; ++k) q[con.axis[k]] = con.coord[k];
          // With several solids at the node, the point nearest to all of them.
          double score = (q - p).norm() * 1e-6;
          for (int t : list) {
            if (t < 0) break;
            if (t != s) score = std::max(score, SolidOf(t)->index->Closest(q).distance);
          }
          if (score < best_score) {
            best_score = score;
            best = q;
          }
        }
        feature[i] = con.count > 0 && best != p;
      }
      target[i] = best;
    }
  });
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::uint32_t v = nodes[i];
    MoveNode(v, target[i]);
    fig_.feature_nodes += feature[i];
    projected_[v] = node_solids.at(v)[0];
  }
  SnapToFeatures(faces, nodes, node_solids, constrained, feature);
  SmoothOnSurface(faces, nodes, node_solids, target, feature);
}

const SurfaceFeatures& Fitter::FeaturesOf(int solid) {
  auto it = features_.find(solid);
  if (it == features_.end()) it = features_.emplace(solid, FindFeatures(SolidOf(solid)->index->surface())).first;
  return it->second;
}

std::optional<Eigen::Vector3d> Fitter::SurfaceNormalAt(std::uint32_t v) {
  const auto pr = projected_.find(v);
  if (pr == projected_.end()) return std::nullopt;
  const PreparedSolid* solid = SolidOf(pr->second);
  if (solid == nullptr) return std::nullopt;
  const Eigen::Vector3d p = Pos(mesh_.xyz, v);
  const SurfacePoint nearest = solid->index->Closest(p);
  const SurfaceFeatures& f = FeaturesOf(pr->second);
  if (!f.any()) return nearest.normal;
  const auto on = on_patches_.find(v);
  std::vector<int> candidates = {f.patch[nearest.triangle]};
  if (on != on_patches_.end()) {
    if (options_.padding_normals == PaddingNormals::kSnappedPatches) candidates.clear();
    candidates.insert(candidates.end(), on->second.begin(), on->second.end());
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  const Box& box = solid->index->bounds();
  const double on_it = 1e-9 * (box.max - box.min).norm() + nearest.distance;
  const TriangleSurface& s = solid->index->surface();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int patch : candidates) {
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (std::uint32_t t : f.patch_triangles[patch]) {
      const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]),
                            c = s.vertex(s.triangles[3 * t + 2]);
      const double d = (ClosestPointOnTriangle(p, a, b, c) - p).squaredNorm();
      if (d < best) best = d, n = (b - a).cross(c - a).normalized();
    }
    if (std::sqrt(best) <= on_it || options_.padding_normals == PaddingNormals::kSnappedPatches) sum += n;
  }
  if (sum.norm() < 1e-9) return nearest.normal;
  return sum.normalized();
}

std::optional<Eigen::Vector3d> Fitter::NearestOnFeature(int solid, int pa, int pb, const Eigen::Vector3d& p) {
  const SurfaceFeatures& f = FeaturesOf(solid);
  const TriangleSurface& s = SolidOf(solid)->index->surface();
  double best = std::numeric_limits<double>::infinity();
  std::optional<Eigen::Vector3d> q;
  for (const auto& e : f.sharp) {
    if (!e.Between(pa, pb)) continue;
    if (!((s.vertex(e.b) - s.vertex(e.a)).squaredNorm() > 0)) continue;  // no edge (as before: it gave NaN)
    const Eigen::Vector3d x = ClosestOnSegment(p, s.vertex(e.a), s.vertex(e.b));
    if ((x - p).squaredNorm() < best) best = (x - p).squaredNorm(), q = x;
  }
  return q;
}

Eigen::Vector3d Fitter::ClosestOnFeature(int solid, int pa, int pb, const Eigen::Vector3d& p) {
  return NearestOnFeature(solid, pa, pb, p).value_or(p);
}

Eigen::Vector3d Fitter::ClosestOnPatch(int solid, int patch, const Eigen::Vector3d& p) {
  const SolidIndex& index = *SolidOf(solid)->index;
  const SurfacePoint sp = index.Closest(p);
  const SurfaceFeatures& f = FeaturesOf(solid);
  if (f.patch[sp.triangle] == patch) return sp.point;
  const TriangleSurface& s = index.surface();
  Eigen::Vector3d best = sp.point;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::uint32_t t : f.patch_triangles[patch]) {
    const Eigen::Vector3d q = ClosestPointOnTriangle(p, s.vertex(s.triangles[3 * t]), s.vertex(s.triangles[3 * t + 1]),
                                                     s.vertex(s.triangles[3 * t + 2]));
    const double d = (q - p).squaredNorm();
    if (d < best_d) best_d = d, best = q;
  }
  return best;
}

void Fitter::SnapToFeatures(const std::vector<SheetFace>& faces, const std::vector<std::uint32_t>& nodes,
                            const std::unordered_map<std::uint32_t, std::array<int, 3>>& node_solids,
                            const std::vector<char>& constrained, std::vector<char>& feature) {
  std::unordered_map<std::uint32_t, std::vector<int>> patches;  // node -> patches of its quads
  face_patch_.assign(faces.size(), -1);
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const int solid = solid_of_face_[i];
    if (!FeaturesOf(solid).any()) continue;
    const FaceKey q = FaceNodes(mesh_.hexes, faces[i].in_hex, faces[i].in_face);
    const Eigen::Vector3d c = 0.25 * (Pos(mesh_.xyz, q[0]) + Pos(mesh_.xyz, q[1]) + Pos(mesh_.xyz, q[2]) + Pos(mesh_.xyz, q[3]));
    const int patch = FeaturesOf(solid).patch[SolidOf(solid)->index->Closest(c).triangle];
    face_patch_[i] = patch;
    for (std::uint32_t v : q) patches[v].push_back(patch);
  }
  if (patches.empty()) return;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::uint32_t v = nodes[i];
    const auto& list = node_solids.at(v);
    auto it = patches.find(v);
    // Nodes of several solids, and nodes kept on a plane (their projection in Project3D
    // already honoured it), stay where they are.
    if (list[1] >= 0 || it == patches.end() || feature[i] || constrained[i]) continue;
    std::vector<int> ps = it->second;
    std::sort(ps.begin(), ps.end());
    ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
    const int solid = list[0];
    const SurfaceFeatures& f = FeaturesOf(solid);
    const TriangleSurface& s = SolidOf(solid)->index->surface();
    const Eigen::Vector3d p = Pos(mesh_.xyz, v);
    Eigen::Vector3d q = p;
    if (ps.size() == 1) {
      q = ClosestOnPatch(solid, ps[0], p);
      on_patches_[v] = {ps[0]};
    } else {
      // Feature edges between the node's patches; with three or more, their shared vertices.
      double best = std::numeric_limits<double>::infinity();
      if (ps.size() == 2) {
        if (const std::optional<Eigen::Vector3d> x = NearestOnFeature(solid, ps[0], ps[1], p)) best = 0, q = *x;
      } else {
        std::unordered_map<std::uint32_t, int> pairs_at;  // vertex -> distinct patch pairs there
        for (const auto& e : f.sharp)
          if (std::binary_search(ps.begin(), ps.end(), e.pa) && std::binary_search(ps.begin(), ps.end(), e.pb))
            for (std::uint32_t w : {e.a, e.b}) ++pairs_at[w];
        for (const auto& [w, count] : pairs_at) {
          if (count < 3) continue;  // a corner has feature edges of three patch pairs or more
          const Eigen::Vector3d x = s.vertex(w);
          if ((x - p).squaredNorm() < best) best = (x - p).squaredNorm(), q = x;
        }
      }
      if (!std::isfinite(best)) {
        q = ClosestOnPatch(solid, ps[0], p);
        on_patches_[v] = {ps[0]};
      } else {
        feature[i] = 1;
        on_patches_[v] = ps;
      }
    }
    for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = q[a];
  }
  // A quad with three corners on one feature edge would be flat across it (its middle
  // corner's angle near 180 degrees): that middle corner goes back onto the quad's patch, so
  // the feature runs along the quad's other corners there. (Not with PatchPillows::kEachPatch:
  // the pillow gives the middle corner two ring quads and a copy off the edge. With
  // kAtReleasedEdgeNodes the rule runs; where the local pillow reaches such a corner, its
  // border loop puts it back onto the edge.)
  std::unordered_map<std::uint32_t, std::size_t> slot;
  for (std::size_t i = 0; i < nodes.size(); ++i) slot[nodes[i]] = i;
  const bool pillows = PillowsRun();
  for (std::size_t i = 0; i < faces.size() && !pillows; ++i) {
    const int solid = solid_of_face_[i];
    if (!FeaturesOf(solid).any()) continue;
    const FaceKey q = FaceNodes(mesh_.hexes, faces[i].in_hex, faces[i].in_face);
    int on = 0;
    for (std::uint32_t v : q) on += feature[slot[v]];
    if (on < 3) continue;
    for (int k = 0; k < 4; ++k) {
      const std::size_t m = slot[q[k]], prev = slot[q[(k + 3) % 4]], next = slot[q[(k + 1) % 4]];
      if (!feature[m] || !feature[prev] || !feature[next] || constrained[m]) continue;
      const Eigen::Vector3d c = 0.25 * (Pos(mesh_.xyz, q[0]) + Pos(mesh_.xyz, q[1]) + Pos(mesh_.xyz, q[2]) + Pos(mesh_.xyz, q[3]));
      const int patch = FeaturesOf(solid).patch[SolidOf(solid)->index->Closest(c).triangle];
      const Eigen::Vector3d x = ClosestOnPatch(solid, patch, 0.5 * (Pos(mesh_.xyz, q[k]) + c));
      for (int a = 0; a < 3; ++a) mesh_.xyz[3 * q[k] + a] = x[a];
      feature[m] = 0;
      on_patches_[q[k]] = {patch};
      corners_cut_.push_back(q[k]);
      break;
    }
  }
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (feature[i] && !constrained[i] && patches.count(nodes[i])) ++fig_.feature_nodes;
  SpreadAlongFeatures(faces, node_solids, slot, constrained, feature);
}

void Fitter::SpreadAlongFeatures(const std::vector<SheetFace>& faces,
                                 const std::unordered_map<std::uint32_t, std::array<int, 3>>& node_solids,
                                 const std::unordered_map<std::uint32_t, std::size_t>& slot,
                                 const std::vector<char>& constrained, const std::vector<char>& feature) {
  // Feature node -> the other nodes of its quads on the same feature edges.
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> along;
  auto on_edge = [&](std::uint32_t v) {
    const auto it = on_patches_.find(v);
    return feature[slot.at(v)] && it != on_patches_.end() && it->second.size() == 2 ? &it->second : nullptr;
  };
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (!FeaturesOf(solid_of_face_[i]).any()) continue;
    const FaceKey q = FaceNodes(mesh_.hexes, faces[i].in_hex, faces[i].in_face);
    for (std::uint32_t a : q) {
      const std::vector<int>* pa = on_edge(a);
      if (pa == nullptr || constrained[slot.at(a)]) continue;
      for (std::uint32_t b : q) {
        const std::vector<int>* pb = on_edge(b);
        if (b != a && pb != nullptr && *pa == *pb) along[a].push_back(b);
      }
    }
  }
  for (auto& [a, l] : along) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  for (int sweep = 0; sweep < kFeatureSpreadSweeps; ++sweep)
    for (const auto& [a, l] : along) {
      if (l.size() < 2) continue;
      const Eigen::Vector3d here = Pos(mesh_.xyz, a);
      double nearest = std::numeric_limits<double>::infinity();
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (std::uint32_t b : l) {
        nearest = std::min(nearest, (Pos(mesh_.xyz, b) - here).norm());
        mean += Pos(mesh_.xyz, b) / static_cast<double>(l.size());
      }
      if (nearest > kCrowdedOnFeature * LocalSize(a)) continue;
      const std::vector<int>& ps = on_patches_.at(a);
      const Eigen::Vector3d x = ClosestOnFeature(node_solids.at(a)[0], ps[0], ps[1], here + 0.5 * (mean - here));
      for (int k = 0; k < 3; ++k) mesh_.xyz[3 * a + k] = x[k];
    }
}

void Fitter::SmoothOnSurface(const std::vector<SheetFace>& faces, const std::vector<std::uint32_t>& nodes,
                             const std::unordered_map<std::uint32_t, std::array<int, 3>>& node_solids,
                             const std::vector<Eigen::Vector3d>& target, const std::vector<char>& feature) {
  if (options_.smoothing_sweeps <= 0) return;
  std::unordered_map<std::uint32_t, std::size_t> slot;
  for (std::size_t i = 0; i < nodes.size(); ++i) slot[nodes[i]] = i;
  std::vector<std::vector<std::uint32_t>> nbr(nodes.size());
  for (const SheetFace& sf : faces) {
    const FaceKey q = FaceNodes(mesh_.hexes, sf.in_hex, sf.in_face);
    for (int k = 0; k < 4; ++k) {
      const std::uint32_t a = q[k], b = q[(k + 1) % 4];
      nbr[slot[a]].push_back(b);
      nbr[slot[b]].push_back(a);
    }
  }
  std::vector<char> free(nodes.size(), 0);
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const auto& list = node_solids.at(nodes[i]);
    const Eigen::Vector3d p = Pos(original_xyz_, nodes[i]);
    bool on_box = false;
    for (int a = 0; a < 3; ++a) on_box = on_box || p[a] == model_.domain.box.min[a] || p[a] == model_.domain.box.max[a];
    free[i] = list[1] < 0 && !feature[i] && !on_box && target[i] != p;
    std::sort(nbr[i].begin(), nbr[i].end());
    nbr[i].erase(std::unique(nbr[i].begin(), nbr[i].end()), nbr[i].end());
  }
  for (int sweep = 0; sweep < options_.smoothing_sweeps; ++sweep) {
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      if (!free[i] || nbr[i].empty()) continue;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (std::uint32_t w : nbr[i]) mean += Pos(mesh_.xyz, w);
      mean /= static_cast<double>(nbr[i].size());
      const Eigen::Vector3d here = Pos(mesh_.xyz, nodes[i]);
      const Eigen::Vector3d q = SolidOf(node_solids.at(nodes[i])[0])->index->Closest(here + 0.5 * (mean - here)).point;
      for (int a = 0; a < 3; ++a) mesh_.xyz[3 * nodes[i] + a] = q[a];
    }
  }
}

void Fitter::PadMaterials(const Incidence& inc, const std::vector<SheetFace>& solid_faces) {
  std::map<int, std::vector<std::pair<std::uint32_t, int>>> seeds;  // material -> (hex, face)
  for (const SheetFace& sf : solid_faces) {
    seeds[mesh_.hex_material[sf.in_hex]].push_back({sf.in_hex, sf.in_face});
    seeds[mesh_.hex_material[sf.out_hex]].push_back({sf.out_hex, sf.out_face});
  }
  const std::size_t n = mesh_.hex_count();
  const std::vector<std::uint32_t> conn = mesh_.hexes;  // before this padding
  std::vector<std::int32_t> material(mesh_.hex_material.begin(), mesh_.hex_material.end());
  for (auto& [m, start] : seeds) {
    std::unordered_set<std::uint64_t> seen_faces;
    std::vector<std::pair<std::uint32_t, int>> list;
    std::unordered_set<std::uint32_t> seen_nodes;
    std::vector<std::uint32_t> queue;
    auto add_face = [&](std::uint32_t h, int f) {
      if (!seen_faces.insert(std::uint64_t{h} * 6 + static_cast<std::uint64_t>(f)).second) return;
      list.push_back({h, f});
      for (std::uint32_t v : FaceNodes(conn, h, f))
        if (seen_nodes.insert(v).second) queue.push_back(v);
    };
    for (const auto& [h, f] : start) add_face(h, f);
    while (!queue.empty()) {
      const std::uint32_t v = queue.back();
      queue.pop_back();
      for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it) {
        const std::uint32_t h = *it;
        if (material[h] != m) continue;
        for (int f = 0; f < 6; ++f) {
          const FaceKey q = FaceNodes(conn, h, f);
          if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
          const std::uint32_t o = FaceNeighbour(conn, inc, h, f);
          if (o == kNone || material[o] == m) continue;
          add_face(h, f);
        }
      }
    }
    // Faces as they are now (earlier materials' padding left these hexes' nodes alone).
    const int mat = m;
    true_normals_ = true;
    PadSide(inc, list, [&, mat](std::uint32_t h) { return h < n && material[h] == mat; });
    true_normals_ = false;
  }
}

}  // namespace hexmesh::fit_detail
