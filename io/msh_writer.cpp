// Gmsh MSH 4.1 writer, ASCII and binary (host byte order, data size 8).
#include <algorithm>
#include <array>
#include <charconv>
#include <cstdint>
#include <limits>
#include <string>

#include "io/mesh_writers.h"
#include "io/writer_internal.h"

namespace hexmesh::io {

namespace {

using internal::Groups;
using internal::OutBuffer;

constexpr int kGmshHex = 5;
constexpr int kGmshQuad = 3;

struct BoundingBox {
  std::array<double, 6> v{0, 0, 0, 0, 0, 0};  // min x y z, max x y z
};

// Bounding box of the nodes of the elements in group g.
BoundingBox BoxOf(const HexMesh& mesh, const std::vector<std::uint32_t>& conn, int per,
                  const Groups& groups, std::size_t g) {
  BoundingBox box;
  if (groups.size(g) == 0) return box;
  std::array<double, 3> lo, hi;
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  const std::uint32_t* e = groups.data(g);
  for (std::size_t i = 0; i < groups.size(g); ++i) {
    const std::uint32_t* n = &conn[static_cast<std::size_t>(e[i]) * per];
    for (int c = 0; c < per; ++c) {
      const double* p = &mesh.xyz[3 * static_cast<std::size_t>(n[c])];
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], p[a]);
        hi[a] = std::max(hi[a], p[a]);
      }
    }
  }
  for (int a = 0; a < 3; ++a) {
    box.v[a] = lo[a];
    box.v[3 + a] = hi[a];
  }
  return box;
}

std::string QuotedName(std::string name) {
  for (char& c : name) {
    if (c == '"') c = '\'';
    if (c == '\n' || c == '\r') c = ' ';
  }
  return "\"" + name + "\"";
}

class MshOut {
 public:
  MshOut(std::ostream& out, bool binary) : buf_(out), binary_(binary) {}

  OutBuffer& buf() { return buf_; }
  bool binary() const { return binary_; }

  void Size(std::uint64_t v) {
    if (binary_) {
      buf_.Raw(v);
    } else {
      buf_.UInt(v);
    }
  }
  void Int(std::int32_t v) {
    if (binary_) {
      buf_.Raw(v);
    } else {
      buf_.Int(v);
    }
  }
  void Double(double v) {
    if (binary_) {
      buf_.Raw(v);
    } else {
      buf_.Double(v);
    }
  }
  // A field separator in ASCII, nothing in binary.
  void Sep() {
    if (!binary_) buf_.Char(' ');
  }
  // A line end in ASCII, nothing in binary.
  void Eol() {
    if (!binary_) buf_.Char('\n');
  }
  void BeginSection(const char* name) {
    buf_.Char('$');
    buf_.Text(name);
    buf_.Char('\n');
  }
  void EndSection(const char* name) {
    if (binary_) buf_.Char('\n');
    buf_.Text("$End");
    buf_.Text(name);
    buf_.Char('\n');
  }

 private:
  OutBuffer buf_;
  bool binary_;
};

void WriteEntity(MshOut& o, int tag, const BoundingBox& box, int physical) {
  o.Int(tag);
  for (double v : box.v) {
    o.Sep();
    o.Double(v);
  }
  o.Sep();
  o.Size(1);
  o.Sep();
  o.Int(physical);
  o.Sep();
  o.Size(0);  // no bounding entities
  o.Eol();
}

void WriteElementBlock(MshOut& o, int dim, int entity, int type, const Groups& groups,
                       std::size_t g, const std::vector<std::uint32_t>& conn, int per,
                       std::uint64_t tag_offset) {
  o.Int(dim);
  o.Sep();
  o.Int(entity);
  o.Sep();
  o.Int(type);
  o.Sep();
  o.Size(groups.size(g));
  o.Eol();
  const std::uint32_t* e = groups.data(g);
  if (o.binary()) {
    for (std::size_t i = 0; i < groups.size(g); ++i) {
      o.Size(tag_offset + e[i] + 1);
      const std::uint32_t* n = &conn[static_cast<std::size_t>(e[i]) * per];
      for (int c = 0; c < per; ++c) o.Size(std::uint64_t{n[c]} + 1);
    }
    return;
  }
  // "tag n1 ... n8\n": at most 21 bytes a number.
  o.buf().FormatItems(groups.size(g), 21 * (per + 1), [&](std::size_t i, char* p) {
    p = std::to_chars(p, p + 21, tag_offset + e[i] + 1).ptr;
    const std::uint32_t* n = &conn[static_cast<std::size_t>(e[i]) * per];
    for (int c = 0; c < per; ++c) {
      *p++ = ' ';
      p = std::to_chars(p, p + 20, std::uint64_t{n[c]} + 1).ptr;
    }
    *p++ = '\n';
    return p;
  });
}

}  // namespace

Status WriteMsh(std::ostream& out, const HexMesh& mesh, MshEncoding encoding) {
  auto indexed = internal::IndexMesh(mesh);
  if (!indexed) return indexed.error();
  const internal::MeshIndex& index = *indexed;
  const bool binary = encoding == MshEncoding::kBinary;
  MshOut o(out, binary);
  OutBuffer& b = o.buf();

  b.Text("$MeshFormat\n");
  b.Text(binary ? "4.1 1 8\n" : "4.1 0 8\n");
  if (binary) {
    b.Raw(std::int32_t{1});
    b.Char('\n');
  }
  b.Text("$EndMeshFormat\n");

  // Physical names are ASCII in both encodings.
  b.Text("$PhysicalNames\n");
  b.UInt(mesh.regions.size() + mesh.boundary_tags.size());
  b.Char('\n');
  for (const Region& r : mesh.regions) {
    b.Text("3 ");
    b.Int(r.material);
    b.Char(' ');
    b.Text(QuotedName(internal::RegionName(r)));
    b.Char('\n');
  }
  for (const BoundaryTag& t : mesh.boundary_tags) {
    b.Text("2 ");
    b.Int(t.id);
    b.Char(' ');
    b.Text(QuotedName(internal::TagName(t)));
    b.Char('\n');
  }
  b.Text("$EndPhysicalNames\n");

  o.BeginSection("Entities");
  o.Size(0);
  o.Sep();
  o.Size(0);
  o.Sep();
  o.Size(mesh.boundary_tags.size());
  o.Sep();
  o.Size(mesh.regions.size());
  o.Eol();
  for (std::size_t t = 0; t < mesh.boundary_tags.size(); ++t) {
    const int id = mesh.boundary_tags[t].id;
    WriteEntity(o, id, BoxOf(mesh, mesh.quads, 4, index.quads_by_tag, t), id);
  }
  for (std::size_t r = 0; r < mesh.regions.size(); ++r) {
    const int m = mesh.regions[r].material;
    WriteEntity(o, m, BoxOf(mesh, mesh.hexes, 8, index.hexes_by_region, r), m);
  }
  o.EndSection("Entities");

  // All nodes in one block on the first volume entity.
  const std::size_t nodes = mesh.node_count();
  o.BeginSection("Nodes");
  o.Size(nodes > 0 ? 1 : 0);
  o.Sep();
  o.Size(nodes);
  o.Sep();
  o.Size(nodes > 0 ? 1 : 0);
  o.Sep();
  o.Size(nodes);
  o.Eol();
  if (nodes > 0) {
    o.Int(3);
    o.Sep();
    o.Int(mesh.regions.front().material);
    o.Sep();
    o.Int(0);
    o.Sep();
    o.Size(nodes);
    o.Eol();
    if (binary) {
      std::vector<std::uint64_t> tags(std::min<std::size_t>(nodes, 1 << 16));
      for (std::size_t first = 0; first < nodes; first += tags.size()) {
        const std::size_t n = std::min(tags.size(), nodes - first);
        for (std::size_t i = 0; i < n; ++i) tags[i] = first + i + 1;
        b.Bytes(tags.data(), n * sizeof(std::uint64_t));
      }
      b.Bytes(mesh.xyz.data(), mesh.xyz.size() * sizeof(double));
    } else {
      b.FormatItems(nodes, 21, [](std::size_t i, char* p) {
        p = std::to_chars(p, p + 20, std::uint64_t{i} + 1).ptr;
        *p++ = '\n';
        return p;
      });
      // The shortest form that reads back to the same double: at most 24 bytes each.
      const double* xyz = mesh.xyz.data();
      b.FormatItems(nodes, 3 * 25, [xyz](std::size_t i, char* p) {
        for (int a = 0; a < 3; ++a) {
          p = std::to_chars(p, p + 24, xyz[3 * i + a]).ptr;
          *p++ = a < 2 ? ' ' : '\n';
        }
        return p;
      });
    }
  }
  o.EndSection("Nodes");

  std::size_t blocks = 0;
  for (std::size_t r = 0; r < mesh.regions.size(); ++r) blocks += index.hexes_by_region.size(r) > 0;
  for (std::size_t t = 0; t < mesh.boundary_tags.size(); ++t) blocks += index.quads_by_tag.size(t) > 0;
  const std::uint64_t elements = mesh.hex_count() + mesh.quad_count();
  o.BeginSection("Elements");
  o.Size(blocks);
  o.Sep();
  o.Size(elements);
  o.Sep();
  o.Size(elements > 0 ? 1 : 0);
  o.Sep();
  o.Size(elements);
  o.Eol();
  for (std::size_t r = 0; r < mesh.regions.size(); ++r) {
    if (index.hexes_by_region.size(r) == 0) continue;
    WriteElementBlock(o, 3, mesh.regions[r].material, kGmshHex, index.hexes_by_region, r,
                      mesh.hexes, 8, 0);
  }
  for (std::size_t t = 0; t < mesh.boundary_tags.size(); ++t) {
    if (index.quads_by_tag.size(t) == 0) continue;
    WriteElementBlock(o, 2, mesh.boundary_tags[t].id, kGmshQuad, index.quads_by_tag, t,
                      mesh.quads, 4, mesh.hex_count());
  }
  o.EndSection("Elements");
  return b.Finish();
}

}  // namespace hexmesh::io
