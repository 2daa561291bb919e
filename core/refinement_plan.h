// The refinement plan: the base grid (tensor product of the DRM intervals' divisions) and the
// balanced, template-closed 27-tree over it, stored as one hash set of split cells per level.
// A cell at level L is addressed by its integer coordinates on the level-L lattice (base cell
// index times 3^L plus the offset inside); it exists when L = 0 or its parent is split, and it
// is a leaf when it exists and is not split.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/flat_hash.h"
#include "core/lattice.h"
#include <Eigen/Core>

#include "core/pipeline.h"

namespace hexmesh {

struct BaseGrid {
  std::array<std::vector<double>, 3> planes;          // n[a] + 1 increasing coordinates per axis
  std::array<std::vector<int>, 3> interval_of_cell;   // base cell -> DRM interval index
  std::array<int, 3> n{};                              // base cells per axis
  std::array<std::size_t, 3> blocks{};                 // DRM intervals per axis
  std::vector<int> block_material;                     // DRM block materials (x fastest)

  int MaterialOfBaseCell(int i, int j, int k) const {
    const std::size_t bi = interval_of_cell[0][i], bj = interval_of_cell[1][j], bk = interval_of_cell[2][k];
    return block_material[bi + blocks[0] * (bj + blocks[1] * bk)];
  }
};

struct RefinementPlan {
  BaseGrid grid;
  int levels = 0;       // deepest level that may exist (cells of level `levels` are never split)
  int fine_exp = 3;     // node lattice: R = 3^fine_exp points per base cell and axis
  detail::LatticePacking cell_packing;   // level-local cell and corner coordinates
  detail::LatticePacking node_packing;   // node lattice coordinates
  std::vector<detail::FlatKeySet> split;  // split[L]: cells of level L that are split, L < levels
  std::vector<std::vector<std::uint64_t>> split_keys;  // the same cells, in insertion order
  // corners[L]: corners of split level-L cells (level-L lattice keys). A level-L leaf's corner
  // is marked (finer cells touch it) exactly when it is in this set.
  std::vector<detail::FlatKeySet> corners;
  std::uint64_t hexes = 0;

  std::uint64_t CellKey(std::uint64_t i, std::uint64_t j, std::uint64_t k) const {
    return cell_packing.Pack(i, j, k);
  }
  // Marks a cell as split (and its corners as marked); returns false when it already was.
  bool Split(int level, std::uint64_t key) {
    if (!split[level].Insert(key)) return false;
    split_keys[level].push_back(key);
    const auto c = cell_packing.Unpack(key);
    for (int d = 0; d < 8; ++d) corners[level].Insert(CellKey(c[0] + (d & 1), c[1] + ((d >> 1) & 1), c[2] + (d >> 2)));
    return true;
  }
  bool IsSplit(int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) const {
    return level < levels && split[level].Contains(CellKey(i, j, k));
  }
};

// Visits every leaf in a fixed order (base cells x fastest, then depth first, children x
// fastest), calling f(level, i, j, k). The order makes meshes reproducible.
template <class F>
void ForEachLeaf(const RefinementPlan& plan, F&& f) {
  struct Rec {
    const RefinementPlan& p;
    F& f;
    void Visit(int level, std::uint64_t i, std::uint64_t j, std::uint64_t k) {
      if (p.IsSplit(level, i, j, k)) {
        for (int c = 0; c < 27; ++c)
          Visit(level + 1, 3 * i + c % 3, 3 * j + (c / 3) % 3, 3 * k + c / 9);
      } else {
        f(level, i, j, k);
      }
    }
  } rec{plan, f};
  const auto& n = plan.grid.n;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) rec.Visit(0, i, j, k);
}

// The corner mask of a leaf: bit c (canonical corner c) set when that corner is a corner of a
// split cell of the same level, so finer cells touch it.
std::uint8_t LeafCornerMask(const RefinementPlan& plan, int level, std::uint64_t i, std::uint64_t j, std::uint64_t k);

// Physical box of a cell.
void CellBox(const RefinementPlan& plan, int level, std::uint64_t i, std::uint64_t j, std::uint64_t k,
             Eigen::Vector3d* lo, Eigen::Vector3d* hi);

}  // namespace hexmesh
