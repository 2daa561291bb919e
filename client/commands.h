// The CLI's subcommands. Each returns a process exit code (client/exit_codes.h) and prints
// errors on stderr as "hexmesh: error: ...".
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "client/connection.h"

namespace hexmesh::cli {

enum class ProgressMode {
  kAuto,  // a rewritten line on stderr when stderr is a terminal (and not --quiet)
  kJson,  // one JSON object per event and line on stderr, for pipelines
  kNone,
};

struct CommonOptions {
  bool quiet = false;   // no progress or log lines on stderr
  int verbose = 0;      // 1: info log lines on stderr, 2: debug too
  const std::atomic<bool>* cancel = nullptr;  // raised by SIGINT / SIGTERM
  std::string server;   // the gRPC target of hexmesh-server(s); "" = mesh in this process
  ConnectionFlags connection_flags;  // --lb, --tls-*, --auth-token-file, as given
  Connection connection;             // loaded from them by main() when server is set
  double deadline_seconds = 0.0;  // a server call's deadline, or a local run's; 0 = none
  ProgressMode progress = ProgressMode::kAuto;
};

struct MeshCommand {
  std::string model_path;
  std::vector<std::string> outputs;  // .msh / .vtu / .inp
  bool binary = false;               // binary .msh
  std::string stats_json;            // "" = none
  std::string drm_path;              // "" = none: use MeshRequest.drm if set
  int attempt_threads = 0;           // GenerateOptions::attempt_threads; 0 = not given (its default)
};

struct RecognizeCommand {
  std::string model_path;
  std::string output;  // the DRM JSON
};

struct HealthCommand {
  std::string service;  // "" = the whole server
};

int RunMesh(const MeshCommand& command, const CommonOptions& common);
int RunRecognize(const RecognizeCommand& command, const CommonOptions& common);
// grpc.health.v1 check of common.server: prints the status; 0 when SERVING.
int RunHealth(const HealthCommand& command, const CommonOptions& common);

}  // namespace hexmesh::cli
