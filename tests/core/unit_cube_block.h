// A 2 x 2 x 2 block of unit cubes for the kernels kept while one node moves (NodeEnergy,
// NodeWorstJacobian): 27 nodes on the integer points of [0, 2]^3, 8 hexes in canonical
// numbering; node 13, the middle one at (1, 1, 1), is a corner of every hex.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace hexmesh::testing {

struct UnitCubeBlock {
  static constexpr std::uint32_t kMiddle = 13;
  std::vector<double> xyz;
  std::vector<std::uint32_t> hexes;
  std::vector<std::uint32_t> at_middle;  // the hexes at the middle node, once per corner at it

  UnitCubeBlock() {
    for (int z = 0; z < 3; ++z)
      for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 3; ++x) xyz.insert(xyz.end(), {double(x), double(y), double(z)});
    auto id = [](int x, int y, int z) { return static_cast<std::uint32_t>(x + 3 * y + 9 * z); };
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 2; ++x) {
          at_middle.push_back(static_cast<std::uint32_t>(hexes.size() / 8));
          hexes.insert(hexes.end(), {id(x, y, z), id(x + 1, y, z), id(x + 1, y + 1, z), id(x, y + 1, z),
                                     id(x, y, z + 1), id(x + 1, y, z + 1), id(x + 1, y + 1, z + 1), id(x, y + 1, z + 1)});
        }
  }
  std::uint32_t middle() const { return kMiddle; }
  Eigen::Vector3d Node(std::uint32_t v) const { return {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]}; }
  void Put(std::uint32_t v, const Eigen::Vector3d& p) {
    for (int a = 0; a < 3; ++a) xyz[3 * v + a] = p[a];
  }
};

}  // namespace hexmesh::testing
