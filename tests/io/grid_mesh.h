// Hand-made HexMeshes for the writer tests: structured grids built here, independently of
// the meshing core (only its types and the canonical numbering table are used).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/hex_mesh.h"
#include "core/hex_numbering.h"

namespace hexmesh::testing {

// A grid with planes xs, ys, zs (cells between consecutive planes); cell (i, j, k) gets
// material_of(i, j, k). Region names come from `names` (material -> name). Boundary tags:
// ids 1..6 for the domain sides xmin..zmax (every side gets a tag), then one tag per pair
// of touching materials a < b, named "<name a>|<name b>", in order of (a, b).
inline HexMesh MakeGridMesh(const std::vector<double>& xs, const std::vector<double>& ys,
                            const std::vector<double>& zs,
                            const std::function<int(int, int, int)>& material_of,
                            const std::map<int, std::string>& names) {
  HexMesh mesh;
  const int nx = static_cast<int>(xs.size()) - 1;
  const int ny = static_cast<int>(ys.size()) - 1;
  const int nz = static_cast<int>(zs.size()) - 1;
  auto node = [&](int i, int j, int k) {
    return static_cast<std::uint32_t>(i + (nx + 1) * (j + (ny + 1) * k));
  };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        mesh.xyz.push_back(xs[i]);
        mesh.xyz.push_back(ys[j]);
        mesh.xyz.push_back(zs[k]);
      }
  auto cell = [&](int i, int j, int k) { return i + nx * (j + ny * k); };
  std::map<int, bool> used;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        for (int c = 0; c < hex::kCorners; ++c) {
          const auto& r = hex::kCornerRef[c];
          mesh.hexes.push_back(node(i + r[0], j + r[1], k + r[2]));
        }
        const int m = material_of(i, j, k);
        mesh.hex_material.push_back(m);
        used[m] = true;
      }
  auto name_of = [&names](int m) {
    auto it = names.find(m);
    return it != names.end() ? it->second : "m" + std::to_string(m);
  };
  for (const auto& [m, unused] : used) mesh.regions.push_back({m, name_of(m)});
  const char* side_names[6] = {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};
  for (int s = 0; s < 6; ++s) mesh.boundary_tags.push_back({s + 1, side_names[s], s, 0, 0});

  std::map<std::pair<int, int>, int> interface_tag;
  std::vector<std::pair<std::array<std::uint32_t, 4>, std::pair<int, int>>> interfaces;
  const int n[3] = {nx, ny, nz};
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int h = cell(i, j, k);
        for (int f = 0; f < hex::kFaces; ++f) {
          const int axis = f / 2;
          const int dir = f % 2 == 0 ? -1 : 1;
          std::array<std::uint32_t, 4> quad;
          for (int c = 0; c < 4; ++c) quad[c] = mesh.hexes[8 * h + hex::kFaceCorners[f][c]];
          int nb[3] = {i, j, k};
          nb[axis] += dir;
          if (nb[axis] < 0 || nb[axis] >= n[axis]) {
            mesh.quads.insert(mesh.quads.end(), quad.begin(), quad.end());
            mesh.quad_tag.push_back(f + 1);
            continue;
          }
          const int a = mesh.hex_material[h];
          const int b = mesh.hex_material[cell(nb[0], nb[1], nb[2])];
          if (a < b) interfaces.push_back({quad, {a, b}});  // from a's side: normal a -> b
        }
      }
  int next_id = 7;
  for (const auto& [quad, ab] : interfaces) interface_tag.emplace(ab, 0);
  for (auto& [ab, id] : interface_tag) {
    id = next_id++;
    mesh.boundary_tags.push_back(
        {id, name_of(ab.first) + "|" + name_of(ab.second), -1, ab.first, ab.second});
  }
  for (const auto& [quad, ab] : interfaces) {
    mesh.quads.insert(mesh.quads.end(), quad.begin(), quad.end());
    mesh.quad_tag.push_back(interface_tag.at(ab));
  }
  return mesh;
}

// The 2 x 1 x 1 mesh of the unit tests: hex 0 = [0,1]^3 material 1 "core", hex 1 =
// [1,2]x[0,1]^2 material 2 "air"; 10 domain quads (tags 1..6) and one interface quad
// (tag 7 "core|air", on hex 0's +x face).
inline HexMesh MakeTwoHexMesh() {
  return MakeGridMesh({0, 1, 2}, {0, 1}, {0, 1}, [](int i, int, int) { return i + 1; },
                      {{1, "core"}, {2, "air"}});
}

}  // namespace hexmesh::testing
