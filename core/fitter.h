// Internal to boundary fitting (core/fit_boundaries.h), not part of the core's interface:
// the mesh helpers it shares and the Fitter, one fit of the solids of a model. Its stages
// are defined in fit_boundaries.cpp (the driver, labels, quads and figures), fit_extruded.cpp
// (the 2.5D method's sheet), fit_surface.cpp (the 3D method: projection, sharp features,
// padding), fit_pillows.cpp (the 3D method's pillows around the patches) and fit_untangle.cpp
// (the 3D method's untangling; also the 2.5D hexes').
#pragma once

#include "core/fit_boundaries.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <map>
#include <set>
#include <memory>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/Geometry>

#include "core/body_geometry.h"
#include "core/extrusion.h"
#include "core/hex_numbering.h"
#include "core/parallel.h"
#include "core/quality.h"

namespace hexmesh::fit_detail {

inline constexpr std::uint32_t kNone = 0xffffffffu;
inline constexpr int kDomainOwner = -1;

// Node -> incident hexes, compressed rows.
struct Incidence {
  std::vector<std::uint32_t> offset;  // node_count + 1
  std::vector<std::uint32_t> hexes;

  Incidence(const std::vector<std::uint32_t>& conn, std::size_t nodes) : offset(nodes + 1, 0) {
    for (std::uint32_t v : conn) ++offset[v + 1];
    for (std::size_t i = 0; i < nodes; ++i) offset[i + 1] += offset[i];
    hexes.resize(conn.size());
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t i = 0; i < conn.size(); ++i) hexes[fill[conn[i]]++] = static_cast<std::uint32_t>(i / 8);
  }
  const std::uint32_t* begin(std::uint32_t v) const { return hexes.data() + offset[v]; }
  const std::uint32_t* end(std::uint32_t v) const { return hexes.data() + offset[v + 1]; }
};

using FaceKey = std::array<std::uint32_t, 4>;

inline FaceKey FaceNodes(const std::vector<std::uint32_t>& conn, std::uint32_t h, int f) {
  const auto& fc = hex::kFaceCorners[f];
  return {conn[8 * h + fc[0]], conn[8 * h + fc[1]], conn[8 * h + fc[2]], conn[8 * h + fc[3]]};
}

inline FaceKey Sorted(FaceKey k) {
  std::sort(k.begin(), k.end());
  return k;
}

// The hex other than h that has all four nodes of face f of h, or kNone (a domain face).
inline std::uint32_t FaceNeighbour(const std::vector<std::uint32_t>& conn, const Incidence& inc, std::uint32_t h, int f) {
  const FaceKey q = FaceNodes(conn, h, f);
  for (const std::uint32_t* it = inc.begin(q[0]); it != inc.end(q[0]); ++it) {
    const std::uint32_t n = *it;
    if (n == h) continue;
    int found = 0;
    for (int c = 0; c < 8; ++c) {
      const std::uint32_t v = conn[8 * n + c];
      found += v == q[1] || v == q[2] || v == q[3];
    }
    if (found == 3) return n;
  }
  return kNone;
}

// Groups of the hexes hs at node v joined across the faces at v: join(i, f, j) says whether
// face f of hs[i], shared with hs[j], joins them. The group (a representative index into
// hs) of each hex.
template <class Join>
inline std::vector<int> GroupsAtNode(const std::vector<std::uint32_t>& conn, const Incidence& inc, std::uint32_t v,
                              const std::vector<std::uint32_t>& hs, Join join) {
  std::vector<int> group(hs.size());
  for (std::size_t i = 0; i < hs.size(); ++i) group[i] = static_cast<int>(i);
  std::function<int(int)> find = [&](int i) { return group[i] == i ? i : group[i] = find(group[i]); };
  for (std::size_t i = 0; i < hs.size(); ++i)
    for (int f = 0; f < 6; ++f) {
      const FaceKey q = FaceNodes(conn, hs[i], f);
      if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
      const auto j = std::find(hs.begin(), hs.end(), FaceNeighbour(conn, inc, hs[i], f));
      if (j != hs.end() && join(i, f, static_cast<std::size_t>(j - hs.begin())))
        group[find(static_cast<int>(i))] = find(static_cast<int>(j - hs.begin()));
    }
  for (std::size_t i = 0; i < hs.size(); ++i) group[i] = find(static_cast<int>(i));
  return group;
}

// The corner of hex `hv` (its 8 node ids, canonical order) at node v (7 when v is not one).
inline int CornerOf(const std::uint32_t* hv, std::uint32_t v) {
  int c = 0;
  while (c < 7 && hv[c] != v) ++c;
  return c;
}

inline Eigen::Vector3d Pos(const std::vector<double>& xyz, std::uint32_t v) {
  return {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]};
}

inline Eigen::Vector3d Centroid(const HexMesh& mesh, std::uint32_t h) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int k = 0; k < 8; ++k) c += Pos(mesh.xyz, mesh.hexes[8 * h + k]);
  return c / 8.0;
}

// The face's axis plane (axis and coordinate) when its 4 nodes share a coordinate exactly.
inline bool FacePlane(const std::vector<double>& xyz, const FaceKey& q, int* axis, double* coord) {
  for (int a = 0; a < 3; ++a) {
    const double c = xyz[3 * q[0] + a];
    if (xyz[3 * q[1] + a] == c && xyz[3 * q[2] + a] == c && xyz[3 * q[3] + a] == c) {
      *axis = a;
      *coord = c;
      return true;
    }
  }
  return false;
}

// Whether every corner lies on a corner of the hexes' bounding box: an axis-aligned box in
// any of the numberings BuildMesh gives (templates rotate theirs; IsAxisAlignedBox wants the
// canonical one).
inline bool CornersOnTheirBounds(const std::array<Eigen::Vector3d, 8>& p) {
  Eigen::Vector3d lo = p[0], hi = p[0];
  for (const Eigen::Vector3d& q : p) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  for (const Eigen::Vector3d& q : p)
    for (int k = 0; k < 3; ++k)
      if (q[k] != lo[k] && q[k] != hi[k]) return false;
  return true;
}

struct NodeConstraint {
  int count = 0;
  std::array<int, 3> axis{};
  std::array<double, 3> coord{};
  void Add(int a, double c) {
    for (int i = 0; i < count; ++i)
      if (axis[i] == a) return;
    if (count < 3) {
      axis[count] = a;
      coord[count] = c;
      ++count;
    }
  }
};

// The domain sides p lies on (exactly: the lattice puts the box's nodes on its planes), as
// constraints: count 0 inside, 1 on a side, 2 on an edge of the box, 3 at a corner.
inline NodeConstraint OnDomainSides(const Box& dom, const Eigen::Vector3d& p) {
  NodeConstraint con;
  for (int a = 0; a < 3; ++a)
    if (p[a] == dom.min[a] || p[a] == dom.max[a]) con.Add(a, p[a]);
  return con;
}

// Sharp features of a solid's surface for the 3D method: patches are the triangles joined
// across edges whose normals differ by less than kSharpAngleDeg (the dihedral angle
// below about 150 degrees is a normal difference above 30); the edges between patches are the
// feature edges.
inline constexpr double kSharpAngleDeg = 30.0;

struct SurfaceFeatures {
  std::vector<int> patch;                     // per triangle
  std::vector<std::vector<std::uint32_t>> patch_triangles;
  struct Edge {
    std::uint32_t a, b;  // vertices
    int pa, pb;          // patches, pa < pb
    bool Between(int p, int q) const { return (pa == p && pb == q) || (pa == q && pb == p); }
  };
  std::vector<Edge> sharp;
  bool any() const { return !sharp.empty(); }
};

inline SurfaceFeatures FindFeatures(const TriangleSurface& s) {
  SurfaceFeatures f;
  const std::size_t nt = s.triangle_count();
  std::vector<Eigen::Vector3d> normal(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const Eigen::Vector3d a = s.vertex(s.triangles[3 * t]), b = s.vertex(s.triangles[3 * t + 1]), c = s.vertex(s.triangles[3 * t + 2]);
    normal[t] = (b - a).cross(c - a).normalized();
  }
  std::vector<int> parent(nt);
  for (std::size_t t = 0; t < nt; ++t) parent[t] = static_cast<int>(t);
  std::function<int(int)> find = [&](int i) { return parent[i] == i ? i : parent[i] = find(parent[i]); };
  std::unordered_map<std::uint64_t, std::uint32_t> first;  // edge -> first triangle
  std::vector<std::array<std::uint32_t, 4>> pairs;          // a, b, t0, t1
  for (std::size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = s.triangles[3 * t + k], b = s.triangles[3 * t + (k + 1) % 3];
      if (a > b) std::swap(a, b);
      const std::uint64_t key = (std::uint64_t{a} << 32) | b;
      auto [it, fresh] = first.try_emplace(key, static_cast<std::uint32_t>(t));
      if (!fresh) pairs.push_back({a, b, it->second, static_cast<std::uint32_t>(t)});
    }
  const double cos_sharp = std::cos(kSharpAngleDeg * 3.14159265358979323846 / 180.0);
  for (const auto& e : pairs)
    if (normal[e[2]].dot(normal[e[3]]) >= cos_sharp) parent[find(static_cast<int>(e[2]))] = find(static_cast<int>(e[3]));
  std::unordered_map<int, int> id;
  f.patch.resize(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const int root = find(static_cast<int>(t));
    auto [it, fresh] = id.try_emplace(root, static_cast<int>(id.size()));
    f.patch[t] = it->second;
  }
  f.patch_triangles.resize(id.size());
  for (std::size_t t = 0; t < nt; ++t) f.patch_triangles[f.patch[t]].push_back(static_cast<std::uint32_t>(t));
  for (const auto& e : pairs) {
    const int pa = f.patch[e[2]], pb = f.patch[e[3]];
    if (pa != pb) f.sharp.push_back({e[0], e[1], std::min(pa, pb), std::max(pa, pb)});
  }
  return f;
}

// One face of a padding sheet, seen from both sides.
struct SheetFace {
  std::uint32_t in_hex;
  int in_face;
  std::uint32_t out_hex;
  int out_face;
};

inline int LocalFaceOf(const std::vector<std::uint32_t>& conn, std::uint32_t h, const FaceKey& sorted_key) {
  for (int g = 0; g < 6; ++g)
    if (Sorted(FaceNodes(conn, h, g)) == sorted_key) return g;
  return -1;
}


class Fitter {
 public:
  Fitter(HexMesh& mesh, const Model& model, const PreparedSolids& solids, const FitOptions& options,
         const RunContext& ctx)
      : mesh_(mesh), model_(model), solids_(solids), options_(options), ctx_(ctx) {}

  Result<FitFigures> Run();

 private:
  static constexpr int kUnknownOwner = -2;

  int MaterialOf(int owner) const { return owner == kDomainOwner ? model_.domain.material : model_.bodies[owner].material; }

  const PreparedSolid* SolidOf(int body) const {
    return body >= 0 && static_cast<std::size_t>(body) < solids_.by_body.size() ? solids_.by_body[body].get() : nullptr;
  }

  int OwnerAt(const Eigen::Vector3d& c) const {
    for (int b = static_cast<int>(model_.bodies.size()) - 1; b >= 0; --b)
      if (BodyOrSolidContains(model_.bodies[b], SolidOf(b), c)) return b;
    return kDomainOwner;
  }

  int Owner(std::uint32_t h) {
    if (owner_[h] == kUnknownOwner) owner_[h] = OwnerAt(Centroid(mesh_, h));
    return owner_[h];
  }
  int OwnerConst(std::uint32_t h) const { return owner_[h] == kUnknownOwner ? OwnerAt(Centroid(mesh_, h)) : owner_[h]; }

  void AddHex(const std::array<std::uint32_t, 8>& corners, int material, int owner, std::uint32_t source) {
    mesh_.hexes.insert(mesh_.hexes.end(), corners.begin(), corners.end());
    mesh_.hex_material.push_back(material);
    owner_.push_back(owner);
    source_.push_back(source);
    changed_hex_.push_back(1);
  }

  std::uint32_t AddNode(const Eigen::Vector3d& p) {
    const auto id = static_cast<std::uint32_t>(mesh_.node_count());
    for (int a = 0; a < 3; ++a) mesh_.xyz.push_back(p[a]);
    moved_node_.push_back(1);
    return id;
  }

  // The 3D method's labels made manifold. Where the staircase of a solid meets itself only
  // across an edge or a node (a tilted cylinder's rims do this where the lattice crosses them
  // diagonally), the interface is pinched there: its padding gives the node one copy per side
  // group, and the hexes at the pinch cannot all be valid whatever the node positions. At
  // every node, the solid's hexes and the others must each form one group joined across
  // faces at the node; where not, the smallest group changes sides (the solid's hexes take
  // the owner of a neighbouring other hex, the others the solid), node by node, in passes
  // until no node is pinched, at most kUnpinchPasses (the tilted cylinders need one; a pinch
  // left after them only costs quality, the mesh stays conforming).
  static constexpr int kUnpinchPasses = 20;
  void Unpinch(const std::vector<int>& general);

  // Step 1: the hexes whose centroid lies in a solid's bounds get the owner of their centroid.
  Status Label();

  // For a coordinate c along the extrusion's axis past one of its caps: the distance from that
  // cap to the domain side beyond it (infinity when c lies between the caps).
  double GapToSide(const Extrusion& e, double c) const;
  // Whether a hex as built (centre coordinate c along the extrusion's axis) lies between one
  // of the extrusion's caps and the domain side beyond it, with that gap narrower than the hex
  // is wide (a cap a fraction of a cell from the side): the sheet runs on to the side there.
  bool InGapToSide(const Extrusion& e, double c, const std::array<Eigen::Vector3d, 8>& corners) const;

  // Mean length of the hex edges at node v, as built: the local size.
  double LocalSize(std::uint32_t v);

  // Moves node v to q, its local size taken first (it is measured on the mesh as built).
  void MoveNode(std::uint32_t v, const Eigen::Vector3d& q) {
    LocalSize(v);
    for (int a = 0; a < 3; ++a) mesh_.xyz[3 * v + a] = q[a];
    moved_node_[v] = 1;
  }

  bool IsExactFacePlane(int solid, int axis, double c) const {
    for (const AxisFacePlane& p : SolidOf(solid)->face_planes)
      if (p.exact && p.axis == axis && p.coordinate == c) return true;
    return false;
  }

  // The planes node v must stay on: domain sides, rectilinear interfaces through it, and the
  // exact planar faces of solids whose faces meet at it. `solid_faces_in_one_plane` tells
  // whether every solid face at v lies in one such plane (v inside a planar face).
  NodeConstraint Constraints(const Incidence& inc, std::uint32_t v, bool* solid_faces_in_one_plane,
                             bool with_solid_planes = true) const;

  // The extruded solid's region widened along its axis by one and a half hex layers beyond the
  // caps: its boundary is the padding sheet. Inside the caps' range the sheet runs along the
  // solid's walls; beyond them it runs on through the neighbouring material and closes across
  // the axis, so the sheet turns at the caps' rims with a layer of hexes whose face lies in the
  // cap plane: the rim (a feature edge) is kept, and no hex has two faces on the walls.
  void ExtrudedSheet(int body, const Extrusion& e);

  // The 2.5D sheet's wall nodes at the outline's corners (the walls' sharp edges along the
  // axis): in each cross-section plane, the free wall node (no domain side or rectilinear
  // interface to keep) whose target lies nearest a corner, within its local size, takes the
  // corner as its target. Projected alone, the nodes on the two walls beside a corner that
  // is on no DRM plane cut it off (a slanted quadrilateral prism lost 1.2 % of its volume).
  void SnapToOutlineCorners(int body, int axis, const std::vector<std::uint32_t>& wall_nodes,
                            const std::vector<char>& free_node, std::vector<Eigen::Vector3d>* target);

  // A padding layer on one side of a sheet: `faces` (hex, local face) are the sheet's faces
  // seen from that side, `side(h)` tells whether hex h is on it. The nodes of the faces get a
  // copy each, which the side's hexes use from now on, and every face becomes a hex between
  // the copies and the original nodes (which stay with the other side). The copies are set
  // off the sheet into the side by padding_offset times the local size.
  static constexpr double kFlatDepth = 1e-3;  // of the offset: a hex this thin at a node is flat there
  template <class SidePredicate>
  void PadSide(const Incidence& inc, const std::vector<std::pair<std::uint32_t, int>>& faces, SidePredicate side) {
    if (faces.empty()) return;
    // The side's hexes at each node of the sheet, grouped by the faces they share at the node
    // (two groups when the side touches itself across an edge or a node of the sheet: each
    // group needs a copy of its own, or the padding would join them).
    std::vector<FaceKey> quads;
    quads.reserve(faces.size());
    std::unordered_set<std::uint64_t> sheet;  // hex * 6 + face
    std::vector<std::uint32_t> nodes;
    for (const auto& [h, f] : faces) {
      const FaceKey q = FaceNodes(mesh_.hexes, h, f);
      quads.push_back(q);
      sheet.insert(std::uint64_t{h} * 6 + static_cast<std::uint64_t>(f));
      for (std::uint32_t v : q) nodes.push_back(v);
    }
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    // copy_of[(v, h)] for every side hex h at sheet node v.
    std::unordered_map<std::uint64_t, std::uint32_t> copy_of;
    auto key = [](std::uint32_t v, std::uint32_t h) { return (std::uint64_t{v} << 32) | h; };
    for (std::uint32_t v : nodes) {
      std::vector<std::uint32_t> hs;
      for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it)
        if (side(*it)) hs.push_back(*it);
      const std::vector<int> group = GroupsAtNode(mesh_.hexes, inc, v, hs, [&](std::size_t i, int f, std::size_t) {
        return !sheet.count(std::uint64_t{hs[i]} * 6 + static_cast<std::uint64_t>(f));
      });
      // Per group: the outward normal from its sheet faces, then the copy's position.
      // (When the faces fold back on each other at the node their normals cancel; then the
      // copy goes towards the group's hexes instead.)
      std::map<int, Eigen::Vector3d> normal, inward;
      std::map<int, double> magnitude;
      const Eigen::Vector3d here = Pos(mesh_.xyz, v);
      for (std::size_t i = 0; i < hs.size(); ++i) {
        const int g = group[i];
        Eigen::Vector3d& n = normal.try_emplace(g, Eigen::Vector3d::Zero()).first->second;
        inward.try_emplace(g, Eigen::Vector3d::Zero()).first->second += Centroid(mesh_, hs[i]) - here;
        double& mag = magnitude.try_emplace(g, 0.0).first->second;
        for (int f = 0; f < 6; ++f) {
          if (!sheet.count(std::uint64_t{hs[i]} * 6 + static_cast<std::uint64_t>(f))) continue;
          const FaceKey q = FaceNodes(mesh_.hexes, hs[i], f);
          if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
          const Eigen::Vector3d fn = (Pos(mesh_.xyz, q[2]) - Pos(mesh_.xyz, q[0])).cross(Pos(mesh_.xyz, q[3]) - Pos(mesh_.xyz, q[1]));
          n += fn;
          mag += fn.norm();
        }
      }
      for (auto& [g, n] : normal)
        if (n.norm() < 0.3 * magnitude[g]) n = -inward[g];
      // A node of the 3D method's surfaces is set off along the true surface's normal (the
      // sum of its patches' normals on a sharp edge): the staircase quads' own normals are
      // skewed where the staircase turns, and near a rim they can point out of the solid.
      // (The quads still tell the side: their normal's sign is kept.)
      if (true_normals_)
        if (const std::optional<Eigen::Vector3d> t = SurfaceNormalAt(v))
          for (auto& [g, n] : normal)
            if (n.norm() > 0) n = (t->dot(n) >= 0 ? 1.0 : -1.0) * *t * n.norm();
      // The copies keep the planes of the faces at the node that the side's hexes share
      // among themselves across a material change (a cap between two materials inside the
      // sheet), and the domain sides; they move off the sheet's own faces.
      NodeConstraint con = OnDomainSides(model_.domain.box, Pos(mesh_.xyz, v));
      for (std::uint32_t h : hs)
        for (int f = 0; f < 6; ++f) {
          const FaceKey q = FaceNodes(mesh_.hexes, h, f);
          if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
          if (sheet.count(std::uint64_t{h} * 6 + static_cast<std::uint64_t>(f))) continue;
          const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, h, f);
          if (o == kNone || !side(o) || mesh_.hex_material[o] == mesh_.hex_material[h]) continue;
          int axis = -1;
          double c = 0.0;
          if (FacePlane(mesh_.xyz, q, &axis, &c)) con.Add(axis, c);
        }
      const Eigen::Vector3d s = Pos(mesh_.xyz, v);
      const Eigen::Vector3d o = v < nodes_before_ ? Pos(original_xyz_, v) : s;
      // A node padded before (its sheet coincides with an earlier one there) gets half the
      // offset each time, so the layers nest instead of landing on each other.
      int& times = padded_[v];
      const double delta = options_.padding_offset * std::max(LocalSize(v), 1e-300) * std::ldexp(1.0, -times);
      ++times;
      std::map<int, std::uint32_t> copy_of_group;
      for (auto& [g, nrm] : normal) {
        for (int k = 0; k < con.count; ++k) nrm[con.axis[k]] = 0.0;
        Eigen::Vector3d pos = s;
        const double len = nrm.norm();
        if (len > 0) {
          nrm /= len;
          // The 2.5D sheet's copies also stay within depth_fraction_ of each of the group's
          // hexes' depth along the offset (the farthest of its edge ends at the node): in a
          // cell thinner than the offset (a cap a fraction of a cell from a domain side) the
          // copy would land past the cell's far side. A hex already flat at the node (its
          // three edges there on the wall: two faces of the staircase's corner projected onto
          // one straight wall) sets no limit: its depth is round-off, and the padding is what
          // gives it back its volume (a slanted prism's walls kept such hexes flat).
          double dg = delta;
          if (depth_fraction_ > 0)
            for (std::size_t i = 0; i < hs.size(); ++i) {
              if (group[i] != g) continue;
              const std::uint32_t* hv = &mesh_.hexes[8 * hs[i]];
              double depth = 0.0;
              for (int k : hex::kCornerFrame[CornerOf(hv, v)]) depth = std::max(depth, (s - Pos(mesh_.xyz, hv[k])).dot(nrm));
              if (depth > kFlatDepth * delta) dg = std::min(dg, depth_fraction_ * depth);
            }
          const double d = (o - s).dot(nrm);
          pos = d <= -dg ? o : Eigen::Vector3d(s - dg * nrm);
        }
        for (int k = 0; k < con.count; ++k) pos[con.axis[k]] = con.coord[k];
        const std::uint32_t c = AddNode(pos);
        local_size_[c] = LocalSize(v);
        copy_of_group[g] = c;
      }
      for (std::size_t i = 0; i < hs.size(); ++i) copy_of[key(v, hs[i])] = copy_of_group[group[i]];
    }
    // The side's hexes use the copies; every sheet face becomes a hex between them.
    for (const auto& [k, c] : copy_of) {
      const auto v = static_cast<std::uint32_t>(k >> 32), h = static_cast<std::uint32_t>(k & 0xffffffffu);
      for (int i = 0; i < 8; ++i)
        if (mesh_.hexes[8 * h + i] == v) mesh_.hexes[8 * h + i] = c;
      changed_hex_[h] = 1;
    }
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const FaceKey& q = quads[i];
      const std::uint32_t h = faces[i].first;
      AddHex({copy_of[key(q[0], h)], copy_of[key(q[1], h)], copy_of[key(q[2], h)], copy_of[key(q[3], h)], q[0], q[1], q[2], q[3]},
             mesh_.hex_material[h], owner_[h], source_[h]);
    }
  }

  // The general (3D) method's interface: faces between different materials whose later owner
  // is one of `solids`; in_hex is the solid's side.
  std::vector<SheetFace> FindSolidFaces(const Incidence& inc, const std::vector<int>& solids);

  // Every node of the faces moves onto its solid's surface, kept on the planes it must stay on
  // (domain sides, rectilinear interfaces, the solid's own exact planar faces).
  void Project3D(const Incidence& inc, const std::vector<SheetFace>& faces);

  const SurfaceFeatures& FeaturesOf(int solid);

  // The outward unit normal of the true surface at surface node v of the 3D method: the sum
  // of the normals of the patches it lies on (their nearest triangles; a node on a sharp edge
  // lies on two), among those SnapToFeatures gave it and the nearest triangle's (smoothing may
  // have moved it since); none for nodes not projected onto a 3D solid.
  std::optional<Eigen::Vector3d> SurfaceNormalAt(std::uint32_t v);

  // The point of the feature edges between patches pa and pb closest to p (none when they
  // share no sharp edge; the first of equally near ones).
  std::optional<Eigen::Vector3d> NearestOnFeature(int solid, int pa, int pb, const Eigen::Vector3d& p);

  // The same, p when none.
  Eigen::Vector3d ClosestOnFeature(int solid, int pa, int pb, const Eigen::Vector3d& p);

  // The point of patch `patch` of the solid's surface closest to p.
  Eigen::Vector3d ClosestOnPatch(int solid, int patch, const Eigen::Vector3d& p);

  // Sharp features of the 3D method's solids: every solid face (quad) takes the patch of the
  // surface nearest its centre; a node whose quads all belong to one patch is kept on that
  // patch, a node between two patches goes onto the feature edges between them, a node of
  // three or more onto the nearest corner where their feature edges meet. So fitted nodes land
  // on sharp edges and corners rather than across them.
  void SnapToFeatures(const std::vector<SheetFace>& faces, const std::vector<std::uint32_t>& nodes,
                      const std::unordered_map<std::uint32_t, std::array<int, 3>>& node_solids,
                      const std::vector<char>& constrained, std::vector<char>& feature);

  // Snapping puts two corners of a quad that crosses a feature edge diagonally on nearly the
  // same point of it when their closest points coincide; the hexes on that quad are then flat
  // whatever the other nodes do. A feature node closer than kCrowdedOnFeature local sizes to
  // another feature node of its quads (same two patches) moves half way to the mean of those
  // nodes, along the feature edges, kFeatureSpreadSweeps times. Measured on 45 tilted
  // cylinders (bench/tilted_cylinders.py): 9 of them kept inverted hexes without it, 4 with
  // it; spreading every feature node, not just crowded ones, broke others.
  static constexpr double kCrowdedOnFeature = 0.35;
  static constexpr int kFeatureSpreadSweeps = 2;
  void SpreadAlongFeatures(const std::vector<SheetFace>& faces,
                           const std::unordered_map<std::uint32_t, std::array<int, 3>>& node_solids,
                           const std::unordered_map<std::uint32_t, std::size_t>& slot,
                           const std::vector<char>& constrained, const std::vector<char>& feature);

  // The projected staircase leaves uneven quads on the surface (their corners crowd where the
  // staircase turned). Each free surface node (one solid, no plane to keep) moves towards the
  // mean of its quad-edge neighbours and back onto the surface, a few sweeps: the surface quads
  // even out, and with them the padding hexes built on them.
  void SmoothOnSurface(const std::vector<SheetFace>& faces, const std::vector<std::uint32_t>& nodes,
                       const std::unordered_map<std::uint32_t, std::array<int, 3>>& node_solids,
                       const std::vector<Eigen::Vector3d>& target, const std::vector<char>& feature);

  // The general method's padding: every material next to a solid face is padded along the
  // whole connected part of its interface that the solid faces belong to (a padding sheet
  // must be closed or end on the domain box).
  void PadMaterials(const Incidence& inc, const std::vector<SheetFace>& solid_faces);

  // Whether the 3D method's patches get pillows: PatchPillows::kEachPatch, and padding on
  // (the pillows go around the padding hexes).
  bool PillowsRun() const {
    return options_.patch_pillows == PatchPillows::kEachPatch && options_.padding == PaddingLayers::kBothSides;
  }
  bool LocalPillowsRun() const {
    return options_.patch_pillows == PatchPillows::kAtReleasedEdgeNodes && options_.padding == PaddingLayers::kBothSides;
  }

  // PatchPillows::kEachPatch (and kAtReleasedEdgeNodes, with `only`), after the padding and
  // its untangling: `keys` are the 3D
  // interface quads as projected (before the padding), face_patch_ their patches. Patch by
  // patch (but those on an exact axis plane), the padding hexes on both sides of the patch's
  // quads are pillowed (PadSide on the faces bounding them, its copies then placed by
  // PlacePillowCopies); the copies that land on the interface (the ring's inner nodes) go onto
  // the patch and are smoothed along it, kPillowSmoothingSweeps times; the nodes of the
  // patches' borders go onto their feature edge. Run untangles again afterwards.
  static constexpr int kPillowSmoothingSweeps = 4;
  // `only`: when given, the quads of `keys` to pillow (one flag per key); the others are not.
  void PillowPatches(const std::vector<FaceKey>& keys, const std::vector<char>* only = nullptr);

  // PatchPillows::kAtReleasedEdgeNodes: where its pillow goes, the nodes of fig_.released_nodes
  // and (LocalPillowsAt::kReleasedNodesAndCutTurns) the corners corners_cut_ took off edges.
  std::vector<std::uint32_t> LocalPillowSeeds() const;
  // The flags of `keys` (as PillowPatches') whose quads have a node of `seeds`, or share a
  // node with such a quad (`rings` times).
  std::vector<char> QuadsAtNodes(const std::vector<FaceKey>& keys, const std::vector<std::uint32_t>& seeds,
                                 int rings) const;

  // Where PillowPatches' copies go: the pillow (PadSide) made the hexes from hexes_before on
  // and the nodes from nodes_before on, its copies.
  void PlacePillowCopies(std::size_t hexes_before, std::size_t nodes_before);

  // The 3D method leaves hexes folded where the staircase met a sharp edge obliquely (quads
  // that straddle the edge or crowd against it). Untangling by descent on the nodes of the
  // hexes whose scaled Jacobian is below kUntangleBelow: a node inside one material moves
  // freely; a node on one 3D solid's surface (no plane to keep) moves along the surface's
  // tangent plane and is projected back onto the surface (so a node on a feature edge may
  // leave it); every other node stays. The energy is the sum over the node's hexes of the
  // squared shortfall of each corner's scaled Jacobian below kUntangleBelow (Knupp's
  // untangling idea, on the scale-free corner measure); a move is kept only when the energy
  // falls and the worst of the node's hexes does not get worse. ImproveQuality goes on from here.
  // The threshold is the aim (0.5), not just 0: on nine tilted cylinders
  // (bench/tilted_cylinders.py; bench/results/2026-12-15-tilted-cylinders.txt) 0.2 leaves as
  // many inverted hexes as 0.5 and minima near 0.25 instead of 0.5 where none is inverted;
  // higher thresholds cost two to ten times the time and move rim nodes off the rims.
  // (UntangleRounds.) Untangle3D: with FeatureNodes::kReleaseWherePoor, the nodes on sharp
  // edges are held first
  // and only those of hexes still below retry_below are then let go (those of the hexes
  // around them when that lets none go), up to kReleaseStages times, each untangling again:
  // an edge is rounded only where holding it fails.
  static constexpr int kReleaseStages = 4;
  void Untangle3D(const std::vector<int>& general);

  double HexSJ(std::uint32_t h) const {
    std::array<Eigen::Vector3d, 8> c;
    for (int k = 0; k < 8; ++k) c[k] = Pos(mesh_.xyz, mesh_.hexes[8 * h + k]);
    return ScaledJacobian(c);
  }

  // The worst scaled Jacobian of the hexes at node v.
  double WorstAt(const Incidence& inc, std::uint32_t v) const {
    double m = 1.0;
    for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it) m = std::min(m, HexSJ(*it));
    return m;
  }

  // Whether fitting changed hex h or moved one of its nodes.
  bool Touched(std::uint32_t h) const {
    if (changed_hex_[h]) return true;
    for (int c = 0; c < 8; ++c)
      if (moved_node_[mesh_.hexes[8 * h + c]]) return true;
    return false;
  }

  // After untangling that let nodes on sharp edges go (kReleaseWherePoor, kFree): each goes
  // back onto its edge (the closest point) where the hexes at it then stay at or above
  // retry_below (or no worse than they were), two passes in node order; the edge nodes left
  // off their edge are counted (FitFigures::feature_nodes_released). Corners are not moved.
  void ReturnToEdges();
  // Whether node v (projected onto `solid`) lies inside that solid's surface alone: not an
  // outline corner of the 2.5D method, on no domain side, rectilinear interface or exact
  // plane of the solid (Constraints), and every interface face at v is the solid's.
  bool OnlyOnSurfaceOf(const Incidence& inc, std::uint32_t v, int solid) const;
  // Whether the hexes at node v are of more than one material.
  bool MixedAt(const Incidence& inc, std::uint32_t v) const {
    for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it)
      if (mesh_.hex_material[*it] != mesh_.hex_material[*inc.begin(v)]) return true;
    return false;
  }
  // FitFigures::surface_nodes: the projected nodes OnlyOnSurfaceOf their solid that are on
  // no sharp edge (fewer than two patches) and were not released from one.
  void CollectSurfaceNodes(const Incidence& inc);
  // FitFigures::edge_slides (CollectSurfaceNodes calls it): the nodes on one sharp edge (two
  // patches) that OnlyOnSurfaceOf their solid, released or not, with the piece of their edge
  // within kEdgeWindow local sizes, reaching at most half way to the piece's corners.
  void CollectEdgeSlides(const Incidence& inc);

  // Descent on the nodes of the touched hexes below untangle_below; the surface nodes of the
  // bodies in `sliding` slide along their surfaces (feature nodes along their edges).
  void UntangleRounds(const std::vector<int>& sliding);

  // The quads of the hexes that changed are made anew; the others are kept.
  void RebuildQuads(const Incidence& inc);

  std::size_t TagIndex(int id) const {
    for (std::size_t t = 0; t < mesh_.boundary_tags.size(); ++t)
      if (mesh_.boundary_tags[t].id == id) return t;
    return 0;
  }

  std::string RegionName(int m) const {
    for (const Region& r : mesh_.regions)
      if (r.material == m) return r.name;
    if (m == model_.domain.material && !model_.domain.name.empty()) return model_.domain.name;
    for (const Body& b : model_.bodies)
      if (b.material == m && !b.name.empty()) return b.name;
    return "material " + std::to_string(m);
  }

  int NextTagId() const {
    int id = 0;
    for (const BoundaryTag& t : mesh_.boundary_tags) id = std::max(id, t.id);
    return id + 1;
  }

  int SideTag(int side) {
    static const char* kSideName[6] = {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};
    for (const BoundaryTag& t : mesh_.boundary_tags)
      if (t.side == side) return t.id;
    const int id = NextTagId();
    mesh_.boundary_tags.push_back({id, kSideName[side], side, 0, 0});
    return id;
  }

  int InterfaceTag(int a, int b) {
    for (const BoundaryTag& t : mesh_.boundary_tags)
      if (t.side < 0 && t.material_a == a && t.material_b == b) return t.id;
    const int id = NextTagId();
    mesh_.boundary_tags.push_back({id, RegionName(a) + "|" + RegionName(b), -1, a, b});
    return id;
  }

  void AddQuad(int tag, const FaceKey& q) {
    mesh_.quads.insert(mesh_.quads.end(), q.begin(), q.end());
    mesh_.quad_tag.push_back(tag);
  }

  void Measure(const Incidence& inc);

  HexMesh& mesh_;
  const Model& model_;
  const PreparedSolids& solids_;
  const FitOptions& options_;
  const RunContext& ctx_;
  FitFigures fig_;
  std::size_t hexes_before_ = 0, nodes_before_ = 0;
  std::vector<double> original_xyz_;
  std::vector<std::uint32_t> original_conn_;
  std::unique_ptr<Incidence> original_inc_;
  std::vector<int> owner_;
  std::vector<std::uint32_t> source_;  // per hex: the hex as built it was made from
  std::unordered_map<std::uint32_t, int> padded_;  // node -> sheets it was padded on
  std::vector<char> changed_hex_, moved_node_;
  std::vector<int> solid_of_face_;
  std::unordered_map<std::uint32_t, double> local_size_;
  std::unordered_map<std::uint32_t, std::vector<int>> on_patches_;  // SnapToFeatures: node -> its patches
  bool true_normals_ = false;  // PadSide sets surface nodes' copies off along SurfaceNormalAt
  double depth_fraction_ = 0.0;  // PadSide's copies within this of their hexes' depth (0: no limit)
  std::unordered_map<std::uint32_t, int> projected_;  // node -> the solid it was projected onto
  std::unordered_set<std::uint32_t> released_;  // Untangle3D: nodes on sharp edges let go (kReleaseWherePoor)
  std::vector<std::uint32_t> corners_cut_;      // SnapToFeatures' middle corners put onto a patch
  std::unordered_set<std::uint32_t> outline_corner_nodes_;  // SnapToOutlineCorners': they stay when untangling
  std::unordered_map<int, SurfaceFeatures> features_;  // per solid of the 3D method
  std::vector<int> face_patch_;  // SnapToFeatures: per 3D solid face, its patch (-1: no sharp edges)
};

}  // namespace hexmesh::fit_detail
