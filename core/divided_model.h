// The divided rectangular model (DRM) of the paper: planes along each axis cut the domain
// into blocks, each block owned by one material.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace hexmesh {

struct AxisPlanes {
  std::vector<double> planes;   // strictly increasing, planes.front()/back() = domain bounds
  std::vector<int> divisions;   // divisions[i] >= 1: base cells from planes[i] to planes[i+1]
};

struct DividedModel {
  std::array<AxisPlanes, 3> axes;  // x, y, z
  // One material id per block, x fastest, then y, then z:
  // index = i + nx * (j + ny * k), n* = planes.size() - 1.
  std::vector<int> block_material;

  std::size_t blocks(int axis) const { return axes[axis].planes.empty() ? 0 : axes[axis].planes.size() - 1; }
};

}  // namespace hexmesh
