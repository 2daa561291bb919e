// Steps 5-6: every leaf's template becomes hexes; nodes are merged exactly through their
// lattice keys; the faces on the domain box and between materials become tagged quads.
#include <algorithm>
#include <chrono>
#include <string>
#include <map>
#include <unordered_map>

#include "core/hex_numbering.h"
#include "core/refinement_plan.h"
#include "core/transition_templates.h"

namespace hexmesh {
namespace {

using detail::Pow3;

struct FaceKeyHash {
  std::size_t operator()(const std::array<std::uint32_t, 4>& k) const {
    std::uint64_t h = 0;
    for (std::uint32_t v : k) h = detail::MixKey(h ^ v);
    return static_cast<std::size_t>(h);
  }
};

struct FaceSide {
  std::uint32_t hex;
  int face;
  int material;
};

const char* kSideName[6] = {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};

std::vector<Region> RegionsOf(const Model& model) {
  std::map<int, std::string> names;
  names[model.domain.material] = model.domain.name;
  for (const Body& b : model.bodies) names.emplace(b.material, b.name);  // first body names it
  std::vector<Region> out;
  for (auto& [id, name] : names) out.push_back({id, name.empty() ? "material " + std::to_string(id) : name});
  return out;
}

}  // namespace

Result<HexMesh> BuildMesh(const Model& model, const PlannedRefinement& planned, const RunContext& ctx) {
  const auto t_start = std::chrono::steady_clock::now();
  const RefinementPlan& plan = *planned.plan;
  const BaseGrid& grid = plan.grid;
  HexMesh mesh;
  const std::uint64_t total = plan.hexes;
  mesh.hexes.reserve(total * 8);
  mesh.hex_material.reserve(total);
  // A tree mesh has about as many nodes as hexes (one per cell corner, shared 8 ways).
  const std::size_t expected_nodes = static_cast<std::size_t>(total + total / 16 + 64);
  detail::FlatKeyMap node_of_key(expected_nodes);
  std::vector<std::uint64_t> node_keys;
  node_keys.reserve(expected_nodes);

  const std::uint64_t R = Pow3(plan.fine_exp);
  std::array<std::uint64_t, 3> extent{};
  std::array<std::vector<char>, 3> on_drm_plane;  // per base-grid plane: is it a DRM plane?
  for (int a = 0; a < 3; ++a) {
    extent[a] = static_cast<std::uint64_t>(grid.n[a]) * R;
    on_drm_plane[a].assign(grid.n[a] + 1, 0);
    for (int b = 1; b < grid.n[a]; ++b) on_drm_plane[a][b] = grid.interval_of_cell[a][b] != grid.interval_of_cell[a][b - 1];
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> boundary_cells;  // hex ranges
  constexpr std::size_t kCacheSize = 4096;
  std::vector<std::uint64_t> cache_key(kCacheSize, detail::FlatKeyMap::kEmpty);
  std::vector<std::uint32_t> cache_id(kCacheSize, 0);
  bool cancelled = false;
  std::uint64_t leaves_done = 0;
  ForEachLeaf(plan, [&](int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) {
    if (cancelled) return;
    if ((++leaves_done & 0xffff) == 0) {
      if (ctx.cancelled()) {
        cancelled = true;
        return;
      }
      ctx.report("build", static_cast<double>(mesh.hex_material.size()) / static_cast<double>(std::max<std::uint64_t>(total, 1)),
                 "making hexes");
    }
    const std::uint8_t mask = LeafCornerMask(plan, level, i, j, k);
    const std::uint64_t cell = Pow3(plan.fine_exp - level);      // cell size in node-lattice units
    const std::uint64_t unit = cell / kTemplateGrid;               // template unit in lattice units
    const std::uint64_t ox = i * cell, oy = j * cell, oz = k * cell;
    const int material = grid.MaterialOfBaseCell(static_cast<int>(ox / R), static_cast<int>(oy / R), static_cast<int>(oz / R));
    // Only hexes of cells that touch the domain box or a DRM plane can own boundary quads.
    bool touches = false;
    const std::uint64_t lo[3] = {ox, oy, oz};
    for (int a = 0; a < 3 && !touches; ++a) {
      const std::uint64_t c0 = lo[a], c1 = lo[a] + cell;
      touches = c0 == 0 || c1 == extent[a] || (c0 % R == 0 && on_drm_plane[a][c0 / R]) ||
                (c1 % R == 0 && on_drm_plane[a][c1 / R]);
    }
    if (touches) boundary_cells.push_back({static_cast<std::uint32_t>(mesh.hex_material.size()), 0});
    const TemplateMesh& t = TemplateIndexedMesh(mask);
    std::uint32_t ids[64];
    std::uint64_t keys[64];
    bool hit[64];
    const std::size_t count = t.nodes.size();
    for (std::size_t n = 0; n < count; ++n) {
      const auto& c = t.nodes[n];
      keys[n] = plan.node_packing.Pack(ox + c[0] * unit, oy + c[1] * unit, oz + c[2] * unit);
      // Neighbouring leaves in depth-first order share most nodes: a small direct-mapped
      // cache in front of the big table answers those; the rest are prefetched so that their
      // cache misses overlap.
      const std::size_t slot = detail::MixKey(keys[n]) & (kCacheSize - 1);
      hit[n] = cache_key[slot] == keys[n];
      if (hit[n]) {
        ids[n] = cache_id[slot];
      } else {
        node_of_key.Prefetch(keys[n]);
      }
    }
    for (std::size_t n = 0; n < count; ++n) {
      if (hit[n]) continue;
      bool inserted = false;
      ids[n] = node_of_key.FindOrInsert(keys[n], static_cast<std::uint32_t>(node_keys.size()), &inserted);
      if (inserted) node_keys.push_back(keys[n]);
      const std::size_t slot = detail::MixKey(keys[n]) & (kCacheSize - 1);
      cache_key[slot] = keys[n];
      cache_id[slot] = ids[n];
    }
    for (const auto& h : t.hexes) {
      for (int c = 0; c < 8; ++c) mesh.hexes.push_back(ids[h[c]]);
      mesh.hex_material.push_back(material);
    }
    if (touches) boundary_cells.back().second = static_cast<std::uint32_t>(mesh.hex_material.size());
  });
  if (cancelled) return Cancelled("cancelled while making hexes");
  if (mesh.hex_material.size() != total)
    return Internal("the refinement plan promised " + std::to_string(total) + " hexes but " +
                    std::to_string(mesh.hex_material.size()) + " were made");

  const auto t_hexes = std::chrono::steady_clock::now();
  node_of_key = detail::FlatKeyMap();  // not needed any more: free it before the positions
  cache_key = {};
  cache_id = {};
  // Positions: lattice coordinate -> base cell and offset -> the base grid's planes.
  ctx.report("build", 0.9, "placing nodes");
  mesh.xyz.resize(node_keys.size() * 3);
  for (std::size_t n = 0; n < node_keys.size(); ++n) {
    const auto c = plan.node_packing.Unpack(node_keys[n]);
    for (int a = 0; a < 3; ++a) {
      const std::uint64_t b = c[a] / R, f = c[a] % R;
      const auto& planes = grid.planes[a];
      mesh.xyz[3 * n + a] = f == 0 ? planes[b]
                                   : planes[b] + (planes[b + 1] - planes[b]) * static_cast<double>(f) / static_cast<double>(R);
    }
  }

  const auto t_nodes = std::chrono::steady_clock::now();
  // Boundary quads. A hex face lies on an axis plane when its 4 nodes share that lattice
  // coordinate. Domain sides are at 0 and the extent; material interfaces lie on DRM planes,
  // whose faces are paired by their sorted node ids.
  ctx.report("build", 0.95, "tagging boundary quads");
  std::vector<std::uint32_t> side_quads[6];
  std::unordered_map<std::array<std::uint32_t, 4>, FaceSide, FaceKeyHash> pending;
  std::map<std::pair<int, int>, std::vector<std::uint32_t>> interface_quads;
  for (const auto& [first, last] : boundary_cells) {
    for (std::size_t h = first; h < last; ++h) {
      const std::uint32_t* hv = &mesh.hexes[8 * h];
      for (int f = 0; f < 6; ++f) {
        const auto& fc = hex::kFaceCorners[f];
        std::array<std::uint64_t, 3> c0 = plan.node_packing.Unpack(node_keys[hv[fc[0]]]);
        int axis = -1;
        for (int a = 0; a < 3 && axis < 0; ++a) {
          bool flat = true;
          for (int q = 1; q < 4 && flat; ++q) flat = plan.node_packing.Unpack(node_keys[hv[fc[q]]])[a] == c0[a];
          if (flat) axis = a;
        }
        if (axis < 0) continue;
        const std::uint64_t coord = c0[axis];
        if (coord == 0 || coord == extent[axis]) {
          auto& out = side_quads[2 * axis + (coord == 0 ? 0 : 1)];
          for (int q = 0; q < 4; ++q) out.push_back(hv[fc[q]]);
          continue;
        }
        if (coord % R != 0 || !on_drm_plane[axis][coord / R]) continue;
        std::array<std::uint32_t, 4> key = {hv[fc[0]], hv[fc[1]], hv[fc[2]], hv[fc[3]]};
        std::sort(key.begin(), key.end());
        const FaceSide here{static_cast<std::uint32_t>(h), f, mesh.hex_material[h]};
        auto [it, fresh] = pending.emplace(key, here);
        if (fresh) continue;
        const FaceSide other = it->second;
        pending.erase(it);
        if (other.material == here.material) continue;
        const FaceSide& low = other.material < here.material ? other : here;
        const int hi_mat = std::max(other.material, here.material);
        auto& out = interface_quads[{low.material, hi_mat}];
        const auto& lfc = hex::kFaceCorners[low.face];
        for (int q = 0; q < 4; ++q) out.push_back(mesh.hexes[8 * low.hex + lfc[q]]);
      }
    }
  }
  if (!pending.empty())
    return Internal(std::to_string(pending.size()) + " hex faces inside the domain are used by only one hex (non-conforming mesh)");

  const auto t_faces = std::chrono::steady_clock::now();
  auto secs = [](auto a, auto b) { return std::to_string(std::chrono::duration<double>(b - a).count()); };
  ctx.note(LogLevel::kDebug, "build: hexes " + secs(t_start, t_hexes) + " s, positions " + secs(t_hexes, t_nodes) +
                                 " s, boundary quads " + secs(t_nodes, t_faces) + " s");
  mesh.regions.clear();
  for (const Region& r : RegionsOf(model))
    if (std::find(mesh.hex_material.begin(), mesh.hex_material.end(), r.material) != mesh.hex_material.end())
      mesh.regions.push_back(r);
  auto name_of = [&](int m) {
    for (const Region& r : mesh.regions)
      if (r.material == m) return r.name;
    return "material " + std::to_string(m);
  };
  int tag = 1;
  for (int s = 0; s < 6; ++s, ++tag) {
    mesh.boundary_tags.push_back({tag, kSideName[s], s, 0, 0});
    mesh.quads.insert(mesh.quads.end(), side_quads[s].begin(), side_quads[s].end());
    mesh.quad_tag.insert(mesh.quad_tag.end(), side_quads[s].size() / 4, tag);
  }
  for (auto& [pair, quads] : interface_quads) {
    mesh.boundary_tags.push_back({tag, name_of(pair.first) + "|" + name_of(pair.second), -1, pair.first, pair.second});
    mesh.quads.insert(mesh.quads.end(), quads.begin(), quads.end());
    mesh.quad_tag.insert(mesh.quad_tag.end(), quads.size() / 4, tag);
    ++tag;
  }
  ctx.report("build", 1.0, "done");
  return mesh;
}

}  // namespace hexmesh
