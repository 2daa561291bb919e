// Unit tests of the service's parts that need no network: the mesh <-> chunk stream
// (stream/) and the worker pool.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "convert/json.h"
#include "convert/model_from_proto.h"
#include "core/pipeline.h"
#include "server/mesh_service.h"
#include "server/worker_pool.h"
#include "stream/mesh_stream.h"

namespace hexmesh {
namespace {

// An air box with an iron block, an L-shaped coil and one bubble (~7k hexes); `extra` adds
// bodies (JSON objects, each with a leading comma) and `density` replaces the density.
std::string ModelJson(const std::string& extra = "", const std::string& density = "") {
  return R"({"name": "unit",
 "domain": {"box": {"min": {"x": 0, "y": 0, "z": 0}, "max": {"x": 200, "y": 200, "z": 160}}, "material": 1, "name": "air"},
 "bodies": [
  {"name": "iron", "material": 2, "box": {"min": {"x": 40, "y": 50, "z": 50}, "max": {"x": 90, "y": 100, "z": 90}}},
  {"name": "coil", "material": 3, "prism": {"axis": "Z", "low": 60, "high": 100, "outline": [
    {"u": 120, "v": 110}, {"u": 160, "v": 110}, {"u": 160, "v": 130}, {"u": 140, "v": 130}, {"u": 140, "v": 150}, {"u": 120, "v": 150}]}})" +
         extra + R"(],
 "density": )" +
         (density.empty() ? R"({"baseSize": 20, "bubbles": [{"center": {"x": 65, "y": 75, "z": 70}, "radius": 30, "size": 6}]})"
                          : density) +
         "}";
}

Model ParseModel(const std::string& json) {
  auto request = convert::ParseMeshRequestJson(json);
  EXPECT_TRUE(request.ok()) << request.error().message;
  auto model = convert::ModelFromProto(*request);
  EXPECT_TRUE(model.ok()) << model.error().message;
  return *model;
}

HexMesh SmallMesh() {
  auto result = GenerateMesh(ParseModel(ModelJson()), {}, {});
  EXPECT_TRUE(result.ok()) << result.error().message;
  return std::move(result->mesh);
}

void ExpectSameMesh(const HexMesh& a, const HexMesh& b) {
  EXPECT_EQ(a.xyz, b.xyz);
  EXPECT_EQ(a.hexes, b.hexes);
  EXPECT_EQ(a.hex_material, b.hex_material);
  EXPECT_EQ(a.quads, b.quads);
  EXPECT_EQ(a.quad_tag, b.quad_tag);
  ASSERT_EQ(a.regions.size(), b.regions.size());
  for (std::size_t i = 0; i < a.regions.size(); ++i) {
    EXPECT_EQ(a.regions[i].material, b.regions[i].material);
    EXPECT_EQ(a.regions[i].name, b.regions[i].name);
  }
  ASSERT_EQ(a.boundary_tags.size(), b.boundary_tags.size());
  for (std::size_t i = 0; i < a.boundary_tags.size(); ++i) {
    EXPECT_EQ(a.boundary_tags[i].id, b.boundary_tags[i].id);
    EXPECT_EQ(a.boundary_tags[i].name, b.boundary_tags[i].name);
    EXPECT_EQ(a.boundary_tags[i].side, b.boundary_tags[i].side);
    EXPECT_EQ(a.boundary_tags[i].material_a, b.boundary_tags[i].material_a);
    EXPECT_EQ(a.boundary_tags[i].material_b, b.boundary_tags[i].material_b);
  }
}

std::vector<v1::GenerateResponse> Chunk(const HexMesh& mesh, std::uint32_t chunk_bytes) {
  std::vector<v1::GenerateResponse> out;
  stream::MeshChunker chunker(mesh, chunk_bytes);
  v1::GenerateResponse message;
  while (chunker.Next(&message)) out.push_back(message);
  EXPECT_EQ(chunker.messages(), out.size());
  return out;
}

// ---------------------------------------------------------------------------------------
// stream/

TEST(MeshStream, EffectiveChunkBytes) {
  EXPECT_EQ(*stream::EffectiveChunkBytes(0), 1u << 20);
  EXPECT_EQ(*stream::EffectiveChunkBytes(4096), 4096u);
  EXPECT_EQ(*stream::EffectiveChunkBytes(stream::kMaxChunkBytes), stream::kMaxChunkBytes);
  for (std::uint32_t bad : {1u, 255u, stream::kMaxChunkBytes + 1}) {
    auto r = stream::EffectiveChunkBytes(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(r.error().message.rfind("chunkBytes: " + std::to_string(bad), 0), 0u) << r.error().message;
  }
}

TEST(MeshStream, HeaderDescribesTheMesh) {
  const HexMesh mesh = SmallMesh();
  const v1::MeshHeader h = stream::MakeHeader(mesh);
  EXPECT_EQ(h.node_count(), mesh.node_count());
  EXPECT_EQ(h.hex_count(), mesh.hex_count());
  EXPECT_EQ(h.boundary_count(), mesh.quad_count());
  EXPECT_EQ(h.bbox_min().x(), 0.0);
  EXPECT_EQ(h.bbox_max().y(), 200.0);
  EXPECT_EQ(h.bbox_max().z(), 160.0);
  ASSERT_EQ(h.materials_size(), 3);
  EXPECT_EQ(h.materials(2).name(), "coil");
  ASSERT_EQ(static_cast<std::size_t>(h.boundary_tags_size()), mesh.boundary_tags.size());
  EXPECT_EQ(h.boundary_tags(0).name(), "xmin");
}

TEST(MeshStream, RoundTripInBoundedOrderedChunks) {
  const HexMesh mesh = SmallMesh();
  ASSERT_GT(mesh.hex_count(), 1000u);
  for (std::uint32_t chunk_bytes : {stream::kMinChunkBytes, 4096u, 65536u, stream::kDefaultChunkBytes}) {
    SCOPED_TRACE(chunk_bytes);
    const auto messages = Chunk(mesh, chunk_bytes);
    ASSERT_FALSE(messages.empty());
    EXPECT_TRUE(messages.front().has_header());
    int kind = 0;  // 0 nodes, 1 hexes, 2 boundary
    std::size_t next[3] = {0, 0, 0};
    for (std::size_t i = 1; i < messages.size(); ++i) {
      const auto& m = messages[i];
      EXPECT_LE(m.ByteSizeLong(), chunk_bytes) << "message " << i;
      const int k = m.has_nodes() ? 0 : m.has_hexes() ? 1 : m.has_boundary() ? 2 : -1;
      ASSERT_GE(k, kind) << "message " << i << " out of order";
      kind = k;
      const std::uint32_t first = k == 0 ? m.nodes().first_index() : k == 1 ? m.hexes().first_index() : m.boundary().first_index();
      EXPECT_EQ(first, next[k]);
      next[k] += k == 0 ? m.nodes().xyz_size() / 3 : k == 1 ? m.hexes().material_size() : m.boundary().tag_size();
    }
    EXPECT_EQ(next[0], mesh.node_count());
    EXPECT_EQ(next[1], mesh.hex_count());
    EXPECT_EQ(next[2], mesh.quad_count());
    if (chunk_bytes == 4096u) {
      EXPECT_GT(messages.size(), 100u);
    }

    stream::MeshAssembler assembler;
    for (const auto& m : messages) ASSERT_TRUE(assembler.Add(m).ok());
    ASSERT_TRUE(assembler.Finish().ok());
    EXPECT_EQ(assembler.chunks(), messages.size() - 1);
    ExpectSameMesh(assembler.Take(), mesh);
  }
}

TEST(MeshStream, AssemblerRejectsBrokenStreams) {
  const HexMesh mesh = SmallMesh();
  const auto good = Chunk(mesh, 4096);
  auto expect_broken = [](const std::vector<v1::GenerateResponse>& messages, const std::string& what) {
    stream::MeshAssembler a;
    Status s;
    for (const auto& m : messages) {
      s = a.Add(m);
      if (!s) break;
    }
    if (s) s = a.Finish();
    ASSERT_FALSE(s.ok()) << what;
    EXPECT_EQ(s.error().code, ErrorCode::kInternal);
    EXPECT_NE(s.error().message.find("invalid stream: "), std::string::npos) << s.error().message;
    EXPECT_NE(s.error().message.find(what), std::string::npos) << s.error().message;
  };
  {
    auto m = good;
    m.erase(m.begin());
    expect_broken(m, "before the header");
  }
  {
    auto m = good;
    m.insert(m.begin() + 1, good.front());
    expect_broken(m, "a second header");
  }
  {
    auto m = good;
    m.erase(m.begin() + 2);  // a node chunk missing: the next one does not follow on
    expect_broken(m, "first_index");
  }
  {
    auto m = good;
    m.pop_back();
    expect_broken(m, "boundary quads");
  }
  {
    auto m = good;
    for (auto& x : m)
      if (x.has_hexes()) {
        x.mutable_hexes()->set_nodes(0, mesh.node_count());
        break;
      }
    expect_broken(m, ">= node_count");
  }
  {
    auto m = good;
    for (auto& x : m)
      if (x.has_hexes()) {
        x.mutable_hexes()->set_material(0, 99);
        break;
      }
    expect_broken(m, "material 99");
  }
  {
    auto m = good;
    for (auto& x : m)
      if (x.has_boundary()) {
        x.mutable_boundary()->set_tag(0, 999);
        break;
      }
    expect_broken(m, "tag 999");
  }
  {  // a hex chunk before the last node chunk
    auto m = good;
    std::size_t last_nodes = 0, first_hexes = 0;
    for (std::size_t i = 0; i < m.size(); ++i) {
      if (m[i].has_nodes()) last_nodes = i;
      if (m[i].has_hexes() && first_hexes == 0) first_hexes = i;
    }
    std::swap(m[last_nodes], m[first_hexes]);
    expect_broken(m, "before all nodes");
  }
}

// ---------------------------------------------------------------------------------------
// server/worker_pool

TEST(WorkerPool, RefusesPastWorkersPlusQueueAndRunsWhatItTook) {
  server::WorkerPool pool(1, 1);
  std::mutex mutex;
  std::condition_variable cv;
  bool release = false;
  std::atomic<int> ran{0};
  auto blocker = [&] {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [&] { return release; });
    ++ran;
  };
  ASSERT_TRUE(pool.TrySubmit(blocker));
  // Wait until the worker has taken the first job, so the second one is queued.
  for (int i = 0; i < 200 && pool.busy() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(pool.busy(), 1);
  EXPECT_TRUE(pool.TrySubmit([&] { ++ran; }));
  EXPECT_EQ(pool.queued(), 1);
  EXPECT_FALSE(pool.TrySubmit([&] { ++ran; }));  // one running, one waiting: full
  {
    std::lock_guard<std::mutex> lock(mutex);
    release = true;
  }
  cv.notify_all();
  pool.Shutdown();  // lets the queued job run
  EXPECT_EQ(ran.load(), 2);
  EXPECT_FALSE(pool.TrySubmit([&] { ++ran; }));  // after Shutdown
}

TEST(WorkerPool, ZeroQueueTakesOnlyIdleWorkers) {
  server::WorkerPool pool(2, 0);
  std::atomic<bool> go{false};
  std::atomic<int> ran{0};
  auto job = [&] {
    while (!go.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ++ran;
  };
  EXPECT_TRUE(pool.TrySubmit(job));
  EXPECT_TRUE(pool.TrySubmit(job));
  EXPECT_FALSE(pool.TrySubmit(job));
  go = true;
  pool.Shutdown();
  EXPECT_EQ(ran.load(), 2);
}

TEST(StatusCodeName, Names) {
  EXPECT_STREQ(server::StatusCodeName(grpc::StatusCode::OK), "OK");
  EXPECT_STREQ(server::StatusCodeName(grpc::StatusCode::RESOURCE_EXHAUSTED), "RESOURCE_EXHAUSTED");
  EXPECT_STREQ(server::StatusCodeName(grpc::StatusCode::UNAVAILABLE), "UNAVAILABLE");
}

}  // namespace
}  // namespace hexmesh
