#include "server/server.h"

#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include "core/pipeline.h"
#include "server/logging.h"
#include "server/mesh_service.h"
#include "server/metrics.h"
#include "server/worker_pool.h"

namespace hexmesh::server {
namespace {

constexpr const char* kServiceName = "hexmesh.v1.MeshService";

sigset_t ServerSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGUSR1);  // internal: ends the signal thread
  return set;
}

// The host part of "host:port" and the port that was bound.
std::string BoundAddress(const std::string& listen, int port) {
  const std::size_t colon = listen.rfind(':');
  const std::string host = colon == std::string::npos ? listen : listen.substr(0, colon);
  return host + ":" + std::to_string(port);
}

// The first signal, as the main thread waits for it.
struct SignalState {
  std::mutex mutex;
  std::condition_variable cv;
  int first = 0;
  int count = 0;
};

}  // namespace

void BlockServerSignals() {
  const sigset_t set = ServerSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

int ParseServerOptions(int argc, char** argv, ServerOptions* options) {
  CLI::App app{"hexmesh-server: the hexmesh meshing service (gRPC hexmesh.v1.MeshService, grpc.health.v1.Health, "
               "server reflection)",
               "hexmesh-server"};
  app.add_option("--listen", options->listen, "Address to serve on, host:port (port 0: any free port, printed)")
      ->capture_default_str();
  app.add_option("--max-concurrent", options->max_concurrent,
                 "Meshing workers: calls meshed at the same time (default: the number of cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-queued", options->max_queued,
                 "Calls waiting for a worker; past workers + queue a call gets RESOURCE_EXHAUSTED at once "
                 "(default: --max-concurrent)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--attempt-threads", options->attempt_threads,
                 "Fit attempts of the 3D method one call runs at once, the next one ahead of the one "
                 "taken: 1 or 2 (default: the cores over --max-concurrent, 1 to 2)")
      ->check(CLI::Range(0, kMaxAttemptThreads));
  app.add_option("--max-elements", options->max_elements,
                 "Largest mesh (hexes) the server makes, whatever the request's own budget (default: no cap)");
  app.add_option("--max-request-bytes", options->max_request_bytes,
                 "Largest request message; larger ones get RESOURCE_EXHAUSTED")
      ->capture_default_str();
  app.add_option("--metrics-listen", options->metrics_listen,
                 "Serve Prometheus metrics at http://ADDR/metrics (host:port)");
  app.add_option("--log-level", options->log_level, "trace, debug, info, warn, error or off")->capture_default_str();
  app.add_flag("--log-json", options->log_json, "Log one JSON object per line");
  app.add_option("--grace-seconds", options->grace_seconds,
                 "After SIGTERM/SIGINT, how long calls in flight may finish before they are cancelled")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--tls-cert", options->tls_cert, "Serve TLS with this certificate chain (PEM); needs --tls-key");
  app.add_option("--tls-key", options->tls_key, "The private key (PEM) of --tls-cert");
  app.add_option("--tls-client-ca", options->tls_client_ca,
                 "Mutual TLS: require client certificates signed by this CA (PEM)");
  app.add_option("--auth-token-file", options->auth_token_file,
                 "MeshService calls need 'authorization: Bearer <token>' metadata with the token in this file "
                 "(trailing newline ignored), else UNAUTHENTICATED; health needs none");
  app.add_option("--health-listen", options->health_listen,
                 "Also serve grpc.health.v1 alone, plaintext and without a token, on host:port (for "
                 "probes of a TLS server)");
  app.add_option("--max-connection-age-seconds", options->max_connection_age_seconds,
                 "Close each client connection after about this long (GOAWAY), so clients re-resolve and spread "
                 "over new replicas; 0 = never")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-connection-age-grace-seconds", options->max_connection_age_grace_seconds,
                 "How long calls in flight on a connection closed for its age may still run; at least the longest "
                 "call")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.footer("\nExit status: 0 after a clean shutdown (SIGTERM or SIGINT), 1 when the server cannot start, "
             "2 on a usage error.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "hexmesh-server: error: " << e.what() << "\nRun 'hexmesh-server --help' for usage." << std::endl;
    return 2;
  }
  Level level;
  if (!ParseLevel(options->log_level, &level)) {
    std::cerr << "hexmesh-server: error: --log-level " << options->log_level
              << ": use trace, debug, info, warn, error or off" << std::endl;
    return 2;
  }
  if (options->max_request_bytes < 1024 || options->max_request_bytes > static_cast<std::uint64_t>(INT_MAX)) {
    std::cerr << "hexmesh-server: error: --max-request-bytes " << options->max_request_bytes
              << ": must be between 1024 and " << INT_MAX << std::endl;
    return 2;
  }
  if (options->listen.find(':') == std::string::npos) {
    std::cerr << "hexmesh-server: error: --listen " << options->listen << ": expected host:port" << std::endl;
    return 2;
  }
  if (!options->health_listen.empty() && options->health_listen.find(':') == std::string::npos) {
    std::cerr << "hexmesh-server: error: --health-listen " << options->health_listen << ": expected host:port"
              << std::endl;
    return 2;
  }
  const auto ends_with_port_0 = [](const std::string& a) { return a.size() >= 2 && a.compare(a.size() - 2, 2, ":0") == 0; };
  if (!options->health_listen.empty() && options->health_listen == options->listen &&
      !ends_with_port_0(options->listen)) {
    std::cerr << "hexmesh-server: error: --health-listen " << options->health_listen << ": the same as --listen"
              << std::endl;
    return 2;
  }
  constexpr double kMaxAgeSeconds = INT_MAX / 1000.0;  // gRPC takes milliseconds as an int
  if (options->max_connection_age_seconds > kMaxAgeSeconds ||
      options->max_connection_age_grace_seconds > kMaxAgeSeconds) {
    std::cerr << "hexmesh-server: error: --max-connection-age-seconds and --max-connection-age-grace-seconds must "
                 "be at most "
              << static_cast<int>(kMaxAgeSeconds) << std::endl;
    return 2;
  }
  std::string error;
  if (!LoadSecurity(options->tls_cert, options->tls_key, options->tls_client_ca, options->auth_token_file,
                    &options->security, &error)) {
    std::cerr << "hexmesh-server: error: " << error << std::endl;
    return 2;
  }
  return -1;
}

int RunServer(const ServerOptions& options) {
  Level level = Level::kInfo;
  ParseLevel(options.log_level, &level);
  InitLogging(level, options.log_json);

  const int workers = options.max_concurrent > 0
                          ? options.max_concurrent
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int queued = options.max_queued >= 0 ? options.max_queued : workers;

  Metrics metrics;
  if (!options.metrics_listen.empty()) {
    std::string error;
    const int port = metrics.Listen(options.metrics_listen, &error);
    if (port < 0) {
      Log(Level::kError, "cannot serve metrics", {{"address", options.metrics_listen}, {"error", error}});
      return 1;
    }
    const std::string bound = BoundAddress(options.metrics_listen, port);
    Log(Level::kInfo, "metrics", {{"address", bound}});
    std::printf("metrics on %s\n", bound.c_str());
  }

  WorkerPool pool(workers, queued);
  ServiceConfig config;
  config.max_elements = options.max_elements;
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  config.attempt_threads =
      options.attempt_threads > 0 ? options.attempt_threads : std::clamp(cores / workers, 1, kMaxAttemptThreads);
  config.auth_token = options.security.token;
  MeshServiceImpl service(config, &pool, &metrics);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.listen, MakeServerCredentials(options.security), &port);
  builder.RegisterService(&service);
  builder.SetMaxReceiveMessageSize(static_cast<int>(options.max_request_bytes));
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);  // a port in use is an error, not shared
  if (options.max_connection_age_seconds > 0.0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS,
                               static_cast<int>(options.max_connection_age_seconds * 1000.0));
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                               static_cast<int>(options.max_connection_age_grace_seconds * 1000.0));
  }
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    const bool tls = !options.security.cert_pem.empty();
    Log(Level::kError, "cannot listen", {{"address", options.listen}, {"tls", tls ? "on" : "off"}});
    std::fprintf(stderr, "hexmesh-server: error: cannot listen on %s%s\n", options.listen.c_str(),
                 tls ? " (in use, or gRPC rejected --tls-cert / --tls-key: do they match?)" : "");
    return 1;
  }
  // Probes: the same statuses on the main port and on the plaintext health-only port.
  std::unique_ptr<grpc::Server> health_server;
  int health_port = 0;
  if (!options.health_listen.empty()) {
    grpc::ServerBuilder health_builder;
    health_builder.AddListeningPort(options.health_listen, grpc::InsecureServerCredentials(), &health_port);
    health_builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
    health_server = health_builder.BuildAndStart();
    if (!health_server || health_port == 0) {
      Log(Level::kError, "cannot listen", {{"address", options.health_listen}});
      std::fprintf(stderr, "hexmesh-server: error: cannot listen on --health-listen %s\n",
                   options.health_listen.c_str());
      server->Shutdown();
      return 1;
    }
  }
  std::vector<grpc::HealthCheckServiceInterface*> healths = {server->GetHealthCheckService()};
  if (health_server) healths.push_back(health_server->GetHealthCheckService());
  auto set_serving = [&healths](bool serving) {
    for (grpc::HealthCheckServiceInterface* health : healths) {
      health->SetServingStatus(kServiceName, serving);
      health->SetServingStatus(serving);
    }
  };
  set_serving(true);

  const std::string bound = BoundAddress(options.listen, port);
  if (health_server) {
    const std::string health_bound = BoundAddress(options.health_listen, health_port);
    Log(Level::kInfo, "health", {{"address", health_bound}});
    std::printf("health on %s\n", health_bound.c_str());
  }
  Log(Level::kInfo, "listening",
      {{"address", bound}, {"workers", workers}, {"queue", queued}, {"attempt_threads", config.attempt_threads},
       {"max_elements", options.max_elements}, {"max_request_bytes", options.max_request_bytes},
       {"tls", options.security.cert_pem.empty() ? "off" : options.security.client_ca_pem.empty() ? "on" : "mutual"},
       {"token", options.security.token.empty() ? "off" : "on"},
       {"max_connection_age_seconds", options.max_connection_age_seconds}});
  std::printf("listening on %s\n", bound.c_str());
  std::fflush(stdout);

  // Heartbeat: progress for quiet calls, the pool gauges.
  std::atomic<bool> stop_heartbeat{false};
  std::thread heartbeat([&] {
    while (!stop_heartbeat.load()) {
      service.Heartbeat();
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });

  // Signals, on their own thread (sigwait; no handler).
  SignalState signals;
  std::thread signal_thread([&] {
    const sigset_t set = ServerSignals();
    for (;;) {
      int sig = 0;
      if (sigwait(&set, &sig) != 0) continue;
      if (sig == SIGUSR1) return;
      int count;
      {
        std::lock_guard<std::mutex> lock(signals.mutex);
        count = ++signals.count;
        if (count == 1) signals.first = sig;
      }
      if (count == 1) {
        signals.cv.notify_all();
      } else {
        Log(Level::kWarn, "second signal: cancelling the calls in flight", {{"signal", sig == SIGINT ? "SIGINT" : "SIGTERM"}});
        service.CancelAll();
      }
    }
  });

  int first;
  {
    std::unique_lock<std::mutex> lock(signals.mutex);
    signals.cv.wait(lock, [&] { return signals.count > 0; });
    first = signals.first;
  }

  // Drain.
  set_serving(false);
  service.StartDraining();
  Log(Level::kInfo, "draining",
      {{"signal", first == SIGINT ? "SIGINT" : "SIGTERM"}, {"in_flight", service.in_flight()},
       {"grace_seconds", options.grace_seconds}});
  const auto grace_end = std::chrono::steady_clock::now() +
                         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(options.grace_seconds));
  if (!service.WaitIdle(grace_end)) {
    Log(Level::kWarn, "grace period over: cancelling the calls in flight", {{"in_flight", service.in_flight()}});
    service.CancelAll();
  }
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
  if (health_server) health_server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  pool.Shutdown();
  server->Wait();
  if (health_server) health_server->Wait();
  stop_heartbeat.store(true);
  heartbeat.join();
  pthread_kill(signal_thread.native_handle(), SIGUSR1);
  signal_thread.join();
  Log(Level::kInfo, "stopped");
  return 0;
}

}  // namespace hexmesh::server
