// An all-hexahedral mesh with materials and tagged boundary quads. Connectivity is kept
// apart from positions; all arrays are flat for speed and for zero-copy writers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hexmesh {

// A material region: every hex with hex_material == material belongs to it.
struct Region {
  int material = 0;
  std::string name;
};

// A boundary tag: either one side of the domain box (side in 0..5 = -x,+x,-y,+y,-z,+z,
// materials 0) or the interface between two materials (side -1, material_a < material_b).
struct BoundaryTag {
  int id = 0;
  std::string name;  // "xmin".."zmax" or "<name a>|<name b>"
  int side = -1;
  int material_a = 0;
  int material_b = 0;
};

struct HexMesh {
  std::vector<double> xyz;             // 3 per node: x, y, z
  std::vector<std::uint32_t> hexes;    // 8 per hex, 0-based, canonical order (hex_numbering.h)
  std::vector<std::int32_t> hex_material;  // 1 per hex
  // Boundary quads, 4 per quad. Domain-side quads are oriented with the normal out of the
  // domain; interface quads with the normal pointing from material_a into material_b.
  std::vector<std::uint32_t> quads;
  std::vector<std::int32_t> quad_tag;  // 1 per quad: a BoundaryTag id
  std::vector<Region> regions;         // sorted by material id, only materials that have hexes
  std::vector<BoundaryTag> boundary_tags;  // sorted by id

  std::size_t node_count() const { return xyz.size() / 3; }
  std::size_t hex_count() const { return hex_material.size(); }
  std::size_t quad_count() const { return quad_tag.size(); }
  Eigen::Vector3d node(std::size_t i) const { return {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]}; }
};

}  // namespace hexmesh
