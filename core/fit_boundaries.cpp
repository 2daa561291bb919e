// FitBoundaries: labels hexes by the solids, pads and projects the interfaces onto the true
// surfaces (see fit_boundaries.h for the steps).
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
#include <memory>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/Geometry>

#include "core/body_geometry.h"
#include "core/hex_numbering.h"
#include "core/parallel.h"
#include "core/quality.h"

namespace hexmesh {
namespace {

constexpr std::uint32_t kNone = 0xffffffffu;
constexpr int kDomainOwner = -1;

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

FaceKey FaceNodes(const std::vector<std::uint32_t>& conn, std::uint32_t h, int f) {
  const auto& fc = hex::kFaceCorners[f];
  return {conn[8 * h + fc[0]], conn[8 * h + fc[1]], conn[8 * h + fc[2]], conn[8 * h + fc[3]]};
}

FaceKey Sorted(FaceKey k) {
  std::sort(k.begin(), k.end());
  return k;
}

// The hex other than h that has all four nodes of face f of h, or kNone (a domain face).
std::uint32_t FaceNeighbour(const std::vector<std::uint32_t>& conn, const Incidence& inc, std::uint32_t h, int f) {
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
std::vector<int> GroupsAtNode(const std::vector<std::uint32_t>& conn, const Incidence& inc, std::uint32_t v,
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

Eigen::Vector3d Pos(const std::vector<double>& xyz, std::uint32_t v) {
  return {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]};
}

Eigen::Vector3d Centroid(const HexMesh& mesh, std::uint32_t h) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int k = 0; k < 8; ++k) c += Pos(mesh.xyz, mesh.hexes[8 * h + k]);
  return c / 8.0;
}

// The face's axis plane (axis and coordinate) when its 4 nodes share a coordinate exactly.
bool FacePlane(const std::vector<double>& xyz, const FaceKey& q, int* axis, double* coord) {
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
bool CornersOnTheirBounds(const std::array<Eigen::Vector3d, 8>& p) {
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

// A solid whose surface is a prism along `axis` (caps at low and high, walls parallel to the
// axis within the tolerance): fitted in 2.5D, see ExtrudedSheet.
struct Extrusion {
  int axis = 2;
  double low = 0.0, high = 0.0;
};

std::optional<Extrusion> DetectExtrusion(const SolidIndex& index, double tolerance_deg) {
  const TriangleSurface& s = index.surface();
  const Box& b = index.bounds();
  const double sin_tol = std::sin(tolerance_deg * 3.14159265358979323846 / 180.0);
  for (int a = 0; a < 3; ++a) {
    const double lo = b.min[a], hi = b.max[a];
    bool ok = true;
    for (std::size_t t = 0; t < s.triangle_count() && ok; ++t) {
      const Eigen::Vector3d p0 = s.vertex(s.triangles[3 * t]), p1 = s.vertex(s.triangles[3 * t + 1]),
                            p2 = s.vertex(s.triangles[3 * t + 2]);
      if ((p0[a] == lo && p1[a] == lo && p2[a] == lo) || (p0[a] == hi && p1[a] == hi && p2[a] == hi)) continue;
      const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
      ok = std::abs(n[a]) <= sin_tol * n.norm();
    }
    if (ok) return Extrusion{a, lo, hi};
  }
  return std::nullopt;
}

// True when every triangle lies in one of the solid's exact axis face planes: the solid is
// rectilinear after all (a box from an STL file) and labelling alone meshes it exactly.
bool AllFacesOnExactPlanes(const PreparedSolid& solid) {
  const TriangleSurface& s = solid.index->surface();
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    bool on = false;
    for (const AxisFacePlane& p : solid.face_planes) {
      if (!p.exact) continue;
      on = s.vertices[3 * s.triangles[3 * t] + p.axis] == p.coordinate &&
           s.vertices[3 * s.triangles[3 * t + 1] + p.axis] == p.coordinate &&
           s.vertices[3 * s.triangles[3 * t + 2] + p.axis] == p.coordinate;
      if (on) break;
    }
    if (!on) return false;
  }
  return true;
}

// Sharp features of a solid's surface for the 3D method: patches are the triangles joined
// across edges whose normals differ by less than kSharpAngleDeg (the dihedral angle
// below about 150 degrees is a normal difference above 30); the edges between patches are the
// feature edges.
constexpr double kSharpAngleDeg = 30.0;

struct SurfaceFeatures {
  std::vector<int> patch;                     // per triangle
  std::vector<std::vector<std::uint32_t>> patch_triangles;
  struct Edge {
    std::uint32_t a, b;  // vertices
    int pa, pb;          // patches, pa < pb
  };
  std::vector<Edge> sharp;
  bool any() const { return !sharp.empty(); }
};

SurfaceFeatures FindFeatures(const TriangleSurface& s) {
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

int LocalFaceOf(const std::vector<std::uint32_t>& conn, std::uint32_t h, const FaceKey& sorted_key) {
  for (int g = 0; g < 6; ++g)
    if (Sorted(FaceNodes(conn, h, g)) == sorted_key) return g;
  return -1;
}

}  // namespace

bool UsesGeneralMethod(const PreparedSolids& solids) {
  for (const auto& s : solids.by_body)
    if (s && !AllFacesOnExactPlanes(*s) && !DetectExtrusion(*s->index, 0.5)) return true;
  return false;
}

namespace {

class Fitter {
 public:
  Fitter(HexMesh& mesh, const Model& model, const PreparedSolids& solids, const FitOptions& options,
         const RunContext& ctx)
      : mesh_(mesh), model_(model), solids_(solids), options_(options), ctx_(ctx) {}

  Result<FitFigures> Run() {
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& s : solids_.by_body)
      if (s) {
        ++fig_.solids;
        fig_.max_tessellation_deviation = std::max(fig_.max_tessellation_deviation, s->tessellation_deviation);
      }
    if (fig_.solids == 0) return fig_;
    ctx_.report("fit", 0.0, "labelling hexes");
    hexes_before_ = mesh_.hex_count();
    nodes_before_ = mesh_.node_count();
    original_xyz_ = mesh_.xyz;
    original_conn_ = mesh_.hexes;
    changed_hex_.assign(mesh_.hex_count(), 0);
    source_.resize(mesh_.hex_count());
    for (std::size_t h = 0; h < source_.size(); ++h) source_[h] = static_cast<std::uint32_t>(h);
    moved_node_.assign(mesh_.node_count(), 0);
    if (auto s = Label(); !s) return s.error();
    extrusion_.assign(solids_.by_body.size(), std::nullopt);
    for (std::size_t b = 0; b < solids_.by_body.size(); ++b)
      if (const PreparedSolid* solid = solids_.by_body[b].get()) extrusion_[b] = DetectExtrusion(*solid->index, 0.5);
    // The solids, in body order: extruded ones in 2.5D, the others in 3D afterwards.
    std::vector<int> general;
    for (std::size_t b = 0; b < solids_.by_body.size(); ++b) {
      const PreparedSolid* solid = solids_.by_body[b].get();
      if (solid == nullptr || AllFacesOnExactPlanes(*solid)) continue;
      if (ctx_.cancelled()) return Cancelled("cancelled while fitting boundaries");
      ctx_.report("fit", 0.2 + 0.5 * b / solids_.by_body.size(), "fitting " + model_.bodies[b].name);
      if (extrusion_[b]) ExtrudedSheet(static_cast<int>(b), *extrusion_[b]);
      else general.push_back(static_cast<int>(b));
    }
    if (!general.empty()) {
      Unpinch(general);
      Incidence inc(mesh_.hexes, mesh_.node_count());
      std::vector<SheetFace> faces = FindSolidFaces(inc, general);
      fig_.interface_quads += faces.size();
      Project3D(inc, faces);
      if (options_.padding == PaddingLayers::kBothSides) PadMaterials(inc, faces);
      if (options_.untangling == Untangling::kPoorHexes) Untangle3D(general);
    } else if (options_.untangling == Untangling::kPoorHexes &&
               options_.extruded_untangling == ExtrudedUntangling::kOn) {
      // The 2.5D method's hexes: nodes inside a material move, and the walls' nodes slide
      // along their walls (those on a cap plane, a rectilinear interface or a domain side stay).
      std::vector<int> extruded;
      for (std::size_t b = 0; b < extrusion_.size(); ++b)
        if (extrusion_[b]) extruded.push_back(static_cast<int>(b));
      UntangleRounds(extruded);
      fig_.extruded_untangled = true;
    }
    if (ctx_.cancelled()) return Cancelled("cancelled while fitting boundaries");
    ctx_.report("fit", 0.8, "rebuilding boundary quads");
    fig_.padding_hexes = mesh_.hex_count() - hexes_before_;
    Incidence inc(mesh_.hexes, mesh_.node_count());
    RebuildQuads(inc);
    Measure(inc);
    fig_.features_held = fig_.feature_nodes_released == 0;  // set by ReturnToEdges alone
    fig_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ctx_.report("fit", 1.0, "done");
    return fig_;
  }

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
  void Unpinch(const std::vector<int>& general) {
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

  // Step 1: the hexes whose centroid lies in a solid's bounds get the owner of their centroid.
  Status Label() {
    const std::size_t n = mesh_.hex_count();
    owner_.assign(n, kUnknownOwner);
    std::vector<Box> bounds;
    for (const auto& s : solids_.by_body)
      if (s) bounds.push_back(s->index->bounds());
    std::vector<std::uint64_t> relabelled(8, 0);
    std::atomic<bool> stop{false};
    detail::ParallelChunks(n, [&](int chunk, std::size_t begin, std::size_t end) {
      for (std::size_t h = begin; h < end; ++h) {
        if (((h - begin) & 0xfff) == 0 && ctx_.cancelled()) {
          stop = true;
          return;
        }
        const Eigen::Vector3d c = Centroid(mesh_, static_cast<std::uint32_t>(h));
        bool near = false;
        for (const Box& b : bounds) {
          bool in = true;
          for (int a = 0; a < 3 && in; ++a) in = c[a] >= b.min[a] && c[a] <= b.max[a];
          near = near || in;
        }
        if (!near) continue;
        const int owner = OwnerAt(c);
        owner_[h] = owner;
        const int m = MaterialOf(owner);
        if (m != mesh_.hex_material[h]) {
          mesh_.hex_material[h] = m;
          changed_hex_[h] = 1;
          ++relabelled[chunk];
        }
      }
    });
    if (stop) return Cancelled("cancelled while labelling hexes");
    for (auto r : relabelled) fig_.hexes_relabelled += r;
    return {};
  }

  // Mean length of the hex edges at node v, as built: the local size.
  double LocalSize(std::uint32_t v) {
    auto it = local_size_.find(v);
    if (it != local_size_.end()) return it->second;
    if (v >= nodes_before_) return 0.0;
    if (!original_inc_) original_inc_ = std::make_unique<Incidence>(original_conn_, nodes_before_);
    double sum = 0.0;
    int count = 0;
    for (const std::uint32_t* h = original_inc_->begin(v); h != original_inc_->end(v); ++h) {
      const std::uint32_t* hv = &original_conn_[8 * *h];
      int c = 0;
      while (c < 7 && hv[c] != v) ++c;
      for (int k : hex::kCornerFrame[c]) {
        sum += (Pos(original_xyz_, hv[k]) - Pos(original_xyz_, v)).norm();
        ++count;
      }
    }
    const double size = count > 0 ? sum / count : 0.0;
    local_size_[v] = size;
    return size;
  }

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
                             bool with_solid_planes = true) const {
    NodeConstraint con;
    const Box& dom = model_.domain.box;
    const Eigen::Vector3d p = Pos(mesh_.xyz, v);
    for (int a = 0; a < 3; ++a)
      if (p[a] == dom.min[a] || p[a] == dom.max[a]) con.Add(a, p[a]);
    bool in_plane = true;
    int plane_axis = -1, solid_faces = 0;
    for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it) {
      const std::uint32_t h = *it;
      for (int f = 0; f < 6; ++f) {
        const FaceKey q = FaceNodes(mesh_.hexes, h, f);
        if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
        const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, h, f);
        if (o == kNone || mesh_.hex_material[o] == mesh_.hex_material[h] || o < h) continue;
        int axis = -1;
        double c = 0.0;
        const bool planar = FacePlane(mesh_.xyz, q, &axis, &c);
        const int later = std::max(OwnerConst(h), OwnerConst(o));
        if (SolidOf(later) == nullptr) {
          if (planar) con.Add(axis, c);  // a rectilinear interface stays on its plane
          continue;
        }
        ++solid_faces;
        if (planar && IsExactFacePlane(later, axis, c)) {
          if (with_solid_planes) con.Add(axis, c);
          if (plane_axis < 0) plane_axis = axis;
          if (plane_axis != axis) in_plane = false;
        } else {
          in_plane = false;
        }
      }
    }
    if (solid_faces_in_one_plane) *solid_faces_in_one_plane = in_plane && plane_axis >= 0 && solid_faces > 0;
    return con;
  }

  // The extruded solid's region widened along its axis by one and a half hex layers beyond the
  // caps: its boundary is the padding sheet. Inside the caps' range the sheet runs along the
  // solid's walls; beyond them it runs on through the neighbouring material and closes across
  // the axis, so the sheet turns at the caps' rims with a layer of hexes whose face lies in the
  // cap plane: the rim (a feature edge) is kept, and no hex has two faces on the walls.
  void ExtrudedSheet(int body, const Extrusion& e) {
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
      if (other == nullptr || static_cast<int>(t) == body || !extrusion_[t]) continue;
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
        if (!(c[a] > e.low - reach * ext && c[a] < e.high + reach * ext)) continue;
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
    std::vector<char> feature(wall_nodes.size(), 0);
    const double tol = 1e-12 * (bounds.max - bounds.min).norm();
    detail::ParallelChunks(wall_nodes.size(), [&](int, std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        const std::uint32_t v = wall_nodes[i];
        const Eigen::Vector3d p = Pos(mesh_.xyz, v);
        Eigen::Vector3d rim = p;
        rim[a] = e.low;  // the walls' cross-section: the rim of the low cap
        const std::optional<SurfacePoint> on_rim = index.ClosestInPlane(rim, a, e.low);
        if (on_rim && on_rim->distance <= tol) {  // on a wall already (a straight one)
          target[i] = p;
          continue;
        }
        // Off the walls: the node keeps its domain sides and rectilinear interfaces, but not
        // the planes of the solid's own straight walls (it is not on them).
        NodeConstraint all = Constraints(inc, v, nullptr, false), con;
        for (int k = 0; k < all.count; ++k)
          if (all.axis[k] != a) con.Add(all.axis[k], all.coord[k]);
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
    for (std::size_t i = 0; i < wall_nodes.size(); ++i) {
      const std::uint32_t v = wall_nodes[i];
      // Past the caps the move tapers off: the full way on the cap planes (their rims stay
      // round), none from one local size beyond them on (a node moved the full way there
      // makes a fin of the hex that has three corners on the walls' extension).
      const Eigen::Vector3d p = Pos(mesh_.xyz, v);
      const double beyond = std::max(e.low - p[a], p[a] - e.high);
      if (tapered && beyond > 0) target[i] = p + std::max(0.0, 1.0 - beyond / LocalSize(v)) * (target[i] - p);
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

  // A padding layer on one side of a sheet: `faces` (hex, local face) are the sheet's faces
  // seen from that side, `side(h)` tells whether hex h is on it. The nodes of the faces get a
  // copy each, which the side's hexes use from now on, and every face becomes a hex between
  // the copies and the original nodes (which stay with the other side). The copies are set
  // off the sheet into the side by padding_offset times the local size.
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
      NodeConstraint con;
      {
        const Box& dom = model_.domain.box;
        const Eigen::Vector3d p = Pos(mesh_.xyz, v);
        for (int a = 0; a < 3; ++a)
          if (p[a] == dom.min[a] || p[a] == dom.max[a]) con.Add(a, p[a]);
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
          // copy would land past the cell's far side.
          double dg = delta;
          if (depth_fraction_ > 0)
            for (std::size_t i = 0; i < hs.size(); ++i) {
              if (group[i] != g) continue;
              const std::uint32_t* hv = &mesh_.hexes[8 * hs[i]];
              int c = 0;
              while (c < 7 && hv[c] != v) ++c;
              double depth = 0.0;
              for (int k : hex::kCornerFrame[c]) depth = std::max(depth, (s - Pos(mesh_.xyz, hv[k])).dot(nrm));
              if (depth > 0) dg = std::min(dg, depth_fraction_ * depth);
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
  std::vector<SheetFace> FindSolidFaces(const Incidence& inc, const std::vector<int>& solids) {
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

  // Every node of the faces moves onto its solid's surface, kept on the planes it must stay on
  // (domain sides, rectilinear interfaces, the solid's own exact planar faces).
  void Project3D(const Incidence& inc, const std::vector<SheetFace>& faces) {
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

  const SurfaceFeatures& FeaturesOf(int solid) {
    auto it = features_.find(solid);
    if (it == features_.end()) it = features_.emplace(solid, FindFeatures(SolidOf(solid)->index->surface())).first;
    return it->second;
  }

  // The outward unit normal of the true surface at surface node v of the 3D method: the sum
  // of the normals of the patches it lies on (their nearest triangles; a node on a sharp edge
  // lies on two), among those SnapToFeatures gave it and the nearest triangle's (smoothing may
  // have moved it since); none for nodes not projected onto a 3D solid.
  std::optional<Eigen::Vector3d> SurfaceNormalAt(std::uint32_t v) {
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

  // The point of the feature edges between patches pa and pb closest to p (none when they
  // share no sharp edge; the first of equally near ones).
  std::optional<Eigen::Vector3d> NearestOnFeature(int solid, int pa, int pb, const Eigen::Vector3d& p) {
    const SurfaceFeatures& f = FeaturesOf(solid);
    const TriangleSurface& s = SolidOf(solid)->index->surface();
    double best = std::numeric_limits<double>::infinity();
    std::optional<Eigen::Vector3d> q;
    for (const auto& e : f.sharp) {
      if (!((e.pa == pa && e.pb == pb) || (e.pa == pb && e.pb == pa))) continue;
      const Eigen::Vector3d a = s.vertex(e.a), b = s.vertex(e.b), d = b - a;
      const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
      const Eigen::Vector3d x = a + t * d;
      if ((x - p).squaredNorm() < best) best = (x - p).squaredNorm(), q = x;
    }
    return q;
  }

  // The same, p when none.
  Eigen::Vector3d ClosestOnFeature(int solid, int pa, int pb, const Eigen::Vector3d& p) {
    return NearestOnFeature(solid, pa, pb, p).value_or(p);
  }

  // The point of patch `patch` of the solid's surface closest to p.
  Eigen::Vector3d ClosestOnPatch(int solid, int patch, const Eigen::Vector3d& p) {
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

  // Sharp features of the 3D method's solids: every solid face (quad) takes the patch of the
  // surface nearest its centre; a node whose quads all belong to one patch is kept on that
  // patch, a node between two patches goes onto the feature edges between them, a node of
  // three or more onto the nearest corner where their feature edges meet. So fitted nodes land
  // on sharp edges and corners rather than across them.
  void SnapToFeatures(const std::vector<SheetFace>& faces, const std::vector<std::uint32_t>& nodes,
                      const std::unordered_map<std::uint32_t, std::array<int, 3>>& node_solids,
                      const std::vector<char>& constrained, std::vector<char>& feature) {
    std::unordered_map<std::uint32_t, std::vector<int>> patches;  // node -> patches of its quads
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const int solid = solid_of_face_[i];
      if (!FeaturesOf(solid).any()) continue;
      const FaceKey q = FaceNodes(mesh_.hexes, faces[i].in_hex, faces[i].in_face);
      const Eigen::Vector3d c = 0.25 * (Pos(mesh_.xyz, q[0]) + Pos(mesh_.xyz, q[1]) + Pos(mesh_.xyz, q[2]) + Pos(mesh_.xyz, q[3]));
      const int patch = FeaturesOf(solid).patch[SolidOf(solid)->index->Closest(c).triangle];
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
    // the feature runs along the quad's other corners there.
    std::unordered_map<std::uint32_t, std::size_t> slot;
    for (std::size_t i = 0; i < nodes.size(); ++i) slot[nodes[i]] = i;
    for (std::size_t i = 0; i < faces.size(); ++i) {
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
        break;
      }
    }
    for (std::size_t i = 0; i < nodes.size(); ++i)
      if (feature[i] && !constrained[i] && patches.count(nodes[i])) ++fig_.feature_nodes;
    SpreadAlongFeatures(faces, node_solids, slot, constrained, feature);
  }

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

  // The projected staircase leaves uneven quads on the surface (their corners crowd where the
  // staircase turned). Each free surface node (one solid, no plane to keep) moves towards the
  // mean of its quad-edge neighbours and back onto the surface, a few sweeps: the surface quads
  // even out, and with them the padding hexes built on them.
  void SmoothOnSurface(const std::vector<SheetFace>& faces, const std::vector<std::uint32_t>& nodes,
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

  // The general method's padding: every material next to a solid face is padded along the
  // whole connected part of its interface that the solid faces belong to (a padding sheet
  // must be closed or end on the domain box).
  void PadMaterials(const Incidence& inc, const std::vector<SheetFace>& solid_faces) {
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
  void Untangle3D(const std::vector<int>& general) {
    UntangleRounds(general);
    if (options_.feature_nodes == FeatureNodes::kFree) ReturnToEdges();
    if (options_.feature_nodes != FeatureNodes::kReleaseWherePoor) return;
    const Incidence inc(mesh_.hexes, mesh_.node_count());
    auto release = [&](std::uint32_t v) {
      const auto on = on_patches_.find(v);
      return on != on_patches_.end() && on->second.size() >= 2 && projected_.count(v) && released_.insert(v).second;
    };
    for (int stage = 0; stage < kReleaseStages; ++stage) {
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
  void ReturnToEdges() {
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
    for (std::uint32_t v : edge_nodes) {
      Eigen::Vector3d q;
      fig_.feature_nodes_released += off_edge(v, &q);
    }
  }

  // Descent on the nodes of the touched hexes below untangle_below; the surface nodes of the
  // bodies in `sliding` slide along their surfaces (feature nodes along their edges).
  void UntangleRounds(const std::vector<int>& sliding) {
    const double kUntangleBelow = options_.untangle_below;
    const Incidence inc(mesh_.hexes, mesh_.node_count());
    std::vector<char> slides(model_.bodies.size(), 0);
    for (int b : sliding) slides[b] = 1;
    // Untangling energy of the hexes at v: the squared shortfall of every corner's scaled
    // Jacobian below kUntangleBelow (0 for a hex whose corners all reach it).
    auto energy_at = [&](std::uint32_t v) {
      double e = 0.0;
      for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it) {
        const std::uint32_t* hv = &mesh_.hexes[8 * *it];
        for (int c = 0; c < 8; ++c) {
          const Eigen::Vector3d o = Pos(mesh_.xyz, hv[c]);
          // Edges shorter than a tenth of the corner's mean edge count as that long, so
          // a collapsed edge (two nodes on one point) still has a gradient that parts them.
          Eigen::Vector3d ed[3];
          double len[3], mean = 0.0;
          for (int k = 0; k < 3; ++k) {
            ed[k] = Pos(mesh_.xyz, hv[hex::kCornerFrame[c][k]]) - o;
            len[k] = ed[k].norm();
            mean += len[k] / 3;
          }
          for (int k = 0; k < 3; ++k) ed[k] /= std::max({len[k], 0.1 * mean, 1e-300});
          const double shortfall = kUntangleBelow - ed[0].dot(ed[1].cross(ed[2]));
          if (shortfall > 0) e += shortfall * shortfall;
        }
      }
      return e;
    };
    enum class Freedom { kFixed, kFree, kOnSurface };
    std::unordered_map<std::uint32_t, Freedom> freedom;
    auto classify = [&](std::uint32_t v) {
      const Eigen::Vector3d p = Pos(mesh_.xyz, v);
      const Box& dom = model_.domain.box;
      for (int a = 0; a < 3; ++a)
        if (p[a] == dom.min[a] || p[a] == dom.max[a]) return Freedom::kFixed;
      bool one = true;
      for (const std::uint32_t* it = inc.begin(v); it != inc.end(v) && one; ++it)
        one = mesh_.hex_material[*it] == mesh_.hex_material[*inc.begin(v)];
      if (one) return Freedom::kFree;
      auto pr = projected_.find(v);
      if (pr == projected_.end() || !slides[pr->second]) return Freedom::kFixed;
      if (Constraints(inc, v, nullptr).count > 0) return Freedom::kFixed;
      // Only nodes of one solid's surface: every interface face at v is that solid's.
      for (const std::uint32_t* it = inc.begin(v); it != inc.end(v); ++it)
        for (int f = 0; f < 6; ++f) {
          const FaceKey q = FaceNodes(mesh_.hexes, *it, f);
          if (q[0] != v && q[1] != v && q[2] != v && q[3] != v) continue;
          const std::uint32_t o = FaceNeighbour(mesh_.hexes, inc, *it, f);
          if (o == kNone || mesh_.hex_material[o] == mesh_.hex_material[*it]) continue;
          if (std::max(OwnerConst(*it), OwnerConst(o)) != pr->second) return Freedom::kFixed;
        }
      return Freedom::kOnSurface;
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
        bool gained = false;
        double energy = 0.0, drop = 0.0;  // over the sweep's nodes: before their move, and its fall
        std::fill(next.begin(), next.end(), 0);
        for (std::size_t wi = 0; wi < work.size(); ++wi) {
          if (!active[wi]) continue;
          const std::uint32_t v = work[wi];
          auto fr = freedom.find(v);
          if (fr == freedom.end()) fr = freedom.emplace(v, classify(v)).first;
          if (fr->second == Freedom::kFixed) continue;
          const double e0 = energy_at(v);
          if (e0 == 0.0) continue;  // every corner of its hexes reaches kUntangleBelow
          energy += e0;
          const double worst0 = WorstAt(inc, v);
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
            const double ep = energy_at(v);
            mesh_.xyz[3 * v + a] = start[a] - dh;
            const double em = energy_at(v);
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
              const double e1 = energy_at(v);
              if (e1 < e0 - 1e-12 && WorstAt(inc, v) >= worst0) {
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

  // The quads of the hexes that changed are made anew; the others are kept.
  void RebuildQuads(const Incidence& inc) {
    std::vector<char> in_t(mesh_.hex_count(), 0);
    for (std::size_t h = 0; h < mesh_.hex_count(); ++h) in_t[h] = changed_hex_[h];
    for (std::size_t v = 0; v < mesh_.node_count(); ++v)
      if (moved_node_[v])
        for (const std::uint32_t* it = inc.begin(static_cast<std::uint32_t>(v)); it != inc.end(static_cast<std::uint32_t>(v)); ++it)
          in_t[*it] = 1;
    // Relabelled hexes' neighbours.
    {
      std::vector<char> mark(mesh_.node_count(), 0);
      for (std::size_t h = 0; h < hexes_before_; ++h)
        if (changed_hex_[h])
          for (int c = 0; c < 8; ++c) mark[mesh_.hexes[8 * h + c]] = 1;
      for (std::size_t v = 0; v < mesh_.node_count(); ++v)
        if (mark[v])
          for (const std::uint32_t* it = inc.begin(static_cast<std::uint32_t>(v)); it != inc.end(static_cast<std::uint32_t>(v)); ++it)
            in_t[*it] = 1;
    }
    // Old faces of the touched hexes (as built) that two of them share or that lie on the box.
    // (Sorted lists rather than hash maps: a few hundred thousand faces, scanned once.)
    std::vector<FaceKey> old_faces;
    for (std::size_t h = 0; h < hexes_before_; ++h)
      if (in_t[h])
        for (int f = 0; f < 6; ++f) old_faces.push_back(Sorted(FaceNodes(original_conn_, static_cast<std::uint32_t>(h), f)));
    std::sort(old_faces.begin(), old_faces.end());
    auto old_count = [&](const FaceKey& k) {
      const auto range = std::equal_range(old_faces.begin(), old_faces.end(), k);
      return static_cast<int>(range.second - range.first);
    };
    std::vector<std::uint32_t> kept_quads;
    std::vector<std::int32_t> kept_tags;
    for (std::size_t q = 0; q < mesh_.quad_count(); ++q) {
      const FaceKey k = Sorted({mesh_.quads[4 * q], mesh_.quads[4 * q + 1], mesh_.quads[4 * q + 2], mesh_.quads[4 * q + 3]});
      const int count = old_count(k);
      if (count == 2 || (count == 1 && mesh_.boundary_tags[TagIndex(mesh_.quad_tag[q])].side >= 0)) continue;
      for (int c = 0; c < 4; ++c) kept_quads.push_back(mesh_.quads[4 * q + c]);
      kept_tags.push_back(mesh_.quad_tag[q]);
    }
    struct Side {
      FaceKey key;
      std::uint32_t hex;
      int face;
      bool operator<(const Side& o) const { return key < o.key; }
    };
    std::vector<Side> faces;
    for (std::size_t h = 0; h < mesh_.hex_count(); ++h)
      if (in_t[h])
        for (int f = 0; f < 6; ++f)
          faces.push_back({Sorted(FaceNodes(mesh_.hexes, static_cast<std::uint32_t>(h), f)), static_cast<std::uint32_t>(h), f});
    std::sort(faces.begin(), faces.end());
    std::vector<std::pair<int, FaceKey>> side_faces;
    std::vector<std::pair<std::pair<int, int>, FaceKey>> interface_faces;
    const Box& dom = model_.domain.box;
    for (std::size_t i = 0; i < faces.size();) {
      if (i + 1 < faces.size() && faces[i + 1].key == faces[i].key) {
        const Side& a = faces[i];
        const Side& b = faces[i + 1];
        const int ma = mesh_.hex_material[a.hex], mb = mesh_.hex_material[b.hex];
        if (ma != mb) {
          const Side& low = ma < mb ? a : b;
          interface_faces.push_back({{std::min(ma, mb), std::max(ma, mb)}, FaceNodes(mesh_.hexes, low.hex, low.face)});
        }
        i += 2;
        continue;
      }
      // Seen once: on the domain box, or shared with an untouched hex (its quad was kept).
      const FaceKey q = FaceNodes(mesh_.hexes, faces[i].hex, faces[i].face);
      ++i;
      int axis = -1;
      double c = 0.0;
      if (!FacePlane(mesh_.xyz, q, &axis, &c)) continue;
      if (c == dom.min[axis]) side_faces.push_back({2 * axis, q});
      else if (c == dom.max[axis]) side_faces.push_back({2 * axis + 1, q});
    }
    std::sort(side_faces.begin(), side_faces.end());
    std::sort(interface_faces.begin(), interface_faces.end());
    mesh_.quads = std::move(kept_quads);
    mesh_.quad_tag = std::move(kept_tags);
    for (const auto& [s, q] : side_faces) AddQuad(SideTag(s), q);
    for (const auto& [pair, q] : interface_faces) AddQuad(InterfaceTag(pair.first, pair.second), q);
    std::vector<char> present;
    for (std::int32_t m : mesh_.hex_material) {
      if (m >= static_cast<int>(present.size())) present.resize(m + 1, 0);
      present[m] = 1;
    }
    std::vector<Region> regions;
    for (int m = 0; m < static_cast<int>(present.size()); ++m)
      if (present[m]) regions.push_back({m, RegionName(m)});
    mesh_.regions = std::move(regions);
  }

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

  void Measure(const Incidence& inc) {
    // Interface nodes: projected nodes that hexes of two materials share.
    for (const auto& [v, solid] : projected_) {
      bool two = false;
      const std::uint32_t* b = inc.begin(v);
      for (const std::uint32_t* it = b; it != inc.end(v) && !two; ++it) two = mesh_.hex_material[*it] != mesh_.hex_material[*b];
      if (!two) continue;
      ++fig_.interface_nodes;
      const double d = SolidOf(solid)->index->Closest(Pos(mesh_.xyz, v)).distance;
      fig_.max_distance = std::max(fig_.max_distance, d);
      const double size = LocalSize(v);
      if (size > 0) fig_.max_distance_relative = std::max(fig_.max_distance_relative, d / size);
    }
    double min_sj = 1.0;
    for (std::uint32_t h = 0; h < mesh_.hex_count(); ++h) {
      if (!Touched(h)) continue;
      const double sj = HexSJ(h);
      min_sj = std::min(min_sj, sj);
      fig_.inverted_after_fit += sj <= 0.0;
    }
    fig_.min_sj_after_fit = min_sj;
  }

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
  std::vector<std::optional<Extrusion>> extrusion_;  // per body: how a solid is extruded, if it is
  std::unordered_map<std::uint32_t, double> local_size_;
  std::unordered_map<std::uint32_t, std::vector<int>> on_patches_;  // SnapToFeatures: node -> its patches
  bool true_normals_ = false;  // PadSide sets surface nodes' copies off along SurfaceNormalAt
  double depth_fraction_ = 0.0;  // PadSide's copies within this of their hexes' depth (0: no limit)
  std::unordered_map<std::uint32_t, int> projected_;  // node -> the solid it was projected onto
  std::unordered_set<std::uint32_t> released_;  // Untangle3D: nodes on sharp edges let go (kReleaseWherePoor)
  std::unordered_map<int, SurfaceFeatures> features_;  // per solid of the 3D method
};

}  // namespace

Result<FitFigures> FitBoundaries(HexMesh& mesh, const Model& model, const PreparedSolids& solids,
                                 const FitOptions& options, const RunContext& ctx) {
  if (!(options.padding_offset > 0 && options.padding_offset < 1))
    return InvalidArgument("fit padding offset must be in (0, 1) (got " + std::to_string(options.padding_offset) + ")");
  if (!(options.extruded_padding_depth >= 0 && options.extruded_padding_depth < 1))
    return InvalidArgument("fit extruded padding depth must be in [0, 1) (got " +
                           std::to_string(options.extruded_padding_depth) + ")");
  if (options.smoothing_sweeps < 0)
    return InvalidArgument("fit smoothing sweeps must be >= 0 (got " + std::to_string(options.smoothing_sweeps) + ")");
  for (const FitAttempt& a : options.retries)
    if (!(a.untangle_below > 0 && a.untangle_below <= 1))
      return InvalidArgument("fit retry untangling threshold must be in (0, 1] (got " + std::to_string(a.untangle_below) + ")");
  if (!(options.untangle_below > 0 && options.untangle_below <= 1))
    return InvalidArgument("fit untangling threshold must be in (0, 1] (got " + std::to_string(options.untangle_below) + ")");
  // Retries only where the 3D method runs (its attempts differ in more than the untangling
  // threshold) and the first attempt leaves its worst hex below retry_below; the input mesh
  // is kept for them.
  const bool may_retry = options.untangling == Untangling::kPoorHexes && !options.retries.empty() &&
                         UsesGeneralMethod(solids);
  std::optional<HexMesh> input;
  if (may_retry) input = mesh;
  Result<FitFigures> best = Fitter(mesh, model, solids, options, ctx).Run();
  auto good = [&](const FitFigures& f) { return f.inverted_after_fit == 0 && f.min_sj_after_fit >= options.retry_below; };
  // Done when the best attempt meets the bar with every edge node on its edge, or meets it
  // with some let go and the next attempt would not hold them (none left, or kFree). (An
  // attempt that lets nodes go where poor hexes stay includes the attempt that holds them:
  // its first untangling is that one, so there is no holding attempt to make apart.)
  auto done = [&](const FitFigures& f, std::size_t next) {
    return good(f) && (f.feature_nodes_released == 0 || next >= options.retries.size() ||
                       options.retries[next].feature_nodes == FeatureNodes::kFree);
  };
  // Fewer inverted hexes, then meeting the bar, then fewer edge nodes off their edges (when
  // both meet it), then the higher minimum.
  auto better = [&](const FitFigures& r, const FitFigures& b) {
    if (r.inverted_after_fit != b.inverted_after_fit) return r.inverted_after_fit < b.inverted_after_fit;
    if (good(r) != good(b)) return good(r);
    if (good(r) && r.feature_nodes_released != b.feature_nodes_released)
      return r.feature_nodes_released < b.feature_nodes_released;
    return r.min_sj_after_fit > b.min_sj_after_fit;
  };
  if (!best || !may_retry || done(*best, 0)) {
    if (best) best->attempts = 1;
    return best;
  }
  std::uint64_t attempts = 1;
  double seconds = best->seconds;
  for (std::size_t i = 0; i < options.retries.size(); ++i) {
    const FitAttempt& a = options.retries[i];
    FitOptions again = options;
    again.untangle_below = a.untangle_below;
    again.unpinch = a.unpinch;
    again.padding_normals = a.padding_normals;
    again.feature_nodes = a.feature_nodes;
    HexMesh trial = *input;
    Result<FitFigures> r = Fitter(trial, model, solids, again, ctx).Run();
    ++attempts;
    if (!r) return r;
    seconds += r->seconds;
    if (better(*r, *best)) {
      best = std::move(r);
      mesh = std::move(trial);
    }
    if (done(*best, i + 1)) break;
  }
  best->attempts = attempts;
  best->seconds = seconds;
  return best;
}

}  // namespace hexmesh
