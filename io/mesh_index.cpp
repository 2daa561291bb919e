// Mesh checks, element grouping and names shared by the writers.
#include <cctype>
#include <cmath>
#include <string>
#include <unordered_map>

#include "io/writer_internal.h"

namespace hexmesh::io::internal {

namespace {

// Counting sort of element indices by their group index (stable, so ascending per group).
Groups GroupBy(const std::vector<std::int32_t>& group_of, std::size_t groups) {
  Groups g;
  g.begin.assign(groups + 1, 0);
  for (std::int32_t k : group_of) ++g.begin[static_cast<std::size_t>(k) + 1];
  for (std::size_t k = 0; k < groups; ++k) g.begin[k + 1] += g.begin[k];
  g.members.resize(group_of.size());
  std::vector<std::size_t> next(g.begin.begin(), g.begin.end() - 1);
  for (std::size_t i = 0; i < group_of.size(); ++i) {
    g.members[next[static_cast<std::size_t>(group_of[i])]++] = static_cast<std::uint32_t>(i);
  }
  return g;
}

// Maps each value to the index of its key in `keys`; kInternal naming `what` otherwise.
Result<std::vector<std::int32_t>> IndexOf(const std::vector<std::int32_t>& values,
                                          const std::unordered_map<int, std::int32_t>& keys,
                                          const char* what, const char* key_name) {
  std::vector<std::int32_t> out(values.size());
  int last_value = 0;
  std::int32_t last_index = -1;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (last_index < 0 || values[i] != last_value) {
      auto it = keys.find(values[i]);
      if (it == keys.end()) {
        return Internal("mesh: " + std::string(what) + " " + std::to_string(i) + " has " +
                        key_name + " " + std::to_string(values[i]) + " which is not listed");
      }
      last_value = values[i];
      last_index = it->second;
    }
    out[i] = last_index;
  }
  return out;
}

Status CheckConnectivity(const std::vector<std::uint32_t>& conn, std::size_t per_element,
                         std::size_t elements, std::size_t nodes, const char* what) {
  if (conn.size() != per_element * elements) {
    return Internal("mesh: " + std::string(what) + " connectivity has " +
                    std::to_string(conn.size()) + " entries for " + std::to_string(elements) +
                    " elements");
  }
  for (std::size_t i = 0; i < conn.size(); ++i) {
    if (conn[i] >= nodes) {
      return Internal("mesh: " + std::string(what) + " " + std::to_string(i / per_element) +
                      " uses node " + std::to_string(conn[i]) + " of " +
                      std::to_string(nodes));
    }
  }
  return {};
}

}  // namespace

Result<MeshIndex> IndexMesh(const HexMesh& mesh) {
  if (mesh.xyz.size() % 3 != 0) {
    return Internal("mesh: xyz has " + std::to_string(mesh.xyz.size()) +
                    " values, not a multiple of 3");
  }
  for (std::size_t i = 0; i < mesh.xyz.size(); ++i) {
    if (!std::isfinite(mesh.xyz[i])) {
      return Internal("mesh: node " + std::to_string(i / 3) + " has a non-finite coordinate");
    }
  }
  const std::size_t nodes = mesh.node_count();
  if (mesh.hex_count() > 0xffffffffu - mesh.quad_count()) {
    return Internal("mesh: too many elements");
  }
  if (auto s = CheckConnectivity(mesh.hexes, 8, mesh.hex_count(), nodes, "hex"); !s) return s.error();
  if (auto s = CheckConnectivity(mesh.quads, 4, mesh.quad_count(), nodes, "quad"); !s) return s.error();
  if (nodes > 0 && mesh.regions.empty()) return Internal("mesh: nodes but no regions");

  std::unordered_map<int, std::int32_t> region_index;
  for (std::size_t r = 0; r < mesh.regions.size(); ++r) {
    const int m = mesh.regions[r].material;
    if (m < 1) return Internal("mesh: region material " + std::to_string(m) + " is not >= 1");
    if (!region_index.emplace(m, static_cast<std::int32_t>(r)).second) {
      return Internal("mesh: region material " + std::to_string(m) + " listed twice");
    }
  }
  std::unordered_map<int, std::int32_t> tag_index;
  for (std::size_t t = 0; t < mesh.boundary_tags.size(); ++t) {
    const int id = mesh.boundary_tags[t].id;
    if (id < 1) return Internal("mesh: boundary tag id " + std::to_string(id) + " is not >= 1");
    if (!tag_index.emplace(id, static_cast<std::int32_t>(t)).second) {
      return Internal("mesh: boundary tag id " + std::to_string(id) + " listed twice");
    }
  }

  auto hex_region = IndexOf(mesh.hex_material, region_index, "hex", "material");
  if (!hex_region) return hex_region.error();
  auto quad_tag = IndexOf(mesh.quad_tag, tag_index, "quad", "tag");
  if (!quad_tag) return quad_tag.error();

  MeshIndex index;
  index.hexes_by_region = GroupBy(*hex_region, mesh.regions.size());
  index.quads_by_tag = GroupBy(*quad_tag, mesh.boundary_tags.size());
  return index;
}

std::string RegionName(const Region& region) {
  return region.name.empty() ? "material_" + std::to_string(region.material) : region.name;
}

std::string TagName(const BoundaryTag& tag) {
  return tag.name.empty() ? "boundary_" + std::to_string(tag.id) : tag.name;
}

std::string AbaqusName(const std::string& name) {
  std::string out;
  out.reserve(name.size() + 2);
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    out.push_back(std::isalnum(u) && u < 128 ? c : '_');
  }
  if (out.empty() || !std::isalpha(static_cast<unsigned char>(out[0]))) out.insert(0, "N_");
  if (out.size() > 80) out.resize(80);
  return out;
}

}  // namespace hexmesh::io::internal
