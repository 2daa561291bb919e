// The CLI's remote backend: MeshService calls on a hexmesh-server (--server TARGET or
// $HEXMESH_SERVER; client/connection.h), and the standard grpc.health.v1 check. Every call
// honours the CLI's cancel flag (Ctrl-C cancels the call) and an optional deadline. A failed
// call returns its gRPC status; the CLI exits 64 + its code.
//
// Retries: gRPC's retry policy (the service config) retries UNAVAILABLE only before the
// response starts. A Generate stream that breaks with UNAVAILABLE later (its replica died or
// went away mid-stream) is started again on a new call, up to kStreamAttempts in all: the
// mesh is deterministic and nothing is written before the whole stream is in.
#pragma once

#include <atomic>
#include <functional>
#include <string>

#include <grpcpp/support/status.h>

#include "client/connection.h"
#include "core/hex_mesh.h"
#include "hexmesh/v1/mesh_service.pb.h"

namespace hexmesh::cli {

struct RemoteOptions {
  Connection connection;                      // target, balancing, TLS, token
  double deadline_seconds = 0.0;              // 0 = none; for all attempts together
  const std::atomic<bool>* cancel = nullptr;  // raised by SIGINT / SIGTERM
  std::function<void(const std::string&)> warn;  // told about each retry; may be empty
};

// Generate calls started in all when streams break with UNAVAILABLE after they began.
inline constexpr int kStreamAttempts = 4;

struct RemoteMesh {
  HexMesh mesh;               // rebuilt from the header and chunks
  v1::QualityReport quality;  // the stream's last message
  std::size_t chunks = 0;
};

// Generate: `progress` sees every Progress event, then one ("receive", fraction of items
// received) per chunk (from the start again after a retry). A stream that breaks the contract of mesh_service.proto ends with
// INTERNAL ("invalid stream: ...").
grpc::Status RemoteGenerate(const v1::MeshRequest& request, const RemoteOptions& options,
                            const std::function<void(const v1::Progress&)>& progress, RemoteMesh* out);

grpc::Status RemoteRecognize(const v1::MeshRequest& request, const RemoteOptions& options, v1::DividedModel* out);

// grpc.health.v1.Health/Check of `service` ("" = the whole server). *serving_status is the
// HealthCheckResponse status: 1 SERVING, 2 NOT_SERVING, 3 SERVICE_UNKNOWN, 0 UNKNOWN.
grpc::Status RemoteHealth(const RemoteOptions& options, const std::string& service, int* serving_status);

}  // namespace hexmesh::cli
