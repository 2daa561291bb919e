// The 2.5D method of boundary fitting (fit_boundaries.h, step 2): the padding sheet around an
// extruded solid's footprint, its wall nodes moved onto the walls, and its padding layers.
#include "core/fitter.h"

namespace hexmesh::fit_detail {

double Fitter::GapToSide(const Extrusion& e, double c) const {
  const Box& dom = model_.domain.box;
  if (c < e.low) return e.low - dom.min[e.axis];
  if (c > e.high) return dom.max[e.axis] - e.high;
  return std::numeric_limits<double>::infinity();
}

bool Fitter::InGapToSide(const Extrusion& e, double c, const std::array<Eigen::Vector3d, 8>& corners) const {
  const int a = e.axis;
  const double gap = GapToSide(e, c);
  if (!std::isfinite(gap)) return false;
  Eigen::Vector3d lo = corners[0], hi = corners[0];
  for (const Eigen::Vector3d& p : corners) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  double wide = 0;
  for (int k = 0; k < 3; ++k)
    if (k != a) wide = std::max(wide, hi[k] - lo[k]);
  return gap < wide;
}

void Fitter::ExtrudedSheet(int body, const Extrusion& e) {
  const PreparedSolid& solid = *SolidOf(body);
  const SolidIndex& index = *solid.index;
  const int a = e.axis;
  const double mid = 0.5 * (e.low + e.high);
  const Box& bounds = index.bounds();
  const std::size_t n = mesh_.hex_count();
  // Membership is decided on the hexes as built (a padding hex takes its source's), and a
  // solid reaches one layer further for every other extruded solid inside its bounds, so
  // that the sheets of nested solids with common cap planes (a coil and the air inside it)
  // are nested too: they neither coincide nor cross.
  double reach = 1.5;
  for (std::size_t t = 0; t < solids_.by_body.size(); ++t) {
    const PreparedSolid* other = solids_.by_body[t].get();
    if (other == nullptr || static_cast<int>(t) == body || !other->extrusion) continue;
    const Box& ob = other->index->bounds();
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && ob.min[k] >= bounds.min[k] && ob.max[k] <= bounds.max[k];
    if (inside) reach += 1.0;
  }
  const bool tapered = options_.sheet_past_caps == SheetPastCaps::kTapered;
  std::vector<char> source_in_k(hexes_before_, 0);
  detail::ParallelChunks(hexes_before_, [&](int, std::size_t begin, std::size_t end) {
    for (std::size_t h = begin; h < end; ++h) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      std::array<Eigen::Vector3d, 8> corners;
      for (int k = 0; k < 8; ++k) {
        const Eigen::Vector3d p = Pos(original_xyz_, original_conn_[8 * h + k]);
        corners[k] = p;
        c += p;
        lo = std::min(lo, p[a]);
        hi = std::max(hi, p[a]);
      }
      c /= 8.0;
      const double ext = hi - lo;
      if (!(c[a] > e.low - reach * ext && c[a] < e.high + reach * ext) && !InGapToSide(e, c[a], corners)) continue;
      // Past the caps, a transition template's hex stays out: its faces are slanted, and a
      // sheet along them folds its padding (caps in a graded region of the 27-tree).
      if (tapered && (c[a] < e.low || c[a] > e.high) && !CornersOnTheirBounds(corners)) continue;
      bool in_bounds = true;
      for (int k = 0; k < 3 && in_bounds; ++k)
        if (k != a) in_bounds = c[k] >= bounds.min[k] && c[k] <= bounds.max[k];
      if (!in_bounds) continue;
      c[a] = mid;
      source_in_k[h] = index.Contains(c) ? 1 : 0;
    }
  });
  std::vector<char> in_k(n, 0);
  for (std::size_t h = 0; h < n; ++h) in_k[h] = source_in_k[source_[h]];
  // Whether a hex as built lies in the footprint (the solid's cross-section) at all: the
  // sheet's faces between two footprint hexes are steps of its caps, not walls.
  auto in_footprint = [&](std::uint32_t h) {
    const std::uint32_t src = source_[h];
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 8; ++k) c += Pos(original_xyz_, original_conn_[8 * src + k]);
    c /= 8.0;
    c[a] = mid;
    return index.Contains(c);
  };
  Incidence inc(mesh_.hexes, mesh_.node_count());
  std::vector<SheetFace> faces;
  for (std::uint32_t h = 0; h < n; ++h) {
    if (!in_k[h]) continue;
    for (int f = 0; f < 6; ++f) {
      const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, h, f);
      if (o == kNone || in_k[o]) continue;
      faces.push_back({h, f, o, LocalFaceOf(mesh_.hexes, o, Sorted(FaceNodes(mesh_.hexes, h, f)))});
    }
  }
  // Project the nodes of the sheet's wall faces (normal across the axis) onto the walls.
  std::vector<std::uint32_t> wall_nodes;
  for (const SheetFace& sf : faces) {
    const FaceKey q = FaceNodes(mesh_.hexes, sf.in_hex, sf.in_face);
    const Eigen::Vector3d nrm = (Pos(mesh_.xyz, q[2]) - Pos(mesh_.xyz, q[0])).cross(Pos(mesh_.xyz, q[3]) - Pos(mesh_.xyz, q[1]));
    if (std::abs(nrm[a]) > 0.5 * nrm.norm() || in_footprint(sf.out_hex)) continue;
    for (std::uint32_t v : q) wall_nodes.push_back(v);
    // Solid faces on this sheet: those between different materials inside the caps' range.
    const Eigen::Vector3d mid_face = 0.25 * (Pos(mesh_.xyz, q[0]) + Pos(mesh_.xyz, q[1]) + Pos(mesh_.xyz, q[2]) + Pos(mesh_.xyz, q[3]));
    if (mid_face[a] > e.low && mid_face[a] < e.high && mesh_.hex_material[sf.in_hex] != mesh_.hex_material[sf.out_hex])
      ++fig_.interface_quads;
  }
  std::sort(wall_nodes.begin(), wall_nodes.end());
  wall_nodes.erase(std::unique(wall_nodes.begin(), wall_nodes.end()), wall_nodes.end());
  std::vector<Eigen::Vector3d> target(wall_nodes.size());
  std::vector<char> feature(wall_nodes.size(), 0), free_node(wall_nodes.size(), 0);
  const double tol = 1e-12 * (bounds.max - bounds.min).norm();
  detail::ParallelChunks(wall_nodes.size(), [&](int, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t v = wall_nodes[i];
      const Eigen::Vector3d p = Pos(mesh_.xyz, v);
      Eigen::Vector3d rim = p;
      rim[a] = e.low;  // the walls' cross-section: the rim of the low cap
      const std::optional<SurfacePoint> on_rim = index.ClosestInPlane(rim, a, e.low);
      // Off the walls: the node keeps its domain sides and rectilinear interfaces, but not
      // the planes of the solid's own straight walls (it is not on them).
      NodeConstraint all = Constraints(inc, v, nullptr, false), con;
      for (int k = 0; k < all.count; ++k)
        if (all.axis[k] != a) con.Add(all.axis[k], all.coord[k]);
      free_node[i] = con.count == 0;
      if (on_rim && on_rim->distance <= tol) {  // on a wall already (a straight one)
        target[i] = p;
        continue;
      }
      std::optional<SurfacePoint> sp;
      if (con.count == 0) sp = on_rim;
      else if (con.count == 1) sp = index.ClosestOnLine(rim, a, e.low, con.axis[0], con.coord[0]);
      Eigen::Vector3d q = p;
      if (sp) {
        q = sp->point;
        q[a] = p[a];
        for (int k = 0; k < con.count; ++k) q[con.axis[k]] = con.coord[k];
      }
      target[i] = q;
      feature[i] = (p[a] == e.low || p[a] == e.high) && q != p;
    }
  });
  SnapToOutlineCorners(body, a, wall_nodes, free_node, &target);
  for (std::size_t i = 0; i < wall_nodes.size(); ++i) {
    const std::uint32_t v = wall_nodes[i];
    // Past the caps the move tapers off: the full way on the cap planes (their rims stay
    // round), none from one local size beyond them on (a node moved the full way there
    // makes a fin of the hex that has three corners on the walls' extension).
    // Between a cap and a domain side less than a local size from it, the move does not
    // taper: tapered, the hexes of that thin gap shear by the difference across their thin
    // layers (a cylinder's cap 0.5 from the side: 0.194 after improvement); moved the full
    // way they are the cap's quads extruded to the side, as for a cap on the side.
    const Eigen::Vector3d p = Pos(mesh_.xyz, v);
    const double beyond = std::max(e.low - p[a], p[a] - e.high);
    if (tapered && beyond > 0 && !(GapToSide(e, p[a]) < LocalSize(v)))
      target[i] = p + std::max(0.0, 1.0 - beyond / LocalSize(v)) * (target[i] - p);
    MoveNode(v, target[i]);
    fig_.feature_nodes += feature[i];
    if (target[i][a] >= e.low && target[i][a] <= e.high) projected_[v] = body;
  }
  if (options_.padding == PaddingLayers::kBothSides) {
    std::vector<std::pair<std::uint32_t, int>> in_side, out_side;
    for (const SheetFace& sf : faces) {
      in_side.push_back({sf.in_hex, sf.in_face});
      out_side.push_back({sf.out_hex, sf.out_face});
    }
    depth_fraction_ = options_.extruded_padding_depth;
    PadSide(inc, in_side, [&](std::uint32_t h) { return h < n && in_k[h]; });
    PadSide(inc, out_side, [&](std::uint32_t h) { return h < n && !in_k[h]; });
    depth_fraction_ = 0.0;
  }
}

void Fitter::SnapToOutlineCorners(int body, int axis, const std::vector<std::uint32_t>& wall_nodes,
                                  const std::vector<char>& free_node, std::vector<Eigen::Vector3d>* target) {
  // The corners: the surface's sharp edges parallel to the axis, as points of the outline.
  const TriangleSurface& surface = SolidOf(body)->index->surface();
  const Box& bounds = SolidOf(body)->index->bounds();
  const double tol = 1e-9 * (bounds.max - bounds.min).norm();
  std::vector<Eigen::Vector3d> corners;
  for (const SurfaceFeatures::Edge& e : FeaturesOf(body).sharp) {
    Eigen::Vector3d d = surface.vertex(e.a) - surface.vertex(e.b);
    d[axis] = 0.0;
    if (d.norm() > tol) continue;  // a cap's rim, or no edge along the axis
    Eigen::Vector3d c = surface.vertex(e.a);
    c[axis] = 0.0;
    bool known = false;
    for (const Eigen::Vector3d& k : corners) known = known || (k - c).norm() <= tol;
    if (!known) corners.push_back(c);
  }
  if (corners.empty()) return;
  // Per cross-section plane, the free wall node nearest each corner (within its local size;
  // the plane's nodes are those at one coordinate along the axis: the lattice's).
  std::map<double, std::vector<std::size_t>> planes;
  for (std::size_t i = 0; i < wall_nodes.size(); ++i)
    if (free_node[i]) planes[(*target)[i][axis]].push_back(i);
  std::vector<char> taken(wall_nodes.size(), 0);
  for (const auto& [level, members] : planes)
    for (Eigen::Vector3d c : corners) {
      c[axis] = level;
      std::size_t best = wall_nodes.size();
      double best_d = std::numeric_limits<double>::infinity();
      for (std::size_t i : members) {
        const double d = ((*target)[i] - c).norm();
        if (!taken[i] && d < best_d) {
          best = i;
          best_d = d;
        }
      }
      if (best == wall_nodes.size() || best_d > LocalSize(wall_nodes[best])) continue;
      (*target)[best] = c;
      taken[best] = 1;
      outline_corner_nodes_.insert(wall_nodes[best]);
      ++fig_.feature_nodes;
    }
}

}  // namespace hexmesh::fit_detail
