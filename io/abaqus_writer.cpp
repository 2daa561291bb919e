// Abaqus .inp writer: nodes, C3D8 elements, an element set per region and an element-face
// surface per boundary tag.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <set>
#include <string>

#include "io/mesh_writers.h"
#include "io/writer_internal.h"

namespace hexmesh::io {

namespace {

using internal::OutBuffer;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Abaqus labels are case-insensitive: the first label keeps its name, a later one equal
// to a taken label gets "_<id>" (and, should that be taken too, more "_<id>").
std::string UniqueLabel(const std::string& name, int id, std::set<std::string>& taken) {
  std::string label = internal::AbaqusName(name);
  while (taken.count(Lower(label)) != 0) {
    const std::string suffix = "_" + std::to_string(id);
    if (label.size() + suffix.size() > 80) label.resize(80 - suffix.size());
    label += suffix;
  }
  taken.insert(Lower(label));
  return label;
}

// An element set: one GENERATE line for an arithmetic run, else 16 numbers a line.
void WriteElset(OutBuffer& b, const std::string& label, const std::uint32_t* hexes,
                std::size_t n) {
  b.Text("*ELSET, ELSET=");
  b.Text(label);
  bool run = n >= 2;
  for (std::size_t i = 2; i < n && run; ++i) run = hexes[i] - hexes[i - 1] == hexes[1] - hexes[0];
  if (run) {
    b.Text(", GENERATE\n");
    b.UInt(std::uint64_t{hexes[0]} + 1);
    b.Text(", ");
    b.UInt(std::uint64_t{hexes[n - 1]} + 1);
    b.Text(", ");
    b.UInt(std::uint64_t{hexes[1]} - hexes[0]);
    b.Char('\n');
    return;
  }
  b.Char('\n');
  for (std::size_t i = 0; i < n; ++i) {
    b.UInt(std::uint64_t{hexes[i]} + 1);
    const bool line_end = i + 1 == n || (i + 1) % 16 == 0;
    b.Text(line_end ? "\n" : ", ");
  }
}

}  // namespace

Status WriteAbaqusInp(std::ostream& out, const HexMesh& mesh) {
  auto indexed = internal::IndexMesh(mesh);
  if (!indexed) return indexed.error();
  const internal::MeshIndex& index = *indexed;
  auto owners = internal::FindQuadOwners(mesh);
  if (!owners) return owners.error();

  OutBuffer b(out);
  b.Text("*HEADING\n");
  b.Text("hexmesh all-hexahedral mesh\n");
  b.Text("** nodes ");
  b.UInt(mesh.node_count());
  b.Text(", hexes ");
  b.UInt(mesh.hex_count());
  b.Text(", boundary quads ");
  b.UInt(mesh.quad_count());
  b.Char('\n');

  b.Text("*NODE\n");
  const double* xyz = mesh.xyz.data();
  b.FormatItems(mesh.node_count(), 21 + 3 * 26 + 1, [xyz](std::size_t i, char* p) {
    p = std::to_chars(p, p + 20, std::uint64_t{i} + 1).ptr;
    for (int a = 0; a < 3; ++a) {
      *p++ = ',';
      *p++ = ' ';
      p = std::to_chars(p, p + 24, xyz[3 * i + a]).ptr;
    }
    *p++ = '\n';
    return p;
  });

  b.Text("*ELEMENT, TYPE=C3D8\n");
  const std::uint32_t* hexes = mesh.hexes.data();
  b.FormatItems(mesh.hex_count(), 9 * 22 + 1, [hexes](std::size_t h, char* p) {
    p = std::to_chars(p, p + 20, std::uint64_t{h} + 1).ptr;
    for (int c = 0; c < 8; ++c) {
      *p++ = ',';
      *p++ = ' ';
      p = std::to_chars(p, p + 20, std::uint64_t{hexes[8 * h + c]} + 1).ptr;
    }
    *p++ = '\n';
    return p;
  });

  std::set<std::string> taken;
  for (std::size_t r = 0; r < mesh.regions.size(); ++r) {
    const Region& region = mesh.regions[r];
    const std::string label = UniqueLabel(internal::RegionName(region), region.material, taken);
    if (index.hexes_by_region.size(r) == 0) continue;
    b.Text("** material ");
    b.Int(region.material);
    b.Text(": ELSET=");
    b.Text(label);
    b.Char('\n');
    WriteElset(b, label, index.hexes_by_region.data(r), index.hexes_by_region.size(r));
  }

  for (std::size_t t = 0; t < mesh.boundary_tags.size(); ++t) {
    const BoundaryTag& tag = mesh.boundary_tags[t];
    const std::string label = UniqueLabel(internal::TagName(tag), tag.id, taken);
    if (index.quads_by_tag.size(t) == 0) continue;
    b.Text("*SURFACE, TYPE=ELEMENT, NAME=");
    b.Text(label);
    b.Char('\n');
    const std::uint32_t* quads = index.quads_by_tag.data(t);
    for (std::size_t i = 0; i < index.quads_by_tag.size(t); ++i) {
      const internal::QuadOwner& owner = (*owners)[quads[i]];
      b.UInt(std::uint64_t{owner.hex} + 1);
      b.Text(", S");
      b.Int(internal::AbaqusFaceNumber(owner.face));
      b.Char('\n');
    }
  }
  return b.Finish();
}

}  // namespace hexmesh::io
