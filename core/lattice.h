// Integer lattice keys. Every node of a hexmesh mesh lies on the refinement lattice: per axis,
// base cell b and offset f in [0, R) with R = 3^(levels + 3) (the deepest tree level's cells
// split in thirds twice more, the resolution the transition templates need). Packing the
// three axis coordinates into one uint64 merges nodes exactly, never by an epsilon.
#pragma once

#include <array>
#include <cstdint>

namespace hexmesh::detail {

struct LatticePacking {
  std::array<int, 3> shift{};  // bit offset per axis
  std::uint64_t Pack(std::uint64_t x, std::uint64_t y, std::uint64_t z) const {
    return x | (y << shift[1]) | (z << shift[2]);
  }
  std::array<std::uint64_t, 3> Unpack(std::uint64_t key) const {
    const std::uint64_t mx = (std::uint64_t{1} << shift[1]) - 1;
    const std::uint64_t my = (std::uint64_t{1} << (shift[2] - shift[1])) - 1;
    return {key & mx, (key >> shift[1]) & my, key >> shift[2]};
  }
};

inline int BitsFor(std::uint64_t max_value) {
  int bits = 1;
  while (bits < 63 && (std::uint64_t{1} << bits) <= max_value) ++bits;
  return bits;
}

// Packing for coordinates in [0, extent[a]] per axis; returns false when they do not fit in
// 63 bits (the all-ones key is reserved by the hash containers).
inline bool MakePacking(const std::array<std::uint64_t, 3>& extent, LatticePacking* out) {
  const int bx = BitsFor(extent[0]), by = BitsFor(extent[1]), bz = BitsFor(extent[2]);
  if (bx + by + bz > 63) return false;
  out->shift = {0, bx, bx + by};
  return true;
}

inline std::uint64_t Pow3(int e) {
  std::uint64_t p = 1;
  for (int i = 0; i < e; ++i) p *= 3;
  return p;
}

}  // namespace hexmesh::detail
