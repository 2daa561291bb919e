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

#include <CLI/CLI.hpp>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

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
  MeshServiceImpl service(config, &pool, &metrics);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.listen, grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  builder.SetMaxReceiveMessageSize(static_cast<int>(options.max_request_bytes));
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);  // a port in use is an error, not shared
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    Log(Level::kError, "cannot listen", {{"address", options.listen}});
    std::fprintf(stderr, "hexmesh-server: error: cannot listen on %s\n", options.listen.c_str());
    return 1;
  }
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
  health->SetServingStatus(true);
  health->SetServingStatus(kServiceName, true);

  const std::string bound = BoundAddress(options.listen, port);
  Log(Level::kInfo, "listening",
      {{"address", bound}, {"workers", workers}, {"queue", queued}, {"max_elements", options.max_elements},
       {"max_request_bytes", options.max_request_bytes}});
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
  health->SetServingStatus(kServiceName, false);
  health->SetServingStatus(false);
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
  pool.Shutdown();
  server->Wait();
  stop_heartbeat.store(true);
  heartbeat.join();
  pthread_kill(signal_thread.native_handle(), SIGUSR1);
  signal_thread.join();
  Log(Level::kInfo, "stopped");
  return 0;
}

}  // namespace hexmesh::server
