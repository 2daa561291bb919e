// hexmesh: the command-line client. `hexmesh mesh` meshes a model file and writes
// .msh / .vtu / .inp files and a quality report; `hexmesh recognize` writes the divided
// rectangular model for editing; `hexmesh health` asks a server how it is. Meshing runs in
// the process (--local) or on hexmesh-server(s) (--server TARGET, or $HEXMESH_SERVER when
// neither is given; --lb, TLS and token flags: client/connection.h). See README.md and
// `hexmesh --help`.
#include <csignal>
#include <cstdlib>

#include <atomic>
#include <iostream>
#include <map>
#include <string>

#include <CLI/CLI.hpp>

#include "client/commands.h"
#include "client/exit_codes.h"
#include "core/pipeline.h"

namespace {

std::atomic<bool> g_cancel{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void OnSignal(int signal) {
  g_cancel.store(true, std::memory_order_relaxed);
  // A second signal ends the process at once.
  std::signal(signal, SIG_DFL);
}

void InstallSignalHandlers() {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hexmesh::cli;

  CLI::App app{"hexmesh: all-hexahedral finite-element meshes from box, prism, cylinder, surface and\n"
               "CAD-file (DXF, STL, OBJ) models (shape recognition -> divided rectangular model ->\n"
               "27-tree with conforming templates -> boundary fitting of curved bodies)",
               "hexmesh"};
  app.footer(std::string("\n") + kExitCodesHelp);
  app.require_subcommand(1);
  app.set_version_flag("--version", "hexmesh 0.1.0");

  CommonOptions common;
  common.cancel = &g_cancel;
  bool local = false;
  const std::map<std::string, ProgressMode> progress_modes = {
      {"auto", ProgressMode::kAuto}, {"json", ProgressMode::kJson}, {"none", ProgressMode::kNone}};

  auto add_remote = [&](CLI::App* sub) {
    sub->add_option("--server", common.server,
                    "Mesh on this hexmesh-server: HOST:PORT, several (ipv4:HOST:PORT,HOST:PORT) or dns:///NAME:PORT "
                    "(a gRPC target); default $HEXMESH_SERVER when set and --local not given");
    sub->add_option("--deadline", common.deadline_seconds, "Give up after SECONDS, on a server or locally (exit 68)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--lb", common.connection_flags.lb,
                    "How calls pick among the --server addresses: pick_first (the first that answers) or "
                    "round_robin (each call the next)")
        ->check(CLI::IsMember({"pick_first", "round_robin"}))
        ->capture_default_str();
    sub->add_option("--tls-ca", common.connection_flags.tls_ca,
                    "TLS: trust servers whose certificate this CA (PEM) signed");
    sub->add_option("--tls-cert", common.connection_flags.tls_cert,
                    "TLS with a client certificate (PEM; for a server with --tls-client-ca); needs --tls-key");
    sub->add_option("--tls-key", common.connection_flags.tls_key, "The private key (PEM) of --tls-cert");
    sub->add_option("--auth-token-file", common.connection_flags.auth_token_file,
                    "Send the bearer token in this file (trailing newline ignored); default $HEXMESH_TOKEN when set");
  };
  auto add_common = [&](CLI::App* sub) {
    sub->add_flag("--local", local, "Mesh in this process (the default without --server and $HEXMESH_SERVER)");
    add_remote(sub);
    sub->add_flag("-q,--quiet", common.quiet, "No progress or log lines on stderr");
    sub->add_flag("-v,--verbose", common.verbose, "Log lines on stderr (-vv: debug too)");
    sub->add_option("--progress", common.progress,
                    "Progress on stderr: auto (a line when stderr is a terminal), json (one JSON event per line), none")
        ->transform(CLI::CheckedTransformer(progress_modes, CLI::ignore_case));
    sub->footer(std::string("\n") + kExitCodesHelp);
  };

  MeshCommand mesh;
  CLI::App* mesh_cmd = app.add_subcommand("mesh", "Mesh a model file (MeshRequest JSON)");
  mesh_cmd->add_option("MODEL", mesh.model_path, "Model file (JSON, see README.md)")->required();
  mesh_cmd->add_option("-o,--output", mesh.outputs,
                       "Mesh file to write, format by extension: .msh (Gmsh 4.1), .vtu (VTK), .inp (Abaqus); "
                       "repeatable")
      ->allow_extra_args(false);
  mesh_cmd->add_flag("--binary", mesh.binary, "Write .msh files in binary (default ASCII)");
  mesh_cmd->add_option("--stats-json", mesh.stats_json, "Write the quality report (QualityReport JSON) here");
  mesh_cmd->add_option("--attempt-threads", mesh.attempt_threads,
                       "With --local: fit attempts of the 3D method run at once, the next one ahead of the one "
                       "taken (same mesh as one by one; default 2; a server sets its own)")
      ->check(CLI::Range(1, hexmesh::kMaxAttemptThreads));
  mesh_cmd->add_option("--drm", mesh.drm_path,
                       "Mesh this edited divided model (from `hexmesh recognize`) instead of the recognized one");
  add_common(mesh_cmd);

  RecognizeCommand recognize;
  CLI::App* recognize_cmd =
      app.add_subcommand("recognize", "Write the divided rectangular model (DRM JSON) of a model file");
  recognize_cmd->add_option("MODEL", recognize.model_path, "Model file (JSON, see README.md)")->required();
  recognize_cmd->add_option("-o,--output", recognize.output, "DRM file to write (DividedModel JSON)")->required();
  add_common(recognize_cmd);

  HealthCommand health;
  CLI::App* health_cmd = app.add_subcommand(
      "health", "Ask a hexmesh-server (grpc.health.v1) whether it is serving: exit 0 SERVING, 78 NOT_SERVING");
  add_remote(health_cmd);
  health_cmd->add_option("--service", health.service, "Service to ask about (default: the whole server)");
  health_cmd->footer(std::string("\n") + kExitCodesHelp);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "hexmesh: error: " << e.what() << "\n"
              << "Run 'hexmesh --help' (or 'hexmesh <command> --help') for usage." << std::endl;
    return kExitUsage;
  }

  // The backend: --local, --server, else $HEXMESH_SERVER, else local.
  if (local && !common.server.empty()) {
    std::cerr << "hexmesh: error: --local and --server exclude each other" << std::endl;
    return kExitUsage;
  }
  if (!local && common.server.empty()) {
    const char* env = std::getenv("HEXMESH_SERVER");
    if (env != nullptr) common.server = env;
  }
  if (*health_cmd && common.server.empty()) {
    std::cerr << "hexmesh: error: health needs a server: --server HOST:PORT or $HEXMESH_SERVER" << std::endl;
    return kExitUsage;
  }
  if (!common.server.empty()) {
    std::string error;
    if (!LoadConnection(common.server, common.connection_flags, std::getenv("HEXMESH_TOKEN"), &common.connection,
                        &error)) {
      std::cerr << "hexmesh: error: " << error << std::endl;
      return kExitUsage;
    }
  }

  InstallSignalHandlers();
  if (*mesh_cmd) return RunMesh(mesh, common);
  if (*recognize_cmd) return RunRecognize(recognize, common);
  if (*health_cmd) return RunHealth(health, common);
  return kExitUsage;  // unreachable: require_subcommand(1)
}
