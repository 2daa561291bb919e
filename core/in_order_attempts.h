// Attempts taken in order, run ahead on other threads: the caller decides from each result
// which attempt it takes next (GenerateMesh's fit attempts, AttemptJudge), and while it waits
// for one, the one it will most likely take after it is already running. The results taken,
// the order they are taken in and the messages they log are those of running the attempts one
// by one; an attempt started ahead that is not taken is stopped (its cancel flag) and dropped.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "core/result.h"
#include "core/run_context.h"

namespace hexmesh {

// How many attempts of the 3D method's fit run at once (GenerateOptions::attempt_threads).
// T: an attempt's result. Each attempt must depend only on its index (the attempts share
// nothing they write), so running it ahead gives what running it in turn would.
template <class T>
class InOrderAttempts {
 public:
  // run(index, ctx): attempt `index` with the context to poll and log to. threads >= 1; with
  // 1, each attempt runs on the caller's thread when taken, with the caller's context.
  using Run = std::function<Result<T>(long index, const RunContext& ctx)>;
  InOrderAttempts(int threads, Run run, const RunContext& ctx) : threads_(threads), run_(std::move(run)), ctx_(ctx) {}
  InOrderAttempts(const InOrderAttempts&) = delete;
  InOrderAttempts& operator=(const InOrderAttempts&) = delete;
  ~InOrderAttempts() { StopAll(); }

  // Starts attempt `index` ahead on a thread of its own, unless it is running already or no
  // thread is free (a no-op with 1 thread). `taking`: the attempt the caller takes next; when
  // it is not running ahead, the caller runs it itself, on one of the threads.
  void RunAhead(long index, long taking) {
    const int busy = static_cast<int>(ahead_.size()) + (Find(taking) == nullptr ? 1 : 0);
    if (threads_ <= 1 || Find(index) != nullptr || busy >= threads_) return;
    auto a = std::make_unique<Ahead>();
    a->index = index;
    Ahead* p = a.get();
    p->ctx.cancel = &p->stop;
    // Buffered until the attempt is taken; from then on (the caller only waits for it) passed
    // straight to the caller's context, after the buffered ones.
    p->ctx.log = [this, p](LogLevel level, std::string_view message) {
      std::lock_guard<std::mutex> lock(p->mutex);
      if (p->live) ctx_.note(level, message);
      else p->events.push_back({Event::Kind::kNote, level, std::string(message), {}, 0.0});
    };
    p->ctx.progress = [this, p](std::string_view stage, double fraction, std::string_view message) {
      std::lock_guard<std::mutex> lock(p->mutex);
      if (p->live) ctx_.report(stage, fraction, message);
      else p->events.push_back({Event::Kind::kReport, LogLevel::kInfo, std::string(message), std::string(stage), fraction});
    };
    p->thread = std::thread([this, p] {
      try {
        p->result = std::make_unique<Result<T>>(run_(p->index, p->ctx));
      } catch (...) {
        p->exception = std::current_exception();  // rethrown to the caller when taken
      }
      {
        std::lock_guard<std::mutex> lock(p->mutex);
        p->done = true;
      }
      p->finished.notify_all();
    });
    ahead_.push_back(std::move(a));
  }

  // Attempt `index`'s result: that of the run started ahead (its messages then reach the
  // caller's context, in the order logged: those so far at once, the others as they come, from
  // its thread while the caller waits), or of a run made now on the caller's thread. Attempts
  // started ahead with a lower index are stopped and dropped. kCancelled when the caller's
  // context is cancelled while waiting.
  Result<T> Take(long index) {
    StopBefore(index);
    Ahead* a = Find(index);
    if (a == nullptr) return run_(index, ctx_);  // not run ahead: here, now
    {
      std::lock_guard<std::mutex> lock(a->mutex);
      for (const Event& e : a->events)
        if (e.kind == Event::Kind::kNote) ctx_.note(e.level, e.message);
        else ctx_.report(e.stage, e.fraction, e.message);
      a->events.clear();
      a->live = true;
    }
    // Woken when it ends; the caller's cancel flag has no signal, so it is polled meanwhile.
    for (std::unique_lock<std::mutex> lock(a->mutex);
         !a->finished.wait_for(lock, std::chrono::milliseconds(5), [a] { return a->done; });) {
      if (ctx_.cancelled()) {
        lock.unlock();
        StopAll();
        return Cancelled("cancelled while fitting boundaries (an attempt)");
      }
    }
    a->thread.join();
    const std::exception_ptr exception = a->exception;
    std::optional<Result<T>> r;
    if (!exception) r.emplace(std::move(*a->result));
    Drop(a);
    if (exception) std::rethrow_exception(exception);  // as if it had run on this thread
    return std::move(*r);
  }

  // Stops and drops the attempts started ahead with an index below `index` (passed over).
  void StopBefore(long index) {
    while (Ahead* a = FirstBelow(index)) {
      Stop(*a);
      Drop(a);
    }
  }

  // Stops and drops every attempt started ahead (returns once their threads have ended).
  void StopAll() {
    for (auto& a : ahead_) Stop(*a);
    ahead_.clear();
  }

 private:
  struct Event {
    enum class Kind { kNote, kReport } kind = Kind::kNote;
    LogLevel level = LogLevel::kInfo;
    std::string message, stage;
    double fraction = 0.0;
  };
  struct Ahead {
    long index = 0;
    std::atomic<bool> stop{false};
    RunContext ctx;
    std::mutex mutex;                  // guards events, live and done
    std::condition_variable finished;  // notified when done is set
    std::vector<Event> events;         // its messages until it is taken
    bool live = false;                 // taken: its messages go straight to the caller's context
    bool done = false;                 // run_ has returned or thrown
    std::unique_ptr<Result<T>> result;
    std::exception_ptr exception;  // what run_ threw instead, if it did
    std::thread thread;
  };
  static void Stop(Ahead& a) {
    a.stop.store(true, std::memory_order_relaxed);
    if (a.thread.joinable()) a.thread.join();
  }
  Ahead* Find(long index) {
    for (auto& a : ahead_)
      if (a->index == index) return a.get();
    return nullptr;
  }
  Ahead* FirstBelow(long index) {
    for (auto& a : ahead_)
      if (a->index < index) return a.get();
    return nullptr;
  }
  // Removes `a` (its thread joined) from ahead_.
  void Drop(const Ahead* a) {
    for (auto it = ahead_.begin(); it != ahead_.end(); ++it)
      if (it->get() == a) {
        ahead_.erase(it);
        return;
      }
  }

  int threads_;
  Run run_;
  const RunContext& ctx_;
  std::vector<std::unique_ptr<Ahead>> ahead_;
};

}  // namespace hexmesh
