#include "server/mesh_service.h"

#include <atomic>
#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "convert/grpc_status.h"
#include "convert/model_from_proto.h"
#include "convert/quality_to_proto.h"
#include "core/pipeline.h"
#include "server/logging.h"
#include "server/metrics.h"
#include "server/security.h"
#include "server/worker_pool.h"
#include "stream/mesh_stream.h"
#include "stream/status_name.h"

namespace hexmesh::server {

using Clock = std::chrono::steady_clock;

const char* StatusCodeName(grpc::StatusCode code) { return stream::StatusCodeName(code); }

// ---------------------------------------------------------------------------------------
// What every call has: identity for the log line, the cancel flag, the final status.

class CallBase {
 public:
  CallBase(MeshServiceImpl* service, const char* method, grpc::CallbackServerContext* context,
           const v1::MeshRequest* request)
      : service_(service),
        method_(method),
        context_(context),
        request_(request),
        peer_(context->peer()),
        name_(request->name()),
        start_(Clock::now()),
        deadline_(context->deadline()) {}
  virtual ~CallBase() = default;

  // The server gives up on the call (grace period over): stop the work.
  virtual void Cancel() { cancel_.store(true); }
  virtual void Heartbeat(Clock::time_point /*now*/) {}

  const char* method() const { return method_; }
  const std::string& peer() const { return peer_; }
  const std::string& name() const { return name_; }
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  std::uint64_t hexes() const { return hexes_; }

  // The status as the client saw it: a client that went away saw CANCELLED or, past its
  // deadline, DEADLINE_EXCEEDED, whatever the server meant to send.
  grpc::Status outcome() const {
    if (client_cancelled_.load()) {
      const bool past_deadline = deadline_ != std::chrono::system_clock::time_point::max() &&
                                 std::chrono::system_clock::now() >= deadline_;
      return past_deadline ? grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "deadline exceeded")
                           : grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client");
    }
    return status_;
  }

 protected:
  RunContext MakeRunContext() {
    RunContext ctx;
    ctx.cancel = &cancel_;
    if (LogEnabled(Level::kDebug)) {
      ctx.log = [this](LogLevel level, std::string_view message) {
        Log(level == LogLevel::kWarning ? Level::kWarn : Level::kDebug, message,
            {{"method", method_}, {"peer", peer_}});
      };
    }
    return ctx;
  }

  MeshServiceImpl* service_;
  const char* method_;
  grpc::CallbackServerContext* context_;
  const v1::MeshRequest* request_;
  std::string peer_;
  std::string name_;
  Clock::time_point start_;
  std::chrono::system_clock::time_point deadline_;
  std::atomic<bool> cancel_{false};
  std::atomic<bool> client_cancelled_{false};
  grpc::Status status_;  // set before Finish
  std::uint64_t hexes_ = 0;
};

namespace {

grpc::Status Busy(const WorkerPool& pool) {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                      "server busy: " + std::to_string(pool.workers()) + " meshing workers and a queue of " +
                          std::to_string(pool.max_queued()) + " are all taken; retry later");
}

grpc::Status Draining() {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down; retry on another instance");
}

grpc::Status CancelledStatus() { return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"); }

// ---------------------------------------------------------------------------------------
// Generate: a server-streaming reactor fed by the worker.

class GenerateCall final : public grpc::ServerWriteReactor<v1::GenerateResponse>, public CallBase {
 public:
  // Progress events waiting behind the one being written (coalesced: at most one).
  static constexpr auto kQuiet = std::chrono::milliseconds(500);

  GenerateCall(MeshServiceImpl* service, grpc::CallbackServerContext* context, const v1::MeshRequest* request)
      : CallBase(service, "Generate", context, request) {}

  // Ends the call at once (not taken): no write has been started.
  void Reject(grpc::Status status) { Close(std::move(status)); }

  // On a worker: mesh, then stream the mesh (chunks made one at a time as the previous one
  // is written, on gRPC's completion threads) while this thread measures the quality.
  void Run() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      started_ = true;
    }
    if (cancel_.load()) return Close(CancelledStatus());
    SendProgress("validate", 0.0, "checking the request");
    auto chunk_bytes = stream::EffectiveChunkBytes(request_->chunk_bytes());
    if (!chunk_bytes) return Close(convert::ToGrpcStatus(chunk_bytes.error()));
    std::vector<std::string> input_warnings;  // the CAD readers': into the quality report
    auto model = convert::ModelFromProto(*request_, &input_warnings);
    if (!model) return Close(convert::ToGrpcStatus(model.error()));
    GenerateOptions options;
    options.max_elements_cap = service_->config().max_elements;
    options.attempt_threads = service_->config().attempt_threads;
    auto improve = convert::ImproveOptionsFromProto(*request_, options.improve);
    if (!improve) return Close(convert::ToGrpcStatus(improve.error()));
    options.improve = *improve;
    if (request_->has_drm()) {
      auto drm = convert::DrmFromProto(request_->drm(), "drm");
      if (!drm) return Close(convert::ToGrpcStatus(drm.error()));
      options.drm_edits = std::move(*drm);
    }
    RunContext ctx = MakeRunContext();
    ctx.progress = [this](std::string_view stage, double fraction, std::string_view message) {
      SendProgress(stage, fraction, message);
    };

    // The core calls back with the built mesh on a thread of its own while it measures the
    // quality: the mesh is streamed meanwhile (chunks made one at a time as the previous one
    // is written), and the hook returns only when the chunker is done with the mesh.
    options.on_planned = [this](const RefinementFigures& planned) {
      std::lock_guard<std::mutex> lock(mu_);
      planned_hexes_ = planned.estimated_hexes;
    };
    options.on_mesh_built = [this, bytes = *chunk_bytes](const HexMesh& mesh) -> Status {
      hexes_ = mesh.hex_count();
      std::unique_lock<std::mutex> lock(mu_);
      streaming_ = true;  // no progress events from here on
      chunker_.emplace(mesh, bytes);
      Pump(lock);  // returns with the lock released when it started a write
      if (!lock.owns_lock()) lock.lock();
      wake_.wait(lock, [this] { return chunks_done_ || (broken_ && !writing_); });
      chunker_.reset();
      if (broken_) return Cancelled("the stream broke while the mesh was sent");
      return {};
    };
    {
      auto result = GenerateMesh(*model, options, ctx);
      if (!result) {
        std::unique_lock<std::mutex> lock(mu_);
        const bool broken = broken_;
        lock.unlock();
        return Close(broken ? CancelledStatus() : convert::ToGrpcStatus(result.error()));
      }
      v1::QualityReport report = convert::QualityToProto(*result, model->name, input_warnings);
      result->mesh = HexMesh{};  // freed before the quality goes out, as the stream ends
      std::unique_lock<std::mutex> lock(mu_);
      if (broken_) {
        lock.unlock();
        return Close(CancelledStatus());
      }
      quality_ = std::move(report);
      quality_ready_ = true;
      Pump(lock);  // the quality report: the last chunk is out
    }
    Log(Level::kDebug, "mesh streamed", {{"peer", peer_}, {"chunks", chunks_sent_}});
    Close(grpc::Status::OK);
  }

  void Cancel() override {
    cancel_.store(true);
    std::lock_guard<std::mutex> lock(mu_);
    broken_ = true;
    queue_.clear();
    wake_.notify_all();
  }

  void Heartbeat(Clock::time_point now) override {
    std::unique_lock<std::mutex> lock(mu_);
    if (closed_ || broken_ || streaming_ || now - last_progress_ < kQuiet) return;
    if (!started_) {
      QueueProgressLocked("queued", 0.0, "waiting for a meshing worker", now);
    } else {
      QueueProgressLocked(stage_, fraction_, message_.empty() ? "working" : message_, now);
    }
    Pump(lock);
  }

  // gRPC reactions.
  void OnWriteDone(bool ok) override {
    std::unique_lock<std::mutex> lock(mu_);
    writing_ = false;
    if (!ok) {
      broken_ = true;
      queue_.clear();
    }
    wake_.notify_all();
    Pump(lock);
  }

  void OnCancel() override {
    client_cancelled_.store(true);
    Cancel();
  }

  void OnDone() override {
    service_->Finished(this);
    delete this;
  }

 private:
  // The core's progress (worker thread): replaces a progress event still waiting.
  void SendProgress(std::string_view stage, double fraction, std::string_view message) {
    std::unique_lock<std::mutex> lock(mu_);
    stage_ = std::string(stage);
    fraction_ = fraction;
    message_ = std::string(message);
    if (closed_ || broken_ || streaming_) return;
    QueueProgressLocked(stage_, fraction_, message_, Clock::now());
    Pump(lock);
  }

  void QueueProgressLocked(const std::string& stage, double fraction, const std::string& message,
                           Clock::time_point now) {
    v1::GenerateResponse event;
    v1::Progress* p = event.mutable_progress();
    p->set_stage(stage);
    p->set_fraction(fraction);
    p->set_message(message);
    p->set_hexes_so_far(planned_hexes_);
    if (!queue_.empty())
      queue_.back() = std::move(event);
    else
      queue_.push_back(std::move(event));
    last_progress_ = now;
  }

  // No more messages: the status goes out once the write in flight is done. The call may be
  // deleted as soon as Finish has been called: nothing touches it after.
  void Close(grpc::Status status) {
    std::unique_lock<std::mutex> lock(mu_);
    closed_ = true;
    status_ = std::move(status);
    if (broken_) queue_.clear();
    Pump(lock);
  }

  // The one writer: when no write is in flight, starts the next one — a waiting progress
  // event, else the next chunk, else the quality report once measured — or calls Finish when
  // closed and nothing is left. One write at a time, so whoever holds writing_ owns current_
  // and the chunker; gRPC is called without the lock.
  void Pump(std::unique_lock<std::mutex>& lock) {
    while (!writing_ && !finish_called_) {
      if (!broken_ && !queue_.empty()) {
        current_ = std::move(queue_.front());
        queue_.pop_front();
        writing_ = true;
        lock.unlock();
        StartWrite(&current_);
        return;
      }
      if (!broken_ && chunker_ && !chunks_done_) {
        writing_ = true;
        lock.unlock();
        const bool more = chunker_->Next(&current_);
        if (more) {
          StartWrite(&current_);
          return;
        }
        lock.lock();
        writing_ = false;
        chunks_done_ = true;
        chunks_sent_ = chunker_->messages();
        wake_.notify_all();
        continue;
      }
      if (!broken_ && chunks_done_ && quality_ready_ && !quality_sent_) {
        current_.Clear();
        *current_.mutable_quality() = std::move(quality_);
        quality_sent_ = true;
        writing_ = true;
        lock.unlock();
        StartWrite(&current_);
        return;
      }
      if (closed_) {
        finish_called_ = true;
        grpc::Status status = status_;
        lock.unlock();
        Finish(status);
        return;
      }
      return;
    }
  }

  std::mutex mu_;
  std::condition_variable wake_;
  std::deque<v1::GenerateResponse> queue_;  // progress events only (before the header)
  v1::GenerateResponse current_;            // the message being written
  std::optional<stream::MeshChunker> chunker_;
  v1::QualityReport quality_;
  bool started_ = false;        // a worker took the job
  bool streaming_ = false;      // the mesh is built: chunks from here on, no progress
  bool chunks_done_ = false;    // header and every chunk written
  bool quality_ready_ = false;
  bool quality_sent_ = false;
  bool writing_ = false;
  bool broken_ = false;         // the client is gone or the call was cancelled
  bool closed_ = false;         // no more messages will be sent
  bool finish_called_ = false;
  std::size_t chunks_sent_ = 0;
  std::uint64_t planned_hexes_ = 0;
  std::string stage_ = "queued", message_;
  double fraction_ = 0.0;
  Clock::time_point last_progress_ = Clock::now();
};

// ---------------------------------------------------------------------------------------
// Recognize: unary, on a worker too.

class RecognizeCall final : public grpc::ServerUnaryReactor, public CallBase {
 public:
  RecognizeCall(MeshServiceImpl* service, grpc::CallbackServerContext* context, const v1::MeshRequest* request,
                v1::DividedModel* response)
      : CallBase(service, "Recognize", context, request), response_(response) {}

  void Reject(grpc::Status status) { Close(std::move(status)); }

  void Run() {
    if (cancel_.load()) return Close(CancelledStatus());
    auto model = convert::ModelFromProto(*request_);
    if (!model) return Close(convert::ToGrpcStatus(model.error()));
    const RunContext ctx = MakeRunContext();
    auto recognition = RecognizeShapes(*model, RecognizeOptions{}, ctx);
    if (!recognition) return Close(convert::ToGrpcStatus(recognition.error()));
    *response_ = convert::DrmToProto(recognition->drm);
    Close(grpc::Status::OK);
  }

  void OnCancel() override {
    client_cancelled_.store(true);
    cancel_.store(true);
  }

  void OnDone() override {
    service_->Finished(this);
    delete this;
  }

 private:
  void Close(grpc::Status status) {
    status_ = status;
    Finish(std::move(status));
  }

  v1::DividedModel* response_;
};

}  // namespace

// ---------------------------------------------------------------------------------------
// MeshServiceImpl

MeshServiceImpl::MeshServiceImpl(ServiceConfig config, WorkerPool* pool, Metrics* metrics)
    : config_(config), pool_(pool), metrics_(metrics) {}

MeshServiceImpl::~MeshServiceImpl() = default;

void MeshServiceImpl::Register(CallBase* call) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    calls_.insert(call);
  }
  metrics_->CallStarted();
  Log(Level::kDebug, "call accepted", {{"method", call->method()}, {"peer", call->peer()}, {"name", call->name()}});
}

void MeshServiceImpl::Finished(CallBase* call) {
  const grpc::Status status = call->outcome();
  const double seconds = call->seconds();
  const char* code = StatusCodeName(status.error_code());
  if (status.ok()) {
    Log(Level::kInfo, "call",
        {{"method", call->method()}, {"peer", call->peer()}, {"name", call->name()}, {"hexes", call->hexes()},
         {"seconds", seconds}, {"status", code}});
  } else {
    Log(Level::kInfo, "call",
        {{"method", call->method()}, {"peer", call->peer()}, {"name", call->name()}, {"hexes", call->hexes()},
         {"seconds", seconds}, {"status", code}, {"error", status.error_message()}});
  }
  metrics_->CallFinished(call->method(), code, seconds, status.ok() ? call->hexes() : 0);
  std::lock_guard<std::mutex> lock(mutex_);
  calls_.erase(call);
  if (calls_.empty()) idle_.notify_all();
}

// Every call is admitted here, the one place: counted in flight, then refused with
// UNAUTHENTICATED (no or a wrong token), UNAVAILABLE (draining) or RESOURCE_EXHAUSTED (no
// free worker nor queue slot), else queued for a worker.
template <typename Call>
Call* MeshServiceImpl::Admit(Call* call, const grpc::CallbackServerContext& context) {
  Register(call);
  bool draining;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    draining = draining_;
  }
  if (grpc::Status auth = CheckToken(config_.auth_token, context); !auth.ok()) {
    call->Reject(std::move(auth));
  } else if (draining) {
    call->Reject(Draining());
  } else if (!pool_->TrySubmit([call] { call->Run(); })) {
    call->Reject(Busy(*pool_));
  }
  return call;
}

grpc::ServerWriteReactor<v1::GenerateResponse>* MeshServiceImpl::Generate(grpc::CallbackServerContext* context,
                                                                         const v1::MeshRequest* request) {
  return Admit(new GenerateCall(this, context, request), *context);
}

grpc::ServerUnaryReactor* MeshServiceImpl::Recognize(grpc::CallbackServerContext* context,
                                                     const v1::MeshRequest* request, v1::DividedModel* response) {
  return Admit(new RecognizeCall(this, context, request, response), *context);
}

void MeshServiceImpl::StartDraining() {
  std::lock_guard<std::mutex> lock(mutex_);
  draining_ = true;
}

bool MeshServiceImpl::WaitIdle(std::chrono::steady_clock::time_point deadline) {
  std::unique_lock<std::mutex> lock(mutex_);
  return idle_.wait_until(lock, deadline, [this] { return calls_.empty(); });
}

void MeshServiceImpl::CancelAll() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (CallBase* call : calls_) call->Cancel();
}

int MeshServiceImpl::in_flight() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(calls_.size());
}

void MeshServiceImpl::Heartbeat() {
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  for (CallBase* call : calls_) call->Heartbeat(now);
  metrics_->SetPool(pool_->busy(), pool_->queued());
}

}  // namespace hexmesh::server
