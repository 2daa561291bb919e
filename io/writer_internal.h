// Pieces shared by the mesh writers; not part of hexmesh::io's public API (tests use them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <charconv>
#include <cstring>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "core/hex_mesh.h"
#include "core/parallel.h"
#include "core/result.h"

namespace hexmesh::io::internal {

// A buffered writer in front of an ostream: text, numbers (shortest round-trip form for
// doubles) and raw bytes in host byte order. Much faster than operator<< for big meshes.
class OutBuffer {
 public:
  explicit OutBuffer(std::ostream& out);
  OutBuffer(const OutBuffer&) = delete;
  OutBuffer& operator=(const OutBuffer&) = delete;
  ~OutBuffer();

  void Text(std::string_view s);
  void Char(char c);
  void Int(std::int64_t v);
  void UInt(std::uint64_t v);
  void Double(double v);
  void Bytes(const void* data, std::size_t n);
  template <class T>
  void Raw(const T& v) {
    Bytes(&v, sizeof v);
  }
  // Formats items [0, n) as text, in order: format(i, p) writes item i at p (at most
  // max_bytes) and returns the end. Blocks of items are formatted on up to two threads into
  // their own buffers (about 1 MiB each), then appended in order, so the bytes are the
  // same as a serial loop's. ASCII writing is mostly number formatting, which this halves.
  template <class Format>
  void FormatItems(std::size_t n, std::size_t max_bytes, Format&& format) {
    // About 1 MiB of text a block (the buffers are sized for the longest items).
    const std::size_t kBlock = std::max<std::size_t>(1024, (std::size_t{1} << 20) / std::max<std::size_t>(max_bytes, 1));
    constexpr int kWorkers = 2;
    if (n < 2 * kBlock) {
      for (std::size_t i = 0; i < n; ++i) {
        char* p = Room(max_bytes);
        used_ += static_cast<std::size_t>(format(i, p) - p);
      }
      return;
    }
    std::vector<std::vector<char>> blocks(kWorkers, std::vector<char>(kBlock * max_bytes));
    std::vector<std::size_t> sizes(kWorkers);
    for (std::size_t first = 0; first < n; first += kWorkers * kBlock) {
      detail::ParallelTasks(kWorkers, kWorkers, [&](std::size_t w) {
        const std::size_t b = std::min(n, first + w * kBlock), e = std::min(n, b + kBlock);
        char* p = blocks[w].data();
        for (std::size_t i = b; i < e; ++i) p = format(i, p);
        sizes[w] = static_cast<std::size_t>(p - blocks[w].data());
      });
      for (int w = 0; w < kWorkers; ++w) Bytes(blocks[w].data(), sizes[w]);
    }
  }

  // Flushes into the stream; an error if the stream has failed at any point.
  Status Finish();

 private:
  void Flush();
  char* Room(std::size_t n);

  std::ostream& out_;
  std::vector<char> buf_;
  std::size_t used_ = 0;
};

// Element indices grouped by key: group g holds members[begin[g] .. begin[g + 1]),
// ascending.
struct Groups {
  std::vector<std::size_t> begin;
  std::vector<std::uint32_t> members;
  std::size_t count() const { return begin.empty() ? 0 : begin.size() - 1; }
  std::size_t size(std::size_t g) const { return begin[g + 1] - begin[g]; }
  const std::uint32_t* data(std::size_t g) const { return members.data() + begin[g]; }
};

struct MeshIndex {
  Groups hexes_by_region;  // group g: the hexes of mesh.regions[g]
  Groups quads_by_tag;     // group g: the quads of mesh.boundary_tags[g]
};

// Checks the invariants of core/hex_mesh.h that the writers rely on and groups the
// elements. kInternal naming the first broken invariant.
Result<MeshIndex> IndexMesh(const HexMesh& mesh);

// Names as written (see io/mesh_writers.h).
std::string RegionName(const Region& region);
std::string TagName(const BoundaryTag& tag);
std::string AbaqusName(const std::string& name);

// The hex face a boundary quad lies on.
struct QuadOwner {
  std::uint32_t hex = 0;
  int face = 0;  // index into hex::kFaceCorners
};

// For every quad, the hex having it as a face (of material_a for an interface tag).
// kInternal when a quad is no such hex's face.
Result<std::vector<QuadOwner>> FindQuadOwners(const HexMesh& mesh);

// Abaqus C3D8 face label number (1..6 for S1..S6) of canonical face f (hex::kFaceCorners).
int AbaqusFaceNumber(int face);

}  // namespace hexmesh::io::internal
