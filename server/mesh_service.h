// hexmesh.v1.MeshService on gRPC's callback API. The gRPC threads only accept calls and
// move messages; meshing runs on the WorkerPool. Per call:
//   accepted   -> counted in flight; UNAUTHENTICATED without the token (when the server has
//                 one), UNAVAILABLE while the server drains, RESOURCE_EXHAUSTED at once when
//                 the pool and its queue are full (all in Admit, the one place);
//   queued     -> "queued" progress events every half second;
//   working    -> the core's progress events (coalesced, refreshed at least every half
//                 second), the client's cancel or deadline raising the RunContext cancel flag;
//   streaming  -> header, node / hex / boundary chunks made one at a time from the mesh
//                 (at most kSendDepth messages waiting), then the quality report;
//   done       -> one log line, the metrics.
// Core errors become statuses through convert::ToGrpcStatus, the one mapping.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <set>
#include <string>

#include <grpcpp/grpcpp.h>

#include "hexmesh/v1/mesh_service.grpc.pb.h"

namespace hexmesh::server {

class Metrics;
class WorkerPool;
class CallBase;

struct ServiceConfig {
  std::uint64_t max_elements = 0;  // GenerateOptions.max_elements_cap; 0 = only the request's budget
  int attempt_threads = 1;         // GenerateOptions.attempt_threads
  std::string auth_token;          // "" = none; else calls need "authorization: Bearer <token>"
};

// The name of a status code ("OK", "INVALID_ARGUMENT", ...), as logged and in metrics.
const char* StatusCodeName(grpc::StatusCode code);

class MeshServiceImpl final : public v1::MeshService::CallbackService {
 public:
  MeshServiceImpl(ServiceConfig config, WorkerPool* pool, Metrics* metrics);
  ~MeshServiceImpl() override;

  grpc::ServerWriteReactor<v1::GenerateResponse>* Generate(grpc::CallbackServerContext* context,
                                                           const v1::MeshRequest* request) override;
  grpc::ServerUnaryReactor* Recognize(grpc::CallbackServerContext* context, const v1::MeshRequest* request,
                                      v1::DividedModel* response) override;

  // From now on new calls end with UNAVAILABLE; calls in flight go on.
  void StartDraining();
  // Waits until no call is in flight or `deadline`; true when idle.
  bool WaitIdle(std::chrono::steady_clock::time_point deadline);
  // Raises the cancel flag of every call in flight (the end of the grace period).
  void CancelAll();
  int in_flight() const;
  // Sends a progress event on every queued or working Generate call that has been quiet for
  // half a second; called every ~200 ms by the server's heartbeat thread.
  void Heartbeat();

  // For the calls.
  const ServiceConfig& config() const { return config_; }
  void Register(CallBase* call);
  void Finished(CallBase* call);  // logs, counts, unregisters

 private:
  // Registers the call, then rejects it (token, draining, busy) or submits it to the pool.
  template <typename Call>
  Call* Admit(Call* call, const grpc::CallbackServerContext& context);

  ServiceConfig config_;
  WorkerPool* pool_;
  Metrics* metrics_;
  mutable std::mutex mutex_;
  std::condition_variable idle_;
  std::set<CallBase*> calls_;
  bool draining_ = false;
};

}  // namespace hexmesh::server
