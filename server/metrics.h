// Prometheus metrics of the server (prometheus-cpp's pull exposer on --metrics-listen):
//   hexmesh_calls_total{method,code}            calls finished, by gRPC status code name
//   hexmesh_call_duration_seconds{method}       histogram of call durations
//   hexmesh_calls_in_flight                     calls accepted and not finished
//   hexmesh_hexes_total                         hexes made by finished Generate calls
//   hexmesh_workers_busy, hexmesh_jobs_queued   the meshing pool
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace hexmesh::server {

class Metrics {
 public:
  Metrics();
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  // Starts the HTTP exposer (GET /metrics) on `address` ("127.0.0.1:9464"; port 0 picks a
  // free one). Returns the bound port, or -1 with `error` set.
  int Listen(const std::string& address, std::string* error);

  void CallStarted();
  void CallFinished(const std::string& method, const std::string& code, double seconds, std::uint64_t hexes);
  void SetPool(int busy, int queued);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hexmesh::server
