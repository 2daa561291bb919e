#include "client/remote.h"

#include <chrono>
#include <memory>
#include <optional>
#include <thread>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/wire_format_lite.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "client/watcher.h"
#include "hexmesh/v1/mesh_service.grpc.pb.h"
#include "stream/mesh_stream.h"

namespace hexmesh::cli {
namespace {

using SystemTime = std::chrono::system_clock::time_point;

// The end of all attempts of a call (max() = none).
SystemTime Deadline(const RemoteOptions& options) {
  if (options.deadline_seconds <= 0.0) return SystemTime::max();
  return std::chrono::system_clock::now() + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                                std::chrono::duration<double>(options.deadline_seconds));
}

void Prepare(grpc::ClientContext* context, const RemoteOptions& options, SystemTime deadline) {
  if (deadline != SystemTime::max()) context->set_deadline(deadline);
  AddCredentials(options.connection, context);
}

// Cancels the call when the CLI's cancel flag rises (Ctrl-C), for as long as it lives.
class CancelWatch {
 public:
  CancelWatch(grpc::ClientContext* context, const std::atomic<bool>* cancel) {
    if (cancel == nullptr) return;
    watcher_.emplace(std::chrono::milliseconds(20), [context, cancel] {
      if (!cancel->load(std::memory_order_relaxed)) return false;
      context->TryCancel();
      return true;
    });
  }

 private:
  std::optional<Watcher> watcher_;
};

grpc::Status Broken(const std::string& message) {
  return grpc::Status(grpc::StatusCode::INTERNAL, "invalid stream: " + message);
}

// One Generate call. *started: a message came, so gRPC will not have retried the call.
grpc::Status GenerateOnce(v1::MeshService::Stub* stub, const v1::MeshRequest& request, const RemoteOptions& options,
                          SystemTime deadline, const std::function<void(const v1::Progress&)>& progress,
                          RemoteMesh* out, bool* started) {
  grpc::ClientContext context;
  Prepare(&context, options, deadline);
  CancelWatch watch(&context, options.cancel);
  std::unique_ptr<grpc::ClientReader<v1::GenerateResponse>> reader = stub->Generate(&context, request);

  stream::MeshAssembler assembler;
  bool have_quality = false;
  grpc::Status broken;  // a contract violation seen while reading
  std::uint64_t items = 0, total = 0;
  v1::GenerateResponse event;
  while (reader->Read(&event)) {
    *started = true;
    if (have_quality) {
      broken = Broken("a message after the quality report");
      break;
    }
    switch (event.event_case()) {
      case v1::GenerateResponse::kProgress:
        if (assembler.has_header()) {
          broken = Broken("a progress event after the header");
        } else if (progress) {
          progress(event.progress());
        }
        break;
      case v1::GenerateResponse::kQuality:
        if (Status s = assembler.Finish(); !s) {
          broken = grpc::Status(grpc::StatusCode::INTERNAL, s.error().message);
          break;
        }
        out->quality = std::move(*event.mutable_quality());
        have_quality = true;
        break;
      case v1::GenerateResponse::kHeader:
      case v1::GenerateResponse::kNodes:
      case v1::GenerateResponse::kHexes:
      case v1::GenerateResponse::kBoundary: {
        if (Status s = assembler.Add(event); !s) {
          broken = grpc::Status(grpc::StatusCode::INTERNAL, s.error().message);
          break;
        }
        if (event.event_case() == v1::GenerateResponse::kHeader) {
          total = std::uint64_t{event.header().node_count()} + event.header().hex_count() +
                  event.header().boundary_count();
        } else {
          items += event.has_nodes()  ? static_cast<std::uint64_t>(event.nodes().xyz_size() / 3)
                   : event.has_hexes() ? static_cast<std::uint64_t>(event.hexes().material_size())
                                       : static_cast<std::uint64_t>(event.boundary().tag_size());
        }
        if (progress) {
          v1::Progress p;
          p.set_stage("receive");
          p.set_fraction(total == 0 ? 1.0 : static_cast<double>(items) / static_cast<double>(total));
          p.set_message("mesh chunks");
          p.set_hexes_so_far(assembler.header().hex_count());
          progress(p);
        }
        break;
      }
      default:
        broken = Broken("an event of unknown kind " + std::to_string(event.event_case()));
        break;
    }
    if (!broken.ok()) break;
  }
  if (!broken.ok()) {
    context.TryCancel();
    reader->Finish();
    return broken;
  }
  grpc::Status status = reader->Finish();
  if (!status.ok()) return status;
  if (!have_quality) return Broken("the stream ended without the quality report");
  out->chunks = assembler.chunks();
  out->mesh = assembler.Take();
  return status;
}

}  // namespace

grpc::Status RemoteGenerate(const v1::MeshRequest& request, const RemoteOptions& options,
                            const std::function<void(const v1::Progress&)>& progress, RemoteMesh* out) {
  // One channel for every attempt: its balancer knows which replicas are gone.
  auto stub = v1::MeshService::NewStub(MakeChannel(options.connection));
  const SystemTime deadline = Deadline(options);
  for (int attempt = 1;; ++attempt) {
    bool started = false;
    grpc::Status status = GenerateOnce(stub.get(), request, options, deadline, progress, out, &started);
    const bool cancelled = options.cancel != nullptr && options.cancel->load(std::memory_order_relaxed);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE || !started || attempt >= kStreamAttempts ||
        cancelled || std::chrono::system_clock::now() >= deadline) {
      return status;
    }
    if (options.warn) {
      options.warn("UNAVAILABLE after the stream began (" + status.error_message() + "); retrying on a new call (" +
                   std::to_string(attempt + 1) + " of " + std::to_string(kStreamAttempts) + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100 << (attempt - 1)));
  }
}

grpc::Status RemoteRecognize(const v1::MeshRequest& request, const RemoteOptions& options, v1::DividedModel* out) {
  // Unary: the response is the whole answer, so gRPC's retry policy covers every failure.
  auto stub = v1::MeshService::NewStub(MakeChannel(options.connection));
  grpc::ClientContext context;
  Prepare(&context, options, Deadline(options));
  CancelWatch watch(&context, options.cancel);
  return stub->Recognize(&context, request, out);
}

grpc::Status RemoteHealth(const RemoteOptions& options, const std::string& service, int* serving_status) {
  // grpc.health.v1 messages by hand (HealthCheckRequest{string service = 1},
  // HealthCheckResponse{enum status = 1}): two fields do not need generated code.
  std::string request_bytes;
  if (!service.empty()) {  // the streams flush when they go out of scope
    google::protobuf::io::StringOutputStream raw(&request_bytes);
    google::protobuf::io::CodedOutputStream coded(&raw);
    coded.WriteTag((1 << 3) | 2);
    coded.WriteVarint32(static_cast<std::uint32_t>(service.size()));
    coded.WriteString(service);
  }
  grpc::Slice slice(request_bytes);
  grpc::ByteBuffer request(&slice, 1);

  grpc::GenericStub stub(MakeChannel(options.connection));
  grpc::ClientContext context;
  Prepare(&context, options, Deadline(options));
  CancelWatch watch(&context, options.cancel);
  grpc::CompletionQueue cq;
  std::unique_ptr<grpc::GenericClientAsyncResponseReader> call =
      stub.PrepareUnaryCall(&context, "/grpc.health.v1.Health/Check", request, &cq);
  call->StartCall();
  grpc::ByteBuffer response;
  grpc::Status status;
  call->Finish(&response, &status, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  cq.Next(&tag, &ok);
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  if (!status.ok()) return status;

  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response.Dump(&slices).ok()) {
    for (const grpc::Slice& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  google::protobuf::io::CodedInputStream in(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                            static_cast<int>(bytes.size()));
  *serving_status = 0;
  for (std::uint32_t tag_value; (tag_value = in.ReadTag()) != 0;) {
    if (tag_value == ((1 << 3) | 0)) {
      std::uint32_t v = 0;
      if (!in.ReadVarint32(&v)) break;
      *serving_status = static_cast<int>(v);
    } else if (!google::protobuf::internal::WireFormatLite::SkipField(&in, tag_value)) {
      break;
    }
  }
  return status;
}

}  // namespace hexmesh::cli
