#include "stream/mesh_stream.h"

#include <algorithm>
#include <limits>
#include <string>

#include <google/protobuf/io/coded_stream.h>

namespace hexmesh::stream {
namespace {

using google::protobuf::io::CodedOutputStream;

// Bytes of a length-delimited field's tag and length prefix, at most (tags < 16 are one
// byte, a 32-bit length at most 5).
constexpr std::size_t kFieldOverhead = 1 + 5;
// GenerateResponse { oneof event: <chunk> }: the wrapper's tag and length.
constexpr std::size_t kWrapperOverhead = kFieldOverhead;

std::size_t FirstIndexBytes(std::size_t first) {
  return first == 0 ? 0 : 1 + CodedOutputStream::VarintSize32(static_cast<std::uint32_t>(first));
}

// Serialized bytes of an int32 in a packed field (negative values take 10).
std::size_t Int32Bytes(std::int32_t v) {
  return v < 0 ? 10 : CodedOutputStream::VarintSize32(static_cast<std::uint32_t>(v));
}

Error Broken(const std::string& message) { return Internal("invalid stream: " + message); }

// Reserves from the header's counts, but not without bound on a header's word alone.
template <class T>
void ReserveAtMost(std::vector<T>& v, std::size_t n) {
  v.reserve(std::min<std::size_t>(n, 1u << 28));
}

}  // namespace

Result<std::uint32_t> EffectiveChunkBytes(std::uint32_t requested) {
  if (requested == 0) return kDefaultChunkBytes;
  if (requested < kMinChunkBytes || requested > kMaxChunkBytes)
    return InvalidArgument("chunkBytes: " + std::to_string(requested) + " is out of range: use 0 (the default, " +
                           std::to_string(kDefaultChunkBytes) + ") or " + std::to_string(kMinChunkBytes) + " to " +
                           std::to_string(kMaxChunkBytes));
  return requested;
}

v1::MeshHeader MakeHeader(const HexMesh& mesh) {
  v1::MeshHeader header;
  constexpr std::size_t kMax = std::numeric_limits<std::uint32_t>::max();
  header.set_node_count(static_cast<std::uint32_t>(std::min(mesh.node_count(), kMax)));
  header.set_hex_count(static_cast<std::uint32_t>(std::min(mesh.hex_count(), kMax)));
  header.set_boundary_count(static_cast<std::uint32_t>(std::min(mesh.quad_count(), kMax)));
  if (mesh.node_count() > 0) {
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = mesh.xyz[a];
    for (std::size_t i = 0; i < mesh.xyz.size(); i += 3) {
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], mesh.xyz[i + a]);
        hi[a] = std::max(hi[a], mesh.xyz[i + a]);
      }
    }
    v1::Point3* mn = header.mutable_bbox_min();
    v1::Point3* mx = header.mutable_bbox_max();
    mn->set_x(lo[0]), mn->set_y(lo[1]), mn->set_z(lo[2]);
    mx->set_x(hi[0]), mx->set_y(hi[1]), mx->set_z(hi[2]);
  }
  for (const Region& region : mesh.regions) {
    v1::MaterialInfo* m = header.add_materials();
    m->set_id(region.material);
    m->set_name(region.name);
  }
  for (const BoundaryTag& tag : mesh.boundary_tags) {
    v1::BoundaryTagInfo* t = header.add_boundary_tags();
    t->set_id(tag.id);
    t->set_name(tag.name);
    t->set_side(tag.side);
    t->set_material_a(tag.material_a);
    t->set_material_b(tag.material_b);
  }
  return header;
}

// ---------------------------------------------------------------------------------------
// MeshChunker

MeshChunker::MeshChunker(const HexMesh& mesh, std::uint32_t chunk_bytes) : mesh_(mesh), chunk_bytes_(chunk_bytes) {
  if (chunk_bytes_ < kMinChunkBytes) chunk_bytes_ = kMinChunkBytes;
}

bool MeshChunker::Next(v1::GenerateResponse* out) {
  out->Clear();
  for (;;) {
    switch (phase_) {
      case Phase::kHeader:
        *out->mutable_header() = MakeHeader(mesh_);
        phase_ = Phase::kNodes;
        next_ = 0;
        ++messages_;
        return true;
      case Phase::kNodes:
        if (next_ < mesh_.node_count()) {
          NextNodes(out->mutable_nodes());
          ++messages_;
          return true;
        }
        phase_ = Phase::kHexes;
        next_ = 0;
        break;
      case Phase::kHexes:
        if (next_ < mesh_.hex_count()) {
          NextHexes(out->mutable_hexes());
          ++messages_;
          return true;
        }
        phase_ = Phase::kBoundary;
        next_ = 0;
        break;
      case Phase::kBoundary:
        if (next_ < mesh_.quad_count()) {
          NextBoundary(out->mutable_boundary());
          ++messages_;
          return true;
        }
        phase_ = Phase::kDone;
        break;
      case Phase::kDone:
        return false;
    }
  }
}

void MeshChunker::NextNodes(v1::NodeChunk* out) {
  const std::size_t fixed = kWrapperOverhead + FirstIndexBytes(next_) + kFieldOverhead;
  const std::size_t n = std::max<std::size_t>(1, (chunk_bytes_ - fixed) / 24);
  const std::size_t count = std::min(n, mesh_.node_count() - next_);
  out->set_first_index(static_cast<std::uint32_t>(next_));
  const double* begin = mesh_.xyz.data() + 3 * next_;
  out->mutable_xyz()->Add(begin, begin + 3 * count);
  next_ += count;
}

void MeshChunker::NextHexes(v1::HexChunk* out) {
  const std::size_t fixed = kWrapperOverhead + FirstIndexBytes(next_) + 2 * kFieldOverhead;
  const std::size_t budget = chunk_bytes_ - fixed;
  std::size_t bytes = 0;
  std::size_t end = next_;
  const std::size_t total = mesh_.hex_count();
  while (end < total) {
    std::size_t b = Int32Bytes(mesh_.hex_material[end]);
    const std::uint32_t* h = mesh_.hexes.data() + 8 * end;
    for (int c = 0; c < 8; ++c) b += CodedOutputStream::VarintSize32(h[c]);
    if (bytes + b > budget && end > next_) break;
    bytes += b;
    ++end;
  }
  out->set_first_index(static_cast<std::uint32_t>(next_));
  out->mutable_nodes()->Add(mesh_.hexes.data() + 8 * next_, mesh_.hexes.data() + 8 * end);
  out->mutable_material()->Add(mesh_.hex_material.data() + next_, mesh_.hex_material.data() + end);
  next_ = end;
}

void MeshChunker::NextBoundary(v1::BoundaryChunk* out) {
  const std::size_t fixed = kWrapperOverhead + FirstIndexBytes(next_) + 2 * kFieldOverhead;
  const std::size_t budget = chunk_bytes_ - fixed;
  std::size_t bytes = 0;
  std::size_t end = next_;
  const std::size_t total = mesh_.quad_count();
  while (end < total) {
    std::size_t b = Int32Bytes(mesh_.quad_tag[end]);
    const std::uint32_t* q = mesh_.quads.data() + 4 * end;
    for (int c = 0; c < 4; ++c) b += CodedOutputStream::VarintSize32(q[c]);
    if (bytes + b > budget && end > next_) break;
    bytes += b;
    ++end;
  }
  out->set_first_index(static_cast<std::uint32_t>(next_));
  out->mutable_nodes()->Add(mesh_.quads.data() + 4 * next_, mesh_.quads.data() + 4 * end);
  out->mutable_tag()->Add(mesh_.quad_tag.data() + next_, mesh_.quad_tag.data() + end);
  next_ = end;
}

// ---------------------------------------------------------------------------------------
// MeshAssembler

Status MeshAssembler::Add(const v1::GenerateResponse& event) {
  switch (event.event_case()) {
    case v1::GenerateResponse::kHeader: return AddHeader(event.header());
    case v1::GenerateResponse::kNodes: return AddNodes(event.nodes());
    case v1::GenerateResponse::kHexes: return AddHexes(event.hexes());
    case v1::GenerateResponse::kBoundary: return AddBoundary(event.boundary());
    default: return Broken("MeshAssembler::Add takes only header and chunk events");
  }
}

Status MeshAssembler::AddHeader(const v1::MeshHeader& header) {
  if (has_header_) return Broken("a second header");
  has_header_ = true;
  header_ = header;
  ReserveAtMost(mesh_.xyz, 3 * static_cast<std::size_t>(header.node_count()));
  ReserveAtMost(mesh_.hexes, 8 * static_cast<std::size_t>(header.hex_count()));
  ReserveAtMost(mesh_.hex_material, header.hex_count());
  ReserveAtMost(mesh_.quads, 4 * static_cast<std::size_t>(header.boundary_count()));
  ReserveAtMost(mesh_.quad_tag, header.boundary_count());
  for (const v1::MaterialInfo& m : header.materials()) {
    if (!mesh_.regions.empty() && m.id() <= mesh_.regions.back().material)
      return Broken("header materials not sorted by id");
    mesh_.regions.push_back(Region{m.id(), m.name()});
  }
  for (const v1::BoundaryTagInfo& t : header.boundary_tags()) {
    if (!mesh_.boundary_tags.empty() && t.id() <= mesh_.boundary_tags.back().id)
      return Broken("header boundary tags not sorted by id");
    mesh_.boundary_tags.push_back(BoundaryTag{t.id(), t.name(), t.side(), t.material_a(), t.material_b()});
  }
  return {};
}

Status MeshAssembler::AddNodes(const v1::NodeChunk& chunk) {
  if (!has_header_) return Broken("a node chunk before the header");
  if (phase_ > 0) return Broken("a node chunk after hex or boundary chunks");
  ++chunks_;
  if (chunk.first_index() != mesh_.node_count())
    return Broken("node chunk first_index " + std::to_string(chunk.first_index()) + ", expected " +
                  std::to_string(mesh_.node_count()));
  if (chunk.xyz_size() % 3 != 0) return Broken("node chunk with " + std::to_string(chunk.xyz_size()) + " coordinates");
  if (mesh_.node_count() + chunk.xyz_size() / 3 > header_.node_count()) return Broken("more nodes than the header's node_count");
  mesh_.xyz.insert(mesh_.xyz.end(), chunk.xyz().begin(), chunk.xyz().end());
  return {};
}

Status MeshAssembler::AddHexes(const v1::HexChunk& chunk) {
  if (!has_header_) return Broken("a hex chunk before the header");
  if (phase_ > 1) return Broken("a hex chunk after boundary chunks");
  if (mesh_.node_count() != header_.node_count()) return Broken("a hex chunk before all nodes");
  phase_ = 1;
  ++chunks_;
  if (chunk.first_index() != mesh_.hex_count())
    return Broken("hex chunk first_index " + std::to_string(chunk.first_index()) + ", expected " +
                  std::to_string(mesh_.hex_count()));
  const std::size_t n = static_cast<std::size_t>(chunk.material_size());
  if (static_cast<std::size_t>(chunk.nodes_size()) != 8 * n)
    return Broken("hex chunk with " + std::to_string(chunk.nodes_size()) + " node indices for " + std::to_string(n) +
                  " hexes");
  if (mesh_.hex_count() + n > header_.hex_count()) return Broken("more hexes than the header's hex_count");
  const std::uint32_t node_count = header_.node_count();
  for (std::uint32_t v : chunk.nodes())
    if (v >= node_count) return Broken("hex node index " + std::to_string(v) + " >= node_count");
  for (std::int32_t m : chunk.material()) {
    const auto it = std::lower_bound(mesh_.regions.begin(), mesh_.regions.end(), m,
                                     [](const Region& a, std::int32_t id) { return a.material < id; });
    if (it == mesh_.regions.end() || it->material != m) return Broken("hex material " + std::to_string(m) + " not in the header");
  }
  mesh_.hexes.insert(mesh_.hexes.end(), chunk.nodes().begin(), chunk.nodes().end());
  mesh_.hex_material.insert(mesh_.hex_material.end(), chunk.material().begin(), chunk.material().end());
  return {};
}

Status MeshAssembler::AddBoundary(const v1::BoundaryChunk& chunk) {
  if (!has_header_) return Broken("a boundary chunk before the header");
  if (mesh_.node_count() != header_.node_count() || mesh_.hex_count() != header_.hex_count())
    return Broken("a boundary chunk before all nodes and hexes");
  phase_ = 2;
  ++chunks_;
  if (chunk.first_index() != mesh_.quad_count())
    return Broken("boundary chunk first_index " + std::to_string(chunk.first_index()) + ", expected " +
                  std::to_string(mesh_.quad_count()));
  const std::size_t n = static_cast<std::size_t>(chunk.tag_size());
  if (static_cast<std::size_t>(chunk.nodes_size()) != 4 * n)
    return Broken("boundary chunk with " + std::to_string(chunk.nodes_size()) + " node indices for " +
                  std::to_string(n) + " quads");
  if (mesh_.quad_count() + n > header_.boundary_count()) return Broken("more boundary quads than the header's boundary_count");
  const std::uint32_t node_count = header_.node_count();
  for (std::uint32_t v : chunk.nodes())
    if (v >= node_count) return Broken("boundary node index " + std::to_string(v) + " >= node_count");
  for (std::int32_t t : chunk.tag()) {
    const auto it = std::lower_bound(mesh_.boundary_tags.begin(), mesh_.boundary_tags.end(), t,
                                     [](const BoundaryTag& a, std::int32_t id) { return a.id < id; });
    if (it == mesh_.boundary_tags.end() || it->id != t) return Broken("boundary tag " + std::to_string(t) + " not in the header");
  }
  mesh_.quads.insert(mesh_.quads.end(), chunk.nodes().begin(), chunk.nodes().end());
  mesh_.quad_tag.insert(mesh_.quad_tag.end(), chunk.tag().begin(), chunk.tag().end());
  return {};
}

Status MeshAssembler::Finish() const {
  if (!has_header_) return Broken("no mesh header");
  if (mesh_.node_count() != header_.node_count())
    return Broken(std::to_string(mesh_.node_count()) + " of " + std::to_string(header_.node_count()) + " nodes");
  if (mesh_.hex_count() != header_.hex_count())
    return Broken(std::to_string(mesh_.hex_count()) + " of " + std::to_string(header_.hex_count()) + " hexes");
  if (mesh_.quad_count() != header_.boundary_count())
    return Broken(std::to_string(mesh_.quad_count()) + " of " + std::to_string(header_.boundary_count()) +
                  " boundary quads");
  return {};
}

}  // namespace hexmesh::stream
