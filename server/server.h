// hexmesh-server: options and the process's life (listen, serve, drain on SIGTERM/SIGINT).
#pragma once

#include <cstdint>
#include <string>

#include "server/security.h"

namespace hexmesh::server {

struct ServerOptions {
  std::string listen = "127.0.0.1:50051";  // host:port; port 0 picks a free one (printed)
  int max_concurrent = 0;                  // meshing workers; 0 = the number of cores
  int max_queued = -1;                     // jobs waiting for a worker; -1 = max_concurrent
  // Fit attempts a call runs at once (GenerateOptions::attempt_threads, 1 or 2); 0 = the cores
  // over the workers (1 to 2), so that busy workers do not crowd each other's cores.
  int attempt_threads = 0;
  std::uint64_t max_elements = 0;          // server-wide hex cap; 0 = the request's own budget
  std::uint64_t max_request_bytes = 64ull << 20;
  std::string metrics_listen;              // "" = no metrics endpoint
  std::string log_level = "info";
  bool log_json = false;
  double grace_seconds = 30.0;             // how long calls in flight may finish after SIGTERM
  // Transport security and auth (server/security.h); the files are read by
  // ParseServerOptions into `security`, before anything binds.
  std::string tls_cert, tls_key, tls_client_ca, auth_token_file;
  SecurityConfig security;
  std::string health_listen;               // "" = none; else a plaintext port serving only health
  // Connections are closed (GOAWAY) after this age, so clients re-resolve and spread over
  // new replicas; calls in flight then get the grace to finish. 0 = never.
  double max_connection_age_seconds = 300.0;
  double max_connection_age_grace_seconds = 600.0;
};

// Parses the command line. Returns -1 to go on, or the exit code (0 for --help, 2 usage).
int ParseServerOptions(int argc, char** argv, ServerOptions* options);

// Blocks SIGINT, SIGTERM and SIGUSR1 in the calling thread (and so in every thread it starts
// later): the server takes them on its own signal thread with sigwait. Call first in main.
void BlockServerSignals();

// Serves until SIGTERM or SIGINT, then drains: health NOT_SERVING, new calls UNAVAILABLE,
// calls in flight finish (up to grace_seconds; a second signal cancels them at once).
// Prints "listening on HOST:PORT" on stdout once serving. Returns the exit code: 0 after
// a drain, 1 when the server cannot start.
int RunServer(const ServerOptions& options);

}  // namespace hexmesh::server
