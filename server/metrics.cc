#include "server/metrics.h"

#include <exception>

#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

namespace hexmesh::server {

struct Metrics::Impl {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  prometheus::Family<prometheus::Counter>& calls =
      prometheus::BuildCounter().Name("hexmesh_calls_total").Help("Calls finished, by method and gRPC status code").Register(*registry);
  prometheus::Family<prometheus::Histogram>& durations = prometheus::BuildHistogram()
                                                             .Name("hexmesh_call_duration_seconds")
                                                             .Help("Call durations in seconds, by method")
                                                             .Register(*registry);
  prometheus::Gauge& in_flight = prometheus::BuildGauge()
                                     .Name("hexmesh_calls_in_flight")
                                     .Help("Calls accepted and not finished")
                                     .Register(*registry)
                                     .Add({});
  prometheus::Counter& hexes =
      prometheus::BuildCounter().Name("hexmesh_hexes_total").Help("Hexes made by finished Generate calls").Register(*registry).Add({});
  prometheus::Gauge& busy =
      prometheus::BuildGauge().Name("hexmesh_workers_busy").Help("Meshing workers running a job").Register(*registry).Add({});
  prometheus::Gauge& queued =
      prometheus::BuildGauge().Name("hexmesh_jobs_queued").Help("Jobs waiting for a meshing worker").Register(*registry).Add({});
  std::unique_ptr<prometheus::Exposer> exposer;
};

Metrics::Metrics() : impl_(std::make_unique<Impl>()) {}
Metrics::~Metrics() = default;

int Metrics::Listen(const std::string& address, std::string* error) {
  try {
    impl_->exposer = std::make_unique<prometheus::Exposer>(address, 1);
    impl_->exposer->RegisterCollectable(impl_->registry);
    const std::vector<int> ports = impl_->exposer->GetListeningPorts();
    return ports.empty() ? 0 : ports.front();
  } catch (const std::exception& e) {
    *error = e.what();
    impl_->exposer.reset();
    return -1;
  }
}

void Metrics::CallStarted() { impl_->in_flight.Increment(); }

void Metrics::CallFinished(const std::string& method, const std::string& code, double seconds, std::uint64_t hexes) {
  impl_->in_flight.Decrement();
  impl_->calls.Add({{"method", method}, {"code", code}}).Increment();
  static const prometheus::Histogram::BucketBoundaries kBuckets = {0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1,
                                                                   2.5,   5,    10,    30,   60,  120, 300};
  impl_->durations.Add({{"method", method}}, kBuckets).Observe(seconds);
  if (hexes > 0) impl_->hexes.Increment(static_cast<double>(hexes));
}

void Metrics::SetPool(int busy, int queued) {
  impl_->busy.Set(busy);
  impl_->queued.Set(queued);
}

}  // namespace hexmesh::server
