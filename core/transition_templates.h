// Conforming 3-refinement transition templates for the 27-tree (vertex-based marking after
// Schneiders, "Refining quadrilateral and hexahedral element meshes", 1996; the 2D nine-tree
// counterparts are Fig. 4 of Nagakura et al. 2002). A leaf cell whose corners touch finer
// cells has those corners marked; the marks select a template:
//   no mark               -> the cell itself (1 hex)
//   1 corner              -> vertex template (4 hexes)
//   2 corners of an edge  -> edge template (11 hexes)
//   4 corners of a face   -> face template (22 hexes)
//   all 8                 -> 3 x 3 x 3 split (27 hexes)
// Any other pattern is illegal: the tree refines that cell instead (closure).
//
// Every face of a template shows a quad pattern that depends only on the marks of that face's
// four corners, so two cells sharing a face always agree (conformity), and an edge with one
// marked end is split at 1/3 from it, with both ends marked in thirds. The templates were
// derived for this project (tools/derive_templates.py holds the derivation and the choice of
// the free node heights, which maximizes the minimum scaled Jacobian: 0.476 for the edge
// template, 0.485 for the face template, 0.577 for the vertex template).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace hexmesh {

enum class TemplateKind { kPlain, kVertex, kEdge, kFace, kFull, kIllegal };

// Local coordinates of template nodes: integers in [0, kTemplateGrid]^3 over the cell.
inline constexpr int kTemplateGrid = 27;

struct LocalHex {
  std::array<std::array<int, 3>, 8> corner;  // canonical order (hex_numbering.h), positive volume
};

// Classification of a corner mask (bit c set = canonical corner c marked).
TemplateKind ClassifyCornerMask(std::uint8_t mask);

// The hexes that fill a cell with this corner mask, in its local coordinates, oriented with
// positive Jacobian. Empty for kIllegal.
const std::vector<LocalHex>& TemplateHexes(std::uint8_t mask);

// Number of hexes TemplateHexes(mask) holds (0 when illegal).
int TemplateHexCount(std::uint8_t mask);

// The same hexes as an indexed mesh: each distinct node once, hexes as indices into `nodes`
// (so a mesh builder looks each node up once per cell rather than once per hex corner).
struct TemplateMesh {
  std::vector<std::array<int, 3>> nodes;
  std::vector<std::array<std::uint16_t, 8>> hexes;
};
const TemplateMesh& TemplateIndexedMesh(std::uint8_t mask);

}  // namespace hexmesh
