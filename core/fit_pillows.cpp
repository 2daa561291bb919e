// The 3D method's pillows around the padding of each patch of a solid with sharp edges
// (PatchPillows::kEachPatch, fit_boundaries.h): every edge of a patch's border gets a ring
// quad on the patch's side, so no interface quad has two edges on a sharp edge. With
// kAtReleasedEdgeNodes, the same for the quads around the edge nodes the untangling let go
// (and the staircase turns cut, LocalPillowsAt).
#include "core/fitter.h"

namespace hexmesh::fit_detail {

void Fitter::PlacePillowCopies(std::size_t hexes_before, std::size_t nodes_before) {
  // PadSide made hex [c0..c3, v0..v3] on every sheet face: ck is the copy of vk.
  std::unordered_map<std::uint32_t, std::uint32_t> original;
  for (std::size_t h = hexes_before; h < mesh_.hex_count(); ++h)
    for (int k = 0; k < 4; ++k) original[mesh_.hexes[8 * h + k]] = mesh_.hexes[8 * h + k + 4];
  const Incidence inc(mesh_.hexes, mesh_.node_count());
  const Box& dom = model_.domain.box;
  std::vector<std::pair<std::uint32_t, Eigen::Vector3d>> placed;  // all measured before any moves
  for (const auto& [c, v] : original) {
    // Half way along the mean of the copy's edges to the nodes inside the slab (those the
    // pillow left alone), or with none (a corner of the slab's cross-section) half way to the
    // mean centroid of its hexes. PadSide's offset along the sheet's normals folds the pillow
    // hexes at the slab's corners, where the normals span more than a half space. (On the
    // nine cylinders of bench/tilted_cylinders.py, the corners moved as their neighbouring
    // copies do instead: case 5 kept 50 of its 72 rim nodes off the rims.)
    Eigen::Vector3d along = Eigen::Vector3d::Zero(), centre = Eigen::Vector3d::Zero();
    int edges = 0, hexes = 0;
    for (const std::uint32_t* it = inc.begin(c); it != inc.end(c); ++it) {
      if (*it >= hexes_before) continue;  // a pillow hex
      centre += Centroid(mesh_, *it);
      ++hexes;
      const std::uint32_t* hv = &mesh_.hexes[8 * *it];
      for (int k : hex::kCornerFrame[CornerOf(hv, c)])
        if (hv[k] < nodes_before) along += Pos(mesh_.xyz, hv[k]) - Pos(mesh_.xyz, v), ++edges;
    }
    const Eigen::Vector3d p = Pos(mesh_.xyz, v);
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    if (edges > 0) d = 0.5 * along / edges;
    else if (hexes > 0) d = 0.5 * (centre / hexes - p);
    for (int a = 0; a < 3; ++a)
      if (p[a] == dom.min[a] || p[a] == dom.max[a]) d[a] = 0.0;  // the domain's sides stay
    placed.push_back({c, p + d});
  }
  for (const auto& [c, q] : placed)
    for (int a = 0; a < 3; ++a) mesh_.xyz[3 * c + a] = q[a];
}

std::vector<std::uint32_t> Fitter::LocalPillowSeeds() const {
  std::vector<std::uint32_t> seeds;
  for (const ReleasedFeatureNode& r : fig_.released_nodes) seeds.push_back(r.node);
  if (options_.local_pillows_at == LocalPillowsAt::kReleasedNodesAndCutTurns)
    seeds.insert(seeds.end(), corners_cut_.begin(), corners_cut_.end());
  return seeds;
}

std::vector<char> Fitter::QuadsAtNodes(const std::vector<FaceKey>& keys, const std::vector<std::uint32_t>& seeds,
                                       int rings) const {
  std::unordered_set<std::uint32_t> nodes(seeds.begin(), seeds.end());
  std::vector<char> only(keys.size(), 0);
  for (int ring = 0;; ++ring) {
    for (std::size_t i = 0; i < keys.size(); ++i)
      for (std::uint32_t v : keys[i]) only[i] = only[i] || nodes.count(v) > 0;
    if (ring == rings) return only;
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (only[i]) nodes.insert(keys[i].begin(), keys[i].end());
  }
}

void Fitter::PillowPatches(const std::vector<FaceKey>& keys, const std::vector<char>* only) {
  // One record per side of each interface quad to pillow: hex, local face, solid, patch. Hex
  // ids and local faces survive PadSide (it renumbers the nodes of its side's hexes in
  // place), so the records follow the quads while their nodes change.
  struct Record {
    std::uint32_t hex;
    int face;
    int solid;
    int patch;
  };
  std::vector<Record> records;
  {
    const Incidence inc(mesh_.hexes, mesh_.node_count());
    for (std::size_t i = 0; i < keys.size(); ++i) {
      if (face_patch_[i] < 0 || FeaturesOf(solid_of_face_[i]).patch_triangles.size() < 2) continue;
      if (only != nullptr && !(*only)[i]) continue;
      // The two hexes on the quad now: its padding hexes.
      const FaceKey sorted = Sorted(keys[i]);
      for (const std::uint32_t* it = inc.begin(keys[i][0]); it != inc.end(keys[i][0]); ++it) {
        const int f = LocalFaceOf(mesh_.hexes, *it, sorted);
        if (f >= 0) records.push_back({*it, f, solid_of_face_[i], face_patch_[i]});
      }
    }
  }
  std::vector<std::pair<int, int>> patches;  // (solid, patch), in order
  for (const Record& r : records) patches.push_back({r.solid, r.patch});
  std::sort(patches.begin(), patches.end());
  patches.erase(std::unique(patches.begin(), patches.end()), patches.end());
  auto interface = [&](const Incidence& inc, std::uint32_t h, int f) {
    const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, h, f);
    return o != kNone && mesh_.hex_material[o] != mesh_.hex_material[h];
  };
  // A patch on one of the solid's exact axis planes keeps its quads there (Project3D holds
  // its rim's nodes in the plane, so no quad of it has three corners on the rim), and the
  // pillow's copies would leave the plane by rounding.
  auto on_exact_plane = [&](int solid, int patch) {
    const TriangleSurface& surface = SolidOf(solid)->index->surface();
    for (const AxisFacePlane& plane : SolidOf(solid)->face_planes) {
      if (!plane.exact) continue;
      bool all = true;
      for (std::uint32_t t : FeaturesOf(solid).patch_triangles[patch])
        for (int k = 0; k < 3 && all; ++k) all = surface.vertices[3 * surface.triangles[3 * t + k] + plane.axis] == plane.coordinate;
      if (all) return true;
    }
    return false;
  };
  // The pillows are no padding of the interface: the padding's counts of the nodes on their
  // sheets (which halve later offsets) stay as they were.
  const std::unordered_map<std::uint32_t, int> padded = padded_;
  const std::size_t nodes_before = mesh_.node_count();
  for (const auto& [solid, patch] : patches) {
    if (on_exact_plane(solid, patch)) continue;
    const Incidence inc(mesh_.hexes, mesh_.node_count());
    std::unordered_set<std::uint32_t> members;
    for (const Record& r : records)
      if (r.solid == solid && r.patch == patch && interface(inc, r.hex, r.face)) members.insert(r.hex);
    if (members.empty()) continue;
    // The faces bounding the members (not those on the domain box: the sheet ends there).
    std::vector<std::uint32_t> sorted(members.begin(), members.end());
    std::sort(sorted.begin(), sorted.end());
    std::vector<std::pair<std::uint32_t, int>> sheet;
    for (std::uint32_t h : sorted)
      for (int f = 0; f < 6; ++f) {
        const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, h, f);
        if (o != kNone && !members.count(o)) sheet.push_back({h, f});
      }
    const std::size_t hexes = mesh_.hex_count(), nodes = mesh_.node_count();
    padded_.clear();
    PadSide(inc, sheet, [&](std::uint32_t h) { return h < hexes && members.count(h) > 0; });
    PlacePillowCopies(hexes, nodes);
    // The ring: faces of the new hexes between materials with both old and new nodes.
    const Incidence after(mesh_.hexes, mesh_.node_count());
    for (std::uint32_t h = static_cast<std::uint32_t>(hexes); h < mesh_.hex_count(); ++h)
      for (int f = 0; f < 6; ++f) {
        int fresh = 0;
        for (std::uint32_t v : FaceNodes(mesh_.hexes, h, f)) fresh += v >= nodes;
        if (fresh > 0 && fresh < 4 && interface(after, h, f)) records.push_back({h, f, solid, patch});
      }
  }
  padded_ = padded;
  // The pillows' copies on the interface go onto their patch, then are smoothed along it
  // (towards the mean of their quad neighbours, back onto the patch): the copy of a turn's
  // middle corner starts in line with its neighbours' copies.
  const Incidence inc(mesh_.hexes, mesh_.node_count());
  std::map<std::uint32_t, std::pair<int, int>> fresh;  // node -> (solid, patch)
  std::map<std::uint32_t, std::vector<std::uint32_t>> nbr;
  std::set<FaceKey> seen;
  for (const Record& r : records) {
    if (!interface(inc, r.hex, r.face)) continue;
    const FaceKey q = FaceNodes(mesh_.hexes, r.hex, r.face);
    if (!seen.insert(Sorted(q)).second) continue;
    for (int k = 0; k < 4; ++k)
      if (q[k] >= nodes_before) {
        fresh[q[k]] = {r.solid, r.patch};
        nbr[q[k]].push_back(q[(k + 1) % 4]);
        nbr[q[k]].push_back(q[(k + 3) % 4]);
      }
  }
  for (auto& [v, l] : nbr) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  // A copy on a domain side (PlacePillowCopies keeps it there) stays on it: it goes to the
  // solid's cut with the side's plane instead, since the patch's closest point is off the box
  // and the side's faces would no longer close the mesh (a solid through the box). On a box
  // edge or corner it stays where PlacePillowCopies put it: the edge's piercing point is its
  // original's place, and a copy there would make a hex of zero width.
  const Box& dom = model_.domain.box;
  std::map<std::uint32_t, NodeConstraint> on_box;
  for (const auto& [v, sp] : fresh)
    if (const NodeConstraint con = OnDomainSides(dom, Pos(mesh_.xyz, v)); con.count > 0) on_box[v] = con;
  for (int sweep = 0; sweep <= kPillowSmoothingSweeps; ++sweep)
    for (const auto& [v, sp] : fresh) {
      Eigen::Vector3d target = Pos(mesh_.xyz, v);
      if (sweep > 0) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (std::uint32_t w : nbr[v]) mean += Pos(mesh_.xyz, w) / static_cast<double>(nbr[v].size());
        target += 0.5 * (mean - target);
      }
      Eigen::Vector3d q = target;
      if (const auto box = on_box.find(v); box == on_box.end()) {
        q = ClosestOnPatch(sp.first, sp.second, target);
      } else {
        const NodeConstraint& con = box->second;
        if (con.count > 1) continue;
        const std::optional<SurfacePoint> on =
            SolidOf(sp.first)->index->ClosestInPlane(target, con.axis[0], con.coord[0]);
        if (!on) continue;  // no cut: it stays
        q = on->point;
        q[con.axis[0]] = con.coord[0];
      }
      for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = q[a];
    }
  for (const auto& [v, sp] : fresh) {
    projected_[v] = sp.first;
    on_patches_[v] = {sp.second};
    moved_node_[v] = 1;
  }
  // The border's nodes go (back) onto their feature edge: those that snapping took off it
  // (a turn's middle corner) or the untangling let go now have ring quads on both sides.
  std::map<std::uint32_t, std::pair<int, std::vector<int>>> border;  // node -> solid, patches
  for (const Record& r : records) {
    if (!interface(inc, r.hex, r.face)) continue;
    for (std::uint32_t v : FaceNodes(mesh_.hexes, r.hex, r.face)) {
      auto& [solid, ps] = border[v];
      solid = r.solid;
      if (std::find(ps.begin(), ps.end(), r.patch) == ps.end()) ps.push_back(r.patch);
    }
  }
  for (auto& [v, sp] : border) {
    auto& [solid, ps] = sp;
    if (ps.size() != 2 || fresh.count(v)) continue;
    if (OnDomainSides(dom, Pos(mesh_.xyz, v)).count > 0) continue;  // the edge leaves the side: it stays on it
    std::sort(ps.begin(), ps.end());
    const auto pr = projected_.find(v);
    if (pr == projected_.end() || pr->second != solid) continue;
    const std::optional<Eigen::Vector3d> x = NearestOnFeature(solid, ps[0], ps[1], Pos(mesh_.xyz, v));
    if (!x) continue;
    for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = (*x)[a];
    on_patches_[v] = ps;
    released_.erase(v);
    moved_node_[v] = 1;
  }
}

}  // namespace hexmesh::fit_detail
