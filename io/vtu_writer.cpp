// VTK XML UnstructuredGrid writer with raw appended binary data.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "io/mesh_writers.h"
#include "io/writer_internal.h"

namespace hexmesh::io {

namespace {

using internal::OutBuffer;

constexpr std::uint8_t kVtkHexahedron = 12;

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
constexpr const char* kByteOrder = "BigEndian";
#else
constexpr const char* kByteOrder = "LittleEndian";
#endif

struct ArraySpec {
  const char* type;
  const char* name;
  int components;
  std::uint64_t bytes;
};

void DataArrayTag(OutBuffer& b, const ArraySpec& a, std::uint64_t offset, const char* indent) {
  b.Text(indent);
  b.Text("<DataArray type=\"");
  b.Text(a.type);
  b.Text("\" Name=\"");
  b.Text(a.name);
  b.Text("\"");
  if (a.components > 1) {
    b.Text(" NumberOfComponents=\"");
    b.Int(a.components);
    b.Text("\"");
  }
  b.Text(" format=\"appended\" offset=\"");
  b.UInt(offset);
  b.Text("\"/>\n");
}

// Writes n values produced by fill(first, count, out) in chunks, to keep memory flat.
template <class T, class Fill>
void Chunked(OutBuffer& b, std::size_t n, Fill fill) {
  std::vector<T> chunk(std::min<std::size_t>(n, std::size_t{1} << 16));
  for (std::size_t first = 0; first < n; first += chunk.size()) {
    const std::size_t count = std::min(chunk.size(), n - first);
    fill(first, count, chunk.data());
    b.Bytes(chunk.data(), count * sizeof(T));
  }
}

}  // namespace

Status WriteVtu(std::ostream& out, const HexMesh& mesh,
                const std::vector<double>& scaled_jacobian) {
  auto indexed = internal::IndexMesh(mesh);
  if (!indexed) return indexed.error();
  const std::size_t nodes = mesh.node_count();
  const std::size_t hexes = mesh.hex_count();
  if (scaled_jacobian.size() != hexes) {
    return InvalidArgument("vtu: scaled_jacobian has " + std::to_string(scaled_jacobian.size()) +
                           " values for " + std::to_string(hexes) + " hexes");
  }

  const ArraySpec points{"Float64", "Points", 3, 3 * sizeof(double) * nodes};
  const ArraySpec connectivity{"Int64", "connectivity", 1, 8 * sizeof(std::int64_t) * hexes};
  const ArraySpec offsets{"Int64", "offsets", 1, sizeof(std::int64_t) * hexes};
  const ArraySpec types{"UInt8", "types", 1, hexes};
  const ArraySpec material{"Int32", "material", 1, sizeof(std::int32_t) * hexes};
  const ArraySpec jacobian{"Float64", "scaled_jacobian", 1, sizeof(double) * hexes};
  // Each appended array is a UInt64 byte count followed by the bytes.
  std::uint64_t at = 0;
  auto next = [&at](const ArraySpec& a) {
    const std::uint64_t offset = at;
    at += sizeof(std::uint64_t) + a.bytes;
    return offset;
  };

  OutBuffer b(out);
  b.Text("<?xml version=\"1.0\"?>\n");
  b.Text("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"");
  b.Text(kByteOrder);
  b.Text("\" header_type=\"UInt64\">\n");
  b.Text("  <UnstructuredGrid>\n");
  b.Text("    <Piece NumberOfPoints=\"");
  b.UInt(nodes);
  b.Text("\" NumberOfCells=\"");
  b.UInt(hexes);
  b.Text("\">\n");
  b.Text("      <Points>\n");
  DataArrayTag(b, points, next(points), "        ");
  b.Text("      </Points>\n");
  b.Text("      <Cells>\n");
  DataArrayTag(b, connectivity, next(connectivity), "        ");
  DataArrayTag(b, offsets, next(offsets), "        ");
  DataArrayTag(b, types, next(types), "        ");
  b.Text("      </Cells>\n");
  b.Text("      <CellData Scalars=\"scaled_jacobian\">\n");
  DataArrayTag(b, material, next(material), "        ");
  DataArrayTag(b, jacobian, next(jacobian), "        ");
  b.Text("      </CellData>\n");
  b.Text("    </Piece>\n");
  b.Text("  </UnstructuredGrid>\n");
  b.Text("  <AppendedData encoding=\"raw\">\n   _");

  b.Raw(points.bytes);
  b.Bytes(mesh.xyz.data(), points.bytes);
  b.Raw(connectivity.bytes);
  Chunked<std::int64_t>(b, 8 * hexes, [&](std::size_t first, std::size_t n, std::int64_t* o) {
    for (std::size_t i = 0; i < n; ++i) o[i] = mesh.hexes[first + i];
  });
  b.Raw(offsets.bytes);
  Chunked<std::int64_t>(b, hexes, [](std::size_t first, std::size_t n, std::int64_t* o) {
    for (std::size_t i = 0; i < n; ++i) o[i] = static_cast<std::int64_t>(8 * (first + i + 1));
  });
  b.Raw(types.bytes);
  Chunked<std::uint8_t>(b, hexes, [](std::size_t, std::size_t n, std::uint8_t* o) {
    std::fill(o, o + n, kVtkHexahedron);
  });
  b.Raw(material.bytes);
  b.Bytes(mesh.hex_material.data(), material.bytes);
  b.Raw(jacobian.bytes);
  b.Bytes(scaled_jacobian.data(), jacobian.bytes);
  // meshio finds the end of the raw data at the last newline before </AppendedData>.
  b.Text("\n  </AppendedData>\n");
  b.Text("</VTKFile>\n");
  return b.Finish();
}

}  // namespace hexmesh::io
