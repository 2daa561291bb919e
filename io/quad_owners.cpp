// Which hex face each boundary quad is, for face-based outputs (Abaqus element surfaces).
#include <algorithm>
#include <array>
#include <unordered_map>

#include "core/hex_numbering.h"
#include "io/writer_internal.h"

namespace hexmesh::io::internal {

namespace {

// Abaqus C3D8 element faces S1..S6 by their 1-based node numbers, as the Abaqus manual
// lists them (C3D8 numbers its nodes like the canonical order, 1-based).
constexpr std::array<std::array<int, 4>, 6> kAbaqusC3D8Faces = {{
    {1, 2, 3, 4}, {5, 8, 7, 6}, {1, 5, 6, 2}, {2, 6, 7, 3}, {3, 7, 8, 4}, {4, 8, 5, 1}}};

constexpr int CanonicalFaceMask(int f) {
  int mask = 0;
  for (int c : hex::kFaceCorners[f]) mask |= 1 << c;
  return mask;
}

constexpr int AbaqusFaceMask(int s) {
  int mask = 0;
  for (int n : kAbaqusC3D8Faces[s]) mask |= 1 << (n - 1);
  return mask;
}

constexpr int AbaqusNumberOf(int face) {
  for (int s = 0; s < 6; ++s) {
    if (AbaqusFaceMask(s) == CanonicalFaceMask(face)) return s + 1;
  }
  return 0;
}

constexpr bool EveryFaceHasADistinctLabel() {
  int seen = 0;
  for (int f = 0; f < hex::kFaces; ++f) {
    const int s = AbaqusNumberOf(f);
    if (s == 0 || (seen & (1 << s)) != 0) return false;
    seen |= 1 << s;
  }
  return true;
}
static_assert(EveryFaceHasADistinctLabel(),
              "Abaqus C3D8 faces must be the canonical hex faces (hex_numbering.h)");

using Key = std::array<std::uint32_t, 4>;

Key Sorted(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
  Key k{a, b, c, d};
  std::sort(k.begin(), k.end());
  return k;
}

}  // namespace

int AbaqusFaceNumber(int face) { return AbaqusNumberOf(face); }

Result<std::vector<QuadOwner>> FindQuadOwners(const HexMesh& mesh) {
  const std::size_t nodes = mesh.node_count();
  const std::size_t hexes = mesh.hex_count();
  // Node -> incident hexes, compressed rows.
  std::vector<std::uint32_t> start(nodes + 1, 0);
  for (std::uint32_t n : mesh.hexes) ++start[n + 1];
  for (std::size_t i = 0; i < nodes; ++i) start[i + 1] += start[i];
  std::vector<std::uint32_t> incident(mesh.hexes.size());
  {
    std::vector<std::uint32_t> next(start.begin(), start.end() - 1);
    for (std::size_t h = 0; h < hexes; ++h) {
      for (int c = 0; c < 8; ++c) incident[next[mesh.hexes[8 * h + c]]++] = static_cast<std::uint32_t>(h);
    }
  }
  std::unordered_map<int, const BoundaryTag*> tags;
  for (const BoundaryTag& t : mesh.boundary_tags) tags.emplace(t.id, &t);

  std::vector<QuadOwner> owners(mesh.quad_count());
  for (std::size_t q = 0; q < mesh.quad_count(); ++q) {
    const std::uint32_t* qn = &mesh.quads[4 * q];
    const Key key = Sorted(qn[0], qn[1], qn[2], qn[3]);
    auto tag_it = tags.find(mesh.quad_tag[q]);
    if (tag_it == tags.end()) {
      return Internal("mesh: quad " + std::to_string(q) + " has tag " +
                      std::to_string(mesh.quad_tag[q]) + " which is not listed");
    }
    const BoundaryTag& tag = *tag_it->second;
    const bool interface = tag.side < 0;
    bool found = false;
    for (std::uint32_t i = start[qn[0]]; i < start[qn[0] + 1] && !found; ++i) {
      const std::uint32_t h = incident[i];
      if (interface && mesh.hex_material[h] != tag.material_a) continue;
      const std::uint32_t* hn = &mesh.hexes[8 * static_cast<std::size_t>(h)];
      for (int f = 0; f < hex::kFaces; ++f) {
        const auto& fc = hex::kFaceCorners[f];
        if (Sorted(hn[fc[0]], hn[fc[1]], hn[fc[2]], hn[fc[3]]) == key) {
          owners[q] = {h, f};
          found = true;
          break;
        }
      }
    }
    if (!found) {
      std::string msg = "mesh: boundary quad " + std::to_string(q) + " (tag '" + TagName(tag) +
                        "') is not a face of any hex";
      if (interface) msg += " of material " + std::to_string(tag.material_a);
      return Internal(msg);
    }
  }
  return owners;
}

}  // namespace hexmesh::io::internal
