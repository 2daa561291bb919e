// The mesh part of MeshService.Generate's stream (proto/hexmesh/v1/mesh_service.proto): a
// HexMesh cut into one MeshHeader and NodeChunk / HexChunk / BoundaryChunk messages, and
// the same messages put back together into a HexMesh. Used by hexmesh-server (MeshChunker)
// and by the CLI's remote backend (MeshAssembler); no gRPC here, only the messages.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/hex_mesh.h"
#include "core/result.h"
#include "hexmesh/v1/mesh_service.pb.h"

namespace hexmesh::stream {

inline constexpr std::uint32_t kDefaultChunkBytes = 1u << 20;  // MeshRequest.chunk_bytes == 0
inline constexpr std::uint32_t kMinChunkBytes = 256;
inline constexpr std::uint32_t kMaxChunkBytes = 64u << 20;

// MeshRequest.chunk_bytes -> the chunk size to use: 0 gives kDefaultChunkBytes; otherwise it
// must lie in [kMinChunkBytes, kMaxChunkBytes] (kInvalidArgument naming "chunkBytes").
Result<std::uint32_t> EffectiveChunkBytes(std::uint32_t requested);

// Counts, bounding box (of the nodes; zero for an empty mesh), materials and boundary tags.
v1::MeshHeader MakeHeader(const HexMesh& mesh);

// Produces the header, then the node, hex and boundary chunks of `mesh`, in increasing
// first_index order, contiguous, each GenerateResponse serializing to at most chunk_bytes
// bytes. Built lazily, one message at a time, so a stream never holds a second copy of the
// mesh. `mesh` must outlive the chunker.
class MeshChunker {
 public:
  MeshChunker(const HexMesh& mesh, std::uint32_t chunk_bytes);

  // Fills `out` (cleared first) with the next message; false when all have been made.
  bool Next(v1::GenerateResponse* out);

  std::size_t messages() const { return messages_; }

 private:
  enum class Phase { kHeader, kNodes, kHexes, kBoundary, kDone };
  void NextNodes(v1::NodeChunk* out);
  void NextHexes(v1::HexChunk* out);
  void NextBoundary(v1::BoundaryChunk* out);

  const HexMesh& mesh_;
  std::uint32_t chunk_bytes_;
  Phase phase_ = Phase::kHeader;
  std::size_t next_ = 0;  // first item of the next chunk in the current phase
  std::size_t messages_ = 0;
};

// Rebuilds a HexMesh from the header and chunks of one stream (progress and quality events
// are not its business: pass only header / nodes / hexes / boundary). Every rule of the
// stream contract is checked: the header first and once, chunks in order, contiguous, with
// whole items, node indices below node_count, materials and tags named in the header.
// Errors are kInternal ("invalid stream: ..."): a server that breaks the contract is a bug.
class MeshAssembler {
 public:
  Status Add(const v1::GenerateResponse& event);
  // After the last chunk: every item received.
  Status Finish() const;
  bool has_header() const { return has_header_; }
  const v1::MeshHeader& header() const { return header_; }
  std::size_t chunks() const { return chunks_; }
  // The mesh (valid after Finish() succeeded); leaves the assembler empty.
  HexMesh Take() { return std::move(mesh_); }

 private:
  Status AddHeader(const v1::MeshHeader& header);
  Status AddNodes(const v1::NodeChunk& chunk);
  Status AddHexes(const v1::HexChunk& chunk);
  Status AddBoundary(const v1::BoundaryChunk& chunk);

  bool has_header_ = false;
  v1::MeshHeader header_;
  HexMesh mesh_;
  std::size_t chunks_ = 0;
  int phase_ = 0;  // 0 nodes, 1 hexes, 2 boundary: chunks may not go back to an earlier kind
};

}  // namespace hexmesh::stream
